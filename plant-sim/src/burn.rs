//! Propellant bookkeeping: which engine burns when, and how much propellant each tank holds.
//!
//! Tank k loses `flow_fraction_k * sum(mdot_e)` over the engines e that it feeds while they
//! burn. An engine burns from ignition until the first of: the end of its thrust curve, any of
//! its tanks running dry, or the separation of its stage. Because an engine cut off by one tank
//! stops draining its other tanks, cutoffs are found by iterating to a fixed point (each pass can
//! only move cutoffs earlier, so it ends after at most one pass per tank). With cutoffs known the
//! remaining mass at any time is closed-form, `m_k(t) = m_k(0) - f_k * sum_e used_e(t)`, which
//! keeps the mass exactly consistent between any two evaluations.

use crate::vehicle::Vehicle;

/// Burn windows and propellant state of a vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Burn {
    /// Flight time of each engine's ignition, in the order of the vehicle's engines.
    pub ignition_s: Vec<f64>,
    /// Flight time of each engine's cutoff.
    pub cutoff_s: Vec<f64>,
    /// Indices of the engines that drain each tank, in the order of the vehicle's tanks.
    feeds: Vec<Vec<usize>>,
}

impl Burn {
    /// Computes the cutoffs for a vehicle.
    pub fn new(v: &Vehicle) -> Self {
        let engines = &v.spec.engines;
        let ignition_s: Vec<f64> = engines.iter().map(|e| e.ignition_time_s).collect();
        let mut cutoff_s: Vec<f64> = engines
            .iter()
            .zip(&v.thrust)
            .map(|(e, c)| {
                let end = e.ignition_time_s + c.end_s();
                // Staging ends the burn of every engine it removes.
                v.spec
                    .stages
                    .iter()
                    .filter_map(|s| match (s.separation_station_m, s.separation_time_s) {
                        (Some(x), Some(t)) if e.gimbal_station_m > x => Some(t),
                        _ => None,
                    })
                    .fold(end, f64::min)
            })
            .collect();
        let feeds: Vec<Vec<usize>> = v
            .spec
            .tanks
            .iter()
            .map(|t| t.engines.iter().filter_map(|n| engines.iter().position(|e| &e.name == n)).collect())
            .collect();
        let mut burn = Self { ignition_s, cutoff_s: cutoff_s.clone(), feeds };
        for _ in 0..=v.spec.tanks.len() {
            let mut changed = false;
            for (k, tank) in v.spec.tanks.iter().enumerate() {
                if let Some(t_dry) = burn.dry_time_s(v, k, tank.initial_mass_kg) {
                    for &e in &burn.feeds[k] {
                        if t_dry < cutoff_s[e] - 1e-9 {
                            cutoff_s[e] = t_dry;
                            changed = true;
                        }
                    }
                }
            }
            burn.cutoff_s.clone_from(&cutoff_s);
            if !changed {
                break;
            }
        }
        burn
    }

    /// Propellant drawn from tank k by flight time t under the current cutoffs.
    fn drawn_kg(&self, v: &Vehicle, k: usize, t_s: f64) -> f64 {
        let fraction = v.spec.tanks[k].flow_fraction;
        self.feeds[k]
            .iter()
            .map(|&e| fraction * v.thrust[e].used_kg(t_s.min(self.cutoff_s[e]) - self.ignition_s[e]))
            .sum()
    }

    /// First time the tank runs dry under the current cutoffs, if it does.
    fn dry_time_s(&self, v: &Vehicle, k: usize, initial_kg: f64) -> Option<f64> {
        let end = self.feeds[k].iter().map(|&e| self.cutoff_s[e]).fold(0.0, f64::max);
        if self.drawn_kg(v, k, end) < initial_kg {
            return None;
        }
        let (mut lo, mut hi) = (0.0, end);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.drawn_kg(v, k, mid) < initial_kg { lo = mid } else { hi = mid }
        }
        Some(hi)
    }

    /// Propellant left in tank k at flight time t (never negative).
    pub fn remaining_kg(&self, v: &Vehicle, k: usize, t_s: f64) -> f64 {
        (v.spec.tanks[k].initial_mass_kg - self.drawn_kg(v, k, t_s)).max(0.0)
    }

    /// Which engines burn at flight time t, in the order of the vehicle's engines.
    pub fn burning_at(&self, t_s: f64) -> Vec<bool> {
        (0..self.ignition_s.len()).map(|e| self.burning(e, t_s)).collect()
    }

    /// Whether engine e burns at some moment of the flight interval [t0, t1].
    pub fn burns_during(&self, e: usize, t0_s: f64, t1_s: f64) -> bool {
        self.ignition_s[e] <= t1_s && self.cutoff_s[e] > t0_s
    }

    /// Whether engine e is burning at flight time t.
    pub fn burning(&self, e: usize, t_s: f64) -> bool {
        t_s >= self.ignition_s[e] && t_s < self.cutoff_s[e]
    }

    /// Vacuum thrust of engine e at t (0 when not burning).
    pub fn thrust_vac_n(&self, v: &Vehicle, e: usize, t_s: f64) -> f64 {
        if self.burning(e, t_s) { v.thrust[e].thrust_vac_n(t_s - self.ignition_s[e]) } else { 0.0 }
    }
}
