//! The closing verification of `gen design`: the nonlinear flexible plant flown with fc-core's
//! tick running the tables just written (software in the loop), in calm air and through a wind.
//!
//! The same code path as `plant-sim run --tables`: the table is loaded through fc-core's
//! validating loader, the controller is `fc_core::tick::Controller`, every command is digested
//! (`fc_core::port::Digested`) so that later runs can be compared bit for bit.

use fc_core::port::{ControllerPort, Digested};
use fc_core::table::Table;
use plant_sim::Model;
use plant_sim::coefficients::Coefficients;
use plant_sim::log::LogFile;
use plant_sim::ringing::RINGING_FRACTION;
use plant_sim::scenario::Scenario;
use plant_sim::sim::Simulation;
use plant_sim::summary::Summary;
use plant_sim::wind::Wind;
use serde::Serialize;

/// One verification flight.
#[derive(Debug, Clone, Serialize)]
pub struct Flight {
    /// `calm` or the wind file's name.
    pub case: String,
    pub summary: Summary,
    pub command_digest: String,
    /// The gimbal limit of the commanded engines, deg.
    pub gimbal_limit_deg: f64,
    /// What the flight exceeded (`Summary::exceeded`): the vehicle file's limits, the gimbal
    /// limit, faulted commands.
    pub exceeded: Vec<String>,
    pub pass: bool,
    /// For a flight that fails on a ringing mode (`diagnosis`): the ringing modes that still fail
    /// it without the actuators' free play and friction (empty: the free play's cycle).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ringing_without_free_play: Option<Vec<String>>,
    /// For those that still ring, their linear loop's least closed-loop damping over the
    /// structural damping (below `RINGING_FRACTION`: the linear loop holds them up too).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ringing_linear_damping_fraction: Option<f64>,
}

/// How often a verification flight's history is sampled for the report, us: 20 Hz resolves
/// the rigid body, the slosh and the first bending mode (the log of `plant-sim run --log` has
/// every tick).
pub const HISTORY_PERIOD_US: u64 = 50_000;

/// A verification flight's logged channels (the names of `plant-sim run --log`) every
/// `HISTORY_PERIOD_US`, column by column, to six significant digits: the report's time
/// histories and its any-variable plot.
#[derive(Debug, Clone, Serialize)]
pub struct History {
    pub case: String,
    pub period_s: f64,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl History {
    fn new(case: &str, log: &LogFile) -> Self {
        let columns = (0..log.names.len())
            .map(|k| log.rows.iter().map(|row| crate::report::six_digits(row[k])).collect())
            .collect();
        Self { case: case.to_owned(), period_s: HISTORY_PERIOD_US as f64 * 1e-6, names: log.names.clone(), columns }
    }
}

/// The verification flight's conditions: the first-stage burn through `wind`, noise from `seed`.
pub fn first_stage(model: &Model, wind: &Wind, seed: u64) -> Scenario {
    let mut scenario = Scenario::nominal(model, model.vehicle.first_stage_end_s());
    scenario.seed = seed;
    scenario.wind = wind.clone();
    scenario
}

/// fc-core's controller running `tables`, loaded through its validating loader.
pub fn controller(tables: &[u8]) -> Result<fc_core::tick::Controller<'_>, String> {
    let table = Table::load(tables).map_err(|e| format!("the tables do not load: {e:?}"))?;
    fc_core::tick::Controller::new(table).map_err(|e| format!("{e:?}"))
}

/// One flight with fc-core running `tables` in this process: the summary and the digest of
/// every command.
pub fn fly(
    model: &Model,
    coefficients: &Coefficients,
    tables: &[u8],
    scenario: Scenario,
) -> Result<(Summary, u64), String> {
    Ok(fly_with(model, coefficients, &mut controller(tables)?, scenario))
}

/// One flight with any controller (in this process or behind a bridge): the summary and the
/// digest of every command.
pub fn fly_with(
    model: &Model,
    coefficients: &Coefficients,
    controller: &mut dyn ControllerPort,
    scenario: Scenario,
) -> (Summary, u64) {
    let (summary, digest, _) = fly_logged(model, coefficients, controller, scenario, false);
    (summary, digest)
}

