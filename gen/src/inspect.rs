//! The model at a flight time, as the `gen model`, `gen modes` and `gen slosh` commands show it.
//!
//! Each report is a serde struct (the `--json` output, field names as in `docs/cli.md`) with a
//! human-readable rendering beside it, so both outputs always carry the same numbers.

use plant_sim::ascent::FlightCondition;
use plant_sim::mass::MassProperties;
use plant_sim::model::{Aero, ModeHistory};
use plant_sim::provenance::Source;
use plant_sim::slosh::TankSlosh;
use plant_sim::updating::Update;
use plant_sim::{Model, ModelError};
use serde::Serialize;
use std::fmt::Write;

/// One mode in the modes JSON.
#[derive(Debug, Clone, Serialize)]
pub struct ModeShape {
    pub index: usize,
    pub freq_hz: f64,
    pub damping: f64,
    pub generalized_mass_kg: f64,
    /// Smallest MAC with the same mode at the previous tracking step (1 at a stage start).
    pub tracking_mac: f64,
    pub stations_m: Vec<f64>,
    pub shape: Vec<f64>,
    pub slope: Vec<f64>,
}

/// `gen modes --time T`.
#[derive(Debug, Clone, Serialize)]
pub struct ModesReport {
    pub time_s: f64,
    pub modes: Vec<ModeShape>,
}

/// One mode's frequency over time in `gen modes --times`.
#[derive(Debug, Clone, Serialize)]
pub struct ModeSeries {
    pub index: usize,
    pub freq_hz: Vec<f64>,
    pub damping: Vec<f64>,
    pub tracking_mac: Vec<f64>,
}

/// `gen modes --times a:b:n`.
#[derive(Debug, Clone, Serialize)]
pub struct ModesTable {
    pub times_s: Vec<f64>,
    pub modes: Vec<ModeSeries>,
}

/// `gen slosh --time T`.
#[derive(Debug, Clone, Serialize)]
pub struct SloshReport {
    pub time_s: f64,
    pub axial_accel_m_s2: f64,
    pub tanks: Vec<TankSlosh>,
}

/// A short mode entry inside the model report.
#[derive(Debug, Clone, Serialize)]
pub struct ModeSummary {
    pub index: usize,
    pub freq_hz: f64,
    pub damping: f64,
}

/// `gen model --time T`.
#[derive(Debug, Clone, Serialize)]
pub struct ModelReport {
    pub vehicle: String,
    pub time_s: f64,
    pub flight: Option<FlightCondition>,
    pub mass: MassProperties,
    pub aero: Option<Aero>,
    pub modes: Vec<ModeSummary>,
    pub slosh: Vec<TankSlosh>,
    /// The structure updated to the vehicle's vibration tests, if it has any.
    pub structural_update: Option<Update>,
    pub sources: Vec<Source>,
    pub warnings: Vec<String>,
}

/// Mode shapes at one time, sampled at the beam nodes.
pub fn modes_report(model: &Model, t_s: f64, count: usize) -> Result<ModesReport, ModelError> {
    let history = model.modes(&[t_s], count)?;
    Ok(ModesReport { time_s: t_s, modes: shapes(&history, 0) })
}

/// The modes of `history` at its `at`-th time, sampled at the beam nodes.
pub(crate) fn shapes(history: &ModeHistory, at: usize) -> Vec<ModeShape> {
    let set = &history.sets[at];
    set.modes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let mut mx = vec![0.0; m.dofs.len()];
            set.beam.m.mul(&m.dofs, &mut mx);
            ModeShape {
                index: k + 1,
                freq_hz: m.freq_hz(),
                damping: history.damping[at][k],
                generalized_mass_kg: mx.iter().zip(&m.dofs).map(|(a, b)| a * b).sum(),
                tracking_mac: history.tracking_mac[at][k],
                stations_m: set.beam.nodes_m.clone(),
                shape: m.dofs.iter().step_by(2).copied().collect(),
                slope: m.dofs.iter().skip(1).step_by(2).copied().collect(),
            }
        })
        .collect()
}

