//! Verification of one plane's controller on the full-order plant, the loop broken at the gimbal
//! command: closed-loop stability, every crossing, and the margins sorted into the rigid loop and
//! each lightly damped mode, against the vehicle's targets.
//!
//! The loop is analysed as implemented: the full plant (all bending and slosh modes, actuators)
//! discretized by ZOH at the controller period, in series with the discrete controller (filters
//! and predictor, see `lqg`), `L = -K(z) P(z)` for negative feedback. A crossing belongs to a mode
//! when it lies within `MODE_WINDOW` (relative, or 4 damping ratios when wider) of the mode's
//! frequency, else to the rigid loop. Each mode's resonance is sampled across twice its half-power
//! band. A mode whose loop stays below the attenuation target (6 dB below 0 dB) is gain-stabilized,
//! its margin the attenuation of its peak. One that reaches above it is phase-stabilized: wherever
//! its gain is above that floor (and at its own gain crossings) its phase must keep the phase
//! target away from the critical phase, and its margin is the smallest such distance: the Nichols
//! chart's exclusion zone around the critical point. So a mode that peaks a little below 0 dB with
//! its phase well away from -180 deg meets the targets (a gain error that lifts it through 0 dB
//! crosses with at least that phase margin), and one that peaks above 0 dB is judged on more than
//! its crossings. A phase distance here is `|180 deg + arg L|`, whichever way round: with several
//! crossings and an unstable plant the sign alone says nothing; closed-loop stability is decided
//! by the eigenvalues.

use super::plane::{PlaneLoop, PlantMode};
use crate::lti::c2d::c2d;
use crate::lti::connect::series;
use crate::lti::freqresp::Evaluator;
use crate::lti::margins::{self, Margins};
use crate::lti::{Lti, LtiError};
use plant_sim::vehicle::spec::Design;
use serde::Serialize;

/// Relative half-width of the frequency window that attributes a crossing to a mode.
pub const MODE_WINDOW: f64 = 0.1;

/// The worst slack of an unstable closed loop: below any shortfall of a stable one.
pub const UNSTABLE_SLACK: f64 = -10.0;

/// The margin targets (from the vehicle's `[design]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Targets {
    pub rigid_gain_margin_db: f64,
    pub rigid_phase_margin_deg: f64,
    pub flex_attenuation_db: f64,
    pub flex_phase_margin_deg: f64,
}

impl Targets {
    /// The targets under dispersions.
    pub fn dispersed(d: &Design) -> Self {
        Self {
            rigid_gain_margin_db: d.dispersed_rigid_gain_margin_db,
            rigid_phase_margin_deg: d.dispersed_rigid_phase_margin_deg,
            flex_attenuation_db: d.dispersed_flex_attenuation_db,
            flex_phase_margin_deg: d.dispersed_flex_phase_margin_deg,
        }
    }
}

impl From<&Design> for Targets {
    fn from(d: &Design) -> Self {
        Self {
            rigid_gain_margin_db: d.rigid_gain_margin_db,
            rigid_phase_margin_deg: d.rigid_phase_margin_deg,
            flex_attenuation_db: d.flex_attenuation_db,
            flex_phase_margin_deg: d.flex_phase_margin_deg,
        }
    }
}

/// How a mode is stabilized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stabilization {
    Gain,
    Phase,
}

/// One mode's margin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeMargin {
    pub mode: String,
    pub omega_rad_s: f64,
    pub zeta: f64,
    pub peak_gain_db: f64,
    pub stabilization: Stabilization,
    /// Attenuation in dB (gain-stabilized) or phase margin in degrees (phase-stabilized).
    pub margin: f64,
    /// Margin minus its target (negative: violated).
    pub slack: f64,
}

/// The verification of one loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopMargins {
    pub closed_loop_stable: bool,
    /// Smallest |gain margin| of the rigid loop's phase crossings (dB), with its frequency.
    pub rigid_gain_margin_db: Option<f64>,
    pub rigid_gain_margin_rad_s: Option<f64>,
    /// Smallest phase margin of the rigid loop's gain crossings.
    pub rigid_phase_margin_deg: Option<f64>,
    pub rigid_crossover_rad_s: Option<f64>,
    pub modes: Vec<ModeMargin>,
    /// Every crossing of the loop.
    pub crossings: Margins,
    /// What misses a target, one line each (empty: all met).
    pub violations: Vec<String>,
}

impl LoopMargins {
    /// The smallest slack over every target, normalized by the target (negative: violated).
    pub fn worst_slack(&self, t: &Targets) -> f64 {
        if !self.closed_loop_stable {
            return UNSTABLE_SLACK;
        }
        let gm = self.rigid_gain_margin_db.map_or(1.0, |g| g.abs() / t.rigid_gain_margin_db - 1.0);
        let pm = self.rigid_phase_margin_deg.map_or(1.0, |p| p / t.rigid_phase_margin_deg - 1.0);
        let modes = self.modes.iter().map(|m| {
            m.slack
                / match m.stabilization {
                    Stabilization::Gain => t.flex_attenuation_db,
                    Stabilization::Phase => t.flex_phase_margin_deg,
                }
        });
        modes.fold(gm.min(pm), f64::min)
    }

