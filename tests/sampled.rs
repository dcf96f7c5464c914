//! The controller as a real one runs: sampled with zero-order hold and delay, noisy and
//! quantized sensors, a Kalman observer, and a design on other parameters than the plant's.
//! Checked against what each of them means, computed here: the held and delayed signal, the
//! continuous loop as the period shrinks, the separation principle's error dynamics, the
//! nominal design's gain.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use lagrange_lab::dynamics::control::Signal;
use lagrange_lab::dynamics::discrete::{lqe, zoh};
use lagrange_lab::dynamics::{
    ControlMode, GainDesign, ObserverKind, Setup, Simulation, SystemKind, Waveform,
};
use nalgebra::{DMatrix, DVector};

fn robot_lqr() -> Setup {
    let mut s = Setup::new(SystemKind::Robot);
    s.control.mode = ControlMode::Lqr;
    s.set_init("theta2", 0.05).unwrap();
    s
}

/// The state at each of `times` [s].
fn trajectory(setup: &Setup, times: &[f64]) -> Vec<Vec<f64>> {
    let mut sim = setup.build().unwrap();
    times
        .iter()
        .map(|&t| {
            sim.advance_to(t).unwrap();
            sim.state()
        })
        .collect()
}

/// The largest difference of any state at any time between two trajectories.
fn largest_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs())).fold(0.0, f64::max)
}

fn times(t_end: f64, n: usize) -> Vec<f64> {
    (1..=n).map(|k| t_end * k as f64 / n as f64).collect()
}

#[test]
fn a_held_and_delayed_open_loop_signal_is_the_signal_at_the_sample_it_was_computed_at() {
    let mut setup = Setup::new(SystemKind::Robot);
    setup.set_init("theta2", 0.0).unwrap();
    let signal = Signal { waveform: Waveform::Sine, amplitude: 0.3, frequency: 0.7, ..Signal::default() };
    setup.control.signals[0] = Some(signal);
    setup.control.sampling.sample_rate = Some(10.0);
    for delay in [0u32, 3] {
        setup.control.sampling.delay = delay;
        let mut sim = setup.build().unwrap();
        for k in 0..20u32 {
            for frac in [0.25, 0.75] {
                let t = (f64::from(k) + frac) / 10.0;
                sim.advance_to(t).unwrap();
                let want = if k < delay { 0.0 } else { signal.at(f64::from(k - delay) / 10.0) };
                assert_eq!(sim.input()[0], want, "delay {delay}, t = {t}");
            }
        }
    }
}

/// The inputs a delayed loop has on their way (the settle zone's state beside the plant's) are
/// those its next samples apply, oldest first; and a run restarted carrying some applies them,
/// then its own first input, as the undelayed loop applies that one at once.
#[test]
fn the_inputs_on_their_way_are_the_ones_the_next_samples_apply() {
    let rate = 20.0;
    let mut setup = robot_lqr();
    setup.control.sampling.sample_rate = Some(rate);
    setup.control.sampling.delay = 3;
    let n = setup.spec().states.len();
    let template = setup.build().unwrap();
    for k in [0u32, 1, 2, 5, 11] {
        let mut sim = template.clone();
        sim.advance_to(f64::from(k) / rate).unwrap();
        let on_the_way = sim.loop_state()[n..].to_vec();
        assert_eq!(on_the_way.len(), 3);
        for (j, u) in on_the_way.iter().enumerate() {
            sim.advance_to((f64::from(k) + j as f64 + 0.5) / rate).unwrap();
            assert_eq!(sim.input()[0], *u, "sample {k}, {j} later");
        }
    }
    // The first inputs, before any computed one arrives, are the law at rest: zero torque.
    assert_eq!(template.loop_state()[n..], [0.0; 3]);
    let x = [0.0, 0.04, 0.0, -0.1];
    let carried = [0.3, -0.2, 0.1];
    let mut sim = template.restarted_carrying(&x, &carried);
    assert_eq!(sim.loop_state()[n..], carried);
    let mut prompt = setup.clone();
    prompt.control.sampling.delay = 0;
    let mut at_once = prompt.build().unwrap().restarted_at(&x);
    at_once.advance_to(0.5 / rate).unwrap();
    for (j, u) in carried.iter().chain(&at_once.input()).enumerate() {
        sim.advance_to((j as f64 + 0.5) / rate).unwrap();
        assert_eq!(sim.input()[0], *u, "{j} samples after the restart");
    }
}

