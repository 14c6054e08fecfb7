//! The controller's rate measurement as a blend of the vehicle's rate gyros.
//!
//! Two gyros at stations where bending mode 1 tilts the body axis in opposite senses read the
//! rigid rate alike and the mode with opposite signs: the blend `w a + (1 - w) b` with
//! `w = s_b / (s_b - s_a)` (`s` each gyro's reading per unit of the mode's modal rate) passes
//! the rigid rate with unit gain and cancels the mode (the practice of Saturn V's and Ares I's
//! rate-gyro blending). The weights come from the linearization's own output rows at each
//! schedule point, so they follow the mode shape as the propellant burns; fc-core interpolates
//! them between points as it does the gains, and the midpoints are verified with that
//! interpolation. Of several such pairs the one whose blend is least noisy is taken; with no
//! such pair (or one gyro, or `design.blend_gyros = false`) the first gyro measures alone.
//! Weights lie in [0, 1] by construction, which fc-core's loader requires.

use crate::lti::{Lti, Signal};
use crate::synth::plane::reading;
use fc_core::msg::MAX_GYROS;
use plant_sim::linearize::Plane;
use plant_sim::vehicle::Vehicle;
use plant_sim::vehicle::spec::SensorKind;

/// Weights of the frame's gyros (slot i: the vehicle's i-th rate gyro) in the rate measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroBlend {
    pub weights: [f64; MAX_GYROS],
}

impl GyroBlend {
    /// The first gyro alone.
    pub const FIRST: Self = Self { weights: [1.0, 0.0, 0.0, 0.0] };

    /// The blend that cancels bending mode 1 in `sys` (a linearization holding the pitch plane,
    /// every gyro's reading among its outputs), or `FIRST` where none can.
    pub fn cancelling_first_mode(v: &Vehicle, sys: &Lti) -> Self {
        if !v.spec.design.blend_gyros {
            return Self::FIRST;
        }
        let plane = Plane::Pitch;
        let mode = sys.states.iter().position(|s| *s == Signal::Bending { plane, mode: 1, rate: true });
        let gyros: Vec<(f64, f64)> = gyro_sensors(v)
            .map(|(i, s)| {
                let reading = reading(v, i, plane);
                let slope =
                    (mode.zip(sys.outputs.iter().position(|o| *o == reading))).map_or(0.0, |(j, r)| sys.c[(r, j)]);
                (slope, s.noise_std)
            })
            .collect();
        let mut best: Option<(f64, Self)> = None;
        for (a, &(sa, na)) in gyros.iter().enumerate() {
            for (b, &(sb, nb)) in gyros.iter().enumerate().skip(a + 1) {
                if sa * sb >= 0.0 {
                    continue;
                }
                let wa = sb / (sb - sa);
                let variance = (wa * na).powi(2) + ((1.0 - wa) * nb).powi(2);
                if best.is_none_or(|(v, _)| variance < v) {
                    let mut weights = [0.0; MAX_GYROS];
                    (weights[a], weights[b]) = (wa, 1.0 - wa);
                    best = Some((variance, Self { weights }));
                }
            }
        }
        best.map_or(Self::FIRST, |(_, blend)| blend)
    }

    /// The blend a fraction `f` of the way from `self` to `other`, as fc-core interpolates it.
    pub fn mix(&self, other: &Self, f: f64) -> Self {
        let mut weights = self.weights;
        for (w, o) in weights.iter_mut().zip(other.weights) {
            *w += f * (o - *w);
        }
        Self { weights }
    }

    /// Gyro `slot` alone.
    pub fn single(slot: usize) -> Self {
        let mut weights = [0.0; MAX_GYROS];
        if let Some(w) = weights.get_mut(slot) {
            *w = 1.0;
        }
        Self { weights }
    }

    /// What fc-core may measure with instead, with the same tables, when a gyro of this blend
    /// fails or is outvoted: each other of the vehicle's `gyros` (its first `MAX_GYROS` rate
    /// gyros) alone.
    pub fn fallbacks(&self, gyros: usize) -> Vec<Self> {
        (0..gyros.min(MAX_GYROS)).map(Self::single).filter(|single| single != self).collect()
    }

    /// The blend of fc-core's tables (`table::Point::gyro_weights`).
    pub fn from_f32(weights: [f32; MAX_GYROS]) -> Self {
        Self { weights: weights.map(f64::from) }
    }

    /// The weighed gyros: (frame slot, weight), in slot order.
    pub fn weighed(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.weights.iter().copied().enumerate().filter(|(_, w)| *w != 0.0)
    }

    /// The rate noise the estimator is designed for (rad/s): the largest of the blend's (each
    /// gyro's independent) and of each gyro it weighs, since fc-core falls back to one of them
    /// alone with the same tables when another fails. On the example that is a single gyro's:
    /// designed for the blend's lower noise (0.71 of it), the dispersed draws left unstable went
    /// from 14 to 49 of 2480 (docs/design.md).
    pub fn noise_rad_s(&self, v: &Vehicle) -> f64 {
        let noise: Vec<f64> = gyro_sensors(v).map(|(_, s)| s.noise_std).collect();
        let of = |g: usize| noise.get(g).copied().unwrap_or(0.0);
        let blended = self.weighed().map(|(g, w)| (w * of(g)).powi(2)).sum::<f64>().sqrt();
        self.weighed().map(|(g, _)| of(g)).fold(blended, f64::max)
    }
}

/// The vehicle's rate gyros in frame order: (index in `[[sensors]]`, sensor).
pub fn gyro_sensors(v: &Vehicle) -> impl Iterator<Item = (usize, &plant_sim::vehicle::spec::Sensor)> {
    v.spec.sensors.iter().enumerate().filter(|(_, s)| s.kind == SensorKind::RateGyro).take(MAX_GYROS)
}
