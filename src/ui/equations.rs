//! The equations panel: each system's Lagrangian, equations of motion, equilibrium conditions
//! and linearization, written with symbols and again with the current numbers, and what the
//! model adds to the textbook. The symbolic text follows `docs/physics.md`; the numbers are the
//! session's parameters and the core's linearization, so they follow the sliders.

use egui::{RichText, Ui};

use crate::dynamics::format::fmt_short;
use crate::dynamics::{Linearization, SystemKind};
use crate::lab::Session;

/// A block of the panel: a heading, lines with symbols, the same lines with numbers.
struct Block {
    title: &'static str,
    symbols: Vec<String>,
    numbers: Vec<String>,
}

fn block(title: &'static str, symbols: &[&str], numbers: Vec<String>) -> Block {
    Block { title, symbols: symbols.iter().map(|s| s.to_string()).collect(), numbers }
}

/// A value as the panel writes it (4 significant digits).
fn n(v: f64) -> String {
    fmt_short(v, 4)
}

/// ` + v` or ` − |v|`, for writing a sum term by term.
fn signed(v: f64) -> String {
    if v < 0.0 { format!(" − {}", n(-v)) } else { format!(" + {}", n(v)) }
}

/// A parameter's value by name (the declaration is the authority on the names).
fn param(session: &Session, name: &str) -> f64 {
    let spec = session.setup().spec();
    spec.parameters.iter().position(|q| q.name == name).map_or(f64::NAN, |i| session.setup().params[i])
}

pub fn equations_ui(session: &Session, ui: &mut Ui) {
    let blocks = match session.system() {
        SystemKind::Pulleys => pulleys(session),
        SystemKind::Pendulum => pendulum(session),
        SystemKind::Drone => drone(session),
        SystemKind::Robot => robot(session),
    };
    ui.label(RichText::new("a prime is a time derivative: x' = dx/dt, x'' = d²x/dt²").weak());
    for b in blocks {
        ui.strong(b.title);
        for line in &b.symbols {
            ui.label(RichText::new(line).monospace());
        }
        if !b.numbers.is_empty() {
            ui.label(RichText::new("with the current values").weak().small());
            for line in &b.numbers {
                ui.label(RichText::new(line).monospace().weak());
            }
        }
        ui.add_space(4.0);
    }
    if let Some(model) = session.linear_model() {
        ui.strong("Linearization at the setpoint's equilibrium");
        ui.label(RichText::new("δx' = A δx + B δu, δx = x − x_eq, δu = u − u_eq").monospace());
        ui.label(RichText::new("with the current values").weak().small());
        for line in linear_rows(session, &model.linearization) {
            ui.label(RichText::new(line).monospace().weak());
        }
    }
}

/// `dδname/dt = a δx_j + ... + b δu_k`, one line per row, zero terms left out.
fn linear_rows(session: &Session, lin: &Linearization) -> Vec<String> {
    let inputs = session.setup().spec().inputs;
    (0..lin.a.nrows())
        .map(|i| {
            let mut terms: Vec<(f64, &str)> = Vec::new();
            for (j, q) in lin.coordinates.iter().enumerate() {
                terms.push((lin.a[(i, j)], q.name));
            }
            for (k, q) in inputs.iter().enumerate() {
                terms.push((lin.b[(i, k)], q.name));
            }
            let mut text = String::new();
            for (v, name) in terms.into_iter().filter(|(v, _)| *v != 0.0) {
                if text.is_empty() {
                    let sign = if v < 0.0 { "−" } else { "" };
                    text = format!("{sign}{} δ{name}", n(v.abs()));
                } else {
                    text.push_str(&format!("{} δ{name}", signed(v)));
                }
            }
            if text.is_empty() {
                text = "0".into();
            }
            format!("dδ{}/dt = {text}", lin.coordinates[i].name)
        })
        .collect()
}

