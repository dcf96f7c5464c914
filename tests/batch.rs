//! Batched runs (lanes side by side) against plain runs of the scalar core: for every system,
//! under open-loop inputs and LQR with saturation, with events (the robot falling and lifting,
//! the drone's rotor sticking, its load touching down), every lane width gives the very run
//! that `advance_to` gives, bit for bit: end state, events, step count, the inputs' work.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::{ControlMode, Event, Integrator, Setup, Simulation, SystemKind, batch, trig};

/// A repeatable pseudo-random sequence in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// What a run is compared by.
#[derive(Debug, PartialEq)]
struct End {
    t: u64,
    state: Vec<u64>,
    events: Vec<(u64, &'static str)>,
    steps: u64,
    work: u64,
    /// An input beyond its declared range on the way (the runs' inputs are watched).
    beyond: bool,
    failed: Option<String>,
}

fn end_of(sim: &dyn Simulation, result: lagrange_lab::dynamics::Result<()>) -> End {
    End {
        t: sim.t().to_bits(),
        state: sim.state().iter().map(|v| v.to_bits()).collect(),
        events: sim.events().iter().map(|e: &Event| (e.t.to_bits(), e.kind.as_str())).collect(),
        steps: sim.stats().steps,
        work: sim.input_work().to_bits(),
        beyond: sim.input_beyond(),
        failed: result.err().map(|e| e.to_string()),
    }
}

/// Starts around the default state: each state moved by up to `spread` times its scale.
fn starts(setup: &Setup, count: usize, spread: &[f64], seed: u64) -> Vec<Vec<f64>> {
    let x0 = setup.initial_state();
    let mut rng = Lcg(seed);
    (0..count)
        .map(|_| x0.iter().zip(spread).map(|(x, s)| x + s * (2.0 * rng.next() - 1.0)).collect())
        .filter(|x: &Vec<f64>| {
            let mut probe = setup.clone();
            probe.init = x.iter().copied().map(Some).collect();
            probe.build().is_ok()
        })
        .collect()
}

/// Runs every start alone and in every lane width, with the inputs watched, and checks that
/// each lane ends as its run alone does; returns how many met an event and how many went
/// beyond an input's range.
fn compare_watched(setup: &Setup, starts: &[Vec<f64>], t_end: f64) -> (usize, usize) {
    let mut template = setup.build().unwrap();
    template.watch_inputs(true);
    let plain: Vec<End> = starts
        .iter()
        .map(|x| {
            let mut sim = template.restarted_at(x);
            let result = sim.advance_to(t_end);
            end_of(sim.as_ref(), result)
        })
        .collect();
    for width in [1].into_iter().chain(batch::WIDTHS).chain([0]) {
        let mut got: Vec<Option<End>> = (0..starts.len()).map(|_| None).collect();
        let mut queue = starts.iter().cloned().enumerate();
        template.run_batch(t_end, width, &mut || queue.next(), &|_| false, None, &mut |i, sim, result| {
            got[i] = Some(end_of(sim, result));
        });
        for (i, (p, g)) in plain.iter().zip(&got).enumerate() {
            assert_eq!(
                Some(p),
                g.as_ref(),
                "{}: start {i} {:?} with {width} lanes",
                setup.system.name(),
                starts[i]
            );
        }
    }
    (plain.iter().filter(|e| !e.events.is_empty()).count(), plain.iter().filter(|e| e.beyond).count())
}

fn compare(setup: &Setup, starts: &[Vec<f64>], t_end: f64) -> usize {
    compare_watched(setup, starts, t_end).0
}

/// Unsaturated, the controller asks the robot's motor for more than its declared ±50 N m from
/// the larger starts: each lane notes it as its run alone does, at the same steps (a lane that
/// goes beyond at one step and a run that goes beyond at another would still agree at the end,
/// so the starts straddle the edge: some go beyond by a little, some stay within by a little).
#[test]
fn the_lanes_note_an_input_beyond_its_range_as_the_scalar_run_does() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let starts = starts(&setup, 64, &[0.5, 0.9, 1.0, 5.0], 7);
    let (_, beyond) = compare_watched(&setup, &starts, 3.0);
    assert!(beyond >= 8 && beyond + 8 <= starts.len(), "{beyond} of {} went beyond", starts.len());
    // Saturated at the range's end: none.
    setup.control.u_max = Some(50.0);
    assert_eq!(compare_watched(&setup, &starts, 3.0).1, 0);
}