/// The largest difference from the continuous loop's trajectory over 3 s of the robot's loop
/// sampled at 50, 500 and 5000 Hz, each as `configure` leaves it.
fn differences_from_continuous(configure: impl Fn(&mut Setup)) -> Vec<f64> {
    let base = robot_lqr();
    let ts = times(3.0, 30);
    let continuous = trajectory(&base, &ts);
    [50.0, 500.0, 5000.0]
        .iter()
        .map(|&rate| {
            let mut s = base.clone();
            s.control.sampling.sample_rate = Some(rate);
            configure(&mut s);
            largest_difference(&continuous, &trajectory(&s, &ts))
        })
        .collect()
}

#[test]
fn the_sampled_loop_tends_to_the_continuous_one_as_the_period_shrinks() {
    let errors = differences_from_continuous(|_| {});
    // A zero-order hold lags by half a period: the difference shrinks like the period.
    assert!(errors[0] < 0.05, "{errors:?}");
    assert!(errors[1] < errors[0] / 5.0 && errors[2] < errors[1] / 5.0, "{errors:?}");
}

#[test]
fn the_observed_loop_with_every_state_measured_tends_to_the_continuous_one_too() {
    // Every state measured, no noise, a filter that trusts its sensors (v tiny against w): the
    // estimate is the state, and the loop is the sampled one.
    let errors = differences_from_continuous(|s| {
        s.control.sampling.observer = ObserverKind::Kalman;
        s.control.sampling.w = vec![1.0; 4];
        s.control.sampling.v = vec![1e-12; 4];
    });
    assert!(errors[0] < 0.05, "{errors:?}");
    assert!(errors[1] < errors[0] / 5.0 && errors[2] < errors[1] / 5.0, "{errors:?}");
}

#[test]
fn the_discrete_design_holds_the_robot_at_a_rate_where_it_recovers() {
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(20.0);
    s.control.sampling.gain_design = GainDesign::Discrete;
    let end = trajectory(&s, &[8.0]).pop().unwrap();
    assert!(end[1].abs() < 1e-3 && end[3].abs() < 1e-3, "{end:?}");
}

#[test]
fn the_kalman_estimate_converges_at_the_rate_of_the_observer_poles() {
    let mut s = robot_lqr();
    let rate = 100.0;
    let sampling = &mut s.control.sampling;
    sampling.sample_rate = Some(rate);
    sampling.measure = vec![true, true, false, false];
    sampling.observer = ObserverKind::Kalman;
    sampling.w = vec![1e-6; 4];
    sampling.v = vec![1e-4; 4];
    // The error dynamics the design promises, computed here from the linearization.
    let lin = s.linearize().unwrap();
    let kalman = lqe(&lin.a, lin.coordinates, &[0, 1], &[1e-6; 4], &[1e-4, 1e-4], Some(1.0 / rate)).unwrap();
    let (ad, _) = zoh(&lin.a, &DMatrix::zeros(4, 0), 1.0 / rate);
    let error_map = (DMatrix::identity(4, 4) - &kalman.l * &kalman.c) * ad;

    let mut sim = s.build().unwrap();
    // It starts at the equilibrium: the first error is the initial tilt.
    let mut e =
        DVector::from_column_slice(&sim.state()) - DVector::from_column_slice(&sim.estimate().unwrap());
    let first = e.norm();
    assert!(first > 0.04, "{first}");
    let slowest = kalman.eigenvalues.iter().map(|l| l.re.hypot(l.im)).fold(0.0, f64::max);
    for k in 1..=300 {
        sim.advance_to(k as f64 / rate).unwrap();
        let actual =
            DVector::from_column_slice(&sim.state()) - DVector::from_column_slice(&sim.estimate().unwrap());
        e = &error_map * e;
        // The linear error map predicts the nonlinear run's estimation error (the tilt is small,
        // so the model's error is of second order).
        assert!((&actual - &e).norm() < 2e-3 * first + 1e-9, "sample {k}: {actual} vs {e}");
    }
    // And it decays as the slowest observer pole says (up to the eigenvectors' conditioning).
    let bound = 20.0 * slowest.powi(300) * first;
    assert!(e.norm() < bound && e.norm() < 0.05 * first, "{} vs {bound} (pole {slowest})", e.norm());
}

