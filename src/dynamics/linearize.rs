//! Linearization about an equilibrium, in deviation coordinates, with eigenvalues,
//! controllability and a stability verdict that says why.

use nalgebra::{Complex, DMatrix};

use super::format::{fmt_complex, fmt_short};
use super::lqr::uncontrollable_modes;
use super::quantity::Quantity;
use super::spectrum::{eigenvalues, singular_values};

/// The verdict on `x_dot = A x` at an equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    /// Every eigenvalue has negative real part.
    Asymptotic,
    /// Eigenvalues on the imaginary axis, each with a full set of eigenvectors, none to the
    /// right: bounded motion that does not decay.
    Marginal,
    /// An eigenvalue with positive real part, or a defective one on the imaginary axis (drift).
    Unstable,
}

impl Stability {
    pub fn describe(self) -> &'static str {
        match self {
            Self::Asymptotic => "asymptotically stable",
            Self::Marginal => "marginally stable",
            Self::Unstable => "unstable",
        }
    }
}

/// `x_dot ≈ A (x - x_eq) + B (u - u_eq)`, `y = C x + D u` with full-state measurement, in the
/// coordinates the model linearizes in (the public states, or the pendulum's bob position at
/// the bottom, where `theta, phi` are singular).
///
/// The analysis (eigenvalues, controllability, stability) is computed on request: an LQR
/// redesign on every slider drag needs only `A` and `B`.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// The coordinates of `A`'s rows and columns.
    pub coordinates: &'static [Quantity],
    /// The equilibrium in those coordinates.
    pub origin: Vec<f64>,
    /// The equilibrium in the public states.
    pub x_eq: Vec<f64>,
    pub u_eq: Vec<f64>,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
}

/// Eigenvalues, controllability and the stability verdict of a linearization.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub eigenvalues: Vec<Complex<f64>>,
    /// PBH test: no eigenvalue whose mode the inputs cannot reach.
    pub controllable: bool,
    pub stability: Stability,
    /// Why: which eigenvalue decides it.
    pub stability_reason: String,
}

impl Analysis {
    pub fn stable(&self) -> bool {
        self.stability == Stability::Asymptotic
    }
}

impl Linearization {
    pub fn analyze(&self) -> Analysis {
        let Some(eigenvalues) = eigenvalues(&self.a) else {
            // Only for a matrix the eigenvalue iteration does not converge on: say so.
            return Analysis {
                eigenvalues: Vec::new(),
                controllable: false,
                stability: Stability::Unstable,
                stability_reason: "the eigenvalues of A could not be computed".into(),
            };
        };
        let controllable = self.b.ncols() > 0 && uncontrollable_modes(&self.a, &self.b, false).is_empty();
        let (stability, stability_reason) = classify(&self.a, &eigenvalues);
        Analysis { eigenvalues, controllable, stability, stability_reason }
    }

    /// `C = I`.
    pub fn c(&self) -> DMatrix<f64> {
        DMatrix::identity(self.a.nrows(), self.a.nrows())
    }

    /// `D = 0`.
    pub fn d(&self) -> DMatrix<f64> {
        DMatrix::zeros(self.a.nrows(), self.b.ncols())
    }
}

