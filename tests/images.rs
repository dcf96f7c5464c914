//! Offscreen rendering, checked sparingly and with a tolerance: a golden image per system
//! (mean per-pixel difference, as the wgpu examples do), snapshots that are not blank, and
//! animations with the requested frame count and size. On a mismatch the actual image and the
//! difference are written to `target/golden-failures/`.
//!
//! Runs on Mesa's software Vulkan (lavapipe) where there is no GPU. `LAGRANGE_BLESS=1` rewrites
//! the references.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use lagrange_lab::lab::Session;
use lagrange_lab::offscreen::{Frame, Gpu, Offscreen};
use lagrange_lab::scenario::Scenario;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn render(scenario_file: &str, t: f64) -> Frame {
    let scenario = Scenario::load(&root().join("docs/scenarios").join(scenario_file)).unwrap();
    let mut session = Session::from_scenario(&scenario).unwrap();
    session.run_to(t, 60.0);
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut off = Offscreen::new(gpu, WIDTH, HEIGHT).unwrap();
    off.render_scene(&session.scene()).unwrap()
}

/// Mean absolute difference per channel [0, 255] and the fraction of pixels off by more than 48.
fn compare(a: &image::RgbaImage, b: &image::RgbaImage) -> (f64, f64, image::RgbaImage) {
    let mut diff = image::RgbaImage::new(a.width(), a.height());
    let (mut total, mut bad) = (0.0, 0usize);
    for ((pa, pb), pd) in a.pixels().zip(b.pixels()).zip(diff.pixels_mut()) {
        let d: Vec<u8> = (0..3).map(|i| pa[i].abs_diff(pb[i])).collect();
        total += d.iter().map(|v| f64::from(*v)).sum::<f64>() / 3.0;
        if d.iter().any(|v| *v > 48) {
            bad += 1;
        }
        *pd = image::Rgba([d[0].saturating_mul(4), d[1].saturating_mul(4), d[2].saturating_mul(4), 255]);
    }
    let n = (a.width() * a.height()) as f64;
    (total / n, bad as f64 / n, diff)
}

fn check_golden(name: &str, frame: &Frame) {
    let actual = frame.to_image().unwrap();
    let reference_path = root().join("tests/golden").join(format!("{name}.png"));
    if std::env::var_os("LAGRANGE_BLESS").is_some()
        || !reference_path.exists() && std::env::var_os("CI").is_none()
    {
        actual.save(&reference_path).unwrap();
        eprintln!("wrote reference {}", reference_path.display());
        return;
    }
    let reference = image::open(&reference_path)
        .unwrap_or_else(|e| {
            panic!("cannot read {}: {e} (LAGRANGE_BLESS=1 writes it)", reference_path.display())
        })
        .to_rgba8();
    assert_eq!(reference.dimensions(), actual.dimensions(), "{name}: size");
    let (mean, bad, diff) = compare(&reference, &actual);
    if mean > 1.5 || bad > 0.005 {
        let out = root().join("target/golden-failures");
        std::fs::create_dir_all(&out).unwrap();
        actual.save(out.join(format!("{name}-actual.png"))).unwrap();
        diff.save(out.join(format!("{name}-diff.png"))).unwrap();
        panic!(
            "{name}: differs from {} (mean difference {mean:.2} per channel, {:.2}% of pixels far off); \
             actual and difference images in {}",
            reference_path.display(),
            bad * 100.0,
            out.display()
        );
    }
}

fn distinct_colors(frame: &Frame) -> usize {
    let mut colors: Vec<[u8; 3]> = frame.rgba.chunks(4).map(|p| [p[0], p[1], p[2]]).collect();
    colors.sort_unstable();
    colors.dedup();
    colors.len()
}