/// The robot under LQR measuring `theta1` and `theta2` through the continuous Kalman filter, its
/// sensor at `rate` [Hz] with noise `sigma` on `theta2`; and the filter's gain, designed here.
fn continuous_lqg(rate: f64, sigma: f64) -> (Setup, DMatrix<f64>) {
    let mut s = robot_lqr();
    let sampling = &mut s.control.sampling;
    sampling.sample_rate = Some(rate);
    sampling.measure = vec![true, true, false, false];
    sampling.noise = vec![0.0, sigma, 0.0, 0.0];
    sampling.observer = ObserverKind::KalmanContinuous;
    sampling.w = vec![1e-4, 1e-4, 1e-2, 1e-2];
    sampling.v = vec![1e-5; 4];
    let lin = s.linearize().unwrap();
    let kalman = lqe(&lin.a, lin.coordinates, &[0, 1], &s.control.sampling.w, &[1e-5, 1e-5], None).unwrap();
    (s, kalman.l)
}

#[test]
fn the_continuous_kalman_estimate_is_its_differential_equation_integrated_between_samples() {
    let rate = 50.0;
    let (s, l) = continuous_lqg(rate, 2e-3);
    let lin = s.linearize().unwrap();
    let (a, b) = (&lin.a, &lin.b);
    let (x_eq, u_eq) = (DVector::from_column_slice(&lin.x_eq), DVector::from_column_slice(&lin.u_eq));
    // dx/dt = A (x - x_eq) + B (u - u_eq) + L (y - C x), with u and y held: RK4 with fine steps.
    let rhs = |x: &DVector<f64>, u: &DVector<f64>, y: &DVector<f64>| {
        let cx = DVector::from_vec(vec![x[0], x[1]]);
        a * (x - &x_eq) + b * (u - &u_eq) + &l * (y - cx)
    };
    let mut sim = s.build().unwrap();
    let mut last: Option<(DVector<f64>, DVector<f64>, DVector<f64>)> = None;
    for k in 0..150 {
        // Between samples k and k + 1, everything the sample decided is held.
        sim.advance_to((k as f64 + 0.5) / rate).unwrap();
        let estimate = DVector::from_column_slice(&sim.estimate().unwrap());
        let m = sim.measurement().unwrap();
        let (y, u) = (DVector::from_vec(vec![m[0], m[1]]), DVector::from_column_slice(&sim.input()));
        if let Some((mut x, u0, y0)) = last.take() {
            let h = 1.0 / rate / 400.0;
            for _ in 0..400 {
                let k1 = rhs(&x, &u0, &y0);
                let k2 = rhs(&(&x + &k1 * (h / 2.0)), &u0, &y0);
                let k3 = rhs(&(&x + &k2 * (h / 2.0)), &u0, &y0);
                let k4 = rhs(&(&x + &k3 * h), &u0, &y0);
                x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
            assert!((&x - &estimate).norm() < 1e-9 * (1.0 + x.norm()), "sample {k}: {x} vs {estimate}");
        }
        last = Some((estimate, u, y));
    }
}

#[test]
fn the_continuous_kalman_estimate_converges_at_the_rate_of_its_poles() {
    let (s, _) = continuous_lqg(1000.0, 0.0);
    let lin = s.linearize().unwrap();
    let kalman = lqe(&lin.a, lin.coordinates, &[0, 1], &s.control.sampling.w, &[1e-5, 1e-5], None).unwrap();
    // The estimator's poles, eigenvalues of A - L C (the design's own list is checked against
    // its Riccati equation in tests/discrete.rs).
    let slowest = kalman.eigenvalues.iter().map(|p| p.re).fold(f64::MIN, f64::max);
    assert!(slowest < 0.0, "{slowest}");
    let mut sim = s.build().unwrap();
    let error = |sim: &dyn Simulation| {
        (DVector::from_column_slice(&sim.state()) - DVector::from_column_slice(&sim.estimate().unwrap()))
            .norm()
    };
    let first = error(sim.as_ref());
    assert!(first > 0.04, "{first}");
    for t in [0.25, 0.5, 0.75, 1.0, 1.5] {
        sim.advance_to(t).unwrap();
        let bound = 20.0 * (slowest * t).exp() * first;
        let now = error(sim.as_ref());
        assert!(now < bound, "t = {t}: {now} vs {bound} (slowest pole {slowest})");
    }
    assert!(error(sim.as_ref()) < 0.05 * first);
}

#[test]
fn a_seeded_noisy_run_repeats_bit_for_bit_and_another_seed_differs() {
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(200.0);
    s.control.sampling.noise = vec![1e-3, 2e-3, 0.0, 5e-3];
    s.control.sampling.counts = vec![4096, 0, 0, 0];
    let ts = times(2.0, 20);
    let a = trajectory(&s, &ts);
    let b = trajectory(&s, &ts);
    assert_eq!(a, b);
    let noiseless = trajectory(&robot_lqr(), &ts);
    assert_ne!(a, noiseless);
    s.control.sampling.seed = 2;
    assert_ne!(trajectory(&s, &ts), a);
}

#[test]
fn sensor_noise_has_the_set_spread_and_quantization_its_steps() {
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(1000.0);
    s.control.sampling.noise = vec![0.0, 0.01, 0.0, 0.0];
    s.control.sampling.counts = vec![1000, 0, 0, 0];
    s.set_init("theta1", 0.3).unwrap();
    let mut sim = s.build().unwrap();
    let quantum = std::f64::consts::TAU / 1000.0;
    let mut errors = Vec::new();
    for k in 0..4000 {
        let t = k as f64 / 1000.0;
        sim.advance_to(t).unwrap();
        let (x, m) = (sim.state(), sim.measurement().unwrap());
        let counts = m[0] / quantum;
        assert!((counts - counts.round()).abs() < 1e-9, "{}", m[0]);
        assert!((m[0] - x[0]).abs() <= quantum / 2.0 + 1e-12);
        errors.push(m[1] - x[1]);
    }
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    // 4000 samples: the spread within 5 %, the mean within 4 standard errors.
    assert!((sd - 0.01).abs() < 5e-4 && mean.abs() < 4.0 * 0.01 / n.sqrt(), "sd {sd}, mean {mean}");
}

#[test]
fn a_design_on_nominal_parameters_uses_the_nominal_gain() {
    let mut plant = robot_lqr();
    plant.set_param("m2", 5.0).unwrap();
    let mut mismatched = plant.clone();
    mismatched.control.sampling.design_params = Some(Setup::new(SystemKind::Robot).params);
    let nominal = robot_lqr();
    let (_, nominal_design) = nominal.lqr().unwrap();
    let (_, plant_design) = plant.lqr().unwrap();
    let x = plant.initial_state();
    // At the upright equilibrium (u_eq = 0, x_ref = 0), u = -K x.
    let u = |k: &DMatrix<f64>| -(0..4).map(|j| k[(0, j)] * x[j]).sum::<f64>();
    let sim = mismatched.build().unwrap();
    assert_eq!(sim.input()[0], u(&nominal_design.k));
    assert_ne!(sim.input()[0], u(&plant_design.k));
    assert_eq!(sim.params(), plant.params, "the plant keeps its own parameters");
}

#[test]
fn impossible_sensing_is_refused_with_what_is_wrong() {
    let err = |f: &dyn Fn(&mut Setup)| {
        let mut s = robot_lqr();
        f(&mut s);
        s.build().unwrap_err().to_string()
    };
    let e = err(&|s| {
        s.control.sampling.measure = vec![false, false, false, true];
        s.control.sampling.observer = ObserverKind::Kalman;
    });
    assert!(e.contains("not observable") && e.contains("'theta1'"), "{e}");
    let e = err(&|s| s.control.sampling.measure = vec![true, true, false, false]);
    assert!(e.contains("needs an observer"), "{e}");
    let e = err(&|s| {
        s.control.sampling.measure = vec![true, true, false, false];
        s.control.sampling.observer = ObserverKind::Kalman;
        s.control.sampling.noise = vec![0.0, 0.0, 0.1, 0.0];
    });
    assert!(e.contains("'theta1_dot', which is not measured"), "{e}");
    let e = err(&|s| s.control.sampling.counts = vec![0, 0, 100, 0]);
    assert!(e.contains("for angles") && e.contains("rad/s"), "{e}");
    let e = err(&|s| s.control.sampling.gain_design = GainDesign::Discrete);
    assert!(e.contains("needs a sample rate"), "{e}");
    let e = err(&|s| s.control.sampling.sample_rate = Some(-5.0));
    assert!(e.contains("sample_rate must be in (0, 100000] Hz, got -5"), "{e}");
    let e = err(&|s| s.control.sampling.noise = vec![f64::NAN, 0.0, 0.0, 0.0]);
    assert!(e.contains("noise on 'theta1'"), "{e}");
}

#[test]
fn a_sampled_run_can_be_restarted_and_edited_without_starting_over() {
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(100.0);
    s.control.sampling.noise = vec![0.0, 1e-3, 0.0, 0.0];
    let mut sim = s.build().unwrap();
    sim.advance_to(0.5).unwrap();
    // A fresh run from the same start is the same run.
    let mut again = sim.restarted_at(&s.initial_state());
    again.advance_to(0.5).unwrap();
    assert_eq!(again.state(), sim.state());
    // An edit of the gains carries the noise on: the run goes on from where it is.
    let mut edited = s.control.clone();
    edited.q[1] = 200.0;
    sim.set_control(&edited).unwrap();
    sim.advance_to(3.0).unwrap();
    assert!(sim.state()[1].abs() < 0.01, "{:?}", sim.state());
}

#[test]
fn the_poles_of_a_delayed_loop_are_the_roots_of_its_characteristic_polynomial_and_say_when_it_fails() {
    use lagrange_lab::dynamics::setup::delayed_loop;
    use nalgebra::dmatrix;
    // Scalar, one sample late: x' = a x + b w, w' = -k x, so z^2 - a z + b k = 0.
    let (a, b, k) = (1.1_f64, 0.5_f64, 0.9_f64);
    let z = delayed_loop(&dmatrix![a], &dmatrix![b], &dmatrix![k], 1).complex_eigenvalues();
    // Here a^2 < 4 b k: the pair a/2 ± i sqrt(4 b k - a^2)/2.
    let (re, im) = (a / 2.0, (4.0 * b * k - a * a).sqrt() / 2.0);
    for sign in [1.0, -1.0] {
        assert!(z.iter().any(|l| (l.re - re).abs() < 1e-12 && (l.im - sign * im).abs() < 1e-12), "{z}");
    }
    // The robot at 50 Hz: without delay the sampled loop is stable; 100 ms late it is not, and
    // the run falls over.
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(50.0);
    let (_, poles) = s.loop_gain().unwrap();
    assert!(poles.iter().all(|l| l.re < 0.0), "{poles:?}");
    s.control.sampling.delay = 5;
    let (_, poles) = s.loop_gain().unwrap();
    assert_eq!(poles.len(), 4 + 5, "the delay line's poles are there (none at z = 0 here)");
    assert!(poles.iter().any(|l| l.re > 0.0), "{poles:?}");
    let mut sim = s.build().unwrap();
    let _ = sim.advance_to(10.0);
    assert!(
        sim.events().iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell),
        "{:?}",
        sim.state()
    );
}

