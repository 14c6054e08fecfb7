//! The Popov-Belevitch-Hautus measure of reachability per eigenvalue, shared by the
//! controllability report (`lti::ctrb`) and the Riccati solvers' stabilizability checks.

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
        Self { a: to_complex(a), b: to_complex(b), scale: ab.singular_values().max().max(1e-300) }
    }

    /// The measure at eigenvalue lambda (0 exactly when the mode is unreachable).
    pub fn measure(&self, lambda: Complex<f64>) -> f64 {
        let n = self.a.nrows();
        let mut m = DMatrix::zeros(n, n + self.b.ncols());
        m.view_mut((0, 0), (n, n)).copy_from(&(DMatrix::<Complex<f64>>::identity(n, n) * lambda - &self.a));
        m.view_mut((0, n), (n, self.b.ncols())).copy_from(&self.b);
        m.singular_values().min() / self.scale
    }
}

/// A real matrix as a complex one.
pub fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|v| Complex::new(v, 0.0))
}
