//! The app as a student explores it: sliders dragged to their ends, junk typed into the boxes,
//! systems switched mid-run, slow frames. Nothing may break, freeze, or mislead. Driven through
//! the real widgets with egui_kittest.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use lagrange_lab::dynamics::{ControlMode, Integrator, SystemKind};
use lagrange_lab::lab::{Action, Lab, StartOptions};
use lagrange_lab::render::Backend;
use lagrange_lab::ui::{App, PLOTS, UiState, plot_id};

fn harness(system: SystemKind, paused: bool) -> Harness<'static, App> {
    let (lab, _) = Lab::new(StartOptions { system, paused, ..StartOptions::default() });
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(2);
    h
}

/// The value box of a slider, by its accessible name (`"l [m] value"`).
fn text_box<'t>(h: &'t Harness<'static, App>, name: &'t str) -> egui_kittest::Node<'t> {
    h.get_by_role_and_label(Role::TextInput, name)
}

/// Types `text` into the value box of the slider labelled `label`, keystroke by keystroke,
/// running a frame after each, and returns the parameter values seen while typing.
fn type_into(h: &mut Harness<'static, App>, label: &str, text: &str, index: usize) -> Vec<f64> {
    let name = format!("{label} value");
    text_box(h, &name).focus();
    h.run_steps(1);
    text_box(h, &name).set_text_value_accesskit("");
    h.run_steps(1);
    let mut seen = Vec::new();
    for c in text.chars() {
        text_box(h, &name).type_text(&c.to_string());
        h.run_steps(1);
        seen.push(h.state().lab.session().setup().params[index]);
    }
    seen
}

/// Every plot the current session shows has finite, non-empty bounds (its axes and ticks draw).
fn plots_have_axes(h: &Harness<'static, App>) -> Result<(), String> {
    let session = h.state().lab.session();
    for name in PLOTS {
        if let Some(memory) = egui_plot::PlotMemory::load(&h.ctx, plot_id(session, name)) {
            let b = memory.bounds();
            let (min, max) = (b.min(), b.max());
            let sane = min.iter().chain(&max).all(|v| v.is_finite()) && max[0] > min[0] && max[1] > min[1];
            if !sane {
                return Err(format!(
                    "plot '{name}' of {} has bounds {min:?} to {max:?}",
                    session.system().name()
                ));
            }
        }
    }
    Ok(())
}

/// A pendulum that spins about the vertical for a minute has an azimuth of some 100 rad; its
/// plot draws it within ±pi (and says so), so the polar angle beside it on the shared axis
/// keeps its scale. The run's own values stay unwrapped.
#[test]
fn a_spinning_azimuth_is_plotted_within_a_turn() {
    let text = "system = \"pendulum\"\n[initial]\ntheta = 1.2\nphi_dot = 2\n";
    let scenario = lagrange_lab::scenario::Scenario::from_toml(text).unwrap();
    let (lab, _) =
        Lab::new(StartOptions { scenario: Some(scenario), paused: false, ..StartOptions::default() });
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(2);
    for _ in 0..600 {
        h.state_mut().lab.tick(0.1);
    }
    h.run_steps(3);
    let session = h.state().lab.session();
    let phi = session.sim().state()[1];
    assert!(phi > 50.0, "the azimuth is unwrapped in the run: {phi}");
    let memory = egui_plot::PlotMemory::load(&h.ctx, plot_id(session, "coordinates")).expect("plotted");
    let (min, max) = (memory.bounds().min(), memory.bounds().max());
    // (Room for the legend above the lines: a few radians more.)
    assert!(min[1] >= -8.0 && max[1] <= 8.0, "the coordinates plot spans {min:?} to {max:?}");
    assert!(h.query_by_label_contains("phi [rad] mod 2π").is_some(), "the legend says it is wrapped");
}

