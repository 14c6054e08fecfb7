//! Benchmarks of the Riccati solvers (issue 5 targets): CARE n = 100 <= 20 ms (SLICOT through
//! python-control about 20 ms, scipy 70-130 ms on this machine class) and DARE n = 100
//! fast-sampled (ZOH at 500 Hz) <= 35 ms, on one core.
//! Run: `cargo bench -p gen --bench riccati`. Figures go to docs/PERFORMANCE.md.

use lvgen::linalg::riccati::{care, dare};
use lvgen::lti::{Lti, c2d::c2d};
use nalgebra::DMatrix;
use std::time::Instant;

/// Unstable rigid pitch plus 49 bending modes of damping 0.005 from 2 to 150 Hz (100 states).
fn flexible() -> Lti {
    let n_modes = 49;
    let n = 2 + 2 * n_modes;
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, 1);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = 0.6;
    b[(1, 0)] = 3.0;
    for k in 0..n_modes {
        let w = std::f64::consts::TAU * (2.0 + 148.0 * (k as f64 / (n_modes - 1) as f64).powf(1.5));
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
        states: vec![String::new(); n],
        inputs: vec![String::new()],
        outputs: vec![String::new()],
    }
}

fn best(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let sys = flexible();
    let q = DMatrix::identity(100, 100);
    let g = &sys.b * sys.b.transpose();
    let t_care = best(3, || {
        std::hint::black_box(care(&sys.a, &g, &q).expect("care"));
    });
    let d = c2d(&sys, 0.002, 0).expect("c2d");
    let gd = &d.b * d.b.transpose();
    let t_dare = best(3, || {
        std::hint::black_box(dare(&d.a, &gd, &q).expect("dare"));
    });
    let r = dare(&d.a, &gd, &q).expect("dare");
    println!("Riccati, 100-state flexible model (unstable rigid pitch + 49 modes, zeta 0.005)");
    println!("  CARE (sign function + Newton-Kleinman, with checks): {:8.1} ms   target <= 20 ms", t_care * 1e3);
    println!(
        "  DARE at 500 Hz (doubling, with checks)             : {:8.1} ms   target <= 35 ms (residual {:.1e})",
        t_dare * 1e3,
        r.residual
    );
}
