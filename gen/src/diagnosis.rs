//! Why a flight rings: the two diagnoses a flight that fails on a ringing mode gets, in a
//! campaign and in `gen design`'s verification flights.
//!
//! 1. The same flight again with the actuators' free play and bearing friction removed (the
//!    actuator the linear models keep, `Perturbation::smooth_actuators`), the same noise and
//!    turbulence: a mode that no longer rings is the free play's cycle, which only the
//!    describing-function check of `synth::free_play` sees.
//! 2. For the modes that still ring, the frequency domain's word: the vehicle's own linear loop
//!    at the time of the call, so the tool says whether the mode is the linear loop's doing (the
//!    frequency-domain verdict and the flight agree) or not (the monitor's call on that flight's
//!    forcing, or a nonlinearity the linear models do not carry).
//!
//! The linear loop is `gen design`'s verification for one vehicle, about its own flight: the
//! vehicle (its coefficients, the flight's perturbation, the actuators without free play) is
//! flown by fc-core on the tables in calm air without sensor noise, and linearized
//! (`Simulation::linearize`) at the centre of every window of the call; each plane's loop is
//! closed with the controller fc-core interpolates from the tables at that time
//! (`fc_core::schedule::Schedule`, the same segment and fraction). The baseline loop that flies
//! `gen linearize`'s reference does not hold every dispersed vehicle (it reads one gyro, and a
//! draw with the bending frequencies halved saturates it), the tables do wherever the call is
//! judged. A window where an actuator is at its limit is skipped (the linear model there is the
//! limiter's). What it gives is the mode's closed-loop damping ratio over its structural damping:
//! the least damped closed-loop pole in the band the monitor watches (the band-pass's half-power
//! band around the mode), the least over the call's windows. Below the monitor's
//! `RINGING_FRACTION` the linear loop too holds the mode up.

use crate::flight;
use crate::lti::margins::closed_loop_poles;
use crate::lti::{Lti, Signal};
use crate::synth::blend::GyroBlend;
use crate::synth::lqg::PlaneController;
use crate::synth::plane::{PlaneLoop, plane_name};
use crate::synth::verify::open_loop;
use fc_core::schedule::Schedule;
use fc_core::table::Table;
use plant_sim::Model;
use plant_sim::coefficients::Coefficients;
use plant_sim::linearize::Plane;
use plant_sim::ringing::{BAND_DAMPING, Ringing, WINDOW_S};
use plant_sim::scenario::{Perturbation, Scenario};
use plant_sim::sim::Simulation;
use plant_sim::summary::Summary;

/// What a flight failing on a ringing mode was found to be.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    /// The ringing modes that still fail the flight without the free play and friction.
    pub without_free_play: Vec<Ringing>,
    /// For those, the least of `damping_fractions` (NaN when no window had a linear model);
    /// `None` when none still rings.
    pub linear_damping_fraction: Option<f64>,
}

impl Diagnosis {
    /// What a results row and `flights.json` keep of a diagnosis: the modes that still ring, as
    /// their failure lines, and the linear loop's figure (both `None` without a diagnosis).
    pub fn fields(diagnosis: Option<Self>) -> (Option<Vec<String>>, Option<f64>) {
        match diagnosis {
            None => (None, None),
            Some(d) => (Some(d.without_free_play.iter().map(|r| r.to_string()).collect()), d.linear_damping_fraction),
        }
    }
}

/// The diagnosis of a flown scenario whose summary fails on a ringing mode (`None` for one that
/// does not). `what` names the flight in the one line printed when its linear loop cannot be had.
pub fn diagnose(
    model: &Model,
    coefficients: &Coefficients,
    tables: &[u8],
    scenario: &Scenario,
    summary: &Summary,
    what: &str,
) -> Result<Option<Diagnosis>, String> {
    let limits = &model.vehicle.spec.limits;
    if summary.failing_ringing(limits).next().is_none() {
        return Ok(None);
    }
    let perturbation = Perturbation { smooth_actuators: true, ..scenario.perturbation.clone() };
    let smooth = Scenario { perturbation: perturbation.clone(), ..scenario.clone() };
    let again = flight::fly(model, coefficients, tables, smooth)?.0;
    let without_free_play: Vec<Ringing> = again.failing_ringing(limits).cloned().collect();
    let linear_damping_fraction = (!without_free_play.is_empty()).then(|| {
        damping_fractions(model, coefficients, &perturbation, tables, &without_free_play).map_or_else(
            |e| {
                eprintln!("{what}: no linear loop for its ringing modes: {e}");
                f64::NAN
            },
            // NaN only when every call lacks a linear model (`f64::min` passes over NaN).
            |f| f.into_iter().fold(f64::NAN, f64::min),
        )
    });
    Ok(Some(Diagnosis { without_free_play, linear_damping_fraction }))
}

