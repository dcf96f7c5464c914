//! What each command prints.

use std::io::Write;

use serde_json::{Map, Value, json};

use super::args::{
    Command, MatrixOutput, ResponseArgs, RoaArgs, RoaFormat, SimulateArgs, SimulateFormat, SystemsFormat,
    parse_list, parse_opt,
};
use super::failure::Failure;
use crate::dynamics::design::{Weight, log_space, lqr_locus};
use crate::dynamics::format::{fmt_num, fmt_short};
use crate::dynamics::setup::sample_times;
use crate::dynamics::{
    Error, LinearModel, Linearization, LqrDesign, Quantity, Setup, StepMetrics, SystemKind, SystemSpec,
};

pub fn dispatch(command: Command, out: &mut impl Write) -> Result<(), Failure> {
    let write_json = |out: &mut dyn Write, v: &Value| -> Result<(), Failure> {
        let text = serde_json::to_string_pretty(v).map_err(|e| Failure::Runtime(e.to_string()))?;
        writeln!(out, "{text}").map_err(io)
    };
    match command {
        Command::Systems { format } => systems(format, out),
        Command::Simulate(args) => simulate(&args, out),
        Command::Equilibrium(args) => {
            let (setup, _) = args.system.setup()?;
            let lin = setup.linearize()?;
            warn_held_input(&setup, &lin.u_eq);
            write_json(
                out,
                &json!({ "x_eq": named_states(&setup, &lin.x_eq), "u_eq": named_inputs(&setup, &lin.u_eq) }),
            )
        }
        Command::Linearize(args) => {
            let (setup, _) = args.system.setup()?;
            let lin = setup.linearize()?;
            warn_held_input(&setup, &lin.u_eq);
            let Some(format) = args.format.source() else {
                return write_json(out, &Value::Object(linearization_json(&setup, &lin)));
            };
            // The same text the app's "Copy as" buttons copy.
            let model = LinearModel::new(lin);
            write!(out, "{}", model.matrices_text(setup.spec().inputs, format)).map_err(io)
        }
        Command::Lqr(args) => {
            let (mut setup, _) = args.system.setup()?;
            if let Some(q) = &args.q {
                setup.control.q = parse_list("--q", q)?;
            }
            if let Some(r) = &args.r {
                setup.control.r = parse_list("--r", r)?;
            }
            let locus = args.locus.as_deref().map(|text| parse_locus(setup.spec(), text)).transpose()?;
            if locus.is_some() && args.format != MatrixOutput::Json {
                return Err(Failure::BadInput(
                    "--locus prints JSON only: leave out --format, or --locus for the matrices".into(),
                ));
            }
            let (lin, design) = setup.lqr()?;
            if let Some(format) = args.format.source() {
                let (q, r) = (&setup.control.q, &setup.control.r);
                let text = crate::dynamics::lqr_source(&lin, setup.spec().inputs, q, r, &design, format);
                return write!(out, "{text}").map_err(io);
            }
            let mut doc = lqr_json(&setup, &lin, &design);
            if let Some((weight, values)) = locus {
                let points = lqr_locus(&lin, &setup.control, weight, &values);
                let points: Vec<Value> = points
                    .iter()
                    .map(|p| json!({ "value": p.value, "closed_loop_eigenvalues": complex_list(&p.closed_loop) }))
                    .collect();
                doc.insert("locus_weight".into(), json!(weight.name()));
                doc.insert("locus".into(), Value::Array(points));
            }
            write_json(out, &Value::Object(doc))
        }
        Command::Dlqr(args) => {
            let (mut setup, _) = args.system.setup()?;
            if let Some(q) = &args.q {
                setup.control.q = parse_list("--q", q)?;
            }
            if let Some(r) = &args.r {
                setup.control.r = parse_list("--r", r)?;
            }
            let rate = crate::dynamics::error::parse_number("--sample-rate", &args.sample_rate)?;
            let (lin, design) = setup.dlqr(rate)?;
            if let Some(format) = args.format.source() {
                let (q, r) = (&setup.control.q, &setup.control.r);
                let text = crate::dynamics::dlqr_source(
                    &lin,
                    setup.spec().inputs,
                    q,
                    r,
                    1.0 / rate,
                    &design,
                    format,
                );
                return write!(out, "{text}").map_err(io);
            }
            let mut doc = linearization_json(&setup, &lin);
            doc.insert("sample_rate".into(), json!(rate));
            doc.insert("Q".into(), json!(setup.control.q));
            doc.insert("R".into(), json!(setup.control.r));
            doc.insert("Ad".into(), rows(&design.ad));
            doc.insert("Bd".into(), rows(&design.bd));
            doc.insert("K".into(), rows(&design.k));
            doc.insert("P".into(), rows(&design.p));
            doc.insert("closed_loop_eigenvalues".into(), complex_list(&design.closed_loop));
            write_json(out, &Value::Object(doc))
        }
        Command::Lqe(args) => {
            let (mut setup, _) = args.system.setup()?;
            let sampling = super::args::SamplingArgs {
                measure: Some(args.measure.clone()),
                w: args.w.clone(),
                v: args.v.clone(),
                sample_rate: args.sample_rate.clone(),
                ..Default::default()
            };
            sampling.apply(&mut setup)?;
            let (lin, kalman) = setup.lqe()?;
            let sampling = &setup.control.sampling;
            let v: Vec<f64> = sampling.measured().iter().map(|&i| sampling.v[i]).collect();
            if let Some(format) = args.format.source() {
                let text = crate::dynamics::lqe_source(&lin, setup.spec().inputs, sampling, &kalman, format);
                return write!(out, "{text}").map_err(io);
            }
            let mut doc = linearization_json(&setup, &lin);
            let measured: Vec<&str> =
                sampling.measured().iter().map(|&i| setup.spec().states[i].name).collect();
            doc.insert("measure".into(), json!(measured));
            doc.insert("sample_rate".into(), json!(setup.control.sampling.sample_rate));
            doc.insert("W".into(), json!(setup.control.sampling.w));
            doc.insert("V".into(), json!(v));
            doc.insert("C".into(), rows(&kalman.c));
            doc.insert("L".into(), rows(&kalman.l));
            doc.insert("P".into(), rows(&kalman.p));
            doc.insert("observable".into(), json!(kalman.observable));
            doc.insert("estimator_eigenvalues".into(), complex_list(&kalman.eigenvalues));
            write_json(out, &Value::Object(doc))
        }
        Command::Response(args) => response(&args, out),
        Command::Roa(args) => roa(&args, out),
        Command::Snapshot(args) => super::render::snapshot(&args),
        Command::Record(args) => super::render::record(&args),
    }
}

