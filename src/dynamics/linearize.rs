//! Linearization about an equilibrium, in deviation coordinates, with eigenvalues,
//! controllability and a stability verdict.

use super::lqr::uncontrollable_modes;
use nalgebra::{Complex, DMatrix};

/// The verdict on `x_dot = A x` at an equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    /// Every eigenvalue has negative real part.
    Asymptotic,
    /// Eigenvalues on the imaginary axis, each with a full set of eigenvectors (bounded motion).
    Marginal,
    /// An eigenvalue with positive real part, or a defective one on the imaginary axis (drift).
    Unstable,
}

impl Stability {
    pub fn describe(self) -> &'static str {
        match self {
            Self::Asymptotic => "asymptotically stable",
            Self::Marginal => "marginally stable (eigenvalues on the imaginary axis)",
            Self::Unstable => "unstable",
        }
    }
}

/// `x_dot ≈ A (x - x_eq) + B (u - u_eq)`, `y = C x + D u` with full-state measurement.
///
/// The analysis (eigenvalues, controllability, stability) is computed on request: an LQR
/// redesign on every slider drag needs only `A` and `B`.
#[derive(Clone, Debug)]
pub struct Linearization {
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
}

impl Analysis {
    pub fn stable(&self) -> bool {
        self.stability == Stability::Asymptotic
    }
}

impl Linearization {
    pub fn new(x_eq: Vec<f64>, u_eq: Vec<f64>, a: DMatrix<f64>, b: DMatrix<f64>) -> Self {
        Self { x_eq, u_eq, a, b }
    }

    pub fn analyze(&self) -> Analysis {
        let eigenvalues: Vec<Complex<f64>> = self.a.clone().complex_eigenvalues().iter().copied().collect();
        let controllable = self.b.ncols() > 0 && uncontrollable_modes(&self.a, &self.b, false).is_empty();
        let stability = stability(&self.a, &eigenvalues);
        Analysis { eigenvalues, controllable, stability }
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

/// Classifies eigenvalues; those on the axis are checked for Jordan blocks (a defective zero
/// eigenvalue means linear drift, as in the pulleys' free rotation).
fn stability(a: &DMatrix<f64>, eigenvalues: &[Complex<f64>]) -> Stability {
    let n = a.nrows();
    // Repeated eigenvalues of a defective matrix split by about sqrt(eps |A|) in floating point.
    let tol = 1e-6 * (1.0 + a.norm()).sqrt();
    if eigenvalues.iter().any(|l| l.re > tol) {
        return Stability::Unstable;
    }
    let on_axis: Vec<Complex<f64>> = eigenvalues.iter().copied().filter(|l| l.re.abs() <= tol).collect();
    if on_axis.is_empty() {
        return Stability::Asymptotic;
    }
    let mut seen: Vec<Complex<f64>> = Vec::new();
    for &l in &on_axis {
        let l = Complex::new(0.0, l.im);
        if seen.iter().any(|s| cabs(s - l) <= 10.0 * tol) {
            continue;
        }
        seen.push(l);
        let algebraic = on_axis.iter().filter(|o| cabs(Complex::new(0.0, o.im) - l) <= 10.0 * tol).count();
        let mut shifted = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(a[(i, j)], 0.0));
        for i in 0..n {
            shifted[(i, i)] -= l;
        }
        let sigma = shifted.singular_values();
        let rank_tol = 1e-7 * (1.0 + a.norm());
        let geometric = sigma.iter().filter(|s| **s <= rank_tol).count();
        if geometric < algebraic {
            return Stability::Unstable;
        }
    }
    Stability::Marginal
}

/// |z| through libm (num-complex's `norm` needs std's platform `hypot`).
fn cabs(z: Complex<f64>) -> f64 {
    libm::hypot(z.re, z.im)
}
