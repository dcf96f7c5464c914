//! `snapshot` and `record`: simulate, render offscreen, write PNG / GIF / APNG / PNG sequence.

use std::path::{Path, PathBuf};

use super::args::{ImageArgs, RecordArgs, RunArgs, SnapshotArgs, parse_opt};
use super::failure::Failure;
use crate::dynamics::design::Weight;
use crate::dynamics::format::fmt_num;
use crate::lab::{Lab, Session};
use crate::offscreen::{Frame, Gpu, Offscreen};
use crate::scenario::Scenario;
use crate::ui::{App, UiState};

/// Frames per second of simulated time for the trail and propeller memory, as the app draws.
const VISUAL_FPS: f64 = 60.0;

fn bad(msg: impl Into<String>) -> Failure {
    Failure::BadInput(msg.into())
}

fn size(image: &ImageArgs, default: (u32, u32)) -> Result<(u32, u32), Failure> {
    let read = |flag: &str, v: &Option<String>, d: u32| -> Result<u32, Failure> {
        match parse_opt(flag, v)? {
            None => Ok(d),
            Some(x) if x.fract() == 0.0 && (1.0..=8192.0).contains(&x) => Ok(x as u32),
            Some(x) => {
                Err(bad(format!("{flag} must be a whole number of pixels in [1, 8192], got {}", fmt_num(x))))
            }
        }
    };
    Ok((read("--width", &image.width, default.0)?, read("--height", &image.height, default.1)?))
}

/// The session to render: setup from the flags and scenario, the camera and the app's views
/// (`[map]`, `[view]`) from the scenario, and the flags' views on top of those (a flag turns a
/// view on or names the locus; it cannot turn off one the scenario asks for).
fn session(run: &RunArgs, image: &ImageArgs) -> Result<(Session, Option<Scenario>, bool), Failure> {
    let (setup, scenario) = run.setup()?;
    setup.check_step()?;
    let asked = scenario.as_ref().map(|s| s.view.clone()).unwrap_or_default();
    let map_asked = scenario.as_ref().and_then(|s| s.map.clone());
    let scenario_analysis = asked.analysis || map_asked.as_ref().is_some_and(|m| m.on);
    if image.analysis && !image.ui {
        return Err(bad("--analysis shows a panel of the app: it needs --ui"));
    }
    let analysis = image.analysis || (image.ui && scenario_analysis);
    if !image.ui && scenario_analysis {
        // Not an error: the same scenario makes pictures of the scene alone as well.
        eprintln!(
            "note: the scenario asks for the analysis panel{}, which is drawn with --ui only",
            if map_asked.as_ref().is_some_and(|m| m.on) { " and its map" } else { "" }
        );
    }
    if image.locus.is_some() && !analysis {
        return Err(bad(
            "--locus draws on the analysis panel's pole map: it needs --ui --analysis (or a scenario with [view] analysis = true)",
        ));
    }
    let locus = match image.locus.as_deref() {
        Some(w) => Some(Weight::parse(setup.spec(), w)?),
        None => asked.locus,
    };
    if locus.is_some() && setup.control.mode != crate::dynamics::ControlMode::Lqr {
        return Err(bad("--locus sweeps an LQR weight: it needs --control lqr"));
    }
    if image.map && !analysis {
        return Err(bad("--map draws on the analysis panel's phase portrait: it needs --ui --analysis"));
    }
    // The map is computed only where it is drawn: with --ui.
    let map = map_asked.map(|m| crate::scenario::MapView { on: image.ui && (m.on || image.map), ..m });
    let camera = scenario.as_ref().and_then(|s| s.camera);
    let mut session = Session::from_scenario(&Scenario {
        setup,
        camera,
        time: Default::default(),
        map,
        view: crate::scenario::AppView { ghost: image.ghost || asked.ghost, locus, analysis, ..asked },
    })
    .map_err(bad)?;
    if let Some(e) = session.error() {
        return Err(bad(e.to_string()));
    }
    if image.map {
        session.set_map_on(true);
    }
    if session.map_on() {
        session.work_on_map(&mut || true);
        if let Some(e) = &session.map().error {
            return Err(bad(format!("no map: {e}")));
        }
    }
    Ok((session, scenario, analysis))
}

