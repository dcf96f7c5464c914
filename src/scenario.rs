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
//! [integrator]
//! method = "rk4"          # or "dopri5"
//! dt = 0.001
//! [camera]
//! yaw = 0.5
//! pitch = 0.35
//! distance = 2.5
//! target = [0, 0, 0.3]
//! [time]
//! t_end = 10              # simulate
//! every = 0.01
//! t = 2                   # snapshot
//! duration = 4            # record
//! fps = 25
//! ```

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;
use toml::{Table, Value};

use crate::dynamics::error::{Error, Result};
use crate::dynamics::integrate::Method;
use crate::dynamics::setup::{check_signal, check_weights};
use crate::dynamics::spec::{QuantityKind, fmt_num};
use crate::dynamics::{ControlMode, Setup, Signal, SystemKind, Waveform};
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
}

fn err(key: &str, message: impl Into<String>) -> Error {
    Error::Scenario { key: key.to_string(), message: message.into() }
}

fn unknown(key: &str, allowed: &[&str]) -> Error {
    err(key, format!("unknown key; allowed here: {}", allowed.join(", ")))
}

fn number(key: &str, v: &Value) -> Result<f64> {
    match v {
        Value::Float(f) => Ok(*f),
        Value::Integer(i) => Ok(*i as f64),
        other => Err(err(key, format!("expected a number, got {}", other.type_str()))),
    }
}

fn numbers(key: &str, v: &Value) -> Result<Vec<f64>> {
    match v {
        Value::Array(items) => items.iter().map(|x| number(key, x)).collect(),
        other => Err(err(key, format!("expected an array of numbers, got {}", other.type_str()))),
    }
}

fn table<'a>(key: &str, v: &'a Value) -> Result<&'a Table> {
    v.as_table().ok_or_else(|| err(key, format!("expected a table, got {}", v.type_str())))
}

fn string<'a>(key: &str, v: &'a Value) -> Result<&'a str> {
    v.as_str().ok_or_else(|| err(key, format!("expected a string, got {}", v.type_str())))
}

/// Re-labels a core error with the scenario key it came from.
fn at(key: &str, e: Error) -> Error {
    match e {
        Error::Scenario { .. } => e,
        other => err(key, other.to_string()),
    }
}

