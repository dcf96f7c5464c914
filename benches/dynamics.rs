//! Speed of the dynamics core: steps per second per system and integrator, LQR design time,
//! and a 64 x 64 region-of-attraction map of robot starts under LQR. Results and the machine: BENCHMARKS.md.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lagrange_lab::dynamics::design::build_controller;
use lagrange_lab::dynamics::roa::{Axis, Engine, RoaSpec, Tolerance, roa_map};
use lagrange_lab::dynamics::systems::{Drone, Pendulum, Pulleys, Robot};
use lagrange_lab::dynamics::{ControlMode, Controller, Integrator, Model, Setup, Sim, SystemKind};

const STEPS: usize = 10_000;

fn rk4_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("rk4_steps");
    group.throughput(Throughput::Elements(STEPS as u64));
    macro_rules! bench {
        ($name:literal, $S:ty, $N:literal, $M:literal, $u:expr, $dt:expr) => {{
            let model = <$S>::default();
            let x0 = model.default_state();
            let sim = Sim::<$S, $N, $M>::new(model, &x0, Controller::constant($u), Integrator::rk4($dt));
            group.bench_function($name, |b| {
                b.iter_batched_ref(
                    || sim.clone(),
                    |s| s.rk4_steps(black_box(STEPS)),
                    criterion::BatchSize::SmallInput,
                )
            });
        }};
    }
    bench!("pulleys", Pulleys, 6, 1, [Pulleys::default().holding_torque()], 1e-4);
    bench!("pendulum", Pendulum, 6, 0, [], 1e-4);
    bench!("drone", Drone, 5, 1, [14.0], 1e-4);
    // 10 000 steps of 10 µs: 0.1 s, while the body is still up (lying on the floor, a step
    // costs less, and the comparison with LQR below would flatter open loop).
    bench!("robot", Robot, 4, 1, [0.0], 1e-5);
    // The robot under LQR: the controller is evaluated at every stage. The same loop as open
    // loop above, so the difference is the controller's cost.
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let model = Robot::default();
    let controller = build_controller::<Robot, 4, 1>(&model, &setup.control).unwrap();
    let x0 = model.default_state();
    let sim = Sim::<Robot, 4, 1>::new(model, &x0, controller, Integrator::rk4(1e-5));
    group.bench_function("robot_lqr", |b| {
        b.iter_batched_ref(
            || sim.clone(),
            |s| s.rk4_steps(black_box(STEPS)),
            criterion::BatchSize::SmallInput,
        )
    });
    // The same through the object-safe face, a step at a time (what the app's single step does).
    setup.set_integrator(Integrator::rk4(1e-5)).unwrap();
    let boxed = setup.build().unwrap();
    group.bench_function("robot_lqr_dyn_step", |b| {
        b.iter_batched_ref(
            || boxed.clone(),
            |s| {
                for _ in 0..STEPS {
                    s.step().unwrap();
                }
            },
            criterion::BatchSize::SmallInput,
        )
    });
    group.finish();
}

