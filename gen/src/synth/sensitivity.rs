//! Sensitivity of the verified margins to one-at-a-time parameter errors, and the ranking of the
//! worst cases.
//!
//! The cases are the extremes of the vehicle's `[dispersions]` (`plant_sim::dispersion`). Each
//! case changes the full-order plant of a schedule point in its named, physical coordinates
//! and verifies the point's controller (unchanged: the flight software does not know the error)
//! on it. The changes act on the linear model's terms:
//!
//! - bending frequency x f: each bending coordinate's stiffness term `A[eta_dot, eta]` x f^2;
//! - modal damping x f: each bending coordinate's damping term `A[eta_dot, eta_dot]` x f;
//! - slosh frequency x f: each pendulum's stiffness term `A[slosh_dot, slosh]` x f^2;
//! - slosh damping x f: each pendulum's damping term `A[slosh_dot, slosh_dot]` x f;
//! - actuator bandwidth x f: the actuator's `-wn^2` and `-2 zeta wn` terms and its command input
//!   x f^2 / x f, and the engine's inertia reaction to the command (the direct command term of
//!   every other state, proportional to wn^2) x f^2;
//! - thrust x f: the gimbal's force terms (each state's gimbal-angle coefficient less the inertia
//!   reaction, which does not depend on thrust) x f.
//!
//! The normal-force slope, the centre of pressure, the slosh masses and the inertia act through
//! many terms of the linear model (the distributed air load, the pendulums' reactions, every
//! acceleration that follows the body's rotation): for those (`Parameter::is_flown_again`) the
//! vehicle with the changed coefficients (`plant_sim::dispersion::dispersed_coefficients`) is
//! flown and linearized again, and the point's controller is verified on that plant.
//!
//! Where the controller misses a target on the changed plant, the plant's own limits
//! (`lti::limits`) say whether any design could have met it: a case beyond every linear design
//! is a dispersion the vehicle cannot be given, whatever the synthesis.

use super::beyond::Beyond;
use super::lqg::PlaneController;
use super::plane::PlaneLoop;
use super::verify::{LoopMargins, Targets, verify};
use crate::lti::{Lti, LtiError, Signal};
use serde::Serialize;

pub use plant_sim::dispersion::Parameter;

/// `perturb` for a compliant actuator, rod at `g`, nozzle at `nz` (each followed by its rate):
/// the thrust acts through the nozzle's angle, the engine's reaction follows the nozzle's
/// acceleration (its row), and the servo's bandwidth is the rod's alone.
fn perturb_compliant(p: &mut Lti, parameter: Parameter, factor: f64, g: usize, nz: usize) {
    match parameter {
        Parameter::Thrust => {
            for r in (0..p.order()).filter(|r| ![g, g + 1, nz, nz + 1].contains(r)) {
                // The rod's angle reaches row r only through the nozzle's acceleration.
                let reaction = p.a[(r, g)] / p.a[(nz + 1, g)];
                let force = p.a[(r, nz)] - reaction * p.a[(nz + 1, nz)];
                p.a[(r, nz)] = factor * force + reaction * p.a[(nz + 1, nz)];
            }
        }
        Parameter::ActuatorBandwidth => {
            p.a[(g + 1, g)] *= factor * factor;
            p.a[(g + 1, g + 1)] *= factor;
            p.b[(g + 1, 0)] *= factor * factor;
        }
        _ => {}
    }
}