/// A robot 183 km down the floor is drawn as one near zero, moved by what its wheel turns
/// apart: the renderer's f32 had steps of 1.5 cm there, and the floor's 10 cm grid broke up.
/// The picture is built about a point near the robot, in f64 first.
#[test]
fn a_robot_far_out_is_drawn_as_one_near_zero() {
    let robot =
        lagrange_lab::dynamics::systems::Robot::from_params(&SystemKind::Robot.spec().default_params());
    let near = 0.3 / robot.r;
    // Whole turns of the wheel apart: the same picture, only moved along x.
    let turns = (183e3 / (std::f64::consts::TAU * robot.r)).round();
    let far = near + std::f64::consts::TAU * turns;
    let scene_at = |theta1: f64| {
        let text = format!("system = \"robot\"\n[initial]\ntheta1 = {theta1:?}\n");
        let scenario = lagrange_lab::scenario::Scenario::from_toml(&text).unwrap();
        let (lab, _) =
            Lab::new(StartOptions { scenario: Some(scenario), paused: true, ..StartOptions::default() });
        let session = lab.session();
        let origin = lagrange_lab::scene::render_origin(
            SystemKind::Robot,
            &session.setup().params,
            &session.sim().state(),
        );
        (session.scene(), robot.travel(theta1) - origin[0])
    };
    let ((a, at_a), (b, at_b)) = (scene_at(near), scene_at(far));
    assert!(robot.travel(far) > 1.8e5);
    let shift = (at_b - at_a) as f32;
    assert_eq!(a.instances.len(), b.instances.len());
    for (p, q) in a.instances.iter().zip(&b.instances) {
        let (p, q) = (p.world_from_local, q.world_from_local);
        for c in 0..3 {
            assert!((p.col(c) - q.col(c)).abs().max_element() < 1e-5, "{p:?} against {q:?}");
        }
        let moved = q.col(3).truncate() - glam::Vec3::X * shift;
        assert!((p.col(3).truncate() - moved).abs().max_element() < 1e-5, "{p:?} against {q:?}");
        assert!(q.col(3).x.abs() < 20.0, "drawn {} m from the renderer's origin", q.col(3).x);
    }
    let (ga, gb) = (a.ground.unwrap(), b.ground.unwrap());
    assert!((ga.center[0] - (gb.center[0] - shift)).abs() < 1e-5, "{ga:?} against {gb:?}");
    assert!(
        (a.camera.target - (b.camera.target - glam::Vec3::X * shift)).length() < 0.02,
        "the camera follows"
    );
    // The floor's marks still read the distance from zero.
    let marks: Vec<&str> = b.labels.iter().map(|(_, text)| text.as_str()).collect();
    let whole = robot.travel(far).round();
    assert!(marks.contains(&format!("{whole} m").as_str()), "{marks:?}");
}

#[test]
fn a_typed_value_applies_on_enter_not_per_keystroke() {
    let mut h = harness(SystemKind::Pendulum, true);
    // Over "1": typing "0.6" must not apply 0, then 0., then 0.6 on the way.
    let seen = type_into(&mut h, "l [m]", "0.6", 1);
    assert!(seen.iter().all(|v| *v == 1.0), "applied while typing: {seen:?}");
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params[1], 0.6);
}

#[test]
fn junk_and_out_of_range_values_are_refused_inline_and_the_last_good_value_stays() {
    let mut h = harness(SystemKind::Drone, true);
    for (junk, needle) in [
        ("-5", "[1e-10, 100] kg"),
        ("0", "[1e-10, 100] kg"),
        ("NaN", "finite number"),
        ("abc", "expected a number"),
        ("1e300", "[1e-10, 100] kg"),
        ("1e-320", "[1e-10, 100] kg"),
    ] {
        type_into(&mut h, "m [kg]", junk, 6);
        h.key_press(egui::Key::Enter);
        h.run_steps(2);
        assert_eq!(h.state().lab.session().setup().params[6], 0.05, "{junk} changed m");
        assert!(
            h.query_by_label_contains(needle).is_some(),
            "{junk}: no inline message mentioning {needle:?}"
        );
    }
    // A good value clears the message.
    type_into(&mut h, "m [kg]", "0.07", 6);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params[6], 0.07);
    assert!(h.query_by_label_contains("Not applied").is_none());
}

