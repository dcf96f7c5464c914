//! Continuous-time LQR: the stabilizing solution `P` of the algebraic Riccati equation
//! `A'P + PA - P B R^-1 B' P + Q = 0` and the gain `K = R^-1 B' P`.
//!
//! Method: the matrix sign function of the Hamiltonian (Newton's iteration with determinant
//! scaling; Roberts 1971, Byers 1987) gives its stable invariant subspace, and from it `P`; then
//! Newton–Kleinman steps (each a Lyapunov solve) polish `P` where the residual is still
//! visible. Up to six states, in fixed-size matrices (it runs on every slider drag).
//! Decompositions (LU, SVD, eigenvalues) come from nalgebra.

use nalgebra::{Complex, Const, DMatrix, DVector, DimMin, SMatrix, SVD};

use super::error::{Error, Result};
use super::format::{fmt_complex, fmt_num};
use super::quantity::Quantity;
use super::spectrum::{eigenvalues, singular_values};

/// An LQR design.
#[derive(Clone, Debug)]
pub struct LqrDesign {
    /// Gain `K` (one row per input).
    pub k: DMatrix<f64>,
    /// Stabilizing Riccati solution `P` (symmetric, positive semidefinite).
    pub p: DMatrix<f64>,
    /// Eigenvalues of `A - B K`.
    pub closed_loop: Vec<Complex<f64>>,
    /// Relative Riccati residual `||A'P + PA - PBR^-1B'P + Q||_F / (||Q||_F + ||A'P||_F)`.
    pub residual: f64,
}

/// `A'P + PA - P B R^-1 B' P + Q`.
pub fn riccati_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r_inv: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let at_p = a.transpose() * p;
    let pb = p * b;
    &at_p + at_p.transpose() - &pb * r_inv * pb.transpose() + q
}

fn relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r_inv: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let scale = q.norm() + (a.transpose() * p).norm();
    riccati_residual(a, b, q, r_inv, p).norm() / scale.max(f64::MIN_POSITIVE)
}

/// Most states the Riccati solver takes; the four systems have at most six.
pub const MAX_STATES: usize = 6;

/// Matrix sign function by the scaled Newton iteration `Z <- (c Z + (c Z)^-1) / 2`.
/// `None` if an iterate is singular or it does not converge: then the matrix has eigenvalues on
/// (or numerically at) the imaginary axis. Fixed-size: no allocation, unrolled by the compiler.
fn matrix_sign<const H: usize>(h: &SMatrix<f64, H, H>) -> Option<SMatrix<f64, H, H>>
where
    Const<H>: DimMin<Const<H>, Output = Const<H>>,
{
    let n = H as f64;
    let mut z = *h;
    for iteration in 0..100 {
        let lu = z.lu();
        let det = lu.determinant();
        let inverse = lu.try_inverse()?;
        // Determinant scaling speeds the early iterations; near convergence it is 1 anyway.
        let c = if iteration < 20 && det.is_normal() { libm::pow(det.abs(), -1.0 / n) } else { 1.0 };
        let next = (z * c + inverse / c) * 0.5;
        let change = (next - z).norm();
        let size = next.norm();
        z = next;
        if !size.is_finite() {
            return None;
        }
        // Newton converges quadratically: once a step changes Z by 1e-9 of its size, the new
        // iterate is within about 1e-18 of the sign (times a condition number), so stop here
        // rather than pay for one more step that only confirms it.
        if change <= 1e-9 * size {
            return Some(z);
        }
    }
    None
}