fn io(e: std::io::Error) -> Failure {
    if e.kind() == std::io::ErrorKind::BrokenPipe { Failure::Closed } else { Failure::Runtime(e.to_string()) }
}

/// A group of declared quantities as `systems` lists them: its name, each quantity with its
/// columns.
type Group<'a> = (&'static str, Vec<(&'a Quantity, Columns)>);

/// What `systems` shows of one quantity.
#[derive(Clone, Copy)]
struct Columns {
    /// The default value (the states' depends on the parameters).
    default: Option<f64>,
    range: bool,
}

fn quantity_json(q: &Quantity, columns: Columns) -> Value {
    let mut m = Map::new();
    m.insert("name".into(), json!(q.name));
    m.insert("unit".into(), json!(q.unit));
    if let Some(d) = columns.default {
        m.insert("default".into(), json!(d));
    }
    if columns.range {
        // An open end is left out (JSON has no infinity).
        for (key, end) in [("min", q.range.min), ("max", q.range.max)] {
            if end.is_finite() {
                m.insert(key.into(), json!(end));
            }
        }
    }
    m.insert("description".into(), json!(q.description));
    Value::Object(m)
}

fn quantity_text(q: &Quantity, columns: Columns) -> String {
    let default = columns.default.map(|d| format!("default {:<10} ", fmt_short(d, 6))).unwrap_or_default();
    let range = if columns.range { format!("{:<18} ", q.range.to_string()) } else { String::new() };
    format!("    {:<12} {:<10} {default}{range}{}", q.name, q.unit, q.description)
}

fn systems(format: SystemsFormat, out: &mut impl Write) -> Result<(), Failure> {
    let mut list = Vec::new();
    for kind in SystemKind::ALL {
        let spec = kind.spec();
        let x0 = kind.default_state(&spec.default_params());
        let declared = |q: &Quantity| Columns { default: Some(q.default), range: true };
        // The states' ranges are what `--init` takes.
        let groups: [Group<'_>; 4] = [
            (
                "states",
                spec.states
                    .iter()
                    .zip(&x0)
                    .map(|(q, &d)| (q, Columns { default: Some(d), range: true }))
                    .collect(),
            ),
            ("inputs", spec.inputs.iter().map(|q| (q, Columns { default: None, range: true })).collect()),
            ("parameters", spec.parameters.iter().map(|q| (q, declared(q))).collect()),
            ("setpoints", spec.setpoints.iter().map(|q| (q, declared(q))).collect()),
        ];
        match format {
            SystemsFormat::Json => {
                let mut m = Map::new();
                m.insert("name".into(), json!(spec.name));
                m.insert("description".into(), json!(spec.description));
                for (name, quantities) in &groups {
                    let items = quantities.iter().map(|(q, c)| quantity_json(q, *c));
                    m.insert((*name).into(), Value::Array(items.collect()));
                }
                let forced: Vec<Value> = kind
                    .forced()
                    .iter()
                    .map(|f| json!({ "name": f.name, "unit": f.unit, "description": f.description }))
                    .collect();
                m.insert("disturbances".into(), Value::Array(forced));
                list.push(Value::Object(m));
            }
            SystemsFormat::Text => {
                writeln!(out, "{} — {}", spec.name, spec.description).map_err(io)?;
                for (name, quantities) in &groups {
                    if !quantities.is_empty() {
                        writeln!(out, "  {name}:").map_err(io)?;
                    }
                    for (q, c) in quantities {
                        writeln!(out, "{}", quantity_text(q, *c)).map_err(io)?;
                    }
                }
                if !kind.forced().is_empty() {
                    writeln!(out, "  disturbances (--disturbance NAME=...):").map_err(io)?;
                    for f in kind.forced() {
                        writeln!(out, "    {:<12} [{}]  {}", f.name, f.unit, f.description).map_err(io)?;
                    }
                }
                writeln!(out).map_err(io)?;
            }
        }
    }
    if format == SystemsFormat::Json {
        let text = serde_json::to_string_pretty(&list).map_err(|e| Failure::Runtime(e.to_string()))?;
        writeln!(out, "{text}").map_err(io)?;
    }
    Ok(())
}

fn named(names: impl Iterator<Item = &'static str>, values: &[f64]) -> Value {
    Value::Object(names.zip(values).map(|(n, v)| (n.to_string(), json!(v))).collect())
}

fn named_states(setup: &Setup, x: &[f64]) -> Value {
    named(setup.spec().states.iter().map(|q| q.name), x)
}

fn named_inputs(setup: &Setup, u: &[f64]) -> Value {
    named(setup.spec().inputs.iter().map(|q| q.name), u)
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows()).map(|i| json!((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())).collect(),
    )
}

