//! `gen trade`: what moves the margins. Each study changes one thing of the vehicle over a grid
//! of values (the sensors' station, the actuators' bandwidth and rate limit, the flight program's
//! pitch kick), designs the controller again for every changed vehicle as `gen design` does
//! (`design::plane_loops`: the reference flight and the linearizations; `design::synthesize`:
//! both planes' schedules with their filters, verified at every point and midpoint; without the
//! design's dispersion studies), flies its tables through the chosen wind,
//! and records per case the rigid margins, each mode's worst margin with how it is stabilized, the
//! targets missed and the flight's peaks (max q, q-alpha, gimbal angle and rate, attitude error).
//! Where the filed controller still applies (the sensor and actuator studies: same program, same
//! states) it is verified on each changed vehicle too, at the schedule points: what happens if the
//! hardware moves and the tables do not. A vehicle without a design (no linear model along its
//! reference flight, or no controller meeting the synthesis) is a result, not an error: the case
//! says why, and the filed tables are still flown on it.
//!
//! The sensor study adds each mode's slope along the body at every schedule time and the side of
//! the rigid body it acts on (`sensor`). Results go to `trade-STUDY.json`, which `gen report`
//! shows when it sits in the design's directory.

pub mod sensor;
pub mod variants;

use crate::design::{self, Loops, Synthesis};
use crate::flight;
use crate::synth::plane::plane_name;
use crate::synth::schedule::Method;
use crate::synth::verify::{self, LoopMargins, Stabilization, Targets};
use plant_sim::linearize::Plane;
use plant_sim::wind::Wind;
use plant_sim::{Model, Vehicle};
use rayon::prelude::*;
use serde::Serialize;
use variants::Grid;

/// The studies, by name on the command line and in `trade-STUDY.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    Sensor,
    Actuator,
    Program,
}

impl StudyKind {
    pub const ALL: [Self; 3] = [Self::Sensor, Self::Actuator, Self::Program];

    pub fn name(self) -> &'static str {
        match self {
            Self::Sensor => "sensor",
            Self::Actuator => "actuator",
            Self::Program => "program",
        }
    }
}

/// One changed vehicle of a study.
pub struct Variant {
    pub label: String,
    /// The study's parameters' values, in the order of `Trade::parameters`.
    pub values: Vec<f64>,
    pub vehicle: Vehicle,
}

/// The worst margin of one mode over every time and plane.
#[derive(Debug, Clone, Serialize)]
pub struct ModeWorst {
    pub mode: String,
    pub stabilization: Stabilization,
    /// Attenuation in dB (gain-stabilized) or phase margin in degrees (phase-stabilized).
    pub margin: f64,
    /// Margin minus its target (negative: missed).
    pub slack: f64,
    pub time_s: f64,
    pub plane: &'static str,
}

/// The margins of a schedule, each the worst over its times and both planes.
#[derive(Debug, Clone, Serialize)]
pub struct MarginSummary {
    /// Times and planes verified.
    pub loops: usize,
    pub unstable_loops: usize,
    /// Targets missed, one per (time, plane, what); the table marks it `!` when a loop is
    /// unstable.
    pub violations: usize,
    pub rigid_gain_margin_db: f64,
    pub rigid_phase_margin_deg: f64,
    /// The smallest slack over every target, normalized by the target
    /// (`LoopMargins::worst_slack`; negative: missed).
    pub worst_slack: f64,
    /// Every mode that any loop judged, in the order first met.
    pub modes: Vec<ModeWorst>,
}

