//! Free play in the actuator linkage, by its describing function: the sustained oscillation the
//! linear verification cannot see.
//!
//! A compliant actuator's free play is a dead zone of half-width `delta` on the linkage's stretch
//! (rod angle minus nozzle angle). Driven by a sinusoid of amplitude `A > delta`, a dead zone
//! passes on the fundamental the fraction `N(u) = 1 - (2 / pi) (asin u + u sqrt(1 - u^2))`,
//! `u = delta / A`, of its input (Gelb and Vander Velde, *Multiple-Input Describing Functions and
//! Nonlinear System Design*, 1968, the dead-zone describing function): the linkage's spring and
//! damper act with the fraction `N` of their strength, from 0 inside the free play to 1 in large
//! motion. So the loop with free play behaves, at each amplitude, as the linear loop with its
//! linkage softened to `N`. If that loop is stable with the whole linkage and loses stability
//! below a fraction `rho*`, an oscillation at the crossing pole's frequency neither grows nor
//! decays where `N = rho*`: smaller motions grow (the loop is unstable there), larger ones decay.
//! That is the limit cycle a flight holds as a ringing mode where nothing else damps it
//! (docs/design.md: the example without its bearing friction).
//!
//! The check softens the linkage of the full-order plant (`with_linkage`, the linear model's own
//! spring and damping terms scaled) from the whole linkage down to a hundredth, takes the closed
//! loop's largest pole at each fraction, and reports the bands where it is unstable. The bearing
//! friction, which `gen linearize` drops too, is left out: it damps the nozzle's small motions,
//! so a band says what the free play can drive where the friction does not hold the nozzle, not
//! that it will (docs/design.md measures both on the example).

use super::plane::PlaneLoop;
use super::verify::open_loop;
use crate::lti::margins::closed_loop_poles;
use crate::lti::{Lti, LtiError, Signal};
use serde::Serialize;

/// Linkage fractions swept, from the whole linkage down to a hundredth (geometric, 24 steps).
fn linkage_fractions() -> impl Iterator<Item = f64> {
    (0..=24).map(|i| 10f64.powf(-2.0 * f64::from(i) / 24.0))
}

/// A band of linkage fractions where the softened loop is unstable: the free play can hold an
/// oscillation there, at the band's upper edge (its describing-function limit cycle).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FreePlayBand {
    /// The lowest and the highest swept fraction at which the loop is unstable.
    pub linkage_fraction: [f64; 2],
    /// The unstable pole's frequency at each, Hz.
    pub frequency_hz: [f64; 2],
    /// The plant mode nearest the band's frequencies (their geometric mean): the unstable pole
    /// is the nozzle's load resonance, lowered by the softened linkage, coupled with that mode.
    pub nearest_mode: String,
    /// The cycle's stretch amplitude over the free play's half-width, `A / delta`, at the upper
    /// edge.
    pub stretch_over_half_free_play: f64,
}

/// The dead zone's describing function at `u = delta / A` (0 < u <= 1).
pub fn dead_zone_gain(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    1.0 - std::f64::consts::FRAC_2_PI * (u.asin() + u * (1.0 - u * u).sqrt())
}

