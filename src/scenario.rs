//! Scenario files: a TOML file that fully describes a setup (system, parameters, initial state,
//! input or controller, integrator), the camera and the times. `simulate`, `snapshot` and
//! `record` read them; the app loads them and copies its current setup as one. Unknown keys and
//! bad values are errors that name the key and say what is allowed.
//!
//! ```toml
//! system = "robot"
//! [parameters]
//! m2 = 3.5
//! [initial]
//! theta2 = 0.1
//! [control]
//! mode = "lqr"            # or "open-loop"
//! q = [1, 100, 1, 10]
//! r = [1]
//! u_max = 20
//! setpoint = { theta1 = 0 }
//! [control.input.tau]     # open loop: a number (constant) or a signal
//! waveform = "sine"       # constant | step | sine | square
//! offset = 0
//! amplitude = 0.5
//! frequency = 1
//! [control.sampling]     # the controller as a real one runs (omit for the ideal loop)
//! sample_rate = 100       # Hz, zero-order hold (omit: continuous)
//! delay = 1               # whole samples
//! gain_design = "discrete" # or "continuous" (the CARE gain at the sample rate)
//! measure = ["theta1", "theta2"]
//! noise = { theta2 = 0.002 }   # standard deviations, in the states' units
//! counts = { theta1 = 4096 }   # encoder counts per turn (angles)
//! seed = 7
//! observer = "kalman"     # or "none"
//! w = [1e-6, 1e-6, 1e-6, 1e-6] # Kalman process noise per state
//! v = [1e-4, 1e-4, 1e-6, 1e-6] # Kalman measurement noise per state (measured ones count)
//! design_params = { m2 = 3.5 } # design on these parameters (the others: the plant's)
//! [control.disturbance]  # a force from outside, separate from the control input
//! coordinate = "theta2"   # the system's forced coordinates (`systems` lists them)
//! waveform = "noise"      # constant | step | sine | square | noise
//! amplitude = 1           # N or N m
//! frequency = 20          # noise: a new value every 1 / frequency s
//! seed = 3
//! [[control.kick]]        # kicks: a generalized impulse over 10 ms (repeat the table)
//! coordinate = "theta2"   # a forced coordinate, as for the disturbance
//! impulse = 0.5           # N s or N m s
//! at = 2                  # when [s]
//! [integrator]
//! method = "rk4"         # or "dopri5"
//! dt = 0.001
//! [camera]
//! yaw = 0.5
//! pitch = 0.35
//! distance = 2.5
//! target = [0, 0, 0.3]
//! [map]                   # the app's phase portrait and the map behind it
//! x = "theta2"            # the states along the axes
//! y = "theta2_dot"
//! x_span = 0.6            # half-widths about the equilibrium
//! y_span = 3
//! cells = 32              # per axis, 2 to 64
//! horizon = 10            # s
//! x_tol = 0.01            # recovered: the x state within this at the horizon (its unit)
//! y_tol = 0.01            # and the y state within this (`tol = T` sets both)
//! on = true               # the map drawn (the panel open)
//! [view]                  # the app's: what else is shown, and how fast
//! analysis = true         # the analysis panel open
//! ghost = true            # the linear ghost beside the run
//! locus = "q2"            # the pole map's root locus of a weight (q1.., r1..)
//! speed = 0.5             # simulated seconds per second, 0.1 to 4
//! [time]
//! t_end = 10              # simulate
//! every = 0.01
//! t = 2                   # snapshot
//! duration = 4            # record
//! fps = 25
//! ```

use std::fmt::{self, Write as _};
use std::path::Path;

use glam::Vec3;
use serde::Deserialize;
use serde::de::{Deserializer, MapAccess, SeqAccess, Visitor};
use toml::Spanned;

use crate::dynamics::control::check_u_max;
use crate::dynamics::control::{Disturbance, Kick, MAX_KICKS};
use crate::dynamics::design::{LoopConfig, LoopSetting, MAX_COUNTS, MAX_DELAY, MAX_SEED, Weight};
use crate::dynamics::error::{Error, Result};
use crate::dynamics::format::fmt_num;
use crate::dynamics::roa::{MAX_CELLS, MapKey, MapSettings};
use crate::dynamics::spec::{QuantityKind, check_weights, lookup};
use crate::dynamics::{Setup, Signal, SystemKind};
use crate::render::camera::OrbitCamera;

/// Times a scenario may give; flags override them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimeSpec {
    /// `simulate` end time [s].
    pub t_end: Option<f64>,
    /// `simulate` sample interval [s].
    pub every: Option<f64>,
    /// `snapshot` time [s].
    pub t: Option<f64>,
    /// `record` length [s].
    pub duration: Option<f64>,
    /// `record` frame rate [1/s].
    pub fps: Option<f64>,
}

/// A scenario: a setup plus how to look at it and for how long.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub setup: Setup,
    /// `None`: the system's default view.
    pub camera: Option<OrbitCamera>,
    pub time: TimeSpec,
    /// The app's phase portrait and map; `None`: the system's default, not drawn.
    pub map: Option<MapView>,
    /// The app's other views and its speed (the default: none, at 1x).
    pub view: AppView,
}

/// The app's speed, simulated seconds per wall-clock second.
pub const SPEED_RANGE: std::ops::RangeInclusive<f64> = 0.1..=4.0;

/// What the app shows beside the run, and how fast it runs: a link to a root locus or a
/// ghost opens on it.
#[derive(Clone, Debug, PartialEq)]
pub struct AppView {
    /// The analysis panel is open (on a phone, its tab).
    pub analysis: bool,
    /// The linear ghost runs beside the model.
    pub ghost: bool,
    /// The pole map draws the root locus of this weight.
    pub locus: Option<Weight>,
    /// Simulated seconds per wall-clock second, in [`SPEED_RANGE`]; default 1.
    pub speed: f64,
}