/// Frequencies over a list of times.
pub fn modes_table(model: &Model, times_s: &[f64], count: usize) -> Result<ModesTable, ModelError> {
    let history = model.modes(times_s, count)?;
    let modes = (0..count)
        .map(|k| ModeSeries {
            index: k + 1,
            freq_hz: history.sets.iter().map(|s| s.modes.get(k).map_or(f64::NAN, |m| m.freq_hz())).collect(),
            damping: history.damping.iter().map(|d| d.get(k).copied().unwrap_or(f64::NAN)).collect(),
            tracking_mac: history.tracking_mac.iter().map(|d| d.get(k).copied().unwrap_or(f64::NAN)).collect(),
        })
        .collect();
    Ok(ModesTable { times_s: history.times_s, modes })
}

pub fn slosh_report(model: &Model, t_s: f64) -> Result<SloshReport, ModelError> {
    model.check_time(t_s)?;
    Ok(SloshReport { time_s: t_s, axial_accel_m_s2: model.flight(t_s).axial_accel_m_s2, tanks: model.slosh(t_s) })
}

pub fn model_report(model: &Model, t_s: f64, count: usize) -> Result<ModelReport, ModelError> {
    model.check_time(t_s)?;
    let history = model.modes(&[t_s], count)?;
    let v = model.vehicle;
    Ok(ModelReport {
        vehicle: v.spec.vehicle.name.clone(),
        time_s: t_s,
        flight: (!v.spec.engines.is_empty()).then(|| model.flight(t_s)),
        mass: model.mass(t_s),
        aero: model.aero(t_s),
        modes: shapes(&history, 0)
            .into_iter()
            .map(|m| ModeSummary { index: m.index, freq_hz: m.freq_hz, damping: m.damping })
            .collect(),
        slosh: model.slosh(t_s),
        structural_update: model.structural_update.clone().and_then(Result::ok),
        sources: model.sources(),
        warnings: v.warnings.clone(),
    })
}

// ---- Human-readable renderings -------------------------------------------------------------

fn slosh_lines(out: &mut String, tanks: &[TankSlosh]) {
    let _ = writeln!(
        out,
        "  {:<20} {:>3} {:>9} {:>10} {:>9} {:>11} {:>9}",
        "tank", "n", "freq_Hz", "mass_kg", "length_m", "hinge_x_m", "damping"
    );
    for t in tanks {
        for p in &t.pendulums {
            let _ = writeln!(
                out,
                "  {:<20} {:>3} {:>9.4} {:>10.1} {:>9.4} {:>11.3} {:>9.5}",
                t.tank, p.harmonic, p.freq_hz, p.mass_kg, p.length_m, p.hinge_station_m, p.damping
            );
        }
        let _ = writeln!(
            out,
            "  {:<20} fixed {:>10.1} kg at x = {:.3} m (liquid {:.1} kg, depth {:.3} m)",
            t.tank, t.fixed_mass_kg, t.fixed_mass_station_m, t.liquid_mass_kg, t.depth_m
        );
    }
}

fn update_lines(out: &mut String, u: &Update) {
    let _ = writeln!(
        out,
        "structure updated to the vibration tests ({} iterations; rms frequency error {:.2} % -> {:.2} %)",
        u.iterations, u.rms_freq_error_before_pct, u.rms_freq_error_after_pct
    );
    let _ = writeln!(
        out,
        "  {:>7} {:>5} {:>11} {:>10} {:>9} {:>11} {:>10}",
        "test_s", "mode", "measured_Hz", "before_Hz", "after_Hz", "MAC_before", "MAC_after"
    );
    let mac = |m: Option<f64>| m.map_or("-".to_owned(), |m| format!("{m:.4}"));
    for m in &u.modes {
        let _ = writeln!(
            out,
            "  {:>7} {:>5} {:>11.3} {:>10.3} {:>9.3} {:>11} {:>10}",
            m.test_time_s,
            m.model_mode,
            m.measured_hz,
            m.before_hz,
            m.after_hz,
            mac(m.mac_before),
            mac(m.mac_after)
        );
    }
    let _ = writeln!(out, "  {:<20} {:<24} {:>12} {:>12}", "parameter", "kind", "before", "after");
    for p in &u.parameters {
        let value = |v: f64| if v.abs() < 1e3 { format!("{v:.4}") } else { format!("{v:.4e}") };
        let _ = writeln!(out, "  {:<20} {:<24} {:>12} {:>12}", p.name, p.kind, value(p.before), value(p.after));
    }
}

