//! The adaptive integrator cannot see an input the state has not felt yet: a square-wave voltage
//! that switches while the rotor is stuck changes nothing until the breakaway guard notices, so
//! a step that grew on the quiet part skipped the first pulse (breakaway at 0.5 s instead of
//! 1/6 s, and a spurious touch-down). Dormand–Prince must give the same events at the same
//! times as RK4 at a tiny step, with coarse and fine output, on a square and on a sine.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::{Event, Integrator};
use lagrange_lab::scenario::Scenario;

fn events(scenario: &str, integrator: Integrator, every: f64, t_end: f64) -> Vec<Event> {
    let mut setup = Scenario::from_toml(scenario).unwrap().setup;
    setup.set_integrator(integrator).unwrap();
    let mut sim = setup.build().unwrap();
    let samples = (t_end / every).round() as usize;
    for k in 1..=samples {
        sim.advance_to(k as f64 * every).unwrap();
    }
    sim.events().to_vec()
}

fn same_events(scenario: &str, t_end: f64) {
    let reference = events(scenario, Integrator::rk4(1e-5), 0.01, t_end);
    assert!(!reference.is_empty(), "the case has events");
    for every in [1.0, 0.01] {
        let adaptive = events(scenario, Integrator::dopri5(1e-9, 1e-12), every, t_end);
        let kinds = |e: &[Event]| e.iter().map(|e| (e.kind, e.detail)).collect::<Vec<_>>();
        assert_eq!(kinds(&adaptive), kinds(&reference), "every {every} s");
        for (a, r) in adaptive.iter().zip(&reference) {
            assert!(
                (a.t - r.t).abs() <= 1e-6,
                "every {every} s: {:?} at {} s, RK4 at {} s",
                a.kind,
                a.t,
                r.t
            );
        }
    }
}

#[test]
fn a_square_wave_pulse_is_not_skipped() {
    // 0 V for the first sixth of a second, then -10 V: the rotor breaks free at 1/6 s.
    let square = "system = \"drone\"\n[control.input.V]\nwaveform = \"square\"\noffset = -5\namplitude = 5\nfrequency = 3\n";
    let first = events(square, Integrator::dopri5(1e-8, 1e-10), 1.0, 3.0);
    assert!((first[0].t - 1.0 / 6.0).abs() < 1e-6, "first event {:?}", first[0]);
    same_events(square, 3.0);
}

#[test]
fn a_sine_input_gives_the_same_events() {
    // The voltage swings through the breakaway band (|V| <= i0 R = 0.1 V): the rotor starts,
    // stops and starts again, every second.
    let sine =
        "system = \"drone\"\n[control.input.V]\nwaveform = \"sine\"\namplitude = 0.3\nfrequency = 0.5\n";
    same_events(sine, 4.0);
}

#[test]
fn a_step_input_is_met_at_its_time() {
    let step = "system = \"drone\"\n[control.input.V]\nwaveform = \"step\"\namplitude = 16\ndelay = 0.7\n";
    let e = events(step, Integrator::dopri5(1e-8, 1e-10), 1.0, 2.0);
    assert_eq!(e[0].kind, lagrange_lab::dynamics::EventKind::Breakaway);
    assert!((e[0].t - 0.7).abs() < 1e-9, "{:?}", e[0]);
    same_events(step, 2.0);
}
