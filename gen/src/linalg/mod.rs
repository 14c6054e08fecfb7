//! Dense linear algebra that nalgebra does not provide: Lyapunov and Riccati equations, the
//! matrix sign function, the PBH measure and sorted eigenvalues. It sits below `lti` (which
//! builds on it) and imports nothing from it.

pub mod lyapunov;
pub mod pbh;
pub mod riccati;
pub mod sign;

/// The symmetric square root of a symmetric positive semidefinite matrix (negative round-off in
/// the eigenvalues clipped to zero): `S S = M`, so S is also a square-root factor of M.
pub fn symmetric_sqrt(m: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let e = m.clone().symmetric_eigen();
    let d = nalgebra::DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// Eigenvalues of a real square matrix, sorted (faer's blocked QR algorithm; nalgebra's
/// unblocked one is the fallback).
pub fn sorted_eigenvalues(a: &nalgebra::DMatrix<f64>) -> Vec<nalgebra::Complex<f64>> {
    let n = a.nrows();
    if n == 0 {
        return Vec::new();
    }
    let fa = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let mut v: Vec<nalgebra::Complex<f64>> = match fa.eigenvalues() {
        Ok(e) => e.iter().map(|z| nalgebra::Complex::new(z.re, z.im)).collect(),
        Err(_) => a.clone().complex_eigenvalues().iter().copied().collect(),
    };
    v.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    v
}
