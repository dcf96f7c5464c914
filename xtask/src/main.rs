//! `cargo xtask serve [--port N] [--host ADDR]`: build the web app and serve it (on 127.0.0.1
//! unless `--host` says otherwise).
//! `cargo xtask dist [DIR]`: build the same site into a folder (default `dist/`).
//! `cargo xtask test`: every test: formatting, `cargo test` (core, CLI, UI, images), and the
//! browser tests against the served site. Installs what a fresh machine lacks where it can.
//! `cargo xtask check`: `test` plus clippy with `-D warnings`, natively and for wasm32.
//! `cargo xtask docs`: regenerate `docs/images/` (a PNG and a GIF per scenario) from
//! `docs/scenarios/`.
//!
//! Everything comes from crates.io and rustup: the wasm32 target is added if missing, the JS
//! glue is written by `wasm-bindgen-cli-support` (no downloaded binaries), and `wasm-opt` from
//! npm's `binaryen` package strips the module when `npm ci` has installed it.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{IpAddr, Ipv4Addr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use clap::{Parser, Subcommand};

const TARGET: &str = "wasm32-unknown-unknown";
const PROFILE: &str = "wasm-release";

/// Builds, serves and tests lagrange-lab.
#[derive(Parser)]
#[command(name = "xtask", bin_name = "cargo xtask", version, about)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Build the web app and serve it (prints the URL).
    Serve {
        /// The TCP port.
        #[arg(long, default_value_t = 8080)]
        port: u16,
        /// The address to listen on: 127.0.0.1 serves this machine only; 0.0.0.0 (or this
        /// machine's LAN address) lets a phone on the same network open the page.
        #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
        host: IpAddr,
    },
    /// Build the site into a folder without serving it.
    Dist {
        /// Where to write the site [default: dist/ in the repository].
        dir: Option<PathBuf>,
    },
    /// Every test: formatting, the Rust tests (core, CLI, UI, images) and the browser tests.
    Test,
    /// `test` plus clippy with `-D warnings`, natively and for wasm32.
    Check,
    /// Regenerate docs/images/ from docs/scenarios/.
    Docs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.task {
        Task::Dist { dir } => {
            let dir = dir.unwrap_or_else(|| root().join("dist"));
            dist(&dir).map(|_| ())
        }
        Task::Test => test(),
        Task::Docs => docs(),
        Task::Check => check(),
        Task::Serve { port, host } => {
            let dir = root().join("dist");
            dist(&dir).and_then(|_| serve(&dir, host, port))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_default()
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd.status().map_err(|e| format!("cannot run {cmd:?}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{cmd:?} failed with {status}")) }
}

fn ensure_target() -> Result<(), String> {
    let out = Command::new("rustup").args(["target", "list", "--installed"]).output();
    match out {
        Ok(o) if String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == TARGET) => Ok(()),
        Ok(_) => {
            eprintln!("xtask: installing the {TARGET} target with rustup");
            run(Command::new("rustup").args(["target", "add", TARGET]))
        }
        // No rustup: let cargo report a missing target itself.
        Err(_) => Ok(()),
    }
}

/// The two builds of the page, one browser backend each. Browsers with a working WebGPU adapter
/// load the smaller one; the WebGL2 fallback needs wgpu's translation layer (naga's WGSL front
/// end and GLSL back end, wgpu-core, wgpu-hal), about 0.6 MB gzipped, which WebGPU browsers do
/// not download, and leaves out the WebGPU backend and its bindings, which it would never use.
const VARIANTS: [(&str, &[&str]); 2] = [
    ("lagrange_lab", &["--no-default-features", "--features", "webgl"]),
    ("lagrange_lab_webgpu", &["--no-default-features", "--features", "webgpu"]),
];

/// The map workers' module: the dynamics core alone (no app), in its own profile, built for
/// speed (see `web/map-worker.js`).
const CORE: (&str, &str, &[&str]) = ("lagrange_lab_core", "wasm-core", &["--no-default-features"]);

