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

use super::{Lti, LtiError, Signal, joined};
use nalgebra::DMatrix;

/// How the dropped states leave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    Truncate,
    Residualize,
}

/// Reduces `sys` to the states named in `keep` (in the model's order).
pub fn keep_states(sys: &Lti, keep: &[Signal], how: Drop) -> Result<Lti, LtiError> {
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
    let states: Vec<Signal> = kept.iter().map(|&i| sys.states[i].clone()).collect();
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
                    let names: Vec<Signal> = dropped.iter().map(|&i| sys.states[i].clone()).collect();
                    return Err(LtiError::Unsupported(format!(
                        "cannot residualize {}: the dropped block is singular (rigid-body or integrator states); keep them",
                        joined(&names)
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

/// One block of the real modal form: its natural frequency and its states.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeBlock {
    pub omega_rad_s: f64,
    pub states: Vec<Signal>,
}

/// The real modal form: A block diagonal with a 1x1 block per real eigenvalue and a
/// `[[sigma, omega], [-omega, sigma]]` block per complex pair, from faer's eigenvectors (the real
/// and imaginary parts of each pair's vector span its block). States are named `mode<k>` (real)
/// or `mode<k>_re`, `mode<k>_im`, and the frequency of each block is returned with its states.
/// Refused when the eigenvectors are (nearly) dependent: a defective model has no modal form.
pub fn modal_form(sys: &Lti) -> Result<(Lti, Vec<ModeBlock>), LtiError> {
    let n = sys.order();
    let fa = faer::Mat::<f64>::from_fn(n, n, |i, j| sys.a[(i, j)]);
    let eig = fa.eigen().map_err(|e| LtiError::Unsupported(format!("eigendecomposition failed: {e:?}")))?;
    let (u, s) = (eig.U(), eig.S().column_vector());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| s[a].norm().total_cmp(&s[b].norm()).then(s[a].im.total_cmp(&s[b].im)));
    let mut t = DMatrix::zeros(n, n);
    let mut col = 0;
    let mut blocks = Vec::new();
    let mut used = vec![false; n];
    for &k in &order {
        if used[k] {
            continue;
        }
        used[k] = true;
        let lam = s[k];
        let scale = lam.norm().max(1.0);
        if lam.im.abs() <= 1e-12 * scale {
            for r in 0..n {
                t[(r, col)] = u[(r, k)].re;
            }
            blocks
                .push(ModeBlock { omega_rad_s: lam.norm(), states: vec![format!("mode{}", blocks.len() + 1).into()] });
            col += 1;
        } else {
            // Its conjugate partner is consumed with it.
            if let Some(&p) = order.iter().find(|&&p| {
                !used[p] && (s[p].re - lam.re).abs() <= 1e-9 * scale && (s[p].im + lam.im).abs() <= 1e-9 * scale
            }) {
                used[p] = true;
            }
            for r in 0..n {
                t[(r, col)] = u[(r, k)].re;
                t[(r, col + 1)] = u[(r, k)].im;
            }
            let id = blocks.len() + 1;
            blocks.push(ModeBlock {
                omega_rad_s: lam.norm(),
                states: vec![format!("mode{id}_re").into(), format!("mode{id}_im").into()],
            });
            col += 2;
        }
    }
    if col != n {
        return Err(LtiError::Unsupported("eigenvalues could not be paired into a real modal form".into()));
    }
    let t_inv = t.clone().try_inverse().ok_or_else(|| {
        LtiError::Unsupported("the model is defective: no modal form (keep states by name instead)".into())
    })?;
    let kappa = t.norm() * t_inv.norm();
    if !(kappa.is_finite() && kappa < 1e10) {
        return Err(LtiError::Unsupported(format!(
            "the eigenvectors are nearly dependent (condition {kappa:.1e}): no reliable modal form"
        )));
    }
    let states = blocks.iter().flat_map(|b| b.states.clone()).collect();
    let modal = Lti {
        a: &t_inv * &sys.a * &t,
        b: &t_inv * &sys.b,
        c: &sys.c * &t,
        d: sys.d.clone(),
        dt: sys.dt,
        states,
        inputs: sys.inputs.clone(),
        outputs: sys.outputs.clone(),
    };
    Ok((modal, blocks))
}

/// Keeps the modes whose natural frequency (rad/s) lies in `[lo, hi]`, and every unstable or
/// marginal mode, in the real modal form; the rest leave by `how`.
pub fn keep_band(sys: &Lti, lo: f64, hi: f64, how: Drop) -> Result<Lti, LtiError> {
    let (modal, blocks) = modal_form(sys)?;
    let mut keep = Vec::new();
    let mut start = 0;
    for ModeBlock { omega_rad_s: w, states: names } in &blocks {
        let k = names.len();
        let block = modal.a.view((start, start), (k, k));
        let unstable = block.trace() / k as f64 >= 0.0;
        if unstable || (*w >= lo && *w <= hi) {
            keep.extend(names.iter().cloned());
        }
        start += k;
    }
    keep_states(&modal, &keep, how)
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
        let keep: Vec<Signal> = vec!["theta".into(), "q".into()];
        let r = keep_states(&model(), &keep, Drop::Residualize).unwrap();
        assert_eq!(r.states, keep);
        // The mode's static response to u is 2500/2500 = 1: it becomes feedthrough D = 1.
        assert!((r.d[(0, 0)] - 1.0).abs() < 1e-12, "{}", r.d);
        let t = keep_states(&model(), &keep, Drop::Truncate).unwrap();
        assert_eq!(t.d[(0, 0)], 0.0);
    }

    #[test]
    fn modes_in_a_band_keep_their_poles_exactly() {
        // Unstable rigid pitch plus 10 modes from 2 to 150 Hz; keep everything up to 20 Hz.
        let sys = crate::lti::fixtures::flexible_pitch(10);
        let hi = std::f64::consts::TAU * 20.0;
        let r = keep_band(&sys, 0.0, hi, Drop::Truncate).unwrap();
        let full = crate::lti::sorted_eigenvalues(&sys.a);
        let kept: Vec<_> = full.iter().filter(|p| p.norm() <= hi || p.re >= 0.0).collect();
        let got = crate::lti::sorted_eigenvalues(&r.a);
        assert_eq!(got.len(), kept.len());
        for (g, w) in got.iter().zip(&kept) {
            assert!((g - *w).norm() < 1e-8 * w.norm().max(1.0), "{g} vs {w}");
        }
        // The model has 2 rigid poles and modes at 2 Hz and about 5.6 Hz and 12 Hz below 20 Hz.
        assert!(r.order() >= 6 && r.order() < sys.order());
    }

    #[test]
    fn rigid_states_are_not_residualized() {
        let keep: Vec<Signal> = vec!["eta".into(), "eta_dot".into()];
        let e = keep_states(&model(), &keep, Drop::Residualize).unwrap_err();
        assert!(e.to_string().contains("cannot residualize theta, q"), "{e}");
        let e = keep_states(&model(), &["nope".into()], Drop::Truncate).unwrap_err();
        assert!(e.to_string().contains("no state named `nope`"), "{e}");
    }
}