/// Adds the kicks of `--kick NAME=IMPULSE@T` to the session's (a scenario's own come first).
fn add_kicks(session: &mut Session, image: &ImageArgs) -> Result<(), Failure> {
    let mut kicks = session.setup().control.kicks.clone();
    kicks.extend(crate::cli::args::parse_kicks(session.system(), &image.kick)?);
    session.set_kicks(kicks).map_err(bad)
}

fn offscreen(w: u32, h: u32) -> Result<Offscreen, Failure> {
    let gpu = Gpu::new().map_err(Failure::Runtime)?;
    Offscreen::new(gpu, w, h).map_err(bad)
}

/// The app as the page shows it, paused on a session, for `--ui` pictures.
struct AppPicture {
    ctx: egui::Context,
    app: App,
}

impl AppPicture {
    fn new(backend: crate::render::Backend, session: &Session) -> Self {
        let ctx = egui::Context::default();
        crate::ui::install_fonts(&ctx);
        // The page's look (egui follows the system theme there; light on a fresh browser).
        ctx.set_theme(egui::Theme::Light);
        Self { ctx, app: App::new(Lab::showing(session.clone()), UiState::new(backend, true)) }
    }

    fn with_analysis(mut self, analysis: bool) -> Self {
        self.app.ui.set_analysis(analysis);
        self
    }
}

/// Renders the session's current state, with or without the app's panels.
fn render(
    off: &mut Offscreen,
    session: &Session,
    image: &ImageArgs,
    analysis: bool,
    picture: &mut Option<AppPicture>,
) -> Result<Frame, Failure> {
    if image.ui {
        let backend = off.gpu.backend();
        let AppPicture { ctx, app } =
            picture.get_or_insert_with(|| AppPicture::new(backend, session).with_analysis(analysis));
        app.lab = Lab::showing(session.clone());
        return off.render_ui(ctx, |ui| app.show(ui)).map_err(Failure::Runtime);
    }
    off.render_scene(&session.scene()).map_err(Failure::Runtime)
}

fn check_halted(session: &Session) -> Result<(), Failure> {
    match session.halted() {
        Some(msg) => Err(Failure::Runtime(msg.to_string())),
        None => Ok(()),
    }
}

fn write_png(path: &Path, frame: &Frame) -> Result<(), Failure> {
    let image = frame.to_image().ok_or_else(|| Failure::Runtime("bad frame size".into()))?;
    image.save(path).map_err(|e| Failure::Runtime(format!("cannot write '{}': {e}", path.display())))
}

pub fn snapshot(args: &SnapshotArgs) -> Result<(), Failure> {
    if !has_extension(&args.out, &["png"]) {
        return Err(bad(format!("--out must name a .png file, got '{}'", args.out.display())));
    }
    super::failure::check_out_file(&args.out)?;
    let (mut session, scenario, analysis) = session(&args.run, &args.image)?;
    let t = parse_opt("--t", &args.t)?
        .or(scenario.as_ref().and_then(|s| s.time.t))
        .ok_or_else(|| bad("--t SECONDS is required (the simulated time of the frame)"))?;
    if !(t.is_finite() && (0.0..=1e5).contains(&t)) {
        return Err(bad(format!("--t must be in [0, 1e5] s, got {}", fmt_num(t))));
    }
    let (w, h) = size(&args.image, if args.image.ui { (1280, 800) } else { (800, 600) })?;
    add_kicks(&mut session, &args.image)?;
    session.run_to(t, VISUAL_FPS);
    check_halted(&session)?;
    let mut off = offscreen(w, h)?;
    let frame = render(&mut off, &session, &args.image, analysis, &mut None)?;
    write_png(&args.out, &frame)?;
    eprintln!("wrote {} ({w} x {h}, t = {} s, {})", args.out.display(), fmt_num(t), off.gpu.describe());
    Ok(())
}

pub(super) fn has_extension(path: &Path, allowed: &[&str]) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| allowed.iter().any(|a| a.eq_ignore_ascii_case(e)))
}

