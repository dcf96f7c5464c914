//! The linear model panel's numbers against closed forms: the modes of the hanging pendulum
//! (`lambda = ±i sqrt(g/l)`), the robot's upright modes (a real unstable one, decaying ones with
//! `tau = -1/Re`), and the exported matrices reading back to `A` and `B` exactly.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::{LinearModel, MatrixFormat, Mode, Setup, SystemKind};
use nalgebra::Complex;

fn model(kind: SystemKind) -> LinearModel {
    LinearModel::new(Setup::new(kind).linearize().unwrap())
}

#[test]
fn the_hanging_pendulum_has_undamped_modes_at_sqrt_g_over_l() {
    let m = model(SystemKind::Pendulum);
    let omega = (9.81_f64 / 1.0).sqrt();
    assert_eq!(m.modes.len(), 4);
    for mode in &m.modes {
        assert!(
            (mode.natural_frequency - omega).abs() < 1e-9,
            "omega_n {} against {omega}",
            mode.natural_frequency
        );
        assert_eq!(mode.damping, Some(0.0), "rounding noise in Re is not damping");
        assert_eq!(mode.time_constant, None);
        assert!(!mode.grows());
    }
    // No inputs: nothing is controllable, nothing stabilizable.
    assert!(!m.stabilizable);
    assert_eq!(m.uncontrollable.len(), 4);
}

#[test]
fn modes_of_single_eigenvalues_follow_their_definitions() {
    let decaying = Mode::of(Complex::new(-3.0, 4.0));
    assert_eq!(decaying.natural_frequency, 5.0);
    assert_eq!(decaying.damping, Some(0.6));
    assert_eq!(decaying.time_constant, Some(1.0 / 3.0));
    let real = Mode::of(Complex::new(-2.0, 0.0));
    assert_eq!(real.damping, Some(1.0));
    let growing = Mode::of(Complex::new(4.6, 0.0));
    assert!(growing.grows());
    assert_eq!(growing.damping, Some(-1.0));
    assert_eq!(growing.time_constant, None);
    let zero = Mode::of(Complex::new(0.0, 0.0));
    assert_eq!(zero.damping, None);
}

#[test]
fn the_upright_robot_has_one_growing_mode_and_is_controllable() {
    let m = model(SystemKind::Robot);
    let growing: Vec<&Mode> = m.modes.iter().filter(|mode| mode.grows()).collect();
    assert_eq!(growing.len(), 1, "{:?}", m.modes);
    assert!(growing[0].eigenvalue.im.abs() < 1e-12);
    for mode in m.modes.iter().filter(|mode| mode.eigenvalue.re < -1e-6) {
        assert!((mode.time_constant.unwrap() * -mode.eigenvalue.re - 1.0).abs() < 1e-15);
    }
    assert!(m.uncontrollable.is_empty());
    assert!(m.stabilizable);
}

