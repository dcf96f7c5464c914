//! Scenario files and scenario links: what is exported loads back exactly (every bit of every
//! number), and every bad file is an error that names the key and says what is allowed.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::Vec3;
use lagrange_lab::dynamics::control::{Disturbance, Kick};
use lagrange_lab::dynamics::design::MAX_SEED;
use lagrange_lab::dynamics::{
    ControlMode, GainDesign, Integrator, LoopConfig, ObserverKind, Quantity, Setup, Signal, SystemKind,
    Waveform,
};
use lagrange_lab::platform::{percent_decode, percent_encode};
use lagrange_lab::render::camera::OrbitCamera;
use lagrange_lab::scenario::{Scenario, TimeSpec};
use proptest::prelude::*;

/// A value anywhere in a quantity's slider range, with a full random mantissa (not a round
/// number that would survive a lossy format by luck).
fn within(q: &'static Quantity) -> impl Strategy<Value = f64> {
    let (lo, hi) = q.slider_range();
    (0.0..=1.0_f64).prop_map(move |s| q.range.clamp(lo + (hi - lo) * s))
}

fn values(list: &'static [Quantity]) -> Vec<BoxedStrategy<f64>> {
    list.iter().map(|q| within(q).boxed()).collect()
}

/// Log-uniform in `[lo, hi]`.
fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (0.0..=1.0_f64).prop_map(move |s| lo * (hi / lo).powf(s))
}

fn signal(input: &'static Quantity) -> impl Strategy<Value = Signal> {
    let waveform = prop_oneof![
        Just(Waveform::Constant),
        Just(Waveform::Step),
        Just(Waveform::Sine),
        Just(Waveform::Square),
        Just(Waveform::Noise)
    ];
    (waveform, within(input), within(input), log_uniform(0.01, 100.0), 0.0..10.0_f64, 0u64..=MAX_SEED)
        .prop_map(|(waveform, offset, amplitude, frequency, delay, seed)| Signal {
            waveform,
            offset,
            amplitude,
            frequency,
            delay,
            seed,
        })
}

/// Any valid disturbance of one system.
fn disturbance(kind: SystemKind) -> impl Strategy<Value = Disturbance> {
    let n = kind.forced().len();
    let force = Quantity::new("f", "N", 0.0, lagrange_lab::dynamics::Range::closed(-100.0, 100.0), "");
    let force: &'static Quantity = Box::leak(Box::new(force));
    (0..n, signal(force)).prop_map(|(coordinate, signal)| Disturbance { coordinate, signal })
}

/// Any few valid kicks of one system (times and impulses of any digits).
fn kicks(kind: SystemKind) -> impl Strategy<Value = Vec<Kick>> {
    let n = kind.forced().len();
    prop::collection::vec(
        (0..n, -1e4..=1e4_f64, 0.0..=1e5_f64).prop_map(|(coordinate, impulse, at)| Kick {
            coordinate,
            impulse,
            at,
        }),
        0..4,
    )
}

fn camera() -> impl Strategy<Value = OrbitCamera> {
    (-10.0..10.0_f32, -1.5..=1.5_f32, 0.05..=500.0_f32, 0.06..2.9_f32, prop::array::uniform3(-5.0..5.0_f32))
        .prop_map(|(yaw, pitch, distance, fov_y, [x, y, z])| OrbitCamera {
            yaw,
            pitch,
            distance,
            fov_y,
            target: Vec3::new(x, y, z),
        })
}

fn integrator(default_dt: f64) -> impl Strategy<Value = Integrator> {
    prop_oneof![
        log_uniform(1e-5, 0.1).prop_map(Integrator::rk4),
        (log_uniform(1e-14, 0.1), log_uniform(1e-16, 1.0))
            .prop_map(move |(rtol, atol)| Integrator { dt: default_dt, ..Integrator::dopri5(rtol, atol) }),
    ]
}

/// Any map of a system's states (two different ones), drawn or not.
fn map_view(kind: SystemKind) -> impl Strategy<Value = lagrange_lab::scenario::MapView> {
    let n = kind.spec().states.len();
    (
        0..n,
        1..n,
        log_uniform(1e-4, 1e3),
        log_uniform(1e-4, 1e3),
        2..=lagrange_lab::dynamics::roa::MAX_CELLS,
        log_uniform(0.1, 100.0),
        log_uniform(1e-6, 10.0),
        log_uniform(1e-6, 10.0),
        any::<bool>(),
    )
        .prop_map(move |(x, shift, x_span, y_span, cells, horizon, x_tol, y_tol, on)| {
            lagrange_lab::scenario::MapView {
                settings: lagrange_lab::dynamics::roa::MapSettings {
                    x,
                    y: (x + shift) % n,
                    x_span,
                    y_span,
                    cells,
                    horizon,
                    x_tol,
                    y_tol,
                },
                on,
            }
        })
}