impl Scenario {
    /// A scenario with every default for `system`.
    pub fn new(system: SystemKind) -> Self {
        Self { setup: Setup::new(system), camera: None, time: TimeSpec::default() }
    }

    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err("", format!("cannot read '{}': {e}", path.display())))?;
        Self::from_toml(&text).map_err(|e| match e {
            Error::Scenario { key, message } => err(&key, format!("{message} (in {})", path.display())),
            other => other,
        })
    }

    pub fn from_toml(text: &str) -> Result<Self> {
        let root: Table =
            text.parse().map_err(|e: toml::de::Error| err("", format!("not valid TOML: {}", e.message())))?;
        let system = match root.get("system") {
            Some(v) => SystemKind::from_name(string("system", v)?).map_err(|e| at("system", e))?,
            None => return Err(err("system", "missing; give one of pulleys, pendulum, drone, robot")),
        };
        let mut scenario = Self::new(system);
        let setup = &mut scenario.setup;
        for (key, value) in &root {
            match key.as_str() {
                "system" => {}
                "parameters" => {
                    for (name, v) in table(key, value)? {
                        let k = format!("parameters.{name}");
                        setup.set_param(name, number(&k, v)?).map_err(|e| at(&k, e))?;
                    }
                }
                "initial" => {
                    for (name, v) in table(key, value)? {
                        let k = format!("initial.{name}");
                        setup.set_init(name, number(&k, v)?).map_err(|e| at(&k, e))?;
                    }
                }
                "control" => read_control(setup, table(key, value)?)?,
                "integrator" => {
                    let mut integrator = setup.integrator;
                    for (name, v) in table(key, value)? {
                        let k = format!("integrator.{name}");
                        match name.as_str() {
                            "method" => {
                                integrator.method = match string(&k, v)? {
                                    "rk4" => Method::Rk4,
                                    "dopri5" => Method::Dopri5,
                                    other => {
                                        return Err(err(
                                            &k,
                                            format!("expected rk4 or dopri5, got '{other}'"),
                                        ));
                                    }
                                }
                            }
                            "dt" => integrator.dt = number(&k, v)?,
                            "rtol" => integrator.rtol = number(&k, v)?,
                            "atol" => integrator.atol = number(&k, v)?,
                            _ => return Err(unknown(&k, &["method", "dt", "rtol", "atol"])),
                        }
                    }
                    setup.set_integrator(integrator).map_err(|e| at(key, e))?;
                }
                "camera" => scenario.camera = Some(read_camera(table(key, value)?)?),
                "time" => scenario.time = read_time(table(key, value)?)?,
                _ => {
                    return Err(unknown(
                        key,
                        &["system", "parameters", "initial", "control", "integrator", "camera", "time"],
                    ));
                }
            }
        }
        Ok(scenario)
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
        for (q, signal) in spec.inputs.iter().zip(&c.signals) {
            if let Some(sig) = signal {
                let _ = writeln!(s, "\n[control.input.{}]", q.name);
                let _ = writeln!(s, "waveform = \"{}\"", sig.waveform.as_str());
                let _ = writeln!(s, "offset = {}", num(sig.offset));
                let _ = writeln!(s, "amplitude = {}", num(sig.amplitude));
                let _ = writeln!(s, "frequency = {}", num(sig.frequency));
                let _ = writeln!(s, "delay = {}", num(sig.delay));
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
            let _ = writeln!(s, "yaw = {}", num(f64::from(cam.yaw)));
            let _ = writeln!(s, "pitch = {}", num(f64::from(cam.pitch)));
            let _ = writeln!(s, "distance = {}", num(f64::from(cam.distance)));
            let _ = writeln!(s, "fov_y = {}", num(f64::from(cam.fov_y)));
            let t = cam.target;
            let _ = writeln!(s, "target = {}", list(&[f64::from(t.x), f64::from(t.y), f64::from(t.z)]));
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

fn read_control(setup: &mut Setup, t: &Table) -> Result<()> {
    for (name, v) in t {
        let k = format!("control.{name}");
        match name.as_str() {
            "mode" => setup.control.mode = ControlMode::from_name(string(&k, v)?).map_err(|e| at(&k, e))?,
            // Checked against the other weights as they stand (the defaults until given).
            "q" => {
                let q = numbers(&k, v)?;
                check_weights(setup.spec(), &q, &setup.control.r).map_err(|e| at(&k, e))?;
                setup.control.q = q;
            }
            "r" => {
                let r = numbers(&k, v)?;
                check_weights(setup.spec(), &setup.control.q, &r).map_err(|e| at(&k, e))?;
                setup.control.r = r;
            }
            "u_max" => {
                let u_max = number(&k, v)?;
                if !(u_max.is_finite() && u_max > 0.0) {
                    return Err(err(&k, format!("must be a finite number > 0, got {}", fmt_num(u_max))));
                }
                setup.control.u_max = Some(u_max);
            }
            "setpoint" => {
                for (sp, value) in table(&k, v)? {
                    let k = format!("control.setpoint.{sp}");
                    setup.set_setpoint(sp, number(&k, value)?).map_err(|e| at(&k, e))?;
                }
            }
            "input" => {
                for (input, value) in table(&k, v)? {
                    let k = format!("control.input.{input}");
                    match value {
                        Value::Table(fields) => {
                            let index =
                                crate::dynamics::setup::lookup(setup.spec(), QuantityKind::Input, input)
                                    .map_err(|e| at(&k, e))?;
                            let signal = read_signal(&k, fields)?;
                            check_signal(setup.spec(), index, &signal).map_err(|e| at(&k, e))?;
                            setup.control.signals[index] = Some(signal);
                        }
                        other => setup.set_input(input, number(&k, other)?).map_err(|e| at(&k, e))?,
                    }
                }
            }
            _ => return Err(unknown(&k, &["mode", "q", "r", "u_max", "setpoint", "input"])),
        }
    }
    Ok(())
}

fn read_signal(key: &str, t: &Table) -> Result<Signal> {
    let mut s = Signal::default();
    for (name, v) in t {
        let k = format!("{key}.{name}");
        match name.as_str() {
            "waveform" => {
                let w = string(&k, v)?;
                s.waveform = Waveform::ALL.into_iter().find(|x| x.as_str() == w).ok_or_else(|| {
                    err(&k, format!("expected one of constant, step, sine, square, got '{w}'"))
                })?;
            }
            "offset" => s.offset = number(&k, v)?,
            "amplitude" => s.amplitude = number(&k, v)?,
            "frequency" => s.frequency = number(&k, v)?,
            "delay" => s.delay = number(&k, v)?,
            _ => return Err(unknown(&k, &["waveform", "offset", "amplitude", "frequency", "delay"])),
        }
    }
    Ok(s)
}

fn read_camera(t: &Table) -> Result<OrbitCamera> {
    let mut cam = OrbitCamera::default();
    for (name, v) in t {
        let k = format!("camera.{name}");
        match name.as_str() {
            "yaw" => cam.yaw = number(&k, v)? as f32,
            "pitch" => cam.pitch = number(&k, v)? as f32,
            "distance" => cam.distance = number(&k, v)? as f32,
            "fov_y" => cam.fov_y = number(&k, v)? as f32,
            "target" => {
                let xyz = numbers(&k, v)?;
                let [x, y, z] = xyz[..] else {
                    return Err(err(&k, format!("expected 3 numbers [x, y, z], got {}", xyz.len())));
                };
                cam.target = Vec3::new(x as f32, y as f32, z as f32);
            }
            _ => return Err(unknown(&k, &["yaw", "pitch", "distance", "fov_y", "target"])),
        }
    }
    if !cam.is_valid() {
        return Err(err(
            "camera",
            format!(
                "values out of range: pitch must be in [-1.5, 1.5] rad, distance in [{}, {}] m, \
                 fov_y in (0.05, 3) rad, all finite",
                OrbitCamera::MIN_DISTANCE,
                OrbitCamera::MAX_DISTANCE
            ),
        ));
    }
    Ok(cam)
}

fn read_time(t: &Table) -> Result<TimeSpec> {
    let mut time = TimeSpec::default();
    for (name, v) in t {
        let k = format!("time.{name}");
        let value = number(&k, v)?;
        if !(value.is_finite() && value >= 0.0) {
            return Err(err(&k, format!("must be a finite number >= 0, got {value}")));
        }
        match name.as_str() {
            "t_end" => time.t_end = Some(value),
            "every" => time.every = Some(value),
            "t" => time.t = Some(value),
            "duration" => time.duration = Some(value),
            "fps" => time.fps = Some(value),
            _ => return Err(unknown(&k, &["t_end", "every", "t", "duration", "fps"])),
        }
    }
    Ok(time)
}