impl Default for AppView {
    fn default() -> Self {
        Self { analysis: false, ghost: false, locus: None, speed: 1.0 }
    }
}

/// The app's phase portrait and region-of-attraction map: what it covers, and whether it is
/// drawn (the analysis panel then opens on it).
#[derive(Clone, Debug, PartialEq)]
pub struct MapView {
    pub settings: MapSettings,
    pub on: bool,
}

/// How many wrong keys [`Scenario::from_toml_lenient`] leaves out before it gives up on a link.
pub const LINK_LEFT_OUT_MAX: usize = 8;

/// Removes `key` (dotted, as errors name keys: `control.q.3`) from `table`: the value at the
/// deepest table on its path, so an element of an array takes the whole array with it.
/// Whether there was one to remove.
fn remove_key(table: &mut toml::Table, key: &str) -> bool {
    let parts: Vec<&str> = key.split('.').collect();
    let mut current = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let descend = !last && matches!(current.get(*part), Some(toml::Value::Table(_)));
        if !descend {
            return current.remove(*part).is_some();
        }
        match current.get_mut(*part) {
            Some(toml::Value::Table(inner)) => current = inner,
            _ => return false,
        }
    }
    false
}

fn err(key: &str, message: impl Into<String>) -> Error {
    Error::Scenario { key: key.to_string(), position: None, file: None, message: message.into() }
}