/// For each call, its mode's least closed-loop damping ratio over the call's windows, over the
/// mode's structural damping (negative: the linear loop is unstable there; NaN when no window
/// has a linear model: the flight diverged or held an actuator at its limit throughout).
pub fn damping_fractions(
    model: &Model,
    coefficients: &Coefficients,
    perturbation: &Perturbation,
    tables: &[u8],
    calls: &[Ringing],
) -> Result<Vec<f64>, String> {
    let table = Table::load(tables).map_err(|e| format!("the tables do not load: {e:?}"))?;
    let centres = |c: &Ringing| -> Vec<f64> {
        let n = ((c.to_s - c.from_s) / WINDOW_S).round().max(1.0) as usize;
        (0..n).map(|k| c.from_s + (k as f64 + 0.5) * WINDOW_S).collect()
    };
    let mut times: Vec<f64> = calls.iter().flat_map(centres).collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut scenario = Scenario::nominal(model, times.last().copied().unwrap_or(0.0));
    (scenario.sensor_noise, scenario.perturbation) = (false, perturbation.clone());
    let dt = scenario.controller_period_us as f64 * 1e-6;
    let mut sim = Simulation::new(model, coefficients, scenario);
    let mut flying = flight::controller(tables)?;
    let mut models: Vec<(f64, Lti)> = Vec::new();
    for &t in &times {
        sim.advance_to((t * 1e6).round() as u64, &mut flying, None);
        if !sim.summary.finite {
            break;
        }
        if sim.saturated_actuator().is_none() {
            models.push((t, sim.linearize(&[Plane::Pitch, Plane::Yaw])));
        }
    }
    let mut schedule = Schedule::new(&table).map_err(|e| format!("{e:?}"))?;
    calls
        .iter()
        .map(|call| {
            let plane = [Plane::Pitch, Plane::Yaw].into_iter().find(|&p| plane_name(p) == call.plane);
            let plane = plane.ok_or_else(|| format!("no plane `{}`", call.plane))?;
            let mut least = f64::NAN;
            for t in centres(call) {
                let Some((_, system)) = models.iter().find(|(at, _)| *at == t) else { continue };
                let (controller, blend) = controller_at(&table, &mut schedule, plane, t)?;
                let l = PlaneLoop::new(model.vehicle, system, plane, &model.burn.burning_at(t), t, blend)?;
                let open =
                    open_loop(&l, &controller.lti(dt).map_err(|e| e.to_string())?, dt).map_err(|e| e.to_string())?;
                let poles = closed_loop_poles(&open).map_err(|e| e.to_string())?;
                let name = format!("bending {}", call.mode);
                let mode = l.modes.iter().find(|m| m.name == name).ok_or_else(|| format!("the loop has no {name}"))?;
                least = least_damping_in_band(&poles, mode.omega_rad_s, dt).min(least);
            }
            Ok(least / call.structural_damping)
        })
        .collect()
}

/// The controller fc-core flies at `t` in `plane` and the gyro blend it measures with: the
/// bracketing points' gains and weights mixed by the schedule's fraction.
fn controller_at<'a>(
    table: &Table<'a>,
    schedule: &mut Schedule<'a>,
    plane: Plane,
    t: f64,
) -> Result<(PlaneController, GyroBlend), String> {
    let place = schedule.at(table, t as f32).map_err(|e| format!("{e:?}"))?;
    let i = schedule.segment();
    let last = table.points().saturating_sub(1);
    let p = match plane {
        Plane::Pitch => 0,
        Plane::Yaw => 1,
    };
    let point = |k: usize| table.point(k.min(last)).map_err(|e| format!("{e:?}"));
    let (lo, hi) = (point(i)?, point(i + 1)?);
    let n = usize::from(table.header.states);
    let states: Vec<Signal> = (1..=n).map(|k| Signal::from(format!("x{k}").as_str())).collect();
    let f = f64::from(place.fraction);
    let controller = PlaneController::from_gains(&lo.planes[p], states.clone())
        .lerp(&PlaneController::from_gains(&hi.planes[p], states), f);
    Ok((controller, GyroBlend::from_f32(lo.gyro_weights).mix(&GyroBlend::from_f32(hi.gyro_weights), f)))
}

/// The least damping ratio of the discrete closed-loop poles whose frequency lies in the
/// monitor's band around `omega_rad_s` (aliased into the sampled band when the mode is above
/// the Nyquist frequency). With no pole there, the pole nearest in frequency.
fn least_damping_in_band(poles: &[nalgebra::Complex<f64>], omega_rad_s: f64, dt: f64) -> f64 {
    let sampling = std::f64::consts::TAU / dt;
    let aliased = (omega_rad_s + 0.5 * sampling).rem_euclid(sampling) - 0.5 * sampling;
    let centre = aliased.abs();
    let continuous: Vec<(f64, f64)> = (poles.iter())
        .filter(|z| z.im >= 0.0 && z.norm() > 0.0)
        .map(|z| {
            let s = z.ln() / dt;
            (s.norm(), -s.re / s.norm())
        })
        .collect();
    let in_band = (continuous.iter())
        .filter(|(w, _)| (w / centre - 1.0).abs() <= BAND_DAMPING)
        .map(|&(_, zeta)| zeta)
        .fold(f64::INFINITY, f64::min);
    if in_band.is_finite() {
        return in_band;
    }
    let nearest = continuous.iter().min_by(|a, b| (a.0 - centre).abs().total_cmp(&(b.0 - centre).abs()));
    nearest.map_or(f64::NAN, |&(_, zeta)| zeta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Complex;

    #[test]
    fn the_band_takes_the_least_damped_pole_and_folds_an_aliased_mode() {
        let dt = 0.01;
        // Continuous poles at (omega, zeta), sampled: z = exp(s dt).
        let z = |w: f64, zeta: f64| (Complex::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt()) * dt).exp();
        let poles = [z(20.0, 0.3), z(21.0, 0.004), z(60.0, 0.001), z(150.0, 0.02)];
        assert!((least_damping_in_band(&poles, 20.0, dt) - 0.004).abs() < 1e-9);
        // 478.3 rad/s aliases to 628.3 - 478.3 = 150 rad/s at 100 Hz.
        let folded = std::f64::consts::TAU / dt - 150.0;
        assert!((least_damping_in_band(&poles, folded, dt) - 0.02).abs() < 1e-9);
        // Nothing within 15 % of 45 rad/s: the nearest pole in frequency (60 rad/s).
        assert!((least_damping_in_band(&poles, 45.0, dt) - 0.001).abs() < 1e-9);
    }
}
