//! The classical baseline: PD on attitude and rate behind the same filters as the LQG,
//! `u = -(kp theta_f + kd q_f)`, gains tuned per point on the full-order loop.
//!
//! With the design model's rigid pitch terms, `q' = mu_alpha theta + mu_c delta` (aerodynamic
//! and control moment per inertia), the gains place the rigid characteristic
//! `s^2 + mu_c kd s + (mu_c kp - mu_alpha)` at natural frequency wn, damping `ZETA`:
//! `kp = (wn^2 + mu_alpha) / mu_c`, `kd = 2 zeta wn / mu_c`. The frequency is scanned over
//! `WN_GRID_RAD_S` and the one with the largest worst slack against the targets is kept. It is
//! the comparison a GNC engineer expects beside the LQG: same plant, same filters, same
//! verification.

use super::notch::Biquad;
use super::notch::cascade;
use super::plane::PlaneLoop;
use super::verify::{LoopMargins, Targets, verify};
use crate::lti::connect::{diag, series};
use crate::lti::{Lti, LtiError, Signal};
use nalgebra::DMatrix;
use serde::Serialize;

/// Rigid-loop frequencies scanned.
pub const WN_GRID_RAD_S: [f64; 7] = [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0];
pub const ZETA: f64 = 0.7;

/// A tuned PD point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pd {
    pub wn_rad_s: f64,
    pub kp: f64,
    pub kd: f64,
}

impl Pd {
    /// Gains from the design model's rigid terms.
    pub fn place(design: &Lti, wn: f64) -> Result<Self, LtiError> {
        let find = |role: fn(&Signal) -> bool| design.states.iter().position(role);
        let (Some(theta), Some(rate)) =
            (find(|s| matches!(s, Signal::Attitude(_))), find(|s| matches!(s, Signal::Rate(_))))
        else {
            return Err(LtiError::Unsupported("the design model has no attitude and rate".into()));
        };
        let mu_alpha = design.a[(rate, theta)];
        // At low frequency the gimbal (and a compliant actuator's nozzle) follows its command,
        // and the engine's inertia reaction to the command (the direct term in B) and to the
        // angles cancel: the static control moment is the sum of all of them.
        let angle = |s: &Signal| matches!(s, Signal::Gimbal { rate: false, .. } | Signal::Nozzle { rate: false, .. });
        let mu_c: f64 =
            (0..design.order()).filter(|&j| angle(&design.states[j])).map(|j| design.a[(rate, j)]).sum::<f64>()
                + design.b[(rate, 0)];
        if mu_c.abs() < 1e-9 {
            return Err(LtiError::Unsupported("no control moment from the gimbals".into()));
        }
        Ok(Self { wn_rad_s: wn, kp: (wn * wn + mu_alpha) / mu_c, kd: 2.0 * ZETA * wn / mu_c })
    }

    /// The controller from the two measurements to the command.
    pub fn lti(&self, filters: &[Vec<Biquad>; 2], dt: f64) -> Result<Lti, LtiError> {
        let f = diag(&[cascade(&filters[0], dt, "attitude"), cascade(&filters[1], dt, "rate")]);
        let gains = Lti {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, 2),
            c: DMatrix::zeros(1, 0),
            d: DMatrix::from_row_slice(1, 2, &[-self.kp, -self.kd]),
            dt: Some(dt),
            states: Vec::new(),
            inputs: vec!["attitude".into(), "rate".into()],
            outputs: vec!["command".into()],
        };
        series(&f, &gains)
    }
}

/// The best PD of the scan at one point, with its verification.
pub fn tune(
    plane: &PlaneLoop,
    filters: &[Vec<Biquad>; 2],
    dt: f64,
    targets: &Targets,
) -> Result<(Pd, LoopMargins), LtiError> {
    let mut best: Option<(Pd, LoopMargins)> = None;
    for &wn in &WN_GRID_RAD_S {
        let pd = Pd::place(&plane.design, wn)?;
        let m = verify(plane, &pd.lti(filters, dt)?, dt, targets)?;
        if best.as_ref().is_none_or(|(_, b)| m.worst_slack(targets) > b.worst_slack(targets)) {
            best = Some((pd, m));
        }
    }
    best.ok_or_else(|| LtiError::Unsupported("empty frequency grid".into()))
}