impl Scenario {
    /// A scenario with every default for `system`.
    pub fn new(system: SystemKind) -> Self {
        Self {
            setup: Setup::new(system),
            camera: None,
            time: TimeSpec::default(),
            map: None,
            view: AppView::default(),
        }
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("", format!("cannot read '{}': {e}", path.display())))?;
        Self::from_toml(&text).map_err(|e| match e {
            Error::Scenario { key, position, message, .. } => {
                Error::Scenario { key, position, file: Some(path.display().to_string()), message }
            }
            other => other,
        })
    }

    /// Reads a scenario: the structure with serde, then every value through the core's checks.
    /// Errors name the key, its line and column, and what is allowed.
    pub fn from_toml(text: &str) -> Result<Self> {
        Check { text }.file(parse_file(text)?)
    }

    /// Reads a scenario from a link, where a wrong key should not cost the rest: as
    /// [`Scenario::from_toml`], but a key that fails is left out (its value then the default)
    /// and the rest read again, up to [`LINK_LEFT_OUT_MAX`] keys; so is a key that leaves the
    /// controller without a design ([`Scenario::check_design`]). Returns the scenario, if any,
    /// and every key's error in order (a position only on the first: the others are found in
    /// the text without the keys before them). Nothing is read where the text is not TOML, a
    /// key is wrong that the others depend on (`system`), or more keys are wrong.
    pub fn from_toml_lenient(text: &str) -> (Option<Self>, Vec<Error>) {
        let mut errors = Vec::new();
        let mut table: Option<toml::Table> = None;
        let mut current = text.to_string();
        loop {
            let error = match Self::from_toml(&current).and_then(|s| s.check_design().map(|()| s)) {
                Ok(scenario) => return (Some(scenario), errors),
                Err(e) => e,
            };
            let key = match &error {
                Error::Scenario { key, .. } => key.clone(),
                _ => String::new(),
            };
            errors.push(match error {
                Error::Scenario { key, file, message, .. } if !errors.is_empty() => {
                    Error::Scenario { key, position: None, file, message }
                }
                other => other,
            });
            if key.is_empty() || key == "system" || errors.len() > LINK_LEFT_OUT_MAX {
                return (None, errors);
            }
            if table.is_none() {
                table = toml::from_str(text).ok();
            }
            let Some(t) = table.as_mut() else {
                return (None, errors);
            };
            if !remove_key(t, &key) {
                return (None, errors);
            }
            match toml::to_string(t) {
                Ok(text) => current = text,
                Err(_) => return (None, errors),
            }
        }
    }

    /// Whether the run can be built: every value may be within its range and the controller
    /// still have no design (weights that leave a mode unweighted or are too far apart,
    /// parameters the input cannot control, a filter without a solution). The error names the
    /// key to leave out for a run that can be built: the weights (`control.q` where it leaves
    /// a mode unweighted, else the one that is not the default), the observer's (what is
    /// measured where a mode that does not decay goes unseen, else the noise weights or the
    /// rate), or, where the plant itself cannot be controlled, `control.mode`.
    pub fn check_design(&self) -> Result<()> {
        let setup = &self.setup;
        let Err(e) = setup.build() else { return Ok(()) };
        let control = &setup.control;
        let defaults = Setup::new(setup.system).control;
        let key = if control.mode != crate::dynamics::ControlMode::Lqr || setup.loop_gain().is_ok() {
            // The gain has a design: the loop's observer has none.
            let (sampling, usual) = (&control.sampling, &defaults.sampling);
            let hidden = setup.linearize().is_ok_and(|lin| {
                !crate::dynamics::lqr::undetectable_modes(&lin.a, &sampling.measured()).is_empty()
            });
            if hidden && sampling.measure != usual.measure {
                "control.sampling.measure"
            } else if sampling.w != usual.w {
                "control.sampling.w"
            } else if sampling.v != usual.v {
                "control.sampling.v"
            } else if sampling.sample_rate != usual.sample_rate {
                "control.sampling.sample_rate"
            } else {
                "control.sampling"
            }
        } else {
            let unweighted = setup
                .linearize()
                .is_ok_and(|lin| !crate::dynamics::lqr::unweighted_modes(&lin.a, &control.q).is_empty());
            if unweighted && control.q != defaults.q {
                "control.q"
            } else if control.r != defaults.r {
                "control.r"
            } else if control.q != defaults.q {
                "control.q"
            } else if control.sampling != defaults.sampling {
                "control.sampling"
            } else {
                "control.mode"
            }
        };
        Err(err(key, e.to_string()))
    }

    /// The scenario as TOML. Every value is written in full, with Rust's shortest round-trip
    /// float format, so loading the text gives back exactly this scenario.
    pub fn to_toml(&self) -> String {
        let setup = &self.setup;
        let spec = setup.spec();
        let mut s = String::new();
        let num = |v: f64| format!("{v:?}");
        let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", "));
        let _ = writeln!(s, "system = \"{}\"", spec.name);
        let _ = writeln!(s, "\n[parameters]");
        for (q, v) in spec.parameters.iter().zip(&setup.params) {
            let _ = writeln!(s, "{} = {}", q.name, num(*v));
        }
        let _ = writeln!(s, "\n[initial]");
        for (q, v) in spec.states.iter().zip(setup.initial_state()) {
            let _ = writeln!(s, "{} = {}", q.name, num(v));
        }
        let c = &setup.control;
        let _ = writeln!(s, "\n[control]");
        let _ = writeln!(s, "mode = \"{}\"", c.mode.as_str());
        if !spec.inputs.is_empty() {
            let _ = writeln!(s, "q = {}", list(&c.q));
            let _ = writeln!(s, "r = {}", list(&c.r));
        }
        if let Some(u_max) = c.u_max {
            let _ = writeln!(s, "u_max = {}", num(u_max));
        }
        if !spec.setpoints.is_empty() {
            let items: Vec<String> = spec
                .setpoints
                .iter()
                .zip(&c.setpoint)
                .map(|(q, v)| format!("{} = {}", q.name, num(*v)))
                .collect();
            let _ = writeln!(s, "setpoint = {{ {} }}", items.join(", "));
        }
        let signal_lines = |s: &mut String, sig: &Signal| {
            let _ = writeln!(s, "waveform = \"{}\"", sig.waveform.as_str());
            let _ = writeln!(s, "offset = {}", num(sig.offset));
            let _ = writeln!(s, "amplitude = {}", num(sig.amplitude));
            let _ = writeln!(s, "frequency = {}", num(sig.frequency));
            let _ = writeln!(s, "delay = {}", num(sig.delay));
            let _ = writeln!(s, "seed = {}", sig.seed);
        };
        for (q, signal) in spec.inputs.iter().zip(&c.signals) {
            if let Some(sig) = signal {
                let _ = writeln!(s, "\n[control.input.{}]", q.name);
                signal_lines(&mut s, sig);
            }
        }
        if let Some(d) = &c.disturbance {
            let _ = writeln!(s, "\n[control.disturbance]");
            let _ = writeln!(s, "coordinate = \"{}\"", setup.system.forced()[d.coordinate].name);
            signal_lines(&mut s, &d.signal);
        }
        for k in &c.kicks {
            let _ = writeln!(s, "\n[[control.kick]]");
            let _ = writeln!(s, "coordinate = \"{}\"", setup.system.forced()[k.coordinate].name);
            let _ = writeln!(s, "impulse = {}", num(k.impulse));
            let _ = writeln!(s, "at = {}", num(k.at));
        }
        let sampling = &c.sampling;
        if *sampling != LoopConfig::new(spec) {
            let _ = writeln!(s, "\n[control.sampling]");
            if let Some(rate) = sampling.sample_rate {
                let _ = writeln!(s, "sample_rate = {}", num(rate));
            }
            let _ = writeln!(s, "delay = {}", sampling.delay);
            let _ = writeln!(s, "gain_design = \"{}\"", sampling.gain_design.as_str());
            let measured: Vec<String> =
                sampling.measured().iter().map(|&i| format!("\"{}\"", spec.states[i].name)).collect();
            let _ = writeln!(s, "measure = [{}]", measured.join(", "));
            let named = |values: &[String]| -> String {
                let items: Vec<String> = spec
                    .states
                    .iter()
                    .zip(values)
                    .filter(|(_, v)| !v.is_empty())
                    .map(|(q, v)| format!("{} = {v}", q.name))
                    .collect();
                format!("{{ {} }}", items.join(", "))
            };
            let noise: Vec<String> =
                sampling.noise.iter().map(|v| if *v == 0.0 { String::new() } else { num(*v) }).collect();
            let _ = writeln!(s, "noise = {}", named(&noise));
            let counts: Vec<String> =
                sampling.counts.iter().map(|c| if *c == 0 { String::new() } else { c.to_string() }).collect();
            let _ = writeln!(s, "counts = {}", named(&counts));
            let _ = writeln!(s, "seed = {}", sampling.seed);
            let _ = writeln!(s, "observer = \"{}\"", sampling.observer.as_str());
            let _ = writeln!(s, "w = {}", list(&sampling.w));
            let _ = writeln!(s, "v = {}", list(&sampling.v));
            if let Some(p) = &sampling.design_params {
                let items: Vec<String> =
                    spec.parameters.iter().zip(p).map(|(q, v)| format!("{} = {}", q.name, num(*v))).collect();
                let _ = writeln!(s, "design_params = {{ {} }}", items.join(", "));
            }
        }
        let i = setup.integrator;
        let _ = writeln!(s, "\n[integrator]");
        let _ = writeln!(s, "method = \"{}\"", i.method.as_str());
        let _ = writeln!(s, "dt = {}", num(i.dt));
        let _ = writeln!(s, "rtol = {}", num(i.rtol));
        let _ = writeln!(s, "atol = {}", num(i.atol));
        if let Some(cam) = &self.camera {
            let _ = writeln!(s, "\n[camera]");
            // f32's own shortest form ("0.18", not 0.18000000715255737): read back as f64 and
            // rounded to f32, it gives the same bits.
            let _ = writeln!(s, "yaw = {:?}", cam.yaw);
            let _ = writeln!(s, "pitch = {:?}", cam.pitch);
            let _ = writeln!(s, "distance = {:?}", cam.distance);
            let _ = writeln!(s, "fov_y = {:?}", cam.fov_y);
            let t = cam.target;
            let _ = writeln!(s, "target = [{:?}, {:?}, {:?}]", t.x, t.y, t.z);
        }
        if let Some(view) = &self.map {
            let m = &view.settings;
            let _ = writeln!(s, "\n[map]");
            let _ = writeln!(s, "x = \"{}\"", spec.states[m.x].name);
            let _ = writeln!(s, "y = \"{}\"", spec.states[m.y].name);
            let _ = writeln!(s, "x_span = {}", num(m.x_span));
            let _ = writeln!(s, "y_span = {}", num(m.y_span));
            let _ = writeln!(s, "cells = {}", m.cells);
            let _ = writeln!(s, "horizon = {}", num(m.horizon));
            let _ = writeln!(s, "x_tol = {}", num(m.x_tol));
            let _ = writeln!(s, "y_tol = {}", num(m.y_tol));
            let _ = writeln!(s, "on = {}", view.on);
        }
        let v = &self.view;
        if *v != AppView::default() {
            let _ = writeln!(s, "\n[view]");
            let _ = writeln!(s, "analysis = {}", v.analysis);
            let _ = writeln!(s, "ghost = {}", v.ghost);
            if let Some(w) = v.locus {
                let _ = writeln!(s, "locus = \"{}\"", w.name());
            }
            let _ = writeln!(s, "speed = {}", num(v.speed));
        }
        let t = &self.time;
        let times =
            [("t_end", t.t_end), ("every", t.every), ("t", t.t), ("duration", t.duration), ("fps", t.fps)];
        if times.iter().any(|(_, v)| v.is_some()) {
            let _ = writeln!(s, "\n[time]");
            for (name, v) in times {
                if let Some(v) = v {
                    let _ = writeln!(s, "{name} = {}", num(v));
                }
            }
        }
        s
    }
}

