//! Controllability and observability per mode: PBH tests, modal measures, Gramians.
//!
//! The rank of the Kalman matrix `[B AB ... A^{n-1} B]` says almost nothing about a lightly
//! damped flexible vehicle: it is full for a mode the actuator barely reaches. Per eigenvalue
//! lambda of A this reports instead the Popov-Belevitch-Hautus measure
//! `sigma_min([lambda I - A, B]) / sigma_max([A, B])` (`[A - I, B]` for a discrete model; zero
//! exactly when the mode is
//! uncontrollable; Paige 1981 shows it is the distance to uncontrollability at lambda), the modal
//! measure `|w^H B| / |B|` with w the unit left eigenvector (the share of the input that reaches
//! the mode), and, for a stable A, the Gramian along that direction `w^H W_c w` (the steady
//! variance of the mode under unit white noise at the inputs). A mode is *uncontrollable* when its
//! PBH measure is below `UNCONTROLLABLE_TOL`, *weakly controllable* when its modal measure (scale
//! free, unlike the PBH measure, which a 20 Hz mode's `omega^2` in A dilutes) is below `WEAK_TOL`.
//! Observability is the dual: the same on `(A^T, C^T)`.

use super::{Lti, LtiError, joined, poles, position_of};
use crate::linalg::lyapunov;
use crate::linalg::pbh::{Pbh, to_complex};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// PBH measure below which a mode is reported uncontrollable (unobservable).
pub const UNCONTROLLABLE_TOL: f64 = 1e-10;
/// Modal measure below which a mode is reported weakly controllable (observable).
pub const WEAK_TOL: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeMeasure {
    pub eigenvalue: [f64; 2],
    pub freq_hz: f64,
    pub damping: f64,
    pub pbh: f64,
    pub modal: f64,
    /// `w^H W w` for a stable model, else null.
    pub gramian: Option<f64>,
    pub verdict: &'static str,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerances {
    pub uncontrollable: f64,
    pub weak: f64,
}

/// The report of `gen lti ctrb` / `gen lti obsv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub kind: &'static str,
    pub channels: Vec<String>,
    pub tolerances: Tolerances,
    pub kalman_rank: usize,
    pub order: usize,
    pub modes: Vec<ModeMeasure>,
    /// Eigenvalues of the Gramian (ascending) for a stable model.
    pub gramian_eigenvalues: Option<Vec<f64>>,
    pub verdict: &'static str,
}

/// Which property is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Controllability,
    Observability,
}

