//! Engines: vacuum thrust and mass flow against time from ignition, and thrust at altitude.
//!
//! Thrust at ambient pressure p is `T = T_vac - p * A_exit` (the momentum-plus-pressure thrust
//! of a fixed nozzle, Sutton, *Rocket Propulsion Elements*, eq. 2-14), never negative. The curve
//! is the engine's table (linear between rows) or a constant vacuum thrust and mass flow over a
//! burn time. Outside its burn the engine gives nothing; the actual cutoff (a tank running dry,
//! staging) is decided by `burn`.

use crate::interp;

/// Vacuum thrust and mass flow against time since ignition.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrustCurve {
    pub time_s: Vec<f64>,
    pub thrust_vac_n: Vec<f64>,
    pub mass_flow_kg_s: Vec<f64>,
}

impl ThrustCurve {
    /// A constant thrust and mass flow from 0 to `burn_time_s`.
    pub fn constant(thrust_vac_n: f64, mass_flow_kg_s: f64, burn_time_s: f64) -> Self {
        Self {
            time_s: vec![0.0, burn_time_s],
            thrust_vac_n: vec![thrust_vac_n; 2],
            mass_flow_kg_s: vec![mass_flow_kg_s; 2],
        }
    }

    /// Last time of the curve (the nominal burn time).
    pub fn end_s(&self) -> f64 {
        *self.time_s.last().unwrap_or(&0.0)
    }

    fn burning(&self, tau_s: f64) -> bool {
        tau_s >= 0.0 && tau_s <= self.end_s()
    }

    /// Vacuum thrust `tau_s` after ignition (0 outside the curve).
    pub fn thrust_vac_n(&self, tau_s: f64) -> f64 {
        if self.burning(tau_s) { interp::linear(&self.time_s, &self.thrust_vac_n, tau_s) } else { 0.0 }
    }

    /// Propellant used from ignition to `tau_s` after it.
    pub fn used_kg(&self, tau_s: f64) -> f64 {
        interp::integral(&self.time_s, &self.mass_flow_kg_s, 0.0, tau_s.clamp(0.0, self.end_s()))
    }
}

/// Thrust at ambient pressure from the vacuum thrust and the nozzle exit area.
pub fn thrust_at_pressure_n(thrust_vac_n: f64, exit_area_m2: f64, pressure_pa: f64) -> f64 {
    if thrust_vac_n <= 0.0 { 0.0 } else { (thrust_vac_n - pressure_pa * exit_area_m2).max(0.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_curve_uses_flow_times_time() {
        let c = ThrustCurve::constant(1.0e6, 300.0, 100.0);
        assert_eq!(c.thrust_vac_n(50.0), 1.0e6);
        assert_eq!(c.thrust_vac_n(100.5), 0.0);
        assert!((c.used_kg(40.0) - 12_000.0).abs() < 1e-9);
        assert!((c.used_kg(500.0) - 30_000.0).abs() < 1e-9);
    }

    #[test]
    fn pressure_thrust_loss() {
        assert_eq!(thrust_at_pressure_n(1.0e6, 1.0, 101_325.0), 1.0e6 - 101_325.0);
        assert_eq!(thrust_at_pressure_n(0.0, 1.0, 101_325.0), 0.0);
    }
}
