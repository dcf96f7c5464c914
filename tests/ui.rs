//! The egui UI without a browser or GPU: egui_kittest drives the real widgets through the
//! accessibility tree, finding each by its label.

// Tests unwrap freely: a failure is the report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;
use lagrange_lab::dynamics::{ControlMode, SystemKind};
use lagrange_lab::lab::{Action, Lab, StartOptions};
use lagrange_lab::render::Backend;
use lagrange_lab::ui::{App, UiState};

/// The slider with this label (its text is a separate node with the same name).
fn slider<'t>(h: &'t Harness<'static, App>, label: &'t str) -> egui_kittest::Node<'t> {
    h.get_by_role_and_label(egui::accesskit::Role::Slider, label)
}

/// A window tall enough that the whole control panel is on screen (a click on a widget scrolled
/// out of view does not reach it).
fn tall_harness(system: SystemKind) -> Harness<'static, App> {
    let (lab, _) = Lab::new(StartOptions { system, paused: true, ..StartOptions::default() });
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 2000.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(2);
    h
}

fn harness(system: SystemKind) -> Harness<'static, App> {
    let (lab, _) = Lab::new(StartOptions { system, paused: true, ..StartOptions::default() });
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(2);
    h
}

/// The app opened from a link (a scenario's text), paused, `size` points large, after three
/// frames.
fn harness_for_link(text: &str, size: egui::Vec2) -> Harness<'static, App> {
    let scenario = lagrange_lab::scenario::Scenario::from_toml(text).unwrap();
    let (lab, problem) =
        Lab::new(StartOptions { scenario: Some(scenario), paused: true, ..StartOptions::default() });
    assert!(problem.is_none(), "{problem:?}");
    let app = App::new(lab, UiState::new(Backend::None, false));
    let mut h = Harness::builder().with_size(size).build_ui_state(|ui, app: &mut App| app.show(ui), app);
    h.run_steps(3);
    h
}

/// Focuses the text box `label`, replaces what it shows with `text` (or leaves it: `None`,
/// as typing alone appends) and presses Enter.
fn commit_text(h: &mut Harness<'static, App>, label: &str, text: Option<&str>) {
    h.get_by_role_and_label(egui::accesskit::Role::TextInput, label).focus();
    h.run_steps(1);
    if let Some(text) = text {
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.run_steps(1);
        h.get_by_role_and_label(egui::accesskit::Role::TextInput, label).type_text(text);
        h.run_steps(1);
    }
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
}

#[test]
fn every_parameter_slider_is_labelled_with_name_and_unit() {
    for system in SystemKind::ALL {
        let h = harness(system);
        for q in system.spec().parameters {
            let label = lagrange_lab::ui::widgets::label(q);
            let found = h.query_by_role_and_label(egui::accesskit::Role::Slider, &label).is_some();
            assert!(found, "{}: no slider labelled {label:?}", system.name());
        }
    }
}

#[test]
fn dragging_a_parameter_slider_changes_the_simulation() {
    let mut h = harness(SystemKind::Pendulum);
    let before = h.state().lab.session().sim().state();
    slider(&h, "l [m]").set_value_accesskit(2.0);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params[1], 2.0);
    // The simulation runs with the new length: one second later it differs from the old one.
    h.get_by_label("Play").click();
    h.run_steps(1);
    h.state_mut().lab.tick(0.05);
    let (mut reference, _) =
        Lab::new(StartOptions { system: SystemKind::Pendulum, ..StartOptions::default() });
    reference.tick(0.05);
    assert_ne!(h.state().lab.session().sim().state(), reference.session().sim().state());
    assert_ne!(before, h.state().lab.session().sim().state());
}

#[test]
fn switching_to_lqr_designs_a_gain_and_shows_it() {
    let mut h = harness(SystemKind::Pulleys);
    h.get_by_label("Robot").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().system(), SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.mode, ControlMode::Lqr);
    assert!(h.query_by_label_contains("K (tau) = [").is_some(), "the gain is shown");
    assert!(h.query_by_label_contains("closed-loop poles").is_some());
    // Weights change the gain live.
    let k_before = h.state().lab.session().lqr().unwrap().k.clone();
    slider(&h, "Q theta2").set_value_accesskit(1000.0);
    h.run_steps(2);
    let k_after = h.state().lab.session().lqr().unwrap().k.clone();
    assert_ne!(k_before, k_after);
}

#[test]
fn an_invalid_edit_is_explained_inline_and_the_last_good_state_kept() {
    let mut h = harness(SystemKind::Robot);
    let good = h.state().lab.session().setup().params.clone();
    let mut bad = good.clone();
    bad[4] = -1.0; // L
    h.state_mut().lab.apply(Action::SetParams(bad)).unwrap();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().params, good);
    assert!(h.query_by_label_contains("parameter 'L' of 'robot' must be in").is_some(), "the error is shown");

    // An invalid controller: the reason inline, the running controller and its gain kept.
    h.get_by_label("LQR").click();
    h.run_steps(2);
    let k = h.state().lab.session().lqr().unwrap().k.clone();
    let control = h.state().lab.session().setup().control.clone();
    let mut bad = control.clone();
    bad.r = vec![0.0];
    h.state_mut().lab.apply(Action::SetControl(Box::new(bad))).unwrap();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control, control);
    assert_eq!(h.state().lab.session().lqr().unwrap().k, k);
    assert!(h.query_by_label_contains("R weight of input 'tau' must be").is_some(), "the reason is shown");
}

#[test]
fn play_pause_and_reset() {
    let mut h = harness(SystemKind::Drone);
    assert!(!h.state().lab.running());
    h.get_by_label("Play").click();
    h.run_steps(2);
    assert!(h.state().lab.running());
    h.state_mut().lab.tick(0.05);
    assert!(h.state().lab.session().sim().t() > 0.0);
    h.get_by_label("Pause").click();
    h.run_steps(1);
    assert!(!h.state().lab.running());
    let t = h.state().lab.session().sim().t();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().sim().t(), t, "paused: time stands still");
    h.get_by_label("Reset").click();
    h.run_steps(1);
    assert_eq!(h.state().lab.session().sim().t(), 0.0, "reset restarts at t = 0");
}

#[test]
fn the_scenario_window_round_trips_the_setup() {
    let mut h = harness(SystemKind::Drone);
    h.get_by_label("Scenario…").click();
    h.run_steps(2);
    let text = h.state().ui.scenario_text().map(str::to_owned).expect("the window shows the scenario");
    let scenario = lagrange_lab::scenario::Scenario::from_toml(&text).unwrap();
    let setup = h.state().lab.session().setup();
    assert_eq!(scenario.setup.params, setup.params);
    assert_eq!(scenario.setup.initial_state(), setup.initial_state());
    assert_eq!(scenario.setup.control, setup.control);
    assert_eq!(scenario.setup.integrator, setup.integrator);
    // Exported again, the text is the same: nothing is lost or rounded.
    assert_eq!(scenario.to_toml(), text);
    h.get_by_label("Copy").click();
    h.run_steps(2);
    assert_eq!(h.state().ui.notice(), Some("scenario copied to the clipboard"));
    h.get_by_label("Load").click();
    h.run_steps(2);
    assert!(h.state().ui.scenario_error().is_none());
}

#[test]
fn showing_the_ui_changes_nothing_by_itself() {
    // Sliders must not round or clamp a value the user did not touch (kd = 1e-7, say).
    for system in SystemKind::ALL {
        let mut h = harness(system);
        for name in ["Initial state", "Integrator", "View"] {
            h.get_by_label(name).click();
            h.run_steps(2);
        }
        let fresh = lagrange_lab::dynamics::Setup::new(system);
        assert_eq!(h.state().lab.session().setup(), &fresh, "{}", system.name());
    }
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(3);
    let mut expected = lagrange_lab::dynamics::Setup::new(SystemKind::Robot);
    expected.control.mode = ControlMode::Lqr;
    assert_eq!(h.state().lab.session().setup(), &expected);
}

#[test]
fn an_equilibrium_branch_is_a_choice_not_a_slider() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    // With the default r < L, hanging would put the body inside the floor: refused, and why.
    h.get_by_label("hanging").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.setpoint[1], 0.0);
    assert!(h.query_by_label_contains("inside the floor").is_some(), "the reason is shown");
    // With r >= L the body swings under the axle: hanging is an equilibrium.
    let mut params = h.state().lab.session().setup().params.clone();
    params[5] = 0.5; // r [m]
    h.state_mut().lab.apply(Action::SetParams(params)).unwrap();
    h.run_steps(2);
    h.get_by_label("hanging").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.setpoint[1], std::f64::consts::PI);
    h.get_by_label("upright").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.setpoint[1], 0.0);
}

