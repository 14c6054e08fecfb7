//! Where a rate gyro sees each bending mode, and on which side of the rigid body.
//!
//! A gimbal deflection puts a lateral force F on the beam at the gimbal station x_g. The rigid
//! body answers with the rotation rate `F (x_g - x_cg) / (I s)`; mode k (unit generalized mass)
//! adds `F phi_k(x_g) phi_k'(x_s) s / (s^2 + 2 zeta omega s + omega^2)` at a gyro at x_s. Above
//! both frequencies the two terms stand in the ratio
//!
//! `g_k(x_s) = phi_k(x_g) phi_k'(x_s) I / (x_g - x_cg)`,
//!
//! the mode's gain relative to the rigid body: positive, the mode is in phase with it (its zero
//! lies below its pole, the loop can phase-stabilize it); negative, out of phase (the pole comes
//! first, it must be gain-stabilized or the sensor moved); near zero, the gyro sits where the
//! mode's slope vanishes and barely sees it (NASA SP-8036, "Effects of structural flexibility on
//! launch vehicle control systems", 1970, on sensor location). The ratio does not depend on the
//! sign or scale of the mode shapes, nor on the coordinate's direction. The engine's inertia
//! (the tail-wags-dog force) and the aerodynamics are left out of this picture; the study's
//! margins have them.
//!
//! Mass, centre of mass and inertia come from the beam's own mass matrix
//! (`Beam::rigid_properties`, as the plant's coefficients take them).

use crate::report::six_digits;
use plant_sim::Model;
use plant_sim::error::ModelError;
use plant_sim::modes::ModeSet;
use serde::Serialize;

/// Spacing of the stations the slopes are given at, m.
const STATION_STEP_M: f64 = 0.5;

/// Each mode's slope and relative gain along the body at every schedule time.
#[derive(Debug, Clone, Serialize)]
pub struct Slopes {
    pub times_s: Vec<f64>,
    pub stations_m: Vec<f64>,
    /// The gimbal station of the first burning engine, per time.
    pub gimbal_station_m: Vec<f64>,
    pub cg_station_m: Vec<f64>,
    pub modes: Vec<ModeSlopes>,
}

/// One mode's slope `phi_k'` (unit generalized mass, 1/(m sqrt(kg))) and relative gain `g_k`,
/// indexed [time][station].
#[derive(Debug, Clone, Serialize)]
pub struct ModeSlopes {
    pub index: usize,
    pub freq_hz: Vec<f64>,
    pub slope: Vec<Vec<f64>>,
    pub relative_gain: Vec<Vec<f64>>,
}

/// `g_k(x_s)` of mode `k` of `set`, the force at `gimbal_m`.
pub fn relative_gain(set: &ModeSet, k: usize, gimbal_m: f64, sensor_m: f64) -> f64 {
    let (_, cg, inertia) = set.beam.rigid_properties();
    let dofs = &set.modes[k].dofs;
    let (at_gimbal, _) = set.beam.interpolate(dofs, gimbal_m);
    let (_, slope) = set.beam.interpolate(dofs, sensor_m);
    at_gimbal * slope * inertia / (gimbal_m - cg)
}

/// The slopes of the design's bending modes at the schedule times, every `STATION_STEP_M` along
/// the body and at the `also_m` stations (the study's).
pub fn slopes(model: &Model, count: usize, also_m: &[f64]) -> Result<Slopes, ModelError> {
    let v = model.vehicle;
    let times_s = v.schedule_times_s();
    let history = model.modes(&times_s, count)?;
    let (fore, aft) = (v.fore_station_m(), v.aft_station_m());
    let n = ((aft - fore) / STATION_STEP_M).round() as usize;
    let mut stations_m: Vec<f64> =
        (0..=n).map(|i| fore + (aft - fore) * i as f64 / n as f64).chain(also_m.iter().copied()).collect();
    stations_m.sort_by(f64::total_cmp);
    stations_m.dedup();
    let gimbal_station_m: Vec<f64> = times_s
        .iter()
        .map(|&t| {
            let burning = model.burn.burning_at(t);
            let e = burning.iter().position(|b| *b).unwrap_or(0);
            v.spec.engines[e].gimbal_station_m
        })
        .collect();
    let cg_station_m = history.sets.iter().map(|s| six_digits(s.beam.rigid_properties().1)).collect();
    let modes = (0..count)
        .map(|k| {
            let per_time = |f: &dyn Fn(&ModeSet, f64, f64) -> f64| -> Vec<Vec<f64>> {
                history
                    .sets
                    .iter()
                    .zip(&gimbal_station_m)
                    .map(|(set, &xg)| stations_m.iter().map(|&x| six_digits(f(set, xg, x))).collect())
                    .collect()
            };
            ModeSlopes {
                index: k + 1,
                freq_hz: history.sets.iter().map(|s| six_digits(s.modes[k].freq_hz())).collect(),
                slope: per_time(&|set, _, x| set.beam.interpolate(&set.modes[k].dofs, x).1),
                relative_gain: per_time(&|set, xg, x| relative_gain(set, k, xg, x)),
            }
        })
        .collect();
    Ok(Slopes { times_s, stations_m, gimbal_station_m, cg_station_m, modes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant_sim::beam::{Beam, BeamSpec};
    use plant_sim::vehicle::spec::MassMatrix;

    /// A uniform free-free beam against the closed form of its first mode (Blevins, "Formulas
    /// for natural frequency and mode shape", table 8-1):
    /// `Phi(x) = cosh bx + cos bx - s (sinh bx + sin bx)`, `bL = 4.73004074`, `s = 0.982502215`,
    /// `int Phi^2 = L`. With unit generalized mass `phi = Phi / sqrt(M)`, `I = M L^2 / 12`, the
    /// force at the aft end (`Phi(L) = 2`, the sign of `Phi(0)`) and `x_cg = L/2`:
    /// `g_1(x) = Phi(L) Phi'(x) L / 6`, which is -3.0983 at the nose, +3.0983 at the aft end
    /// and zero at mid-length.
    #[test]
    fn the_relative_gain_of_a_free_free_beam_is_the_closed_form() {
        let (length, xs) = (2.0, [0.0, 2.0]);
        let beam = Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: length,
            elements: 60,
            stations_m: &xs,
            mass_per_length_kg_m: &[3.0, 3.0],
            ei_n_m2: &[1.0, 1.0],
            ga_n: None,
            point_masses: vec![],
            line_masses: vec![],
            mass_matrix: MassMatrix::Consistent,
            zones: vec![],
            joints: vec![],
            axial_load: None,
        });
        let set = plant_sim::modes::solve(beam, 2, 0.0).unwrap();
        let (bl, s) = (4.730_040_74_f64, 0.982_502_215_f64);
        let b = bl / length;
        let d_phi = |x: f64| b * ((b * x).sinh() - (b * x).sin() - s * ((b * x).cosh() + (b * x).cos()));
        for x in [0.0, 0.3, 0.7, 1.0, 1.45, 2.0] {
            let exact = 2.0 * d_phi(x) * length / 6.0;
            let got = relative_gain(&set, 0, length, x);
            assert!((got - exact).abs() < 1e-4 * 3.1, "x = {x}: {got} against {exact}");
        }
        assert!((relative_gain(&set, 0, length, 0.0) + 3.0983).abs() < 1e-3);
    }
}