fn app_view(kind: SystemKind) -> impl Strategy<Value = lagrange_lab::scenario::AppView> {
    use lagrange_lab::dynamics::design::Weight;
    let spec = kind.spec();
    let (n, m) = (spec.states.len(), spec.inputs.len());
    let weights: Vec<Weight> = (0..n).map(Weight::Q).chain((0..m).map(Weight::R)).collect();
    let locus = prop::option::of(prop::sample::select(weights));
    (any::<bool>(), any::<bool>(), locus, 0.1..=4.0_f64).prop_map(|(analysis, ghost, locus, speed)| {
        lagrange_lab::scenario::AppView { analysis, ghost, locus, speed }
    })
}

fn time() -> impl Strategy<Value = TimeSpec> {
    let opt = || prop::option::of(0.0..100.0_f64);
    (opt(), opt(), opt(), opt(), opt()).prop_map(|(t_end, every, t, duration, fps)| TimeSpec {
        t_end,
        every,
        t,
        duration,
        fps,
    })
}

/// Any valid sampled loop for one system (noise and counts only where measured, counts only
/// on angles, an observer where not everything is measured).
fn sampling(kind: SystemKind) -> impl Strategy<Value = LoopConfig> {
    let spec = kind.spec();
    let n = spec.states.len();
    let rate = prop::option::of(log_uniform(0.5, 1e4));
    let measure = prop::collection::vec(any::<bool>(), n);
    let noise = prop::collection::vec(prop::option::of(log_uniform(1e-6, 0.1)), n);
    let counts = prop::collection::vec(prop::option::of(1u32..100_000), n);
    let weights =
        (prop::collection::vec(log_uniform(1e-9, 1.0), n), prop::collection::vec(log_uniform(1e-9, 1.0), n));
    let design = prop::option::of(values(spec.parameters));
    let choices = (0u32..5, any::<bool>(), any::<bool>(), 0u64..=MAX_SEED);
    (rate, measure, noise, counts, weights, design, choices).prop_map(
        move |(rate, mut measure, noise, counts, (w, v), design_params, (delay, discrete, kalman, seed))| {
            if measure.iter().all(|m| !m) {
                measure[0] = true;
            }
            let mut c = LoopConfig::new(spec);
            c.sample_rate = rate;
            // (A delay counts the controller's samples: it needs a sample rate.)
            c.delay = if rate.is_some() { delay } else { 0 };
            c.gain_design =
                if discrete && rate.is_some() { GainDesign::Discrete } else { GainDesign::Continuous };
            // Both filters, the continuous one for an odd seed.
            let filter = if seed % 2 == 1 { ObserverKind::KalmanContinuous } else { ObserverKind::Kalman };
            c.observer = if kalman || measure.iter().any(|m| !m) { filter } else { ObserverKind::None };
            c.noise =
                noise.iter().zip(&measure).map(|(v, m)| if *m { v.unwrap_or(0.0) } else { 0.0 }).collect();
            c.counts = counts
                .iter()
                .zip(&measure)
                .zip(spec.states)
                .map(|((k, m), q)| if *m && q.unit == "rad" { k.unwrap_or(0) } else { 0 })
                .collect();
            c.measure = measure;
            c.seed = seed;
            c.w = w;
            c.v = v;
            c.design_params = design_params;
            c
        },
    )
}

