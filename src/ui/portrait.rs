//! The phase portrait: any two state coordinates with the current trajectory, the
//! equilibrium and the run's start, and behind it (optionally) the region-of-attraction map,
//! each cell coloured by what became of a run started there. A click on a cell restarts the
//! run from it. The same picture is what `roa --format png` writes.

use egui::{Color32, ColorImage, RichText, TextureHandle, TextureOptions, Ui};
use egui_plot::{Line, MarkerShape, Plot, PlotImage, PlotPoint, PlotPoints, PlotUi, Points};

use crate::dynamics::format::{fmt_duration, fmt_short};
use crate::dynamics::roa::{DEFAULT_TOL, Outcome};
use crate::dynamics::{Quantity, SystemSpec};
use crate::lab::{Action, MapSettings, Session};

pub const RECOVERED_COLOR: Color32 = Color32::from_rgb(70, 170, 90);
pub const FELL_COLOR: Color32 = Color32::from_rgb(215, 75, 60);
pub const NOT_SETTLED_COLOR: Color32 = Color32::from_rgb(235, 175, 50);
const TRAJECTORY_COLOR: Color32 = Color32::from_rgb(40, 90, 200);
/// The cross on a cell whose input went beyond its declared range.
const BEYOND_COLOR: Color32 = Color32::from_gray(25);

/// The colour of a cell: full where it was run, paler where a coarser cell stands in for it.
pub fn cell_color(outcome: Outcome, exact: bool) -> Color32 {
    let c = match outcome {
        Outcome::Recovered => RECOVERED_COLOR,
        Outcome::Fell => FELL_COLOR,
        Outcome::NotSettled => NOT_SETTLED_COLOR,
    };
    let alpha = if exact { 200 } else { 90 };
    Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), alpha)
}

/// What an outcome means, in the legend's words.
pub fn outcome_text(outcome: Outcome) -> &'static str {
    match outcome {
        Outcome::Recovered => "recovered",
        Outcome::Fell => "fell or left the range",
        Outcome::NotSettled => "not settled by the horizon",
    }
}

/// A map as a picture: its grid and each cell's outcome (`None`: not yet known).
pub struct MapPicture<'a> {
    pub xs: &'a [f64],
    pub ys: &'a [f64],
    pub cell: &'a dyn Fn(usize, usize) -> Option<(Outcome, bool)>,
    /// Half the height of a single row or the width of a single column (a line scan): how
    /// far the strip reaches on either side of its one value.
    pub single_half: f64,
}

impl MapPicture<'_> {
    /// The image, row 0 at the top (the largest `y`). Along an axis of `n > 1` values it has
    /// `2 (n - 1)` texels of half a cell each: the edge cells are half cells, so that the
    /// picture covers the span the starts were taken over and not half a cell beyond it (with
    /// few cells, a map of ±0.6 rad would seem to reach ±1.2). A single value is one texel.
    fn image(&self) -> ColorImage {
        // The start each texel shows: texel `k` covers `[v0 + k h, v0 + (k + 1) h]`.
        let texels = |n: usize| -> Vec<usize> {
            if n > 1 { (0..2 * (n - 1)).map(|k| k.div_ceil(2)).collect() } else { vec![0; n] }
        };
        let (columns, rows) = (texels(self.xs.len()), texels(self.ys.len()));
        let mut pixels = Vec::with_capacity(columns.len() * rows.len());
        for &j in rows.iter().rev() {
            for &i in &columns {
                pixels
                    .push((self.cell)(i, j).map_or(Color32::TRANSPARENT, |(o, exact)| cell_color(o, exact)));
            }
        }
        ColorImage::new([columns.len(), rows.len()], pixels)
    }

    /// How far the picture reaches beyond the first and last values: nothing along an axis of
    /// several (the edge cells are half cells), [`MapPicture::single_half`] for a single one.
    fn overhang(&self, values: &[f64]) -> f64 {
        if values.len() > 1 { 0.0 } else { self.single_half }
    }

    /// The map's extent in the plot, `([x_min, x_max], [y_min, y_max])`: the span of its starts.
    pub fn extent(&self) -> Option<([f64; 2], [f64; 2])> {
        let (x0, x1) = (*self.xs.first()?, *self.xs.last()?);
        let (y0, y1) = (*self.ys.first()?, *self.ys.last()?);
        let (hx, hy) = (self.overhang(self.xs), self.overhang(self.ys));
        Some(([x0 - hx, x1 + hx], [y0 - hy, y1 + hy]))
    }

    /// The cell under a point of the plot: the nearest start, within the picture.
    pub fn cell_at(&self, p: PlotPoint) -> Option<(usize, usize)> {
        let index = |values: &[f64], v: f64| {
            let half = self.overhang(values);
            let (first, last) = (*values.first()?, *values.last()?);
            if v < first - half || v > last + half {
                return None;
            }
            let k = if values.len() > 1 {
                ((v - first) / (last - first) * (values.len() - 1) as f64).round()
            } else {
                0.0
            };
            Some((k.max(0.0) as usize).min(values.len() - 1))
        };
        Some((index(self.xs, p.x)?, index(self.ys, p.y)?))
    }

    /// Draws the map into a plot (its texture kept under `id`, updated in place).
    pub fn draw(&self, plot: &mut PlotUi<'_>, id: egui::Id) {
        let Some(([x0, x1], [y0, y1])) = self.extent() else {
            return;
        };
        let ctx = plot.ctx().clone();
        let image = self.image();
        let texture: TextureHandle = match ctx.data(|d| d.get_temp::<TextureHandle>(id)) {
            Some(mut t) => {
                t.set(image, TextureOptions::NEAREST);
                t
            }
            None => ctx.load_texture("region of attraction", image, TextureOptions::NEAREST),
        };
        ctx.data_mut(|d| d.insert_temp(id, texture.clone()));
        let center = PlotPoint::new(0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let size = egui::vec2((x1 - x0) as f32, (y1 - y0) as f32);
        plot.image(PlotImage::new("", texture.id(), center, size));
    }
}