fn complex_list(v: &[nalgebra::Complex<f64>]) -> Value {
    Value::Array(v.iter().map(|l| json!({ "re": l.re, "im": l.im })).collect())
}

/// Says on standard error where the input that holds the equilibrium lies beyond its declared
/// range: the equilibrium is the equations', but no actuator the model describes holds it.
fn warn_held_input(setup: &Setup, u_eq: &[f64]) {
    for (q, &u) in setup.spec().inputs.iter().zip(u_eq) {
        if crate::dynamics::control::beyond_range(q, u) {
            eprintln!(
                "warning: holding this equilibrium takes {} = {} {}, beyond the {} declared for it",
                q.name,
                crate::dynamics::format::fmt_short(u, 4),
                q.unit,
                q.range_text()
            );
        }
    }
}

fn linearization_json(setup: &Setup, lin: &Linearization) -> Map<String, Value> {
    let spec = setup.spec();
    let mut m = Map::new();
    m.insert("system".into(), json!(spec.name));
    // The coordinates of A's rows: the states, or where those are singular at the equilibrium
    // (the pendulum's bottom) the coordinates the model linearizes in instead.
    let coordinates: Vec<&str> = lin.coordinates.iter().map(|q| q.name).collect();
    m.insert("state_names".into(), json!(coordinates));
    m.insert("input_names".into(), json!(spec.names(crate::dynamics::QuantityKind::Input)));
    m.insert("x_eq".into(), named_states(setup, &lin.x_eq));
    m.insert("u_eq".into(), named_inputs(setup, &lin.u_eq));
    m.insert("A".into(), rows(&lin.a));
    m.insert("B".into(), rows(&lin.b));
    m.insert("C".into(), rows(&lin.c()));
    m.insert("D".into(), rows(&lin.d()));
    let analysis = lin.analyze();
    m.insert("eigenvalues".into(), complex_list(&analysis.eigenvalues));
    m.insert("controllable".into(), json!(analysis.controllable));
    m.insert("stable".into(), json!(analysis.stable()));
    m.insert("stability".into(), json!(analysis.stability.describe()));
    m.insert("stability_reason".into(), json!(analysis.stability_reason));
    // What the app's linear model panel shows of each mode, and what the inputs cannot reach.
    let model = LinearModel::new(lin.clone());
    m.insert("modes".into(), modes_json(&model.analysis.eigenvalues));
    m.insert("uncontrollable_modes".into(), complex_list(&model.uncontrollable));
    m.insert("stabilizable".into(), json!(model.stabilizable));
    m
}

/// Each eigenvalue as a mode: `{re, im, damping_ratio, natural_frequency, time_constant, grows}`.
fn modes_json(eigenvalues: &[nalgebra::Complex<f64>]) -> Value {
    let modes = eigenvalues.iter().map(|&l| {
        let mode = crate::dynamics::Mode::of(l);
        json!({
            "re": l.re,
            "im": l.im,
            "damping_ratio": mode.damping,
            "natural_frequency": mode.natural_frequency,
            "time_constant": mode.time_constant,
            "grows": mode.grows(),
        })
    });
    Value::Array(modes.collect())
}