/// Builds the site into `dir`; returns the path of the full (WebGL2-capable) wasm file.
fn dist(dir: &Path) -> Result<PathBuf, String> {
    ensure_target()?;
    let root = root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target_dir = std::env::var("CARGO_TARGET_DIR").map_or_else(|_| root.join("target"), PathBuf::from);
    let wasm_of = |profile: &str| target_dir.join(TARGET).join(profile).join("lagrange_lab.wasm");
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let wasm_opt = root.join("node_modules/.bin/wasm-opt");
    let strip = std::env::var("LAGRANGE_WASM_OPT").map_or(true, |v| v != "0");
    let mut full = None;
    let builds = VARIANTS.iter().map(|&(name, features)| (name, PROFILE, features)).chain([CORE]);
    for (name, profile, features) in builds {
        eprintln!("xtask: building {name} ({profile}, {TARGET})");
        run(Command::new(&cargo)
            .current_dir(&root)
            // `rustc --crate-type cdylib`, not `build`: cargo skips LTO for a library that is
            // also an rlib (the CLI and tests link it), and fat LTO is what makes the module small.
            .args(["rustc", "--lib", "--crate-type", "cdylib", "--target", TARGET, "--profile", profile])
            .args(["-p", "lagrange-lab"])
            .args(features))?;
        let wasm = wasm_of(profile);
        let mut bindgen = wasm_bindgen_cli_support::Bindgen::new();
        bindgen.input_path(&wasm).out_name(name).web(true).map_err(|e| e.to_string())?;
        // The default drops the wasm URL from the glue, and `init()` without arguments breaks.
        bindgen.omit_default_module_path(false);
        bindgen.generate(dir).map_err(|e| format!("wasm-bindgen: {e}"))?;
        let out = dir.join(format!("{name}_bg.wasm"));
        if strip && wasm_opt.exists() {
            // Strip names and debug sections only: measured here, `-Oz` on top takes minutes
            // with npm's binaryen and barely changes the gzipped size.
            run(Command::new(&wasm_opt).arg(&out).arg("-o").arg(&out).args([
                "--strip-debug",
                "--strip-producers",
                "--enable-simd",
                "--enable-bulk-memory",
                "--enable-nontrapping-float-to-int",
                "--enable-sign-ext",
                "--enable-mutable-globals",
            ]))?;
        }
        let size = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
        eprintln!("xtask: {} ({:.2} MB)", out.display(), size as f64 / 1e6);
        if name != CORE.0 {
            full.get_or_insert(out);
        }
    }
    for entry in std::fs::read_dir(root.join("web")).map_err(|e| format!("cannot read web/: {e}"))? {
        let entry = entry.map_err(|e| e.to_string())?;
        if entry.file_type().map(|t| t.is_file()).unwrap_or(false) {
            std::fs::copy(entry.path(), dir.join(entry.file_name())).map_err(|e| e.to_string())?;
        }
    }
    eprintln!("xtask: site in {}", dir.display());
    full.ok_or_else(|| "no build".to_string())
}

fn serve(dir: &Path, host: IpAddr, port: u16) -> Result<(), String> {
    let listener =
        TcpListener::bind((host, port)).map_err(|e| format!("cannot listen on {host}:{port}: {e}"))?;
    let shown = if host.is_unspecified() { "<this machine's address>".to_string() } else { host.to_string() };
    let shown = if host.is_ipv6() && !host.is_unspecified() { format!("[{shown}]") } else { shown };
    println!("lagrange-lab: serving on http://{shown}:{port}/  (Ctrl-C to stop)");
    if !host.is_loopback() {
        println!("lagrange-lab: reachable from other machines on the network; nothing else is served");
    }
    let _ = std::io::stdout().flush();
    accept(listener, dir);
    Ok(())
}

fn accept(listener: TcpListener, dir: &Path) {
    for stream in listener.incoming().flatten() {
        let dir = dir.to_path_buf();
        std::thread::spawn(move || {
            let _ = respond(stream, &dir);
        });
    }
}

