//! Platform glue: the CLI and the native window natively; the browser entry lives in `web.rs`.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    quiet_wayland_probe();
    match lagrange_lab::cli::parse() {
        Ok(Some(command)) => lagrange_lab::cli::run(command),
        Ok(None) => lagrange_lab::app::run_native(),
        Err(code) => code,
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