    /// The worst mode margin, if any mode.
    pub fn worst_mode(&self) -> Option<&ModeMargin> {
        self.modes.iter().min_by(|a, b| a.slack.total_cmp(&b.slack))
    }
}

/// The discrete loop `-K(z) P(z)` at the controller period, broken at the gimbal command;
/// The plane's plant sampled at dt, from the command to the two measurements.
fn sampled_plant(plane: &PlaneLoop, dt: f64) -> Result<Lti, LtiError> {
    let mut plant = c2d(&plane.plant, dt, 0)?;
    plant.b = plant.b.columns(0, 1).into_owned();
    plant.d = plant.d.columns(0, 1).into_owned();
    plant.inputs.truncate(1);
    Ok(plant)
}

/// The open loop for negative feedback, `L = -K P`, from the sampled plant.
fn loop_of(plant: &Lti, controller: &Lti) -> Result<Lti, LtiError> {
    let mut l = series(plant, controller)?;
    l.c = -l.c;
    l.d = -l.d;
    Ok(l)
}

/// `controller` maps the two measurements to the command (deviations), sampled at dt.
pub fn open_loop(plane: &PlaneLoop, controller: &Lti, dt: f64) -> Result<Lti, LtiError> {
    loop_of(&sampled_plant(plane, dt)?, controller)
}

/// Samples of the open-loop response for plots: log-spaced from 0.05 rad/s to just below the
/// Nyquist frequency, and across each plant mode's resonance every eighth of its damping ratio
/// (`resonance`'s span, at half its fine resolution).
pub const RESPONSE_POINTS: usize = 600;

/// The open loop `L(e^{j w dt})` of `verify` (the same product of plant and controller) at the
/// plot frequencies: (w rad/s, L), in increasing w.
pub fn loop_response(
    plane: &PlaneLoop,
    controller: &Lti,
    dt: f64,
) -> Result<Vec<(f64, nalgebra::Complex<f64>)>, LtiError> {
    let plant = sampled_plant(plane, dt)?;
    let mut eval = loop_evaluator(&plant, controller);
    let omegas = plot_omegas(plane, dt, RESPONSE_POINTS, 2);
    omegas.into_iter().map(|w| Ok((w, eval.at(eval.point(w))?[(0, 0)]))).collect()
}

/// Plot frequencies of a plane's loop, rad/s, increasing: `points` log-spaced from 0.05 rad/s to
/// the Nyquist frequency, and across every plant mode's resonance (two damping ratios either
/// side) every `sixteenths` sixteenths of its damping ratio.
pub fn plot_omegas(plane: &PlaneLoop, dt: f64, points: usize, sixteenths: usize) -> Vec<f64> {
    let (low, high) = (0.05_f64, 0.999 * std::f64::consts::PI / dt);
    let mut omegas: Vec<f64> = (0..points).map(|i| low * (high / low).powf(i as f64 / (points - 1) as f64)).collect();
    for mode in &plane.modes {
        omegas.extend(resonance_omegas(mode, dt, (-32..=32).step_by(sixteenths)).filter(|&w| w > low && w < high));
    }
    omegas.sort_by(f64::total_cmp);
    omegas.dedup();
    omegas
}

