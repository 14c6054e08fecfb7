//! Benchmarks of the LTI toolbox (issue 4 targets).
//!
//! - Frequency response of a 400-state, 3-output, 2-input model at 1000 frequencies: target
//!   <= 50 ms on one core (python-control through SLICOT about 565 ms on this machine class, a
//!   dense solve per frequency about 4 s). The dense solve per frequency is measured beside it.
//! - All-crossings margins of a 45-state flexible loop: target <= 20 ms.
//!
//! Run: `cargo bench -p gen --bench lti`. Figures go to docs/PERFORMANCE.md.

use lvgen::lti::{Lti, freqresp::Evaluator, margins::margins};
use nalgebra::{Complex, DMatrix};

/// A flexible model: rigid pair plus lightly damped modes in 2x2 blocks, mixed by a fixed
/// orthogonal-ish similarity so that A is dense like a linearized plant.
fn flexible_model(n: usize, inputs: usize, outputs: usize) -> Lti {
    let mut a = DMatrix::zeros(n, n);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = 0.8;
    let mut k = 2;
    let mut mode = 0;
    while k + 1 < n {
        let w = 5.0 + 7.3 * mode as f64;
        a[(k, k + 1)] = 1.0;
        a[(k + 1, k)] = -w * w;
        a[(k + 1, k + 1)] = -2.0 * 0.005 * w;
        k += 2;
        mode += 1;
    }
    let t =
        DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.01 * (((i * 31 + j * 17) % 13) as f64 - 6.0) / 6.0 });
    let t_inv = t.clone().try_inverse().expect("invertible mixing");
    let b = DMatrix::from_fn(n, inputs, |i, j| (((i + 3 * j) % 7) as f64 - 3.0) / 3.0);
    let c = DMatrix::from_fn(outputs, n, |i, j| (((2 * i + j) % 5) as f64 - 2.0) / 2.0);
    Lti {
        a: &t * a * &t_inv,
        b: &t * b,
        c: c * &t_inv,
        d: DMatrix::zeros(outputs, inputs),
        dt: None,
        states: (0..n).map(|i| format!("x{i}").into()).collect(),
        inputs: (0..inputs).map(|i| format!("u{i}").into()).collect(),
        outputs: (0..outputs).map(|i| format!("y{i}").into()).collect(),
    }
}

#[path = "common.rs"]
mod common;
use common::best;

fn main() {
    let sys = flexible_model(400, 2, 3);
    let omegas: Vec<f64> = (0..1000).map(|i| 0.1 * (1e4_f64).powf(i as f64 / 999.0)).collect();
    let run = |make: &dyn Fn() -> Evaluator| {
        best(5, || {
            let mut e = make();
            for &w in &omegas {
                std::hint::black_box(e.at(Complex::new(0.0, w)).expect("off the poles"));
            }
        })
    };
    let modal = run(&|| Evaluator::new(&sys));
    let hess = run(&|| Evaluator::hessenberg(&sys));
    assert!(Evaluator::new(&sys).is_modal());
    // Dense complex LU per frequency, on a tenth of the grid (then scaled).
    let a = sys.a.map(|v| Complex::new(v, 0.0));
    let b = sys.b.map(|v| Complex::new(v, 0.0));
    let c = sys.c.map(|v| Complex::new(v, 0.0));
    let dense_tenth = best(1, || {
        for &w in omegas.iter().step_by(10) {
            let m = DMatrix::<Complex<f64>>::identity(400, 400) * Complex::new(0.0, w) - &a;
            let x = m.lu().solve(&b).expect("off the poles");
            std::hint::black_box(&c * x);
        }
    });
    println!("frequency response, 400 states, 3 outputs x 2 inputs, 1000 frequencies");
    println!("  modal form (default)          : {:8.1} ms (including the eigendecomposition)", modal * 1e3);
    println!("  Hessenberg form (defective A) : {:8.1} ms (including the reduction)", hess * 1e3);
    println!("  dense LU per frequency        : {:8.1} ms (measured on 100, scaled to 1000)", dense_tenth * 10.0 * 1e3);
    println!("  target <= 50 ms; python-control/SLICOT ~565 ms on this machine class");

    let mut loop_model = flexible_model(45, 1, 1);
    loop_model.c *= 0.05;
    let m = margins(&loop_model).expect("SISO");
    let t = best(5, || {
        std::hint::black_box(margins(&loop_model).expect("SISO"));
    });
    println!(
        "all-crossings margins, 45-state flexible loop: {:.2} ms ({} gain and {} phase crossings)",
        t * 1e3,
        m.gain_crossings.len(),
        m.phase_crossings.len()
    );
    println!("  target <= 20 ms");
}