#[test]
fn the_layout_holds_still_while_the_simulation_runs() {
    // The plots fill their panel exactly: a panel that sizes itself to its content must neither
    // shrink nor grow from frame to frame (the 3D view would creep).
    for system in SystemKind::ALL {
        let mut h = harness(system);
        h.state_mut().lab.apply(Action::TogglePlay).unwrap();
        h.run_steps(3);
        let first = h.state().ui.view_rect().unwrap();
        for _ in 0..20 {
            h.state_mut().lab.tick(0.02);
            h.run_steps(1);
        }
        assert_eq!(h.state().ui.view_rect().unwrap(), first, "{}: the 3D view moved", system.name());
    }
}

#[test]
fn a_diverging_simulation_stops_at_its_last_good_state_and_says_so() {
    let mut h = harness(SystemKind::Pulleys);
    let lab = &mut h.state_mut().lab;
    let mut params = lab.session().setup().params.clone();
    params[5] = 1e5; // k1 [N/m]
    params[6] = 1e5; // k2
    lab.apply(Action::SetParams(params)).unwrap();
    lab.apply(Action::SetIntegrator(lagrange_lab::dynamics::Integrator::rk4(0.05))).unwrap();
    assert!(lab.session().error().is_none(), "{:?}", lab.session().error());
    // RK4 at 50 ms on these springs (|lambda| dt >> 2.8): it waits, and says why, until asked
    // to run anyway; then it grows until it overflows.
    h.run_steps(2);
    assert!(h.query_by_label_contains("Not running: 'pulleys' is too stiff for this step").is_some());
    h.get_by_label("run anyway").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("Running beyond RK4's stability, as asked").is_some());
    h.state_mut().lab.apply(Action::TogglePlay).unwrap();
    for _ in 0..400 {
        h.state_mut().lab.tick(0.1);
        if !h.state().lab.running() {
            break;
        }
    }
    h.run_steps(2);
    let app = h.state();
    assert!(!app.lab.running(), "the app pauses");
    let halted = app.lab.session().halted().expect("the reason is kept");
    assert!(halted.contains("diverged"), "{halted}");
    assert!(app.lab.session().sim().state().iter().all(|v| v.is_finite()), "the last good state is kept");
    assert!(h.query_by_label_contains("Stopped: the 'pulleys' simulation diverged").is_some(), "and shown");
}

#[test]
fn keyboard_shortcuts_play_step_reset_and_switch() {
    let mut h = harness(SystemKind::Pulleys);
    assert!(!h.state().lab.running());
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(h.state().lab.running(), "Space plays");
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(!h.state().lab.running(), "Space pauses");
    h.key_press(egui::Key::Period);
    h.run_steps(1);
    let t = h.state().lab.session().sim().t();
    assert!(t > 0.0, "'.' steps once");
    h.key_press(egui::Key::R);
    h.run_steps(1);
    assert_eq!(h.state().lab.session().sim().t(), 0.0, "R resets");
    h.key_press(egui::Key::Num4);
    h.run_steps(1);
    assert_eq!(h.state().lab.session().system(), SystemKind::Robot, "4 picks the robot");
    // Typing in the scenario editor is text, not commands.
    h.get_by_label("Scenario…").click();
    h.run_steps(2);
    h.get_by_role(egui::accesskit::Role::MultilineTextInput).focus();
    h.run_steps(1);
    h.key_press(egui::Key::Num1);
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert_eq!(h.state().lab.session().system(), SystemKind::Robot);
    assert!(!h.state().lab.running());
}

/// The robot on a phone-sized screen (390 x 844 points), paused.
fn phone_harness() -> Harness<'static, App> {
    let (lab, _) =
        Lab::new(StartOptions { system: SystemKind::Robot, paused: true, ..StartOptions::default() });
    let app = App::new(lab, UiState::new(Backend::None, false));
    Harness::builder()
        .with_size(egui::vec2(390.0, 844.0))
        .build_ui_state(|ui, app: &mut App| app.show(ui), app)
}

#[test]
fn on_a_phone_the_view_takes_the_width_and_the_panels_are_tabs() {
    let mut h = phone_harness();
    h.run_steps(2);
    let view = h.state().ui.view_rect().unwrap();
    // egui_kittest puts an 8-point margin around the app; the page has none.
    assert!(
        view.width() >= 390.0 - 16.0 - 0.5,
        "the view is {} points wide on a 390-point screen",
        view.width()
    );
    assert!(view.height() >= 0.6 * (844.0 - 16.0), "the view is {} points high of 844", view.height());
    // The controls are one tab; the plots another; the run settings a third.
    assert!(h.query_by_role_and_label(egui::accesskit::Role::Slider, "m1 [kg]").is_some());
    h.get_by_label("Plots").click();
    h.run_steps(2);
    assert!(h.query_by_role_and_label(egui::accesskit::Role::Slider, "m1 [kg]").is_none());
    h.get_by_label("Run").click();
    h.run_steps(2);
    assert!(h.query_by_role_and_label(egui::accesskit::Role::Slider, "speed").is_some());
    // The run buttons stay on top, whatever the tab.
    h.get_by_label("Play").click();
    h.run_steps(1);
    assert!(h.state().lab.running());
    // The sheet grows for a map or the plots (the view keeps a third), and back.
    h.get_by_label("larger sheet").click();
    h.run_steps(2);
    let view = h.state().ui.view_rect().unwrap();
    assert!(
        (0.3 * 828.0..0.45 * 828.0).contains(&view.height()),
        "the view is {} points high of 844 with the sheet enlarged",
        view.height()
    );
    h.get_by_label("smaller sheet").click();
    h.run_steps(2);
    assert!(h.state().ui.view_rect().unwrap().height() >= 0.6 * 828.0);
    // A wide window has no tabs.
    let wide = harness(SystemKind::Robot);
    assert!(wide.query_by_label("Plots").is_none());
}

/// On a phone a finger that swipes up or down over a slider scrolls the panel and leaves the
/// value alone; one that drags along the track moves it.
#[test]
fn on_a_phone_a_swipe_over_a_slider_scrolls_and_a_drag_along_it_slides() {
    use egui::{Event, PointerButton, Pos2, TouchDeviceId, TouchId, TouchPhase, vec2};
    let mut h = phone_harness();
    // (As the page says of a finger's press.)
    lagrange_lab::ui::widgets::set_press_by_finger(&h.ctx, true);
    h.run_steps(2);
    let label = "m1 [kg]";
    let rect = |h: &Harness<'static, App>| {
        let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
        rects.0.iter().find(|(l, _)| l == label).map(|(_, r)| *r).unwrap()
    };
    // A finger, as eframe's web integration reports one: the press and the touch's start, then
    // the pointer's and the touch's moves, then the release, the pointer gone and the touch's
    // end (the web page's frames are slow: two moves a frame).
    let gesture = |h: &mut Harness<'static, App>, from: Pos2, step: egui::Vec2| {
        let touch = |phase, pos| Event::Touch {
            device_id: TouchDeviceId(1),
            id: TouchId(1),
            phase,
            pos,
            force: None,
        };
        let button = |pos, pressed| Event::PointerButton {
            pos,
            button: PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::default(),
        };
        h.event(button(from, true));
        h.event(touch(TouchPhase::Start, from));
        h.run_steps(1);
        let mut at = from;
        for k in 0..10 {
            at += step;
            h.event(Event::PointerMoved(at));
            h.event(touch(TouchPhase::Move, at));
            if k % 2 == 1 {
                h.run_steps(1);
            }
        }
        h.event(button(at, false));
        h.event(Event::PointerGone);
        h.event(touch(TouchPhase::End, at));
        h.run_steps(3);
    };
    let m1 = |h: &Harness<'static, App>| h.state().lab.session().setup().params[0];
    let before = m1(&h);
    let track = rect(&h);
    gesture(&mut h, track.left_center() + vec2(12.0, 0.0), vec2(1.0, -15.0));
    assert_eq!(m1(&h), before, "a swipe up over the slider changed it");
    let moved = rect(&h);
    assert!(moved.center().y < track.center().y - 100.0, "the panel did not scroll: {track:?} -> {moved:?}");
    // Along the track: the value follows the finger.
    gesture(&mut h, moved.left_center() + vec2(12.0, 0.0), vec2(8.0, 0.5));
    assert_ne!(m1(&h), before, "a drag along the slider left it");
}