/// A sampled loop too slow for its gain is called unstable, and the run that grows says so
/// instead of blaming the integrator; where the loop is stable (faster, or the discrete design
/// for the same rate) it is not. The evidence is the run itself: from a tilt of 1e-4 rad an
/// unstable loop's tilt grows a hundredfold, a stable one's decays.
#[test]
fn a_sampled_loop_too_slow_for_its_gain_is_called_unstable_and_blamed_for_the_growth() {
    let verdict = |rate: f64, gain: GainDesign| {
        let mut s = robot_lqr();
        s.set_init("theta2", 1e-4).unwrap();
        s.control.sampling.sample_rate = Some(rate);
        s.control.sampling.gain_design = gain;
        let (_, poles) = s.loop_gain().unwrap();
        let poles: Vec<(f64, f64)> = poles.iter().map(|l| (l.re, l.im)).collect();
        let mut sim = s.build().unwrap();
        // Where it grows, the tilt's largest size before it falls or diverges.
        let mut largest: f64 = 0.0;
        let mut end = None;
        for k in 1..=300 {
            if let Err(e) = sim.advance_to(0.02 * k as f64) {
                end = Some(e.because(s.unstable_loop(&poles)).to_string());
                break;
            }
            largest = largest.max(sim.state()[1].abs());
            if !sim.events().is_empty() {
                break;
            }
        }
        (s.unstable_loop(&poles), largest, sim.state()[1].abs(), end)
    };
    let (why, largest, _, end) = verdict(5.0, GainDesign::Continuous);
    let why = why.expect("5 Hz with the continuous gain is unstable");
    assert!(why.contains("sampled at 5 Hz") && why.contains("grows like"), "{why}");
    assert!(largest > 1e-2, "the tilt stayed within {largest} rad: not unstable");
    if let Some(end) = end {
        assert!(end.contains("sampled at 5 Hz is unstable") && !end.contains("smaller step"), "{end}");
    }
    for (rate, gain) in [(100.0, GainDesign::Continuous), (5.0, GainDesign::Discrete)] {
        let (why, _, last, end) = verdict(rate, gain);
        assert_eq!(why, None, "{rate} Hz, {gain:?}");
        assert_eq!(end, None, "{rate} Hz, {gain:?}");
        assert!(last < 1e-5, "{rate} Hz, {gain:?}: the tilt is {last} rad after 6 s");
    }
}

