//! Dense linear algebra that nalgebra does not provide: Lyapunov equations (and, with the
//! synthesis issue, Riccati equations and ordered Schur forms).

pub mod lyapunov;
pub mod riccati;
pub mod sign;

/// The symmetric square root of a symmetric positive semidefinite matrix (negative round-off in
/// the eigenvalues clipped to zero): `S S = M`, so S is also a square-root factor of M.
pub fn symmetric_sqrt(m: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let e = m.clone().symmetric_eigen();
    let d = nalgebra::DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}
