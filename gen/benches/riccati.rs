//! Benchmarks of the Riccati solvers and balanced reduction (issue 5 targets): CARE n = 100
//! <= 20 ms (SLICOT through python-control about 20 ms, scipy 70-130 ms on this machine class),
//! DARE n = 100 fast-sampled (ZOH at 500 Hz) <= 35 ms, balanced truncation 200 -> 20 states
//! <= 100 ms (SLICOT AB09AD about 104 ms), on one core.
//! Run: `cargo bench -p gen --bench riccati` (best of 10: the virtual machine's speed moves a lot).
//! Figures go to docs/PERFORMANCE.md.

use lvgen::linalg::riccati::{care, dare};
use lvgen::lti::{Lti, c2d::c2d};
use nalgebra::DMatrix;

#[path = "common.rs"]
mod common;
use common::best;

fn main() {
    let sys = lvgen::lti::fixtures::flexible_pitch(49);
    let q = DMatrix::identity(100, 100);
    let g = &sys.b * sys.b.transpose();
    let t_care = best(10, || {
        std::hint::black_box(care(&sys.a, &g, &q).expect("care"));
    });
    let d = c2d(&sys, 0.002, 0).expect("c2d");
    let gd = &d.b * d.b.transpose();
    let t_dare = best(10, || {
        std::hint::black_box(dare(&d.a, &gd, &q).expect("dare"));
    });
    let r = dare(&d.a, &gd, &q).expect("dare");
    // A stable 200-state flexible model (100 modes) for balanced truncation.
    let n2 = 200;
    let mut a2 = DMatrix::zeros(n2, n2);
    let mut b2 = DMatrix::zeros(n2, 1);
    let mut c2 = DMatrix::zeros(1, n2);
    for k in 0..n2 / 2 {
        let w = std::f64::consts::TAU * (1.0 + 0.8 * k as f64);
        let i = 2 * k;
        a2[(i, i + 1)] = 1.0;
        a2[(i + 1, i)] = -w * w;
        a2[(i + 1, i + 1)] = -2.0 * 0.02 * w;
        b2[(i + 1, 0)] = 1.0;
        c2[(0, i)] = 1.0 / (1.0 + k as f64);
    }
    let big = Lti {
        a: a2,
        b: b2,
        c: c2,
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: vec!["".into(); n2],
        inputs: vec!["".into()],
        outputs: vec!["".into()],
    };
    let t_bt = best(10, || {
        std::hint::black_box(
            lvgen::lti::reduce::reduce(&big, lvgen::lti::reduce::Method::Balanced, 20).expect("reduce"),
        );
    });
    println!("Riccati, 100-state flexible model (unstable rigid pitch + 49 modes, zeta 0.005)");
    println!("  CARE (sign function + Newton-Kleinman, with checks): {:8.1} ms   target <= 20 ms", t_care * 1e3);
    println!(
        "  DARE at 500 Hz (doubling, with checks)             : {:8.1} ms   target <= 35 ms (residual {:.1e})",
        t_dare * 1e3,
        r.residual
    );
    println!("balanced truncation, 200 -> 20 states (100 modes, zeta 0.02): {:8.1} ms   target <= 100 ms", t_bt * 1e3);
}