/// Where the loop does not grow, its verdict names the slowest pole, and the run bears it out:
/// from a small tilt the state's size decays late in the run at that pole's rate (measured on
/// the nonlinear run, not taken from the poles), for the continuous loop and for the discrete
/// design at 5 Hz. An unstable loop and the open loop get no such verdict.
#[test]
fn a_stable_loops_verdict_names_the_slowest_pole_and_the_run_decays_at_its_rate() {
    let decay = |rate: Option<f64>| {
        let mut s = robot_lqr();
        s.set_init("theta2", 1e-4).unwrap();
        s.control.sampling.sample_rate = rate;
        if rate.is_some() {
            s.control.sampling.gain_design = GainDesign::Discrete;
        }
        let (_, poles) = s.loop_gain().unwrap();
        let poles: Vec<(f64, f64)> = poles.iter().map(|l| (l.re, l.im)).collect();
        let verdict = s.stable_loop(&poles).expect("a stable loop has a verdict");
        let slowest = poles.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        let mut sim = s.build().unwrap();
        let size = |sim: &dyn Simulation| sim.state().iter().map(|v| v * v).sum::<f64>().sqrt();
        // Whole sample periods apart, so that a sampled run is compared at like phases.
        sim.advance_to(10.0).unwrap();
        let early = size(sim.as_ref());
        sim.advance_to(12.0).unwrap();
        let late = size(sim.as_ref());
        (verdict, slowest, libm::log(late / early) / 2.0)
    };
    for (rate, which) in [(None, "closed loop:"), (Some(5.0), "closed loop sampled at 5 Hz:")] {
        let (verdict, slowest, measured) = decay(rate);
        assert!(verdict.starts_with(which) && verdict.contains("asymptotically stable"), "{verdict}");
        assert!(verdict.contains(&lagrange_lab::dynamics::format::fmt_complex(slowest, 0.0, 3)), "{verdict}");
        assert!(
            (measured - slowest).abs() < 0.02 * slowest.abs(),
            "{rate:?}: the run decays at {measured} /s, the slowest pole is {slowest} /s"
        );
    }
    let mut s = robot_lqr();
    s.control.sampling.sample_rate = Some(5.0);
    let (_, poles) = s.loop_gain().unwrap();
    let poles: Vec<(f64, f64)> = poles.iter().map(|l| (l.re, l.im)).collect();
    assert!(s.unstable_loop(&poles).is_some() && s.stable_loop(&poles).is_none());
    s.control.mode = ControlMode::OpenLoop;
    assert_eq!(s.stable_loop(&poles), None);
}
