//! The matrix sign function by the scaled Newton iteration.
//!
//! `Z <- (Z / c + c Z^-1) / 2` with the determinant scaling `c = |det Z|^(1/n)` (Byers 1987)
//! converges quadratically to `sign(Z)` when Z has no eigenvalue on the imaginary axis. It
//! serves the CARE (sign of the Hamiltonian) and the stable/unstable split before balanced
//! reduction (`(I - sign(A))/2` projects onto the stable invariant subspace). The inversions use
//! faer's blocked LU; nalgebra's unblocked one is several times slower at these sizes.

use faer::linalg::solvers::DenseSolveCore;
use nalgebra::DMatrix;

/// Why the iteration stopped without an answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SignError {
    #[error("an iterate is singular: the matrix has an eigenvalue on (or very near) the imaginary axis")]
    Singular,
    #[error("the sign iteration did not converge in {0} steps")]
    NotConverged(usize),
}

const MAX_STEPS: usize = 100;

/// `sign(z)`.
pub fn sign(z: &DMatrix<f64>) -> Result<DMatrix<f64>, SignError> {
    let n = z.nrows();
    let mut z = faer::Mat::<f64>::from_fn(n, n, |i, j| z[(i, j)]);
    for _ in 0..MAX_STEPS {
        let lu = z.partial_piv_lu();
        let u = lu.U();
        let log_det: f64 = (0..n).map(|i| u[(i, i)].abs().ln()).sum();
        if !log_det.is_finite() {
            return Err(SignError::Singular);
        }
        let inv = lu.inverse();
        let c = (log_det / n as f64).exp();
        let next = faer::Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (z[(i, j)] / c + c * inv[(i, j)]));
        let change = (&next - &z).norm_l2() / next.norm_l2();
        z = next;
        if !change.is_finite() {
            return Err(SignError::Singular);
        }
        if change < 1e-13 {
            return Ok(DMatrix::from_fn(n, n, |i, j| z[(i, j)]));
        }
    }
    Err(SignError::NotConverged(MAX_STEPS))
}

#[cfg(test)]
mod tests {
    #[test]
    fn sign_of_a_diagonalizable_matrix() {
        // A = V diag(-2, 3) V^-1: sign(A) = V diag(-1, 1) V^-1.
        let v = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 1.0, 3.0]);
        let vi = v.clone().try_inverse().unwrap();
        let a = &v * nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-2.0, 3.0])) * &vi;
        let want = &v * nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, 1.0])) * &vi;
        assert!((super::sign(&a).unwrap() - want).norm() < 1e-12);
    }
}
