//! Model reduction by balanced truncation and singular perturbation (square-root method).
//!
//! The controllability and observability Gramians `W_c = L_c L_c^T`, `W_o = L_o L_o^T` come from
//! the Lyapunov solvers; the SVD `L_o^T L_c = U S V^T` gives the Hankel singular values S and the
//! balancing projections `T_r = L_c V_r S_r^-1/2`, `T_l = L_o U_r S_r^-1/2` (Tombs & Postlethwaite
//! 1987; Laub, Heath, Paige & Ward 1987), so that `(T_l^T A T_r, T_l^T B, C T_r, D)` is the
//! balanced truncation with the error bound `||G - G_r||_inf <= 2 sum_{i>r} s_i`. Singular
//! perturbation ("matchdc") residualizes the balanced states instead of dropping them:
//! `A_r = A11 - A12 A22^-1 A21` (and likewise B, C, D), which keeps the DC gain exactly.
//!
//! An unstable or marginal part has no Gramian: it is split off with the sign function of A
//! (the spectral projector `(I - sign(A))/2` spans the stable invariant subspace) and kept
//! exactly, while only the stable part is reduced.

use super::{Lti, LtiError, Signal, sorted_eigenvalues};
use crate::linalg::lyapunov;
use nalgebra::DMatrix;
use serde::Serialize;

/// Hankel singular values of the stable part and the number of unstable states.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hsv {
    pub hsv: Vec<f64>,
    pub unstable_states: usize,
}

/// Reduction method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Balanced,
    SingularPerturbation,
}

/// A reduced model and what the reduction cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    pub system: Lti,
    pub hsv: Vec<f64>,
    /// `2 sum` of the dropped Hankel singular values.
    pub error_bound: f64,
    pub unstable_states: usize,
}

/// Square-root factor of a symmetric positive semidefinite matrix: Cholesky when it is
/// definite, otherwise the eigendecomposition with the negative round-off clipped.
fn sqrt_factor(x: &DMatrix<f64>) -> DMatrix<f64> {
    match x.clone().cholesky() {
        Some(c) => c.l(),
        None => crate::linalg::symmetric_sqrt(x),
    }
}

/// Basis of the range of a projector (columns with singular value above 1/2).
fn range(p: &DMatrix<f64>) -> DMatrix<f64> {
    let svd = p.clone().svd(true, false);
    let u = svd.u.unwrap_or_else(|| DMatrix::zeros(p.nrows(), 0));
    let keep: Vec<usize> = (0..svd.singular_values.len()).filter(|&i| svd.singular_values[i] > 0.5).collect();
    DMatrix::from_fn(p.nrows(), keep.len(), |i, j| u[(i, keep[j])])
}

/// Splits `sys` into its stable part and the rest: `(stable, unstable)` in block-diagonal
/// coordinates (the unstable part may be empty).
fn split(sys: &Lti) -> Result<(Lti, Lti), LtiError> {
    let n = sys.order();
    let unstable = sorted_eigenvalues(&sys.a).iter().filter(|p| p.re >= -1e-12 * sys.a.norm().max(1.0)).count();
    if unstable == 0 {
        let empty = Lti {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, sys.b.ncols()),
            c: DMatrix::zeros(sys.c.nrows(), 0),
            d: DMatrix::zeros(sys.c.nrows(), sys.b.ncols()),
            states: vec![],
            ..sys.clone()
        };
        return Ok((sys.clone(), empty));
    }
    if sorted_eigenvalues(&sys.a).iter().any(|p| p.re.abs() <= 1e-12 * sys.a.norm().max(1.0)) {
        return Err(LtiError::Unsupported(
            "A has an eigenvalue on the imaginary axis: shift or remove it before reducing".into(),
        ));
    }
    let z = crate::linalg::sign::sign(&sys.a).map_err(|e| LtiError::Unsupported(e.to_string()))?;
    let id = DMatrix::identity(n, n);
    let vs = range(&((&id - &z) * 0.5));
    let vu = range(&((&id + &z) * 0.5));
    let mut v = DMatrix::zeros(n, n);
    v.view_mut((0, 0), (n, vs.ncols())).copy_from(&vs);
    v.view_mut((0, vs.ncols()), (n, vu.ncols())).copy_from(&vu);
    let v_inv = v.clone().try_inverse().ok_or_else(|| LtiError::Unsupported("stable/unstable split failed".into()))?;
    let (a, b, c) = (&v_inv * &sys.a * &v, &v_inv * &sys.b, &sys.c * &v);
    let k = vs.ncols();
    let part = |r0: usize, len: usize, d: DMatrix<f64>| Lti {
        a: a.view((r0, r0), (len, len)).into_owned(),
        b: b.view((r0, 0), (len, b.ncols())).into_owned(),
        c: c.view((0, r0), (c.nrows(), len)).into_owned(),
        d,
        dt: sys.dt,
        states: (0..len).map(|i| format!("x{}", r0 + i + 1).into()).collect(),
        inputs: sys.inputs.clone(),
        outputs: sys.outputs.clone(),
    };
    Ok((part(0, k, sys.d.clone()), part(k, n - k, DMatrix::zeros(sys.d.nrows(), sys.d.ncols()))))
}