// ---- Reading: serde gives the structure (unknown keys and wrong types are its errors), then
// one validation pass sends every value through the core's own checks.

/// A visitor's methods for a number as TOML writes it (integer or float), mapped by `$wrap`.
macro_rules! visit_numbers {
    ($wrap:expr) => {
        fn visit_f64<E>(self, v: f64) -> std::result::Result<Self::Value, E> {
            Ok($wrap(v))
        }
        fn visit_i64<E>(self, v: i64) -> std::result::Result<Self::Value, E> {
            Ok($wrap(v as f64))
        }
        fn visit_u64<E>(self, v: u64) -> std::result::Result<Self::Value, E> {
            Ok($wrap(v as f64))
        }
    };
}

/// A number as TOML writes it (integer or float).
#[derive(Clone, Copy, Debug)]
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl Visitor<'_> for Visit {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }
            visit_numbers!(Number);
        }
        d.deserialize_any(Visit)
    }
}

/// An array of numbers.
#[derive(Clone, Debug)]
struct Numbers(Vec<f64>);

impl<'de> Deserialize<'de> for Numbers {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> Visitor<'de> for Visit {
            type Value = Numbers;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an array of numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Numbers, A::Error> {
                let mut out = Vec::new();
                while let Some(Number(v)) = seq.next_element()? {
                    out.push(v);
                }
                Ok(Numbers(out))
            }
        }
        d.deserialize_any(Visit)
    }
}

/// A table of named values, in the file's order (names are checked against the declarations
/// in the validation pass, which knows the system).
#[derive(Debug)]
struct Table<V>(Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Table<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Visit<V> {
            type Value = Table<V>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Table<V>, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    out.push(entry);
                }
                Ok(Table(out))
            }
        }
        d.deserialize_map(Visit(std::marker::PhantomData))
    }
}

/// `[control.input]`: a number (a constant input) or a signal table.
#[derive(Debug)]
enum InputFile {
    Constant(f64),
    Signal(SignalFile),
}