#[test]
fn golden_images_of_each_system() {
    for (file, name, t) in [
        ("pulleys.toml", "pulleys", 0.6),
        ("pendulum.toml", "pendulum", 4.0),
        ("drone.toml", "drone", 1.5),
        ("robot-open-loop.toml", "robot-open-loop", 3.0),
        ("robot-lqr.toml", "robot-lqr", 1.0),
    ] {
        let frame = render(file, t);
        assert!(distinct_colors(&frame) > 100, "{name} looks blank");
        check_golden(name, &frame);
    }
}

/// A robot whose body hangs inside its wheels' circle (`r = 0.5 m >= L = 0.4 m`, hanging
/// under LQR) opens in a view that shows the body between the wheels: from the side, where the
/// default robot is seen, the near wheel hides it.
#[test]
fn the_robot_on_large_wheels_opens_where_its_body_shows() {
    let scenario = Scenario::from_toml(
        "system = \"robot\"\n[parameters]\nr = 0.5\n[initial]\ntheta2 = 3.6\n\
         [control]\nmode = \"lqr\"\n[control.setpoint]\ntheta2 = 3.141592653589793\n",
    )
    .unwrap();
    let mut session = Session::from_scenario(&scenario).unwrap();
    session.run_to(0.5, 60.0);
    let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e}"));
    let mut off = Offscreen::new(gpu, WIDTH, HEIGHT).unwrap();
    // The body's blue mass and green chassis (the sky and the floor are greys and pale blue).
    let body = |frame: &Frame| {
        frame
            .rgba
            .chunks(4)
            .filter(|p| {
                let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
                (b > r + 80 && b > g + 40) || (g > r + 40 && g > b + 15)
            })
            .count()
    };
    let shown = body(&off.render_scene(&session.scene()).unwrap());
    let yaw = session.camera().yaw;
    session.orbit(-yaw, 0.0);
    let side = body(&off.render_scene(&session.scene()).unwrap());
    assert!(
        shown >= 20 && side * 10 < shown,
        "body pixels: {shown} in the opening view, {side} from the side"
    );
}