/// Where the frames go.
enum Sink {
    Gif(PathBuf),
    Apng(PathBuf),
    /// A printf-style `%0Nd` pattern or a directory (frames `frame-00000.png` in it).
    Sequence(Box<dyn Fn(usize) -> PathBuf>),
}

fn sink(out: &Path) -> Result<Sink, Failure> {
    let text = out.to_string_lossy().to_string();
    if let Some(start) = text.find('%') {
        let rest = &text[start + 1..];
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        if rest[digits.len()..].starts_with('d') {
            let width: usize = digits.trim_start_matches('0').parse().unwrap_or(1);
            let (head, tail) = (text[..start].to_string(), rest[digits.len() + 1..].to_string());
            // The frames are PNGs: a pattern that names another kind of file (or none) would
            // fail at its first frame, after the run.
            if !tail.to_ascii_lowercase().ends_with(".png") {
                return Err(bad(format!(
                    "--out '{text}': a pattern of frames must end in .png (as frames/f%04d.png)"
                )));
            }
            return Ok(Sink::Sequence(Box::new(move |i| PathBuf::from(format!("{head}{i:0width$}{tail}")))));
        }
    }
    if has_extension(out, &["gif"]) {
        super::failure::check_out_file(out)?;
        return Ok(Sink::Gif(out.to_path_buf()));
    }
    if has_extension(out, &["png", "apng"]) {
        super::failure::check_out_file(out)?;
        return Ok(Sink::Apng(out.to_path_buf()));
    }
    if out.extension().is_none() {
        let dir = out.to_path_buf();
        return Ok(Sink::Sequence(Box::new(move |i| dir.join(format!("frame-{i:05}.png")))));
    }
    Err(bad(format!(
        "--out must be a .gif, a .png/.apng (animated PNG), a directory, or a pattern like frames/f%04d.png; got '{}'",
        out.display()
    )))
}