/// An axis label: name and unit.
fn axis_label(q: &Quantity) -> String {
    if q.unit.is_empty() { q.name.to_string() } else { format!("{} [{}]", q.name, q.unit) }
}

/// A legend line of what the colours mean (`beyond`: and the mark of a cell whose input went
/// beyond its declared range, where the map has one).
/// The side of a legend's swatch [points].
const SWATCH: f32 = 12.0;

pub fn legend_ui(ui: &mut Ui, beyond: bool) {
    // Each entry, its mark and its words, goes to the next line whole where the line has no
    // room left for it ("not settled by the horizon" broke after "by" at 1280 points). (Its
    // words never wrap, so it is measured first: a row of them that ran on past the panel
    // widened the panel's content, and the 3D view beside it spread over the map.)
    let entry = |ui: &mut Ui, text: &str, mark: &dyn Fn(&egui::Painter, egui::Rect)| {
        let text = RichText::new(text).small();
        let galley = egui::WidgetText::from(text.clone()).into_galley(
            ui,
            Some(egui::TextWrapMode::Extend),
            f32::INFINITY,
            egui::TextStyle::Small,
        );
        let width = SWATCH + ui.spacing().item_spacing.x + galley.size().x;
        let row_start = ui.cursor().min.x <= ui.max_rect().min.x + 0.5;
        if !row_start && ui.available_size_before_wrap().x < width {
            ui.end_row();
        }
        let (rect, _) = ui.allocate_exact_size(egui::vec2(SWATCH, SWATCH), egui::Sense::hover());
        mark(ui.painter(), rect);
        // (Wider than a whole row, on a very narrow panel: then it wraps after all.)
        let wrap = if width <= ui.max_rect().width() {
            egui::TextWrapMode::Extend
        } else {
            egui::TextWrapMode::Wrap
        };
        ui.add(egui::Label::new(text).wrap_mode(wrap));
    };
    ui.horizontal_wrapped(|ui| {
        for outcome in [Outcome::Recovered, Outcome::Fell, Outcome::NotSettled] {
            let color = cell_color(outcome, true);
            // A swatch painted, not a glyph: the UI font has no filled square.
            entry(ui, outcome_text(outcome), &|painter, rect| {
                painter.rect_filled(rect, 2.0, color);
            });
        }
        if beyond {
            entry(ui, "the input beyond its declared range", &|painter, rect| {
                let (c, r) = (rect.center(), 3.5);
                let stroke = egui::Stroke::new(1.2, BEYOND_COLOR);
                painter.line_segment([c + egui::vec2(-r, -r), c + egui::vec2(r, r)], stroke);
                painter.line_segment([c + egui::vec2(-r, r), c + egui::vec2(r, -r)], stroke);
            });
        }
    });
}