/// The plant with one parameter changed by `factor`.
pub fn perturb(plant: &Lti, parameter: Parameter, factor: f64) -> Lti {
    let mut p = plant.clone();
    let n = p.order();
    let bending = |s: &Signal| matches!(s, Signal::Bending { .. });
    let slosh = |s: &Signal| matches!(s, Signal::Slosh { .. });
    match parameter {
        Parameter::BendingFrequency => {
            for i in plant.oscillators(bending) {
                p.a[(i + 1, i)] *= factor * factor;
            }
        }
        Parameter::ModalDamping => {
            for i in plant.oscillators(bending) {
                p.a[(i + 1, i + 1)] *= factor;
            }
        }
        Parameter::SloshFrequency => {
            for i in plant.oscillators(slosh) {
                p.a[(i + 1, i)] *= factor * factor;
            }
        }
        Parameter::SloshDamping => {
            for i in plant.oscillators(slosh) {
                p.a[(i + 1, i + 1)] *= factor;
            }
        }
        Parameter::SloshMass | Parameter::Inertia | Parameter::CnAlpha | Parameter::CenterOfPressure => {}
        Parameter::ActuatorBandwidth | Parameter::Thrust => {
            for g in plant.oscillators(|s| matches!(s, Signal::Gimbal { .. })) {
                let nozzle = match &plant.states[g] {
                    Signal::Gimbal { plane, engine, .. } => {
                        let of = Signal::Nozzle { plane: *plane, engine: engine.clone(), rate: false };
                        plant.states.iter().position(|s| *s == of)
                    }
                    _ => None,
                };
                if let Some(nz) = nozzle {
                    perturb_compliant(&mut p, parameter, factor, g, nz);
                    continue;
                }
                for r in 0..n {
                    if r == g || r == g + 1 {
                        continue;
                    }
                    // Force term F = A[r, g] + B[r, 0]; reaction term -B[r, 0].
                    let reaction = p.b[(r, 0)];
                    let force = p.a[(r, g)] + reaction;
                    if parameter == Parameter::Thrust {
                        p.a[(r, g)] = factor * force - reaction;
                    } else {
                        let scaled = reaction * factor * factor;
                        p.a[(r, g)] = force - scaled;
                        p.b[(r, 0)] = scaled;
                    }
                }
                if parameter == Parameter::ActuatorBandwidth {
                    p.a[(g + 1, g)] *= factor * factor;
                    p.a[(g + 1, g + 1)] *= factor;
                    p.b[(g + 1, 0)] *= factor * factor;
                }
            }
        }
    }
    p
}

/// One case at one point and plane: what it leaves of the margins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    pub time_s: f64,
    pub plane: &'static str,
    pub parameter: Parameter,
    pub factor: f64,
    pub closed_loop_stable: bool,
    /// The worst normalized slack left (negative: a target is missed; `UNSTABLE_SLACK`: unstable).
    pub worst_slack: f64,
    /// What is worst: the first violation, or the smallest margin (or, beyond any design, why).
    pub worst: String,
    /// Set where no linear controller could meet the targets on this plant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beyond_any_design: Option<Beyond>,
}

/// Where a point's controller stands on a changed plant.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub time_s: f64,
    pub plane: &'static str,
    pub parameter: Parameter,
    pub factor: f64,
}

/// Verifies `controller` on `changed` and says what is left.
pub fn assess(
    case: Case,
    changed: &PlaneLoop,
    controller: &PlaneController,
    dt: f64,
    targets: &Targets,
) -> Result<Sensitivity, LtiError> {
    let j = judge(changed, &controller.lti(dt)?, dt, targets)?;
    Ok(Sensitivity {
        time_s: case.time_s,
        plane: case.plane,
        parameter: case.parameter,
        factor: case.factor,
        closed_loop_stable: j.margins.closed_loop_stable,
        worst_slack: j.worst_slack,
        worst: j.worst,
        beyond_any_design: j.beyond_any_design,
    })
}

/// A controller's verdict on a changed plant: shared by the one-at-a-time cases and the
/// combined draws (`synth::dispersed`).
pub struct Judged {
    pub margins: LoopMargins,
    pub worst_slack: f64,
    /// Why the plant is beyond any design, why the loop misses, or its smallest margin.
    pub worst: String,
    pub beyond_any_design: Option<Beyond>,
}

