//! Platform glue: the CLI and the native window natively; the browser entry lives in `web.rs`.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    quiet_wayland_probe();
    match lagrange_lab::cli::parse() {
        Ok(Some(command)) => lagrange_lab::cli::run(command),
        Ok(None) => window::run(),
        Err(code) => code,
    }
}

/// The native window: the lab and the UI that draws it, in eframe.
#[cfg(not(target_arch = "wasm32"))]
mod window {
    use lagrange_lab::lab::{Lab, StartOptions};
    use lagrange_lab::ui::{App, UiState};

    struct Window(App);

    impl eframe::App for Window {
        fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
            self.0.show(ui);
        }
    }

    /// Opens the window and runs until it is closed.
    pub fn run() -> std::process::ExitCode {
        let options = eframe::NativeOptions {
            viewport: egui::ViewportBuilder::default()
                .with_inner_size([1280.0, 800.0])
                .with_title("lagrange-lab"),
            renderer: eframe::Renderer::Wgpu,
            ..Default::default()
        };
        let result = eframe::run_native(
            "lagrange-lab",
            options,
            Box::new(|cc| {
                lagrange_lab::ui::install_fonts(&cc.egui_ctx);
                let backend = lagrange_lab::ui::register_renderer(cc.wgpu_render_state.as_ref());
                let (lab, _) = Lab::new(StartOptions::default());
                let ui = UiState::new(backend, cc.wgpu_render_state.is_some());
                Ok(Box::new(Window(App::new(lab, ui))))
            }),
        );
        match result {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: cannot open the window: {e}");
                std::process::ExitCode::FAILURE
            }
        }
    }
}

/// Without `XDG_RUNTIME_DIR`, the graphics drivers' probe for a Wayland display prints an
/// "error:" line on every offscreen render, though rendering works. Point it at an empty
/// private folder so the probe fails quietly.
#[cfg(target_os = "linux")]
fn quiet_wayland_probe() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("lagrange-lab-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok() {
            // SAFETY: called first thing in `main`, before any thread exists, so nothing reads
            // the environment concurrently.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

#[cfg(all(not(target_os = "linux"), not(target_arch = "wasm32")))]
fn quiet_wayland_probe() {}

#[cfg(target_arch = "wasm32")]
fn main() {
    // The browser starts the app through `web::start`; this binary is never run there.
}
