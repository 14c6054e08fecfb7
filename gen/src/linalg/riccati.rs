//! Algebraic Riccati equations with their checks: the stabilizing solution or a clear refusal.
//!
//! - CARE `A^T X + X A - X G X + Q = 0` (`G = B R^-1 B^T`): the matrix sign function of the
//!   Hamiltonian `H = [[A, -G], [-Q, -A^T]]` with determinant scaling (Roberts 1971; Byers 1987),
//!   the solution from `[W12; W22 + I] X = -[W11 + I; W21]`, then Newton-Kleinman refinement
//!   (each step a Lyapunov solve with the closed-loop matrix) until the residual stops falling.
//! - DARE `X = Q + A^T X (I + G X)^-1 A`: the structure-preserving doubling algorithm (Chu, Fan &
//!   Lin 2005), `W = I + G_k H_k`, `A_{k+1} = A_k W^-1 A_k`, `G_{k+1} = G_k + A_k W^-1 G_k A_k^T`,
//!   `H_{k+1} = H_k + A_k^T H_k W^-1 A_k`, quadratically convergent to X; it needs no Schur form,
//!   so it keeps converging on fast-sampled, lightly damped models whose eigenvalues crowd
//!   the unit circle, where Schur-based solvers lose the ordering.
//!
//! Before solving: Q symmetric positive semidefinite, R positive definite, every unstable or
//! marginal mode of A stabilizable (PBH measure of `(A, G^1/2)` above `STABILIZABLE_TOL`; below
//! it the problem is refused as not or barely stabilizable), no mode on the stability boundary
//! unobservable from `Q^1/2`. The measure is normalized by `sigma_max([A, G^1/2])`, or for a
//! discrete problem by `sigma_max([A - I, G^1/2])`: a fast-sampled A is close to I, and against A
//! itself its slow modes would look unreachable.
//! After: X symmetric, relative residual below `RESIDUAL_TOL`, closed loop stable. Any failed check
//! is an error naming the problem, never a silent matrix.

use super::pbh::Pbh;
use super::sorted_eigenvalues;
use crate::linalg::symmetric_sqrt;
use nalgebra::{Complex, DMatrix};

/// PBH measure (relative) below which a mode counts as not stabilizable / not detectable.
pub const STABILIZABLE_TOL: f64 = 1e-8;
/// Largest accepted relative residual.
pub const RESIDUAL_TOL: f64 = 1e-8;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    #[error("{which} is not symmetric positive {kind} (smallest eigenvalue {value:.3e})")]
    Weight { which: &'static str, kind: &'static str, value: f64 },
    #[error("dimensions do not fit: {0}")]
    Shape(String),
    #[error("the mode at {re:.6e} {im:+.6e}i is {barely}not stabilizable (PBH measure {measure:.1e}, tolerance {STABILIZABLE_TOL:.0e})", barely = if *measure > 0.0 && *measure < STABILIZABLE_TOL { "barely " } else { "" })]
    NotStabilizable { re: f64, im: f64, measure: f64 },
    #[error(
        "the mode at {re:.6e} {im:+.6e}i on the stability boundary is not detectable from the state weight (measure {measure:.1e})"
    )]
    NotDetectable { re: f64, im: f64, measure: f64 },
    #[error("the iteration did not converge ({0})")]
    NotConverged(String),
    #[error("the solution's relative residual {0:.1e} exceeds {RESIDUAL_TOL:.0e}")]
    Residual(f64),
    #[error("the closed loop is not stable (pole {re:.6e} {im:+.6e}i)")]
    Unstable { re: f64, im: f64 },
}

/// A checked solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub x: DMatrix<f64>,
    pub residual: f64,
    /// Eigenvalues of `A - G X` (continuous) or `(I + G X)^-1 A` (discrete).
    pub closed_loop: Vec<Complex<f64>>,
}

fn check_weight(which: &'static str, m: &DMatrix<f64>, definite: bool) -> Result<(), RiccatiError> {
    let asym = (m - m.transpose()).norm();
    let scale = m.norm().max(1e-300);
    let min = if m.nrows() == 0 { 0.0 } else { m.clone().symmetric_eigenvalues().min() };
    let tol = 1e-12 * scale;
    let bad = asym > 1e-10 * scale || if definite { min <= tol } else { min < -tol };
    if bad {
        return Err(RiccatiError::Weight {
            which,
            kind: if definite { "definite" } else { "semidefinite" },
            value: min,
        });
    }
    Ok(())
}