/// Classifies `x_dot = A x` by its eigenvalues, and says why. Eigenvalues on the imaginary axis
/// are checked for Jordan blocks: a defective one means motion that drifts (grows like `t`),
/// as in the pulleys' free rotation of the whole chain.
pub fn classify(a: &DMatrix<f64>, eigenvalues: &[Complex<f64>]) -> (Stability, String) {
    let n = a.nrows();
    // Repeated eigenvalues of a defective matrix split by about sqrt(eps |A|) in floating point.
    let tol = 1e-6 * (1.0 + a.norm()).sqrt();
    let text = |l: &Complex<f64>| fmt_complex(l.re, l.im, 4);
    let rightmost = eigenvalues.iter().copied().max_by(|p, q| p.re.total_cmp(&q.re));
    let Some(rightmost) = rightmost else {
        return (Stability::Asymptotic, "no states".into());
    };
    if rightmost.re > tol {
        return (
            Stability::Unstable,
            format!(
                "eigenvalue {} has positive real part: that mode grows like exp({} t)",
                text(&rightmost),
                fmt_short(rightmost.re, 4)
            ),
        );
    }
    let on_axis: Vec<Complex<f64>> = eigenvalues.iter().copied().filter(|l| l.re.abs() <= tol).collect();
    if on_axis.is_empty() {
        return (
            Stability::Asymptotic,
            format!(
                "every eigenvalue has negative real part; the slowest, {}, decays with time constant {} s",
                text(&rightmost),
                fmt_short(-1.0 / rightmost.re, 4)
            ),
        );
    }
    let mut seen: Vec<Complex<f64>> = Vec::new();
    for &l in &on_axis {
        // On the axis; a split of a repeated zero (about sqrt(eps)) is the zero itself.
        let l = Complex::new(0.0, if l.im.abs() <= 10.0 * tol { 0.0 } else { l.im });
        if seen.iter().any(|s| cabs(s - l) <= 10.0 * tol) {
            continue;
        }
        seen.push(l);
        let algebraic = on_axis.iter().filter(|o| cabs(Complex::new(0.0, o.im) - l) <= 10.0 * tol).count();
        let mut shifted = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(a[(i, j)], 0.0));
        for i in 0..n {
            shifted[(i, i)] -= l;
        }
        let Some(sigma) = singular_values(&shifted) else { continue };
        let rank_tol = 1e-7 * (1.0 + a.norm());
        let geometric = sigma.iter().filter(|s| **s <= rank_tol).count();
        if geometric < algebraic {
            return (
                Stability::Unstable,
                format!(
                    "eigenvalue {} on the imaginary axis appears {algebraic} times but has {geometric} \
                     eigenvector{}: a Jordan block, along which the motion drifts (grows like t)",
                    text(&l),
                    if geometric == 1 { "" } else { "s" }
                ),
            );
        }
    }
    let list: Vec<String> = seen.iter().map(text).collect();
    (
        Stability::Marginal,
        format!(
            "eigenvalues on the imaginary axis ({}), each with a full set of eigenvectors, and none to \
             the right: bounded motion that does not decay",
            list.join(", ")
        ),
    )
}

/// |z| through libm (num-complex's `norm` needs std's platform `hypot`).
fn cabs(z: Complex<f64>) -> f64 {
    libm::hypot(z.re, z.im)
}

/// One mode of `x_dot = A x`: an eigenvalue and what it means in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    pub eigenvalue: Complex<f64>,
    /// Damping ratio `zeta = -Re(lambda) / |lambda|` (`None` for `lambda = 0`).
    pub damping: Option<f64>,
    /// Natural frequency `omega_n = |lambda|` [rad/s].
    pub natural_frequency: f64,
    /// Time constant `tau = -1 / Re(lambda)` [s] of a decaying mode (`None` unless `Re < 0`).
    pub time_constant: Option<f64>,
}

impl Mode {
    /// The mode of an eigenvalue. A real part within rounding of zero (`1e-9 max(1, |lambda|)`:
    /// eigenvalue iterations leave ~1e-15 where the exact value is 0) counts as on the axis:
    /// undamped, with no time constant, rather than decaying over 1e15 s.
    pub fn of(eigenvalue: Complex<f64>) -> Self {
        let magnitude = libm::hypot(eigenvalue.re, eigenvalue.im);
        let re = if eigenvalue.re.abs() <= 1e-9 * magnitude.max(1.0) { 0.0 } else { eigenvalue.re };
        Self {
            eigenvalue,
            damping: (magnitude > 0.0).then(|| -re / magnitude),
            natural_frequency: magnitude,
            time_constant: (re < 0.0).then(|| -1.0 / re),
        }
    }

    /// Whether the mode grows (a real part clearly above zero).
    pub fn grows(&self) -> bool {
        self.eigenvalue.re > 1e-9 * self.natural_frequency.max(1.0)
    }
}

/// How the matrices of a linear model are written for other tools.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatrixFormat {
    Matlab,
    NumPy,
    Latex,
}

/// The linear model at an equilibrium as the app's panel shows it: the matrices, the modes,
/// and what the inputs can reach.
#[derive(Clone, Debug)]
pub struct LinearModel {
    pub linearization: Linearization,
    pub analysis: Analysis,
    /// The modes, in the order of `analysis.eigenvalues`.
    pub modes: Vec<Mode>,
    /// Eigenvalues whose modes the inputs cannot move (PBH test), e.g. the pulleys' free rotation.
    pub uncontrollable: Vec<Complex<f64>>,
    /// Whether every uncontrollable mode decays by itself (an LQR design exists).
    pub stabilizable: bool,
}