/// The stabilizing Riccati solution from the stable invariant subspace of the `H = 2N`
/// Hamiltonian, in fixed-size matrices.
fn subspace_solution_fixed<const N: usize, const H: usize>(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &[f64],
) -> Option<DMatrix<f64>>
where
    Const<H>: DimMin<Const<H>, Output = Const<H>>,
    Const<H>: DimMin<Const<N>, Output = Const<N>>,
{
    let mut h = SMatrix::<f64, H, H>::zeros();
    for i in 0..N {
        for j in 0..N {
            h[(i, j)] = a[(i, j)];
            h[(i, N + j)] = -g[(i, j)];
            h[(N + i, N + j)] = -a[(j, i)];
        }
        h[(N + i, i)] = -q[i];
    }
    let w = matrix_sign(&h)?;
    // The stable subspace is the null space of W + I, spanned by [I; P]:
    // [W12; W22 + I] P = -[W11 + I; W21], solved in the least-squares sense through QR.
    let mut lhs = SMatrix::<f64, H, N>::zeros();
    let mut rhs = SMatrix::<f64, H, N>::zeros();
    for i in 0..N {
        for j in 0..N {
            let eye = if i == j { 1.0 } else { 0.0 };
            lhs[(i, j)] = w[(i, N + j)];
            lhs[(N + i, j)] = w[(N + i, N + j)] + eye;
            rhs[(i, j)] = -(w[(i, j)] + eye);
            rhs[(N + i, j)] = -w[(N + i, j)];
        }
    }
    let qr = lhs.qr();
    let p = qr.r().solve_upper_triangular(&(qr.q().transpose() * rhs))?;
    let p = DMatrix::from_fn(N, N, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]));
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// The stabilizing Riccati solution for `n <= MAX_STATES` states.
fn subspace_solution(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &[f64]) -> Option<DMatrix<f64>> {
    match a.nrows() {
        1 => subspace_solution_fixed::<1, 2>(a, g, q),
        2 => subspace_solution_fixed::<2, 4>(a, g, q),
        3 => subspace_solution_fixed::<3, 6>(a, g, q),
        4 => subspace_solution_fixed::<4, 8>(a, g, q),
        5 => subspace_solution_fixed::<5, 10>(a, g, q),
        6 => subspace_solution_fixed::<6, 12>(a, g, q),
        _ => None,
    }
}

/// Solves the Lyapunov equation `F' X + X F + C = 0` for `X` through its Kronecker form
/// (n <= 6 here, so the n^2 x n^2 LU is small).
pub(crate) fn lyapunov(f: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let ft = f.transpose();
    // Column-major vec: vec(F'X) = (I ⊗ F') vec X, vec(XF) = (F' ⊗ I) vec X.
    let big = eye.kronecker(&ft) + ft.kronecker(&eye);
    let rhs = DVector::from_iterator(n * n, c.iter().map(|v| -v));
    let x = big.lu().solve(&rhs)?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    Some((&x + x.transpose()) * 0.5)
}

/// The stabilizing solution of the CARE for diagonal weights `q` (>= 0) and `r` (> 0), which
/// the caller has validated. Fails when no stabilizing solution exists, naming the cause, with
/// the states by their names in `coordinates` (by number where it is empty).
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &[f64],
    r: &[f64],
    coordinates: &[Quantity],
) -> Result<LqrDesign> {
    let n = a.nrows();
    let m = b.ncols();
    if m == 0 {
        return Err(Error::Unsupported("LQR needs at least one input".into()));
    }
    if n > MAX_STATES {
        return Err(Error::Unsupported(format!("LQR here handles at most {MAX_STATES} states, got {n}")));
    }
    let q_mat = DMatrix::from_diagonal(&DVector::from_column_slice(q));
    let r_inv = DMatrix::from_diagonal(&DVector::from_iterator(m, r.iter().map(|v| 1.0 / v)));
    let g = b * &r_inv * b.transpose();
    let no_solution = || no_stabilizing_solution(a, b, q, r, coordinates);
    let mut p = subspace_solution(a, &g, q).ok_or_else(no_solution)?;

    // Newton–Kleinman polish: each step solves (A - BK)'P + P(A - BK) + Q + K'RK = 0.
    let r_mat = DMatrix::from_diagonal(&DVector::from_column_slice(r));
    let mut residual = relative_residual(a, b, &q_mat, &r_inv, &p);
    for _ in 0..4 {
        // Polish only where the subspace solve left a visible residual.
        if residual < 1e-12 {
            break;
        }
        let k = &r_inv * b.transpose() * &p;
        let closed = a - b * &k;
        let c = &q_mat + k.transpose() * &r_mat * &k;
        let Some(candidate) = lyapunov(&closed, &c) else { break };
        let candidate_residual = relative_residual(a, b, &q_mat, &r_inv, &candidate);
        // A NaN residual counts as no improvement.
        if candidate_residual.is_nan() || candidate_residual >= residual {
            break;
        }
        p = candidate;
        residual = candidate_residual;
    }

    let k = &r_inv * b.transpose() * &p;
    let Some(closed_loop) = eigenvalues(&(a - b * &k)) else { return Err(no_solution()) };
    if closed_loop.iter().any(|l| l.re >= 0.0) || residual.is_nan() || residual > 1e-6 {
        return Err(no_solution());
    }
    Ok(LqrDesign { k, p, closed_loop, residual })
}