/// On a device with a touch screen and a mouse (a touch laptop), the mouse is not held back:
/// a short drag along a slider moves it at once, where a finger's would still wait.
#[test]
fn a_mouse_on_a_touch_screen_drags_a_slider_at_once() {
    use egui::{Event, PointerButton, Pos2, vec2};
    let short_drag = |finger: bool| {
        let mut h = phone_harness();
        h.run_steps(2);
        let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
        let track = rects.0.iter().find(|(l, _)| l == "m1 [kg]").map(|(_, r)| *r).unwrap();
        let from: Pos2 = track.left_center() + vec2(12.0, 0.0);
        let button = |pos, pressed| Event::PointerButton {
            pos,
            button: PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::default(),
        };
        let before = h.state().lab.session().setup().params[0];
        // What the page says at the press; then eframe's frame with the press alone.
        lagrange_lab::ui::widgets::set_press_by_finger(&h.ctx, finger);
        h.event(Event::PointerMoved(from));
        h.event(button(from, true));
        h.run_steps(1);
        // 4 points along the track, under the 6 a finger's press waits for.
        h.event(Event::PointerMoved(from + vec2(4.0, 0.0)));
        h.run_steps(1);
        let during = h.state().lab.session().setup().params[0];
        h.event(button(from + vec2(4.0, 0.0), false));
        h.run_steps(2);
        (before, during)
    };
    let (before, during) = short_drag(false);
    assert_ne!(during, before, "the mouse's drag was held back");
    let (before, during) = short_drag(true);
    assert_eq!(during, before, "a finger's 4 points moved the slider");
}

#[test]
fn the_linear_model_panel_shows_the_matrices_modes_and_controllability() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("Linear model").click();
    h.run_steps(2);
    assert!(h.query_by_label("controllable: the inputs reach every mode").is_some());
    assert!(h.query_by_label("grows").is_some(), "the upright robot's unstable mode");
    // Rows named by the states, in A and in B.
    assert_eq!(h.query_all_by_label("dtheta2_dot/dt").count(), 2);
    h.get_by_label("NumPy").click();
    h.run_steps(1);
    // The pendulum has no inputs: nothing to control.
    let mut p = harness(SystemKind::Pendulum);
    p.get_by_label("Linear model").click();
    p.run_steps(2);
    assert!(p.query_by_label("no inputs: nothing to control").is_some());
}

/// The text the last frame put on the clipboard.
fn copied(h: &Harness<'static, App>) -> Option<String> {
    h.output().platform_output.commands.iter().find_map(|c| match c {
        egui::OutputCommand::CopyText(text) => Some(text.clone()),
        _ => None,
    })
}

#[test]
fn the_copy_buttons_copy_the_matrices_in_each_format() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("Linear model").click();
    h.run_steps(2);
    let model = h.state().lab.session().linear_model().unwrap().clone();
    let inputs = SystemKind::Robot.spec().inputs;
    for (label, format) in [
        ("MATLAB", lagrange_lab::dynamics::MatrixFormat::Matlab),
        ("NumPy", lagrange_lab::dynamics::MatrixFormat::NumPy),
        ("LaTeX", lagrange_lab::dynamics::MatrixFormat::Latex),
    ] {
        h.get_by_label(label).click();
        h.step();
        let text = copied(&h).unwrap_or_else(|| panic!("{label} copied nothing"));
        assert_eq!(text, model.matrices_text(inputs, format), "{label}");
    }
}

#[test]
fn the_analysis_panel_shows_the_pole_map_the_locus_the_ghost_and_the_step() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    assert!(h.query_by_label("Pole map").is_some());
    assert!(h.query_by_label("run the linear model beside it").is_some());
    // Open loop: only the open-loop poles, and a word on where the rest comes from.
    assert!(h.query_by_label_contains("come with LQR").is_some());
    h.get_by_label("LQR").click();
    h.run_steps(2);
    let (open, closed) = h.state().lab.session().poles();
    assert_eq!(open.len(), 4);
    assert_eq!(closed, h.state().lab.session().lqr().unwrap().poles);
    // The step of theta1 under LQR: from 0 to 0 is no step; the step control makes one.
    assert!(h.query_by_label_contains("no step").is_some());
    h.get_by_label("step").click();
    h.run_steps(2);
    let setpoint = h.state().lab.session().setup().control.setpoint[0];
    assert_eq!(setpoint, 1.0, "stepped to the proposed target");
    assert!(h.query_by_label_contains("theta1 from 0 to 1 rad").is_some());
    // The root locus over four decades of Q theta2.
    h.state_mut().lab.apply(Action::SetLocus(Some(lagrange_lab::dynamics::design::Weight::Q(1)))).unwrap();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().locus().len(), lagrange_lab::lab::LOCUS_POINTS);
    assert!(h.query_by_label_contains("the circles").is_some());
    // The ghost: on, it runs beside the model and the difference is shown per state.
    h.get_by_label("run the linear model beside it").click();
    h.run_steps(2);
    assert!(h.state().lab.session().ghost().is_some());
    h.state_mut().lab.apply(Action::TogglePlay).unwrap();
    for _ in 0..20 {
        h.state_mut().lab.tick(0.05);
    }
    h.run_steps(2);
    assert!(h.query_by_label("largest difference so far").is_some());
    let ghost = h.state().lab.session().ghost().unwrap();
    assert!((ghost.sim().t() - h.state().lab.session().sim().t()).abs() < 1e-12, "in step");
    let watch = h.state().lab.session().step_watch().unwrap();
    assert!(watch.linear.is_some(), "the ghost's step is measured too");
    assert!(h.query_by_label("rise time (10–90 %)").is_some());
    // A refused target says why and changes nothing.
    let before = h.state().lab.session().setup().control.clone();
    let target = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "step theta1 to");
    target.focus();
    target.type_text("2 rad");
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert!(h.query_by_label_contains("Not applied: ").is_some(), "the junk is refused inline");
    assert_eq!(h.state().lab.session().setup().control, before);
    h.state_mut().lab.apply(Action::SetGhost(false)).unwrap();
    h.run_steps(1);
    assert!(h.state().lab.session().ghost().is_none());
    let watch = h.state().lab.session().step_watch().unwrap();
    assert!(watch.linear.is_none(), "no ghost, no frozen ghost metrics");
    assert_eq!(h.state().lab.session().setup().control, before);
}

#[test]
fn the_equations_panel_writes_each_system_with_symbols_and_the_current_numbers() {
    for system in SystemKind::ALL {
        let mut h = harness(system);
        h.get_by_label("Analysis").click();
        h.run_steps(2);
        h.get_by_label("Equations").click();
        h.run_steps(2);
        assert!(h.query_by_label("Equations of motion").is_some(), "{system:?}");
        assert!(h.query_by_label_contains("Lagrangian").is_some(), "{system:?}");
        assert!(h.query_by_label("What the model adds").is_some(), "{system:?}");
        // Every parameter the text names exists (a misspelt one would read NaN).
        assert!(h.query_by_label_contains("NaN").is_none(), "{system:?}: a NaN in the equations");
    }
    // The numbers follow the sliders: H1 = (m1 + m2) r² + I1.
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    h.get_by_label("Equations").click();
    h.run_steps(2);
    assert!(h.query_by_label_contains("H1 = 0.3405 kg m²").is_some());
    let mut params = h.state().lab.session().setup().params.clone();
    params[0] = 4.0; // m1
    h.state_mut().lab.apply(Action::SetParams(params)).unwrap();
    h.run_steps(2);
    let h1 = (4.0 + 3.5) * 0.061_f64.powi(2) + 0.32;
    assert!(h.query_by_label_contains(&format!("H1 = {:.4} kg m²", h1)).is_some(), "H1 = {h1}");
    // The linearization's rows, with the core's numbers.
    assert!(h.query_by_label_contains("dδtheta2/dt = 1 δtheta2_dot").is_some());
}