/// Any valid scenario of one system.
fn scenario(kind: SystemKind) -> impl Strategy<Value = Scenario> {
    let spec = kind.spec();
    let init: Vec<_> = spec.states.iter().map(|q| prop::option::of(within(q))).collect();
    let signals: Vec<_> = spec.inputs.iter().map(|q| prop::option::of(signal(q))).collect();
    let q = prop::collection::vec(log_uniform(1e-3, 1e3), spec.states.len());
    let r = prop::collection::vec(log_uniform(1e-3, 1e3), spec.inputs.len());
    let mode = prop_oneof![Just(ControlMode::OpenLoop), Just(ControlMode::Lqr)];
    let control = (mode, signals, q, r, values(spec.setpoints), prop::option::of(log_uniform(1e-3, 1e3)));
    let loop_config = (
        prop::option::of(sampling(kind)),
        prop::option::of(disturbance(kind)),
        kicks(kind),
        prop::option::of(map_view(kind)),
        app_view(kind),
    );
    (
        values(spec.parameters),
        init,
        control,
        integrator(spec.default_dt),
        prop::option::of(camera()),
        time(),
        loop_config,
    )
        .prop_map(
            move |(
                params,
                init,
                (mode, signals, q, r, setpoint, u_max),
                integrator,
                camera,
                time,
                sampling,
            )| {
                let mut setup = Setup::new(kind);
                setup.params = params;
                setup.init = init;
                setup.control.mode = mode;
                setup.control.signals = signals;
                if !spec.inputs.is_empty() {
                    setup.control.q = q;
                    setup.control.r = r;
                    setup.control.u_max = u_max;
                }
                setup.control.setpoint = setpoint;
                let (sampling, disturbance, kicks, map, view) = sampling;
                if let Some(sampling) = sampling {
                    setup.control.sampling = sampling;
                }
                setup.control.disturbance = disturbance;
                setup.control.kicks = kicks;
                setup.integrator = integrator;
                Scenario { setup, camera, time, map, view }
            },
        )
}

fn any_scenario() -> impl Strategy<Value = Scenario> {
    prop_oneof![
        scenario(SystemKind::Pulleys),
        scenario(SystemKind::Pendulum),
        scenario(SystemKind::Drone),
        scenario(SystemKind::Robot),
    ]
}

/// Loading what was exported gives back the same setup, bit for bit.
fn assert_same(a: &Scenario, b: &Scenario) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(a.setup.system, b.setup.system);
    assert_eq!(bits(&a.setup.params), bits(&b.setup.params));
    assert_eq!(bits(&a.setup.initial_state()), bits(&b.setup.initial_state()));
    assert_eq!(a.setup.control, b.setup.control);
    assert_eq!(a.setup.integrator, b.setup.integrator);
    assert_eq!(a.camera, b.camera);
    assert_eq!(a.time, b.time);
    assert_eq!(a.map, b.map);
    assert_eq!(a.view, b.view);
    assert_eq!(a.view.speed.to_bits(), b.view.speed.to_bits());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn exported_scenarios_load_back_exactly(s in any_scenario()) {
        let text = s.to_toml();
        let back = Scenario::from_toml(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        assert_same(&s, &back);
        // A fixed point: exporting the loaded scenario writes the same text.
        prop_assert_eq!(back.to_toml(), text);
    }

    #[test]
    fn scenario_links_decode_to_the_same_text(s in any_scenario()) {
        let text = s.to_toml();
        let encoded = percent_encode(&text);
        // A query value: nothing that would end it or be read as another parameter.
        prop_assert!(!encoded.contains(['&', '=', '#', '?', ' ', '\n', '+']));
        prop_assert_eq!(percent_decode(&encoded), Some(text));
    }

    #[test]
    fn any_text_survives_percent_encoding(text in "\\PC*") {
        prop_assert_eq!(percent_decode(&percent_encode(&text)), Some(text));
    }
}

#[test]
fn malformed_percent_encoding_is_refused() {
    for bad in ["%", "%4", "%zz", "%FF%FE"] {
        assert_eq!(percent_decode(bad), None, "{bad:?}");
    }
    assert_eq!(percent_decode("a+b%20c").as_deref(), Some("a b c"));
}

#[test]
fn the_shipped_scenarios_load_and_run() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scenarios");
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_same(&s, &Scenario::from_toml(&s.to_toml()).unwrap());
        let mut sim = s.setup.build().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        sim.advance_to(s.time.duration.unwrap_or(1.0)).unwrap();
        assert!(sim.state().iter().all(|v| v.is_finite()));
        seen.push(s.setup.system);
    }
    for kind in SystemKind::ALL {
        assert!(seen.contains(&kind), "no scenario for '{}' in docs/scenarios", kind.name());
    }
}