/// The marks of the cells whose input went beyond its declared range: a cross at each start.
fn beyond_marks(
    xs: &[f64],
    ys: &[f64],
    width: f32,
    beyond: impl Fn(usize, usize) -> bool,
) -> Option<Points<'static>> {
    let marks: Vec<[f64; 2]> = ys
        .iter()
        .enumerate()
        .flat_map(|(j, &y)| xs.iter().enumerate().map(move |(i, &x)| (i, j, x, y)))
        .filter(|&(i, j, _, _)| beyond(i, j))
        .map(|(_, _, x, y)| [x, y])
        .collect();
    // A cross over most of its cell (the plot about `width` points wide), yet not so large
    // that a coarse map's few cells become crosses with no colour left to see.
    let cell = width / xs.len().max(1) as f32;
    let radius = (0.35 * cell).clamp(2.0, 6.0);
    (!marks.is_empty()).then(|| {
        Points::new("input beyond its range", marks)
            .shape(MarkerShape::Cross)
            .radius(radius)
            .color(BEYOND_COLOR)
    })
}

/// A span that suits a state's unit, for a newly chosen axis.
fn default_span(q: &Quantity) -> f64 {
    match q.unit {
        "rad" => 0.6,
        "rad/s" => 3.0,
        "m" => 0.05,
        "m/s" => 0.5,
        _ => 1.0,
    }
}

fn state_combo(
    ui: &mut Ui,
    spec: &SystemSpec,
    label: &str,
    label_id: egui::Id,
    current: usize,
) -> Option<usize> {
    let mut chosen = None;
    let combo = egui::ComboBox::from_id_salt(("portrait axis", label, spec.name))
        .selected_text(spec.states[current].name)
        .show_ui(ui, |ui| {
            for (i, q) in spec.states.iter().enumerate() {
                let r = ui.selectable_label(i == current, q.name);
                super::widgets::track(ui, &format!("portrait {label} {}", q.name), &r);
                if r.clicked() && i != current {
                    chosen = Some(i);
                }
            }
        });
    // Named by its label, for screen readers.
    let response = combo.response.labelled_by(label_id);
    super::widgets::track(ui, &format!("portrait {label}"), &response);
    chosen
}