/// The numbers between `name = np.array(` and the closing `)` of that line.
fn numbers_after(text: &str, start: &str) -> Vec<f64> {
    let line = text.lines().find(|l| l.starts_with(start)).unwrap();
    line[start.len()..]
        .split(|c: char| c == ',' || c == '[' || c == ']' || c == ')' || c == ';' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect()
}

#[test]
fn the_exported_matrices_read_back_exactly() {
    for kind in SystemKind::ALL {
        let m = model(kind);
        let (a, b) = (&m.linearization.a, &m.linearization.b);
        let inputs = kind.spec().inputs;
        let row_major = |mat: &nalgebra::DMatrix<f64>| -> Vec<f64> {
            (0..mat.nrows()).flat_map(|i| (0..mat.ncols()).map(move |j| mat[(i, j)])).collect()
        };
        let numpy = m.matrices_text(inputs, MatrixFormat::NumPy);
        assert_eq!(numbers_after(&numpy, "A = np.array("), row_major(a), "{}: NumPy A", kind.name());
        assert!(numpy.contains(&format!("C = np.eye({})", a.nrows())));
        let matlab = m.matrices_text(inputs, MatrixFormat::Matlab);
        assert_eq!(numbers_after(&matlab, "A = "), row_major(a), "{}: MATLAB A", kind.name());
        if b.ncols() > 0 {
            assert_eq!(numbers_after(&matlab, "B = "), row_major(b), "{}: MATLAB B", kind.name());
        }
        assert_eq!(matlab.lines().find(|l| l.starts_with("A = ")).unwrap().matches(';').count(), a.nrows());
        let latex = m.matrices_text(inputs, MatrixFormat::Latex);
        assert_eq!(latex.matches("\\begin{bmatrix}").count(), 2);
        for q in kind.spec().states.iter().take(1) {
            assert!(
                numpy.contains(q.name) || kind == SystemKind::Pendulum,
                "{}: names in the comment",
                kind.name()
            );
        }
    }
}

/// The CLI prints the same modes as the panel.
#[test]
fn linearize_prints_the_modes() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_lagrange-lab"))
        .args(["linearize", "robot"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    assert_eq!(modes.iter().filter(|m| m["grows"] == true).count(), 1);
    for m in modes.iter().filter(|m| m["re"].as_f64().unwrap() < -1e-6) {
        let (re, tau) = (m["re"].as_f64().unwrap(), m["time_constant"].as_f64().unwrap());
        assert!((tau * -re - 1.0).abs() < 1e-12);
    }
    assert_eq!(v["stabilizable"], true);
    assert_eq!(v["uncontrollable_modes"].as_array().unwrap().len(), 0);
}

/// The pendulum's linear model moves the bob in the horizontal plane through the bottom, as a
/// two-dimensional oscillator of angular frequency `sqrt(g / l)`. It starts where the line from
/// the pivot through the model's bob meets that plane, so its `theta, phi` and their rates are
/// the start's at `t = 0`, and then follow the closed form: the position `l tan(theta0) (cos phi0,
/// sin phi0)` and velocity from the rates, each coordinate `p0 cos(w t) + v0 / w sin(w t)`, read
/// as `theta = atan(rho / l)`. A free swing turns at the start's `theta`. A start level with the
/// pivot has no such point and is refused.
#[test]
fn the_linear_pendulum_starts_at_the_models_state_and_swings_as_its_closed_form() {
    let (l, g): (f64, f64) = (1.3, 9.81);
    let w = (g / l).sqrt();
    for (theta0, phi0, theta_dot0, phi_dot0) in
        [(0.8, 0.0, 0.0, 0.0), (1.2, 0.5, -0.7, 1.5), (0.3, -2.0, 0.4, 2.0)]
    {
        let mut setup = Setup::new(SystemKind::Pendulum);
        setup.set_param("l", l).unwrap();
        setup.set_param("g", g).unwrap();
        setup.init = vec![Some(theta0), Some(phi0), Some(theta_dot0), Some(phi_dot0)];
        let mut sim = setup.build_linear().unwrap();
        let x = sim.state();
        for (got, want) in x.iter().zip([theta0, phi0, theta_dot0, phi_dot0]) {
            assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "start {x:?}");
        }
        let rho = l * theta0.tan();
        let rho_dot = l * theta_dot0 / theta0.cos().powi(2);
        let (p, v) = (
            [rho * phi0.cos(), rho * phi0.sin()],
            [
                rho_dot * phi0.cos() - rho * phi_dot0 * phi0.sin(),
                rho_dot * phi0.sin() + rho * phi_dot0 * phi0.cos(),
            ],
        );
        let mut largest: f64 = 0.0;
        for k in 1..=400 {
            let t = 0.01 * k as f64;
            sim.advance_to(t).unwrap();
            let q: Vec<f64> = (0..2).map(|i| p[i] * (w * t).cos() + v[i] / w * (w * t).sin()).collect();
            let theta = (q[0].hypot(q[1]) / l).atan();
            let got = sim.state()[0];
            assert!((got - theta).abs() < 1e-9, "t = {t}: theta {got} against {theta}");
            largest = largest.max(got);
        }
        if theta_dot0 == 0.0 && phi_dot0 == 0.0 {
            assert!((largest - theta0).abs() < 1e-4, "a free swing turns at {largest}, not {theta0}");
        }
    }
    let mut setup = Setup::new(SystemKind::Pendulum);
    setup.init[0] = Some(1.6);
    let Err(e) = setup.build_linear() else { panic!("a start above the pivot's level is refused") };
    let e = e.to_string();
    assert!(e.contains("theta >= pi/2"), "{e}");
}