/// `fly_with`, with the log of the scenario's log period when `log` is set.
fn fly_logged(
    model: &Model,
    coefficients: &Coefficients,
    controller: &mut dyn ControllerPort,
    scenario: Scenario,
    log: bool,
) -> (Summary, u64, Option<LogFile>) {
    let mut digested = Digested::new(controller);
    let mut sim = Simulation::new(model, coefficients, scenario);
    let mut file = log.then(|| LogFile::new(sim.channel_names()));
    let summary = sim.run(&mut digested, file.as_mut());
    (summary, digested.digest.value(), file)
}

/// Flies the first-stage burn with the tables, seed 1, once per case (in parallel): each
/// flight with its history.
pub fn verify(model: &Model, tables: &[u8], cases: &[(String, Wind)]) -> Result<Vec<(Flight, History)>, String> {
    use rayon::prelude::*;
    let coefficients = Coefficients::new(model, model.vehicle.spec.design.bending_modes).map_err(|e| e.to_string())?;
    let limit = Table::load(tables).map_err(|e| format!("the tables do not load: {e:?}"))?.limits.gimbal_rad;
    let gimbal_limit_deg = f64::from(limit).to_degrees();
    cases
        .par_iter()
        .map(|(case, wind)| {
            let mut scenario = first_stage(model, wind, 1);
            scenario.log_period_us = HISTORY_PERIOD_US;
            let flown = scenario.clone();
            let (summary, digest, log) = fly_logged(model, &coefficients, &mut controller(tables)?, scenario, true);
            let exceeded = summary.exceeded(&model.vehicle.spec.limits, gimbal_limit_deg);
            let diagnosis = crate::diagnosis::diagnose(model, &coefficients, tables, &flown, &summary, case)?;
            let (ringing_without_free_play, ringing_linear_damping_fraction) =
                crate::diagnosis::Diagnosis::fields(diagnosis);
            let flight = Flight {
                case: case.clone(),
                command_digest: format!("{digest:016x}"),
                gimbal_limit_deg,
                pass: exceeded.is_empty(),
                exceeded,
                summary,
                ringing_without_free_play,
                ringing_linear_damping_fraction,
            };
            Ok((flight, History::new(case, &log.unwrap_or_default())))
        })
        .collect()
}

impl Flight {
    /// The flight's lines of the closing summary: its peaks, then anything it exceeded.
    pub fn render(&self) -> String {
        let s = &self.summary;
        let mut out = format!(
            "  {:<20} {} attitude error {:.2} deg, max alpha {:.2} deg, q-alpha {:.0} Pa rad, gimbal {:.2} deg ({:.1} limit), \
             gimbal rate {:.2} deg/s, body rate {:.2} deg/s, modal {:.2}, slosh {:.3} m, faults {}, digest {}\n",
            self.case,
            if self.pass { "pass" } else { "FAIL" },
            s.max_attitude_error_deg,
            s.max_alpha_deg,
            s.max_q_alpha_pa_rad,
            s.max_gimbal_deg,
            self.gimbal_limit_deg,
            s.max_gimbal_rate_deg_s,
            s.max_rate_deg_s,
            s.max_bending_eta,
            s.max_slosh_m,
            s.fault_ticks,
            self.command_digest
        );
        let moments = s.bending_moment_line();
        if !moments.is_empty() {
            out += &format!("  {:<20}      {moments}\n", "");
        }
        for e in &self.exceeded {
            out += &format!("  {:<20}      exceeded: {e}\n", "");
        }
        match (&self.ringing_without_free_play, self.ringing_linear_damping_fraction) {
            (Some(calls), _) if calls.is_empty() => {
                out += &format!(
                    "  {:<20}      without the actuators' free play and friction it rings nowhere: the free play's cycle\n",
                    ""
                );
            }
            (Some(calls), fraction) => {
                let linear = fraction.map_or(String::new(), |f| {
                    let verdict = if f < RINGING_FRACTION {
                        "the linear loop holds it up too"
                    } else {
                        "the linear loop damps it: the monitor's call on this flight's forcing, or another nonlinearity"
                    };
                    format!("; its linear loop: {f:.2} of the structural damping, {verdict}")
                });
                out += &format!(
                    "  {:<20}      without the actuators' free play and friction it still rings{linear}: {}\n",
                    "",
                    calls.join("; ")
                );
            }
            (None, _) => {}
        }
        out
    }
}
