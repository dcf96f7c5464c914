//! The robot's fall onto the floor: a plastic impact whose impulse is vertical at the body, so it
//! does no work along `theta1` and the wheel momentum `p1 = H1 theta1_dot + H3(theta2)
//! theta2_dot` is the same just before and just after. Checked on the CLI's own samples, with
//! `H1` and `H3` computed here from the parameters.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn simulate(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_lagrange-lab")).arg("simulate").args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Parameters of the robot as the CLI reports them.
struct Robot {
    m1: f64,
    m2: f64,
    i1: f64,
    i2: f64,
    l: f64,
    r: f64,
    g: f64,
}

impl Robot {
    fn from(v: &Value) -> Self {
        let p = |k: &str| v["params"][k].as_f64().unwrap();
        Self { m1: p("m1"), m2: p("m2"), i1: p("I1"), i2: p("I2"), l: p("L"), r: p("r"), g: p("g") }
    }

    fn p1(&self, x: &[f64]) -> f64 {
        let h1 = (self.m1 + self.m2) * self.r * self.r + self.i1;
        let h3 = self.m2 * self.r * self.l * x[1].cos();
        h1 * x[2] + h3 * x[3]
    }

    /// T + V of the wheel and body.
    fn energy(&self, x: &[f64]) -> f64 {
        let h1 = (self.m1 + self.m2) * self.r * self.r + self.i1;
        let h2 = self.m2 * self.l * self.l + self.i2;
        let h3 = self.m2 * self.r * self.l * x[1].cos();
        0.5 * h1 * x[2] * x[2]
            + h3 * x[2] * x[3]
            + 0.5 * h2 * x[3] * x[3]
            + self.m2 * self.g * self.l * x[1].cos()
    }
}

fn samples(v: &Value) -> Vec<(f64, Vec<f64>)> {
    v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let x = s["x"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            (s["t"].as_f64().unwrap(), x)
        })
        .collect()
}

#[test]
fn the_default_fall_lands_at_0_777_s_with_the_wheel_at_0_512_rad_per_s() {
    let v = simulate(&["robot", "--t-end", "0.8", "--every", "0.0001"]);
    let fell = &v["events"][0];
    assert_eq!(fell["kind"], "fell");
    let t = fell["t"].as_f64().unwrap();
    assert!((0.776..0.778).contains(&t), "impact at {t} s");
    let after = samples(&v).into_iter().find(|(ts, _)| *ts > t).unwrap();
    assert!((after.1[2] - 0.512).abs() < 2e-3, "theta1_dot after the impact: {}", after.1[2]);
    assert_eq!(after.1[3], 0.0, "the body stops");
    assert!(fell["energy_change"].as_f64().unwrap() < -10.0, "the impact loses energy: {fell}");
}

#[test]
fn p1_is_the_same_just_before_and_just_after_the_impact() {
    // Without motor friction and torque p1 is conserved all along, so samples a millisecond
    // either side of the impact must agree (to the integrator's accuracy). The wheel rolls at
    // the start, so p1 is not zero.
    let v =
        simulate(&["robot", "--set", "b=0", "--init", "theta1_dot=2", "--t-end", "1", "--every", "0.001"]);
    let robot = Robot::from(&v);
    let t = v["events"][0]["t"].as_f64().unwrap();
    let s = samples(&v);
    let before = s.iter().rev().find(|(ts, _)| *ts < t).unwrap();
    let after = s.iter().find(|(ts, _)| *ts > t).unwrap();
    let (p_before, p_after) = (robot.p1(&before.1), robot.p1(&after.1));
    assert!((p_after - p_before).abs() <= 1e-9 * p_before.abs(), "p1 {p_before} before, {p_after} after");
    // The energy it loses is the event's, and the drift on either side is not.
    let lost = robot.energy(&after.1) - robot.energy(&before.1);
    let reported = v["events"][0]["energy_change"].as_f64().unwrap();
    assert!((lost - reported).abs() < 1e-6 * lost.abs(), "lost {lost} J, the event says {reported} J");
}