#[test]
fn the_map_fills_coarse_first_and_a_click_restarts_from_the_cell() {
    // A small map, so that the test is quick: 16 x 16 cells, 3 s.
    let mut h = robot_lqr_map(3.0);
    // The caption says what the line is: the plotted history, not the whole run.
    assert!(h.query_by_label_contains("Blue line: the run's last 10 s, to now").is_some());
    // Paused, the map still computes, a slice per frame.
    let mut seen_partial = false;
    let mut seen_coarse_before_done = false;
    for _ in 0..2000 {
        h.state_mut().lab.tick(0.016);
        let map = h.state().lab.session().map();
        let Some(job) = map.job() else { continue };
        let (run, all) = job.progress();
        seen_partial |= run > 0 && run < all;
        seen_coarse_before_done |= job.coarse_done() && !job.done();
        if job.done() {
            break;
        }
    }
    h.run_steps(2);
    let session = h.state().lab.session();
    let job = session.map().job().unwrap();
    assert!(job.done(), "the map completes");
    assert!(seen_partial && seen_coarse_before_done, "it fills progressively, coarse first");
    let map = job.map().unwrap();
    assert!(
        map.recovered_fraction() > 0.05 && map.recovered_fraction() < 0.95,
        "{}",
        map.recovered_fraction()
    );
    assert!(h.query_by_label_contains("recovered; click or tap a cell").is_some());
    // The centre cell's outcome against a plain run from its start.
    let (i, j) = (8, 8);
    let start = job.start(i, j);
    let mut setup = session.setup().clone();
    setup.init = start.iter().copied().map(Some).collect();
    let mut plain = setup.build().unwrap();
    let fell = plain.advance_to(3.0).is_err()
        || plain.events().iter().any(|e| e.kind == lagrange_lab::dynamics::EventKind::Fell);
    let end = plain.state();
    let recovered = !fell && end[1].abs() <= 0.01 && end[3].abs() <= 0.01;
    assert_eq!(job.shown(i, j).unwrap().0 == lagrange_lab::dynamics::roa::Outcome::Recovered, recovered);
    // A click on the map restarts the run from the cell under the pointer.
    let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
    let rect = rects.0.iter().find(|(name, _)| name == "phase portrait").unwrap().1;
    let at = rect.center();
    h.event(egui::Event::PointerMoved(at));
    h.run_steps(1);
    // Held over a cell, the pointer tells the cell's start and outcome.
    for _ in 0..3 {
        h.event(egui::Event::PointerMoved(at));
        h.run_steps(2);
    }
    let tip = h.get_by_label_contains("click to start the run there");
    let text = egui_kittest::kittest::NodeT::accesskit_node(&tip).label().unwrap_or_default();
    assert!(text.starts_with("from theta2 = ") && text.contains(", theta2_dot = "), "{text}");
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos: at,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_steps(1);
    }
    h.run_steps(2);
    let session = h.state().lab.session();
    let init = &session.setup().init;
    let job = session.map().job().unwrap();
    let hit = (0..16).flat_map(|i| (0..16).map(move |j| (i, j))).find(|&(i, j)| {
        let s = job.start(i, j);
        init.iter().zip(&s).all(|(a, b)| *a == Some(*b))
    });
    assert!(hit.is_some(), "the initial state is a cell's start: {init:?}");
    assert_eq!(session.sim().t(), 0.0, "the run restarted");
    // The tip told the start clicked and its outcome.
    let (i, j) = hit.unwrap();
    let fmt = |v: f64| lagrange_lab::dynamics::format::fmt_short(v, 4);
    let (x, y) = (job.start(i, j)[1], job.start(i, j)[3]);
    let outcome = lagrange_lab::ui::portrait::outcome_text(job.shown(i, j).unwrap().0);
    assert_eq!(
        text,
        format!(
            "from theta2 = {} rad, theta2_dot = {} rad/s: {outcome}\nclick to start the run there",
            fmt(x),
            fmt(y)
        )
    );
    // An edit of the design starts the map afresh.
    let generation = session.map().generation;
    let mut control = session.setup().control.clone();
    control.q[1] *= 2.0;
    h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.state_mut().lab.tick(0.016);
    assert_eq!(h.state().lab.session().map().generation, generation + 1);
}

#[test]
fn the_map_settings_refuse_junk_inline_and_keep_the_last_good_value() {
    let mut h = harness(SystemKind::Robot);
    open_map(&mut h);
    let before = h.state().lab.session().map().settings.clone();
    for junk in ["-1", "abc", "0", "1e-300"] {
        let text = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "± theta2 [rad] value");
        text.focus();
        // Replace what the box shows (typing alone appends).
        h.run_steps(1);
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
        h.run_steps(1);
        h.get_by_role_and_label(egui::accesskit::Role::TextInput, "± theta2 [rad] value").type_text(junk);
        h.run_steps(1);
        h.key_press(egui::Key::Enter);
        h.run_steps(2);
        assert!(h.query_by_label_contains("Not applied").is_some(), "'{junk}' is refused inline");
        assert_eq!(h.state().lab.session().map().settings, before, "'{junk}' changed the map");
    }
    // Too fine to draw, and said in short (not 300 zeros).
    assert!(h.query_by_label_contains("span ± theta2 [rad] must be at least 1e-9, got 1e-300").is_some());
    // A good value is taken, and the map starts afresh with it.
    let text = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "± theta2 [rad] value");
    text.focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_role_and_label(egui::accesskit::Role::TextInput, "± theta2 [rad] value").type_text("0.3");
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(3);
    assert_eq!(h.state().lab.session().map().settings.x_span, 0.3);
}

/// Each axis of the map has a tolerance of its own, in its state's unit: the drone's map asks
/// for the load height in metres and the rotor speed in rad/s, and each cell's outcome is that
/// of a plain run from its start, judged with the two tolerances.
#[test]
fn each_map_axis_has_its_own_tolerance_in_its_unit() {
    let mut h = harness(SystemKind::Drone);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    open_map(&mut h);
    assert!(h.query_by_role_and_label(egui::accesskit::Role::Slider, "tolerance x_m [m]").is_some());
    assert!(h.query_by_role_and_label(egui::accesskit::Role::Slider, "tolerance omega [rad/s]").is_some());
    assert!(h.query_by_label_contains("tolerance [m, rad/s]").is_none(), "one slider for both units");
    let mut settings = h.state().lab.session().map().settings.clone();
    (settings.cells, settings.horizon) = (8, 1.0);
    h.state_mut().lab.apply(Action::SetMapSettings(settings)).unwrap();
    h.run_steps(2);
    // Typed into the rotor speed's box: that tolerance alone changes.
    commit_text(&mut h, "tolerance omega [rad/s] value", Some("20"));
    let settings = h.state().lab.session().map().settings.clone();
    assert_eq!((settings.x_tol, settings.y_tol), (0.01, 20.0));
    let caption = "x_m within 0.01 m and omega within 20 rad/s of the equilibrium";
    assert!(h.query_by_label_contains(caption).is_some(), "the caption names both");
    // Junk is refused with the axis named, and the last good value stays.
    commit_text(&mut h, "tolerance x_m [m] value", Some("0"));
    assert!(h.query_by_label_contains("tolerance on x_m [m] must be a finite number > 0").is_some());
    assert_eq!(h.state().lab.session().map().settings, settings);
    // An edit applied elsewhere makes that refusal history (it stayed beside the good value).
    commit_text(&mut h, "tolerance omega [rad/s] value", Some("21"));
    assert_eq!(h.state().lab.session().map().settings.y_tol, 21.0);
    assert!(h.query_by_label_contains("tolerance on x_m").is_none(), "a refusal outlived the next edit");

    // Each cell against a plain run, at both tolerances of omega.
    let mut differ = 0;
    for y_tol in [20.0, 0.01] {
        let mut s = h.state().lab.session().map().settings.clone();
        s.y_tol = y_tol;
        h.state_mut().lab.apply(Action::SetMapSettings(s)).unwrap();
        for _ in 0..5000 {
            h.state_mut().lab.tick(0.016);
            if h.state().lab.session().map().job().is_some_and(|j| j.done()) {
                break;
            }
        }
        let session = h.state().lab.session();
        let job = session.map().job().unwrap();
        assert!(job.done());
        let x_eq = session.setup().linearize().unwrap().x_eq;
        let (x_m, omega) = (3, 0);
        for i in 0..8 {
            for j in 0..8 {
                let mut setup = session.setup().clone();
                setup.init = job.start(i, j).iter().copied().map(Some).collect();
                let mut plain = setup.build().unwrap();
                let ok = plain.advance_to(1.0).is_ok();
                let end = plain.state();
                let within = (end[x_m] - x_eq[x_m]).abs() <= 0.01;
                let recovered = ok && within && (end[omega] - x_eq[omega]).abs() <= y_tol;
                let shown = job.shown(i, j).unwrap().0 == lagrange_lab::dynamics::roa::Outcome::Recovered;
                assert_eq!(shown, recovered, "cell ({i}, {j}) at an omega tolerance of {y_tol}");
                differ += usize::from(ok && within && (end[omega] - x_eq[omega]).abs() > 0.01);
            }
        }
    }
    assert!(differ > 0, "no cell tells the two tolerances of omega apart: the test shows nothing");
}

/// A refusal stays until the box is edited again: then it goes, also where the edit commits the
/// value the box already shows (it used to stay beside the good value, and wrap the top bar).
#[test]
fn a_refusal_goes_when_its_box_is_edited_again() {
    let mut h = harness(SystemKind::Robot);
    let label = "speed value";
    let commit = |h: &mut Harness<'static, App>, text: Option<&str>| commit_text(h, label, text);
    commit(&mut h, Some("abc"));
    assert!(h.query_by_label_contains("Not applied").is_some(), "'abc' is refused inline");
    assert_eq!(h.state().lab.speed(), 1.0);
    // Enter on the value the box shows again.
    commit(&mut h, None);
    assert!(h.query_by_label_contains("Not applied").is_none(), "the refusal outlived the next edit");
    assert_eq!(h.state().lab.speed(), 1.0);
}

/// Opens the analysis panel's phase portrait with the map on (the other sections closed).
fn open_map(h: &mut Harness<'static, App>) {
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    // (A system without inputs has no step response.)
    for section in ["Pole map", "Linear ghost", "Step response"] {
        if let Some(node) = h.query_by_label(section) {
            node.click();
            h.run_steps(1);
        }
    }
    h.get_by_label("Phase portrait").click();
    h.run_steps(2);
    h.get_by_label("region of attraction behind it").click();
    h.run_steps(2);
    assert!(h.state().lab.session().map_on());
}