impl<'de> Deserialize<'de> for InputFile {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> Visitor<'de> for Visit {
            type Value = InputFile;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number, or a table with waveform, offset, amplitude, frequency, delay")
            }
            visit_numbers!(InputFile::Constant);
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<InputFile, A::Error> {
                SignalFile::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(InputFile::Signal)
            }
        }
        d.deserialize_any(Visit)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    system: Option<Spanned<String>>,
    parameters: Option<Table<Spanned<Number>>>,
    initial: Option<Table<Spanned<Number>>>,
    control: Option<ControlFile>,
    integrator: Option<IntegratorFile>,
    camera: Option<Spanned<CameraFile>>,
    time: Option<TimeFile>,
    map: Option<Spanned<MapFile>>,
    view: Option<ViewFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ViewFile {
    analysis: Option<bool>,
    ghost: Option<bool>,
    locus: Option<Spanned<String>>,
    speed: Option<Spanned<Number>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    x: Option<Spanned<String>>,
    y: Option<Spanned<String>>,
    x_span: Option<Spanned<Number>>,
    y_span: Option<Spanned<Number>>,
    cells: Option<Spanned<Number>>,
    horizon: Option<Spanned<Number>>,
    /// Both tolerances at once (what a link wrote before each axis had its own).
    tol: Option<Spanned<Number>>,
    x_tol: Option<Spanned<Number>>,
    y_tol: Option<Spanned<Number>>,
    on: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControlFile {
    mode: Option<Spanned<String>>,
    q: Option<Spanned<Numbers>>,
    r: Option<Spanned<Numbers>>,
    u_max: Option<Spanned<Number>>,
    setpoint: Option<Table<Spanned<Number>>>,
    input: Option<Table<Spanned<InputFile>>>,
    sampling: Option<SamplingFile>,
    disturbance: Option<Spanned<DisturbanceFile>>,
    kick: Option<Spanned<Vec<Spanned<KickFile>>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KickFile {
    coordinate: Spanned<String>,
    impulse: Number,
    at: Number,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SamplingFile {
    sample_rate: Option<Spanned<Number>>,
    delay: Option<Spanned<Number>>,
    gain_design: Option<Spanned<String>>,
    measure: Option<Spanned<Vec<String>>>,
    noise: Option<Table<Spanned<Number>>>,
    counts: Option<Table<Spanned<Number>>>,
    seed: Option<Spanned<Number>>,
    observer: Option<Spanned<String>>,
    w: Option<Spanned<Numbers>>,
    v: Option<Spanned<Numbers>>,
    design_params: Option<Spanned<Table<Spanned<Number>>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SignalFile {
    waveform: Option<Spanned<String>>,
    offset: Option<Number>,
    amplitude: Option<Number>,
    frequency: Option<Number>,
    delay: Option<Number>,
    seed: Option<Spanned<Number>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DisturbanceFile {
    coordinate: Spanned<String>,
    waveform: Option<Spanned<String>>,
    offset: Option<Number>,
    amplitude: Option<Number>,
    frequency: Option<Number>,
    delay: Option<Number>,
    seed: Option<Spanned<Number>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IntegratorFile {
    method: Option<Spanned<String>>,
    dt: Option<Spanned<Number>>,
    rtol: Option<Spanned<Number>>,
    atol: Option<Spanned<Number>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeFile {
    t_end: Option<Spanned<Number>>,
    every: Option<Spanned<Number>>,
    t: Option<Spanned<Number>>,
    duration: Option<Spanned<Number>>,
    fps: Option<Spanned<Number>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    yaw: Option<Number>,
    pitch: Option<Number>,
    distance: Option<Number>,
    fov_y: Option<Number>,
    target: Option<Spanned<Numbers>>,
}

/// Line and column (from 1) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// serde's "unknown field `x`, expected one of `a`, `b`" in this file's words.
fn unknown_key_message(message: &str) -> Option<(String, String)> {
    let rest = message.strip_prefix("unknown field `")?;
    let (name, rest) = rest.split_once('`')?;
    let allowed: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    let allowed = if allowed.is_empty() { "none".to_string() } else { allowed.join(", ") };
    Some((name.to_string(), format!("unknown key; allowed here: {allowed}")))
}

/// The key path of a serde error, without serde_spanned's internal keys.
fn key_path(path: &serde_path_to_error::Path) -> String {
    let keys: Vec<String> = path
        .iter()
        .filter_map(|segment| match segment {
            serde_path_to_error::Segment::Map { key } if !key.starts_with("$__serde_spanned") => {
                Some(key.clone())
            }
            serde_path_to_error::Segment::Seq { index } => Some(index.to_string()),
            _ => None,
        })
        .collect();
    keys.join(".")
}

/// Reads the structure of a scenario file.
fn parse_file(text: &str) -> Result<File> {
    let position = |span: Option<std::ops::Range<usize>>| span.map(|s| line_column(text, s.start));
    let deserializer = toml::de::Deserializer::parse(text).map_err(|e| Error::Scenario {
        key: String::new(),
        position: position(e.span()),
        file: None,
        message: format!("not valid TOML: {}", e.message().trim()),
    })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let mut key = key_path(e.path());
        let inner = e.into_inner();
        let mut message = inner.message().trim().to_string();
        if let Some((name, unknown)) = unknown_key_message(&message) {
            // The path may stop at the table that holds the unknown key.
            if !key.ends_with(&name) {
                key = if key.is_empty() { name } else { format!("{key}.{name}") };
            }
            message = unknown;
        }
        Error::Scenario { key, position: position(inner.span()), file: None, message }
    })
}

/// The validation pass: every value through the core's checks, each error at its key.
struct Check<'a> {
    text: &'a str,
}

impl Check<'_> {
    /// A message about the value at `key`, placed at `span`.
    fn message_at(&self, key: &str, span: std::ops::Range<usize>, message: String) -> Error {
        let position = Some(line_column(self.text, span.start));
        Error::Scenario { key: key.to_string(), position, file: None, message }
    }

    /// Re-labels a core error with the key and place it came from.
    fn at(&self, key: &str, span: std::ops::Range<usize>, e: Error) -> Error {
        match e {
            Error::Scenario { .. } => e,
            other => self.message_at(key, span, other.to_string()),
        }
    }

    fn file(&self, file: File) -> Result<Scenario> {
        let Some(system) = file.system else {
            return Err(err("system", "missing; give one of pulleys, pendulum, drone, robot"));
        };
        let kind =
            SystemKind::from_name(system.get_ref()).map_err(|e| self.at("system", system.span(), e))?;
        let mut scenario = Scenario::new(kind);
        let setup = &mut scenario.setup;
        for (name, v) in file.parameters.map(|t| t.0).unwrap_or_default() {
            let key = format!("parameters.{name}");
            setup.set_param(&name, v.get_ref().0).map_err(|e| self.at(&key, v.span(), e))?;
        }
        for (name, v) in file.initial.map(|t| t.0).unwrap_or_default() {
            let key = format!("initial.{name}");
            setup.set_init(&name, v.get_ref().0).map_err(|e| self.at(&key, v.span(), e))?;
        }
        if let Some(control) = file.control {
            self.control(setup, control)?;
        }
        if let Some(integrator) = file.integrator {
            self.integrator(setup, integrator)?;
        }
        if let Some(camera) = file.camera {
            scenario.camera = Some(self.camera(camera)?);
        }
        if let Some(time) = file.time {
            scenario.time = self.time(time)?;
        }
        if let Some(map) = file.map {
            scenario.map = Some(self.map(&scenario.setup, map)?);
        }
        if let Some(view) = file.view {
            scenario.view = self.view(&scenario.setup, view)?;
        }
        Ok(scenario)
    }

    fn control(&self, setup: &mut Setup, c: ControlFile) -> Result<()> {
        let spec = setup.spec();
        if let Some(mode) = c.mode {
            setup.control.mode =
                mode.get_ref().parse().map_err(|e| self.at("control.mode", mode.span(), e))?;
        }
        // Each weight list is checked against the other as it stands (the defaults until given).
        if let Some(q) = c.q {
            check_weights(spec, &q.get_ref().0, &setup.control.r)
                .map_err(|e| self.at("control.q", q.span(), e))?;
            setup.control.q = q.into_inner().0;
        }
        if let Some(r) = c.r {
            check_weights(spec, &setup.control.q, &r.get_ref().0)
                .map_err(|e| self.at("control.r", r.span(), e))?;
            setup.control.r = r.into_inner().0;
        }
        if let Some(u_max) = c.u_max {
            let value = u_max.get_ref().0;
            check_u_max(value).map_err(|e| self.at("control.u_max", u_max.span(), e))?;
            setup.control.u_max = Some(value);
        }
        for (name, v) in c.setpoint.map(|t| t.0).unwrap_or_default() {
            let key = format!("control.setpoint.{name}");
            setup.set_setpoint(&name, v.get_ref().0).map_err(|e| self.at(&key, v.span(), e))?;
        }
        for (name, v) in c.input.map(|t| t.0).unwrap_or_default() {
            let key = format!("control.input.{name}");
            let span = v.span();
            match v.into_inner() {
                InputFile::Constant(value) => {
                    setup.set_input(&name, value).map_err(|e| self.at(&key, span, e))?
                }
                InputFile::Signal(fields) => {
                    let index = lookup(spec, QuantityKind::Input, &name)
                        .map_err(|e| self.at(&key, span.clone(), e))?;
                    let s = self.signal(&key, fields)?;
                    s.check(spec, index).map_err(|e| self.at(&key, span, e))?;
                    setup.control.signals[index] = Some(s);
                }
            }
        }
        if let Some(sampling) = c.sampling {
            self.sampling(setup, sampling)?;
        }
        if let Some(d) = c.disturbance {
            let span = d.span();
            let f = d.into_inner();
            let key = "control.disturbance";
            let coordinate = setup
                .system
                .forced_coordinate(f.coordinate.get_ref())
                .map_err(|e| self.at(&format!("{key}.coordinate"), f.coordinate.span(), e))?;
            let parts = SignalFile {
                waveform: f.waveform,
                offset: f.offset,
                amplitude: f.amplitude,
                frequency: f.frequency,
                delay: f.delay,
                seed: f.seed,
            };
            let d = Disturbance { coordinate, signal: self.signal(key, parts)? };
            let name = setup.system.forced()[coordinate].name;
            d.check(spec.name, name).map_err(|e| self.at(key, span, e))?;
            setup.control.disturbance = Some(d);
        }
        if let Some(kicks) = c.kick {
            let all = kicks.span();
            for (i, k) in kicks.into_inner().into_iter().enumerate() {
                let span = k.span();
                let f = k.into_inner();
                let key = format!("control.kick.{i}");
                let coordinate = setup
                    .system
                    .forced_coordinate(f.coordinate.get_ref())
                    .map_err(|e| self.at(&format!("{key}.coordinate"), f.coordinate.span(), e))?;
                let kick = Kick { coordinate, impulse: f.impulse.0, at: f.at.0 };
                setup.check_kicks(std::slice::from_ref(&kick)).map_err(|e| self.at(&key, span, e))?;
                setup.control.kicks.push(kick);
            }
            if setup.control.kicks.len() > MAX_KICKS {
                let e = Error::Unsupported(format!(
                    "a run keeps at most {MAX_KICKS} kicks, got {}",
                    setup.control.kicks.len()
                ));
                return Err(self.at("control.kick", all, e));
            }
        }
        Ok(())
    }

    /// A signal's parts at `key` (checked by the caller, against what the signal drives).
    fn signal(&self, key: &str, fields: SignalFile) -> Result<Signal> {
        let mut s = Signal::default();
        if let Some(w) = fields.waveform {
            s.waveform = w.get_ref().parse().map_err(|e| self.at(&format!("{key}.waveform"), w.span(), e))?;
        }
        let number = |n: Option<Number>, default: f64| n.map_or(default, |n| n.0);
        s.offset = number(fields.offset, s.offset);
        s.amplitude = number(fields.amplitude, s.amplitude);
        s.frequency = number(fields.frequency, s.frequency);
        s.delay = number(fields.delay, s.delay);
        if let Some(seed) = fields.seed {
            s.seed = self.whole(&format!("{key}.seed"), &seed, MAX_SEED as f64)? as u64;
        }
        Ok(s)
    }

    /// A whole number in `[0, max]` at `key`.
    fn whole(&self, key: &str, v: &Spanned<Number>, max: f64) -> Result<f64> {
        self.whole_in(key, v, 0.0, max)
    }

    fn whole_in(&self, key: &str, v: &Spanned<Number>, min: f64, max: f64) -> Result<f64> {
        let value = v.get_ref().0;
        if value.fract() == 0.0 && (min..=max).contains(&value) {
            Ok(value)
        } else {
            Err(self.message_at(
                key,
                v.span(),
                format!("must be a whole number from {min} to {max}, got {}", fmt_num(value)),
            ))
        }
    }

    fn sampling(&self, setup: &mut Setup, f: SamplingFile) -> Result<()> {
        let spec = setup.spec();
        let key = |name: &str| format!("control.sampling.{name}");
        let state = |k: &str, name: &str, span: std::ops::Range<usize>| {
            lookup(spec, QuantityKind::State, name).map_err(|e| self.at(k, span, e))
        };
        let mut sampling = LoopConfig::new(spec);
        // Where each setting was written, for the whole-loop check below to name it.
        let mut written: Vec<(LoopSetting, String, std::ops::Range<usize>)> = Vec::new();
        if let Some(rate) = f.sample_rate {
            written.push((LoopSetting::SampleRate, key("sample_rate"), rate.span()));
            sampling.sample_rate = Some(rate.get_ref().0);
        }
        if let Some(d) = f.delay {
            written.push((LoopSetting::Delay, key("delay"), d.span()));
            sampling.delay = self.whole(&key("delay"), &d, f64::from(MAX_DELAY))? as u32;
        }
        if let Some(g) = f.gain_design {
            written.push((LoopSetting::GainDesign, key("gain_design"), g.span()));
            sampling.gain_design =
                g.get_ref().parse().map_err(|e| self.at(&key("gain_design"), g.span(), e))?;
        }
        if let Some(m) = f.measure {
            written.push((LoopSetting::Measure, key("measure"), m.span()));
            let mut measure = vec![false; spec.states.len()];
            for name in m.get_ref() {
                measure[state(&key("measure"), name, m.span())?] = true;
            }
            sampling.measure = measure;
        }
        for (name, v) in f.noise.map(|t| t.0).unwrap_or_default() {
            let k = format!("{}.{name}", key("noise"));
            let i = state(&k, &name, v.span())?;
            sampling.noise[i] = v.get_ref().0;
            written.push((LoopSetting::Noise(i), k, v.span()));
        }
        for (name, v) in f.counts.map(|t| t.0).unwrap_or_default() {
            let k = format!("{}.{name}", key("counts"));
            let i = state(&k, &name, v.span())?;
            sampling.counts[i] = self.whole(&k, &v, f64::from(MAX_COUNTS))? as u32;
            written.push((LoopSetting::Counts(i), k, v.span()));
        }
        if let Some(seed) = f.seed {
            written.push((LoopSetting::Seed, key("seed"), seed.span()));
            sampling.seed = self.whole(&key("seed"), &seed, MAX_SEED as f64)? as u64;
        }
        if let Some(o) = f.observer {
            sampling.observer = o.get_ref().parse().map_err(|e| self.at(&key("observer"), o.span(), e))?;
        }
        if let Some(w) = f.w {
            written.push((LoopSetting::W, key("w"), w.span()));
            sampling.w = w.into_inner().0;
        }
        if let Some(v) = f.v {
            written.push((LoopSetting::V, key("v"), v.span()));
            let values = v.into_inner().0;
            let measured = sampling.measured();
            sampling.v = if values.len() == measured.len() && values.len() != spec.states.len() {
                // One per measured state, in state order (as `--v` takes them); the others
                // keep theirs (unused).
                let mut all = sampling.v.clone();
                for (i, value) in measured.into_iter().zip(values) {
                    all[i] = value;
                }
                all
            } else {
                values
            };
        }
        if let Some(p) = f.design_params {
            written.push((LoopSetting::DesignParams, key("design_params"), p.span()));
            let mut params = setup.params.clone();
            for (name, v) in p.into_inner().0 {
                let k = format!("{}.{name}", key("design_params"));
                let i = lookup(spec, QuantityKind::Parameter, &name).map_err(|e| self.at(&k, v.span(), e))?;
                params[i] = v.get_ref().0;
            }
            sampling.design_params = Some(params);
        }
        // Checked as a whole (what is measured decides what noise may be on). The error names
        // the key of the setting it is about, so that a link leaves out that key alone; the
        // table where that setting was not written (a default that the others rule out).
        sampling.check_setting(spec).map_err(|(setting, e)| {
            match written.iter().find(|(s, _, _)| *s == setting) {
                Some((_, k, span)) => self.at(k, span.clone(), e),
                None => self.at("control.sampling", written.first().map_or(0..0, |w| w.2.clone()), e),
            }
        })?;
        setup.control.sampling = sampling;
        Ok(())
    }

    fn integrator(&self, setup: &mut Setup, i: IntegratorFile) -> Result<()> {
        let mut integrator = setup.integrator;
        let mut span = None;
        if let Some(method) = i.method {
            integrator.method =
                method.get_ref().parse().map_err(|e| self.at("integrator.method", method.span(), e))?;
        }
        for (value, slot) in
            [(i.dt, &mut integrator.dt), (i.rtol, &mut integrator.rtol), (i.atol, &mut integrator.atol)]
        {
            if let Some(v) = value {
                *slot = v.get_ref().0;
                span.get_or_insert(v.span());
            }
        }
        // Checked as a whole (tolerances matter only for dopri5): the error names the setting.
        setup.set_integrator(integrator).map_err(|e| self.at("integrator", span.unwrap_or(0..0), e))
    }

    fn time(&self, t: TimeFile) -> Result<TimeSpec> {
        let read = |name: &str, v: Option<Spanned<Number>>| -> Result<Option<f64>> {
            let Some(v) = v else { return Ok(None) };
            let value = v.get_ref().0;
            if value.is_finite() && value >= 0.0 {
                Ok(Some(value))
            } else {
                let message = format!("must be a finite number >= 0, got {}", fmt_num(value));
                Err(self.message_at(&format!("time.{name}"), v.span(), message))
            }
        };
        Ok(TimeSpec {
            t_end: read("t_end", t.t_end)?,
            every: read("every", t.every)?,
            t: read("t", t.t)?,
            duration: read("duration", t.duration)?,
            fps: read("fps", t.fps)?,
        })
    }

    /// The map's table: the system's default for what is not given, checked as the app
    /// checks its own settings (after the integrator: the horizon is at least a step).
    fn map(&self, setup: &Setup, file: Spanned<MapFile>) -> Result<MapView> {
        let table = file.span();
        let m = file.into_inner();
        let mut settings = MapSettings::default_for(setup.system);
        let spec = setup.spec();
        // Where each key was written, for the check below to name the one it refuses.
        let mut spans: Vec<(MapKey, std::ops::Range<usize>)> = Vec::new();
        for (key, name, slot) in [(MapKey::X, m.x, &mut settings.x), (MapKey::Y, m.y, &mut settings.y)] {
            if let Some(name) = name {
                *slot = lookup(spec, QuantityKind::State, name.get_ref())
                    .map_err(|e| self.at(&format!("map.{}", key.name()), name.span(), e))?;
                spans.push((key, name.span()));
            }
        }
        // `tol` is both tolerances; with either of its own as well, which one holds is a guess.
        let shorthand = m.tol.is_some();
        let (x_tol, y_tol) = match (m.tol, m.x_tol, m.y_tol) {
            (Some(both), None, None) => (Some(both.clone()), Some(both)),
            (Some(both), _, _) => {
                return Err(self.at(
                    "map.tol",
                    both.span(),
                    Error::Unsupported(
                        "tol sets both tolerances: give tol, or x_tol and y_tol, not both".into(),
                    ),
                ));
            }
            (None, x, y) => (x, y),
        };
        for (key, value, slot) in [
            (MapKey::XSpan, m.x_span, &mut settings.x_span),
            (MapKey::YSpan, m.y_span, &mut settings.y_span),
            (MapKey::Horizon, m.horizon, &mut settings.horizon),
            (MapKey::XTol, x_tol, &mut settings.x_tol),
            (MapKey::YTol, y_tol, &mut settings.y_tol),
        ] {
            if let Some(v) = value {
                *slot = v.get_ref().0;
                spans.push((key, v.span()));
            }
        }
        if let Some(cells) = m.cells {
            settings.cells = self.whole_in("map.cells", &cells, 2.0, MAX_CELLS as f64)? as usize;
        }
        settings.check_key(setup).map_err(|(key, e)| match spans.iter().find(|(k, _)| *k == key) {
            // (A refused `tol` is named as written.)
            Some((MapKey::XTol | MapKey::YTol, span)) if shorthand => self.at("map.tol", span.clone(), e),
            Some((_, span)) => self.at(&format!("map.{}", key.name()), span.clone(), e),
            // A default refused for another key's sake (`y` left at the default `x` took)
            // has no line of its own: the table is what is wrong.
            None => self.at("map", table.clone(), e),
        })?;
        Ok(MapView { settings, on: m.on.unwrap_or(false) })
    }

    fn view(&self, setup: &Setup, v: ViewFile) -> Result<AppView> {
        let mut view = AppView {
            analysis: v.analysis.unwrap_or(false),
            ghost: v.ghost.unwrap_or(false),
            ..AppView::default()
        };
        if let Some(locus) = v.locus {
            let weight = Weight::parse(setup.spec(), locus.get_ref())
                .map_err(|e| self.at("view.locus", locus.span(), e))?;
            view.locus = Some(weight);
        }
        if let Some(speed) = v.speed {
            let value = speed.get_ref().0;
            if !SPEED_RANGE.contains(&value) {
                let message = format!(
                    "must be in [{}, {}] (simulated seconds per second), got {}",
                    SPEED_RANGE.start(),
                    SPEED_RANGE.end(),
                    fmt_num(value)
                );
                return Err(self.message_at("view.speed", speed.span(), message));
            }
            view.speed = value;
        }
        Ok(view)
    }

    fn camera(&self, file: Spanned<CameraFile>) -> Result<OrbitCamera> {
        let span = file.span();
        let c = file.into_inner();
        let mut cam = OrbitCamera::default();
        // Stored as f32 (the renderer's precision); written back in f32's shortest form.
        let value = |n: Option<Number>, default: f32| n.map_or(default, |n| n.0 as f32);
        cam.yaw = value(c.yaw, cam.yaw);
        cam.pitch = value(c.pitch, cam.pitch);
        cam.distance = value(c.distance, cam.distance);
        cam.fov_y = value(c.fov_y, cam.fov_y);
        if let Some(target) = c.target {
            let [x, y, z] = target.get_ref().0[..] else {
                let message = format!("expected 3 numbers [x, y, z], got {}", target.get_ref().0.len());
                return Err(self.message_at("camera.target", target.span(), message));
            };
            cam.target = Vec3::new(x as f32, y as f32, z as f32);
        }
        if !cam.is_valid() {
            let message = format!(
                "values out of range: pitch must be in [-1.5, 1.5] rad, distance in [{}, {}] m, \
                 fov_y in (0.05, 3) rad, all finite",
                OrbitCamera::MIN_DISTANCE,
                OrbitCamera::MAX_DISTANCE
            );
            return Err(self.message_at("camera", span, message));
        }
        Ok(cam)
    }
}