fn cli(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn temp(name: &str) -> PathBuf {
    let dir = root().join("target/image-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn snapshot_cli_writes_a_non_blank_png_of_the_requested_size() {
    let out = temp("snapshot.png");
    let (code, err) = cli(&[
        "snapshot",
        "drone",
        "--control",
        "lqr",
        "--t",
        "1",
        "--width",
        "200",
        "--height",
        "150",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (200, 150));
    let frame = Frame { width: 200, height: 150, rgba: img.into_raw() };
    assert!(distinct_colors(&frame) > 100);
}

#[test]
fn snapshot_with_the_ui_shows_the_panels() {
    let out = temp("snapshot-ui.png");
    let (code, err) = cli(&[
        "snapshot",
        "robot",
        "--t",
        "0.5",
        "--ui",
        "--width",
        "1024",
        "--height",
        "640",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (1024, 640));
    // The left panel holds text (dark pixels on the light panel); the scene is right of it.
    let dark = (0..300)
        .flat_map(|x| (80..400).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y)[0] < 110)
        .count();
    assert!(dark > 500, "no text in the left panel ({dark} dark pixels)");
    let frame = Frame { width: 1024, height: 640, rgba: img.into_raw() };
    assert!(distinct_colors(&frame) > 200);
}

#[test]
fn record_writes_exactly_duration_times_fps_frames() {
    let gif = temp("record.gif");
    let (code, err) = cli(&[
        "record",
        "pendulum",
        "--duration",
        "0.5",
        "--fps",
        "10",
        "--width",
        "96",
        "--height",
        "64",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    use image::AnimationDecoder as _;
    let decoder =
        image::codecs::gif::GifDecoder::new(std::io::BufReader::new(std::fs::File::open(&gif).unwrap()))
            .unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 5);
    assert!(frames.iter().all(|f| f.buffer().dimensions() == (96, 64)));
    // Frames differ: the pendulum moves.
    assert_ne!(frames[0].buffer().as_raw(), frames[4].buffer().as_raw());

    let apng = temp("record.png");
    let (code, err) = cli(&[
        "record",
        "robot",
        "--duration",
        "0.4",
        "--fps",
        "10",
        "--width",
        "64",
        "--height",
        "48",
        "--out",
        apng.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&apng).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (64, 48));
    assert_eq!(info.animation_control.unwrap().num_frames, 4);

    let pattern = temp("seq/f%03d.png");
    let (code, err) = cli(&[
        "record",
        "drone",
        "--duration",
        "0.3",
        "--fps",
        "10",
        "--width",
        "32",
        "--height",
        "24",
        "--out",
        pattern.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for i in 0..3 {
        let f = temp(&format!("seq/f{i:03}.png"));
        assert_eq!(image::open(&f).unwrap().to_rgba8().dimensions(), (32, 24), "{}", f.display());
    }
    assert!(!Path::new(&temp("seq/f003.png")).exists());
}

#[test]
fn image_commands_reject_bad_input_with_exit_2() {
    for (args, needle) in [
        (vec!["snapshot", "robot", "--out", "x.png"], "--t SECONDS is required"),
        (vec!["snapshot", "robot", "--t", "1", "--out", "x.jpg"], ".png"),
        (vec!["snapshot", "robot", "--t", "1", "--width", "0", "--out", "x.png"], "--width"),
        (
            vec!["record", "robot", "--duration", "0.25", "--fps", "10", "--out", "x.gif"],
            "whole number of frames",
        ),
        (vec!["record", "robot", "--duration", "1", "--fps", "1000", "--out", "x.gif"], "--fps"),
        (vec!["record", "robot", "--duration", "1", "--out", "x.bmp"], ".gif"),
    ] {
        let (code, err) = cli(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{err}");
    }
}

/// A scenario's `[view]` and `[map]` (what a link from the page holds) give the picture the
/// flags give: the analysis panel, the ghost, the root locus and the map.
#[test]
fn snapshot_reads_the_views_a_scenario_asks_for() {
    let setup = "system = \"robot\"\n[control]\nmode = \"lqr\"\nu_max = 5\n";
    let with_views = temp("views.toml");
    std::fs::write(
        &with_views,
        format!("{setup}[map]\ncells = 8\non = true\n[view]\nghost = true\nlocus = \"q2\"\n"),
    )
    .unwrap();
    let bare = temp("bare.toml");
    std::fs::write(&bare, format!("{setup}[map]\ncells = 8\n")).unwrap();
    let shot = |name: &str, scenario: &Path, flags: &[&str]| {
        let out = temp(name);
        let mut args = vec!["snapshot", "--scenario", scenario.to_str().unwrap(), "--t", "0.5"];
        args.extend_from_slice(&["--width", "800", "--height", "500", "--out", out.to_str().unwrap()]);
        args.extend_from_slice(flags);
        let (code, err) = cli(&args);
        assert_eq!(code, 0, "{err}");
        (image::open(&out).unwrap().to_rgba8(), err)
    };
    let (from_scenario, _) = shot("views-scenario.png", &with_views, &["--ui"]);
    let (from_flags, _) =
        shot("views-flags.png", &bare, &["--ui", "--analysis", "--ghost", "--locus", "q2", "--map"]);
    let (plain, _) = shot("views-plain.png", &bare, &["--ui"]);
    assert!(from_scenario == from_flags, "the scenario's views and the flags' give different pictures");
    assert!(from_scenario != plain, "the scenario's views were not drawn");

    // Without --ui only the ghost is the scene's; the panel is named as not drawn.
    let (scene, note) = shot("views-scene.png", &with_views, &[]);
    let (ghost, _) = shot("views-ghost.png", &bare, &["--ghost"]);
    assert!(scene == ghost, "the scenario's ghost is not drawn in the scene");
    assert!(note.contains("analysis panel and its map, which is drawn with --ui only"), "{note}");
}