fn pulleys(s: &Session) -> Vec<Block> {
    let p = |name| param(s, name);
    let (m, j1, j2, r1, r2, k1, k2, g) =
        (p("m"), p("J1"), p("J2"), p("r1"), p("r2"), p("k1"), p("k2"), p("g"));
    vec![
        block(
            "Lagrangian L = T − V",
            &[
                "T = ½ m x'² + ½ J1 θ1'² + ½ J2 θ2'²",
                "V = m g x + ½ k1 (x − r1 θ1)² + ½ k2 (r1 θ1 − r2 θ2)²",
                "generalized force: tau on θ2",
            ],
            vec![
                format!("T = ½·{} x'² + ½·{} θ1'² + ½·{} θ2'²", n(m), n(j1), n(j2)),
                format!(
                    "V = {} x + ½·{} (x − {} θ1)² + ½·{} ({} θ1 − {} θ2)²",
                    n(m * g),
                    n(k1),
                    n(r1),
                    n(k2),
                    n(r1),
                    n(r2)
                ),
            ],
        ),
        block(
            "Equations of motion",
            &[
                "m x''   = −m g − k1 (x − r1 θ1)",
                "J1 θ1'' = k1 r1 (x − r1 θ1) − k2 r1 (r1 θ1 − r2 θ2)",
                "J2 θ2'' = k2 r2 (r1 θ1 − r2 θ2) + tau",
            ],
            vec![
                format!("{} x'' = −{} − {} (x − {} θ1)", n(m), n(m * g), n(k1), n(r1)),
                format!(
                    "{} θ1'' = {} (x − {} θ1) − {} ({} θ1 − {} θ2)",
                    n(j1),
                    n(k1 * r1),
                    n(r1),
                    n(k2 * r1),
                    n(r1),
                    n(r2)
                ),
                format!("{} θ2'' = {} ({} θ1 − {} θ2) + tau", n(j2), n(k2 * r2), n(r1), n(r2)),
            ],
        ),
        block(
            "Equilibrium (at rest; the setpoint is the mass height x)",
            &["tau = m g r2,  x − r1 θ1 = −m g / k1,  r1 θ1 − r2 θ2 = −m g / k2"],
            vec![format!(
                "tau = {} N m,  x − r1 θ1 = {} m,  r1 θ1 − r2 θ2 = {} m",
                n(m * g * r2),
                n(-m * g / k1),
                n(-m * g / k2)
            )],
        ),
        block(
            "What the model adds",
            &[
                "nothing: the system is linear; the rope and the string may go slack in reality (the app warns when they would)",
            ],
            Vec::new(),
        ),
    ]
}

fn pendulum(s: &Session) -> Vec<Block> {
    let (m, l, g) = (param(s, "m"), param(s, "l"), param(s, "g"));
    vec![
        block(
            "Lagrangian L = T − V",
            &["T = ½ m l² (θ'² + sin²θ φ'²)", "V = −m g l cos θ"],
            vec![
                format!("T = {} (θ'² + sin²θ φ'²)", n(0.5 * m * l * l)),
                format!("V = −{} cos θ", n(m * g * l)),
            ],
        ),
        block(
            "Equations of motion",
            &["θ'' = sin θ cos θ φ'² − (g / l) sin θ", "φ'' = −2 cot θ θ' φ'"],
            vec![format!("θ'' = sin θ cos θ φ'² − {} sin θ", n(g / l))],
        ),
        block(
            "Conserved",
            &["E = T + V,  p_phi = m l² sin²θ φ'"],
            vec![format!("p_phi = {} sin²θ φ'", n(m * l * l))],
        ),
        block(
            "Equilibrium and linearization (the bottom, in the bob's coordinates)",
            &[
                "θ = 0;  bob_x'' = −(g / l) bob_x,  bob_y'' = −(g / l) bob_y",
                "eigenvalues ±i √(g / l), twice",
            ],
            vec![format!(
                "ω = √(g / l) = {} rad/s, period {} s",
                n((g / l).sqrt()),
                n(std::f64::consts::TAU / (g / l).sqrt())
            )],
        ),
        block(
            "What the model adds",
            &[
                "θ, φ are singular at the bottom: the code integrates the bob's position and velocity on the sphere and reports θ, φ from them",
            ],
            Vec::new(),
        ),
    ]
}