#[test]
fn the_robot_tilt_slider_reaches_the_floor() {
    let mut h = harness(SystemKind::Robot, true);
    h.get_by_label("Initial state").click();
    h.run_steps(2);
    let slider = h.get_by_role_and_label(Role::Slider, "theta2 [rad]");
    let max = slider.accesskit_node().max_numeric_value().unwrap();
    let floor = (-0.061_f64 / 0.4).acos();
    assert!((max - floor).abs() < 1e-9, "the slider stops at {max}, the floor is at {floor}");
}

#[test]
fn plots_recover_after_a_divergence_through_reset_and_switches() {
    let mut h = harness(SystemKind::Robot, false);
    // Stiff gains at a coarse step: the app says so and waits; run anyway, the run blows up.
    let lab = &mut h.state_mut().lab;
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    control.r = vec![3e-6];
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    assert!(lab.session().warning().is_some(), "the step is beyond RK4's limit: say so");
    assert!(lab.session().blocked() && !lab.session().can_run(), "and wait");
    lab.apply(Action::RunBeyondLimit).unwrap();
    assert!(lab.session().can_run() && lab.session().warning().is_some());
    for _ in 0..200 {
        h.state_mut().lab.tick(0.05);
        h.run_steps(1);
        if h.state().lab.session().halted().is_some() {
            break;
        }
    }
    assert!(h.state().lab.session().halted().is_some(), "it diverged");
    assert!(h.state().lab.session().sim().state().iter().all(|v| v.is_finite()));
    h.run_steps(2);
    plots_have_axes(&h).unwrap();
    // Reset and every other system: axes everywhere.
    h.get_by_label("Reset").click();
    h.run_steps(3);
    plots_have_axes(&h).unwrap();
    for name in ["Pulleys", "Pendulum", "Drone"] {
        h.get_by_label(name).click();
        h.run_steps(3);
        h.state_mut().lab.tick(0.05);
        h.run_steps(2);
        plots_have_axes(&h).unwrap();
    }
}

#[test]
fn a_halted_run_does_not_pause_the_others_and_runs_again_after_reset() {
    let mut h = harness(SystemKind::Pulleys, false);
    let lab = &mut h.state_mut().lab;
    let mut params = lab.session().setup().params.clone();
    params[5] = 1e5; // k1
    params[6] = 1e5; // k2
    lab.apply(Action::SetParams(params)).unwrap();
    lab.apply(Action::SetIntegrator(Integrator::rk4(0.05))).unwrap();
    lab.apply(Action::RunBeyondLimit).unwrap();
    for _ in 0..400 {
        h.state_mut().lab.tick(0.1);
        if h.state().lab.session().halted().is_some() {
            break;
        }
    }
    assert!(h.state().lab.session().halted().is_some());
    assert!(!h.state().lab.running(), "the halted run stands still");
    // The pendulum plays on.
    h.get_by_label("Pendulum").click();
    h.run_steps(2);
    assert!(h.state().lab.running(), "switching to another system: it runs");
    let t = h.state().lab.session().sim().t();
    h.state_mut().lab.tick(0.05);
    assert!(h.state().lab.session().sim().t() > t);
    // Back to the pulleys, with a step that carries them: Reset runs them again from the start.
    h.get_by_label("Pulleys").click();
    h.run_steps(2);
    h.state_mut().lab.apply(Action::SetIntegrator(Integrator::rk4(1e-4))).unwrap();
    h.get_by_label("Reset").click();
    h.run_steps(2);
    assert!(h.state().lab.running());
    h.state_mut().lab.tick(0.05);
    assert!(h.state().lab.session().sim().t() > 0.0);
}