pub fn portrait_ui(session: &Session, ui: &mut Ui, actions: &mut Vec<Action>) {
    let spec = session.setup().spec();
    let map = session.map();
    let settings = &map.settings;
    let mut edited = settings.clone();
    ui.horizontal(|ui| {
        for label in ["x", "y"] {
            let label_id = ui.label(label).id;
            // (this axis, the other) as (state, span, tolerance), in `edited`.
            let (state, other) =
                if label == "x" { (settings.x, settings.y) } else { (settings.y, settings.x) };
            if let Some(i) = state_combo(ui, spec, label, label_id, state) {
                let (span, tol) = if label == "x" {
                    (settings.x_span, settings.x_tol)
                } else {
                    (settings.y_span, settings.y_tol)
                };
                let e = &mut edited;
                let (mine, theirs) = if label == "x" {
                    ((&mut e.x, &mut e.x_span, &mut e.x_tol), (&mut e.y, &mut e.y_span, &mut e.y_tol))
                } else {
                    ((&mut e.y, &mut e.y_span, &mut e.y_tol), (&mut e.x, &mut e.x_span, &mut e.x_tol))
                };
                // A new state's span and tolerance in its own unit (the last state's were not).
                (*mine.0, *mine.1, *mine.2) = (i, default_span(&spec.states[i]), DEFAULT_TOL);
                // Choosing the other axis's state swaps the two, each with its own.
                if i == other {
                    (*theirs.0, *theirs.1, *theirs.2) = (state, span, tol);
                }
            }
        }
    });
    let mut on = session.map_on();
    let toggle = ui.checkbox(&mut on, "region of attraction behind it");
    super::widgets::track(ui, "map on", &toggle);
    if toggle.changed() {
        actions.push(Action::SetMapOn(on));
    }
    if on {
        map_settings_ui(ui, session.setup(), &mut edited);
    }
    if edited != *settings {
        actions.push(Action::SetMapSettings(edited));
    }

    let (xq, yq) = (&spec.states[settings.x], &spec.states[settings.y]);
    let job = if on { map.job() } else { None };
    if on {
        match (job, &map.error) {
            (_, Some(e)) => {
                ui.colored_label(super::style::ERROR_COLOR, format!("no map: {e}"));
            }
            (Some(job), None) => {
                let (run, all) = job.progress();
                let text = if job.done() {
                    let recovered = job.map().map_or(0.0, |m| m.recovered_fraction());
                    format!(
                        "{all} starts, {:.0} % recovered; click or tap a cell to start there",
                        100.0 * recovered
                    )
                } else {
                    format!("computing: {run} of {all} starts")
                };
                ui.label(RichText::new(text).weak());
                // Nothing settles where nothing dissipates: "0 % recovered" is the physics, not
                // a failure of the map.
                if session.sim().conserves_energy()
                    && session.setup().control.mode == crate::dynamics::ControlMode::OpenLoop
                {
                    ui.label(
                        RichText::new(
                            "nothing in this system dissipates energy and nothing controls it: a start \
                             settles at the equilibrium only if it starts there (within the tolerance)",
                        )
                        .weak()
                        .small(),
                    );
                }
                let sampling = &session.setup().control.sampling;
                if sampling.noise.iter().any(|&n| n != 0.0) || sampling.counts.iter().any(|&c| c != 0) {
                    ui.label(
                        RichText::new(format!(
                            "with sensor noise each start is one run through one draw of it (seed {}, \
                             the same draw for every start): a run near the tolerance at the horizon \
                             may end on the other side of it at another horizon or seed",
                            sampling.seed
                        ))
                        .weak()
                        .small(),
                    );
                }
                if let Some(floor) = &map.noise_floor {
                    ui.colored_label(super::style::WARNING_COLOR, floor);
                }
                if let Some(note) = job.target_note() {
                    ui.colored_label(super::style::WARNING_COLOR, note);
                }
                if let Some(beyond) = job.beyond_text() {
                    ui.colored_label(super::style::WARNING_COLOR, beyond);
                }
                // The map's runs take the run's step: where that is beyond RK4's stability, so
                // are they, and their outcomes are the integrator's.
                if let Some((_, Some(dt))) = session.warning() {
                    ui.colored_label(
                        super::style::ERROR_COLOR,
                        format!(
                            "the map's runs take the run's step, which is beyond RK4's stability here (see the \
                             warning at the top): its outcomes are the integrator's, not the model's; use dt = {} \
                             or less",
                            fmt_duration(dt)
                        ),
                    );
                }
                let kicks = session.setup().control.kicks.len();
                if kicks > 0 {
                    ui.label(
                        RichText::new(format!(
                            "every cell's run gets the run's {kicks} kick{} at {} times (forget the kicks for the map without)",
                            if kicks == 1 { "" } else { "s" },
                            if kicks == 1 { "its" } else { "their" }
                        ))
                        .weak()
                        .small(),
                    );
                }
                // Where the model allows less than the spans, the axes stop there: said, not hidden.
                let axes = job.spec();
                for (axis, q, span) in [(&axes.x, xq, settings.x_span), (&axes.y, yq, settings.y_span)] {
                    let eq = job.equilibrium()[axis.state];
                    if axis.min > eq - span || axis.max < eq + span {
                        ui.label(
                            RichText::new(format!(
                                "{} only from {} to {} {}: the starts the model allows",
                                q.name,
                                fmt_short(axis.min, 4),
                                fmt_short(axis.max, 4),
                                q.unit
                            ))
                            .weak(),
                        );
                    }
                }
            }
            (None, None) => {
                ui.label(RichText::new("computing…").weak());
            }
        }
        legend_ui(ui, job.is_some_and(|j| j.beyond_text().is_some()));
    }

    // The run so far, the equilibrium and the start.
    let trajectory: Vec<[f64; 2]> =
        session.history().iter().map(|s| [s.x[settings.x], s.x[settings.y]]).collect();
    // Where the map's runs must end (the state the loop holds, where a constant disturbance
    // moves it), else the setpoint's equilibrium.
    let x_eq = job
        .map(|j| j.target().to_vec())
        .or_else(|| session.linear_model().map(|m| m.linearization.x_eq.clone()));
    let start = session.setup().initial_state();
    let texture_id = egui::Id::unique(("lagrange-lab map texture", spec.name));
    let cell_of = |i: usize, j: usize| job.and_then(|j2| j2.shown(i, j));
    let picture = job.map(|job| MapPicture { xs: job.xs(), ys: job.ys(), cell: &cell_of, single_half: 0.5 });
    let width = ui.available_width();
    let marks = job.and_then(|job| beyond_marks(job.xs(), job.ys(), width, |i, j| job.beyond(i, j)));
    let mut plot = super::widgets::panel_plot(ui, "phase portrait", spec.name)
        .x_axis_label(axis_label(xq))
        .y_axis_label(axis_label(yq));
    match picture.as_ref().and_then(MapPicture::extent) {
        // With the map behind, the view is the map: a run that wanders far (the drone's climb
        // from the ground) does not shrink it, and a cell stays where it was under the pointer.
        // The view of each extent is its own plot (an edit of the axes opens on the new one),
        // held still: a press on it is a click on a cell, and the wheel scrolls the panel.
        Some(([x0, x1], [y0, y1])) if x1 > x0 && y1 > y0 => {
            let key = [x0, x1, y0, y1].map(f64::to_bits);
            plot = plot
                .id(egui::Id::unique(("lagrange-lab phase portrait", spec.name, key)))
                .default_x_bounds(x0, x1)
                .default_y_bounds(y0, y1)
                .allow_drag(false)
                .allow_zoom(false)
                .allow_scroll(false)
                .allow_boxed_zoom(false)
                // (A drag over the axes' labels would zoom them, and a swipe there on a phone
                // scroll nothing; a double-click would restart the run twice, then reset.)
                .allow_axis_zoom_drag(false)
                .allow_double_click_reset(false);
        }
        _ => {}
    }
    let response = plot.show(ui, |plot| {
        if let Some(picture) = &picture {
            picture.draw(plot, texture_id);
        }
        if let Some(marks) = marks {
            plot.points(marks);
        }
        plot.line(Line::new("trajectory", PlotPoints::from(trajectory)).color(TRAJECTORY_COLOR).width(1.5));
        if let Some(eq) = &x_eq {
            plot.points(
                Points::new("equilibrium", vec![[eq[settings.x], eq[settings.y]]])
                    .shape(MarkerShape::Plus)
                    .radius(7.0)
                    .color(Color32::BLACK),
            );
        }
        plot.points(
            Points::new("start", vec![[start[settings.x], start[settings.y]]])
                .shape(MarkerShape::Diamond)
                .radius(5.0)
                .filled(true)
                .color(TRAJECTORY_COLOR),
        );
        let now = session.sim().state();
        plot.points(
            Points::new("now", vec![[now[settings.x], now[settings.y]]])
                .radius(4.0)
                .filled(true)
                .color(Color32::from_gray(30)),
        );
        plot.pointer_coordinate()
    });
    super::widgets::track(ui, "phase portrait", &response.response);
    // Over a cell: its start and what became of it (the colours alone leave a student
    // guessing which start a cell is, and whether it was run or stands in for a coarser one).
    if let (Some(p), Some(picture), Some(job)) = (response.inner, &picture, job)
        && response.response.hovered()
        && let Some((i, j)) = picture.cell_at(p)
    {
        let start = job.start(i, j);
        let coordinate = |q: &Quantity, v: f64| format!("{} = {} {}", q.name, fmt_short(v, 4), q.unit);
        let outcome = match job.shown(i, j) {
            Some((o, true)) => outcome_text(o).to_string(),
            Some((o, false)) => format!("{} (a coarser cell's, not run yet)", outcome_text(o)),
            None => "not run yet".to_string(),
        };
        let beyond = if job.beyond(i, j) { "\nits input went beyond the declared range" } else { "" };
        let text = format!(
            "from {}, {}: {outcome}{beyond}\nclick to start the run there",
            coordinate(xq, start[settings.x]),
            coordinate(yq, start[settings.y])
        );
        response.response.clone().on_hover_text_at_pointer(text);
    }
    if response.response.clicked()
        && let (Some(p), Some(picture), Some(job)) = (response.inner, &picture, job)
        && let Some((i, j)) = picture.cell_at(p)
    {
        // The cell's start, as the initial state: the run restarts from it.
        actions.push(Action::SetInit(job.start(i, j).into_iter().map(Some).collect()));
    }
    // The markers named here, not in a legend over the plot's corner (where the start can be).
    // (The line is the plotted history, the last ten seconds: "from its start" left the start's
    // diamond alone, far from the line, once a run was longer.)
    let markers = format!(
        "Blue line: the run's last {} s, to now (dark dot); blue diamond: its start; black cross: \
         the equilibrium",
        fmt_short(crate::lab::HISTORY_SECONDS, 3)
    );
    let text = if on {
        format!(
            "each cell: a run from that ({}, {}), the other states at the equilibrium, for {} s; \
             recovered: {} then, and it never fell. {markers} (or the state the loop holds, where \
             a constant disturbance moves it)",
            xq.name,
            yq.name,
            fmt_short(settings.horizon, 3),
            tolerance_text(xq, yq, settings)
        )
    } else {
        format!("{markers}.")
    };
    ui.label(RichText::new(text).weak().small());
}

