//! The interactive app.

#[cfg(not(target_arch = "wasm32"))]
pub fn run_native() -> std::process::ExitCode {
    std::process::ExitCode::FAILURE
}