#[test]
fn an_edit_starts_a_new_segment_and_never_rewrites_the_past() {
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Pulleys, ..StartOptions::default() });
    for _ in 0..50 {
        lab.tick(0.02);
    }
    let before: Vec<(f64, Option<f64>, u32)> =
        lab.session().history().iter().map(|s| (s.t, s.drift, s.segment)).collect();
    let mut params = lab.session().setup().params.clone();
    params[5] = 150.0; // k1
    lab.apply(Action::SetParams(params)).unwrap();
    for _ in 0..50 {
        lab.tick(0.02);
    }
    let after: Vec<(f64, Option<f64>, u32)> =
        lab.session().history().iter().map(|s| (s.t, s.drift, s.segment)).collect();
    assert_eq!(&after[..before.len()], &before[..], "the history before the edit is unchanged");
    let new = after[before.len()..].iter().map(|s| s.2).collect::<Vec<_>>();
    assert!(new.iter().all(|&s| s > before.last().unwrap().2), "new samples are in a new segment");
    // The new segment's drift starts from its own reference (the energy changed with k1).
    let first_new = after[before.len()].1.unwrap();
    assert!(first_new.abs() < 1e-6, "drift {first_new} J at the start of the new segment");
    assert_eq!(lab.session().marks().back().unwrap().text, "edit");
}

#[test]
fn a_varying_input_is_not_energy_drift() {
    // A sine torque on the pulleys: T + V swings with the input's work, T + V - W_in does not.
    let mut setup = lagrange_lab::dynamics::Setup::new(SystemKind::Pulleys);
    setup.control.signals[0] = Some(lagrange_lab::dynamics::Signal {
        waveform: lagrange_lab::dynamics::Waveform::Sine,
        offset: 0.4905,
        amplitude: 0.5,
        frequency: 2.0,
        ..Default::default()
    });
    let mut sim = setup.build().unwrap();
    let (e0, m0) = (sim.energy(), sim.mechanical_energy());
    let (mut drift, mut swing) = (0.0_f64, 0.0_f64);
    for k in 1..=300 {
        sim.advance_to(k as f64 * 0.01).unwrap();
        drift = drift.max((sim.energy() - e0).abs());
        swing = swing.max((sim.mechanical_energy() - m0).abs());
    }
    assert!(swing > 0.01, "the input does work: T + V changes by {swing} J");
    assert!(drift < 1e-8, "the balance drifts by {drift} J");
}

#[test]
fn time_runs_at_the_asked_speed_under_slow_frames_or_says_it_does_not() {
    // Software rendering at 1280 x 800: five frames a second. Each must count in full.
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Pendulum, ..StartOptions::default() });
    for _ in 0..25 {
        lab.tick(0.2);
    }
    assert!(
        (lab.session().sim().t() - 5.0).abs() < 1e-9,
        "simulated {} s in 5 s of 0.2 s frames",
        lab.session().sim().t()
    );
    let factor = lab.realtime_factor().unwrap();
    assert!((factor - 1.0).abs() < 0.01, "real-time factor {factor}");
    // At 4x too.
    lab.apply(Action::SetSpeed(4.0)).unwrap();
    let t = lab.session().sim().t();
    // Just after the switch nothing is told: the frames so far ran at 1x (a blend of them
    // read "runs at 0.91x" beside 4x).
    lab.tick(0.2);
    assert_eq!(lab.realtime_factor(), None, "told after one frame at 4x");
    for _ in 0..9 {
        lab.tick(0.2);
    }
    assert!((lab.session().sim().t() - t - 8.0).abs() < 1e-9, "4x: {} s in 2 s", lab.session().sim().t() - t);
    let factor = lab.realtime_factor().unwrap();
    assert!((factor - 4.0).abs() < 0.04, "4x runs at {factor}x");
    // A gap (a hidden tab) is dropped, and the factor says so.
    lab.apply(Action::SetSpeed(1.0)).unwrap();
    for _ in 0..5 {
        lab.tick(2.0);
    }
    let factor = lab.realtime_factor().unwrap();
    assert!(factor < 0.5, "after long gaps the factor is {factor}");
    // The UI shows it beside the speed.
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(1);
    assert!(h.query_by_label_contains("runs at 0.").is_some(), "the real factor is shown");
}