/// What "recovered" asks of the two mapped states at the horizon, in their units.
fn tolerance_text(xq: &Quantity, yq: &Quantity, s: &MapSettings) -> String {
    let within = |q: &Quantity, tol: f64| {
        format!("{} within {} {}", q.name, fmt_short(tol, 3), q.unit).trim_end().to_string()
    };
    format!("{} and {} of the equilibrium", within(xq, s.x_tol), within(yq, s.y_tol))
}

/// The top of a tolerance slider's track, in the state's unit (a typed value may be larger).
const TOL_SLIDER_MAX: f64 = 10.0;

fn map_settings_ui(ui: &mut Ui, setup: &crate::dynamics::Setup, s: &mut MapSettings) {
    // A typed value is checked by the map's own rules, on the settings it would make.
    let current = s.clone();
    let rule = |set: fn(&mut MapSettings, f64)| {
        let current = current.clone();
        move |v: f64| {
            let mut candidate = current.clone();
            set(&mut candidate, v);
            candidate.check(setup).map_err(|e| e.to_string())
        }
    };
    let (x_ok, y_ok) = (rule(|c, v| c.x_span = v), rule(|c, v| c.y_span = v));
    let horizon_ok = rule(|c, v| c.horizon = v);
    let (x_tol_ok, y_tol_ok) = (rule(|c, v| c.x_tol = v), rule(|c, v| c.y_tol = v));
    let spec = setup.spec();
    let (xq, yq) = (&spec.states[s.x], &spec.states[s.y]);
    super::widgets::log_slider(ui, &format!("± {} [{}]", xq.name, xq.unit), &mut s.x_span, 1e-3, 1e3, &x_ok);
    super::widgets::log_slider(ui, &format!("± {} [{}]", yq.name, yq.unit), &mut s.y_span, 1e-3, 1e4, &y_ok);
    super::widgets::log_slider(ui, "horizon [s]", &mut s.horizon, 0.5, 100.0, &horizon_ok);
    // A tolerance per axis, each in its state's unit (one number served metres and rad/s).
    let hover = format!("recovered: {} at the horizon", tolerance_text(xq, yq, s));
    for (q, tol, ok) in [(xq, &mut s.x_tol, &x_tol_ok), (yq, &mut s.y_tol, &y_tol_ok)] {
        super::widgets::number_slider(
            ui,
            &format!("tolerance {} [{}]", q.name, q.unit),
            tol,
            (1e-4, TOL_SLIDER_MAX),
            true,
            None,
            Some(&hover),
            ok,
        );
    }
    ui.horizontal(|ui| {
        ui.label("cells per axis");
        for n in [16, 32, 64] {
            let r = ui.selectable_label(s.cells == n, n.to_string());
            super::widgets::track(ui, &format!("map cells {n}"), &r);
            if r.clicked() {
                s.cells = n;
            }
        }
    });
}