pub fn record(args: &RecordArgs) -> Result<(), Failure> {
    let out = sink(&args.out)?;
    let (mut session, scenario, analysis) = session(&args.run, &args.image)?;
    let duration = parse_opt("--duration", &args.duration)?
        .or(scenario.as_ref().and_then(|s| s.time.duration))
        .ok_or_else(|| bad("--duration S is required"))?;
    let fps = parse_opt("--fps", &args.fps)?.or(scenario.as_ref().and_then(|s| s.time.fps)).unwrap_or(25.0);
    if !(duration.is_finite() && duration > 0.0 && duration <= 3600.0) {
        return Err(bad(format!("--duration must be in (0, 3600] s, got {}", fmt_num(duration))));
    }
    if !(fps.is_finite() && fps > 0.0 && fps <= 240.0) {
        return Err(bad(format!("--fps must be in (0, 240], got {}", fmt_num(fps))));
    }
    let exact = duration * fps;
    let frames = exact.round();
    if frames < 1.0 || (exact - frames).abs() > 1e-6 * frames.max(1.0) {
        return Err(bad(format!(
            "--duration x --fps must be a whole number of frames, got {} x {} = {}",
            fmt_num(duration),
            fmt_num(fps),
            fmt_num(exact)
        )));
    }
    let frames = frames as usize;
    let (w, h) = size(&args.image, if args.image.ui { (1280, 800) } else { (480, 360) })?;
    if let Sink::Sequence(path) = &out
        && let Some(dir) = path(0).parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::Runtime(format!("cannot create '{}': {e}", dir.display())))?;
    }

    let mut off = offscreen(w, h)?;
    let progress = indicatif::ProgressBar::new(frames as u64);
    progress.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} frames, {elapsed} elapsed, ~{eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    add_kicks(&mut session, &args.image)?;
    let mut picture = None;
    let mut rendered = Vec::with_capacity(if matches!(out, Sink::Sequence(_)) { 0 } else { frames });
    for i in 0..frames {
        session.run_to(i as f64 / fps, VISUAL_FPS.max(fps));
        check_halted(&session)?;
        let frame = render(&mut off, &session, &args.image, analysis, &mut picture)?;
        match &out {
            Sink::Sequence(path) => write_png(&path(i), &frame)?,
            _ => rendered.push(frame),
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    match &out {
        Sink::Gif(path) => write_gif(path, &rendered, fps)?,
        Sink::Apng(path) => write_apng(path, &rendered, fps)?,
        Sink::Sequence(_) => {}
    }
    eprintln!(
        "wrote {} ({frames} frames of {w} x {h} at {} fps, {})",
        args.out.display(),
        fmt_num(fps),
        off.gpu.describe()
    );
    Ok(())
}

fn write_gif(path: &Path, frames: &[Frame], fps: f64) -> Result<(), Failure> {
    use image::codecs::gif::{GifEncoder, Repeat};
    let io = |e: std::io::Error| Failure::Runtime(format!("cannot write '{}': {e}", path.display()));
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    encoder.set_repeat(Repeat::Infinite).map_err(|e| Failure::Runtime(e.to_string()))?;
    // GIF delays are in hundredths of a second: accumulate the rounding so the total is right.
    let mut shown = 0u64;
    for (i, f) in frames.iter().enumerate() {
        let until = (((i + 1) as f64 / fps) * 100.0).round() as u64;
        let delay = (until - shown).max(1);
        shown += delay;
        let image = f.to_image().ok_or_else(|| Failure::Runtime("bad frame size".into()))?;
        let frame =
            image::Frame::from_parts(image, 0, 0, image::Delay::from_numer_denom_ms(delay as u32 * 10, 1));
        encoder.encode_frame(frame).map_err(|e| Failure::Runtime(format!("GIF encoding failed: {e}")))?;
    }
    Ok(())
}

fn write_apng(path: &Path, frames: &[Frame], fps: f64) -> Result<(), Failure> {
    let fail = |e: png::EncodingError| Failure::Runtime(format!("APNG encoding failed: {e}"));
    let file = std::fs::File::create(path)
        .map_err(|e| Failure::Runtime(format!("cannot write '{}': {e}", path.display())))?;
    let (w, h) = (frames[0].width, frames[0].height);
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_animated(frames.len() as u32, 0).map_err(fail)?;
    // Frame delay as a fraction: fps is usually a whole number.
    let (num, den) = if fps.fract() == 0.0 && fps <= 65535.0 {
        (1u16, fps as u16)
    } else {
        ((1000.0 / fps).round() as u16, 1000u16)
    };
    encoder.set_frame_delay(num, den).map_err(fail)?;
    let mut writer = encoder.write_header().map_err(fail)?;
    for f in frames {
        writer.write_image_data(&f.rgba).map_err(fail)?;
    }
    writer.finish().map_err(fail)
}

/// What `roa --format png` puts around the map.
pub struct RoaPicture {
    pub title: String,
    pub subtitle: String,
    pub x_label: String,
    pub y_label: String,
    pub equilibrium: Option<(f64, f64)>,
}

/// Writes a region-of-attraction map as a picture with its axes (the app's plot, offscreen).
pub fn roa_png(path: &Path, map: &crate::dynamics::roa::RoaMap, picture: &RoaPicture) -> Result<(), Failure> {
    if !has_extension(path, &["png"]) {
        return Err(bad(format!("--out must name a .png file, got '{}'", path.display())));
    }
    let (w, h) = (900, 760);
    let mut off = offscreen(w, h)?;
    let ctx = egui::Context::default();
    crate::ui::install_fonts(&ctx);
    ctx.set_theme(egui::Theme::Light);
    let figure = crate::ui::portrait::MapFigure {
        title: &picture.title,
        subtitle: &picture.subtitle,
        x_label: &picture.x_label,
        y_label: &picture.y_label,
        map,
        equilibrium: picture.equilibrium,
    };
    let frame = off
        .render_ui(&ctx, |ui| {
            egui::CentralPanel::default().show(ui, |ui| crate::ui::portrait::map_figure_ui(ui, &figure));
        })
        .map_err(Failure::Runtime)?;
    write_png(path, &frame)?;
    eprintln!("wrote {} ({w} x {h}, {})", path.display(), off.gpu.describe());
    Ok(())
}
