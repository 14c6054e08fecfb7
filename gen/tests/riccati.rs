//! Riccati solvers on the hard case of flexible vehicles: a 100-state model (unstable rigid
//! pitch plus 49 bending modes of damping 0.005 between 2 and 150 Hz) sampled at 100 Hz and at
//! 500 Hz, where the eigenvalues crowd the unit circle near z = 1.

use lvgen::linalg::riccati::{care, dare};
use lvgen::lti::{Lti, c2d::c2d};
use nalgebra::DMatrix;

fn flexible(n_modes: usize) -> Lti {
    lvgen::lti::fixtures::flexible_pitch(n_modes)
}

/// The spectral radius of `m` (nalgebra's Schur, not the solvers' faer).
fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues().iter().map(|p| p.norm()).fold(0.0, f64::max)
}

/// The largest real part of `m`'s eigenvalues.
fn spectral_abscissa(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues().iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn dare_converges_on_fast_sampled_flexible_models() {
    let sys = flexible(49);
    assert_eq!(sys.order(), 100);
    for dt in [0.01, 0.002] {
        let d = c2d(&sys, dt, 0).unwrap();
        let g = &d.b * d.b.transpose();
        let q = DMatrix::identity(100, 100);
        let s = dare(&d.a, &g, &q).unwrap_or_else(|e| panic!("dt = {dt}: {e}"));
        // Checked here in the gain form with B, not the solver's own `G` form: the residual of
        // X = A'XA - A'XB (I + B'XB)^-1 B'XA + Q relative to |X|, and the closed loop A - BK
        // from nalgebra's eigenvalues.
        let (a, b, x) = (&d.a, &d.b, &s.x);
        let inner = (DMatrix::identity(b.ncols(), b.ncols()) + b.transpose() * x * b).try_inverse().unwrap();
        let k = &inner * b.transpose() * x * a;
        let residual = a.transpose() * x * a - a.transpose() * x * b * &k + &q - x;
        let relative = residual.norm() / x.norm();
        // Measured 2.1e-14 at 100 Hz; the bound allows fifty times that.
        assert!(relative < 1e-12, "dt = {dt}: relative residual {relative:e}");
        let radius = spectral_radius(&(a - b * &k));
        assert!(radius < 1.0 - 1e-6, "dt = {dt}: closed-loop spectral radius {radius}");
        // Open-loop eigenvalues sit within 1e-3 of the unit circle at 500 Hz.
        if dt == 0.002 {
            let nearest = lvgen::lti::sorted_eigenvalues(&d.a)
                .iter()
                .map(|p| (p.norm() - 1.0).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-3, "{nearest}");
        }
    }
}

#[test]
fn care_on_the_continuous_flexible_model() {
    let sys = flexible(20);
    let g = &sys.b * sys.b.transpose();
    let q = DMatrix::identity(sys.order(), sys.order());
    let s = care(&sys.a, &g, &q).unwrap();
    // Checked here: A'X + XA - XBB'X + Q relative to |A||X| (its largest terms), the closed loop
    // A - BB'X from nalgebra's eigenvalues.
    let (a, b, x) = (&sys.a, &sys.b, &s.x);
    let residual = a.transpose() * x + x * a - x * b * b.transpose() * x + &q;
    let relative = residual.norm() / (a.norm() * x.norm());
    // Measured 2.0e-15; the bound allows fifty times that.
    assert!(relative < 1e-13, "relative residual {relative:e}");
    let abscissa = spectral_abscissa(&(a - b * b.transpose() * x));
    assert!(abscissa < -1e-6, "closed-loop spectral abscissa {abscissa}");
}
