//! Parameter-influence simplification: drop the model terms that do not matter in the band.
//!
//! Zeroing entry `A_ij` changes the response by, to first order,
//! `dG = -(C (sI - A)^-1 e_i) A_ij (e_j^T (sI - A)^-1 B)`, so its influence in the band is
//! `|A_ij| max_w |Y_i(jw)| |X_j(jw)|` with `X = (sI - A)^-1 B` and `Y = C (sI - A)^-1`
//! (Frobenius norms over the channels); likewise `|B_ik| |Y_i|` for B and `|C_lj| |X_j|` for C,
//! each relative to the largest `|G|` in the band. Terms below the tolerance are set to zero,
//! the diagonal of A (the modes' own dynamics) is never dropped, and the true error of the
//! simplified model is measured afterwards on the same grid, so the report shows what went and
//! what it cost.

use super::freqresp::Evaluator;
use super::{Lti, LtiError};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// A complex matrix.
type CMatrix = DMatrix<Complex<f64>>;

/// One dropped term.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Dropped {
    pub term: String,
    pub value: f64,
    /// Relative first-order influence in the band.
    pub influence: f64,
}

/// The simplified model and its report.
#[derive(Debug, Clone, PartialEq)]
pub struct Simplified {
    pub system: Lti,
    pub dropped: Vec<Dropped>,
    /// Largest `|G - G_s| / max |G|` on the band grid.
    pub relative_error: f64,
}

/// `X = (sI - A)^-1 B` and `Y = C (sI - A)^-1` (from `(sI - A)^T Y^T = C^T`).
fn inverse_products(sys: &Lti, s: Complex<f64>) -> Result<(CMatrix, CMatrix), LtiError> {
    let n = sys.order();
    let m = DMatrix::<Complex<f64>>::identity(n, n) * s - sys.a.map(|v| Complex::new(v, 0.0));
    let on_pole = || LtiError::OnPole(format!("s = {s}"));
    let x = m.clone().lu().solve(&sys.b.map(|v| Complex::new(v, 0.0))).ok_or_else(on_pole)?;
    let yt = m.transpose().lu().solve(&sys.c.transpose().map(|v| Complex::new(v, 0.0))).ok_or_else(on_pole)?;
    Ok((x, yt.transpose()))
}

/// Drops the terms whose influence in `[lo, hi]` rad/s is below `tolerance` (relative).
pub fn simplify(sys: &Lti, lo: f64, hi: f64, tolerance: f64) -> Result<Simplified, LtiError> {
    if sys.dt.is_some() {
        return Err(LtiError::Unsupported("influence simplification is implemented for continuous models".into()));
    }
    let (n, m, p) = (sys.order(), sys.b.ncols(), sys.c.nrows());
    let grid: Vec<f64> = (0..40).map(|k| lo.max(1e-3) * (hi / lo.max(1e-3)).powf(k as f64 / 39.0)).collect();
    let (mut ia, mut ib, mut ic) =
        (DMatrix::<f64>::zeros(n, n), DMatrix::<f64>::zeros(n, m), DMatrix::<f64>::zeros(p, n));
    let mut g_max = 0.0_f64;
    let mut eval = Evaluator::new(sys);
    for &w in &grid {
        let s = Complex::new(0.0, w);
        let (x, y) = inverse_products(sys, s)?;
        g_max = g_max.max(eval.at(s)?.norm());
        let xn: Vec<f64> = (0..n).map(|j| x.row(j).norm()).collect();
        let yn: Vec<f64> = (0..n).map(|i| y.column(i).norm()).collect();
        for i in 0..n {
            for j in 0..n {
                ia[(i, j)] = ia[(i, j)].max(sys.a[(i, j)].abs() * yn[i] * xn[j]);
            }
            for k in 0..m {
                ib[(i, k)] = ib[(i, k)].max(sys.b[(i, k)].abs() * yn[i]);
            }
        }
        for l in 0..p {
            for j in 0..n {
                ic[(l, j)] = ic[(l, j)].max(sys.c[(l, j)].abs() * xn[j]);
            }
        }
    }
    let g_max = g_max.max(1e-300);
    let mut out = sys.clone();
    let mut dropped = Vec::new();
    let mut consider = |name: String, value: f64, influence: f64, slot: &mut f64| {
        if value != 0.0 && influence / g_max < tolerance {
            dropped.push(Dropped { term: name, value, influence: influence / g_max });
            *slot = 0.0;
        }
    };
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            consider(format!("A[{}, {}]", sys.states[i], sys.states[j]), sys.a[(i, j)], ia[(i, j)], &mut out.a[(i, j)]);
        }
        for k in 0..m {
            consider(format!("B[{}, {}]", sys.states[i], sys.inputs[k]), sys.b[(i, k)], ib[(i, k)], &mut out.b[(i, k)]);
        }
    }
    for l in 0..p {
        for j in 0..n {
            consider(
                format!("C[{}, {}]", sys.outputs[l], sys.states[j]),
                sys.c[(l, j)],
                ic[(l, j)],
                &mut out.c[(l, j)],
            );
        }
    }
    dropped.sort_by(|a, b| b.influence.total_cmp(&a.influence));
    let (mut ef, mut es) = (Evaluator::new(sys), Evaluator::new(&out));
    let mut worst = 0.0_f64;
    for &w in &grid {
        let s = Complex::new(0.0, w);
        worst = worst.max((ef.at(s)? - es.at(s)?).norm() / g_max);
    }
    Ok(Simplified { system: out, dropped, relative_error: worst })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weak_couplings_go_and_the_error_stays_below_the_tolerance_scale() {
        // Two oscillators with a 1e-7 coupling from the second into the first: the coupling has
        // no influence, the dynamics do.
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 1)] = 1.0;
        a[(1, 0)] = -4.0;
        a[(1, 1)] = -0.4;
        a[(2, 3)] = 1.0;
        a[(3, 2)] = -100.0;
        a[(3, 3)] = -2.0;
        a[(1, 2)] = 1e-7;
        let sys = Lti {
            a,
            b: DMatrix::from_row_slice(4, 1, &[0.0, 1.0, 0.0, 1.0]),
            c: DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 1.0, 0.0]),
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: vec!["x1".into(), "v1".into(), "x2".into(), "v2".into()],
            inputs: vec!["u".into()],
            outputs: vec!["y".into()],
        };
        let s = simplify(&sys, 0.1, 30.0, 1e-4).unwrap();
        assert_eq!(s.dropped.len(), 1, "{:?}", s.dropped);
        assert_eq!(s.dropped[0].term, "A[v1, x2]");
        assert!(s.relative_error < 1e-4, "{}", s.relative_error);
        assert_eq!(s.system.a[(1, 2)], 0.0);
    }
}