impl LinearModel {
    pub fn new(linearization: Linearization) -> Self {
        let analysis = linearization.analyze();
        let modes = analysis.eigenvalues.iter().copied().map(Mode::of).collect();
        let (a, b) = (&linearization.a, &linearization.b);
        let uncontrollable =
            if b.ncols() > 0 { uncontrollable_modes(a, b, false) } else { analysis.eigenvalues.clone() };
        let stabilizable = b.ncols() > 0 && uncontrollable_modes(a, b, true).is_empty();
        Self { linearization, analysis, modes, uncontrollable, stabilizable }
    }

    /// `A`, `B`, `C = I`, `D = 0` as MATLAB, NumPy or LaTeX source, with the state and input
    /// names (`inputs`) in a comment. MATLAB and NumPy get every digit (shortest round-trip
    /// form); LaTeX six significant digits.
    pub fn matrices_text(&self, inputs: &[Quantity], format: MatrixFormat) -> String {
        let lin = &self.linearization;
        let (n, m) = (lin.a.nrows(), lin.b.ncols());
        let comment = format!("{}, deviations from the equilibrium", variables(lin.coordinates, inputs));
        let text = matrices_source(format, &comment, &[("A", &lin.a), ("B", &lin.b)]);
        match format {
            MatrixFormat::Matlab => format!("{text}C = eye({n});\nD = zeros({n}, {m});\n"),
            MatrixFormat::NumPy => format!("{text}C = np.eye({n})\nD = np.zeros(({n}, {m}))\n"),
            MatrixFormat::Latex => format!("{},\\quad C = I_{{{n}}},\\quad D = 0\n", text.trim_end()),
        }
    }
}

/// "x = [theta1, theta2, ...], u = [tau]": the order of a model's rows and columns.
pub fn variables(states: &[Quantity], inputs: &[Quantity]) -> String {
    format!("x = [{}], u = [{}]", names(states), names(inputs))
}

/// "theta1, theta2": the quantities' names in order.
pub fn names(quantities: &[Quantity]) -> String {
    quantities.iter().map(|q| q.name).collect::<Vec<_>>().join(", ")
}

/// Named matrices as MATLAB, NumPy or LaTeX source, after a comment line (`comment`, without
/// its comment sign). MATLAB and NumPy get every digit (the shortest form that reads back to
/// the same `f64`), LaTeX six significant digits. NumPy's text starts with its import.
pub fn matrices_source(format: MatrixFormat, comment: &str, matrices: &[(&str, &DMatrix<f64>)]) -> String {
    let rows = |mat: &DMatrix<f64>, num: &dyn Fn(f64) -> String, sep: &str| -> Vec<String> {
        (0..mat.nrows())
            .map(|i| (0..mat.ncols()).map(|j| num(mat[(i, j)])).collect::<Vec<_>>().join(sep))
            .collect()
    };
    let exact = |v: f64| format!("{v:?}");
    match format {
        MatrixFormat::Matlab => {
            let body: String = matrices
                .iter()
                .map(|(name, mat)| format!("{name} = [{}];\n", rows(mat, &exact, ", ").join("; ")))
                .collect();
            format!("% {comment}\n{body}")
        }
        MatrixFormat::NumPy => {
            let body: String = matrices
                .iter()
                .map(|(name, mat)| {
                    let rows: Vec<String> =
                        rows(mat, &exact, ", ").into_iter().map(|r| format!("[{r}]")).collect();
                    // (A matrix without columns keeps its shape: np.array([[], []]) is 2 x 0.)
                    format!("{name} = np.array([{}])\n", rows.join(", "))
                })
                .collect();
            format!("import numpy as np\n# {comment}\n{body}")
        }
        MatrixFormat::Latex => {
            let short = |v: f64| fmt_short(v, 6);
            let body: Vec<String> = matrices
                .iter()
                .map(|(name, mat)| {
                    format!(
                        "{name} = \\begin{{bmatrix}} {} \\end{{bmatrix}}",
                        rows(mat, &short, " & ").join(" \\\\ ")
                    )
                })
                .collect();
            format!("% {comment}\n{}\n", body.join(",\\quad\n"))
        }
    }
}
