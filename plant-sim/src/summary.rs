//! What a run reports: its peaks and events, and what it exceeded of the vehicle's limits.

/// Peak values and events of a run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Summary {
    pub duration_s: f64,
    pub steps: u64,
    pub liftoff_s: f64,
    pub max_dynamic_pressure_pa: f64,
    pub max_q_time_s: f64,
    pub max_q_mach: f64,
    pub max_q_alpha_pa_rad: f64,
    /// Largest total angle of attack while the dynamic pressure exceeds 1 kPa.
    pub max_alpha_deg: f64,
    pub max_gimbal_deg: f64,
    pub max_gimbal_rate_deg_s: f64,
    pub max_rate_deg_s: f64,
    pub max_bending_eta: f64,
    pub max_slosh_m: f64,
    /// Largest angle between the body attitude and the attitude program, at the controller ticks.
    pub max_attitude_error_deg: f64,
    /// Commands after lift-off that reported a fault or a mode other than nominal.
    pub fault_ticks: u64,
    pub staging_times_s: Vec<f64>,
    pub final_altitude_m: f64,
    pub final_speed_m_s: f64,
    pub final_mass_kg: f64,
    /// Whether every state stayed finite.
    pub finite: bool,
    /// Bending modes the loop kept oscillating (`ringing`).
    pub ringing: Vec<crate::ringing::Ringing>,
    /// The bending moment's peak at each of the vehicle file's stations (`loads`), after
    /// lift-off.
    pub bending_moments: Vec<MomentPeak>,
    /// The per-second peaks for a campaign's envelope plots (not in the JSON summary).
    #[serde(skip)]
    pub envelope: crate::envelope::Envelope,
}

/// The largest bending moment at a station (both planes combined) and when it occurred.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct MomentPeak {
    /// The station as the vehicle file gives it (the cut is at the beam node nearest it).
    pub station_m: f64,
    pub max_n_m: f64,
    pub time_s: f64,
}

impl Summary {
    /// The bending moment peaks as a line, `bending moment 1.234e6 N m at 17 m (57.7 s), ...`
    /// (empty without stations).
    pub fn bending_moment_line(&self) -> String {
        if self.bending_moments.is_empty() {
            return String::new();
        }
        let peaks: Vec<String> = self
            .bending_moments
            .iter()
            .map(|p| format!("{:.3e} N m at {} m ({:.1} s)", p.max_n_m, p.station_m, p.time_s))
            .collect();
        format!("bending moment {}", peaks.join(", "))
    }

    /// The largest share of an allowable bending moment that a ringing mode carried (0 without
    /// a ringing mode or without allowables).
    pub fn max_ringing_moment_fraction(&self) -> f64 {
        self.ringing.iter().filter_map(|r| r.moment).map(|m| m.fraction).fold(0.0, f64::max)
    }

    /// The ringing modes that fail the flight: those at or above the limits' ringing floor.
    pub fn failing_ringing<'a>(
        &'a self,
        limits: &crate::vehicle::spec::FlightLimits,
    ) -> impl Iterator<Item = &'a crate::ringing::Ringing> {
        let floor = limits.ringing_floor();
        self.ringing.iter().filter(move |r| r.fails(floor))
    }

    /// What the flight exceeded: each vehicle-file limit that is set, the gimbal limit (a gimbal
    /// at its stop has lost authority), commands with faults, a non-finite state, a ringing
    /// bending mode. Empty when the flight passes.
    pub fn exceeded(&self, limits: &crate::vehicle::spec::FlightLimits, gimbal_limit_deg: f64) -> Vec<String> {
        let mut out = Vec::new();
        if !self.finite {
            out.push(format!("the state became non-finite at {:.2} s", self.duration_s));
        }
        let checks = [
            ("attitude error", self.max_attitude_error_deg, limits.attitude_error_deg, "deg"),
            ("angle of attack", self.max_alpha_deg, limits.alpha_deg, "deg"),
            ("q-alpha", self.max_q_alpha_pa_rad, limits.q_alpha_pa_rad, "Pa rad"),
            ("gimbal", self.max_gimbal_deg, Some(gimbal_limit_deg), "deg"),
            ("modal amplitude", self.max_bending_eta, limits.modal_amplitude, ""),
        ];
        for (what, value, limit, unit) in checks {
            // A value not below its limit, or NaN, exceeds it.
            if let Some(limit) = limit.filter(|&l| value.partial_cmp(&l) != Some(std::cmp::Ordering::Less)) {
                let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
                out.push(format!("{what} {value:.2}{unit} (limit {limit:.2})"));
            }
        }
        for (peak, limit) in self.bending_moments.iter().zip(&limits.bending_moment) {
            if let Some(l) = limit.limit_n_m.filter(|&l| peak.max_n_m.partial_cmp(&l) != Some(std::cmp::Ordering::Less))
            {
                out.push(format!(
                    "bending moment at {} m {:.4e} N m at {:.1} s (limit {l:.4e})",
                    peak.station_m, peak.max_n_m, peak.time_s
                ));
            }
        }
        if self.fault_ticks > 0 {
            out.push(format!("{} commands after lift-off reported faults", self.fault_ticks));
        }
        out.extend(self.failing_ringing(limits).map(|r| r.to_string()));
        out
    }
}
