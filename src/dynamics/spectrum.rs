//! Eigenvalues and singular values that give up instead of looping. nalgebra's plain
//! `complex_eigenvalues` and `singular_values` iterate without a limit, and on a matrix with an
//! infinite or NaN entry (a parameter of 1e-320 makes one) they never converge: that froze the
//! app. These refuse non-finite matrices and stop after a bounded number of iterations.

use nalgebra::{Complex, DMatrix, SMatrix, SVD, Schur};

/// Far more than any matrix here needs (a handful per eigenvalue).
const MAX_ITERATIONS: usize = 10_000;

/// The eigenvalues of a square matrix, or `None` if it is not finite or the iteration did not
/// converge. Fixed-size arithmetic up to six states (the LQR design runs on every slider drag).
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eps = f64::EPSILON;
    macro_rules! fixed {
        ($n:literal) => {
            Schur::try_new(SMatrix::<f64, $n, $n>::from_fn(|i, j| m[(i, j)]), eps, MAX_ITERATIONS)
                .map(|s| s.complex_eigenvalues().iter().copied().collect())
        };
    }
    let values: Option<Vec<Complex<f64>>> = match m.nrows() {
        0 => Some(Vec::new()),
        1 => fixed!(1),
        2 => fixed!(2),
        3 => fixed!(3),
        4 => fixed!(4),
        5 => fixed!(5),
        6 => fixed!(6),
        _ => Schur::try_new(m.clone(), eps, MAX_ITERATIONS)
            .map(|s| s.complex_eigenvalues().iter().copied().collect()),
    };
    values.filter(|v| v.iter().all(|l| l.re.is_finite() && l.im.is_finite()))
}

/// The singular values of a complex matrix, or `None` if it is not finite or the iteration did
/// not converge.
pub fn singular_values(m: &DMatrix<Complex<f64>>) -> Option<Vec<f64>> {
    if !m.iter().all(|v| v.re.is_finite() && v.im.is_finite()) {
        return None;
    }
    SVD::try_new(m.clone(), false, false, f64::EPSILON, MAX_ITERATIONS)
        .map(|svd| svd.singular_values.iter().copied().collect())
}
