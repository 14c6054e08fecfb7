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

use super::lqg::PlaneController;
use super::plane::PlaneLoop;
use super::verify::{Targets, verify};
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
    // Oscillator pairs (coordinate, its rate) of a kind.
    let pairs = |kind: fn(&Signal) -> bool| -> Vec<usize> {
        (0..n.saturating_sub(1))
            .filter(|&i| kind(&plant.states[i]) && plant.states[i].rate().as_ref() == Some(&plant.states[i + 1]))
            .collect()
    };
    let bending = |s: &Signal| matches!(s, Signal::Bending { .. });
    let slosh = |s: &Signal| matches!(s, Signal::Slosh { .. });
    match parameter {
        Parameter::BendingFrequency => {
            for i in pairs(bending) {
                p.a[(i + 1, i)] *= factor * factor;
            }
        }
        Parameter::ModalDamping => {
            for i in pairs(bending) {
                p.a[(i + 1, i + 1)] *= factor;
            }
        }
        Parameter::SloshFrequency => {
            for i in pairs(slosh) {
                p.a[(i + 1, i)] *= factor * factor;
            }
        }
        Parameter::SloshDamping => {
            for i in pairs(slosh) {
                p.a[(i + 1, i + 1)] *= factor;
            }
        }
        Parameter::SloshMass | Parameter::Inertia | Parameter::CnAlpha | Parameter::CenterOfPressure => {}
        Parameter::ActuatorBandwidth | Parameter::Thrust => {
            for g in pairs(|s| matches!(s, Signal::Gimbal { .. })) {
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
    /// What is worst: the first violation, or the smallest margin.
    pub worst: String,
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
    let m = verify(changed, &controller.lti(dt)?, dt, targets)?;
    let worst = m.violations.first().cloned().unwrap_or_else(|| {
        m.worst_mode().map_or_else(|| "rigid loop".to_string(), |w| format!("{} margin {:.1}", w.mode, w.margin))
    });
    Ok(Sensitivity {
        time_s: case.time_s,
        plane: case.plane,
        parameter: case.parameter,
        factor: case.factor,
        closed_loop_stable: m.closed_loop_stable,
        worst_slack: m.worst_slack(targets),
        worst,
    })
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
