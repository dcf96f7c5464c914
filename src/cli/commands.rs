//! What each command prints.

use std::io::Write;

use serde_json::{Map, Value, json};

use super::args::{Command, SimulateArgs, SimulateFormat, SystemsFormat, parse_list, parse_opt};
use super::failure::Failure;
use crate::dynamics::spec::fmt_num;
use crate::dynamics::{Error, Linearization, LqrDesign, Setup, SystemKind};

pub fn dispatch(command: Command, out: &mut impl Write) -> Result<(), Failure> {
    let write_json = |out: &mut dyn Write, v: &Value| -> Result<(), Failure> {
        let text = serde_json::to_string_pretty(v).map_err(|e| Failure::Runtime(e.to_string()))?;
        writeln!(out, "{text}").map_err(|e| Failure::Runtime(e.to_string()))
    };
    match command {
        Command::Systems { format } => systems(format, out),
        Command::Simulate(args) => simulate(&args, out),
        Command::Equilibrium(args) => {
            let (setup, _) = args.system.setup()?;
            let lin = setup.linearize()?;
            write_json(
                out,
                &json!({ "x_eq": named_states(&setup, &lin.x_eq), "u_eq": named_inputs(&setup, &lin.u_eq) }),
            )
        }
        Command::Linearize(args) => {
            let (setup, _) = args.system.setup()?;
            let lin = setup.linearize()?;
            write_json(out, &Value::Object(linearization_json(&setup, &lin)))
        }
        Command::Lqr(args) => {
            let (mut setup, _) = args.system.setup()?;
            if let Some(q) = &args.q {
                setup.control.q = parse_list("--q", q)?;
            }
            if let Some(r) = &args.r {
                setup.control.r = parse_list("--r", r)?;
            }
            let (lin, design) = setup.lqr()?;
            write_json(out, &Value::Object(lqr_json(&setup, &lin, &design)))
        }
        Command::Snapshot(args) => super::render::snapshot(&args),
        Command::Record(args) => super::render::record(&args),
    }
}

fn io(e: std::io::Error) -> Failure {
    Failure::Runtime(e.to_string())
}

fn systems(format: SystemsFormat, out: &mut impl Write) -> Result<(), Failure> {
    match format {
        SystemsFormat::Json => {
            let list: Vec<_> = SystemKind::ALL.iter().map(|k| k.spec_json()).collect();
            let text = serde_json::to_string_pretty(&list).map_err(|e| Failure::Runtime(e.to_string()))?;
            writeln!(out, "{text}").map_err(io)
        }
        SystemsFormat::Text => {
            for kind in SystemKind::ALL {
                let spec = kind.spec();
                let x0 = kind.default_state(&spec.default_params());
                writeln!(out, "{} — {}", spec.name, spec.description).map_err(io)?;
                writeln!(out, "  states:").map_err(io)?;
                for (q, d) in spec.states.iter().zip(&x0) {
                    writeln!(
                        out,
                        "    {:<12} {:<8} default {:<12} {}",
                        q.name,
                        q.unit,
                        fmt_num(*d),
                        q.description
                    )
                    .map_err(io)?;
                }
                if !spec.inputs.is_empty() {
                    writeln!(out, "  inputs:").map_err(io)?;
                    for q in spec.inputs {
                        writeln!(
                            out,
                            "    {:<12} {:<8} {:<22} {}",
                            q.name,
                            q.unit,
                            q.range.to_string(),
                            q.description
                        )
                        .map_err(io)?;
                    }
                }
                writeln!(out, "  parameters:").map_err(io)?;
                for q in spec.parameters {
                    writeln!(
                        out,
                        "    {:<12} {:<10} default {:<10} {:<16} {}",
                        q.name,
                        q.unit,
                        fmt_num(q.default),
                        q.range.to_string(),
                        q.description
                    )
                    .map_err(io)?;
                }
                if !spec.setpoints.is_empty() {
                    let names: Vec<_> = spec.setpoints.iter().map(|q| q.name).collect();
                    writeln!(out, "  setpoints: {}", names.join(", ")).map_err(io)?;
                }
                writeln!(out).map_err(io)?;
            }
            Ok(())
        }
    }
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

fn linearization_json(setup: &Setup, lin: &Linearization) -> Map<String, Value> {
    let spec = setup.spec();
    let mut m = Map::new();
    m.insert("system".into(), json!(spec.name));
    m.insert("state_names".into(), json!(spec.names(crate::dynamics::QuantityKind::State)));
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
    m
}

fn lqr_json(setup: &Setup, lin: &Linearization, design: &LqrDesign) -> Map<String, Value> {
    let mut m = linearization_json(setup, lin);
    m.insert("Q".into(), json!(setup.control.q));
    m.insert("R".into(), json!(setup.control.r));
    m.insert("K".into(), rows(&design.k));
    m.insert("P".into(), rows(&design.p));
    m.insert("closed_loop_eigenvalues".into(), complex_list(&design.closed_loop));
    m.insert("riccati_residual".into(), json!(design.residual));
    m
}

/// Sample times `0, every, 2 every, ...` up to and including `t_end`, computed from integers so
/// they do not drift.
pub fn sample_times(t_end: f64, every: f64) -> Vec<f64> {
    let n = (t_end / every * (1.0 + 1e-12)).floor() as u64;
    let mut times: Vec<f64> = (0..=n).map(|k| k as f64 * every).collect();
    if let Some(&last) = times.last()
        && t_end - last > 1e-9 * every
    {
        times.push(t_end);
    }
    times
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

fn simulate(args: &SimulateArgs, out: &mut impl Write) -> Result<(), Failure> {
    let (setup, scenario) = args.run.setup()?;
    let (t_end, every) = time_args(&args.t_end, &args.every, scenario.as_ref(), setup.integrator.dt)?;
    let mut sim = setup.build()?;
    let spec = setup.spec();

    let mut samples = Vec::new();
    let mut failure = None;
    for t in sample_times(t_end, every) {
        if let Err(e) = sim.advance_to(t) {
            failure = Some(e);
            break;
        }
        samples.push((sim.t(), sim.state(), sim.input()));
    }

    match args.format {
        SimulateFormat::Json => {
            let params = named(spec.parameters.iter().map(|q| q.name), &setup.params);
            let mut doc = Map::new();
            doc.insert("system".into(), json!(spec.name));
            doc.insert("params".into(), params);
            doc.insert("state_names".into(), json!(spec.names(crate::dynamics::QuantityKind::State)));
            doc.insert("input_names".into(), json!(spec.names(crate::dynamics::QuantityKind::Input)));
            doc.insert(
                "samples".into(),
                Value::Array(samples.iter().map(|(t, x, u)| json!({ "t": t, "x": x, "u": u })).collect()),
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
            let mut header = vec!["t"];
            header.extend(spec.states.iter().map(|q| q.name));
            header.extend(spec.inputs.iter().map(|q| q.name));
            writeln!(out, "{}", header.join(",")).map_err(io)?;
            for (t, x, u) in &samples {
                let mut row = vec![t.to_string()];
                row.extend(x.iter().chain(u).map(|v| v.to_string()));
                writeln!(out, "{}", row.join(",")).map_err(io)?;
            }
        }
    }
    match failure {
        Some(e @ Error::Diverged { .. }) => Err(Failure::Runtime(e.to_string())),
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}