impl ModelReport {
    pub fn render(&self) -> String {
        let mut o = String::new();
        let _ =
            writeln!(o, "{} at t = {} s", if self.vehicle.is_empty() { "vehicle" } else { &self.vehicle }, self.time_s);
        if let Some(f) = &self.flight {
            let _ = writeln!(o, "flight condition (point-mass ascent estimate)");
            let _ = writeln!(
                o,
                "  altitude {:.0} m, speed {:.1} m/s, Mach {:.3}, q {:.0} Pa, flight path {:.2} deg",
                f.altitude_m, f.speed_m_s, f.mach, f.dynamic_pressure_pa, f.flight_path_deg
            );
            let _ = writeln!(
                o,
                "  thrust {:.0} N, drag {:.0} N, axial acceleration {:.3} m/s^2",
                f.thrust_n, f.drag_n, f.axial_accel_m_s2
            );
        }
        let m = &self.mass;
        let _ = writeln!(o, "mass properties");
        let _ = writeln!(
            o,
            "  mass {:.1} kg (dry {:.1}, propellant {:.1}), CG x = {:.3} m, pitch/yaw inertia {:.4e} kg m^2",
            m.mass_kg, m.dry_mass_kg, m.propellant_kg, m.cg_station_m, m.pitch_inertia_kg_m2
        );
        for i in &m.items {
            let _ = writeln!(o, "  {:<26} {:>12.1} kg at x = {:>8.3} m", i.name, i.mass_kg, i.cg_station_m);
        }
        if let Some(a) = &self.aero {
            let c = &a.coefficients;
            let _ = writeln!(
                o,
                "aerodynamics (S_ref {:.3} m^2, d_ref {:.3} m)",
                a.reference_area_m2, a.reference_diameter_m
            );
            let _ = writeln!(
                o,
                "  C_N_alpha {:.4} /rad, x_cp {:.3} m, C_m_alpha {:.4} /rad, C_m_q {:.3}, C_D {:.3}",
                c.cn_alpha_per_rad, c.x_cp_m, c.cm_alpha_per_rad, c.cmq, a.drag_coefficient
            );
            let verdict = if a.static_margin_cal < 0.0 { "statically unstable" } else { "statically stable" };
            let _ = writeln!(
                o,
                "  static margin {:.2} calibres ({verdict}), rigid divergence root {:.4} rad/s",
                a.static_margin_cal, a.divergence_rad_s
            );
        }
        let _ = writeln!(o, "bending modes (each lateral plane)");
        for md in &self.modes {
            let _ = writeln!(o, "  mode {}: {:.4} Hz, damping {:.4}", md.index, md.freq_hz, md.damping);
        }
        if !self.slosh.is_empty() {
            let _ = writeln!(o, "slosh pendulums (each lateral plane)");
            slosh_lines(&mut o, &self.slosh);
        }
        if let Some(u) = &self.structural_update {
            update_lines(&mut o, u);
        }
        let _ = writeln!(o, "sources");
        for s in &self.sources {
            let _ = writeln!(o, "  {:<40} {:<10} {}", s.quantity, format!("{:?}", s.origin).to_lowercase(), s.detail);
        }
        o
    }
}

