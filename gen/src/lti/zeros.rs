//! Transmission zeros of a SISO model from its zero dynamics.
//!
//! With relative degree r (the first k with `C A^(k-1) B != 0`), the zeros are the eigenvalues
//! of the zero dynamics: the restriction of `P A`, `P = I - B (C A^(r-1) B)^-1 C A^(r-1)`, to the
//! (n - r)-dimensional subspace `ker [C; C A; ...; C A^(r-1)]` (Isidori, Nonlinear Control
//! Systems, sec. 4.3, in its linear case). This uses only orthogonal bases and one eigenvalue
//! solve, and never forms the numerator polynomial. A feedthrough D != 0 gives `eig(A - B C / D)`.

use super::{Lti, LtiError, sorted_eigenvalues};
use nalgebra::{Complex, DMatrix};

/// The zeros of a SISO model (empty when it has none).
pub fn zeros(sys: &Lti) -> Result<Vec<Complex<f64>>, LtiError> {
    if !sys.is_siso() {
        return Err(LtiError::Unsupported("zeros are computed for SISO models; pick one input and one output".into()));
    }
    let n = sys.order();
    let d = sys.d[(0, 0)];
    let scale = sys.c.norm() * sys.b.norm() * sys.a.norm().max(1.0).powi(n as i32);
    if d.abs() > 1e-14 * scale.max(1e-300) {
        return Ok(sorted_eigenvalues(&(&sys.a - &sys.b * (&sys.c / d))));
    }
    // Relative degree.
    let mut rows: Vec<DMatrix<f64>> = Vec::new();
    let mut cak = sys.c.clone();
    for _ in 0..n {
        let markov = (&cak * &sys.b)[(0, 0)];
        let size = cak.norm() * sys.b.norm();
        rows.push(cak.clone());
        if markov.abs() > 1e-12 * size.max(1e-300) {
            let r = rows.len();
            let p = DMatrix::identity(n, n) - &sys.b * (&cak / markov);
            let stacked = DMatrix::from_fn(r, n, |i, j| rows[i][(0, j)]);
            if r == n {
                return Ok(Vec::new());
            }
            // Orthonormal basis of the kernel: the projector I - V V^T onto it (V the row space
            // of the stacked rows) has n - r unit singular values; their vectors span it.
            let row_space = stacked.svd(false, true).v_t.ok_or_else(|| LtiError::Unsupported("SVD failed".into()))?;
            let projector = DMatrix::identity(n, n) - row_space.transpose() * &row_space;
            let svd = projector.svd(true, false);
            let u = svd.u.ok_or_else(|| LtiError::Unsupported("SVD failed".into()))?;
            let kernel: Vec<usize> = (0..n).filter(|&i| svd.singular_values[i] > 0.5).collect();
            let basis = DMatrix::from_fn(n, kernel.len(), |i, j| u[(i, kernel[j])]);
            let az = basis.transpose() * p * &sys.a * &basis;
            return Ok(sorted_eigenvalues(&az));
        }
        cak = &cak * &sys.a;
    }
    Ok(Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeros_of_transfer_functions() {
        // (s + 2)(s - 3) / ((s + 1)(s + 4)(s + 5)(s + 6)): zeros -2 and 3, relative degree 2.
        let num = [1.0, -1.0, -6.0];
        let den = [1.0, 16.0, 89.0, 194.0, 120.0];
        let z = zeros(&Lti::from_tf(&num, &den, None).unwrap()).unwrap();
        assert_eq!(z.len(), 2);
        assert!((z[0].re + 2.0).abs() < 1e-9 && (z[1].re - 3.0).abs() < 1e-9, "{z:?}");
        // With feedthrough: (s + 1)/(s + 2) has its zero at -1.
        let z = zeros(&Lti::from_tf(&[1.0, 1.0], &[1.0, 2.0], None).unwrap()).unwrap();
        assert!((z[0].re + 1.0).abs() < 1e-12);
        // No zeros.
        assert!(zeros(&Lti::from_tf(&[3.0], &[1.0, 2.0, 1.0], None).unwrap()).unwrap().is_empty());
    }
}
