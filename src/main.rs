//! Platform glue: the CLI and the native window natively; the browser entry lives in `web.rs`.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    match lagrange_lab::cli::parse() {
        Ok(Some(command)) => lagrange_lab::cli::run(command),
        Ok(None) => lagrange_lab::app::run_native(),
        Err(code) => code,
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {
    // The browser starts the app through `web::start`; this binary is never run there.
}