/// Per-mode measures of `(A, B)` (controllability) or `(A^T, C^T)` (observability), on the
/// named channels only (all when `channels` is empty).
pub fn report(sys: &Lti, kind: Kind, channels: &[String]) -> Result<Report, LtiError> {
    let (a, full, names) = match kind {
        Kind::Controllability => (sys.a.clone(), sys.b.clone(), &sys.inputs),
        Kind::Observability => (sys.a.transpose(), sys.c.transpose(), &sys.outputs),
    };
    let picked: Vec<usize> = if channels.is_empty() {
        (0..names.len()).collect()
    } else {
        channels
            .iter()
            .map(|c| {
                position_of(names, c).ok_or_else(|| LtiError::Field {
                    field: if kind == Kind::Controllability { "--inputs".into() } else { "--outputs".into() },
                    reason: format!("no channel named `{c}` (have {})", joined(names)),
                })
            })
            .collect::<Result<_, _>>()?
    };
    let b = DMatrix::from_fn(full.nrows(), picked.len(), |i, j| full[(i, picked[j])]);
    let n = a.nrows();
    let measure = Pbh::new(&a, &b, sys.dt.is_some());
    let b_norm = b.norm().max(1e-300);
    let gram = match sys.dt {
        None => lyapunov::continuous(&a, &(&b * b.transpose())).ok(),
        Some(_) => lyapunov::discrete(&a, &(&b * b.transpose())).ok(),
    };
    let ac = to_complex(&a);
    let bc = to_complex(&b);
    let mut modes = Vec::new();
    for lambda in poles(sys) {
        let shifted = DMatrix::<Complex<f64>>::identity(n, n) * lambda - &ac;
        let pbh = measure.measure(lambda);
        // Left eigenvector: the right singular vector of (lambda I - A)^H for its smallest value.
        let svd = shifted.adjoint().svd(false, true);
        let k = svd.singular_values.imin();
        let w = svd.v_t.as_ref().map(|vt| vt.row(k).adjoint()).unwrap_or_else(|| nalgebra::DVector::zeros(n));
        let modal = (w.adjoint() * &bc).norm() / b_norm;
        let gramian = gram.as_ref().map(|g| (w.adjoint() * to_complex(g) * &w)[(0, 0)].re);
        let s = match sys.dt {
            None => lambda,
            Some(dt) => lambda.ln() / dt,
        };
        let wn = s.norm();
        let verdict = if pbh < UNCONTROLLABLE_TOL {
            if kind == Kind::Controllability { "uncontrollable" } else { "unobservable" }
        } else if modal < WEAK_TOL {
            if kind == Kind::Controllability { "weakly controllable" } else { "weakly observable" }
        } else if kind == Kind::Controllability {
            "controllable"
        } else {
            "observable"
        };
        modes.push(ModeMeasure {
            eigenvalue: [lambda.re, lambda.im],
            freq_hz: s.im.abs() / std::f64::consts::TAU,
            damping: if wn > 0.0 { -s.re / wn } else { 0.0 },
            pbh,
            modal,
            gramian,
            verdict,
        });
    }
    // Kalman matrix rank, for contrast.
    let mut kalman = DMatrix::zeros(n, n * b.ncols());
    let mut block = b.clone();
    for i in 0..n {
        kalman.view_mut((0, i * b.ncols()), (n, b.ncols())).copy_from(&block);
        block = &a * block;
    }
    let sv = kalman.singular_values();
    let tol = sv.max() * (n.max(1) as f64) * f64::EPSILON;
    let kalman_rank = sv.iter().filter(|s| **s > tol).count();
    let gramian_eigenvalues = gram.map(|g| {
        let mut e: Vec<f64> = g.symmetric_eigenvalues().iter().copied().collect();
        e.sort_by(f64::total_cmp);
        e
    });
    // The model's verdict is its worst mode's.
    let rank = |v: &str| {
        if v.starts_with("un") {
            0
        } else if v.starts_with("weakly") {
            1
        } else {
            2
        }
    };
    let verdict = modes.iter().map(|m| m.verdict).min_by_key(|v| rank(v)).unwrap_or(if kind == Kind::Controllability {
        "controllable"
    } else {
        "observable"
    });
    Ok(Report {
        kind: if kind == Kind::Controllability { "controllability" } else { "observability" },
        channels: picked.iter().map(|&i| names[i].to_string()).collect(),
        tolerances: Tolerances { uncontrollable: UNCONTROLLABLE_TOL, weak: WEAK_TOL },
        kalman_rank,
        order: n,
        modes,
        gramian_eigenvalues,
        verdict,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rigid body plus a lightly damped mode whose input gain is `reach`.
    fn flexible(reach: f64) -> Lti {
        let (w, z) = (20.0, 0.005);
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[-0.5, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -w * w, -2.0 * z * w],
        );
        let b = DMatrix::from_row_slice(4, 1, &[1.0, 1.0, 0.0, reach]);
        let c = DMatrix::from_row_slice(1, 4, &[1.0, 1.0, 1.0, 0.0]);
        Lti {
            a,
            b,
            c,
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: (1..=4).map(|i| format!("x{i}").into()).collect(),
            inputs: vec!["u".into()],
            outputs: vec!["y".into()],
        }
    }

    #[test]
    fn weakly_reached_mode_is_flagged_though_the_kalman_matrix_is_full_rank() {
        let r = report(&flexible(1e-6), Kind::Controllability, &[]).unwrap();
        assert_eq!(r.kalman_rank, 4);
        let weak: Vec<_> = r.modes.iter().filter(|m| m.freq_hz > 3.0).collect();
        assert_eq!(weak.len(), 2);
        assert!(weak.iter().all(|m| m.verdict == "weakly controllable"), "{:?}", weak);
        assert_eq!(r.verdict, "weakly controllable");
        let strong = report(&flexible(1.0), Kind::Controllability, &[]).unwrap();
        assert_eq!(strong.verdict, "controllable");
        let none = report(&flexible(0.0), Kind::Controllability, &[]).unwrap();
        assert_eq!(none.verdict, "uncontrollable");
    }

    #[test]
    fn gramian_matches_the_reference_and_duality_gives_observability() {
        // python-control Gramians example (see linalg::lyapunov): per-mode Gramian values are
        // w^H Wc w, bounded by the Gramian's extreme eigenvalues.
        let sys = Lti::from_json(r#"{"A":[[1,-2],[3,-4]],"B":[[5,6],[7,8]],"C":[[4,5],[6,7]]}"#).unwrap();
        let c = report(&sys, Kind::Controllability, &[]).unwrap();
        let e = c.gramian_eigenvalues.clone().unwrap();
        // Eigenvalues of [[18.5, 24.5], [24.5, 32.5]].
        let (tr, det): (f64, f64) = (51.0, 18.5 * 32.5 - 24.5 * 24.5);
        let lo = (tr - (tr * tr - 4.0 * det).sqrt()) / 2.0;
        assert!((e[0] - lo).abs() < 1e-9 && (e[1] - (tr - lo)).abs() < 1e-9);
        for m in &c.modes {
            let g = m.gramian.unwrap();
            assert!(g >= e[0] - 1e-9 && g <= e[1] + 1e-9);
        }
        let o = report(&sys, Kind::Observability, &["y2".into()]).unwrap();
        assert_eq!(o.channels, vec!["y2".to_string()]);
        assert_eq!(o.verdict, "observable");
    }
}
