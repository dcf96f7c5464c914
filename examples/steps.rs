#![allow(clippy::unwrap_used)]
use lagrange_lab::dynamics::design::build_controller;
use lagrange_lab::dynamics::systems::{Pendulum, Robot};
use lagrange_lab::dynamics::{ControlMode, Controller, Integrator, Model, Setup, Sim, SystemKind};
use std::hint::black_box;

fn main() {
    let n: usize = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(7_000);
    let which = std::env::args().nth(2).unwrap_or_default();
    let model = Robot::default();
    let x0 = model.default_state();
    let mut setup = Setup::new(SystemKind::Robot);
    setup.control.mode = ControlMode::Lqr;
    let lqr = build_controller::<Robot, 4, 1>(&model, &setup.control).unwrap();
    for (name, c) in [("open", Controller::constant([0.0])), ("lqr", lqr)] {
        if !which.is_empty() && which != name {
            continue;
        }
        let x = if name == "open" {
            [0.0, 0.1, 0.0, 0.0]
        } else if std::env::var("TINY").is_ok() {
            [0.0, 1e-300, 0.0, 0.0]
        } else {
            x0.clone().try_into().unwrap()
        };
        let mut best = f64::INFINITY;
        for _ in 0..std::env::var("REPS").map(|r| r.parse().unwrap()).unwrap_or(300) {
            let mut sim = Sim::<Robot, 4, 1>::new(model.clone(), &x, c, Integrator::rk4(1e-5));
            let t = std::time::Instant::now();
            sim.rk4_steps(black_box(n)).unwrap();
            best = best.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
            if std::env::var("SHOW").is_ok() {
                println!("{:?}", sim.internal_state());
            }
        }
        println!("robot {name}: {best:.1} ns/step");
    }
    if which.is_empty() || which == "pendulum" {
        let p = Pendulum::default();
        let x = p.default_state();
        let mut best = f64::INFINITY;
        for _ in 0..std::env::var("REPS").map(|r| r.parse().unwrap()).unwrap_or(300) {
            let mut sim =
                Sim::<Pendulum, 6, 0>::new(p.clone(), &x, Controller::constant([]), Integrator::rk4(1e-4));
            let t = std::time::Instant::now();
            sim.rk4_steps(black_box(n)).unwrap();
            best = best.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
        }
        println!("pendulum: {best:.1} ns/step");
    }
}