impl ModesReport {
    pub fn render(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "bending modes at t = {} s (unit generalized mass; aft-end translation positive at the stage start)",
            self.time_s
        );
        let _ = writeln!(
            o,
            "  {:>4} {:>10} {:>9} {:>9} {:>12} {:>12}",
            "mode", "freq_Hz", "damping", "MAC", "shape_fwd", "shape_aft"
        );
        for m in &self.modes {
            let _ = writeln!(
                o,
                "  {:>4} {:>10.4} {:>9.4} {:>9.5} {:>12.4e} {:>12.4e}",
                m.index,
                m.freq_hz,
                m.damping,
                m.tracking_mac,
                m.shape.first().copied().unwrap_or(0.0),
                m.shape.last().copied().unwrap_or(0.0)
            );
        }
        o
    }
}

impl ModesTable {
    pub fn render(&self) -> String {
        let mut o = String::new();
        let _ = write!(o, "{:>9}", "time_s");
        for m in &self.modes {
            let _ = write!(o, " {:>10}", format!("f{}_Hz", m.index));
        }
        let _ = writeln!(o, " {:>9}", "min_MAC");
        for (i, t) in self.times_s.iter().enumerate() {
            let _ = write!(o, "{t:>9.2}");
            for m in &self.modes {
                let _ = write!(o, " {:>10.4}", m.freq_hz[i]);
            }
            let mac = self.modes.iter().map(|m| m.tracking_mac[i]).fold(1.0, f64::min);
            let _ = writeln!(o, " {mac:>9.5}");
        }
        o
    }
}

impl SloshReport {
    pub fn render(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(o, "slosh at t = {} s, axial acceleration {:.3} m/s^2", self.time_s, self.axial_accel_m_s2);
        slosh_lines(&mut o, &self.tanks);
        o
    }
}

/// `gen trajectory`: the events of the reference flight.
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryReport {
    pub csv: String,
    pub binary: String,
    pub rows: usize,
    pub summary: plant_sim::summary::Summary,
    pub burnouts: Vec<plant_sim::trajectory::Burnout>,
    pub engines: Vec<String>,
}

impl TrajectoryReport {
    pub fn new(
        vehicle: &plant_sim::Vehicle,
        reference: &plant_sim::trajectory::Reference,
        csv: &std::path::Path,
        binary: &std::path::Path,
    ) -> Self {
        Self {
            csv: csv.display().to_string(),
            binary: binary.display().to_string(),
            rows: reference.log.rows.len(),
            summary: reference.summary.clone(),
            burnouts: reference.burnouts.clone(),
            engines: vehicle.spec.engines.iter().map(|e| e.name.clone()).collect(),
        }
    }

    pub fn render(&self) -> String {
        let s = &self.summary;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "reference trajectory: {} s flown, {} rows in {} (binary {})",
            s.duration_s, self.rows, self.csv, self.binary
        );
        let _ = writeln!(
            o,
            "  max dynamic pressure {:.0} Pa at {:.1} s, Mach {:.2}",
            s.max_dynamic_pressure_pa, s.max_q_time_s, s.max_q_mach
        );
        let _ = writeln!(
            o,
            "  max q-alpha {:.0} Pa rad, max angle of attack above 1 kPa {:.2} deg",
            s.max_q_alpha_pa_rad, s.max_alpha_deg
        );
        let _ = writeln!(o, "  staging at {:?} s", s.staging_times_s);
        for b in &self.burnouts {
            let _ = writeln!(
                o,
                "  burnout of {}: t = {:.1} s, altitude {:.0} m, speed {:.1} m/s, flight path {:.2} deg",
                self.engines.get(b.engine).map_or("?", String::as_str),
                b.time_s,
                b.altitude_m,
                b.speed_m_s,
                b.flight_path_deg
            );
        }
        let _ = writeln!(
            o,
            "  final: altitude {:.0} m, speed {:.1} m/s, mass {:.0} kg",
            s.final_altitude_m, s.final_speed_m_s, s.final_mass_kg
        );
        o
    }
}