/// A finished map as a figure (what `roa --format png` writes): a title, the map with its axes
/// and the boundary, the equilibrium, and the legend.
pub struct MapFigure<'a> {
    pub title: &'a str,
    pub subtitle: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub map: &'a crate::dynamics::roa::RoaMap,
    pub equilibrium: Option<(f64, f64)>,
}

pub fn map_figure_ui(ui: &mut Ui, figure: &MapFigure<'_>) {
    let map = figure.map;
    ui.vertical_centered(|ui| {
        ui.heading(figure.title);
        ui.label(RichText::new(figure.subtitle).weak());
    });
    let marks = beyond_marks(&map.x, &map.y, ui.available_width(), |i, j| map.beyond[j][i]);
    legend_ui(ui, marks.is_some());
    let line_scan = map.y.len() == 1;
    ui.label(
        RichText::new(if line_scan {
            "a line scan: one row of starts, drawn as a strip at its value; black cross: the equilibrium; \
             dark dots: the boundary"
        } else {
            "black cross: the equilibrium; dark dots: the boundary"
        })
        .small(),
    );
    let cell = |i: usize, j: usize| Some((map.outcome[j][i], true));
    // A single row is a strip a twentieth of the plot's height: no neighbouring starts seem run.
    let picture = MapPicture { xs: &map.x, ys: &map.y, cell: &cell, single_half: 0.05 };
    let boundary: Vec<[f64; 2]> = map.boundary.iter().map(|p| [p.x, p.y]).collect();
    let mut plot = Plot::new("region of attraction figure")
        .x_grid_spacer(super::widgets::nice_x_grid)
        .x_axis_formatter(super::widgets::grid_label)
        .x_axis_label(figure.x_label)
        .y_axis_label(figure.y_label)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false);
    if let ([y], true) = (&map.y[..], line_scan) {
        plot = plot.include_y(y - 1.0).include_y(y + 1.0);
    }
    plot.show(ui, |plot| {
        picture.draw(plot, egui::Id::unique("lagrange-lab figure texture"));
        if let Some(marks) = marks {
            plot.points(marks);
        }
        plot.points(Points::new("boundary", boundary).radius(1.5).filled(true).color(Color32::from_gray(20)));
        if let Some((x, y)) = figure.equilibrium {
            plot.points(
                Points::new("equilibrium", vec![[x, y]])
                    .shape(MarkerShape::Plus)
                    .radius(8.0)
                    .color(Color32::BLACK),
            );
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_picture_covers_the_span_of_its_starts_and_no_more() {
        let xs = [-0.6, -0.3, 0.0, 0.3, 0.6];
        let ys = [-3.0, 3.0];
        // Each cell coloured by its column's parity, to see which start a texel shows.
        let cell = |i: usize, _j: usize| {
            Some((if i.is_multiple_of(2) { Outcome::Recovered } else { Outcome::Fell }, true))
        };
        let picture = MapPicture { xs: &xs, ys: &ys, cell: &cell, single_half: 0.5 };
        assert_eq!(picture.extent(), Some(([-0.6, 0.6], [-3.0, 3.0])));
        let image = picture.image();
        assert_eq!(image.size, [8, 2]);
        // Half cells at the edges, whole ones between: starts 0, 1, 1, 2, 2, 3, 3, 4.
        let columns: Vec<bool> =
            image.pixels[..8].iter().map(|&p| p == cell_color(Outcome::Recovered, true)).collect();
        assert_eq!(columns, [true, false, false, true, true, false, false, true]);
        // A click goes to the nearest start, and outside the span to none.
        assert_eq!(picture.cell_at(PlotPoint::new(-0.46, 2.9)), Some((0, 1)));
        assert_eq!(picture.cell_at(PlotPoint::new(-0.44, -0.1)), Some((1, 0)));
        assert_eq!(picture.cell_at(PlotPoint::new(0.6, 0.0)), Some((4, 1)));
        assert_eq!(picture.cell_at(PlotPoint::new(0.61, 0.0)), None);
        assert_eq!(picture.cell_at(PlotPoint::new(0.0, -3.01)), None);
        // A line scan is a strip of `single_half` either side of its one value.
        let line = MapPicture { xs: &xs, ys: &[0.0], cell: &cell, single_half: 0.05 };
        assert_eq!(line.extent(), Some(([-0.6, 0.6], [-0.05, 0.05])));
        assert_eq!(line.image().size, [8, 1]);
        assert_eq!(line.cell_at(PlotPoint::new(0.0, 0.04)), Some((2, 0)));
    }
}