impl MarginSummary {
    /// The worst of `loops`: (time, plane, margins).
    fn of<'a>(loops: impl Iterator<Item = (f64, &'static str, &'a LoopMargins)>, targets: &Targets) -> Self {
        let mut s = Self {
            loops: 0,
            unstable_loops: 0,
            violations: 0,
            rigid_gain_margin_db: f64::INFINITY,
            rigid_phase_margin_deg: f64::INFINITY,
            worst_slack: f64::INFINITY,
            modes: Vec::new(),
        };
        for (time_s, plane, m) in loops {
            s.loops += 1;
            s.worst_slack = s.worst_slack.min(m.worst_slack(targets));
            s.unstable_loops += usize::from(!m.closed_loop_stable);
            s.violations += m.violations.len();
            s.rigid_gain_margin_db = s.rigid_gain_margin_db.min(m.rigid_gain_margin_db.map_or(f64::INFINITY, f64::abs));
            s.rigid_phase_margin_deg = s.rigid_phase_margin_deg.min(m.rigid_phase_margin_deg.unwrap_or(f64::INFINITY));
            for mode in &m.modes {
                let worst = ModeWorst {
                    mode: mode.mode.clone(),
                    stabilization: mode.stabilization,
                    margin: mode.margin,
                    slack: mode.slack,
                    time_s,
                    plane,
                };
                match s.modes.iter_mut().find(|w| w.mode == mode.mode) {
                    Some(w) if w.slack > mode.slack => *w = worst,
                    Some(_) => {}
                    None => s.modes.push(worst),
                }
            }
        }
        s
    }

    /// Every point and midpoint of both planes' schedules.
    fn of_synthesis(s: &Synthesis, targets: &Targets) -> Self {
        let loops = s.schedules.iter().zip([Plane::Pitch, Plane::Yaw]).flat_map(|(schedule, plane)| {
            let points = schedule.points.iter().map(|p| (p.time_s, &p.margins));
            let mids = schedule.midpoints.iter().map(|m| (m.time_s, &m.margins));
            points.chain(mids).map(move |(t, m)| (t, plane_name(plane), m))
        });
        Self::of(loops, targets)
    }
}

/// What a case's flight reached (the first-stage burn with fc-core running its tables, seed 1).
#[derive(Debug, Clone, Serialize)]
pub struct FlightPeaks {
    pub max_dynamic_pressure_pa: f64,
    pub max_q_time_s: f64,
    pub max_q_alpha_pa_rad: f64,
    pub max_alpha_deg: f64,
    pub max_gimbal_deg: f64,
    pub max_gimbal_rate_deg_s: f64,
    pub max_attitude_error_deg: f64,
    /// What the flight exceeded (the vehicle file's limits, the gimbal limit, ringing modes).
    pub exceeded: Vec<String>,
    pub pass: bool,
}

impl From<&flight::Flight> for FlightPeaks {
    fn from(f: &flight::Flight) -> Self {
        let s = &f.summary;
        Self {
            max_dynamic_pressure_pa: s.max_dynamic_pressure_pa,
            max_q_time_s: s.max_q_time_s,
            max_q_alpha_pa_rad: s.max_q_alpha_pa_rad,
            max_alpha_deg: s.max_alpha_deg,
            max_gimbal_deg: s.max_gimbal_deg,
            max_gimbal_rate_deg_s: s.max_gimbal_rate_deg_s,
            max_attitude_error_deg: s.max_attitude_error_deg,
            exceeded: f.exceeded.clone(),
            pass: f.pass,
        }
    }
}

/// A controller on one vehicle: its margins (none where the vehicle has no linear model along
/// its reference flight) and its tables' flight.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub margins: Option<MarginSummary>,
    pub flight: FlightPeaks,
}

/// One case of a study.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    pub label: String,
    pub values: Vec<f64>,
    /// The controller designed for this vehicle (margins at every point and midpoint); none
    /// when no design can be made (`no_design` says why: no linear model, or no controller).
    pub redesigned: Option<Evaluation>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_design: Option<String>,
    /// The filed vehicle's controller and tables on this vehicle (margins at the schedule
    /// points; sensor and actuator studies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub as_designed: Option<Evaluation>,
}

