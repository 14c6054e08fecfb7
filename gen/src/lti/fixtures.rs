//! Reference models shared by the tests and benchmarks: flexible vehicles of a given size, built
//! the same way everywhere so that a figure and a test talk about the same model.

use super::Lti;
use nalgebra::DMatrix;

/// Unstable rigid pitch (`theta'' = 0.6 theta + 3 u`) plus `n_modes` bending modes of damping
/// 0.005 from 2 to 150 Hz, alternating input gain 5: `2 + 2 n_modes` states, C = 0.
pub fn flexible_pitch(n_modes: usize) -> Lti {
    let n = 2 + 2 * n_modes;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, 1);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = 0.6;
    b[(1, 0)] = 3.0;
    for k in 0..n_modes {
        let w = std::f64::consts::TAU * (2.0 + 148.0 * (k as f64 / (n_modes.max(2) - 1) as f64).powf(1.5));
        let i = 2 + 2 * k;
        a[(i, i + 1)] = 1.0;
        a[(i + 1, i)] = -w * w;
        a[(i + 1, i + 1)] = -2.0 * 0.005 * w;
        b[(i + 1, 0)] = 5.0 * if k % 2 == 0 { 1.0 } else { -1.0 };
    }
    Lti {
        a,
        b,
        c: DMatrix::zeros(1, n),
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: (0..n).map(|i| format!("x{i}").into()).collect(),
        inputs: vec!["u".into()],
        outputs: vec!["y".into()],
    }
}
