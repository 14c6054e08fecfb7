//! Reduction in the model's own coordinates: keep named states, drop the rest by truncation or
//! by residualization (static correction).
//!
//! With the kept states x1 and the dropped x2, truncation keeps `(A11, B1, C1, D)`.
//! Residualization sets `x2' = 0`, so `x2 = -A22^-1 (A21 x1 + B2 u)` and
//! `A_r = A11 - A12 A22^-1 A21`, `B_r = B1 - A12 A22^-1 B2`, `C_r = C1 - C2 A22^-1 A21`,
//! `D_r = D - C2 A22^-1 B2`: the DC gain of the dropped dynamics is kept. Rigid-body and
//! integrator states cannot be residualized (their `x2' = 0` has no solution): a dropped block
//! whose matrix A22 is singular, or nearly so, is refused with the states named. Because the
//! coordinates are the model's own (physical and modal states from `gen linearize`), models
//! reduced this way at neighbouring schedule points share their states, which gain interpolation
//! needs.

use super::{Lti, LtiError};
use nalgebra::DMatrix;

/// How the dropped states leave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    Truncate,
    Residualize,
}

/// Reduces `sys` to the states named in `keep` (in the model's order).
pub fn keep_states(sys: &Lti, keep: &[String], how: Drop) -> Result<Lti, LtiError> {
    for k in keep {
        if !sys.states.contains(k) {
            return Err(LtiError::Field { field: "--keep".into(), reason: format!("no state named `{k}`") });
        }
    }
    let kept: Vec<usize> = (0..sys.order()).filter(|&i| keep.contains(&sys.states[i])).collect();
    let dropped: Vec<usize> = (0..sys.order()).filter(|&i| !keep.contains(&sys.states[i])).collect();
    let pick = |m: &DMatrix<f64>, rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    };
    let all_in: Vec<usize> = (0..sys.b.ncols()).collect();
    let all_out: Vec<usize> = (0..sys.c.nrows()).collect();
    let (a11, b1, c1) = (pick(&sys.a, &kept, &kept), pick(&sys.b, &kept, &all_in), pick(&sys.c, &all_out, &kept));
    let states: Vec<String> = kept.iter().map(|&i| sys.states[i].clone()).collect();
    let (a, b, c, d) = match how {
        Drop::Truncate => (a11, b1, c1, sys.d.clone()),
        Drop::Residualize => {
            if dropped.is_empty() {
                (a11, b1, c1, sys.d.clone())
            } else {
                let a22 = pick(&sys.a, &dropped, &dropped);
                let svd = a22.clone().svd(false, false);
                let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
                if smin <= 1e-10 * smax.max(1e-300) {
                    let names: Vec<&str> = dropped.iter().map(|&i| sys.states[i].as_str()).collect();
                    return Err(LtiError::Unsupported(format!(
                        "cannot residualize {}: the dropped block is singular (rigid-body or integrator states); keep them",
                        names.join(", ")
                    )));
                }
                let inv =
                    a22.try_inverse().ok_or_else(|| LtiError::Unsupported("the dropped block is singular".into()))?;
                let (a12, a21) = (pick(&sys.a, &kept, &dropped), pick(&sys.a, &dropped, &kept));
                let (b2, c2) = (pick(&sys.b, &dropped, &all_in), pick(&sys.c, &all_out, &dropped));
                (&a11 - &a12 * &inv * &a21, &b1 - &a12 * &inv * &b2, &c1 - &c2 * &inv * &a21, &sys.d - &c2 * &inv * &b2)
            }
        }
    };
    Ok(Lti { a, b, c, d, dt: sys.dt, states, inputs: sys.inputs.clone(), outputs: sys.outputs.clone() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rigid double integrator plus a fast mode at 50 rad/s, all driven by u, output the sum.
    fn model() -> Lti {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -2500.0, -5.0],
        );
        Lti {
            a,
            b: DMatrix::from_row_slice(4, 1, &[0.0, 1.0, 0.0, 2500.0]),
            c: DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 1.0, 0.0]),
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: vec!["theta".into(), "q".into(), "eta".into(), "eta_dot".into()],
            inputs: vec!["u".into()],
            outputs: vec!["y".into()],
        }
    }

    #[test]
    fn residualizing_the_fast_mode_keeps_its_static_gain() {
        let keep = vec!["theta".to_string(), "q".to_string()];
        let r = keep_states(&model(), &keep, Drop::Residualize).unwrap();
        assert_eq!(r.states, keep);
        // The mode's static response to u is 2500/2500 = 1: it becomes feedthrough D = 1.
        assert!((r.d[(0, 0)] - 1.0).abs() < 1e-12, "{}", r.d);
        let t = keep_states(&model(), &keep, Drop::Truncate).unwrap();
        assert_eq!(t.d[(0, 0)], 0.0);
    }

    #[test]
    fn rigid_states_are_not_residualized() {
        let keep = vec!["eta".to_string(), "eta_dot".to_string()];
        let e = keep_states(&model(), &keep, Drop::Residualize).unwrap_err();
        assert!(e.to_string().contains("cannot residualize theta, q"), "{e}");
        let e = keep_states(&model(), &["nope".to_string()], Drop::Truncate).unwrap_err();
        assert!(e.to_string().contains("no state named `nope`"), "{e}");
    }
}