fn have(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// Debian packages the tests need: a real browser and Mesa's software Vulkan for offscreen
/// rendering. Installed with apt-get when running as root; otherwise named.
fn ensure_system_packages() -> Result<(), String> {
    let chromium = Path::new("/usr/bin/chromium").exists() || std::env::var_os("CHROMIUM").is_some();
    let lavapipe = Path::new("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json").exists()
        || std::fs::read_dir("/usr/share/vulkan/icd.d")
            .is_ok_and(|d| d.flatten().any(|e| e.file_name().to_string_lossy().starts_with("lvp")));
    let mut missing = Vec::new();
    if !chromium {
        missing.push("chromium");
    }
    if !lavapipe {
        missing.push("mesa-vulkan-drivers");
    }
    if missing.is_empty() {
        return Ok(());
    }
    if is_root() && have("apt-get") {
        eprintln!("xtask: installing {}", missing.join(" "));
        run(Command::new("apt-get").args(["update", "-q"]))?;
        run(Command::new("apt-get")
            .args(["install", "-y", "-q", "--no-install-recommends"])
            .args(&missing)
            .env("DEBIAN_FRONTEND", "noninteractive"))
    } else {
        Err(format!("the tests need these packages: sudo apt-get install {}", missing.join(" ")))
    }
}

fn ensure_node_modules(root: &Path) -> Result<(), String> {
    let installed = root.join("node_modules/playwright-core/package.json").exists()
        && root.join("node_modules/.bin/wasm-opt").exists();
    if installed {
        return Ok(());
    }
    if !have("npm") {
        return Err("the browser tests need Node.js and npm (Debian: apt-get install nodejs npm)".into());
    }
    eprintln!("xtask: npm ci");
    run(Command::new("npm").current_dir(root).args(["ci", "--no-audit", "--no-fund"]))
}

fn test() -> Result<(), String> {
    let root = root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    ensure_target()?;
    ensure_system_packages()?;
    ensure_node_modules(&root)?;
    run(Command::new(&cargo).current_dir(&root).args(["fmt", "--all", "--", "--check"]))?;
    run(Command::new(&cargo).current_dir(&root).args(["test", "--workspace"]))?;
    let site = root.join("target/web-test-site");
    dist(&site)?;
    let listener = TcpListener::bind("127.0.0.1:0").map_err(|e| format!("cannot listen: {e}"))?;
    let port = listener.local_addr().map_err(|e| e.to_string())?.port();
    let served = site.clone();
    std::thread::spawn(move || accept(listener, &served));
    eprintln!("xtask: browser tests against http://127.0.0.1:{port}/");
    run(Command::new("node")
        .current_dir(&root)
        .args(["--test", "--test-concurrency=1", "tests/web/"])
        .env("LAGRANGE_URL", format!("http://127.0.0.1:{port}/"))
        .env("LAGRANGE_BIN", root.join("target/debug/lagrange-lab")))?;
    eprintln!("xtask: all tests passed (screenshots in tests/web/artifacts/)");
    Ok(())
}

fn docs() -> Result<(), String> {
    let root = root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let images = root.join("docs/images");
    std::fs::create_dir_all(&images).map_err(|e| format!("cannot create {}: {e}", images.display()))?;
    run(Command::new(&cargo).current_dir(&root).args(["build", "--quiet", "-p", "lagrange-lab"]))?;
    let bin = root.join("target/debug/lagrange-lab");
    let mut scenarios: Vec<PathBuf> = std::fs::read_dir(root.join("docs/scenarios"))
        .map_err(|e| format!("cannot read docs/scenarios: {e}"))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    scenarios.sort();
    for scenario in &scenarios {
        let name = scenario.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
        // A still at the scenario's `t`, and a small animation over its `duration`.
        for (command, width, height, ext) in
            [("snapshot", "800", "500", "png"), ("record", "320", "200", "gif")]
        {
            run(Command::new(&bin)
                .args([command, "--scenario"])
                .arg(scenario)
                .args(["--width", width, "--height", height, "--out"])
                .arg(images.join(format!("{name}.{ext}"))))?;
        }
    }
    // The app with its panels, and the control lab: the saturated robot from 0.4 rad falls
    // while its linear ghost swings through the floor, the pole map with the root locus of
    // Q theta2.
    let app_pictures: [(&str, &[&str]); 4] = [
        ("app.png", &["--t", "1.5"]),
        // A push: the balancing robot kicked on its body at 0.5 s, and LQR bringing it back.
        ("pushed.png", &["--init", "theta2=0", "--kick", "theta2=-1.5@0.5", "--t", "2.5"]),
        // LQG: a 50 Hz controller that measures the angles only, with a noisy tilt sensor,
        // acting on a Kalman filter's estimate (dotted in the plots, orange in the view).
        (
            "lqg.png",
            &[
                "--init",
                "theta2=0.2",
                "--sample-rate",
                "50",
                "--delay",
                "1",
                "--measure",
                "theta1,theta2",
                "--observer",
                "kalman",
                "--noise",
                "theta2=0.005",
                "--v",
                "1e-6,2.5e-5",
                "--t",
                "2",
            ],
        ),
        (
            "analysis.png",
            &["--init", "theta2=0.4", "--u-max", "5", "--t", "1.9", "--ghost", "--analysis", "--locus", "q2"],
        ),
    ];
    for (name, extra) in app_pictures {
        run(Command::new(&bin)
            .args(["snapshot", "robot", "--control", "lqr", "--ui", "--width", "1280", "--height", "800"])
            .args(extra)
            .arg("--out")
            .arg(images.join(name)))?;
    }
    // The region-of-attraction map of the README.
    run(Command::new(&bin)
        .args(["roa", "robot", "--control", "lqr", "--u-max", "5", "--x", "theta2=-0.6:0.6:64"])
        .args(["--y", "theta2_dot=-3:3:64", "--tol", "theta2=0.01", "--tol", "theta2_dot=0.01"])
        .args(["--format", "png", "--out"])
        .arg(images.join("roa.png")))?;
    // The hanging robot (r >= L, the body swings under the axle) over a whole turn.
    run(Command::new(&bin)
        .args([
            "roa",
            "robot",
            "--set",
            "r=0.5",
            "--setpoint",
            "theta2=pi",
            "--control",
            "lqr",
            "--u-max",
            "5",
        ])
        .args(["--x", "theta2=0:6.2832:65", "--y", "theta2_dot=-30:30:65"])
        .args(["--tol", "theta2=0.01", "--tol", "theta2_dot=0.01", "--format", "png", "--out"])
        .arg(images.join("roa-hanging.png")))?;
    eprintln!("xtask: {} scenarios rendered into {}", scenarios.len(), images.display());
    Ok(())
}

fn check() -> Result<(), String> {
    let root = root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    ensure_target()?;
    run(Command::new(&cargo).current_dir(&root).args([
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]))?;
    for features in VARIANTS.iter().map(|v| v.1).chain([CORE.2]) {
        run(Command::new(&cargo)
            .current_dir(&root)
            .args(["clippy", "--lib", "-p", "lagrange-lab", "--target", TARGET])
            .args(features)
            .args(["--", "-D", "warnings"]))?;
    }
    test()
}

fn content_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        Some("css") => "text/css",
        Some("png") => "image/png",
        Some("json") => "application/json",
        Some("svg") => "image/svg+xml",
        _ => "application/octet-stream",
    }
}

fn respond(mut stream: TcpStream, dir: &Path) -> std::io::Result<()> {
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request_line = String::new();
    reader.read_line(&mut request_line)?;
    // Drain the headers.
    let mut line = String::new();
    while reader.read_line(&mut line)? > 2 {
        line.clear();
    }
    let path = request_line.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split('?').next().unwrap_or("/");
    let relative = path.trim_start_matches('/');
    let mut file = dir.join(relative);
    // A directory is its index.html.
    if file.is_dir() {
        file = file.join("index.html");
    }
    // Only files inside the site.
    let inside = !relative.split('/').any(|p| p == "..");
    let (status, body, kind) = match std::fs::File::open(&file) {
        Ok(mut f) if inside => {
            let mut body = Vec::new();
            f.read_to_end(&mut body)?;
            ("200 OK", body, content_type(&file))
        }
        _ => ("404 Not Found", b"not found".to_vec(), "text/plain"),
    };
    write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(&body)?;
    stream.flush()
}