/// The robot under LQR with the map on: 16 x 16 cells over `horizon` [s].
fn robot_lqr_map(horizon: f64) -> Harness<'static, App> {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    open_map(&mut h);
    let mut settings = h.state().lab.session().map().settings.clone();
    settings.cells = 16;
    settings.horizon = horizon;
    h.state_mut().lab.apply(Action::SetMapSettings(settings)).unwrap();
    h
}

#[test]
fn the_map_stops_its_axes_where_the_model_stops_and_says_so() {
    // The robot: a span past the floor maps up to the floor angle, acos(-r / L), and says so.
    let mut h = harness(SystemKind::Robot);
    open_map(&mut h);
    let mut settings = h.state().lab.session().map().settings.clone();
    settings.x_span = 5.0;
    settings.cells = 16;
    settings.horizon = 0.5;
    h.state_mut().lab.apply(Action::SetMapSettings(settings)).unwrap();
    h.run_steps(3);
    let floor = (-0.061f64 / 0.4).acos();
    let session = h.state().lab.session();
    assert_eq!(session.map().error, None);
    let job = session.map().job().expect("a map");
    let xs = job.xs();
    assert!((xs[0] + floor).abs() < 1e-12 && (xs[15] - floor).abs() < 1e-12, "{xs:?}");
    assert!(h.query_by_label_contains("theta2 only from -1.724 to 1.724 rad").is_some());
    // Within the spans, no such line.
    let mut settings = h.state().lab.session().map().settings.clone();
    settings.x_span = 0.6;
    h.state_mut().lab.apply(Action::SetMapSettings(settings)).unwrap();
    h.run_steps(3);
    assert!(h.query_by_label_contains("only from").is_none());

    // The pendulum: theta is in [0, pi], so its map about the bottom starts at theta = 0.
    let mut h = harness(SystemKind::Pendulum);
    open_map(&mut h);
    h.run_steps(2);
    let session = h.state().lab.session();
    assert_eq!(session.map().error, None);
    let job = session.map().job().expect("a map");
    assert_eq!(job.xs()[0], 0.0);
    let setup = session.setup();
    for i in 0..job.xs().len() {
        for j in 0..job.ys().len() {
            setup.check_start(&job.start(i, j)).unwrap();
        }
    }
    assert!(h.query_by_label_contains("theta only from 0 to 1 rad").is_some());
}

#[test]
fn the_map_says_where_the_sensor_noise_alone_keeps_the_loop_outside_the_tolerance() {
    let mut h = robot_lqr_map(10.0);
    // A sampled loop whose sensor reads theta2 with noise of standard deviation `sigma` [rad].
    let with_noise = |h: &mut Harness<'static, App>, sigma: f64| {
        let mut control = h.state().lab.session().setup().control.clone();
        control.u_max = Some(5.0);
        control.sampling.sample_rate = Some(100.0);
        control.sampling.noise[1] = sigma;
        h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
        // Nothing is said until the map is complete (a restart does not run the extra start).
        h.run_steps(1);
        assert_eq!(h.state().lab.session().map().noise_floor, None);
        for _ in 0..5000 {
            h.state_mut().lab.tick(0.016);
            if h.state().lab.session().map().job().is_some_and(|j| j.done()) {
                break;
            }
        }
        h.run_steps(3);
        h.state().lab.session().setup().clone()
    };
    // Whether the loop started at the equilibrium ends outside the map's tolerance (0.01) in
    // theta2 or theta2_dot after the horizon (10 s): one plain run.
    let off_at_rest = |setup: &lagrange_lab::dynamics::Setup| {
        let mut at_rest = setup.clone();
        at_rest.init = vec![Some(0.0); 4];
        let mut sim = at_rest.build().unwrap();
        sim.advance_to(10.0).unwrap();
        let end = sim.state();
        end[1].abs() > 0.01 || end[3].abs() > 0.01
    };
    let noisy = with_noise(&mut h, 0.05);
    assert!(off_at_rest(&noisy), "the noise keeps the robot off its equilibrium");
    let floor = h.state().lab.session().map().noise_floor.clone();
    assert!(floor.as_deref().is_some_and(|f| f.contains("the sensor noise")), "{floor:?}");
    assert!(h.query_by_label_contains("may be the noise, not the controller").is_some());
    // A quieter sensor: the loop settles within the tolerance, and nothing is said.
    let quiet = with_noise(&mut h, 1e-4);
    assert!(!off_at_rest(&quiet));
    assert_eq!(h.state().lab.session().map().noise_floor, None);
    assert!(h.query_by_label_contains("may be the noise").is_none());
}

/// What a node says: a label's text is its value.
fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let node = egui_kittest::kittest::NodeT::accesskit_node(node);
    node.label().or_else(|| node.value()).unwrap_or_default()
}

fn sampling(h: &Harness<'static, App>) -> lagrange_lab::dynamics::LoopConfig {
    h.state().lab.session().setup().control.sampling.clone()
}

#[test]
fn the_sampling_panel_samples_designs_discretely_observes_and_refuses_what_it_cannot_see() {
    let mut h = tall_harness(SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    h.get_by_label("Sampling, sensors, observer").click();
    h.run_steps(2);
    h.get_by_label("sampled controller (zero-order hold)").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.sampling.sample_rate, Some(100.0));
    slider(&h, "sample rate [Hz]").set_value_accesskit(20.0);
    h.run_steps(2);
    assert_eq!(sampling(&h).sample_rate, Some(20.0));
    let continuous_k = h.state().lab.session().lqr().unwrap().k.clone();
    h.get_by_label("discrete (DARE)").click();
    h.run_steps(2);
    assert_eq!(
        sampling(&h).gain_design,
        lagrange_lab::dynamics::GainDesign::Discrete,
        "{:?}",
        h.state().lab.session().error()
    );
    assert_ne!(h.state().lab.session().lqr().unwrap().k, continuous_k, "the discrete gain is in use");

    // Measuring only the angles needs an observer: refused under the box, naming the choice on
    // the screen (not the command line's flag), the last good loop kept, nothing moved.
    let checkbox = |h: &Harness<'static, App>, name: &str| h.get_by_label(name).rect();
    let (clicked, below) = (checkbox(&h, "theta1_dot"), checkbox(&h, "theta2_dot"));
    h.get_by_label("theta1_dot").click();
    h.run_steps(2);
    let note = h.get_by_label_contains("needs an observer");
    let text = text_of(&note);
    assert!(text.starts_with("Not applied: measuring only theta1, theta2, theta2_dot"), "{text}");
    assert!(text.contains("\"a Kalman estimate\"") && !text.contains("--observer"), "{text}");
    let (note, row) = (note.rect(), checkbox(&h, "theta1_dot"));
    assert!(
        note.top() >= row.bottom() - 1.0 && note.top() < row.bottom() + 20.0,
        "{note:?} not under {row:?}"
    );
    assert!(h.state().lab.session().error().is_none(), "said at the top of the panel too");
    assert!(sampling(&h).measure[2], "the last good measurement stays");
    assert_eq!(checkbox(&h, "theta1_dot"), clicked, "the box moved under the pointer");
    assert!(checkbox(&h, "theta2_dot").top() > below.top(), "the row below made room for it");
    // What was meant, in one click: the untick, with the estimate it needs.
    h.get_by_label("unmeasure theta1_dot with a Kalman estimate").click();
    h.run_steps(2);
    assert_eq!(sampling(&h).measure, vec![true, true, false, true]);
    assert_eq!(sampling(&h).observer, lagrange_lab::dynamics::ObserverKind::Kalman);
    assert!(h.query_by_label_contains("needs an observer").is_none(), "the refusal outlived the choice");
    // Back to the measurement alone, with a state unmeasured: refused under the choice.
    h.get_by_label("the measurement").click();
    h.run_steps(2);
    assert_eq!(sampling(&h).observer, lagrange_lab::dynamics::ObserverKind::Kalman, "the choice stays");
    let note = h.get_by_label_contains("tick the others under Sensors first");
    assert!(text_of(&note).starts_with("Not applied: the controller sees the measurement alone"));
    assert!(note.rect().top() >= checkbox(&h, "the measurement").bottom() - 1.0, "not under the choice");
    assert!(h.state().lab.session().error().is_none(), "said at the top of the panel too");
    h.get_by_label("theta2_dot").click();
    h.run_steps(2);
    assert_eq!(sampling(&h).measure, vec![true, true, false, false]);
    assert!(h.query_by_label_contains("tick the others").is_none(), "the refusal outlived the next edit");
    assert!(h.state().lab.session().error().is_none(), "{:?}", h.state().lab.session().error());
    assert!(h.query_by_label_contains("estimator poles (z)").is_some());
    assert!(h.state().lab.session().sim().estimate().is_some(), "the observer runs");
    // The continuous filter: its poles in the s-plane; a weight set for one state only.
    h.get_by_label("a continuous Kalman estimate").click();
    h.run_steps(2);
    assert_eq!(sampling(&h).observer, lagrange_lab::dynamics::ObserverKind::KalmanContinuous);
    assert!(h.query_by_label_contains("estimator poles (s)").is_some());
    h.get_by_label("w and v per state").click();
    h.run_steps(2);
    slider(&h, "v theta2").set_value_accesskit(1e-3);
    h.run_steps(2);
    slider(&h, "w theta1_dot").set_value_accesskit(1e-2);
    h.run_steps(2);
    assert_eq!(sampling(&h).v[..2], [1e-6, 1e-3]);
    assert_eq!(sampling(&h).w, vec![1e-6, 1e-6, 1e-2, 1e-6]);
    assert!(h.state().lab.session().error().is_none(), "{:?}", h.state().lab.session().error());
    assert!(h.query_by_label("v theta1_dot").is_none(), "no weight for what is not measured");
    h.get_by_label("a Kalman estimate").click();
    h.run_steps(2);
    assert_eq!(sampling(&h).observer, lagrange_lab::dynamics::ObserverKind::Kalman);
    // Measuring only the body's angle cannot see where the wheel is: refused under the box,
    // naming the mode.
    h.get_by_label("theta1").click();
    h.run_steps(2);
    let note = h.get_by_label_contains("not observable");
    let error = text_of(&note);
    assert!(error.starts_with("Not applied: ") && error.contains("'theta1'"), "{error}");
    assert!(note.rect().top() >= checkbox(&h, "theta1").bottom() - 1.0, "not under its box");
    assert!(h.state().lab.session().error().is_none(), "said at the top of the panel too");
    assert_eq!(sampling(&h).measure, vec![true, true, false, false], "the last good measurement stays");

    // A design on a frozen copy keeps its gain while the plant's mass changes.
    h.get_by_label("a frozen copy").click();
    h.run_steps(2);
    assert!(sampling(&h).design_params.is_some());
    let k_frozen = h.state().lab.session().lqr().unwrap().k.clone();
    slider(&h, "m2 [kg]").set_value_accesskit(6.0);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().lqr().unwrap().k, k_frozen);
    assert!(h.query_by_label_contains("plant differs from the design: m2 3.5 (plant 6)").is_some());
}