#[test]
fn the_robot_in_lanes_is_the_scalar_robot() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    // Tilts up to the floor: some recover, some fall (and lie there), some lift again.
    let starts = starts(&setup, 61, &[1.0, 1.2, 2.0, 4.0], 1);
    let with_events = compare(&setup, &starts, 6.0);
    assert!(with_events >= 10, "only {with_events} runs met an event");
    // Open loop: a constant torque, falls and liftoffs.
    setup.control.mode = ControlMode::OpenLoop;
    setup.set_input("tau", 2.0).unwrap();
    let with_events = compare(&setup, &starts, 4.0);
    assert!(with_events >= 10, "only {with_events} open-loop runs met an event");
}

/// The robot's RK4 stages turn the step's `sin`/`cos` by their small increment of the tilt, and
/// take a whole `sin`/`cos` where the increment is larger than [`trig::ROTATE_MAX`]: with long
/// steps and fast tilting, lanes of a batch take one or the other in the same stage, and each is
/// still its scalar run.
#[test]
fn the_robot_in_lanes_is_the_scalar_robot_where_stages_turn_too_far() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    let dt = 4e-3;
    setup.set_integrator(Integrator::rk4(dt)).unwrap();
    let starts = starts(&setup, 48, &[0.5, 0.8, 2.0, 12.0], 5);
    // Some starts turn a stage beyond the limit at once, others do not.
    let far = starts.iter().filter(|x| (dt * x[3]).abs() > trig::ROTATE_MAX).count();
    assert!(far >= 5 && far + 5 <= starts.len(), "{far} of {} starts turn far", starts.len());
    compare(&setup, &starts, 3.0);
}

#[test]
fn the_swinging_robot_in_lanes_is_the_scalar_robot() {
    // With r >= L the body swings round, and the controller's error in the tilt wraps
    // (`wrap_angle`): upright and hanging, from starts that go over and past pi.
    for hanging in [false, true] {
        let mut setup = Setup::new(SystemKind::Robot);
        setup.set_param("r", 0.5).unwrap();
        if hanging {
            setup.set_setpoint("theta2", std::f64::consts::PI).unwrap();
        }
        setup.control.mode = ControlMode::Lqr;
        setup.control.u_max = Some(5.0);
        let starts = starts(&setup, 48, &[0.5, 4.0, 2.0, 12.0], 6);
        assert!(starts.iter().any(|x| x[1].abs() > std::f64::consts::PI));
        compare(&setup, &starts, 3.0);
    }
}

#[test]
fn the_drone_in_lanes_is_the_scalar_drone() {
    let mut setup = Setup::new(SystemKind::Drone);
    let spread: Vec<f64> =
        setup.spec().states.iter().map(|q| if q.unit == "rad/s" { 50.0 } else { 0.05 }).collect();
    let starts = starts(&setup, 40, &spread, 2);
    let with_events = compare(&setup, &starts, 3.0);
    assert!(with_events >= 5, "only {with_events} runs met an event");
    setup.control.mode = ControlMode::Lqr;
    compare(&setup, &starts, 3.0);
}

#[test]
fn the_pendulum_and_the_pulleys_in_lanes_are_the_scalar_ones() {
    let setup = Setup::new(SystemKind::Pendulum);
    let starts_p = starts(&setup, 24, &[0.5, 1.0, 1.0, 1.0], 3);
    compare(&setup, &starts_p, 2.0);
    let mut setup = Setup::new(SystemKind::Pulleys);
    let spread = vec![0.05; setup.spec().states.len()];
    let starts_q = starts(&setup, 24, &spread, 4);
    compare(&setup, &starts_q, 2.0);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(1.0);
    compare(&setup, &starts_q, 2.0);
}