/// A singular value decomposition `U diag(s) V^T`.
struct Svd {
    u: DMatrix<f64>,
    s: Vec<f64>,
    vt: DMatrix<f64>,
}

/// `M = U diag(s) V^T` by faer's SVD (blocked; several times nalgebra's at a few hundred states).
fn svd(m: &DMatrix<f64>) -> Result<Svd, LtiError> {
    let (r, c) = m.shape();
    let f = faer::Mat::<f64>::from_fn(r, c, |i, j| m[(i, j)]);
    let d = f.thin_svd().map_err(|e| LtiError::Unsupported(format!("SVD failed: {e:?}")))?;
    let (fu, fs, fv) = (d.U(), d.S().column_vector(), d.V());
    let k = fs.nrows();
    Ok(Svd {
        u: DMatrix::from_fn(r, k, |i, j| fu[(i, j)]),
        s: (0..k).map(|i| fs[i]).collect(),
        vt: DMatrix::from_fn(k, c, |i, j| fv[(j, i)]),
    })
}

fn gramian_factors(sys: &Lti) -> Result<(DMatrix<f64>, DMatrix<f64>), LtiError> {
    let err = |e: lyapunov::LyapunovError| LtiError::Unsupported(e.to_string());
    let (wc, wo) = match sys.dt {
        None => (
            lyapunov::continuous(&sys.a, &(&sys.b * sys.b.transpose())).map_err(err)?,
            lyapunov::continuous(&sys.a.transpose(), &(sys.c.transpose() * &sys.c)).map_err(err)?,
        ),
        Some(_) => (
            lyapunov::discrete(&sys.a, &(&sys.b * sys.b.transpose())).map_err(err)?,
            lyapunov::discrete(&sys.a.transpose(), &(sys.c.transpose() * &sys.c)).map_err(err)?,
        ),
    };
    Ok((sqrt_factor(&wc), sqrt_factor(&wo)))
}

/// Hankel singular values (descending) of the stable part.
pub fn hsv(sys: &Lti) -> Result<Hsv, LtiError> {
    if sys.dt.is_some() {
        return Err(LtiError::Unsupported("Hankel singular values are computed for continuous models".into()));
    }
    let (stable, unstable) = split(sys)?;
    let (lc, lo) = gramian_factors(&stable)?;
    let mut s = svd(&(lo.transpose() * lc))?.s;
    s.sort_by(|a, b| b.total_cmp(a));
    Ok(Hsv { hsv: s, unstable_states: unstable.order() })
}