/// `u = delta / A` at which the dead zone passes the fraction `n` (0 < n < 1), by bisection.
pub fn free_play_ratio(n: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if dead_zone_gain(mid) > n { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// `plant` with every compliant actuator's linkage (its spring and damper) at `fraction` of its
/// strength. Each nozzle's acceleration row is the linkage's torque over the nozzle's inertia; the
/// other rows see the linkage only through that acceleration (the engine's inertial reaction), by
/// the factor their rod-angle column has to the nozzle row's.
pub fn with_linkage(plant: &Lti, fraction: f64) -> Lti {
    let mut p = plant.clone();
    for (g, nz) in linkages(plant) {
        let link = [g, g + 1, nz, nz + 1];
        let torque: Vec<f64> = link.iter().map(|&c| plant.a[(nz + 1, c)]).collect();
        // Row r of a matrix whose rod-angle entry is `reaction` times the nozzle row's.
        let soften = |m: &mut nalgebra::DMatrix<f64>, r: usize| {
            let reaction = if torque[0] != 0.0 { m[(r, g)] / torque[0] } else { 0.0 };
            for (&c, t) in link.iter().zip(&torque) {
                m[(r, c)] += reaction * (fraction - 1.0) * t;
            }
        };
        for r in (0..plant.order()).filter(|r| !link.contains(r)) {
            soften(&mut p.a, r);
        }
        for o in 0..plant.c.nrows() {
            soften(&mut p.c, o);
        }
        for (&c, t) in link.iter().zip(&torque) {
            p.a[(nz + 1, c)] = fraction * t;
        }
    }
    p
}

/// The (rod, nozzle) state indices of every compliant actuator of `plant`.
fn linkages(plant: &Lti) -> Vec<(usize, usize)> {
    let s = &plant.states;
    (0..s.len())
        .filter_map(|g| match &s[g] {
            Signal::Gimbal { plane, engine, rate: false } => {
                let nozzle = Signal::Nozzle { plane: *plane, engine: engine.clone(), rate: false };
                s.iter().position(|x| *x == nozzle).map(|nz| (g, nz))
            }
            _ => None,
        })
        .collect()
}

/// The largest closed-loop pole of `plane` under `controller` with the linkage at `fraction`:
/// its modulus and its frequency, rad/s.
fn worst_pole(plane: &PlaneLoop, controller: &Lti, dt: f64, fraction: f64) -> Result<(f64, f64), LtiError> {
    let l = open_loop(&plane.with_plant(with_linkage(&plane.plant, fraction)), controller, dt)?;
    let worst = closed_loop_poles(&l)?.into_iter().max_by(|a, b| a.norm().total_cmp(&b.norm()));
    Ok(worst.map_or((0.0, 0.0), |z| (z.norm(), z.arg().abs() / dt)))
}

/// The bands of linkage fraction, from the whole linkage down to a hundredth, where `plane`'s
/// loop under `controller` is unstable: none where the plant has no compliant actuator or where
/// the loop is already unstable with the whole linkage (the linear verification says so).
pub fn unstable_bands(plane: &PlaneLoop, controller: &Lti, dt: f64) -> Result<Vec<FreePlayBand>, LtiError> {
    if linkages(&plane.plant).is_empty() {
        return Ok(Vec::new());
    }
    let sweep = linkage_fractions()
        .map(|f| worst_pole(plane, controller, dt, f).map(|(radius, omega)| (f, radius >= 1.0, omega)))
        .collect::<Result<Vec<_>, _>>()?;
    if sweep[0].1 {
        return Ok(Vec::new());
    }
    let nearest = |omega: f64| {
        let by_distance = |m: &&super::plane::PlantMode| (omega / m.omega_rad_s).ln().abs();
        plane
            .modes
            .iter()
            .min_by(|a, b| by_distance(a).total_cmp(&by_distance(b)))
            .map_or("none".into(), |m| m.name.clone())
    };
    let bands = sweep
        .chunk_by(|a, b| a.1 == b.1)
        .filter(|run| run[0].1)
        .map(|run| {
            let (high, low) = (run[0], run[run.len() - 1]);
            FreePlayBand {
                linkage_fraction: [low.0, high.0],
                frequency_hz: [low.2, high.2].map(|w| w / std::f64::consts::TAU),
                nearest_mode: nearest((low.2 * high.2).sqrt()),
                stretch_over_half_free_play: 1.0 / free_play_ratio(high.0),
            }
        })
        .collect();
    Ok(bands)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dead zone's describing function: 1 without free play (u = 0), 0 at A = delta (u = 1),
    /// and the textbook value at A = 2 delta: 1 - (2 / pi)(pi / 6 + sqrt(3) / 4) = 0.391; its
    /// inverse recovers u.
    #[test]
    fn the_dead_zone_passes_what_gelb_and_vander_velde_say() {
        assert_eq!(dead_zone_gain(0.0), 1.0);
        assert!(dead_zone_gain(1.0).abs() < 1e-15);
        let half = 1.0 - std::f64::consts::FRAC_2_PI * (std::f64::consts::FRAC_PI_6 + 3f64.sqrt() / 4.0);
        assert!((dead_zone_gain(0.5) - half).abs() < 1e-15 && (half - 0.391).abs() < 1e-3);
        for u in [0.05, 0.3, 0.5, 0.9] {
            assert!((free_play_ratio(dead_zone_gain(u)) - u).abs() < 1e-12);
        }
    }
}