#[test]
fn a_run_can_stop_early_and_the_lane_takes_the_next_start() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    let template = setup.build().unwrap();
    let starts: Vec<Vec<f64>> = (0..20).map(|k| vec![0.0, -1.2 + 0.12 * k as f64, 0.0, 0.0]).collect();
    let mut ends = vec![None; starts.len()];
    let mut queue = starts.iter().cloned().enumerate();
    let fell = |events: &[Event]| events.iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell);
    template.run_batch(10.0, 4, &mut || queue.next(), &fell, None, &mut |i, sim, result| {
        assert!(result.is_ok());
        ends[i] = Some((sim.t(), fell(sim.events())));
    });
    for (x, end) in starts.iter().zip(&ends) {
        let (t, fell_here) = end.unwrap();
        let mut plain = template.restarted_at(x);
        plain.advance_to(10.0).unwrap();
        let fell_plain = fell(plain.events());
        assert_eq!(fell_here, fell_plain, "start {x:?}");
        if fell_plain {
            // Stopped at the step of the fall, not at the end.
            let first =
                plain.events().iter().find(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell).unwrap();
            assert!(t < 10.0 && t >= first.t && t - first.t <= 1.1e-3, "stopped at {t}, fell at {}", first.t);
        } else {
            assert_eq!(t, 10.0);
        }
    }
}

#[test]
fn a_settled_run_stops_at_the_same_step_in_every_lane_width() {
    // Stopped once |theta2| and |theta2_dot| are below 1e-3 (asked every SETTLE_EVERY steps):
    // the same step, the same bits, however many lanes.
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    let template = setup.build().unwrap();
    let starts: Vec<Vec<f64>> = (0..24).map(|k| vec![0.0, -0.6 + 0.05 * k as f64, 0.0, 0.0]).collect();
    let settled = |_t: f64, x: &[f64]| x[1].abs() < 1e-3 && x[3].abs() < 1e-3;
    let fell = |events: &[Event]| events.iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell);
    // (end time, end state, steps, fell), in bits.
    type End = (u64, Vec<u64>, u64, bool);
    let mut reference: Option<Vec<End>> = None;
    for width in [1].into_iter().chain(batch::WIDTHS).chain([0]) {
        let mut ends: Vec<End> = vec![(0, Vec::new(), 0, false); starts.len()];
        let mut queue = starts.iter().cloned().enumerate();
        template.run_batch(
            10.0,
            width,
            &mut || queue.next(),
            &fell,
            Some(&settled),
            &mut |i, sim, result| {
                assert!(result.is_ok());
                let bits = sim.state().iter().map(|v| v.to_bits()).collect();
                ends[i] = (sim.t().to_bits(), bits, sim.stats().steps, fell(sim.events()));
            },
        );
        match &reference {
            None => reference = Some(ends),
            Some(r) => assert_eq!(r, &ends, "{width} lanes"),
        }
    }
    let ends = reference.unwrap();
    let every = lagrange_lab::dynamics::batch::SETTLE_EVERY;
    let mut stopped = 0;
    for (x, (t, _, steps, fell_here)) in starts.iter().zip(&ends) {
        let t = f64::from_bits(*t);
        if t >= 10.0 || *fell_here {
            continue;
        }
        // Stopped at a check, where the plain run is settled, and was not at the check before.
        stopped += 1;
        assert!(steps.is_multiple_of(every), "{steps} steps");
        let mut plain = template.restarted_at(x);
        if *steps > every {
            plain.advance_to(t - every as f64 * setup.integrator.dt).unwrap();
            assert!(!settled(0.0, &plain.state()), "start {x:?} was settled at the check before {t}");
        }
        plain.advance_to(t).unwrap();
        assert!(settled(0.0, &plain.state()), "start {x:?} stopped at {t}");
    }
    assert!(stopped >= 8, "only {stopped} runs settled early");
}