/// Explains why no stabilizing Riccati solution exists (or none was found to accuracy).
fn no_stabilizing_solution(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &[f64],
    r: &[f64],
    coordinates: &[Quantity],
) -> Error {
    // (A mode that decays, if slowly against the model's fastest, is no obstacle: only those
    // on or right of the axis, up to rounding in the mode's own size.)
    let unreachable = uncontrollable_modes(a, b, true);
    if let Some(l) = unreachable.iter().find(|l| l.re >= -1e-9 * libm::hypot(l.re, l.im).max(1.0)) {
        return Error::Control(format!(
            "(A, B) is not stabilizable: the mode with eigenvalue {} is not reachable from the \
             inputs and is not stable, so no controller can stabilize it",
            fmt_complex(l.re, l.im, 6)
        ));
    }
    let hidden = unweighted_modes(a, q);
    if !hidden.is_empty() {
        let scale = a.norm() + 1.0;
        return Error::Control(format!(
            "no stabilizing LQR solution: {}",
            unweighted_text(&hidden, coordinates, scale)
        ));
    }
    // Every mode that does not decay weighted and reachable: a solution exists, and the
    // Riccati solve lost it to rounding: a mode the inputs barely reach (parameters that all
    // but decouple it: the solution is huge), or weights far apart.
    let scale = a.norm() + b.norm() + 1.0;
    let barely = eigenvalues(a)
        .unwrap_or_default()
        .into_iter()
        .filter(|l| l.re >= -1e-9 * scale)
        .filter_map(|l| pbh_margin(a, b, l).map(|margin| (l, margin / (scale + libm::hypot(l.re, l.im)))))
        .filter(|(_, margin)| *margin <= BARELY_REACHABLE)
        .min_by(|x, y| x.1.total_cmp(&y.1));
    if let Some((l, margin)) = barely {
        return Error::Control(format!(
            "no stabilizing LQR solution found to accuracy: the inputs barely reach the mode with \
             eigenvalue {} (the PBH test's margin is {} of the model's scale), so with these \
             parameters the plant is all but uncontrollable and the Riccati solution too large to \
             compute; change the parameters that decouple that mode from the inputs",
            fmt_complex(l.re, l.im, 6),
            super::format::fmt_short(margin, 2)
        ));
    }
    let weights = q.iter().chain(r);
    let largest = weights.clone().fold(0.0, |m: f64, w| m.max(*w));
    let smallest = weights.fold(f64::INFINITY, |m: f64, w| m.min(*w));
    Error::Control(format!(
        "no stabilizing LQR solution found to accuracy: the Riccati equation lost it to rounding \
         (the weights of Q and R span {} to {}, together with the model's own scales); bring Q \
         and R closer together",
        fmt_num(smallest),
        fmt_num(largest)
    ))
}

/// Below this PBH margin (the smallest singular value of `[A - l I, B]`, relative to the
/// model's scale) a mode counts as barely reachable: a Riccati solution exists but is beyond
/// what double precision computes.
const BARELY_REACHABLE: f64 = 1e-6;

/// The smallest singular value of `[A - l I, B]` (zero where the inputs cannot reach the mode
/// `l`), where it can be computed.
fn pbh_margin(a: &DMatrix<f64>, b: &DMatrix<f64>, l: Complex<f64>) -> Option<f64> {
    let n = a.nrows();
    let m = b.ncols();
    let mut pbh = DMatrix::<Complex<f64>>::zeros(n, n + m);
    for i in 0..n {
        for j in 0..n {
            pbh[(i, j)] = Complex::new(a[(i, j)], 0.0);
        }
        pbh[(i, i)] -= l;
        for j in 0..m {
            pbh[(i, n + j)] = Complex::new(b[(i, j)], 0.0);
        }
    }
    singular_values(&pbh).map(|sigma| sigma.iter().copied().fold(f64::INFINITY, f64::min))
}

/// Eigenvalues `l` of `A` for which `[A - l I, B]` loses rank (PBH test), optionally only those
/// with `Re l >= 0`.
pub fn uncontrollable_modes(a: &DMatrix<f64>, b: &DMatrix<f64>, only_unstable: bool) -> Vec<Complex<f64>> {
    let scale = a.norm() + b.norm() + 1.0;
    let mut out = Vec::new();
    // Modes that cannot be computed cannot be named either.
    for l in eigenvalues(a).unwrap_or_default() {
        if only_unstable && l.re < -1e-9 * scale {
            continue;
        }
        let Some(smallest) = pbh_margin(a, b, l) else { continue };
        if smallest <= 1e-10 * (scale + libm::hypot(l.re, l.im)) {
            out.push(l);
        }
    }
    out
}