/// Verifies a controller on the plane's full-order loop. The loop's response is the product of
/// the plant's and the controller's (`Evaluator::series`): the controller carries a copy of the
/// plant's poles, and the connected model's modal form is then nearly defective.
pub fn verify(plane: &PlaneLoop, controller: &Lti, dt: f64, targets: &Targets) -> Result<LoopMargins, LtiError> {
    let plant = sampled_plant(plane, dt)?;
    let l = loop_of(&plant, controller)?;
    let response = loop_evaluator(&plant, controller);
    let m = margins::margins_with(&l, response.clone())?;
    let owner = |w: f64| -> Option<usize> {
        plane
            .modes
            .iter()
            .enumerate()
            .filter(|(_, p)| (w / p.omega_rad_s).ln().abs() < MODE_WINDOW.max(4.0 * p.zeta))
            .min_by(|a, b| (w / a.1.omega_rad_s).ln().abs().total_cmp(&(w / b.1.omega_rad_s).ln().abs()))
            .map(|(k, _)| k)
    };
    let rigid_gm = m
        .phase_crossings
        .iter()
        .filter(|c| owner(c.omega_rad_s).is_none())
        .min_by(|a, b| a.gain_margin_db.abs().total_cmp(&b.gain_margin_db.abs()));
    let rigid_pm = m
        .gain_crossings
        .iter()
        .filter(|c| owner(c.omega_rad_s).is_none())
        .min_by(|a, b| a.phase_margin_deg.abs().total_cmp(&b.phase_margin_deg.abs()));
    let mut eval = response;
    let mut modes = Vec::new();
    let floor = 10f64.powf(-targets.flex_attenuation_db / 20.0);
    for (k, mode) in plane.modes.iter().enumerate() {
        // Coarse first; a mode that reaches the floor is sampled finely enough for its phase
        // (at zeta / 16: at most 3.6 deg of phase apart, at the peak of the resonance).
        let mut samples = resonance(&mut eval, mode, dt, (-32..=32).step_by(4));
        if samples.iter().any(|v| v.norm() >= floor) {
            samples = resonance(&mut eval, mode, dt, -32..=32);
        }
        let peak = samples.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let own_pm = m
            .gain_crossings
            .iter()
            .filter(|c| owner(c.omega_rad_s) == Some(k))
            .map(|c| c.phase_margin_deg.abs())
            .fold(f64::INFINITY, f64::min);
        // Where the mode's loop rises above the attenuation floor, its phase must stay clear of
        // the critical phase (the Nichols exclusion zone around -1).
        let clearance = samples
            .iter()
            .filter(|v| v.norm() >= floor)
            .map(|v| 180.0 - v.arg().to_degrees().abs())
            .fold(own_pm, f64::min);
        let (stabilization, margin, slack) = if clearance.is_finite() {
            (Stabilization::Phase, clearance, clearance - targets.flex_phase_margin_deg)
        } else {
            let att = -20.0 * peak.log10();
            (Stabilization::Gain, att, att - targets.flex_attenuation_db)
        };
        modes.push(ModeMargin {
            mode: mode.name.clone(),
            omega_rad_s: mode.omega_rad_s,
            zeta: mode.zeta,
            peak_gain_db: 20.0 * peak.log10(),
            stabilization,
            margin,
            slack,
        });
    }
    let mut violations = Vec::new();
    if !m.closed_loop_stable {
        violations.push("closed loop unstable".to_string());
    }
    if let Some(g) = rigid_gm.filter(|g| g.gain_margin_db.abs() < targets.rigid_gain_margin_db) {
        violations.push(format!(
            "rigid gain margin {:.2} dB at {:.3} rad/s (target {} dB)",
            g.gain_margin_db, g.omega_rad_s, targets.rigid_gain_margin_db
        ));
    }
    if let Some(p) = rigid_pm.filter(|p| p.phase_margin_deg.abs() < targets.rigid_phase_margin_deg) {
        violations.push(format!(
            "rigid phase margin {:.1} deg at {:.3} rad/s (target {} deg)",
            p.phase_margin_deg, p.omega_rad_s, targets.rigid_phase_margin_deg
        ));
    }
    for md in modes.iter().filter(|md| md.slack < 0.0) {
        violations.push(match md.stabilization {
            Stabilization::Gain => format!(
                "{} at {:.2} rad/s: attenuated {:.2} dB (target {} dB)",
                md.mode, md.omega_rad_s, md.margin, targets.flex_attenuation_db
            ),
            Stabilization::Phase => format!(
                "{} at {:.2} rad/s: phase-stabilized with {:.1} deg (target {} deg)",
                md.mode, md.omega_rad_s, md.margin, targets.flex_phase_margin_deg
            ),
        });
    }
    Ok(LoopMargins {
        closed_loop_stable: m.closed_loop_stable,
        rigid_gain_margin_db: rigid_gm.map(|g| g.gain_margin_db),
        rigid_gain_margin_rad_s: rigid_gm.map(|g| g.omega_rad_s),
        rigid_phase_margin_deg: rigid_pm.map(|p| p.phase_margin_deg.abs()),
        rigid_crossover_rad_s: rigid_pm.map(|p| p.omega_rad_s),
        modes,
        crossings: m,
        violations,
    })
}

/// L across a mode's resonance at `omega_d (1 + k zeta / 16)` for the given k (|k| <= 32 spans
/// twice its half-power band, so that a neighbouring mode's peak is not taken).
fn resonance(
    eval: &mut Evaluator,
    mode: &PlantMode,
    dt: f64,
    ks: impl Iterator<Item = i32>,
) -> Vec<nalgebra::Complex<f64>> {
    resonance_omegas(mode, dt, ks).filter_map(|w| eval.at(eval.point(w)).ok().map(|v| v[(0, 0)])).collect()
}

/// The frequencies `omega_d (1 + k zeta / 16)` of `resonance` below the Nyquist frequency.
fn resonance_omegas(mode: &PlantMode, dt: f64, ks: impl Iterator<Item = i32>) -> impl Iterator<Item = f64> {
    let nyquist = std::f64::consts::PI / dt;
    let wd = mode.omega_rad_s * (1.0 - mode.zeta * mode.zeta).max(0.0).sqrt();
    let z = mode.zeta.max(1e-4);
    ks.map(move |k| wd * (1.0 + f64::from(k) / 16.0 * z)).filter(move |&w| w > 0.0 && w < nyquist)
}

/// The loop's response as `verify` evaluates it: plant and controller each in its own form.
fn loop_evaluator(plant: &Lti, controller: &Lti) -> Evaluator {
    Evaluator::series(vec![Evaluator::new(plant), Evaluator::new(controller)], -1.0)
}