/// `sigma_min([lambda I - A, B]) / sigma_max([A, B])`.
/// Stabilizability of (A, G) and detectability of (A, Q) on the boundary.
fn check_structure(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, discrete: bool) -> Result<(), RiccatiError> {
    let scale = a.norm().max(1.0);
    // Square roots, so that the measures scale like B and C rather than like B B^T and C^T C.
    // Each measure is built the first time a mode needs it (a stable A with no mode on the
    // boundary needs neither).
    let reach = std::cell::OnceCell::new();
    let reach = || reach.get_or_init(|| Pbh::new(a, &symmetric_sqrt(g), discrete));
    let sense = std::cell::OnceCell::new();
    let sense = || sense.get_or_init(|| Pbh::new(&a.transpose(), &symmetric_sqrt(q), discrete));
    for lambda in sorted_eigenvalues(a) {
        let unstable = if discrete { lambda.norm() >= 1.0 - 1e-12 } else { lambda.re >= -1e-12 * scale };
        let boundary = if discrete { (lambda.norm() - 1.0).abs() < 1e-9 } else { lambda.re.abs() < 1e-9 * scale };
        if unstable {
            let measure = reach().measure(lambda);
            if measure < STABILIZABLE_TOL {
                return Err(RiccatiError::NotStabilizable { re: lambda.re, im: lambda.im, measure });
            }
        }
        if boundary {
            let measure = sense().measure(lambda);
            if measure < STABILIZABLE_TOL {
                return Err(RiccatiError::NotDetectable { re: lambda.re, im: lambda.im, measure });
            }
        }
    }
    Ok(())
}

fn care_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> DMatrix<f64> {
    a.transpose() * x + x * a - x * g * x + q
}

/// Relative size of a residual.
fn relative(r: &DMatrix<f64>, a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    r.norm() / (q.norm() + 2.0 * a.norm() * x.norm() + g.norm() * x.norm() * x.norm()).max(1e-300)
}

/// The stabilizing solution of the CARE `A^T X + X A - X G X + Q = 0`.
pub fn care(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<Solution, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n || g.shape() != (n, n) || q.shape() != (n, n) {
        return Err(RiccatiError::Shape(format!("A {:?}, G {:?}, Q {:?}", a.shape(), g.shape(), q.shape())));
    }
    check_weight("Q", q, false)?;
    check_weight("G = B R^-1 B^T", g, false)?;
    check_structure(a, g, q, false)?;
    // Sign function of the Hamiltonian with determinant scaling.
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let z = crate::linalg::sign::sign(&z).map_err(|e| RiccatiError::NotConverged(e.to_string()))?;
    let w11 = z.view((0, 0), (n, n)).into_owned();
    let w12 = z.view((0, n), (n, n)).into_owned();
    let w21 = z.view((n, 0), (n, n)).into_owned();
    let w22 = z.view((n, n), (n, n)).into_owned();
    let mut m = DMatrix::zeros(2 * n, n);
    m.view_mut((0, 0), (n, n)).copy_from(&w12);
    m.view_mut((n, 0), (n, n)).copy_from(&(w22 + DMatrix::identity(n, n)));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w11 + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    // Least squares by the normal equations: the Newton steps below restore full accuracy.
    let mtm = m.transpose() * &m;
    let mut x = match mtm.clone().cholesky() {
        Some(c) => c.solve(&(m.transpose() * &rhs)),
        None => m.clone().svd(true, true).solve(&rhs, 1e-14).map_err(|e| RiccatiError::NotConverged(e.to_string()))?,
    };
    x = (&x + x.transpose()) * 0.5;
    // Newton-Kleinman refinement.
    let mut res = relative(&care_residual(a, g, q, &x), a, g, q, &x);
    for _ in 0..8 {
        if res < 1e-15 {
            break;
        }
        let ac = a - g * &x;
        let r = care_residual(a, g, q, &x);
        let Ok(delta) = crate::linalg::lyapunov::continuous(&ac.transpose(), &r) else { break };
        let candidate = &x + delta;
        let candidate = (&candidate + candidate.transpose()) * 0.5;
        let cres = relative(&care_residual(a, g, q, &candidate), a, g, q, &candidate);
        if cres >= res {
            break;
        }
        x = candidate;
        res = cres;
    }
    let closed = a - g * &x;
    checked(x, res, &closed, false)
}

/// Applies the after-solve checks: residual, symmetry (already enforced), closed-loop stability.
fn checked(x: DMatrix<f64>, residual: f64, closed: &DMatrix<f64>, discrete: bool) -> Result<Solution, RiccatiError> {
    if residual.is_nan() || residual > RESIDUAL_TOL {
        return Err(RiccatiError::Residual(residual));
    }
    let closed_loop = sorted_eigenvalues(closed);
    if let Some(p) = closed_loop.iter().find(|p| if discrete { p.norm() >= 1.0 } else { p.re >= 0.0 }) {
        return Err(RiccatiError::Unstable { re: p.re, im: p.im });
    }
    Ok(Solution { x, residual, closed_loop })
}

fn dare_residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let w = DMatrix::identity(n, n) + g * x;
    let inv_a = w.lu().solve(a)?;
    Some(q + a.transpose() * x * inv_a - x)
}