fn drone(s: &Session) -> Vec<Block> {
    let p = |name| param(s, name);
    let (kv, r, i0, j, kd, kt) = (p("kv"), p("R"), p("i0"), p("J"), p("kd"), p("kt"));
    let (m, big_m, k, c, l, g) = (p("m"), p("M"), p("k"), p("c"), p("l"), p("g"));
    let omega = ((m + big_m) * g / kt).sqrt();
    let v_star = kv * omega + r * i0 + r * kd * omega * omega / kv;
    vec![
        block(
            "Lagrangian L = T − V, with generalized forces",
            &[
                "T = ½ J ω² + ½ m x_p'² + ½ M x_m'²   (ω is the rotor's rate)",
                "V = m g x_p + M g x_m + ½ k (x_p − x_m − l)²",
                "i = (V − kv ω) / R   (inductance neglected)",
                "Q_ω = kv i − kv i0 sgn ω − kd ω|ω|",
                "Q_p = kt ω|ω| − c (x_p' − x_m') + N_p,   Q_m = c (x_p' − x_m') + N_m",
            ],
            vec![
                format!("i = (V − {} ω) / {}", n(kv), n(r)),
                format!("V_link = ½·{} (x_p − x_m − {})²", n(k), n(l)),
            ],
        ),
        block(
            "Equations of motion",
            &[
                "J ω'   = kv (V − kv ω) / R − kv i0 sgn ω − kd ω|ω|",
                "m x_p'' = −m g − k (x_p − x_m − l) − c (x_p' − x_m') + kt ω|ω| + N_p",
                "M x_m'' = −M g + k (x_p − x_m − l) + c (x_p' − x_m') + N_m",
            ],
            vec![
                format!(
                    "{} ω' = {} (V − {} ω) − {} sgn ω − {} ω|ω|",
                    n(j),
                    n(kv / r),
                    n(kv),
                    n(kv * i0),
                    n(kd)
                ),
                format!(
                    "{} x_p'' = −{} − {} (x_p − x_m − {}) − {} (x_p' − x_m') + {} ω|ω| + N_p",
                    n(m),
                    n(m * g),
                    n(k),
                    n(l),
                    n(c),
                    n(kt)
                ),
                format!(
                    "{} x_m'' = −{} + {} (x_p − x_m − {}) + {} (x_p' − x_m') + N_m",
                    n(big_m),
                    n(big_m * g),
                    n(k),
                    n(l),
                    n(c)
                ),
            ],
        ),
        block(
            "Equilibrium: hover at rest (the setpoint is the load height x_m)",
            &["ω* = √((m + M) g / kt),  x_p − x_m = l + M g / k,  V* = kv ω* + R i0 + R kd ω*² / kv"],
            vec![format!(
                "ω* = {} rad/s,  x_p − x_m = {} m,  V* = {} V",
                n(omega),
                n(l + big_m * g / k),
                n(v_star)
            )],
        ),
        block(
            "What the model adds",
            &[
                "stiction: sgn ω is Coulomb friction; a rotor at rest stays at rest while |V| ≤ i0 R (stick and breakaway events)",
                "the ground: N_p, N_m ≥ 0 hold the bodies at height 0; a landing is plastic (touchdown), lift-off when the net force turns up",
            ],
            vec![format!("breakaway voltage i0 R = {} V", n(i0 * r))],
        ),
    ]
}

fn robot(s: &Session) -> Vec<Block> {
    let p = |name| param(s, name);
    let (m1, m2, i1, i2, l, r, b, g) = (p("m1"), p("m2"), p("I1"), p("I2"), p("L"), p("r"), p("b"), p("g"));
    let h1 = (m1 + m2) * r * r + i1;
    let h2 = m2 * l * l + i2;
    vec![
        block(
            "Lagrangian L = T − V",
            &[
                "H1 = (m1 + m2) r² + I1,  H2 = m2 L² + I2,  H3 = m2 r L cos θ2",
                "T = ½ H1 θ1'² + H3 θ1' θ2' + ½ H2 θ2'²",
                "V = m2 g L cos θ2",
                "generalized forces: tau − b (θ1' − θ2') on θ1, its opposite on θ2",
            ],
            vec![
                format!("H1 = {} kg m²,  H2 = {} kg m²,  H3 = {} cos θ2 kg m²", n(h1), n(h2), n(m2 * r * l)),
                format!("V = {} cos θ2", n(m2 * g * l)),
            ],
        ),
        block(
            "Equations of motion",
            &[
                "H1 θ1'' + H3 θ2'' − m2 r L sin θ2 θ2'² =  tau − b (θ1' − θ2')",
                "H3 θ1'' + H2 θ2'' − m2 g L sin θ2      = −tau + b (θ1' − θ2')",
            ],
            vec![
                format!(
                    "{} θ1'' + {} cos θ2 θ2'' − {} sin θ2 θ2'² = tau − {} (θ1' − θ2')",
                    n(h1),
                    n(m2 * r * l),
                    n(m2 * r * l),
                    n(b)
                ),
                format!(
                    "{} cos θ2 θ1'' + {} θ2'' − {} sin θ2 = −tau + {} (θ1' − θ2')",
                    n(m2 * r * l),
                    n(h2),
                    n(m2 * g * l),
                    n(b)
                ),
            ],
        ),
        block(
            "Equilibria (at rest, tau = 0; the setpoint is the wheel angle θ1)",
            &["upright θ2 = 0 (unstable), hanging θ2 = π (needs r ≥ L to clear the floor)"],
            Vec::new(),
        ),
        block(
            "What the model adds",
            &[
                "the floor: the body stops on it at |θ2| = acos(−r / L), a plastic impact (fell) that keeps the wheel's momentum H1 θ1' + H3 θ2'",
            ],
            if r < l {
                vec![format!("floor angle acos(−r / L) = {} rad", n((-r / l).acos()))]
            } else {
                Vec::new()
            },
        ),
    ]
}