/// A robot balanced under LQR, started settled near zero (a tilt of 1e-300 rad), for 10 M
/// steps: without the flush to zero its state turns subnormal and each step costs many times
/// more. Beside it, a short run of the same loop from the default tilt.
fn long_runs(c: &mut Criterion) {
    let mut group = c.benchmark_group("robot_lqr_long");
    group.sample_size(10);
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let model = Robot::default();
    let controller = build_controller::<Robot, 4, 1>(&model, &setup.control).unwrap();
    for (name, x0, steps) in [
        ("short_10k_from_0.1_rad", [0.0, 0.1, 0.0, 0.0], 10_000),
        ("long_10M_from_1e-300_rad", [0.0, 1e-300, 0.0, 0.0], 10_000_000),
    ] {
        let sim = Sim::<Robot, 4, 1>::new(model.clone(), &x0, controller, Integrator::rk4(1e-3));
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_function(name, |b| {
            b.iter_batched_ref(
                || sim.clone(),
                |s| s.rk4_steps(black_box(steps)),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

fn dopri5(c: &mut Criterion) {
    let mut group = c.benchmark_group("dopri5_1s");
    for kind in SystemKind::ALL {
        let mut setup = Setup::new(kind);
        setup.set_integrator(Integrator::dopri5(1e-8, 1e-10)).unwrap();
        if kind == SystemKind::Drone {
            setup.set_input("V", 14.0).unwrap();
        }
        let sim = setup.build().unwrap();
        group.bench_function(kind.name(), |b| {
            b.iter_batched_ref(
                || sim.clone(),
                |s| s.advance_to(1.0).unwrap(),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

fn lqr_design(c: &mut Criterion) {
    let mut group = c.benchmark_group("lqr_design");
    for kind in [SystemKind::Pulleys, SystemKind::Drone, SystemKind::Robot] {
        let setup = Setup::new(kind);
        let n = kind.spec().states.len();
        group.bench_with_input(BenchmarkId::new(kind.name(), format!("{n}_states")), &setup, |b, s| {
            b.iter(|| black_box(s.lqr().unwrap()))
        });
        // The Riccati solve alone, given A and B.
        let lin = setup.linearize().unwrap();
        let (q, r) = (setup.control.q.clone(), setup.control.r.clone());
        group.bench_with_input(
            BenchmarkId::new(format!("{}_riccati_only", kind.name()), format!("{n}_states")),
            &lin,
            |b, lin| {
                b.iter(|| {
                    black_box(
                        lagrange_lab::dynamics::lqr::lqr(&lin.a, &lin.b, &q, &r, lin.coordinates).unwrap(),
                    )
                })
            },
        );
    }
    group.finish();
}

fn robot_sweep(c: &mut Criterion) {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    // The region-of-attraction map of BENCHMARKS.md: theta2 x theta2_dot, 10 s each, |tau| <= 5
    // N m; runs stop where they fall or settle.
    let spec = RoaSpec {
        x: Axis { state: 1, min: -0.6, max: 0.6, n: 64 },
        y: Axis { state: 3, min: -3.0, max: 3.0, n: 64 },
        horizon: 10.0,
        tol: Tolerance(vec![Some(0.01); 4]),
    };
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    // The scalar path (one run at a time) beside the lanes, in the same run.
    for (name, lanes) in [("scalar", 1), ("lanes", 0)] {
        group.bench_function(format!("robot_lqr_64x64_10s_2_threads_{name}"), |b| {
            b.iter(|| black_box(roa_map(&setup, &spec, false, Engine { threads: 2, lanes }).unwrap()))
        });
    }
    group.finish();
}

/// Cost per trajectory-step of the batched path against the scalar one, on one core: 256 robot
/// runs of 1000 steps under LQR with |tau| <= 5 N m, from tilts that all recover (the body up
/// all along, so every step is a free one).
fn batched_steps(c: &mut Criterion) {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    setup.control.u_max = Some(5.0);
    let template = setup.build().unwrap();
    let starts: Vec<Vec<f64>> = (0..256)
        .map(|k| vec![0.0, -0.2 + 0.4 * k as f64 / 255.0, 0.0, 0.5 - (k % 7) as f64 * 0.15])
        .collect();
    let x_eq = vec![0.0; 4];
    let tol = Tolerance(vec![None; 4]);
    let mut group = c.benchmark_group("batch");
    group.throughput(criterion::Throughput::Elements(256 * 1000));
    for (name, lanes) in [
        ("scalar", 1),
        ("lanes_2", 2),
        ("lanes_4", 4),
        ("lanes_8", 8),
        ("lanes_16", 16),
        ("lanes_24", 24),
        ("lanes_32", 32),
    ] {
        group.bench_function(format!("robot_lqr_256_runs_1000_steps_1_thread_{name}"), |b| {
            b.iter(|| {
                black_box(lagrange_lab::dynamics::roa::classify(
                    template.as_ref(),
                    &starts,
                    1.0,
                    &x_eq,
                    &tol,
                    None,
                    Engine { threads: 1, lanes },
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, rk4_steps, long_runs, dopri5, lqr_design, robot_sweep, batched_steps);
criterion_main!(benches);
