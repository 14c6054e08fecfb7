//! The Popov-Belevitch-Hautus measure of reachability per eigenvalue, shared by the
//! controllability report (`lti::ctrb`) and the Riccati solvers' stabilizability checks. The
//! smallest singular value is faer's (blocked SVD), the normalizing largest one the square root of
//! the Gram matrix's largest eigenvalue: nalgebra's unblocked SVDs took half of a 100-state CARE's
//! time in these checks.

use nalgebra::{Complex, DMatrix};

/// The Popov-Belevitch-Hautus measure of one pair (A, B):
/// `sigma_min([lambda I - A, B]) / sigma_max([A, B])`, with `A - I` in the normalization for a
/// discrete model (a fast-sampled A is close to I, and against A itself its slow modes would look
/// unreachable).
pub struct Pbh {
    a: DMatrix<Complex<f64>>,
    b: DMatrix<Complex<f64>>,
    scale: f64,
}

impl Pbh {
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, discrete: bool) -> Self {
        let n = a.nrows();
        let mut ab = DMatrix::zeros(n, n + b.ncols());
        let dynamics = if discrete { a - DMatrix::identity(n, n) } else { a.clone() };
        ab.view_mut((0, 0), (n, n)).copy_from(&dynamics);
        ab.view_mut((0, n), (n, b.ncols())).copy_from(b);
        Self { a: to_complex(a), b: to_complex(b), scale: largest_singular_value(&ab).max(1e-300) }
    }

    /// The measure at eigenvalue lambda (0 exactly when the mode is unreachable).
    pub fn measure(&self, lambda: Complex<f64>) -> f64 {
        let n = self.a.nrows();
        let mut m = DMatrix::zeros(n, n + self.b.ncols());
        m.view_mut((0, 0), (n, n)).copy_from(&(DMatrix::<Complex<f64>>::identity(n, n) * lambda - &self.a));
        m.view_mut((0, n), (n, self.b.ncols())).copy_from(&self.b);
        smallest_singular_value(&m) / self.scale
    }
}

/// The largest singular value, from the largest eigenvalue of `M M^T` (accurate for the largest,
/// which alone normalizes the measure; the smallest is taken from an SVD).
fn largest_singular_value(m: &DMatrix<f64>) -> f64 {
    let gram = m * m.transpose();
    gram.symmetric_eigenvalues().iter().copied().fold(0.0, f64::max).sqrt()
}

/// The smallest of the `min(rows, cols)` singular values (NaN when the decomposition fails, which
/// no tolerance accepts).
fn smallest_singular_value(m: &DMatrix<Complex<f64>>) -> f64 {
    let f = faer::Mat::<faer::c64>::from_fn(m.nrows(), m.ncols(), |i, j| faer::c64::new(m[(i, j)].re, m[(i, j)].im));
    f.singular_values().map_or(f64::NAN, |s| s.into_iter().fold(f64::INFINITY, f64::min))
}

/// A real matrix as a complex one.
pub fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}