/// `WEIGHT=MIN:MAX:N` into the weight and its log-spaced values.
fn parse_locus(spec: &SystemSpec, text: &str) -> Result<(Weight, Vec<f64>), Failure> {
    let malformed = || Error::Malformed {
        what: "--locus".into(),
        text: text.to_string(),
        expected: "WEIGHT=MIN:MAX:N, e.g. q2=1:10000:41".into(),
    };
    let (name, range) = text.split_once('=').ok_or_else(malformed)?;
    let weight = Weight::parse(spec, name)?;
    let parts: Vec<&str> = range.split(':').collect();
    let [min, max, n] = parts[..] else { return Err(malformed().into()) };
    let min = crate::dynamics::error::parse_number("--locus MIN", min)?;
    let max = crate::dynamics::error::parse_number("--locus MAX", max)?;
    let n: usize = n.trim().parse().map_err(|_| {
        Failure::BadInput(format!("--locus N must be a whole number from 1 to 10000, got '{}'", n.trim()))
    })?;
    if !(1..=10_000).contains(&n) {
        return Err(Failure::BadInput(format!("--locus N must be from 1 to 10000, got {n}")));
    }
    let positive = |v: f64| v.is_finite() && v > 0.0 && v <= 1e12;
    if !(positive(min) && positive(max) && min <= max) {
        return Err(Failure::BadInput(format!(
            "--locus needs 0 < MIN <= MAX <= 1e12 (a weight is positive), got {}:{}",
            fmt_num(min),
            fmt_num(max)
        )));
    }
    if n == 1 && min != max {
        return Err(Failure::BadInput(format!(
            "--locus with N = 1 needs MIN = MAX (one weight), got {}:{}",
            fmt_num(min),
            fmt_num(max)
        )));
    }
    Ok((weight, log_space(min, max, n)))
}

fn lqr_json(setup: &Setup, lin: &Linearization, design: &LqrDesign) -> Map<String, Value> {
    let mut m = linearization_json(setup, lin);
    m.insert("Q".into(), json!(setup.control.q));
    m.insert("R".into(), json!(setup.control.r));
    m.insert("K".into(), rows(&design.k));
    m.insert("P".into(), rows(&design.p));
    m.insert("closed_loop_eigenvalues".into(), complex_list(&design.closed_loop));
    m.insert("closed_loop_modes".into(), modes_json(&design.closed_loop));
    m.insert("riccati_residual".into(), json!(design.residual));
    m
}

/// Reads `--t-end` and `--every` with the scenario's values as fallbacks.
pub fn time_args(
    t_end: &Option<String>,
    every: &Option<String>,
    scenario: Option<&crate::scenario::Scenario>,
    dt: f64,
) -> Result<(f64, f64), Failure> {
    let t_end = parse_opt("--t-end", t_end)?
        .or(scenario.and_then(|s| s.time.t_end))
        .ok_or_else(|| Failure::BadInput("--t-end S is required (the end time in seconds)".into()))?;
    if !(t_end.is_finite() && t_end > 0.0 && t_end <= 1e6) {
        return Err(Failure::BadInput(format!("--t-end must be in (0, 1e6] s, got {}", fmt_num(t_end))));
    }
    let every =
        parse_opt("--every", every)?.or(scenario.and_then(|s| s.time.every)).unwrap_or(0.01_f64.max(dt));
    if !(every.is_finite() && every > 0.0) {
        return Err(Failure::BadInput(format!(
            "--every must be a finite number > 0 s, got {}",
            fmt_num(every)
        )));
    }
    if t_end / every > 1e7 {
        return Err(Failure::BadInput(format!(
            "--every {} would print more than 10 million samples over {} s; choose a larger interval",
            fmt_num(every),
            fmt_num(t_end)
        )));
    }
    Ok((t_end, every))
}

/// The most fixed steps one run may take: about two minutes at this machine's 60 ns a step.
const MAX_RUN_STEPS: f64 = 2e9;

/// Refuses a fixed-step run so long in steps that it would not end while someone waits.
fn check_run_length(setup: &Setup, t_end: f64) -> Result<(), Failure> {
    let integrator = setup.integrator;
    if integrator.method == crate::dynamics::Method::Rk4 && t_end / integrator.dt > MAX_RUN_STEPS {
        return Err(Failure::BadInput(format!(
            "--t-end {} at --dt {} is {} RK4 steps, more than the {} one run may take; take a longer step or a shorter run",
            fmt_num(t_end),
            fmt_num(integrator.dt),
            crate::dynamics::format::fmt_short(t_end / integrator.dt, 3),
            fmt_num(MAX_RUN_STEPS)
        )));
    }
    Ok(())
}