#[test]
fn a_model_driven_past_its_validity_says_so() {
    // A torque three times the holding torque lifts the mass through pulley 1.
    let mut h = harness(SystemKind::Pulleys, false);
    let lab = &mut h.state_mut().lab;
    let mut control = lab.session().setup().control.clone();
    control.signals[0] = Some(lagrange_lab::dynamics::Signal::constant(1.5));
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    for _ in 0..60 {
        h.state_mut().lab.tick(0.05);
    }
    h.run_steps(2);
    let shows =
        |h: &Harness<'static, App>, needle: &str| h.query_all_by_label_contains(needle).next().is_some();
    assert!(shows(&h, "risen to pulley 1"), "the drawing's limit is named");
    // And the camera follows the mass.
    let camera = h.state().lab.session().camera();
    let at_start =
        lagrange_lab::scene::default_camera(SystemKind::Pulleys, &h.state().lab.session().setup().params);
    assert!(camera.target.z > at_start.target.z + 0.1, "the camera stayed at {:?}", camera.target);
    // Lifted 10 cm above the hold, the spring pushes the rope up: a rope cannot push.
    let lab = &mut h.state_mut().lab;
    let mut init = lab.session().setup().init.clone();
    init[0] = Some(0.1);
    lab.apply(Action::SetInit(init)).unwrap();
    h.run_steps(2);
    assert!(shows(&h, "slack"), "the slack string is named");
}

#[test]
fn a_new_waveform_starts_with_an_amplitude() {
    let mut h = harness(SystemKind::Robot, true);
    h.get_by_label("tau [N m] waveform").click();
    h.run_steps(2);
    h.get_by_label("sine").click();
    h.run_steps(2);
    let signal = h.state().lab.session().setup().control.signals[0].unwrap();
    assert_eq!(signal.waveform, lagrange_lab::dynamics::Waveform::Sine);
    assert!(signal.amplitude > 0.0, "a sine of amplitude 0 does nothing");
}

#[test]
fn the_view_keeps_its_width_as_sections_open() {
    for system in SystemKind::ALL {
        let mut h = harness(system, true);
        let width = h.state().ui.view_rect().unwrap().width();
        for name in ["Initial state", "Integrator", "View"] {
            h.get_by_label(name).click();
            h.run_steps(3);
        }
        if system != SystemKind::Pendulum {
            h.get_by_label("LQR").click();
            h.run_steps(3);
        }
        let now = h.state().ui.view_rect().unwrap().width();
        assert_eq!(now, width, "{}: the 3D view went from {width} to {now} points wide", system.name());
    }
}

#[test]
fn notices_fade_and_the_keys_are_shown() {
    let mut h = harness(SystemKind::Drone, true);
    h.state_mut().ui.set_notice(Some("hello".into()));
    h.run_steps(2);
    assert!(h.query_by_label("hello").is_some());
    // Well past the notice's time (egui's clock advances a frame at a time here).
    for _ in 0..600 {
        h.step();
    }
    h.run_steps(1);
    assert!(h.state().ui.notice().is_none(), "the notice faded");
    h.get_by_label("View").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("Space plays and pauses").is_some());
}