/// The stabilizing solution of the DARE `X = Q + A^T X (I + G X)^-1 A`.
pub fn dare(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<Solution, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n || g.shape() != (n, n) || q.shape() != (n, n) {
        return Err(RiccatiError::Shape(format!("A {:?}, G {:?}, Q {:?}", a.shape(), g.shape(), q.shape())));
    }
    check_weight("Q", q, false)?;
    check_weight("G = B R^-1 B^T", g, false)?;
    check_structure(a, g, q, true)?;
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), q.clone());
    let mut converged = false;
    for _ in 0..200 {
        let w = DMatrix::identity(n, n) + &gk * &hk;
        let lu = w.lu();
        let w_a = lu.solve(&ak).ok_or_else(|| RiccatiError::NotConverged("I + G H is singular".into()))?;
        let w_g = lu.solve(&gk).ok_or_else(|| RiccatiError::NotConverged("I + G H is singular".into()))?;
        let h_next = &hk + ak.transpose() * &hk * &w_a;
        let g_next = &gk + &ak * &w_g * ak.transpose();
        let a_next = &ak * &w_a;
        let change = (&h_next - &hk).norm() / h_next.norm().max(1e-300);
        hk = (&h_next + h_next.transpose()) * 0.5;
        gk = (&g_next + g_next.transpose()) * 0.5;
        ak = a_next;
        if change < 1e-15 || ak.norm() < 1e-300 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(RiccatiError::NotConverged("structure-preserving doubling".into()));
    }
    let x = hk;
    let r = dare_residual(a, g, q, &x).ok_or_else(|| RiccatiError::NotConverged("I + G X is singular".into()))?;
    let res = r.norm() / (q.norm() + x.norm() + a.norm() * a.norm() * x.norm()).max(1e-300);
    let closed = (DMatrix::identity(n, n) + g * &x)
        .lu()
        .solve(a)
        .ok_or_else(|| RiccatiError::NotConverged("I + G X is singular".into()))?;
    checked(x, res, &closed, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    fn close(a: &DMatrix<f64>, want: &[f64], tol: f64) {
        for (g, w) in a.iter().zip(DMatrix::from_row_slice(a.nrows(), a.ncols(), want).iter()) {
            assert!((g - w).abs() <= tol * w.abs().max(1.0), "{a}");
        }
    }

    #[test]
    fn slicot_sb02md_care() {
        // A = [[0, 1], [0, 0]], G = [[0, 0], [0, 1]], Q = [[1, 0], [0, 2]]: X = [[2, 1], [1, 2]].
        let s = care(&m(2, 2, &[0.0, 1.0, 0.0, 0.0]), &m(2, 2, &[0.0, 0.0, 0.0, 1.0]), &m(2, 2, &[1.0, 0.0, 0.0, 2.0]))
            .unwrap();
        close(&s.x, &[2.0, 1.0, 1.0, 2.0], 1e-12);
        // The closed loop has a defective double pole at -1.
        for p in &s.closed_loop {
            assert!((p.re + 1.0).abs() < 1e-7 && p.im.abs() < 1e-7, "{p}");
        }
    }

    #[test]
    fn refuses_not_and_barely_stabilizable_problems() {
        // Mode +1 not reached by the input.
        let a = m(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let q = DMatrix::identity(2, 2);
        let e = care(&a, &m(2, 2, &[0.0, 0.0, 0.0, 1.0]), &q).unwrap_err();
        assert!(matches!(e, RiccatiError::NotStabilizable { .. }), "{e}");
        assert!(e.to_string().contains("not stabilizable") && !e.to_string().contains("barely"), "{e}");
        // Reached with a gain of 1e-10: barely, refused.
        let b = m(2, 1, &[1e-10, 1.0]);
        let e = care(&a, &(&b * b.transpose()), &q).unwrap_err();
        assert!(e.to_string().contains("barely not stabilizable"), "{e}");
        let e = dare(&m(2, 2, &[1.5, 0.0, 0.0, 0.5]), &(&b * b.transpose()), &q).unwrap_err();
        assert!(e.to_string().contains("barely"), "{e}");
        // An indefinite weight.
        let e = care(&m(1, 1, &[-1.0]), &m(1, 1, &[1.0]), &m(1, 1, &[-1.0])).unwrap_err();
        assert!(e.to_string().contains("Q is not symmetric positive semidefinite"), "{e}");
    }

    #[test]
    fn refuses_a_boundary_mode_the_weight_does_not_see() {
        // An integrator (s = 0; z = 1 sampled) that Q does not weight: no stabilizing solution
        // exists, whatever the input does.
        let g = DMatrix::identity(2, 2);
        let q = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let e = care(&m(2, 2, &[0.0, 0.0, 0.0, -1.0]), &g, &q).unwrap_err();
        assert!(matches!(e, RiccatiError::NotDetectable { re, im, .. } if re.abs() < 1e-12 && im == 0.0), "{e}");
        assert!(e.to_string().contains("on the stability boundary is not detectable"), "{e}");
        let e = dare(&m(2, 2, &[1.0, 0.0, 0.0, 0.5]), &g, &q).unwrap_err();
        assert!(matches!(e, RiccatiError::NotDetectable { re, .. } if (re - 1.0).abs() < 1e-12), "{e}");
        // Weighted, the same integrator is solved.
        assert!(care(&m(2, 2, &[0.0, 0.0, 0.0, -1.0]), &g, &DMatrix::identity(2, 2)).is_ok());
    }
}