/// Every class of bad scenario: an error that names the key and says what is allowed.
#[test]
fn bad_scenarios_name_the_key_and_what_is_allowed() {
    let cases: &[(&str, &[&str])] = &[
        ("system = ", &["not valid TOML"]),
        ("[parameters]\nm = 1", &["'system'", "pulleys, pendulum, drone, robot"]),
        ("system = \"rocket\"", &["'system'", "rocket", "pulleys"]),
        ("system = 3", &["'system'", "expected a string"]),
        ("system = \"drone\"\ncolour = 1", &["'colour'", "allowed here", "parameters"]),
        ("system = \"drone\"\n[parameters]\nmass = 1", &["'parameters.mass'", "kv, R"]),
        ("system = \"drone\"\n[parameters]\nm = -1", &["'parameters.m'", "[1e-10, 100]", "-1"]),
        ("system = \"drone\"\n[parameters]\nm = nan", &["'parameters.m'", "NaN"]),
        (
            "system = \"drone\"\n[parameters]\nm = \"heavy\"",
            &["'parameters.m'", "expected a number", "string"],
        ),
        ("system = \"drone\"\nparameters = 1", &["'parameters'", "expected a table"]),
        ("system = \"pendulum\"\n[initial]\ntheta = inf", &["'initial.theta'", "inf"]),
        ("system = \"pendulum\"\n[initial]\npsi = 1", &["'initial.psi'", "theta", "phi"]),
        ("system = \"robot\"\n[control]\nmode = \"pid\"", &["'control.mode'", "open-loop", "lqr"]),
        ("system = \"robot\"\n[control]\ngain = 1", &["'control.gain'", "q, r, u_max"]),
        ("system = \"robot\"\n[control]\nq = [1, 2]", &["'control.q'", "4 weights", "theta1, theta2"]),
        ("system = \"robot\"\n[control]\nq = [1, -2, 1, 1]", &["'control.q'", "'theta2'", ">= 0", "-2"]),
        ("system = \"robot\"\n[control]\nr = [0]", &["'control.r'", "'tau'", "> 0"]),
        ("system = \"robot\"\n[control]\nr = 1", &["'control.r'", "expected an array"]),
        ("system = \"pendulum\"\n[control]\nq = [1, 1, 1, 1]", &["'control.q'", "no inputs"]),
        ("system = \"robot\"\n[control]\nu_max = 0", &["'control.u_max'", "> 0", "0"]),
        ("system = \"robot\"\n[control]\nsetpoint = { x = 1 }", &["'control.setpoint.x'", "theta1"]),
        ("system = \"robot\"\n[control.input.V]\nwaveform = \"sine\"", &["'control.input.V'", "tau"]),
        (
            "system = \"robot\"\n[control.input.tau]\nwaveform = \"saw\"",
            &["'control.input.tau.waveform'", "sine"],
        ),
        ("system = \"robot\"\n[control.input.tau]\nphase = 1", &["'control.input.tau.phase'", "frequency"]),
        ("system = \"robot\"\n[control.input.tau]\nfrequency = 0", &["'control.input.tau'", "(0, 10000] Hz"]),
        ("system = \"robot\"\n[control.input]\ntau = 1e9", &["'control.input.tau'", "[-50, 50] N m", "1e9"]),
        ("system = \"robot\"\n[integrator]\nmethod = \"euler\"", &["'integrator.method'", "rk4 or dopri5"]),
        ("system = \"robot\"\n[integrator]\ndt = 1", &["'integrator'", "(0, 0.1]"]),
        ("system = \"robot\"\n[integrator]\nsteps = 1", &["'integrator.steps'", "dt"]),
        ("system = \"robot\"\n[camera]\ndistance = 1e6", &["'camera'", "distance in"]),
        ("system = \"robot\"\n[camera]\ntarget = [0, 1]", &["'camera.target'", "3 numbers"]),
        ("system = \"robot\"\n[camera]\nzoom = 2", &["'camera.zoom'", "distance"]),
        ("system = \"robot\"\n[time]\nt = -1", &["'time.t'", ">= 0"]),
        ("system = \"robot\"\n[time]\nstart = 1", &["'time.start'", "t_end"]),
        (
            "system = \"robot\"\n[control.disturbance]\ncoordinate = \"x\"",
            &["'control.disturbance.coordinate'", "theta1, theta2"],
        ),
        (
            "system = \"robot\"\n[control.disturbance]\ncoordinate = \"theta2\"\nwaveform = \"noise\"\nfrequency = 0",
            &["'control.disturbance'", "(0, 10000] Hz"],
        ),
        (
            "system = \"robot\"\n[[control.kick]]\ncoordinate = \"x\"\nimpulse = 1\nat = 0",
            &["'control.kick.0.coordinate'", "theta1, theta2"],
        ),
        (
            "system = \"robot\"\n[[control.kick]]\ncoordinate = \"theta2\"\nimpulse = 1\nat = 0\n[[control.kick]]\ncoordinate = \"theta2\"\nimpulse = 1e9\nat = 1",
            &["'control.kick.1'", "impulse of the kick on 'theta2'", "1e9"],
        ),
        (
            "system = \"robot\"\n[[control.kick]]\ncoordinate = \"theta2\"\nimpulse = 1\nat = -1",
            &["'control.kick.0'", "time of the kick", "[0, 1e5] s"],
        ),
        (
            "system = \"robot\"\n[[control.kick]]\ncoordinate = \"theta2\"\nat = 1",
            &["'control.kick.0'", "missing field `impulse`"],
        ),
        (
            "system = \"robot\"\n[control.disturbance]\nwaveform = \"sine\"",
            &["'control.disturbance'", "missing field `coordinate`"],
        ),
        ("system = \"robot\"\n[control.sampling]\nrate = 1", &["'control.sampling.rate'", "sample_rate"]),
        (
            "system = \"robot\"\n[control.sampling]\nsample_rate = 0",
            &["'control.sampling.sample_rate'", "(0, 100000] Hz"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\ndelay = 1.5",
            &["'control.sampling.delay'", "whole number"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\nmeasure = [\"x\"]",
            &["'control.sampling.measure'", "theta1"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\nmeasure = [\"theta1\"]",
            &["'control.sampling.measure'", "needs an observer"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\nnoise = { theta2 = -1 }",
            &["'control.sampling.noise.theta2'", "noise on 'theta2'"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\ncounts = { theta1_dot = 10 }",
            &["'control.sampling.counts.theta1_dot'", "for angles"],
        ),
        ("system = \"robot\"\n[control.sampling]\nseed = -1", &["'control.sampling.seed'", "whole number"]),
        ("system = \"robot\"\n[map]\nx = \"theta9\"", &["'map.x'", "theta9"]),
        ("system = \"robot\"\n[map]\ncells = 100", &["'map.cells'", "whole number from 2 to 64"]),
        ("system = \"robot\"\n[map]\ncells = 1", &["'map.cells'", "whole number from 2 to 64"]),
        // `y` left at its default, the state `x` took: the table as a whole is wrong.
        ("system = \"robot\"\n[map]\nx = \"theta2_dot\"", &["'map'", "two different states"]),
        ("system = \"robot\"\n[map]\nx = \"theta1\"\ny = \"theta1\"", &["'map.y'", "two different states"]),
        ("system = \"robot\"\n[map]\nhorizon = 0", &["'map.horizon'", "horizon"]),
        ("system = \"robot\"\n[map]\ntol = -1", &["'map.tol'", "tolerance on theta2 [rad]"]),
        ("system = \"robot\"\n[map]\ny_tol = 0", &["'map.y_tol'", "tolerance on theta2_dot [rad/s]"]),
        ("system = \"robot\"\n[map]\ntol = 0.1\nx_tol = 0.2", &["'map.tol'", "not both"]),
        ("system = \"robot\"\n[map]\ny_span = inf", &["'map.y_span'", "span ± theta2_dot"]),
        ("system = \"robot\"\n[map]\nzoom = 2", &["'map.zoom'"]),
        ("system = \"robot\"\n[view]\nlocus = \"q9\"", &["'view.locus'", "q1, q2, q3, q4, r1"]),
        ("system = \"robot\"\n[view]\nspeed = 10", &["'view.speed'", "[0.1, 4]"]),
        ("system = \"robot\"\n[view]\nspeed = 0", &["'view.speed'", "[0.1, 4]"]),
        ("system = \"robot\"\n[view]\nghost = 1", &["'view.ghost'"]),
        ("system = \"robot\"\n[view]\npanel = true", &["'view.panel'"]),
        (
            "system = \"robot\"\n[control.sampling]\nobserver = \"luenberger\"",
            &["'control.sampling.observer'", "kalman"],
        ),
        (
            "system = \"robot\"\n[control.sampling]\ndesign_params = { m9 = 1 }",
            &["'control.sampling.design_params.m9'", "m1"],
        ),
    ];
    for (text, needles) in cases {
        let e = match Scenario::from_toml(text) {
            Ok(_) => panic!("accepted a bad scenario:\n{text}"),
            Err(e) => e.to_string(),
        };
        assert_eq!(e.lines().count(), 1, "not one line: {e}");
        for needle in *needles {
            assert!(e.contains(needle), "{text:?}\n  gave {e:?}\n  which does not mention {needle:?}");
        }
    }
}

/// A link's scenario with wrong keys: those keys are left out (each with its error, the first
/// with its position) and the rest applies; nothing applies where the text is not TOML, the
/// system is wrong, or too many keys are.
#[test]
fn a_link_with_wrong_keys_keeps_the_rest() {
    let good = "system = \"robot\"\n[initial]\ntheta2 = 0.3\n[control]\nmode = \"lqr\"\nu_max = 5\n";
    // A text without a wrong key reads as `from_toml` reads it.
    let (s, errors) = Scenario::from_toml_lenient(good);
    assert!(errors.is_empty());
    assert_eq!(s.unwrap().to_toml(), Scenario::from_toml(good).unwrap().to_toml());

    let text = format!(
        "{good}q = [1, 2]\nsampling = {{ sample_rate = 100, noise = [0.05] }}\n[parameters]\nm1 = -1\n"
    );
    let (s, errors) = Scenario::from_toml_lenient(&text);
    let s = s.expect("the rest applies");
    let messages: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
    assert_eq!(errors.len(), 3, "{messages:?}");
    for key in ["'control.sampling.noise'", "'control.q'", "'parameters.m1'"] {
        assert!(messages.iter().any(|m| m.contains(key)), "{key} not in {messages:?}");
    }
    assert!(messages[0].contains("line"), "the first error keeps its position: {}", messages[0]);
    assert!(messages[1..].iter().all(|m| !m.contains("line")), "{messages:?}");
    // What was left out has its default; the rest is the link's.
    let defaults = Setup::new(SystemKind::Robot);
    assert_eq!(s.setup.system, SystemKind::Robot);
    assert_eq!(s.setup.control.mode, ControlMode::Lqr);
    assert_eq!(s.setup.control.u_max, Some(5.0));
    assert_eq!(s.setup.control.q, defaults.control.q);
    assert_eq!(s.setup.params, defaults.params);
    assert_eq!(s.setup.initial_state()[1], 0.3);
    assert_eq!(s.setup.control.sampling.sample_rate, Some(100.0), "the rate stays");

    // A wrong element of an array takes the array: the kicks.
    let kicks = format!("{good}[[control.kick]]\ncoordinate = \"x\"\nimpulse = 1\nat = 0\n");
    let (s, errors) = Scenario::from_toml_lenient(&kicks);
    assert_eq!(errors.len(), 1);
    assert!(s.expect("the rest applies").setup.control.kicks.is_empty());

    // Nothing applies: not TOML, a wrong system, more wrong keys than the limit.
    for text in ["system = ", "system = \"rocket\"\n[control]\nmode = \"lqr\"", "[control]\nmode = \"lqr\""] {
        let (s, errors) = Scenario::from_toml_lenient(text);
        assert!(s.is_none() && errors.len() == 1, "{text}: {errors:?}");
    }
    let many: String = std::iter::once("system = \"robot\"\n[parameters]\n".to_string())
        .chain((0..12).map(|i| format!("wrong{i} = 1\n")))
        .collect();
    let (s, errors) = Scenario::from_toml_lenient(&many);
    assert!(s.is_none());
    assert_eq!(errors.len(), lagrange_lab::scenario::LINK_LEFT_OUT_MAX + 1);
}

/// The loop's settings are checked together (what is measured decides where noise may be), and
/// the error names the key of the one it is about, with its line; a link then leaves out that
/// key alone and keeps the rest of the table.
#[test]
fn a_loop_setting_that_the_others_rule_out_is_named_and_left_out_alone() {
    let head = "system = \"robot\"\n[control]\nmode = \"lqr\"\n[control.sampling]\nsample_rate = 50\n\
                seed = 7\nmeasure = [\"theta2\", \"theta2_dot\", \"theta1\", \"theta1_dot\"]\n";
    let cases = [
        // Noise on a state that is not measured.
        (
            "measure = [\"theta1\", \"theta2\"]\nobserver = \"kalman\"\nnoise = { theta2_dot = 0.01, theta2 = 0.001 }\n",
            "control.sampling.noise.theta2_dot",
        ),
        ("counts = { theta1_dot = 100 }\n", "control.sampling.counts.theta1_dot"),
        ("measure = [\"theta2\"]\n", "control.sampling.measure"),
        ("measure = []\n", "control.sampling.measure"),
        ("w = [1, 1]\n", "control.sampling.w"),
        ("v = [1e-6, 0, 1e-6, 1e-6]\n", "control.sampling.v"),
    ];
    for (extra, key) in cases {
        // `measure` given twice is not TOML: the head's is replaced.
        let text = if extra.starts_with("measure") {
            format!(
                "{}{extra}",
                head.replace("measure = [\"theta2\", \"theta2_dot\", \"theta1\", \"theta1_dot\"]\n", "")
            )
        } else {
            format!("{head}{extra}")
        };
        let e = Scenario::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains(&format!("'{key}'")) && e.contains("line"), "{extra}: {e}");
        let (s, errors) = Scenario::from_toml_lenient(&text);
        let s = s.unwrap_or_else(|| panic!("{extra}: the rest applies: {errors:?}"));
        assert_eq!(errors.len(), 1, "{extra}: {errors:?}");
        let sampling = &s.setup.control.sampling;
        assert_eq!(
            (sampling.sample_rate, sampling.seed),
            (Some(50.0), 7),
            "{extra}: the rest of the table stays"
        );
    }
    // The other noise stays where only one is wrong.
    let text = format!(
        "{}measure = [\"theta1\", \"theta2\"]\nobserver = \"kalman\"\nnoise = {{ theta2_dot = 0.01, theta2 = 0.001 }}\n",
        head.replace("measure = [\"theta2\", \"theta2_dot\", \"theta1\", \"theta1_dot\"]\n", "")
    );
    let (s, _) = Scenario::from_toml_lenient(&text);
    let sampling = s.unwrap().setup.control.sampling;
    assert_eq!((sampling.noise[3], sampling.noise[1]), (0.0, 0.001));
    assert_eq!(sampling.measured(), vec![0, 1]);
    // A delay without a sample rate names the delay.
    let e =
        Scenario::from_toml("system = \"robot\"\n[control.sampling]\ndelay = 2\n").unwrap_err().to_string();
    assert!(e.contains("'control.sampling.delay'"), "{e}");
    let e = Scenario::from_toml("system = \"robot\"\n[control.sampling]\ngain_design = \"discrete\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("'control.sampling.gain_design'"), "{e}");
}

/// `v` may give one value per measured state, as `--v` does (in state order), or one per state;
/// any other count is refused, naming the key. Either way the file written back has one per
/// state and reads back the same.
#[test]
fn v_takes_one_value_per_measured_state_or_per_state() {
    let head = "system = \"robot\"\n[control]\nmode = \"lqr\"\n[control.sampling]\nsample_rate = 50\n\
                measure = [\"theta2\", \"theta1\"]\nobserver = \"kalman\"\n";
    let short = Scenario::from_toml(&format!("{head}v = [1e-6, 4e-6]\n")).unwrap();
    let v = &short.setup.control.sampling.v;
    assert_eq!((v[0], v[1]), (1e-6, 4e-6), "in state order: theta1, then theta2");
    let full = Scenario::from_toml(&format!("{head}v = [1e-6, 4e-6, {}, {}]\n", v[2], v[3])).unwrap();
    assert_eq!(full.setup.control.sampling.v, *v);
    assert_same(&short, &Scenario::from_toml(&short.to_toml()).unwrap());
    let e = Scenario::from_toml(&format!("{head}v = [1e-6, 4e-6, 1e-6]\n")).unwrap_err().to_string();
    assert!(e.contains("'control.sampling.v'") && e.contains("one value per state"), "{e}");
}

/// A wrong key of the map's table costs that key alone in a link: the map still opens, with
/// the rest of its settings.
#[test]
fn a_wrong_map_key_in_a_link_leaves_the_rest_of_the_map() {
    for (bad, key) in [
        ("cells = 1", "map.cells"),
        ("cells = 500", "map.cells"),
        ("horizon = 1e9", "map.horizon"),
        ("tol = 0", "map.tol"),
        ("x_tol = -1", "map.x_tol"),
        ("y_tol = nan", "map.y_tol"),
        ("x_span = -1", "map.x_span"),
    ] {
        let text = format!("system = \"robot\"\n[map]\n{bad}\nx_span = 0.3\ny_span = 2\non = true\n");
        let text = if key == "map.x_span" { text.replace("x_span = 0.3\n", "") } else { text };
        let (s, errors) = Scenario::from_toml_lenient(&text);
        let s = s.unwrap_or_else(|| panic!("{bad}: {errors:?}"));
        assert_eq!(errors.len(), 1, "{bad}: {errors:?}");
        assert!(errors[0].to_string().contains(&format!("'{key}'")), "{bad}: {}", errors[0]);
        let map = s.map.expect("the map stays");
        let default = lagrange_lab::lab::MapSettings::default_for(SystemKind::Robot);
        assert!(map.on, "{bad}: the map still opens");
        assert_eq!(map.settings.y_span, 2.0, "{bad}");
        assert_eq!(map.settings.cells, default.cells, "{bad}");
        assert_eq!(map.settings.horizon, default.horizon, "{bad}");
    }
}

/// Each axis of the map has its own tolerance (`x_tol`, `y_tol`); `tol`, as links wrote it
/// before, sets both, and a link that has it still opens on the same map. The text written back
/// names each.
#[test]
fn the_map_keeps_a_tolerance_per_axis_and_reads_tol_as_both() {
    let own = Scenario::from_toml("system = \"drone\"\n[map]\nx_tol = 0.002\ny_tol = 5\n").unwrap();
    let settings = &own.map.as_ref().unwrap().settings;
    assert_eq!((settings.x_tol, settings.y_tol), (0.002, 5.0));
    let text = own.to_toml();
    assert!(text.contains("x_tol = 0.002\ny_tol = 5.0\n"), "{text}");
    assert_eq!(Scenario::from_toml(&text).unwrap().map, own.map);
    // One given: the other stays at the default.
    let one = Scenario::from_toml("system = \"drone\"\n[map]\ny_tol = 5\n").unwrap();
    let default = lagrange_lab::lab::MapSettings::default_for(SystemKind::Drone);
    assert_eq!(one.map.unwrap().settings.x_tol, default.x_tol);
    // The old spelling: both at once.
    let both = Scenario::from_toml("system = \"robot\"\n[map]\ntol = 0.05\n").unwrap();
    let settings = both.map.unwrap().settings;
    assert_eq!((settings.x_tol, settings.y_tol), (0.05, 0.05));
}

/// A link whose values are each in range but leave the controller without a design keeps the
/// rest: the weight that is the cause is left out (Q where it leaves a mode unweighted, R where
/// the two are too far apart), the run stays under LQR, and the notice gives the design's
/// reason. Where the parameters themselves rule out a design, the link runs open loop.
#[test]
fn a_link_whose_controller_has_no_design_leaves_out_the_weight_alone() {
    let defaults = Setup::new(SystemKind::Robot).control;
    let base = "system = \"robot\"\n[initial]\ntheta2 = 0.2\n[control]\nmode = \"lqr\"\nu_max = 5\n";
    for (extra, key) in [
        ("q = [1, 100, 1, 10]\nr = [1e300]\n", "control.r"),
        ("q = [1, 0, 1, 10]\nr = [1e-300]\n", "control.r"),
        ("q = [0, 100, 1, 10]\n", "control.q"),
    ] {
        let text = format!("{base}{extra}");
        assert!(Scenario::from_toml(&text).is_ok(), "each value is in range: {extra}");
        let (s, errors) = Scenario::from_toml_lenient(&text);
        let s = s.unwrap_or_else(|| panic!("{extra}: nothing applied: {errors:?}"));
        assert_eq!(errors.len(), 1, "{extra}: {errors:?}");
        let message = errors[0].to_string();
        assert!(message.contains(&format!("'{key}'")) && message.contains("LQR"), "{extra}: {message}");
        assert_eq!(s.setup.control.mode, ControlMode::Lqr, "{extra}");
        assert_eq!(s.setup.control.u_max, Some(5.0));
        assert_eq!(s.setup.initial_state()[1], 0.2);
        if key == "control.r" {
            assert_eq!(s.setup.control.r, defaults.r);
        } else {
            assert_eq!(s.setup.control.q, defaults.q);
        }
        assert!(s.setup.build().is_ok());
    }
    // An observer that cannot see a mode that does not decay: what is measured is left out
    // (all measured, then), the rest of the loop stays.
    let text = format!(
        "{base}[control.sampling]\nsample_rate = 50\nmeasure = [\"theta2\"]\nobserver = \"kalman\"\n"
    );
    let (s, errors) = Scenario::from_toml_lenient(&text);
    let s = s.expect("the rest applies");
    assert_eq!(errors.len(), 1, "{errors:?}");
    let message = errors[0].to_string();
    assert!(
        message.contains("'control.sampling.measure'") && message.contains("not observable"),
        "{message}"
    );
    assert_eq!(s.setup.control.sampling.sample_rate, Some(50.0));
    assert_eq!(s.setup.control.sampling.measured(), vec![0, 1, 2, 3]);
    assert!(s.setup.build().is_ok());
}