/// `trade-STUDY.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Trade {
    pub vehicle: String,
    pub study: StudyKind,
    /// The varied parameters with their units, one per entry of each case's `values`.
    pub parameters: Vec<String>,
    /// The wind the cases fly (`calm` or the wind file's name).
    pub wind: String,
    pub targets: Targets,
    /// The vehicle as filed.
    pub baseline: Case,
    pub cases: Vec<Case>,
    /// Sensor study: each mode's slope along the body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slopes: Option<sensor::Slopes>,
}

/// The filed controller's margins on another vehicle's loops at the schedule points.
fn as_designed(filed: &Synthesis, changed: &Loops, dt: f64, targets: &Targets) -> Result<MarginSummary, String> {
    let cases: Vec<(usize, usize)> =
        (0..2).flat_map(|p| (0..filed.schedules[p].points.len()).map(move |i| (p, i))).collect();
    let margins: Vec<(f64, &'static str, LoopMargins)> = cases
        .par_iter()
        .map(|&(p, i)| {
            let point = &filed.schedules[p].points[i];
            let k = point.controller.lti(dt).map_err(|e| e.to_string())?;
            let m = verify::verify(&changed.points[p][i], &k, dt, targets).map_err(|e| e.to_string())?;
            Ok((point.time_s, plane_name([Plane::Pitch, Plane::Yaw][p]), m))
        })
        .collect::<Result<_, String>>()?;
    Ok(MarginSummary::of(margins.iter().map(|(t, p, m)| (*t, *p, m)), targets))
}

/// `tables` flown on `model` through `wind`.
fn fly(model: &Model, tables: &[u8], wind: &(String, Wind)) -> Result<FlightPeaks, String> {
    Ok(FlightPeaks::from(&flight::verify(model, tables, std::slice::from_ref(wind))?[0].0))
}

/// The design on `loops` (as `gen design` synthesizes it) and its tables.
fn design(model: &Model, loops: Loops) -> Result<(Synthesis, Vec<u8>), String> {
    let synthesis = design::synthesize(model, loops, Method::Lqg, &|_: &str| {})?;
    let (tables, _) = design::tables(model, &synthesis)?;
    Ok((synthesis, tables))
}

/// Runs a study: the filed vehicle, then every variant (in parallel); `done` is called after
/// each case.
pub fn run(
    filed: &Vehicle,
    study: StudyKind,
    grid: Grid,
    wind: (String, Wind),
    done: &(dyn Fn() + Sync),
) -> Result<Trade, String> {
    let Grid { parameters, baseline: baseline_values, variants } = grid;
    let d = &filed.spec.design;
    let dt = 1.0 / d.controller_rate_hz;
    let quiet = |_: &str| {};
    let targets = Targets::from(d);
    let filed_model = Model::new(filed);
    let (base, base_tables) = design(&filed_model, design::plane_loops(&filed_model, &quiet)?)?;
    let baseline = Case {
        label: "as filed".into(),
        values: baseline_values,
        redesigned: Some(Evaluation {
            margins: Some(MarginSummary::of_synthesis(&base, &targets)),
            flight: fly(&filed_model, &base_tables, &wind)?,
        }),
        no_design: None,
        as_designed: None,
    };
    done();
    let same_controller = study != StudyKind::Program;
    let cases = variants
        .par_iter()
        .map(|v| {
            let case = || -> Result<Case, String> {
                let model = Model::new(&v.vehicle);
                let loops = design::plane_loops(&model, &quiet);
                let as_designed = if same_controller {
                    let margins = loops.as_ref().ok().map(|l| as_designed(&base, l, dt, &targets)).transpose()?;
                    Some(Evaluation { margins, flight: fly(&model, &base_tables, &wind)? })
                } else {
                    None
                };
                let (redesigned, no_design) = match loops.and_then(|l| design(&model, l)) {
                    Ok((synthesis, tables)) => (
                        Some(Evaluation {
                            margins: Some(MarginSummary::of_synthesis(&synthesis, &targets)),
                            flight: fly(&model, &tables, &wind)?,
                        }),
                        None,
                    ),
                    Err(why) => (None, Some(why)),
                };
                Ok(Case { label: v.label.clone(), values: v.values.clone(), redesigned, no_design, as_designed })
            };
            let result = case().map_err(|e| format!("case {}: {e}", v.label));
            done();
            result
        })
        .collect::<Result<Vec<_>, String>>()?;
    let stations: Vec<f64> = baseline.values.iter().chain(cases.iter().flat_map(|c| &c.values)).copied().collect();
    let slopes = (study == StudyKind::Sensor)
        .then(|| sensor::slopes(&filed_model, d.bending_modes, &stations))
        .transpose()
        .map_err(|e| e.to_string())?;
    Ok(Trade {
        vehicle: filed.spec.vehicle.name.clone(),
        study,
        parameters,
        wind: wind.0,
        targets,
        baseline,
        cases,
        slopes,
    })
}

impl Trade {
    /// The study as a table: one row per case (the filed vehicle first), the worst rigid margins,
    /// each mode's worst margin, the targets missed and the flight's peaks.
    pub fn render(&self) -> String {
        let modes: Vec<&str> = self
            .baseline
            .redesigned
            .iter()
            .flat_map(|e| &e.margins)
            .flat_map(|m| &m.modes)
            .map(|m| m.mode.as_str())
            .collect();
        let mut s = format!(
            "{} trade of {} ({} flight; margins: the worst over every time and plane, redesigned for each case{})\n",
            self.study.name(),
            self.vehicle,
            self.wind,
            if self.study == StudyKind::Program {
                ""
            } else {
                "; [the filed controller and tables, margins at the points]"
            }
        );
        s += &format!("{:<26} {:>8} {:>7} {:>6}", "case", "rigid_GM", "PM_deg", "missed");
        for m in &modes {
            s += &format!(" {m:>15}");
        }
        s += &format!(" {:>9} {:>9} {:>7} {:>7} {:>5}\n", "max_q_kPa", "qa_Pa_rad", "gimbal", "rate", "pass");
        for c in std::iter::once(&self.baseline).chain(&self.cases) {
            match (&c.redesigned, &c.no_design) {
                (Some(e), _) => s += &row(&c.label, &modes, e),
                (None, why) => s += &format!("{:<26} no design: {}\n", c.label, why.as_deref().unwrap_or("")),
            }
            if let Some(a) = &c.as_designed {
                s += &row("  [filed controller]", &modes, a);
            }
        }
        s
    }
}

/// One line of the study's table: an evaluation under `label`.
fn row(label: &str, modes: &[&str], e: &Evaluation) -> String {
    let mut s = format!("{label:<26}");
    match &e.margins {
        Some(m) => {
            s += &format!(
                " {:>8.1} {:>7.1} {:>6}",
                m.rigid_gain_margin_db,
                m.rigid_phase_margin_deg,
                if m.unstable_loops > 0 { format!("{}!", m.violations) } else { m.violations.to_string() }
            );
            for name in modes {
                s += &match m.modes.iter().find(|w| w.mode == *name) {
                    Some(w) => format!(
                        " {:>11.1} {:<3}",
                        w.margin,
                        if w.stabilization == Stabilization::Gain { "dB" } else { "deg" }
                    ),
                    None => format!(" {:>15}", "-"),
                };
            }
        }
        None => s += &format!(" {:>8} {:>7} {:>6}{}", "-", "-", "-", format!(" {:>15}", "-").repeat(modes.len())),
    }
    let f = &e.flight;
    s + &format!(
        " {:>9.1} {:>9.0} {:>7.2} {:>7.2} {:>5}\n",
        f.max_dynamic_pressure_pa / 1e3,
        f.max_q_alpha_pa_rad,
        f.max_gimbal_deg,
        f.max_gimbal_rate_deg_s,
        if f.pass { "yes" } else { "NO" }
    )
}