#[test]
fn the_disturbance_panel_pushes_a_coordinate_with_a_signal_and_refuses_junk() {
    let mut h = tall_harness(SystemKind::Pendulum);
    h.get_by_label("Disturbance").click();
    h.run_steps(2);
    h.get_by_label("acts on").click();
    h.run_steps(2);
    h.get_by_label_contains("horizontal force on the bob along x").click();
    h.run_steps(2);
    let d = h.state().lab.session().setup().control.disturbance.unwrap();
    assert_eq!(lagrange_lab::dynamics::SystemKind::Pendulum.forced()[d.coordinate].name, "x");
    slider(&h, "offset [N]").set_value_accesskit(3.0);
    h.run_steps(2);
    assert_eq!(h.state().lab.session().setup().control.disturbance.unwrap().signal.offset, 3.0);
    // Junk typed into the box is refused inline and the last good value kept.
    let text = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "offset [N] value");
    text.focus();
    h.run_steps(1);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.run_steps(1);
    h.get_by_role_and_label(egui::accesskit::Role::TextInput, "offset [N] value").type_text("1e9");
    h.run_steps(1);
    h.key_press(egui::Key::Enter);
    h.run_steps(2);
    assert!(h.query_by_label_contains("within ±1e6").is_some(), "the refusal is shown");
    assert_eq!(h.state().lab.session().setup().control.disturbance.unwrap().signal.offset, 3.0);
    // The force acts: the bob, released at rest at the bottom, moves along x.
    h.get_by_label("Play").click();
    h.run_steps(1);
    h.state_mut().lab.tick(0.3);
    assert!(h.state().lab.session().sim().disturbance_now() == Some(3.0));
    // A kick joins the run's kicks (listed, replayed on restart) until they are forgotten.
    // (A frame first: the tick above moved what the panel shows.)
    h.run_steps(2);
    h.get_by_label("kick").click();
    h.run_steps(2);
    let kicks = h.state().lab.session().setup().control.kicks.clone();
    assert_eq!(kicks.len(), 1, "{kicks:?} {:?}", h.state().lab.session().error());
    assert_eq!(kicks[0].impulse, 0.1, "the default impulse for a force");
    assert!(h.query_by_label_contains("kicks (replayed on restart and in links): 0.1 N s on").is_some());
    h.get_by_label("forget the kicks").click();
    h.run_steps(2);
    assert!(h.state().lab.session().setup().control.kicks.is_empty());
    assert!(h.query_by_label_contains("kicks (replayed").is_none());
}

/// A link (a scenario) with a map opens the app on it: the analysis panel, the phase portrait
/// and the map with the link's settings, computing; the app's own link then carries them back.
#[test]
fn a_link_with_a_map_opens_on_the_map_and_carries_it() {
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\nu_max = 5\n\
                [map]\nx_span = 0.5\ncells = 16\nhorizon = 3\ntol = 0.05\non = true\n";
    let h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    let session = h.state().lab.session();
    assert!(session.map_on());
    let settings = &session.map().settings;
    // (`tol` sets both tolerances, as links wrote it before each axis had its own.)
    let got = (settings.x_span, settings.cells, settings.horizon, settings.x_tol, settings.y_tol);
    assert_eq!(got, (0.5, 16, 3.0, 0.05, 0.05));
    assert!(h.query_by_label("Phase portrait").is_some(), "the analysis panel is open");
    assert!(session.map().job().is_some(), "the map computes: {:?}", session.map().error);
    assert!(
        h.query_all_by_label_contains("of 256 starts").next().is_some()
            || h.query_all_by_label_contains("256 starts").next().is_some()
    );
    // The app's link holds the map again, and reads back to the same.
    let back = lagrange_lab::scenario::Scenario::from_toml(&session.scenario().to_toml()).unwrap();
    assert_eq!(back.map.as_ref().map(|m| (&m.settings, m.on)), Some((settings, true)));
    // A setup without a map writes none.
    let plain = harness(SystemKind::Robot);
    assert!(plain.state().lab.session().scenario().map.is_none());
    // On a phone: the analysis tab, its sheet enlarged for the map.
    let phone = harness_for_link(text, egui::vec2(390.0, 844.0));
    assert!(phone.query_by_label("smaller sheet").is_some(), "the sheet is enlarged");
    assert!(phone.query_by_label("Phase portrait").is_some(), "on the analysis tab");
}

