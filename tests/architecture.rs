//! Rules of the layout that a reader relies on, checked on the source itself.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push((path.display().to_string(), std::fs::read_to_string(&path).unwrap()));
        }
    }
}

fn dynamics_sources() -> Vec<(String, String)> {
    let mut files = Vec::new();
    sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src/dynamics"), &mut files);
    assert!(files.len() >= 10, "found only {} files", files.len());
    files
}

#[test]
fn the_dynamics_core_imports_nothing_from_the_ui_or_gpu_side() {
    for (path, text) in dynamics_sources() {
        for forbidden in [
            "egui",
            "wgpu",
            "winit",
            "eframe",
            "glam",
            "crate::render",
            "crate::ui",
            "crate::app",
            "crate::scene",
        ] {
            let hit = text.lines().any(|l| {
                let code = l.split("//").next().unwrap_or("");
                code.contains(&format!("{forbidden}::")) || code.contains(&format!("use {forbidden}"))
            });
            assert!(!hit, "{path} uses {forbidden}");
        }
    }
}

#[test]
fn the_dynamics_core_uses_libm_for_transcendental_functions() {
    // std's f64 transcendentals call the platform's C library natively and Rust's libm in wasm:
    // they can differ in the last bit, and trajectories must be bit-identical in both.
    let forbidden = [
        ".powf(",
        ".powi(",
        ".exp(",
        ".ln(",
        ".log10(",
        ".log2(",
        ".sin(",
        ".cos(",
        ".tan(",
        ".tanh(",
        ".atan2(",
        ".atan(",
        ".asin(",
        ".acos(",
        ".hypot(",
        ".cbrt(",
        ".sin_cos(",
        ".exp_m1(",
        ".ln_1p(",
    ];
    for (path, text) in dynamics_sources() {
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for f in forbidden {
                assert!(!code.contains(f), "{path}:{}: `{f}` — use the libm crate instead", n + 1);
            }
        }
    }
}
