//! Lyapunov equations `A X + X A^T + Q = 0` (continuous) and `A X A^T - X + Q = 0` (discrete).
//!
//! Continuous: in modal form when A's eigenvectors are well conditioned (checked by the
//! residual), otherwise Bartels-Stewart (Comm. ACM 15, 1972) on the complex Schur form `A = U T U^H`:
//! the equation becomes `T Y + Y T^H = -U^H Q U` with T upper triangular, so the columns of Y
//! come from the last one backwards, each by one triangular back substitution: O(n^3) in all. Discrete: the Smith doubling iteration `X <- X + A_k X A_k^T`,
//! `A_k <- A_k^2`, which converges quadratically when every eigenvalue is inside the unit circle.
//! Both refuse an unstable A and check the residual of what they return.

use nalgebra::{Complex, DMatrix};

/// Why a Lyapunov solve was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LyapunovError {
    #[error("A is not stable (eigenvalue {0:.6e} + {1:.6e} i): the Gramian does not exist")]
    Unstable(f64, f64),
    #[error("the Lyapunov solve left a relative residual of {0:.1e}")]
    Residual(f64),
}

fn check_stable(a: &DMatrix<f64>, discrete: bool) -> Result<(), LyapunovError> {
    for p in super::sorted_eigenvalues(a) {
        let unstable = if discrete { p.norm() >= 1.0 } else { p.re >= 0.0 };
        if unstable {
            return Err(LyapunovError::Unstable(p.re, p.im));
        }
    }
    Ok(())
}

fn norm(m: &DMatrix<f64>) -> f64 {
    m.norm()
}