/// Verifies the controller `k` (sampled at dt) on `changed`, and where it misses a target asks
/// whether any design could have met it.
pub fn judge(changed: &PlaneLoop, k: &Lti, dt: f64, targets: &Targets) -> Result<Judged, LtiError> {
    let margins = verify(changed, k, dt, targets)?;
    let worst_slack = margins.worst_slack(targets);
    let beyond_any_design = if worst_slack < 0.0 { Beyond::of(&changed.plant, targets)? } else { None };
    let worst = match &beyond_any_design {
        Some(b) => b.describe(),
        None => margins.violations.first().cloned().unwrap_or_else(|| {
            margins.worst_mode().map_or_else(|| "rigid loop".into(), |w| format!("{} margin {:.1}", w.mode, w.margin))
        }),
    };
    Ok(Judged { margins, worst_slack, worst, beyond_any_design })
}

/// Every linear-model case at one point: the dispersions' extremes (`cases`) that act on a few
/// terms of the linear model (the others need the vehicle flown again).
pub fn at_point(
    plane: &PlaneLoop,
    controller: &PlaneController,
    dt: f64,
    targets: &Targets,
    (time_s, plane_name): (f64, &'static str),
    cases: &[(Parameter, f64)],
) -> Result<Vec<Sensitivity>, LtiError> {
    linear_cases(plane, cases)
        .map(|((parameter, factor), changed)| {
            assess(Case { time_s, plane: plane_name, parameter, factor }, &changed, controller, dt, targets)
        })
        .collect()
}

/// The extremes of `cases` that act on the linear model's terms, each with its changed plant (the
/// others need the vehicle flown again).
pub fn linear_cases<'a>(
    plane: &'a PlaneLoop,
    cases: &'a [(Parameter, f64)],
) -> impl Iterator<Item = ((Parameter, f64), PlaneLoop)> + 'a {
    cases
        .iter()
        .filter(|(parameter, _)| !parameter.is_flown_again())
        .map(|&(parameter, factor)| ((parameter, factor), plane.with_plant(perturb(&plane.plant, parameter, factor))))
}

/// A dispersion extreme that is beyond any design at some loops.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeyondExtreme {
    /// The `[dispersions]` field and its extreme value.
    pub field: &'static str,
    pub value: f64,
    /// At how many of the loops it was tried on (points and planes) no design could hold it.
    pub loops: usize,
    pub of_loops: usize,
    /// The first and last flight time of those loops, s.
    pub times_s: [f64; 2],
    /// The worst-ranked loop: its time, plane and limit.
    pub worst: String,
}

impl BeyondExtreme {
    /// `[dispersions] field at value`.
    pub fn name(&self) -> String {
        format!("[dispersions] {} at {}", self.field, self.value)
    }

    /// Its line of the closing summary.
    pub fn render(&self) -> String {
        format!(
            "{}: beyond any design at {} of {} loops ({:.1}-{:.1} s); at {}",
            self.name(),
            self.loops,
            self.of_loops,
            self.times_s[0],
            self.times_s[1],
            self.worst
        )
    }
}

/// The dispersions' extremes that are beyond any design somewhere, in the order of `cases` (the
/// ranking).
pub fn beyond_any_design(cases: &[Sensitivity]) -> Vec<BeyondExtreme> {
    let mut extremes: Vec<(Parameter, f64)> = Vec::new();
    for c in cases.iter().filter(|c| c.beyond_any_design.is_some()) {
        if !extremes.contains(&(c.parameter, c.factor)) {
            extremes.push((c.parameter, c.factor));
        }
    }
    extremes
        .into_iter()
        .map(|(parameter, value)| {
            let tried: Vec<&Sensitivity> =
                cases.iter().filter(|c| c.parameter == parameter && c.factor == value).collect();
            let beyond: Vec<&Sensitivity> = tried.iter().copied().filter(|c| c.beyond_any_design.is_some()).collect();
            let times_s = crate::stats::extent(beyond.iter().map(|c| c.time_s));
            let worst = beyond[0];
            let limit = worst.beyond_any_design.as_ref().map_or_else(String::new, Beyond::limit);
            BeyondExtreme {
                field: parameter.field(),
                value,
                loops: beyond.len(),
                of_loops: tried.len(),
                times_s,
                worst: format!("{:.2} s {}: {limit}", worst.time_s, worst.plane),
            }
        })
        .collect()
}