/// The whole-number boxes (encoder counts, the delay in samples, the noise seed) refuse what
/// is not one of theirs inline, naming the range, and keep the last good value; they used to
/// clamp it without a word (1e9 counts became 1000000, -1 became 0).
#[test]
fn whole_number_boxes_refuse_junk_inline_instead_of_clamping() {
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\n[control.sampling]\nsample_rate = 100\n\
                measure = [\"theta1\", \"theta2\", \"theta1_dot\", \"theta2_dot\"]\ncounts = { theta1 = 2048 }\n\
                noise = { theta2 = 0.001 }\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 1600.0));
    let commit = |h: &mut Harness<'static, App>, label: &str, text: &str| commit_text(h, label, Some(text));
    let sampling = |h: &Harness<'static, App>| h.state().lab.session().setup().control.sampling.clone();
    let before = sampling(&h);
    for (label, junk, range) in [
        ("counts theta1 value", "2e9", "from 0 to 1000000000"),
        ("counts theta1 value", "-1", "from 0 to 1000000000, got -1"),
        ("counts theta1 value", "2.5", "whole number from 0 to 1000000000, got 2.5"),
        ("delay value", "1001", "whole number from 0 to 1000,"),
        ("noise seed value", "abc", "noise seed: expected a number, got 'abc'"),
        ("noise seed value", "1e300", "whole number from 0 to 9007199254740991"),
    ] {
        commit(&mut h, label, junk);
        let refusal = h.query_all_by_label_contains(range).next().map(|n| n.rect());
        let refusal = refusal.unwrap_or_else(|| panic!("'{junk}' in {label} is refused inline: {range}"));
        // Under the box's row, from the panel's left (beside the box it ran off the panel, cut).
        let field = h.get_by_role_and_label(egui::accesskit::Role::TextInput, label).rect();
        assert!(
            refusal.min.y >= field.max.y && refusal.min.x < field.min.x,
            "{label}: {refusal:?} {field:?}"
        );
        assert_eq!(sampling(&h), before, "{label} '{junk}' changed the loop");
    }
    // A good value is taken in full.
    commit(&mut h, "counts theta1 value", "1e9");
    assert_eq!(sampling(&h).counts[0], 1_000_000_000);
    commit(&mut h, "noise seed value", "9007199254740991");
    assert_eq!(sampling(&h).seed, (1 << 53) - 1);
    commit(&mut h, "delay value", "2");
    assert_eq!(sampling(&h).delay, 2);
}

/// A link with a `[view]` opens on what it names: the analysis panel, the linear ghost, the
/// root locus of a weight and the speed; the app's own link (what the address and "Copy link"
/// hold) carries them back, and a panel closed again is left out.
#[test]
fn a_link_with_a_view_opens_on_the_ghost_the_locus_and_the_speed_and_carries_them() {
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\n\
                [view]\nanalysis = true\nghost = true\nlocus = \"q2\"\nspeed = 0.5\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    let session = h.state().lab.session();
    assert!(session.ghost_on());
    assert_eq!(session.locus_weight(), Some(lagrange_lab::dynamics::design::Weight::Q(1)));
    assert!(!session.locus().is_empty(), "the locus is traced");
    assert_eq!(h.state().lab.speed(), 0.5);
    assert!(h.query_by_label("Pole map").is_some(), "the analysis panel is open");
    let back = h.state().ui.scenario(&h.state().lab);
    let view = &back.view;
    assert!(view.analysis && view.ghost && view.speed == 0.5, "{view:?}");
    assert_eq!(view.locus, Some(lagrange_lab::dynamics::design::Weight::Q(1)));
    let again = lagrange_lab::scenario::Scenario::from_toml(&back.to_toml()).unwrap();
    assert_eq!(again.view, back.view);
    // The panel closed: the link no longer opens it.
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    assert!(h.query_by_label("Pole map").is_none());
    assert!(!h.state().ui.scenario(&h.state().lab).view.analysis);
    // A plain setup writes no view.
    let plain = harness(SystemKind::Robot);
    assert!(!plain.state().ui.scenario(&plain.state().lab).to_toml().contains("[view]"));
}

/// Unsaturated, the robot's default map recovers from its far corners only with more torque
/// than the motor's declared ±50 N m: the panel says how many starts, and the map marks them;
/// saturated at the range, neither.
#[test]
fn the_map_says_where_the_controller_asked_beyond_its_input_range() {
    let mut h = robot_lqr_map(10.0);
    let complete = |h: &mut Harness<'static, App>| {
        for _ in 0..5000 {
            h.state_mut().lab.tick(0.016);
            if h.state().lab.session().map().job().is_some_and(|j| j.done()) {
                break;
            }
        }
        h.run_steps(2);
    };
    complete(&mut h);
    let job = h.state().lab.session().map().job().expect("a map").clone();
    let marked =
        (0..16).flat_map(|i| (0..16).map(move |j| (i, j))).filter(|&(i, j)| job.beyond(i, j)).count();
    // The corners where theta2 and its rate have the same sign, both large.
    assert!((2..40).contains(&marked), "{marked} of 256 starts marked");
    assert!(job.beyond(15, 15) && job.beyond(0, 0) && !job.beyond(0, 15) && !job.beyond(8, 8));
    let line = format!("in {marked} of the 256 starts");
    assert!(h.query_by_label_contains(&line).is_some(), "no line '{line}'");
    assert!(h.query_by_label_contains("saturate |u| <= 50").is_some());
    assert!(h.query_by_label_contains("the input beyond its declared range").is_some(), "no legend entry");
    // The four entries of the legend stay inside the panel, each on one line: a legend wider
    // than the panel once widened the 3D view over the analysis panel.
    let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
    let at = |label: &str| rects.0.iter().find(|(l, _)| l == label).map(|(_, r)| *r).unwrap();
    let (view, portrait) = (at("3D view"), at("phase portrait"));
    assert!(view.right() <= portrait.left(), "the view {view:?} reaches over the map {portrait:?}");
    for entry in [
        "recovered",
        "fell or left the range",
        "not settled by the horizon",
        "the input beyond its declared range",
    ] {
        let r = h.get_by_label(entry).rect();
        assert!(r.right() <= 1280.0 && r.left() >= portrait.left() - 40.0, "'{entry}' at {r:?}");
        assert!(r.height() < 20.0, "'{entry}' broke across lines: {r:?}");
    }

    let mut control = h.state().lab.session().setup().control.clone();
    control.u_max = Some(50.0);
    h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
    complete(&mut h);
    assert!(h.query_by_label_contains("controller asked for more").is_none());
    assert!(h.query_by_label_contains("the input beyond its declared range").is_none());
}

/// Under LQR the copy buttons under the gain copy the design the loop uses: the K shown, with
/// the matrices it was designed from; a discrete gain comes with its sampled model.
#[test]
fn the_gain_copies_as_source_with_its_design() {
    use lagrange_lab::dynamics::MatrixFormat;
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    for (label, format) in [("MATLAB", MatrixFormat::Matlab), ("NumPy", MatrixFormat::NumPy)] {
        h.get_by_label(label).click();
        h.step();
        let copied = copied(&h).unwrap_or_else(|| panic!("{label} copied nothing"));
        let setup = h.state().lab.session().setup().clone();
        assert_eq!(copied, setup.loop_gain_source(format).unwrap(), "{label}");
        // The K in it is the K on the panel, every digit.
        let k = &h.state().lab.session().lqr().unwrap().k[0];
        let line = copied.lines().find(|l| l.starts_with("K = ")).unwrap();
        let numbers: Vec<f64> = line[4..]
            .split(|c: char| ", []();".contains(c) || c.is_alphabetic() && c != 'e')
            .filter(|t| !t.is_empty() && *t != ".")
            .map(|t| t.parse().unwrap())
            .collect();
        assert_eq!(&numbers, k, "{label}: {line}");
    }
    // A discrete gain at 50 Hz: Ad and Bd at Ts = 0.02 s.
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\n[control.sampling]\nsample_rate = 50\ngain_design = \"discrete\"\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    h.get_by_label("MATLAB").click();
    h.step();
    let copied = copied(&h).unwrap();
    assert!(
        copied.contains("Ad = [") && copied.contains("Ts = 0.02 s") && copied.contains("dlqr(Ad, Bd, Q, R)"),
        "{copied}"
    );
}

/// A refused `u_max` says why on a line of its own under the slider, inside the left panel (it
/// used to sit beside the checkbox's row, cut off after "no").
#[test]
fn a_refused_u_max_says_why_within_the_panel() {
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\nu_max = 5\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    commit_text(&mut h, "u_max value", Some("0"));
    assert_eq!(h.state().lab.session().setup().control.u_max, Some(5.0), "the last good value stays");
    let note = h.get_by_label_contains("Not applied");
    let slider = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "u_max value").rect();
    let (note, width) = (note.rect(), 8.0);
    assert!(note.top() >= slider.bottom() - 1.0, "the note is under the slider: {note:?} against {slider:?}");
    assert!(note.left() <= slider.left() + width, "the note starts at the panel's margin: {note:?}");
    assert!(note.right() <= 360.0, "the note stays in the left panel: {note:?}");
}

/// A map of a loop whose step is beyond RK4's stability says that its outcomes are the
/// integrator's, with the step that works.
#[test]
fn a_map_on_a_step_beyond_rk4s_stability_says_so() {
    let text = "system = \"robot\"\n[control]\nmode = \"lqr\"\nr = [3e-6]\n\
                [map]\ncells = 4\nhorizon = 0.5\non = true\n[view]\nanalysis = true\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 1600.0));
    h.run_steps(4);
    assert!(h.state().lab.session().blocked());
    assert!(
        h.query_by_label_contains("the map's runs take the run's step, which is beyond RK4's stability")
            .is_some()
    );
    assert!(h.query_by_label_contains("Not running: 'robot' is too stiff for this step").is_some());
}

/// Once the robot lies on the floor under LQR, the loop's verdict is said to be the upright
/// loop's, and that the controller drives on.
#[test]
fn a_fallen_robot_under_lqr_says_its_verdict_is_the_upright_loops() {
    let text = "system = \"robot\"\n[initial]\ntheta2 = 0.45\ntheta2_dot = 2\n[control]\nmode = \"lqr\"\nu_max = 5\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    assert!(h.query_by_label_contains("the body is down").is_none());
    h.state_mut().lab.apply(Action::TogglePlay).unwrap();
    for _ in 0..40 {
        h.state_mut().lab.tick(0.05);
        if h.state().lab.session().sim().is_down() {
            break;
        }
    }
    assert!(h.state().lab.session().sim().is_down(), "it fell");
    h.run_steps(2);
    assert!(h.query_by_label_contains("closed loop: asymptotically stable").is_some());
    assert!(h.query_by_label_contains("the body is down: the verdict above is the upright loop's").is_some());
}