fn simulate(args: &SimulateArgs, out: &mut impl Write) -> Result<(), Failure> {
    let (mut setup, scenario) = args.run.setup()?;
    setup.control.kicks.extend(super::args::parse_kicks(setup.system, &args.kick)?);
    setup.check_step()?;
    let (t_end, every) =
        time_args(&args.time.t_end, &args.time.every, scenario.as_ref(), setup.integrator.dt)?;
    check_run_length(&setup, t_end)?;
    for kick in setup.control.kicks.iter().filter(|k| k.at >= t_end) {
        eprintln!(
            "warning: the kick on {} at {} s comes at or after the end of the run ({} s): it does not act",
            setup.system.forced()[kick.coordinate].name,
            fmt_num(kick.at),
            fmt_num(t_end)
        );
    }
    let model = args.model.unwrap_or_default();
    let mut sim = setup.build_model(model)?;
    let spec = setup.spec();

    let mut samples = Vec::new();
    let mut sensed = Vec::new();
    let mut failure = None;
    // An unstable loop (a sampled one too slow for its gain) is why such a run grows.
    let unstable = match setup.control.mode {
        crate::dynamics::ControlMode::Lqr => setup.loop_gain().ok().and_then(|(_, poles)| {
            setup.unstable_loop(&poles.iter().map(|l| (l.re, l.im)).collect::<Vec<_>>())
        }),
        crate::dynamics::ControlMode::OpenLoop => None,
    };
    // The controller's input furthest beyond its declared range, seen at the rows (and where
    // the run broke down): said on standard error, and the cause of a breakdown.
    let mut excess = crate::dynamics::control::InputExcess::default();
    let cause = |excess: &mut crate::dynamics::control::InputExcess, at: &dyn crate::dynamics::Simulation| {
        excess.note(spec, at.t(), &at.input());
        unstable.clone().or_else(|| {
            excess.describe(
                spec,
                setup.control.u_max,
                setup.control.mode == crate::dynamics::ControlMode::Lqr,
            )
        })
    };
    let mut last_copy = None;
    for t in sample_times(t_end, every) {
        // The run takes its own steps (RK4's grid, Dormand–Prince's sizes as its error
        // control chose them for the run to `t_end`): a row between two steps is a short step
        // from the last one, taken by a copy, so that the rows asked for never change the
        // trajectory.
        let reached = match sim.advance_naturally(t, t_end) {
            Ok(reached) => reached,
            Err(e) => {
                failure = Some(e.because(cause(&mut excess, sim.as_ref())));
                break;
            }
        };
        let mut copy = None;
        if !reached {
            let mut c = sim.clone_box();
            if let Err(e) = c.advance_to(t) {
                failure = Some(e.because(cause(&mut excess, c.as_ref())));
                break;
            }
            copy = Some(c);
        }
        let row: &dyn crate::dynamics::Simulation = copy.as_deref().unwrap_or(sim.as_ref());
        excess.note(spec, row.t(), &row.input());
        samples.push((row.t(), row.state(), row.input(), [row.mechanical_energy(), row.input_work()]));
        sensed.push((row.measurement(), row.estimate()));
        last_copy = copy;
    }
    // The run ends at the last row, between grid points too.
    if let Some(copy) = last_copy {
        sim = copy;
    }
    if failure.is_none()
        && let Some(text) = excess.describe(
            spec,
            setup.control.u_max,
            setup.control.mode == crate::dynamics::ControlMode::Lqr,
        )
    {
        eprintln!("warning: {text}");
    }
    // A sampled loop's measurement and estimate, beside the true state.
    let measured =
        if setup.control.sampling.is_sampled() { setup.control.sampling.measured() } else { Vec::new() };
    let observed = sim.estimate().is_some();

    match args.format {
        SimulateFormat::Json => {
            let params = named(spec.parameters.iter().map(|q| q.name), &setup.params);
            let mut doc = Map::new();
            doc.insert("system".into(), json!(spec.name));
            doc.insert("model".into(), json!(model.as_str()));
            doc.insert("params".into(), params);
            doc.insert("state_names".into(), json!(spec.names(crate::dynamics::QuantityKind::State)));
            doc.insert("input_names".into(), json!(spec.names(crate::dynamics::QuantityKind::Input)));
            doc.insert(
                "samples".into(),
                Value::Array(
                    samples
                        .iter()
                        .zip(&sensed)
                        .map(|((t, x, u, e), (measurement, estimate))| {
                            let mut sample = json!({ "t": t, "x": x, "u": u });
                            if args.energy {
                                sample["T+V"] = json!(e[0]);
                                sample["W_in"] = json!(e[1]);
                            }
                            if let Some(m) = measurement {
                                // NaN (not measured) is not JSON: null there.
                                let m: Vec<Option<f64>> =
                                    m.iter().map(|v| v.is_finite().then_some(*v)).collect();
                                sample["measured"] = json!(m);
                            }
                            if let Some(e) = estimate {
                                sample["estimate"] = json!(e);
                            }
                            sample
                        })
                        .collect(),
                ),
            );
            doc.insert(
                "final".into(),
                json!({ "t": sim.t(), "x": named_states(&setup, &sim.state()), "u": named_inputs(&setup, &sim.input()) }),
            );
            doc.insert("energy".into(), json!(sim.energy()));
            doc.insert(
                "events".into(),
                serde_json::to_value(sim.events()).map_err(|e| Failure::Runtime(e.to_string()))?,
            );
            if let Some(e) = &failure {
                doc.insert("error".into(), json!(e.to_string()));
            }
            let text = serde_json::to_string_pretty(&Value::Object(doc))
                .map_err(|e| Failure::Runtime(e.to_string()))?;
            writeln!(out, "{text}").map_err(io)?;
        }
        SimulateFormat::Csv => {
            // The same table the app's Export writes.
            let mut table =
                crate::dynamics::Table::new(spec, args.energy).with_sensing(spec, &measured, observed);
            for ((t, x, u, e), (measurement, estimate)) in samples.iter().zip(&sensed) {
                let sensed = crate::dynamics::table::Sensed {
                    measurement: measurement.as_deref(),
                    estimate: estimate.as_deref(),
                };
                table.push_sensed(*t, x, u, *e, sensed);
            }
            table.events = sim.events().to_vec();
            write!(out, "{}", table.to_csv()).map_err(io)?;
        }
    }
    match failure {
        Some(e @ Error::Diverged { .. }) => Err(Failure::Runtime(e.to_string())),
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn metrics_json(metrics: &StepMetrics) -> Value {
    json!({
        "rise_time": metrics.rise_time,
        "overshoot": metrics.overshoot,
        "settling_time": metrics.settling_time,
        "peak_input": metrics.peak_input,
    })
}

fn response(args: &ResponseArgs, out: &mut impl Write) -> Result<(), Failure> {
    let (setup, scenario) = args.run.setup()?;
    setup.check_step()?;
    let default_every = match setup.integrator.method {
        crate::dynamics::Method::Rk4 => setup.integrator.dt,
        crate::dynamics::Method::Dopri5 => 1e-3,
    };
    let every = args.time.every.clone().or_else(|| Some(default_every.to_string()));
    let (t_end, every) = time_args(&args.time.t_end, &every, scenario.as_ref(), setup.integrator.dt)?;
    check_run_length(&setup, t_end)?;
    if every > t_end {
        return Err(Failure::BadInput(format!(
            "--every {} is longer than the run (--t-end {}): the metrics interpolate between samples, and there would be one interval; sample at most every {} s",
            fmt_num(every),
            fmt_num(t_end),
            fmt_num(t_end)
        )));
    }
    let response = setup.step_response(t_end, every)?;
    let spec = setup.spec();
    let part = |name: &str, run: &crate::dynamics::RunResponse| {
        let mut v = metrics_json(&run.metrics);
        v["t_end"] = json!(run.t_end);
        if let Some(e) = &run.error {
            v["error"] = json!(e);
        }
        // The metrics are the equations'; that they asked more than the actuator the model
        // describes is said, as `simulate` says it (`peak_input` alone does not say it).
        // A time found within two samples is the interpolation's more than the run's.
        let coarse = [("rise time", run.metrics.rise_time), ("settling time", run.metrics.settling_time)]
            .into_iter()
            .filter_map(|(what, m)| {
                m.filter(|&m| m < 2.0 * every)
                    .map(|m| format!("the {what} {} s", crate::dynamics::format::fmt_short(m, 4)))
            })
            .collect::<Vec<_>>();
        if !coarse.is_empty() {
            eprintln!(
                "warning: the {name} run: {} spans fewer than two samples (every {} s): sample finer with --every",
                coarse.join(" and "),
                fmt_num(every)
            );
        }
        if let Some(excess) = run.input_excess.describe(
            spec,
            setup.control.u_max,
            setup.control.mode == crate::dynamics::ControlMode::Lqr,
        ) {
            eprintln!("warning: the {name} run: {excess}");
            v["input_beyond_range"] = json!(excess);
        }
        v
    };
    let state = &spec.states[response.output];
    let doc = json!({
        "system": spec.name,
        "output": state.name,
        "unit": state.unit,
        "initial": response.initial,
        "target": response.target,
        "definitions": "rise time 10-90 % of the step, overshoot past the target in % of the step, \
                        settling time into 2 % of the step for good, peak |u|; null: not reached by t_end",
        "nonlinear": part("nonlinear", &response.nonlinear),
        "linear": part("linear", &response.linear),
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Failure::Runtime(e.to_string()))?;
    writeln!(out, "{text}").map_err(io)
}

/// `NAME=MIN:MAX:N` into a map axis.
fn parse_axis(
    setup: &Setup,
    flag: &str,
    text: &Option<String>,
) -> Result<crate::dynamics::roa::Axis, Failure> {
    let text = text.as_deref().ok_or_else(|| {
        Failure::BadInput(format!("{flag} NAME=MIN:MAX:N is required (a state and its start values)"))
    })?;
    let malformed = || Error::Malformed {
        what: flag.to_string(),
        text: text.to_string(),
        expected: "NAME=MIN:MAX:N, e.g. theta2=-0.6:0.6:121".into(),
    };
    let (name, range) = text.split_once('=').ok_or_else(malformed)?;
    let state = crate::dynamics::roa::state_index(setup, name.trim())
        .map_err(|e| Failure::BadInput(format!("{flag}: {e}")))?;
    let parts: Vec<&str> = range.split(':').collect();
    let [min, max, n] = parts[..] else { return Err(malformed().into()) };
    let min = crate::dynamics::error::parse_number(&format!("{flag} MIN"), min)?;
    let max = crate::dynamics::error::parse_number(&format!("{flag} MAX"), max)?;
    let n: usize = n.trim().parse().map_err(|_| {
        Failure::BadInput(format!("{flag} N must be a whole number from 1 to 1000, got '{}'", n.trim()))
    })?;
    if !(min.is_finite() && max.is_finite() && min <= max) {
        return Err(Failure::BadInput(format!(
            "{flag} needs finite MIN <= MAX, got {}:{}",
            fmt_num(min),
            fmt_num(max)
        )));
    }
    Ok(crate::dynamics::roa::Axis { state, min, max, n })
}

fn roa(args: &RoaArgs, out: &mut impl Write) -> Result<(), Failure> {
    use crate::dynamics::roa::{Engine, RoaSpec, Tolerance, roa_map};
    let (setup, _) = args.run.setup()?;
    setup.check_step()?;
    if let Some(path) = args.out.as_deref().filter(|p| !is_stdout(p)) {
        super::failure::check_out_file(path)?;
        if !matches!(args.format, RoaFormat::Png) && super::render::has_extension(path, &["png"]) {
            return Err(Failure::BadInput(format!(
                "--out '{}' names a picture, but --format is not png (add --format png, or name a .json or .csv file)",
                path.display()
            )));
        }
    }
    let x = parse_axis(&setup, "--x", &args.x)?;
    let y = parse_axis(&setup, "--y", &args.y)?;
    let horizon = parse_opt("--horizon", &args.horizon)?.unwrap_or(10.0);
    let states = setup.spec().states;
    // `--tol T` bounds every state, `--tol NAME=T` only the named ones; together, the named
    // ones take theirs and the others T, whatever the order. Each once.
    let mut every = None;
    let mut named = vec![None; states.len()];
    for t in &args.tol {
        match t.split_once('=') {
            Some(_) => {
                let (name, value) = super::args::split_assignment("--tol", t)?;
                let state = crate::dynamics::roa::state_index(&setup, &name)
                    .map_err(|e| Failure::BadInput(format!("--tol: {e}")))?;
                if named[state].replace(value).is_some() {
                    return Err(Failure::BadInput(format!("--tol names {name} twice")));
                }
            }
            None => {
                let value = crate::dynamics::error::parse_number("--tol", t)?;
                if every.replace(value).is_some() {
                    return Err(Failure::BadInput(
                        "--tol T is given twice (one for every state; NAME=T for one)".into(),
                    ));
                }
            }
        }
    }
    let default = if args.tol.is_empty() { Some(0.01) } else { every };
    let tol: Vec<Option<f64>> = named.iter().map(|t| t.or(default)).collect();
    let spec = RoaSpec { x, y, horizon, tol: Tolerance(tol) };
    let mut engine = Engine::all_cores();
    if let Some(threads) = parse_opt("--threads", &args.threads)? {
        if !((1.0..=256.0).contains(&threads) && threads.fract() == 0.0) {
            return Err(Error::Unsupported(format!(
                "--threads must be a whole number from 1 to 256, got {threads}"
            ))
            .into());
        }
        engine.threads = threads as usize;
    }
    if let Some(lanes) = parse_opt("--lanes", &args.lanes)? {
        if !(lanes == 1.0 || crate::dynamics::batch::WIDTHS.iter().any(|w| *w as f64 == lanes)) {
            return Err(
                Error::Unsupported(format!("--lanes must be 1, 2, 4, 8, 16, 24 or 32, got {lanes}")).into()
            );
        }
        engine.lanes = lanes as usize;
    }
    let map = roa_map(&setup, &spec, args.refine, engine)?;
    if let Some(note) = &map.target_note
        && !matches!(args.format, RoaFormat::Json)
    {
        // (JSON carries it as `target_note`.)
        eprintln!("note: {note}");
    }
    let cells = map.outcome.iter().flatten().copied().zip(map.beyond.iter().flatten().copied());
    if let Some(beyond) = crate::dynamics::roa::beyond_text(&setup, cells) {
        // The map is what the equations give; that they were asked more than the actuator the
        // model describes is said, as `simulate` says it.
        eprintln!("warning: {beyond}");
    }
    let (xq, yq) = (&states[spec.x.state], &states[spec.y.state]);
    let text = match args.format {
        RoaFormat::Json => {
            let outcome: Vec<Vec<&str>> =
                map.outcome.iter().map(|row| row.iter().map(|o| o.as_str()).collect()).collect();
            let boundary: Vec<Value> = map
                .boundary
                .iter()
                .map(|p| json!({ "x": p.x, "y": p.y, "along": if p.along_x { xq.name } else { yq.name } }))
                .collect();
            let mut doc = json!({
                "system": setup.spec().name,
                "x_name": xq.name,
                "y_name": yq.name,
                "x": map.x,
                "y": map.y,
                "horizon": horizon,
                "tolerance": states.iter().zip(&spec.tol.0).filter_map(|(q, t)| Some((q.name.to_string(), json!((*t)?)))).collect::<Map<_, _>>(),
                "outcome": outcome,
                "input_beyond_range": map.beyond,
                "recovered_fraction": map.recovered_fraction(),
                "boundary": boundary,
                "refined": args.refine,
                "digest": format!("{:016x}", map.digest),
                "target": named_states(&setup, &map.target),
            });
            if let Some(note) = &map.target_note {
                doc["target_note"] = json!(note);
            }
            serde_json::to_string_pretty(&doc).map_err(|e| Failure::Runtime(e.to_string()))? + "\n"
        }
        RoaFormat::Csv => {
            let mut text =
                format!("{} [{}],{} [{}],outcome,input_beyond_range\n", xq.name, xq.unit, yq.name, yq.unit);
            for (j, row) in map.outcome.iter().enumerate() {
                for (i, o) in row.iter().enumerate() {
                    let beyond = u8::from(map.beyond[j][i]);
                    text.push_str(&format!("{:?},{:?},{},{beyond}\n", map.x[i], map.y[j], o.as_str()));
                }
            }
            text
        }
        RoaFormat::Png => return roa_figure(&setup, &spec, &map, args),
    };
    match args.out.as_deref().filter(|p| !is_stdout(p)) {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| Failure::Runtime(format!("cannot write '{}': {e}", path.display()))),
        None => write!(out, "{text}").map_err(io),
    }
}

/// Whether `--out` names standard output: `-`, as for most command-line tools.
fn is_stdout(path: &std::path::Path) -> bool {
    path.as_os_str() == "-"
}

/// `roa --format png`: the map as a picture with its axes, a title and what counts as recovered.
fn roa_figure(
    setup: &Setup,
    spec: &crate::dynamics::roa::RoaSpec,
    map: &crate::dynamics::roa::RoaMap,
    args: &RoaArgs,
) -> Result<(), Failure> {
    let states = setup.spec().states;
    let (xq, yq) = (&states[spec.x.state], &states[spec.y.state]);
    let horizon = spec.horizon;
    let x_eq = &map.target;
    let control = match setup.control.mode {
        crate::dynamics::ControlMode::Lqr => "LQR",
        crate::dynamics::ControlMode::OpenLoop => "open loop",
    };
    let limit = match (setup.control.u_max, setup.spec().inputs.first()) {
        (Some(u), Some(q)) => format!(", |{}| <= {} {}", q.name, fmt_num(u), q.unit),
        _ => String::new(),
    };
    // Each bound from the equilibrium: `|theta2 - 3.142| <= 0.01` about hanging.
    let bounded: Vec<String> = states
        .iter()
        .zip(&spec.tol.0)
        .zip(x_eq)
        .filter_map(|((q, t), &eq)| {
            let t = (*t)?;
            let from = match eq {
                // (A held state's rest of a rate, far inside the tolerance, is its zero.)
                eq if eq.abs() <= 1e-3 * t => q.name.to_string(),
                eq if eq < 0.0 => format!("{} + {}", q.name, fmt_short(-eq, 4)),
                eq => format!("{} - {}", q.name, fmt_short(eq, 4)),
            };
            Some(format!("|{from}| <= {}", fmt_num(t)))
        })
        .collect();
    let figure = super::render::RoaPicture {
        title: format!("Where {} recovers under {control}{limit}", setup.spec().name),
        subtitle: format!(
            "{} s horizon; recovered: {} at the horizon, never fell; {:.1} % of {} starts",
            fmt_num(horizon),
            bounded.join(", "),
            100.0 * map.recovered_fraction(),
            map.x.len() * map.y.len()
        ),
        x_label: format!("{} [{}]", xq.name, xq.unit),
        y_label: format!("{} [{}]", yq.name, yq.unit),
        equilibrium: Some((x_eq[spec.x.state], x_eq[spec.y.state])),
    };
    let path = args.out.as_deref().filter(|p| !is_stdout(p)).ok_or_else(|| {
        Failure::BadInput(
            "--format png needs --out FILE.png (a picture is not written to standard output)".into(),
        )
    })?;
    super::render::roa_png(path, map, &figure)
}