/// A mode the outputs cannot see: its eigenvalue and the coordinate that dominates it.
#[derive(Clone, Debug, PartialEq)]
pub struct HiddenMode {
    pub eigenvalue: Complex<f64>,
    /// Index of the coordinate with the largest share of the mode's eigenvector.
    pub coordinate: usize,
}

/// The modes of `A` that `y = C x` does not see (PBH test on `[A - l I; C]`), each with the
/// coordinate that dominates it (from the null vector of the PBH matrix).
pub fn unobservable_modes(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Vec<HiddenMode> {
    let (n, p) = (a.nrows(), c.nrows());
    let mut out = Vec::new();
    let at = a.transpose();
    let ct = c.transpose();
    // The same rank test as for controllability, on the dual pair (A', C').
    for l in uncontrollable_modes(&at, &ct, false) {
        let mut pbh = DMatrix::<Complex<f64>>::zeros(n + p, n);
        for i in 0..n {
            for j in 0..n {
                pbh[(i, j)] = Complex::new(a[(i, j)], 0.0);
            }
            pbh[(i, i)] -= l;
        }
        for i in 0..p {
            for j in 0..n {
                pbh[(n + i, j)] = Complex::new(c[(i, j)], 0.0);
            }
        }
        let coordinate = SVD::try_new(pbh, false, true, f64::EPSILON, 10_000)
            .and_then(|svd| {
                let sigma = &svd.singular_values;
                let smallest = (0..sigma.len()).min_by(|&x, &y| sigma[x].total_cmp(&sigma[y]))?;
                let v_t = svd.v_t?;
                let size = |j: usize| libm::hypot(v_t[(smallest, j)].re, v_t[(smallest, j)].im);
                (0..n).max_by(|&x, &y| size(x).total_cmp(&size(y)))
            })
            .unwrap_or(0);
        out.push(HiddenMode { eigenvalue: l, coordinate });
    }
    out
}

/// The measurement matrix that picks coordinates `measured` out of `n`.
pub fn selection(n: usize, measured: &[usize]) -> DMatrix<f64> {
    let mut c = DMatrix::zeros(measured.len(), n);
    for (row, &i) in measured.iter().enumerate() {
        c[(row, i)] = 1.0;
    }
    c
}

/// The modes that `Q` leaves unweighted and that do not decay by themselves: those of `A` that
/// the weighted states do not see (the pair `(A, Q^(1/2))` is not detectable), with `Re l >= 0`
/// up to rounding. Then no weights R and no sample rate give a stabilizing solution: the cost
/// does not grow with such a mode, so the optimal input leaves it alone.
pub fn unweighted_modes(a: &DMatrix<f64>, q: &[f64]) -> Vec<HiddenMode> {
    let weighted: Vec<usize> = (0..q.len()).filter(|&i| q[i] > 0.0).collect();
    undetectable_modes(a, &weighted)
}

/// The modes of `A` that the coordinates `seen` do not see and that do not decay by
/// themselves (`Re l >= 0` up to rounding): what no observer measuring only those, and no
/// cost weighting only those, can deal with.
pub fn undetectable_modes(a: &DMatrix<f64>, seen: &[usize]) -> Vec<HiddenMode> {
    let scale = a.norm() + 1.0;
    let mut hidden = unobservable_modes(a, &selection(a.nrows(), seen));
    hidden.retain(|h| h.eigenvalue.re >= -1e-9 * scale);
    hidden
}

/// "the mode with eigenvalue 0 (mostly 'x')": a mode by its eigenvalue and the state that
/// dominates it, by name where `coordinates` has names. `scale` is the size of `A` (its norm
/// plus one): a multiple eigenvalue at 0 (a position and its rate, unweighted) comes out of
/// the solver split by about the square root of rounding, 1e-7 of it, and reads as 0.
pub(crate) fn mode_text(hidden: &HiddenMode, coordinates: &[Quantity], scale: f64) -> String {
    let snap = |v: f64| if v.abs() <= 1e-6 * scale { 0.0 } else { v };
    let (re, im) = (snap(hidden.eigenvalue.re), snap(hidden.eigenvalue.im));
    let value = if re == 0.0 && im == 0.0 { "0".to_string() } else { fmt_complex(re, im, 6) };
    format!("the mode with eigenvalue {value} (mostly {})", state_name(hidden.coordinate, coordinates))
}

/// "'x'", or "state #1" without names.
fn state_name(i: usize, coordinates: &[Quantity]) -> String {
    coordinates.get(i).map_or_else(|| format!("state #{}", i + 1), |c| format!("'{}'", c.name))
}

/// Why `Q` admits no stabilizing solution: "Q leaves ... unweighted, ...; give 'x' a positive
/// weight". A hidden mode's dominant state has weight zero (the weighted states are zero on
/// the mode's eigenvector).
pub(crate) fn unweighted_text(hidden: &[HiddenMode], coordinates: &[Quantity], scale: f64) -> String {
    let mut modes: Vec<String> = hidden.iter().map(|h| mode_text(h, coordinates, scale)).collect();
    modes.dedup();
    let mut states: Vec<usize> = hidden.iter().map(|h| h.coordinate).collect();
    states.sort_unstable();
    states.dedup();
    let names: Vec<String> = states.iter().map(|&i| state_name(i, coordinates)).collect();
    let (verb, itself) = if modes.len() == 1 { ("it does", "itself") } else { ("they do", "themselves") };
    format!(
        "Q leaves {} unweighted, and {verb} not decay by {itself}; give {} a positive weight",
        modes.join(" and "),
        names.join(" and ")
    )
}

#[cfg(test)]
mod tests {
    use nalgebra::dmatrix;

    use super::no_stabilizing_solution;

    /// Where every state is weighted and the system is stabilizable a solution exists: a solve
    /// that failed there lost it to rounding, and the message says so (not that some mode went
    /// unweighted, at "states none"); a decaying mode the inputs cannot reach is no obstacle.
    #[test]
    fn a_failed_solve_of_a_solvable_problem_blames_rounding() {
        let a = dmatrix![0.0, 1.0; 0.0, 0.0];
        let b = dmatrix![0.0; 1.0];
        let msg = no_stabilizing_solution(&a, &b, &[1e-10, 1.0], &[1e10], &[]).to_string();
        assert!(msg.contains("rounding") && msg.contains("1e-10 to 1e10"), "{msg}");
        assert!(!msg.contains("unweighted"), "{msg}");
        // An unreachable mode at -5 (lightly damped against 1414 rad/s, but decaying).
        let a = dmatrix![0.0, 1.0, 0.0; 0.0, 0.0, 0.0; 0.0, 0.0, -5.0];
        let b = dmatrix![0.0; 1.0; 0.0];
        let msg = no_stabilizing_solution(&a, &b, &[1.0, 1.0, 1.0], &[1.0], &[]).to_string();
        assert!(msg.contains("rounding") && !msg.contains("not stabilizable"), "{msg}");
        // One that does not decay is named.
        let a = dmatrix![0.0, 1.0, 0.0; 0.0, 0.0, 0.0; 0.0, 0.0, 0.5];
        let msg = no_stabilizing_solution(&a, &b, &[1.0, 1.0, 1.0], &[1.0], &[]).to_string();
        assert!(msg.contains("not stabilizable") && msg.contains("0.5"), "{msg}");
        // And a marginal mode left unweighted.
        let a = dmatrix![0.0, 1.0; 0.0, 0.0];
        let b = dmatrix![0.0; 1.0];
        let msg = no_stabilizing_solution(&a, &b, &[0.0, 1.0], &[1.0], &[]).to_string();
        assert!(msg.contains("unweighted") && msg.contains("eigenvalue 0 (mostly state #1)"), "{msg}");
    }

    /// A mode the inputs barely reach is named as the cause, not the weights (the robot's own
    /// case, a feather of a body, is in `tests/lqr.rs`).
    #[test]
    fn a_barely_reachable_mode_is_blamed_not_the_weights() {
        let a = dmatrix![1.0, 0.0; 0.0, -1.0];
        let b = dmatrix![1e-9; 1.0];
        let msg = no_stabilizing_solution(&a, &b, &[1.0, 1.0], &[1.0], &[]).to_string();
        assert!(msg.contains("barely reach") && msg.contains("eigenvalue 1"), "{msg}");
        assert!(!msg.contains("closer together"), "{msg}");
    }
}