/// The step metrics of a run whose body fell say so, and what the response never reached
/// reads "not reached" (it read "not yet" beside a robot on the floor, as if it might).
#[test]
fn step_metrics_of_a_robot_that_fell_say_so() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    let mut control = h.state().lab.session().setup().control.clone();
    control.mode = lagrange_lab::dynamics::ControlMode::Lqr;
    control.u_max = Some(5.0);
    h.state_mut().lab.apply(Action::SetControl(Box::new(control.clone()))).unwrap();
    // A tilt far beyond what 5 N m recovers, then a step of the wheel angle.
    let spec = h.state().lab.session().setup().spec();
    let init = spec.states.iter().map(|q| (q.name == "theta2").then_some(1.2)).collect();
    h.state_mut().lab.apply(Action::SetInit(init)).unwrap();
    control.setpoint[0] = 1.0;
    h.state_mut().lab.apply(Action::SetControl(Box::new(control))).unwrap();
    h.run_steps(2);
    assert!(h.state().lab.session().step_caveats().is_empty(), "upright yet: no caveat");
    h.state_mut().lab.apply(Action::TogglePlay).unwrap();
    for _ in 0..40 {
        h.state_mut().lab.tick(0.05);
    }
    h.run_steps(2);
    let session = h.state().lab.session();
    assert!(session.sim().is_down(), "the robot fell");
    let fell = session.step_watch().unwrap().fell_at.expect("the fall is recorded");
    assert!(fell > 0.0 && fell < session.sim().t(), "fell at {fell}");
    assert!(h.query_by_label_contains("the body fell at t = ").is_some());
    assert!(h.query_by_label("not reached").is_some(), "the settling time is not 'not yet'");
    assert!(h.query_by_label("not yet").is_none());
    // A reset is a new step of nothing: the caveat goes with it.
    h.state_mut().lab.apply(Action::Reset).unwrap();
    let session = h.state().lab.session();
    assert!(
        session.step_caveats().iter().all(|c| !c.contains("fell")),
        "t = {}: {:?}",
        session.sim().t(),
        session.step_caveats()
    );
}

/// "-0" typed into a box is zero: the state holds +0 and the box shows "0" (it showed "-0").
#[test]
fn minus_zero_typed_into_a_box_is_zero() {
    let mut h = harness(SystemKind::Pendulum);
    h.get_by_label("Initial state").click();
    h.run_steps(2);
    let spec = h.state().lab.session().setup().spec();
    let i = spec.states.iter().position(|q| q.name == "theta").unwrap();
    let label = format!("{} value", lagrange_lab::ui::widgets::label(&spec.states[i]));
    commit_text(&mut h, &label, Some("-0"));
    let v = h.state().lab.session().setup().init[i];
    assert_eq!(v.map(f64::to_bits), Some(0.0f64.to_bits()), "theta = {v:?}");
    assert!(h.query_by_label_contains("Not applied").is_none());
    let node = h.get_by_role_and_label(egui::accesskit::Role::TextInput, &label);
    assert_eq!(node.value().as_deref(), Some("0"));
}

/// The top bar's frame-rate toggle shows the rate (a bare "fps" read as a number missing),
/// and pressed it adds the frame and CPU times.
#[test]
fn the_fps_toggle_shows_the_frame_rate() {
    let mut h = harness(SystemKind::Pendulum);
    assert!(h.query_by_label("– fps").is_some(), "paused from the start: nothing measured");
    h.state_mut().lab.apply(Action::TogglePlay).unwrap();
    h.run_steps(5);
    let label = h
        .query_all_by_role(egui::accesskit::Role::Button)
        .filter_map(|n| egui_kittest::kittest::NodeT::accesskit_node(&n).label())
        .find(|l| l.ends_with(" fps"))
        .expect("a frame-rate toggle");
    let rate: f64 = label.trim_end_matches(" fps").parse().unwrap_or_else(|_| panic!("'{label}'"));
    assert!(rate > 0.0, "{label}");
    h.get_by_label(&label).click();
    h.run_steps(2);
    // Whole, on a row of its own (at the end of the bar's row it was cut at 1280 points).
    let detail = h.get_by_label_contains("ms/frame").rect();
    let toggle = h.get_by_label(&label).rect();
    assert!(detail.min.y >= toggle.max.y && detail.height() < 2.0 * toggle.height(), "{detail:?} {toggle:?}");
}

/// A typed weight that leaves LQR without a design is refused under its own box, with the
/// design's reason; the weights and the gain stay (the reason showed at the top of the panel,
/// far from the box).
#[test]
fn a_weight_without_a_design_is_refused_by_its_box() {
    let mut h = harness(SystemKind::Robot);
    h.get_by_label("LQR").click();
    h.run_steps(2);
    let before = h.state().lab.session().setup().control.clone();
    let gain = h.state().lab.session().lqr().unwrap().k.clone();
    commit_text(&mut h, "Q theta1 value", Some("0"));
    let session = h.state().lab.session();
    assert_eq!(session.error(), None, "not at the top of the panel");
    assert_eq!(session.setup().control, before);
    assert_eq!(session.lqr().unwrap().k, gain);
    let refusal = h.get_by_label_contains("unweighted");
    let (box_rect, refusal_rect) =
        (h.get_by_role_and_label(egui::accesskit::Role::TextInput, "Q theta1 value").rect(), refusal.rect());
    assert!(
        refusal_rect.min.y > box_rect.max.y && refusal_rect.min.y - box_rect.max.y < 40.0,
        "the reason {refusal_rect:?} is right under the box {box_rect:?}"
    );
    // A weight that designs is taken.
    commit_text(&mut h, "Q theta1 value", Some("2"));
    assert_eq!(h.state().lab.session().setup().control.q[0], 2.0);
    assert!(h.query_by_label_contains("unweighted").is_none());
}

/// The top bar holds one row at 1280 points (a row more moves every panel below it, and the
/// analysis panel's last section went under the plots), with the time and the frame rate in
/// slots of their widest text.
#[test]
fn the_top_bar_holds_one_row_at_1280_points() {
    for system in SystemKind::ALL {
        let mut h = harness(system);
        let row = |h: &Harness<'static, App>| {
            let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
            let y = |label: &str| rects.0.iter().find(|(l, _)| l == label).map(|(_, r)| r.center().y);
            (y("Analysis"), y("fps"))
        };
        let (analysis, fps) = row(&h);
        assert!(analysis.is_some() && analysis == fps, "{system:?}: {analysis:?} {fps:?}");
        h.state_mut().lab.apply(Action::TogglePlay).unwrap();
        h.run_steps(5);
        let (analysis, fps) = row(&h);
        assert!(analysis.is_some() && analysis == fps, "{system:?} running: {analysis:?} {fps:?}");
    }
}

/// A refused speed says why under the slider, over what lies below, and moves nothing: in the
/// bar's row the reason wrapped the bar onto a second line, and the panels under it moved down.
#[test]
fn a_refused_speed_floats_its_reason_and_moves_nothing() {
    let mut h = harness(SystemKind::Robot);
    let at = |h: &Harness<'static, App>, label: &str| {
        let rects = lagrange_lab::ui::widgets::rects(&h.ctx);
        rects.0.iter().find(|(l, _)| l == label).map(|(_, r)| *r).unwrap_or_else(|| panic!("no {label}"))
    };
    let (lqr, fps) = (at(&h, "LQR"), at(&h, "fps"));
    commit_text(&mut h, "speed value", Some("9"));
    assert_eq!(h.state().lab.speed(), 1.0, "the last good speed stays");
    let note = h.get_by_label_contains("Not applied: speed must be in [0.1, 4]").rect();
    // Under the bar, where the left panel is: drawn over it.
    assert!(note.top() >= fps.bottom(), "{note:?} is in the bar (fps at {fps:?})");
    assert_eq!(at(&h, "fps"), fps, "the bar changed");
    assert_eq!(at(&h, "LQR"), lqr, "the panel under the bar moved");
    // It floats a few seconds, then uncovers what it lay over (on a phone, the bar's buttons).
    h.run_steps(30);
    assert!(h.query_by_label_contains("Not applied: speed").is_none(), "it stayed over the panel");
}

/// A start a hair off zero (a run that settled leaves 5e-17 rad) is no step to measure (it
/// measured the round-off's "rise time"); a real step from there reads "from 0", at the step's
/// own scale, not "from 5.351e-17".
#[test]
fn a_step_from_a_hair_off_zero_reads_from_zero() {
    let text = "system = \"robot\"\n[initial]\ntheta1 = 5.351e-17\n[control]\nmode = \"lqr\"\n";
    let mut h = harness_for_link(text, egui::vec2(1280.0, 800.0));
    h.get_by_label("Analysis").click();
    h.run_steps(2);
    assert!(h.state().lab.session().step_watch().is_none());
    assert!(h.query_by_label_contains("no step").is_some());
    h.get_by_label("step").click();
    h.run_steps(2);
    assert_eq!(h.state().lab.session().step_watch().map(|w| w.nonlinear.initial), Some(5.351e-17));
    assert!(h.query_by_label_contains("theta1 from 0 to 1 rad").is_some());
    assert!(h.query_by_label_contains("e-17").is_none());
}