/// Reduces the stable part to `order - unstable` states (the unstable part is kept).
pub fn reduce(sys: &Lti, method: Method, order: usize) -> Result<Reduced, LtiError> {
    if sys.dt.is_some() {
        return Err(LtiError::Unsupported("balanced reduction is implemented for continuous models".into()));
    }
    let (stable, unstable) = split(sys)?;
    let nu = unstable.order();
    if order < nu || order > sys.order() {
        return Err(LtiError::Field {
            field: "--order".into(),
            reason: format!("{order} must be between the {nu} unstable states and the model's {}", sys.order()),
        });
    }
    let r = order - nu;
    let (lc, lo) = gramian_factors(&stable)?;
    let Svd { u, s: sv, vt } = svd(&(lo.transpose() * &lc))?;
    let mut idx: Vec<usize> = (0..sv.len()).collect();
    idx.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
    let s: Vec<f64> = idx.iter().map(|&i| sv[i]).collect();
    let ns = stable.order();
    // Full balancing for SPA, truncated for balanced truncation.
    let keep = match method {
        Method::Balanced => r,
        Method::SingularPerturbation => s.iter().take_while(|v| **v > 1e-14 * s[0].max(1e-300)).count().max(r),
    };
    // T_r = L_c V_r S_r^-1/2, T_l = L_o U_r S_r^-1/2, with the singular vectors in descending order.
    let scale = DMatrix::from_fn(keep, keep, |i, j| if i == j { 1.0 / s[i].sqrt() } else { 0.0 });
    let v_r = DMatrix::from_fn(ns, keep, |i, j| vt[(idx[j], i)]);
    let u_r = DMatrix::from_fn(ns, keep, |i, j| u[(i, idx[j])]);
    let tr = &lc * v_r * &scale;
    let tl = &lo * u_r * &scale;
    let (ab, bb, cb) = (tl.transpose() * &stable.a * &tr, tl.transpose() * &stable.b, &stable.c * &tr);
    let (a, b, c, d) = match method {
        Method::Balanced => (ab, bb, cb, stable.d.clone()),
        Method::SingularPerturbation => {
            let q = keep - r;
            let a11 = ab.view((0, 0), (r, r)).into_owned();
            let a12 = ab.view((0, r), (r, q)).into_owned();
            let a21 = ab.view((r, 0), (q, r)).into_owned();
            let a22 = ab.view((r, r), (q, q)).into_owned();
            let b1 = bb.rows(0, r).into_owned();
            let b2 = bb.rows(r, q).into_owned();
            let c1 = cb.columns(0, r).into_owned();
            let c2 = cb.columns(r, q).into_owned();
            let inv =
                a22.try_inverse().ok_or_else(|| LtiError::Unsupported("the residualized block is singular".into()))?;
            (&a11 - &a12 * &inv * &a21, &b1 - &a12 * &inv * &b2, &c1 - &c2 * &inv * &a21, &stable.d - &c2 * &inv * &b2)
        }
    };
    // Reassemble with the unstable part.
    let n = r + nu;
    let (m, p) = (sys.b.ncols(), sys.c.nrows());
    let mut ar = DMatrix::zeros(n, n);
    ar.view_mut((0, 0), (r, r)).copy_from(&a);
    ar.view_mut((r, r), (nu, nu)).copy_from(&unstable.a);
    let mut br = DMatrix::zeros(n, m);
    br.view_mut((0, 0), (r, m)).copy_from(&b);
    br.view_mut((r, 0), (nu, m)).copy_from(&unstable.b);
    let mut cr = DMatrix::zeros(p, n);
    cr.view_mut((0, 0), (p, r)).copy_from(&c);
    cr.view_mut((0, r), (p, nu)).copy_from(&unstable.c);
    let mut states: Vec<Signal> = (1..=r).map(|i| format!("balanced{i}").into()).collect();
    states.extend((1..=nu).map(|i| format!("unstable{i}").into()));
    let system =
        Lti { a: ar, b: br, c: cr, d, dt: None, states, inputs: sys.inputs.clone(), outputs: sys.outputs.clone() };
    Ok(Reduced { error_bound: 2.0 * s.iter().skip(r).sum::<f64>(), hsv: s, system, unstable_states: nu })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss(a: &[f64], b: &[f64], c: &[f64], d: f64, n: usize) -> Lti {
        Lti {
            a: DMatrix::from_row_slice(n, n, a),
            b: DMatrix::from_row_slice(n, 1, b),
            c: DMatrix::from_row_slice(1, n, c),
            d: DMatrix::from_element(1, 1, d),
            dt: None,
            states: (0..n).map(|i| format!("x{i}").into()).collect(),
            inputs: vec!["u".into()],
            outputs: vec!["y".into()],
        }
    }

    fn dc(sys: &Lti) -> f64 {
        (&sys.d - &sys.c * sys.a.clone().try_inverse().unwrap() * &sys.b)[(0, 0)]
    }

    #[test]
    fn python_control_hsv_cases() {
        // python-control test suite (MATLAB values).
        let h = hsv(&ss(&[1.0, -2.0, 3.0, -4.0], &[5.0, 7.0], &[6.0, 8.0], 9.0, 2)).unwrap();
        for (g, w) in h.hsv.iter().zip([24.426860441877, 0.573139558123]) {
            assert!((g - w).abs() < 1e-10 * w.max(1.0), "{:?}", h.hsv);
        }
        let sys = ss(
            &[-15.0, -7.5, -6.25, -1.875, 8.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            &[2.0, 0.0, 0.0, 0.0],
            &[0.5, 0.6875, 0.7031, 0.5],
            0.0,
            4,
        );
        let h = hsv(&sys).unwrap();
        for (g, w) in h.hsv.iter().zip([0.209437796152, 0.099148378556, 0.047363604108, 0.005444096067]) {
            assert!((g - w).abs() < 1e-10, "{:?}", h.hsv);
        }
        // Balanced truncation to 2 states: invariants of the published model (up to a +-1
        // diagonal similarity): DC gain, eigenvalues, |B|.
        let r = reduce(&sys, Method::Balanced, 2).unwrap();
        assert!((dc(&r.system) - 0.617172349416).abs() < 1e-10, "{}", dc(&r.system));
        let want = DMatrix::from_row_slice(2, 2, &[-1.958374345664, 1.193996709322, 1.193996709322, -0.834570080841]);
        let (got, exp) = (sorted_eigenvalues(&r.system.a), sorted_eigenvalues(&want));
        for (g, w) in got.iter().zip(&exp) {
            assert!((g - w).norm() < 1e-9, "{got:?} vs {exp:?}");
        }
        for (g, w) in r.system.b.iter().zip([0.905712544901_f64, -0.406807744044]) {
            assert!((g.abs() - w.abs()).abs() < 1e-9);
        }
        assert!((r.error_bound - 2.0 * (0.047363604108 + 0.005444096067)).abs() < 1e-10);
        // Singular perturbation keeps the DC gain 0.533333333333.
        let m = reduce(&sys, Method::SingularPerturbation, 2).unwrap();
        assert!((dc(&m.system) - 0.533333333333).abs() < 1e-10, "{}", dc(&m.system));
        assert!((m.system.d[(0, 0)] + 0.083839016083).abs() < 1e-9);
    }

    #[test]
    fn unstable_part_is_kept_exactly() {
        // An unstable pole at +1 plus a stable fourth-order part.
        let mut a = DMatrix::zeros(3, 3);
        a[(0, 0)] = 1.0;
        a[(1, 1)] = -2.0;
        a[(2, 2)] = -50.0;
        let sys = Lti {
            a,
            b: DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 1.0]),
            c: DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 0.01]),
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: vec!["a".into(), "b".into(), "c".into()],
            inputs: vec!["u".into()],
            outputs: vec!["y".into()],
        };
        let h = hsv(&sys).unwrap();
        assert_eq!(h.unstable_states, 1);
        assert_eq!(h.hsv.len(), 2);
        let r = reduce(&sys, Method::Balanced, 2).unwrap();
        let poles = sorted_eigenvalues(&r.system.a);
        assert!(poles.iter().any(|p| (p.re - 1.0).abs() < 1e-10));
        // The stable part reduced to one state: close to the dominant pole at -2 (the -50 mode
        // is barely observable), though balanced truncation does not keep poles exactly.
        assert!(poles.iter().any(|p| (p.re + 2.0).abs() < 0.05), "{poles:?}");
    }
}
