//! The reference trajectory: the flight program flown by the full plant with the baseline
//! attitude loop, in calm air and with perfect sensors.
//!
//! Its state history (every controller tick, named channels) is what `gen` linearizes about:
//! saved as CSV and as the binary log (postcard), with a summary of the events a GNC engineer
//! checks first (maximum dynamic pressure with its time and Mach, maximum q-alpha, staging,
//! burnout).

use crate::baseline::Baseline;
use crate::coefficients::Coefficients;
use crate::error::ModelError;
use crate::log::LogFile;
use crate::model::Model;
use crate::scenario::Scenario;
use crate::sim::Simulation;
use crate::summary::Summary;
use serde::Serialize;

/// The reference history is kept at 10 Hz: fine enough to linearize about, small enough to read.
pub const LOG_PERIOD_US: u64 = 100_000;

/// State at the end of a burn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Burnout {
    pub engine: usize,
    pub time_s: f64,
    pub altitude_m: f64,
    pub speed_m_s: f64,
    pub flight_path_deg: f64,
}

/// The reference flight and its summary.
#[derive(Debug, Clone)]
pub struct Reference {
    pub log: LogFile,
    pub summary: Summary,
    pub burnouts: Vec<Burnout>,
}

/// Flies the reference trajectory over the vehicle's whole powered flight.
pub fn fly(model: &Model, modes: usize) -> Result<Reference, ModelError> {
    let coefficients = Coefficients::new(model, modes)?;
    let v = model.vehicle;
    let mut scenario = Scenario::nominal(model, v.end_time_s());
    scenario.sensor_noise = false;
    scenario.log_period_us = LOG_PERIOD_US;
    let mut controller = Baseline::new(model, &coefficients, scenario.controller_period_us as f64 * 1e-6);
    let mut sim = Simulation::new(model, &coefficients, scenario);
    let mut log = LogFile::new(sim.channel_names());
    let summary = sim.run(&mut controller, Some(&mut log));
    let column = |name: &str| log.names.iter().position(|n| n == name);
    let (t, alt, speed) = (column("t_s"), column("altitude_m"), column("airspeed_m_s"));
    let (vx, vy, vz, px, py, pz) = (
        column("vel_x_m_s"),
        column("vel_y_m_s"),
        column("vel_z_m_s"),
        column("pos_x_m"),
        column("pos_y_m"),
        column("pos_z_m"),
    );
    let mut burnouts = Vec::new();
    for (e, &cutoff) in model.burn.cutoff_s.iter().enumerate() {
        let row = log.rows.iter().rev().find(|r| t.is_some_and(|k| r[k] <= cutoff));
        if let (Some(r), Some(t), Some(alt), Some(speed), Some(vx), Some(vy), Some(vz), Some(px), Some(py), Some(pz)) =
            (row, t, alt, speed, vx, vy, vz, px, py, pz)
        {
            let v = nalgebra::Vector3::new(r[vx], r[vy], r[vz]);
            let p = nalgebra::Vector3::new(r[px], r[py], r[pz]);
            let gamma = (v.dot(&p) / (v.norm() * p.norm())).clamp(-1.0, 1.0).asin();
            burnouts.push(Burnout {
                engine: e,
                time_s: r[t],
                altitude_m: r[alt],
                speed_m_s: r[speed],
                flight_path_deg: gamma.to_degrees(),
            });
        }
    }
    burnouts.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    Ok(Reference { log, summary, burnouts })
}