/// Solves `A X + X A^T + Q = 0` for stable A.
pub fn continuous(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LyapunovError> {
    check_stable(a, false)?;
    if let Some(x) = continuous_modal(a, q) {
        return Ok(x);
    }
    continuous_schur(a, q)
}

/// The modal solution `X = V Y V^H`, `Y_ij = -(W Q W^H)_ij / (lambda_i + conj(lambda_j))` with
/// `A = V diag(lambda) W`, `W = V^-1` (faer's eigendecomposition and products): O(n^3) with
/// blocked kernels. Accepted only when its residual passes; a defective or badly conditioned
/// eigenvector basis falls through to the Schur method.
fn continuous_modal(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    use faer::linalg::solvers::DenseSolveCore;
    let n = a.nrows();
    if n == 0 {
        return None;
    }
    let fa = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let eig = fa.eigen().ok()?;
    let v = eig.U().to_owned();
    let lambda = eig.S().column_vector().to_owned();
    let w = v.partial_piv_lu().inverse();
    let fq = faer::Mat::<faer::c64>::from_fn(n, n, |i, j| faer::c64::new(q[(i, j)], 0.0));
    let ct = &w * &fq * w.adjoint();
    let y = faer::Mat::<faer::c64>::from_fn(n, n, |i, j| -ct[(i, j)] / (lambda[i] + lambda[j].conj()));
    let x = &v * &y * v.adjoint();
    let x = DMatrix::from_fn(n, n, |i, j| 0.5 * (x[(i, j)].re + x[(j, i)].re));
    if !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    let residual = norm(&(a * &x + &x * a.transpose() + q)) / (norm(q) + 2.0 * norm(a) * norm(&x)).max(1e-300);
    (residual <= 1e-12).then_some(x)
}

/// Bartels-Stewart on the complex Schur form (see the module doc).
fn continuous_schur(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LyapunovError> {
    let n = a.nrows();
    let ac = a.map(|v| Complex::new(v, 0.0));
    let (u, t) = nalgebra::linalg::Schur::new(ac).unpack();
    let c = -(u.adjoint() * q.map(|v| Complex::new(v, 0.0)) * &u);
    // T Y + Y T^H = C with T upper triangular: column j from the last,
    // (T + conj(T_jj) I) y_j = c_j - sum_{k>j} conj(T_jk) y_k, by back substitution.
    let mut y = DMatrix::<Complex<f64>>::zeros(n, n);
    let mut rhs = vec![Complex::new(0.0, 0.0); n];
    for j in (0..n).rev() {
        for i in 0..n {
            let mut r = c[(i, j)];
            for k in j + 1..n {
                r -= y[(i, k)] * t[(j, k)].conj();
            }
            rhs[i] = r;
        }
        let shift = t[(j, j)].conj();
        for i in (0..n).rev() {
            let mut r = rhs[i];
            for k in i + 1..n {
                r -= t[(i, k)] * y[(k, j)];
            }
            let d = t[(i, i)] + shift;
            if d.norm() == 0.0 {
                return Err(LyapunovError::Residual(f64::INFINITY));
            }
            y[(i, j)] = r / d;
        }
    }
    let xc = &u * y * u.adjoint();
    let x = xc.map(|v| v.re);
    let x = (&x + x.transpose()) * 0.5;
    let residual = norm(&(a * &x + &x * a.transpose() + q)) / (norm(q) + 2.0 * norm(a) * norm(&x)).max(1e-300);
    if residual > 1e-10 {
        return Err(LyapunovError::Residual(residual));
    }
    Ok(x)
}

/// Solves `A X A^T - X + Q = 0` for A with every eigenvalue inside the unit circle.
pub fn discrete(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LyapunovError> {
    check_stable(a, true)?;
    let mut x = q.clone();
    let mut ak = a.clone();
    for _ in 0..64 {
        let next = &x + &ak * &x * ak.transpose();
        let change = norm(&(&next - &x)) / norm(&next).max(1e-300);
        x = next;
        ak = &ak * &ak;
        if change < 1e-16 {
            break;
        }
    }
    let x = (&x + x.transpose()) * 0.5;
    let residual = norm(&(a * &x * a.transpose() - &x + q)) / (norm(q) + norm(&x)).max(1e-300);
    if residual > 1e-10 {
        return Err(LyapunovError::Residual(residual));
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_control_gramians() {
        // python-control test suite: A = [[1, -2], [3, -4]], B = [[5, 6], [7, 8]], C = [[4, 5], [6, 7]]:
        // Wc = [[18.5, 24.5], [24.5, 32.5]], Wo = [[257.5, -94.5], [-94.5, 56.5]].
        let a = DMatrix::from_row_slice(2, 2, &[1.0, -2.0, 3.0, -4.0]);
        let b = DMatrix::from_row_slice(2, 2, &[5.0, 6.0, 7.0, 8.0]);
        let c = DMatrix::from_row_slice(2, 2, &[4.0, 5.0, 6.0, 7.0]);
        let wc = continuous(&a, &(&b * b.transpose())).unwrap();
        let wo = continuous(&a.transpose(), &(c.transpose() * &c)).unwrap();
        for (g, w) in wc.iter().zip([18.5, 24.5, 24.5, 32.5]) {
            assert!((g - w).abs() < 1e-10, "{wc}");
        }
        for (g, w) in wo.iter().zip([257.5, -94.5, -94.5, 56.5]) {
            assert!((g - w).abs() < 1e-9, "{wo}");
        }
    }

    #[test]
    fn slicot_sb03od_hammarling_case() {
        // SLICOT SB03OD example: A^T X + X A = -B^T B with X = [[1,3,2,-1],[3,10,5,-2],[2,5,6,-5],[-1,-2,-5,7]].
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[-1.0, 37.0, -12.0, -12.0, -1.0, -10.0, 0.0, 4.0, 2.0, -4.0, 7.0, -6.0, 2.0, 2.0, 7.0, -9.0],
        );
        let b = DMatrix::from_row_slice(
            5,
            4,
            &[
                1.0, 2.5, 1.0, 3.5, 0.0, 1.0, 0.0, 1.0, -1.0, -2.5, -1.0, -1.5, 1.0, 2.5, 4.0, -5.5, -1.0, -2.5, -4.0,
                3.5,
            ],
        );
        let x = continuous(&a.transpose(), &(b.transpose() * &b)).unwrap();
        let want = [1.0, 3.0, 2.0, -1.0, 3.0, 10.0, 5.0, -2.0, 2.0, 5.0, 6.0, -5.0, -1.0, -2.0, -5.0, 7.0];
        for (g, w) in x.iter().zip(want) {
            assert!((g - w).abs() < 1e-9, "{x}");
        }
    }

    #[test]
    fn slicot_sb03md_stein_case() {
        // SLICOT SB03MD example (discrete): A^T X A - X = C with X = [[2,1,1],[1,3,0],[1,0,4]].
        // A has eigenvalue 3 (outside the unit circle), so the doubling iteration must refuse it.
        let a = DMatrix::from_row_slice(3, 3, &[3.0, 1.0, 1.0, 1.0, 3.0, 0.0, 0.0, 0.0, 3.0]);
        let c = DMatrix::from_row_slice(3, 3, &[25.0, 24.0, 15.0, 24.0, 32.0, 8.0, 15.0, 8.0, 40.0]);
        assert!(matches!(discrete(&a.transpose(), &(-&c)), Err(LyapunovError::Unstable(..))));
        // The same equation in A^-1 (eigenvalues 1/3, inside the unit circle):
        // A^-T X A^-1 - X = -A^-T C A^-1, which the solver takes; it must give the published X.
        let inv = a.clone().try_inverse().unwrap();
        let x = discrete(&inv.transpose(), &(inv.transpose() * &c * &inv)).unwrap();
        let want = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 1.0, 1.0, 3.0, 0.0, 1.0, 0.0, 4.0]);
        assert!((&x - want).abs().max() < 1e-12, "{x}");
    }

    #[test]
    fn defective_a_takes_the_schur_path_and_matches_kronecker() {
        // A Jordan block: no eigenvector basis, so the modal path must refuse it.
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, -1.0]);
        let q = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, 0.5, 1.0, 0.3, 0.0, 0.3, 4.0]);
        assert!(continuous_modal(&a, &q).is_none());
        let x = continuous(&a, &q).unwrap();
        // (I kron A + A kron I) vec(X) = -vec(Q).
        let n = 3;
        let id = DMatrix::<f64>::identity(n, n);
        let k = id.kronecker(&a) + a.kronecker(&id);
        let vq = DMatrix::from_column_slice(n * n, 1, q.as_slice());
        let vx = k.lu().solve(&(-vq)).unwrap();
        let want = DMatrix::from_column_slice(n, n, vx.as_slice());
        assert!((x - want).norm() < 1e-12);
    }

    #[test]
    fn discrete_gramian_matches_the_series() {
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.2, -0.1, 0.3]);
        let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 2.0]);
        let x = discrete(&a, &q).unwrap();
        let mut series = DMatrix::zeros(2, 2);
        let mut ak = DMatrix::identity(2, 2);
        for _ in 0..200 {
            series += &ak * &q * ak.transpose();
            ak = &ak * &a;
        }
        assert!((x - series).norm() < 1e-12);
    }
}