/// The run and its plotted history do not depend on the frames: two frame sequences as unlike
/// as a fast GPU's and software rendering's, at 1x and at 4x, give samples at the same times,
/// multiples of 20 ms, each the state the core reaches at that time from the same setup (what
/// `simulate --every 0.02` prints), bit for bit. The robot falls on the way (an impact).
#[test]
fn the_history_is_the_same_whatever_the_frames_and_is_the_cores_run_every_20_ms() {
    let run = |frames: &[f64], speed: f64, seconds: f64| {
        let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Robot, ..StartOptions::default() });
        lab.apply(Action::SetSpeed(speed)).unwrap();
        let mut wall = 0.0;
        for dt in frames.iter().cycle() {
            if wall >= seconds / speed {
                break;
            }
            lab.tick(*dt);
            wall += dt;
        }
        let session = lab.session();
        let samples: Vec<(f64, Vec<f64>)> = session.history().iter().map(|s| (s.t, s.x.clone())).collect();
        (session.setup().clone(), samples)
    };
    let (setup, smooth) = run(&[1.0 / 60.0], 1.0, 2.5);
    let (_, jerky) = run(&[0.21, 0.013, 0.25, 0.0371, 0.002, 0.117], 1.0, 2.5);
    let (_, fast) = run(&[0.19, 0.23, 0.041], 4.0, 2.5);
    assert!(smooth.len() > 100, "{} samples", smooth.len());
    for (name, other) in [("jerky frames", &jerky), ("4x", &fast)] {
        let shared = smooth.len().min(other.len());
        assert!(shared > 100, "{name}: {shared} samples in common");
        for (a, b) in smooth.iter().zip(other.iter()).take(shared) {
            assert_eq!(a.0.to_bits(), b.0.to_bits(), "{name}: samples at {} and {}", a.0, b.0);
            let same = a.1.iter().zip(&b.1).all(|(p, q)| p.to_bits() == q.to_bits());
            assert!(same, "{name}: the state at {} s differs: {:?} / {:?}", a.0, a.1, b.1);
        }
    }
    let mut sim = setup.build().unwrap();
    for (t, x) in &smooth {
        let k = libm::round(t / 0.02);
        assert!((t - k * 0.02).abs() < 1e-12, "a sample at {t} s, not on the 20 ms grid");
        sim.advance_to(k * 0.02).unwrap();
        let same = sim.state().iter().zip(x).all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(same, "at {t} s the page has {x:?}, the core {:?}", sim.state());
    }
    assert!(sim.events().iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell), "no fall");
}

/// A parameter in its range that leaves LQR nothing to solve (a feather of a body: the wheel
/// all but decoupled) is refused beside its box, saying why, and the run keeps the last good
/// value; a value the design takes is applied.
#[test]
fn a_parameter_that_breaks_the_design_is_refused_beside_its_box() {
    let mut h = harness(SystemKind::Robot, true);
    let mut control = h.state().lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.run_steps(2);
    type_into(&mut h, "m2 [kg]", "1e-7", 1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params[1], 3.5, "m2 changed");
    assert!(h.query_by_label_contains("Not applied").is_some(), "no inline refusal");
    let inline = h.query_by_label_contains("barely reach");
    assert!(inline.is_some(), "no inline reason naming the unreachable mode");
    // Once, beside the box: not also at the top of the panel, as the session's refusal.
    assert_eq!(h.query_all_by_label_contains("Not applied").count(), 1, "the reason went to the top too");
    assert!(h.state().lab.session().error().is_none(), "the reason went to the top of the panel");
    type_into(&mut h, "m2 [kg]", "2", 1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params[1], 2.0);
}

/// A setpoint dragged far makes the controller ask for more than the motor is declared for:
/// the panel says so (the value and the range), and a change starts the account afresh.
#[test]
fn the_app_says_when_the_controller_asks_beyond_the_inputs_range() {
    let mut h = harness(SystemKind::Drone, true);
    let lab = &mut h.state_mut().lab;
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    lab.apply(Action::SetControl(Box::new(control.clone()))).unwrap();
    assert!(
        lab.session().caveats().iter().all(|c| !c.contains("declared for it")),
        "the default stays within"
    );
    control.setpoint[0] = 5.0;
    lab.apply(Action::SetControl(Box::new(control.clone()))).unwrap();
    h.run_steps(2);
    let shows =
        |h: &Harness<'static, App>, needle: &str| h.query_all_by_label_contains(needle).next().is_some();
    assert!(shows(&h, "the controller's V reached"), "{:?}", h.state().lab.session().caveats());
    assert!(shows(&h, "beyond the [-50, 50] V declared for it"));
    // Saturated at the range, nothing is beyond it.
    control.u_max = Some(50.0);
    h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.run_steps(2);
    assert!(!shows(&h, "the controller's V reached"));

    // In open loop there is no controller: the signal asked for it, and the panel says so.
    let mut h = harness(SystemKind::Robot, true);
    let lab = &mut h.state_mut().lab;
    let mut control = lab.session().setup().control.clone();
    control.signals[0] = Some(lagrange_lab::dynamics::Signal { offset: 500.0, ..Default::default() });
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.run_steps(2);
    let caveats = h.state().lab.session().caveats();
    assert!(caveats.iter().any(|c| c.starts_with("the open-loop tau reached 500 N m")), "{caveats:?}");
    assert!(caveats.iter().all(|c| !c.contains("controller's")), "{caveats:?}");
}

