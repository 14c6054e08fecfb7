//! What the report shows of each point's loop besides its open loop (`loops.json` of `gen
//! design`): the full-order plant against the design model the controller was synthesized on
//! (what the reduction kept and what it residualized), the controller's filters over the
//! dispersed frequency bands of the modes, and each mode's controllability from the gimbal and
//! observability at the two measurements, and the bands of linkage stiffness where the
//! actuators' free play can hold an oscillation (`free_play`).
//!
//! The responses are continuous for the plant and the design model (the reduction acts on the
//! continuous model) and discrete at the controller period for the filters, all on the plot
//! grid of `verify::plot_omegas` at half the open loop's density. Controllability and observability are the modal measures of
//! `lti::ctrb` (the share of the input reaching the mode, or of the mode reaching the output:
//! scale free, where the PBH distance is diluted by a high mode's `omega^2`).

use super::free_play::{self, FreePlayBand};
use super::lqg::PlaneController;
use super::notch::cascade_at;
use super::plane::{ModeKind, PlaneLoop, PlantMode};
use super::sensitivity::Parameter;
use super::verify;
use crate::lti::ctrb::{self, Kind};
use crate::lti::freqresp::{Evaluator, unwrapped_phase_deg};
use crate::lti::{Lti, LtiError, Signal};
use crate::report::six_digits;
use nalgebra::Complex;
use plant_sim::dispersion::Dispersions;
use serde::Serialize;

/// Log-spaced frequencies of the responses (besides those across each resonance, every quarter
/// of its damping ratio): half the open loop's, these plots are read, not measured.
const PLOT_POINTS: usize = 300;

/// Gain and phase of one channel on the grid (phase unwrapped along it).
#[derive(Debug, Clone, Serialize)]
pub struct Channel {
    pub gain_db: Vec<f64>,
    pub phase_deg: Vec<f64>,
}

impl Channel {
    fn new(values: &[Complex<f64>]) -> Self {
        Self {
            gain_db: values.iter().map(|v| six_digits(20.0 * v.norm().log10())).collect(),
            phase_deg: unwrapped_phase_deg(values, |raw| raw).into_iter().map(six_digits).collect(),
        }
    }
}

/// One lightly damped mode of the plant.
#[derive(Debug, Clone, Serialize)]
pub struct ModeView {
    pub name: String,
    pub kind: &'static str,
    pub omega_rad_s: f64,
    pub zeta: f64,
    /// The mode's frequency over the dispersions' extremes of its kind, rad/s.
    pub band_rad_s: [f64; 2],
    /// Modal controllability from the gimbal command (`lti ctrb`'s modal measure).
    pub controllability: f64,
    /// Modal observability at the attitude and at the rate measurement.
    pub observability: [f64; 2],
}

/// One plane at one schedule point.
#[derive(Debug, Clone, Serialize)]
pub struct PlaneView {
    pub omega_rad_s: Vec<f64>,
    /// Gimbal command to the attitude and to the rate measurement, full order.
    pub plant: [Channel; 2],
    /// The same through the design model.
    pub design: [Channel; 2],
    /// The attitude and the rate channel's filters (notches and low-pass), discrete.
    pub filters: [Channel; 2],
    pub plant_order: usize,
    pub design_order: usize,
    pub design_states: Vec<Signal>,
    pub modes: Vec<ModeView>,
    /// Where the actuators' free play can hold an oscillation (`free_play::unstable_bands`).
    pub free_play: Vec<FreePlayBand>,
}

/// The view of a point's loop with its controller.
pub fn plane(
    plane: &PlaneLoop,
    controller: &PlaneController,
    dispersions: &Dispersions,
    dt: f64,
) -> Result<PlaneView, LtiError> {
    let omegas = verify::plot_omegas(plane, dt, PLOT_POINTS, 4);
    let responses = |sys: &Lti| -> Result<[Channel; 2], LtiError> {
        let mut eval = Evaluator::new(sys);
        let mut out: [Vec<Complex<f64>>; 2] = [Vec::new(), Vec::new()];
        for &w in &omegas {
            let g = eval.at(Complex::new(0.0, w))?;
            out[0].push(g[(0, 0)]);
            out[1].push(g[(1, 0)]);
        }
        Ok([Channel::new(&out[0]), Channel::new(&out[1])])
    };
    let filters = controller
        .filters
        .each_ref()
        .map(|sections| Channel::new(&omegas.iter().map(|&w| cascade_at(sections, w, dt)).collect::<Vec<_>>()));
    let input = [plane.plant.inputs[0].to_string()];
    let ctrb = ctrb::report(&plane.plant, Kind::Controllability, &input)?;
    let obsv = plane
        .plant
        .outputs
        .iter()
        .map(|o| ctrb::report(&plane.plant, Kind::Observability, &[o.to_string()]))
        .collect::<Result<Vec<_>, _>>()?;
    let spread = |kind: ModeKind| {
        dispersions
            .of(if kind == ModeKind::Bending { Parameter::BendingFrequency } else { Parameter::SloshFrequency })
            .extremes()
    };
    let modes = plane
        .modes
        .iter()
        .map(|m| {
            let [lo, hi] = spread(m.kind);
            ModeView {
                name: m.name.clone(),
                kind: if m.kind == ModeKind::Bending { "bending" } else { "slosh" },
                omega_rad_s: m.omega_rad_s,
                zeta: m.zeta,
                band_rad_s: [m.omega_rad_s * lo, m.omega_rad_s * hi],
                controllability: modal_measure(&ctrb, m),
                observability: [modal_measure(&obsv[0], m), modal_measure(&obsv[1], m)],
            }
        })
        .collect();
    Ok(PlaneView {
        plant: responses(&plane.plant)?,
        design: responses(&plane.design)?,
        filters,
        plant_order: plane.plant.order(),
        design_order: plane.design.order(),
        design_states: plane.design.states.clone(),
        modes,
        omega_rad_s: omegas.into_iter().map(six_digits).collect(),
        free_play: free_play::unstable_bands(plane, &controller.lti(dt)?, dt)?,
    })
}

/// The modal measure of the report's eigenvalue nearest the mode's pole.
fn modal_measure(report: &ctrb::Report, mode: &PlantMode) -> f64 {
    let pole = Complex::from_polar(mode.omega_rad_s, std::f64::consts::PI - mode.zeta.clamp(-1.0, 1.0).acos());
    let distance = |m: &ctrb::ModeMeasure| (Complex::new(m.eigenvalue[0], m.eigenvalue[1]) - pole).norm();
    report.modes.iter().min_by(|a, b| distance(a).total_cmp(&distance(b))).map_or(f64::NAN, |m| m.modal)
}
