//! Riccati solvers on the hard case of flexible vehicles: a 100-state model (unstable rigid
//! pitch plus 49 bending modes of damping 0.005 between 2 and 150 Hz) sampled at 100 Hz and at
//! 500 Hz, where the eigenvalues crowd the unit circle near z = 1.

use lvgen::linalg::riccati::{care, dare};
use lvgen::lti::{Lti, c2d::c2d};
use nalgebra::DMatrix;

fn flexible(n_modes: usize) -> Lti {
    lvgen::lti::fixtures::flexible_pitch(n_modes)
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
        assert!(s.residual < 1e-8, "dt = {dt}: residual {:e}", s.residual);
        assert!(s.closed_loop.iter().all(|p| p.norm() < 1.0));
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
    assert!(s.residual < 1e-8, "{:e}", s.residual);
    assert!(s.closed_loop.iter().all(|p| p.re < 0.0));
}