/// RK4 beyond its stability need not blow up: the drone with a platform of 0.05 g, at the
/// default 500 µs step, chattered and then settled on a platform resting 22 m up at -2e5 m/s
/// (a fixed point of the integrator, not a motion of the model). The app does not run such a
/// step: it waits and says why; the step it offers runs, and agrees with Dormand–Prince at a
/// tight tolerance.
#[test]
fn a_step_beyond_rk4s_stability_waits_and_the_offered_step_agrees_with_dopri5() {
    let (mut lab, _) = Lab::new(StartOptions { system: SystemKind::Drone, ..StartOptions::default() });
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    let mut params = lab.session().setup().params.clone();
    let m = SystemKind::Drone.spec().parameters.iter().position(|q| q.name == "m").unwrap();
    params[m] = 5e-5; // the platform's mass [kg]
    lab.apply(Action::SetParams(params)).unwrap();
    lab.apply(Action::Reset).unwrap();
    assert!(lab.session().blocked(), "{:?}", lab.session().warning());
    for _ in 0..10 {
        lab.tick(0.02);
    }
    assert_eq!(lab.session().sim().t(), 0.0, "it waits");
    let (_, dt) = lab.session().warning().unwrap();
    lab.apply(Action::SetIntegrator(Integrator::rk4(dt.unwrap()))).unwrap();
    assert!(!lab.session().blocked() && lab.session().warning().is_none());
    while lab.session().sim().t() < 0.1 {
        lab.tick(0.02);
    }
    let t = lab.session().sim().t();
    let x = lab.session().sim().state();
    let mut reference = lab.session().setup().clone();
    reference.integrator = Integrator::dopri5(1e-11, 1e-13);
    let mut sim = reference.build().unwrap();
    sim.advance_to(t).unwrap();
    let y = sim.state();
    for (i, (a, b)) in x.iter().zip(&y).enumerate() {
        assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "state {i} at t = {t}: RK4 {a} against dopri5 {b}");
    }
    // And it is sane: the platform rises on the thrust, the load hangs below it.
    assert!(x[1] > 0.0 && x[1] < 1.0 && x[3] < x[1], "{x:?}");
}

/// The drone's hover height is a level, not a constant to scale by decades: its slider runs
/// linearly to ten times the default (5 m, the scene's scale), not to 500 m with the default
/// at its left end.
#[test]
fn the_drones_setpoint_slider_spans_the_scene() {
    let mut h = harness(SystemKind::Drone, true);
    let lab = &mut h.state_mut().lab;
    let mut control = lab.session().setup().control.clone();
    control.mode = ControlMode::Lqr;
    lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.run_steps(3);
    let slider = h.get_by_role_and_label(Role::Slider, "x_m [m]");
    let node = slider.accesskit_node();
    let (min, max) = (node.min_numeric_value().unwrap(), node.max_numeric_value().unwrap());
    assert!(min < 1e-6 && (max - 5.0).abs() < 1e-12, "{min} .. {max}");
}

/// A plot moved off the run (a drag, a zoom) shows a "follow" button, which puts it back to
/// following the run; a plot that follows shows none.
#[test]
fn a_moved_plot_offers_to_follow_the_run_again() {
    let mut h = harness(SystemKind::Robot, false);
    h.run_steps(3);
    assert!(h.query_by_label("follow").is_none());
    let id = plot_id(h.state().lab.session(), PLOTS[0]);
    let mut memory = egui_plot::PlotMemory::load(&h.ctx, id).expect("the plot was drawn");
    memory.auto_bounds = egui::Vec2b::FALSE;
    memory.store(&h.ctx, id);
    h.run_steps(2);
    h.get_by_label("follow").click();
    h.run_steps(2);
    assert!(egui_plot::PlotMemory::load(&h.ctx, id).unwrap().auto_bounds.all(), "it follows again");
    assert!(h.query_by_label("follow").is_none());
}
