//! `gen design`: the main job, from the vehicle to verified controller tables.
//!
//! Reference flight and linearization at every schedule point and midpoint (both planes), the
//! plane loops and design models, LQG synthesis (or the classical design, `--method classical`)
//! with filters tuned per point on the full-order loop, verification at the points and at the
//! midpoints with the interpolated controller, and the tables fc-core runs. Everything is computed before anything is written; the files are then
//! written atomically, so a failed run leaves no partial set.

use crate::linearize::{Linearization, Reference, along_reference, along_reference_on};
use crate::lti::Lti;
use crate::lti::freqresp::unwrapped_phase_deg;
use crate::synth::beyond::Beyond;
use crate::synth::blend::{GyroBlend, gyro_sensors};
use crate::synth::classical::{self, Pd};
use crate::synth::dispersed::{self, Driver, FlownExtreme, PointDraws};
use crate::synth::free_play::FreePlayBand;
use crate::synth::loop_view::{self, PlaneView};
use crate::synth::lqg::PlaneController;
use crate::synth::plane::{PlaneLoop, plane_name};
use crate::synth::schedule::{self, Method, PlaneSchedule, PointSpec, Tuned};
use crate::synth::sensitivity::{self, BeyondExtreme, Parameter, Sensitivity};
use crate::synth::verify::{self, LoopMargins, Targets};
use fc_core::filter::Coefficients;
use fc_core::msg::MAX_GYROS;
use fc_core::table::{self, Limits, PlaneGains, Point, ProgramPoint};
use plant_sim::Model;
use plant_sim::coefficients::ModeGrid;
use plant_sim::dispersion::{dispersed_coefficients, dispersed_model};
use plant_sim::linearize::Plane;
use plant_sim::vehicle::spec::SensorKind;
use rayon::prelude::*;
use serde::Serialize;

/// One plane at one time in `margins.json`.
#[derive(Debug, Clone, Serialize)]
pub struct PlaneEntry {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tuning: Option<Tuned>,
    pub margins: LoopMargins,
    /// The classical PD baseline at the LQG's schedule points (with the same filters).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline: Option<Baseline>,
    /// Phase of the attitude and rate filters at the rigid crossover, degrees (points only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter_phase_at_crossover_deg: Option<[f64; 2]>,
    /// At a point that misses a target: set where no linear design of the loop could meet the
    /// targets there (`lti::limits`), the vehicle's limit rather than the design's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beyond_any_design: Option<Beyond>,
}

/// The classical baseline at one point.
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    pub gains: Pd,
    pub margins: LoopMargins,
}

/// One time (point or midpoint) in `margins.json`.
#[derive(Debug, Clone, Serialize)]
pub struct TimeEntry {
    pub time_s: f64,
    /// `point` (designed there) or `midpoint` (interpolated controller).
    pub kind: &'static str,
    /// The weights of the frame's gyros in the rate measurement (`rate_gyros`), both planes.
    pub gyro_weights: [f64; MAX_GYROS],
    pub pitch: PlaneEntry,
    pub yaw: PlaneEntry,
}

/// `margins.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MarginsReport {
    pub vehicle: String,
    /// The synthesis that designed the schedule (`--method`).
    pub method: Method,
    pub controller_rate_hz: f64,
    pub targets: Targets,
    /// The vehicle's rate gyros in the frame's order, which `TimeEntry::gyro_weights` weigh.
    pub rate_gyros: Vec<String>,
    pub times: Vec<TimeEntry>,
    /// `t = .. s (point|midpoint), plane: what` for every missed target (times to 0.01 s).
    pub violations: Vec<String>,
    pub meets_targets: bool,
    /// One-at-a-time parameter changes at every point and plane, worst first (those beyond any
    /// design before the others).
    pub sensitivity: Vec<Sensitivity>,
    /// The dispersions' extremes that no linear design could hold somewhere (`lti::limits`):
    /// `gen design` exits 1 on any.
    pub beyond_any_design: Vec<BeyondExtreme>,
    /// The margins of the tables that fly: the f32 numbers of `tables.bin`, decoded by fc-core's
    /// loader, verified again at every point and plane.
    pub f32_tables: F32Check,
    /// Every dispersed parameter drawn at once, at every point and plane.
    pub dispersed: DispersedReport,
    /// Every point and plane on each gyro fc-core may fall back to, alone.
    pub fallback: Vec<FallbackCase>,
}

/// Something of each schedule point's two planes, for the report: `openloop.json` (`Response`:
/// the open loop `verify` judges, broken at the gimbal command, for the Bode and Nichols plots)
/// and `loops.json` (`PlaneView`: the loop's parts, `synth::loop_view`).
#[derive(Debug, Clone, Serialize)]
pub struct PointsReport<T> {
    pub vehicle: String,
    pub points: Vec<PointPlanes<T>>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PointPlanes<T> {
    pub time_s: f64,
    pub pitch: T,
    pub yaw: T,
}

/// `openloop.json`.
pub type OpenLoopReport = PointsReport<Response>;
/// `loops.json`.
pub type LoopsReport = PointsReport<PlaneView>;

impl LoopsReport {
    /// Its lines of the closing summary: per mode named by the free-play check, in how many
    /// loops the free play can drive it, over which linkage fractions and frequencies, and the
    /// largest cycle's stretch. Empty without a band.
    pub fn render_free_play(&self) -> String {
        let views: Vec<&PlaneView> = self.points.iter().flat_map(|p| [&p.pitch, &p.yaw]).collect();
        let mut modes: Vec<&str> =
            views.iter().flat_map(|v| v.free_play.iter().map(|b| b.nearest_mode.as_str())).collect();
        modes.sort_unstable();
        modes.dedup();
        if modes.is_empty() {
            return String::new();
        }
        let mut s = format!(
            "free play (describing function of the actuators' dead zone, bearing friction left out; loops.json), of {} loops:\n",
            views.len()
        );
        for mode in modes {
            let bands: Vec<&FreePlayBand> =
                views.iter().flat_map(|v| v.free_play.iter().filter(|b| b.nearest_mode == mode)).collect();
            let loops = views.iter().filter(|v| v.free_play.iter().any(|b| b.nearest_mode == mode)).count();
            // "lo-hi" at the given decimals, one figure where both print alike.
            let range = |values: Vec<f64>, decimals: usize| {
                let [lo, hi] = crate::stats::extent(values).map(|v| format!("{v:.decimals$}"));
                if lo == hi { lo } else { format!("{lo}-{hi}") }
            };
            let fractions = range(bands.iter().flat_map(|b| b.linkage_fraction).map(|f| 100.0 * f).collect(), 0);
            let hz = range(bands.iter().flat_map(|b| b.frequency_hz).collect(), 1);
            let stretch = bands.iter().map(|b| b.stretch_over_half_free_play).fold(0.0, f64::max);
            s += &format!(
                "  {mode} can be driven in {loops}: {fractions} % of the linkage stiffness, {hz} Hz, a stretch up to {stretch:.1} times the free play's half-width\n"
            );
        }
        s
    }
}

/// A frequency response: gain in dB and phase in degrees, unwrapped along the frequency from a
/// start in (-360, 0].
#[derive(Debug, Clone, Serialize)]
pub struct Response {
    pub omega_rad_s: Vec<f64>,
    pub gain_db: Vec<f64>,
    pub phase_deg: Vec<f64>,
}

impl Response {
    fn new(samples: &[(f64, nalgebra::Complex<f64>)]) -> Self {
        // Starting in (-360, 0].
        let phase_deg =
            unwrapped_phase_deg(samples.iter().map(|s| &s.1), |raw| if raw > 0.0 { raw - 360.0 } else { raw });
        let six = crate::report::six_digits;
        Self {
            omega_rad_s: samples.iter().map(|s| six(s.0)).collect(),
            gain_db: samples.iter().map(|s| six(20.0 * s.1.norm().log10())).collect(),
            phase_deg: phase_deg.into_iter().map(six).collect(),
        }
    }
}

/// The dispersed Monte Carlo in `margins.json`.
#[derive(Debug, Clone, Default, Serialize)]
pub struct DispersedReport {
    pub seed: u64,
    pub draws_per_point: usize,
    pub targets: Option<Targets>,
    pub points: Vec<PointDraws>,
    /// The parameters by how strongly they drive the worst slack.
    pub drivers: Vec<Driver>,
}

/// Rows of the dispersed Monte Carlo's worst draws in the closing summary.
pub const DISPERSED_SHOWN: usize = 5;

impl DispersedReport {
    /// Its lines of the closing summary: how many loops hold in every draw, the worst draws with
    /// their parameters, and the parameters that drive them.
    fn render(&self) -> String {
        let Some(t) = self.targets.filter(|_| self.draws_per_point > 0) else { return String::new() };
        let total: usize = self.points.iter().map(|p| p.draws.len()).sum();
        let (unstable, missed) =
            self.points.iter().map(PointDraws::failures).fold((0, 0), |(u, m), (a, b)| (u + a, m + b));
        let holding = self.points.iter().filter(|p| p.failures().1 == 0).count();
        let beyond: usize = self.points.iter().map(PointDraws::beyond_any_design).sum();
        let mut s = format!(
            "dispersed Monte Carlo ({} draws of every parameter at once at each point and plane, seed {}; targets {} dB / {} deg rigid, {} dB / {} deg flexible):\n  {holding} of {} loops hold in every draw; of {total} draws {unstable} unstable, {missed} miss a target, {beyond} of them beyond any design\n",
            self.draws_per_point,
            self.seed,
            t.rigid_gain_margin_db,
            t.rigid_phase_margin_deg,
            t.flex_attenuation_db,
            t.flex_phase_margin_deg,
            self.points.len(),
        );
        let mut worst: Vec<(&PointDraws, &dispersed::Draw)> =
            self.points.iter().flat_map(|p| p.draws.iter().map(move |d| (p, d))).collect();
        worst.sort_by(|a, b| a.1.worst_slack.total_cmp(&b.1.worst_slack));
        for (p, d) in worst.iter().take(DISPERSED_SHOWN).filter(|(_, d)| d.worst_slack < 0.0) {
            let values: Vec<String> = Parameter::ALL
                .iter()
                .zip(&d.values)
                .filter(|(q, v)| **v != q.nominal())
                .map(|(q, v)| format!("{} {v:.3}", q.field()))
                .collect();
            s += &format!(
                "  t = {:>6.2} s {:>5}  slack {:>6.2}  {}\n      with {}\n",
                p.time_s,
                p.plane,
                d.worst_slack,
                d.worst,
                values.join(", ")
            );
        }
        let drivers: Vec<String> =
            self.drivers.iter().take(3).map(|d| format!("{} ({:+.2})", d.parameter.field(), d.correlation)).collect();
        if !drivers.is_empty() {
            s += &format!("  driven by (rank correlation with the worst slack): {}\n", drivers.join(", "));
        }
        s
    }
}

/// The f32 tables verified against the f64 design.
#[derive(Debug, Clone, Default, Serialize)]
pub struct F32Check {
    /// (point, plane) pairs verified.
    pub loops: usize,
    /// The largest change of the worst normalized slack from the f64 design's (a fraction of
    /// the target: 0.01 is 1 % of a margin target).
    pub worst_slack_change: f64,
    /// What the f32 tables miss that the f64 design met, as the violations are worded.
    pub violations: Vec<String>,
}

/// A point's controller verified on one gyro alone against the nominal targets: what fc-core
/// flies, degraded, when a gyro of its blend fails or is outvoted (reported, not gating).
#[derive(Debug, Clone, Serialize)]
pub struct FallbackCase {
    pub time_s: f64,
    pub plane: &'static str,
    pub gyro: String,
    pub closed_loop_stable: bool,
    pub worst_slack: f64,
    pub violations: Vec<String>,
}

/// Everything `gen design` writes.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub report: MarginsReport,
    pub openloop: OpenLoopReport,
    pub loops: LoopsReport,
    pub tables_bin: Vec<u8>,
    pub tables_json: String,
}

/// Rows of the sensitivity ranking in the closing summary (margins.json has all).
pub const SENSITIVITY_SHOWN: usize = 10;

/// Reports the stage the run is in, for a progress display.
pub type Progress<'a> = &'a (dyn Fn(&str) + Sync);

/// Measurements and command of one plane on the reference flight: the operating point.
fn operating_point(lin: &Linearization, plane: Plane, burning: &[bool], blend: &GyroBlend) -> ([f64; 2], f64) {
    let axis = if plane == Plane::Pitch { 1 } else { 2 };
    let rate = blend.weighed().map(|(g, w)| w * f64::from(lin.frame.gyro_rad_s[g][axis])).sum();
    let engine = burning.iter().position(|b| *b).unwrap_or(0).min(fc_core::msg::MAX_ENGINES - 1);
    let u = f64::from(lin.command.gimbal_rad[engine][axis - 1]);
    ([lin.attitude_error_rad[axis], rate], u)
}

/// The controller synthesized along the reference flight, before any study of it: each plane's
/// schedule (pitch, yaw), the full-order loops at its points, and the guidance program the
/// tables carry.
pub struct Synthesis {
    pub schedules: Vec<PlaneSchedule>,
    pub loops: Vec<Vec<PlaneLoop>>,
    /// Per plane and point, the loops on each gyro alone that fc-core falls back to
    /// (`GyroBlend::fallbacks`).
    pub fallbacks: Vec<Vec<Vec<PlaneLoop>>>,
    pub program_times_s: Vec<f64>,
    pub program_elevation_rad: Vec<f64>,
}

/// Both planes' full-order loops along the reference flight, before any controller: at the
/// schedule points and at the midpoints, with the program the tables carry.
pub struct Loops {
    /// Per plane (pitch, yaw).
    pub points: Vec<Vec<PlaneLoop>>,
    pub midpoints: Vec<Vec<PlaneLoop>>,
    /// Per plane and point, the loops on each fallback gyro alone.
    fallbacks: Vec<Vec<Vec<PlaneLoop>>>,
    /// The operating point of each plane's schedule points: measurements and command.
    references: Vec<Vec<([f64; 2], f64)>>,
    pub program_times_s: Vec<f64>,
    pub program_elevation_rad: Vec<f64>,
}

/// Linearizes along the reference flight at every schedule point and midpoint, both planes.
pub fn plane_loops(model: &Model, progress: Progress) -> Result<Loops, String> {
    let v = model.vehicle;
    v.require_engines().map_err(|e| e.to_string())?;
    let times = v.schedule_times_s();
    if times.len() < 2 {
        return Err(format!("{}: design.schedule_times_s needs at least two points", v.file));
    }
    let mids: Vec<f64> = times.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let mut all_times: Vec<f64> = times.iter().chain(&mids).copied().collect();
    all_times.sort_by(f64::total_cmp);
    progress("linearizing along the reference flight");
    let Reference { models, program_times_s, program_elevation_rad } =
        along_reference(model, &all_times, &[Plane::Pitch, Plane::Yaw], v.spec.design.bending_modes)
            .map_err(|e| e.to_string())?;
    let at = |t: f64| models.iter().find(|m| m.time_s == t).ok_or_else(|| format!("no linear model at {t} s"));
    // Each point's gyro blend from its own linearization; a midpoint's is what fc-core
    // interpolates there.
    let point_blends: Vec<GyroBlend> = times
        .iter()
        .map(|&t| Ok(GyroBlend::cancelling_first_mode(v, &at(t)?.system)))
        .collect::<Result<_, String>>()?;
    let mid_blends: Vec<GyroBlend> = point_blends.windows(2).map(|w| w[0].mix(&w[1], 0.5)).collect();
    let (mut points, mut midpoints, mut references, mut fallbacks) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let gyros = gyro_sensors(v).count();
    for plane in [Plane::Pitch, Plane::Yaw] {
        let loops_at = |ts: &[f64], blends: &[GyroBlend]| -> Result<Vec<PlaneLoop>, String> {
            (ts.iter().zip(blends))
                .map(|(&t, &blend)| PlaneLoop::new(v, &at(t)?.system, plane, &model.burn.burning_at(t), t, blend))
                .collect()
        };
        points.push(loops_at(&times, &point_blends)?);
        midpoints.push(loops_at(&mids, &mid_blends)?);
        fallbacks.push(
            (times.iter().zip(&point_blends))
                .map(|(&t, blend)| {
                    let singles = blend.fallbacks(gyros);
                    loops_at(&vec![t; singles.len()], &singles)
                })
                .collect::<Result<Vec<_>, String>>()?,
        );
        references.push(
            (times.iter().zip(&point_blends))
                .map(|(&t, blend)| Ok(operating_point(at(t)?, plane, &model.burn.burning_at(t), blend)))
                .collect::<Result<_, String>>()?,
        );
    }
    Ok(Loops { points, midpoints, fallbacks, references, program_times_s, program_elevation_rad })
}

/// Designs both planes' schedules with their filters on `loops` by `method`, verified at every
/// point and midpoint: what `gen design` and `gen trade` share.
pub fn synthesize(model: &Model, loops: Loops, method: Method, progress: Progress) -> Result<Synthesis, String> {
    let v = model.vehicle;
    let d = &v.spec.design;
    let dt = 1.0 / d.controller_rate_hz;
    let targets = Targets::from(d);
    let times = v.schedule_times_s();
    let notched = match method {
        Method::Lqg => d.notched_bending_modes,
        Method::Classical => d.notched_bending_modes.min(classical::NOTCHES),
    };
    if notched < d.notched_bending_modes {
        eprintln!(
            "{}: classical filters: {notched} bending notch beside the low-pass and the two shaping sections (fc-core's {} sections per channel); design.notched_bending_modes = {} is the LQG's",
            v.file,
            fc_core::table::MAX_SECTIONS,
            d.notched_bending_modes
        );
    }
    let mut schedules = Vec::new();
    for (p, plane) in [Plane::Pitch, Plane::Yaw].into_iter().enumerate() {
        progress(&format!("designing and verifying {} points, {} plane", times.len(), plane_name(plane)));
        let bending_spread = v.spec.dispersions.of(Parameter::BendingFrequency).extremes();
        let bending =
            schedule::notched_frequencies(&loops.points[p], notched).map_err(|e| format!("{}: {e}", v.file))?;
        let specs: Vec<PointSpec> = times
            .iter()
            .zip(bending)
            .zip(&loops.references[p])
            .map(|((&t, bending_rad_s), &reference)| PointSpec { time_s: t, reference, bending_rad_s, bending_spread })
            .collect();
        let (points, mids) = (&loops.points[p], &loops.midpoints[p]);
        let schedule = match method {
            Method::Lqg => schedule::design(points, mids, &specs, dt, &targets, d.slosh_estimate_damping),
            Method::Classical => schedule::design_classical(
                points,
                mids,
                &specs,
                dt,
                (&targets, &Targets::dispersed(d)),
                &v.spec.dispersions.extremes(),
            ),
        }
        .map_err(|e| format!("{}, {} plane: {e}", v.file, plane_name(plane)))?;
        schedules.push(schedule);
    }
    Ok(Synthesis {
        schedules,
        loops: loops.points,
        fallbacks: loops.fallbacks,
        program_times_s: loops.program_times_s,
        program_elevation_rad: loops.program_elevation_rad,
    })
}

/// Runs the whole design by `method`.
pub fn run(model: &Model, method: Method, progress: Progress) -> Result<Outcome, String> {
    let v = model.vehicle;
    let synthesis = synthesize(model, plane_loops(model, progress)?, method, progress)?;
    let (schedules, point_loops) = (&synthesis.schedules, &synthesis.loops);
    let d = &v.spec.design;
    let dt = 1.0 / d.controller_rate_hz;
    let targets = Targets::from(d);
    let dispersed_targets = Targets::dispersed(d);
    let times = v.schedule_times_s();
    let extremes = v.spec.dispersions.extremes();
    let mut sensitivities = Vec::new();
    for ((plane, schedule), loops) in [Plane::Pitch, Plane::Yaw].into_iter().zip(schedules).zip(point_loops) {
        progress(&format!("parameter sensitivity, {} plane", plane_name(plane)));
        let cases: Vec<Vec<Sensitivity>> = schedule
            .points
            .par_iter()
            .zip(loops)
            .map(|(p, l)| {
                sensitivity::at_point(
                    l,
                    &p.controller,
                    dt,
                    &dispersed_targets,
                    (p.time_s, plane_name(plane)),
                    &extremes,
                )
            })
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{}, {} plane: sensitivity: {e}", v.file, plane_name(plane)))?;
        sensitivities.extend(cases.into_iter().flatten());
    }
    progress("the vehicle flown again with changed aerodynamics, slosh masses and inertia");
    let blends: Vec<GyroBlend> = point_loops[0].iter().map(|l| l.blend).collect();
    let (flown_cases, flown_extremes) =
        flown_again(model, (&times, &blends), schedules, &extremes, dt, &dispersed_targets)?;
    sensitivities.extend(flown_cases);
    // Beyond any design first, then by the slack left.
    sensitivities.sort_by(|a, b| {
        (b.beyond_any_design.is_some().cmp(&a.beyond_any_design.is_some()))
            .then(a.worst_slack.total_cmp(&b.worst_slack))
    });
    progress("dispersed Monte Carlo: every parameter drawn at once");
    let dispersed = monte_carlo(model, point_loops, schedules, &flown_extremes, dt)?;
    let (tables_bin, tables_json) = tables(model, &synthesis)?;
    progress("the f32 tables verified again");
    let f32_tables = verify_tables(&tables_bin, schedules, point_loops, dt, &targets)?;
    progress("the tables on one gyro alone, as fc-core flies them when a gyro fails");
    let fallback = fallback_cases(model, schedules, &synthesis.fallbacks, dt, &targets)?;
    let mut report = margins_report(model, method, &targets, (schedules, point_loops), sensitivities)?;
    report.dispersed = dispersed;
    report.fallback = fallback;
    report.violations.extend(f32_tables.violations.iter().cloned());
    report.meets_targets = report.violations.is_empty();
    report.f32_tables = f32_tables;
    progress("open-loop responses for the report");
    let openloop = open_loops(model, schedules, point_loops, dt)?;
    let loops = loop_views(model, schedules, point_loops, dt)?;
    Ok(Outcome { report, openloop, loops, tables_bin, tables_json })
}

/// Each point's controller on each of its fallback loops (`Synthesis::fallbacks`).
fn fallback_cases(
    model: &Model,
    schedules: &[PlaneSchedule],
    fallbacks: &[Vec<Vec<PlaneLoop>>],
    dt: f64,
    targets: &Targets,
) -> Result<Vec<FallbackCase>, String> {
    let names: Vec<&str> = gyro_sensors(model.vehicle).map(|(_, s)| s.name.as_str()).collect();
    let cases = (schedules.iter().zip(fallbacks).zip([Plane::Pitch, Plane::Yaw]))
        .flat_map(|((schedule, loops), plane)| {
            schedule
                .points
                .iter()
                .zip(loops)
                .flat_map(move |(point, singles)| singles.iter().map(move |l| (plane, point, l)))
        })
        .collect::<Vec<_>>();
    cases
        .par_iter()
        .map(|&(plane, point, l)| {
            let m =
                point.controller.lti(dt).and_then(|k| verify::verify(l, &k, dt, targets)).map_err(|e| e.to_string())?;
            let gyro =
                l.blend.weighed().next().and_then(|(g, _)| names.get(g)).copied().unwrap_or_default().to_string();
            Ok(FallbackCase {
                time_s: point.time_s,
                plane: plane_name(plane),
                gyro,
                closed_loop_stable: m.closed_loop_stable,
                worst_slack: m.worst_slack(targets),
                violations: m.violations,
            })
        })
        .collect::<Result<_, String>>()
        .map_err(|e| format!("{}: the tables on one gyro alone: {e}", model.vehicle.file))
}

/// `of(plane, point)` for both planes (0 pitch, 1 yaw) at every schedule point, in parallel.
fn per_point<T: Send>(
    model: &Model,
    schedules: &[PlaneSchedule],
    of: impl Fn(usize, usize) -> Result<T, String> + Sync,
) -> Result<PointsReport<T>, String> {
    let points = (0..schedules[0].points.len())
        .into_par_iter()
        .map(|i| Ok(PointPlanes { time_s: schedules[0].points[i].time_s, pitch: of(0, i)?, yaw: of(1, i)? }))
        .collect::<Result<_, String>>()?;
    Ok(PointsReport { vehicle: model.vehicle.spec.vehicle.name.clone(), points })
}

/// The open loop of every point and plane (`OpenLoopReport`).
fn open_loops(
    model: &Model,
    schedules: &[PlaneSchedule],
    loops: &[Vec<PlaneLoop>],
    dt: f64,
) -> Result<OpenLoopReport, String> {
    per_point(model, schedules, |p, i| {
        let k = schedules[p].points[i].controller.lti(dt).map_err(|e| e.to_string())?;
        Ok(Response::new(&verify::loop_response(&loops[p][i], &k, dt).map_err(|e| e.to_string())?))
    })
}

/// The view of every point's loop (`LoopsReport`).
fn loop_views(
    model: &Model,
    schedules: &[PlaneSchedule],
    loops: &[Vec<PlaneLoop>],
    dt: f64,
) -> Result<LoopsReport, String> {
    let dispersions = &model.vehicle.spec.dispersions;
    per_point(model, schedules, |p, i| {
        loop_view::plane(&loops[p][i], &schedules[p].points[i].controller, dispersions, dt)
            .map_err(|e| format!("t = {} s: {e}", schedules[p].points[i].time_s))
    })
}

/// Verifies the f32 tables that fly at every point and plane on the full-order loops, against
/// the f64 design's margins.
fn verify_tables(
    bytes: &[u8],
    schedules: &[PlaneSchedule],
    loops: &[Vec<PlaneLoop>],
    dt: f64,
    targets: &Targets,
) -> Result<F32Check, String> {
    let table = table::Table::load(bytes).map_err(|e| format!("the tables just written do not load back: {e:?}"))?;
    let cases: Vec<(usize, usize)> =
        (0..schedules.len()).flat_map(|p| (0..table.points()).map(move |i| (p, i))).collect();
    let checked: Vec<(f64, Vec<String>)> = cases
        .par_iter()
        .map(|&(p, i)| {
            let design = &schedules[p].points[i];
            let point = table.point(i).map_err(|e| format!("{e:?}"))?;
            let flown = PlaneController::from_gains(&point.planes[p], design.controller.states.clone());
            let lti = flown.lti(dt).map_err(|e| e.to_string())?;
            let margins = verify::verify(&loops[p][i], &lti, dt, targets).map_err(|e| e.to_string())?;
            let change = (margins.worst_slack(targets) - design.margins.worst_slack(targets)).abs();
            let missed = margins
                .violations
                .iter()
                .filter(|v| !design.margins.violations.contains(v))
                .map(|v| {
                    format!(
                        "t = {:.2} s (point, f32 tables), {}: {v}",
                        design.time_s,
                        plane_name([Plane::Pitch, Plane::Yaw][p])
                    )
                })
                .collect();
            Ok((change, missed))
        })
        .collect::<Result<_, String>>()?;
    Ok(F32Check {
        loops: checked.len(),
        worst_slack_change: checked.iter().map(|c| c.0).fold(0.0, f64::max),
        violations: checked.into_iter().flat_map(|c| c.1).collect(),
    })
}

/// The cases of the sensitivity study that act through many terms of the linear model
/// (`Parameter::is_flown_again`): per case the vehicle with that one parameter changed
/// (`plant_sim::dispersion`, the definition a campaign's flights use) is flown and linearized
/// again at the schedule points, and each point's controller is verified on that plant. The
/// changed plants are kept for the dispersed Monte Carlo, measuring with the points' gyro
/// blends. The modes are solved once: the parameters do not change the structure.
fn flown_again(
    model: &Model,
    (times, blends): (&[f64], &[GyroBlend]),
    schedules: &[PlaneSchedule],
    extremes: &[(Parameter, f64)],
    dt: f64,
    targets: &Targets,
) -> Result<(Vec<Sensitivity>, Vec<FlownExtreme>), String> {
    let v = model.vehicle;
    let flown: Vec<(Parameter, f64)> = extremes.iter().copied().filter(|(p, _)| p.is_flown_again()).collect();
    let grid = ModeGrid::new(model, v.spec.design.bending_modes).map_err(|e| format!("{}: {e}", v.file))?;
    let nominal = plant_sim::coefficients::Coefficients::from_modes(model, &grid);
    let per_case = flown
        .par_iter()
        .map(|&(parameter, factor)| {
            let mut values = Parameter::ALL.map(Parameter::nominal);
            values[parameter.index()] = factor;
            let coefficients = dispersed_coefficients(model, &grid, &nominal, &values);
            let lin =
                along_reference_on(&dispersed_model(model, &values), &coefficients, times, &[Plane::Pitch, Plane::Yaw])
                    .map_err(|e| e.to_string())?;
            let mut out = Vec::new();
            let mut loops: [Vec<PlaneLoop>; 2] = [Vec::new(), Vec::new()];
            for ((plane, schedule), plane_loops) in
                [Plane::Pitch, Plane::Yaw].into_iter().zip(schedules).zip(&mut loops)
            {
                for ((lin, point), &blend) in lin.models.iter().zip(&schedule.points).zip(blends) {
                    let burning = model.burn.burning_at(lin.time_s);
                    let l = PlaneLoop::new(v, &lin.system, plane, &burning, lin.time_s, blend)?;
                    let case = sensitivity::Case { time_s: point.time_s, plane: plane_name(plane), parameter, factor };
                    out.push(sensitivity::assess(case, &l, &point.controller, dt, targets).map_err(|e| e.to_string())?);
                    plane_loops.push(l);
                }
            }
            Ok((out, FlownExtreme { parameter, value: factor, loops }))
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(|e| format!("{}: sensitivity of the vehicle flown again: {e}", v.file))?;
    let (cases, extremes): (Vec<Vec<Sensitivity>>, Vec<FlownExtreme>) = per_case.into_iter().unzip();
    Ok((cases.into_iter().flatten().collect(), extremes))
}

/// The dispersed Monte Carlo at every schedule point and plane (`synth::dispersed`).
fn monte_carlo(
    model: &Model,
    point_loops: &[Vec<PlaneLoop>],
    schedules: &[PlaneSchedule],
    flown: &[FlownExtreme],
    dt: f64,
) -> Result<DispersedReport, String> {
    let v = model.vehicle;
    let d = &v.spec.dispersions;
    let targets = Targets::dispersed(&v.spec.design);
    let cases: Vec<(usize, usize)> = (0..2).flat_map(|p| (0..schedules[p].points.len()).map(move |i| (p, i))).collect();
    let points = cases
        .par_iter()
        .map(|&(p, i)| {
            let point = &schedules[p].points[i];
            let extremes: Vec<(Parameter, f64, &Lti)> =
                flown.iter().map(|a| (a.parameter, a.value, &a.loops[p][i].plant)).collect();
            let draws = dispersed::values(d, i, p);
            let plane = plane_name([Plane::Pitch, Plane::Yaw][p]);
            dispersed::at_point(&point_loops[p][i], &extremes, &point.controller, dt, &targets, &draws)
                .map(|draws| PointDraws { time_s: point.time_s, plane, draws })
                .map_err(|e| format!("{}: dispersed Monte Carlo at {} s, {plane}: {e}", v.file, point.time_s))
        })
        .collect::<Result<Vec<_>, String>>()?;
    let drivers = dispersed::drivers(&points);
    Ok(DispersedReport { seed: d.seed, draws_per_point: d.draws, targets: Some(targets), points, drivers })
}

fn margins_report(
    model: &Model,
    method: Method,
    targets: &Targets,
    (s, loops): (&[PlaneSchedule], &[Vec<PlaneLoop>]),
    sensitivity: Vec<Sensitivity>,
) -> Result<MarginsReport, String> {
    let v = model.vehicle;
    let mut times = Vec::new();
    for (i, p) in s[0].points.iter().enumerate() {
        let entry = |k: usize| -> Result<PlaneEntry, String> {
            let p = &s[k].points[i];
            let beyond_any_design = if p.margins.violations.is_empty() {
                None
            } else {
                Beyond::of(&loops[k][i].plant, targets).map_err(|e| format!("t = {} s: {e}", p.time_s))?
            };
            Ok(PlaneEntry {
                tuning: Some(p.tuning.clone()),
                margins: p.margins.clone(),
                baseline: p.baseline.clone().map(|(gains, margins)| Baseline { gains, margins }),
                filter_phase_at_crossover_deg: p.filter_phase_at_crossover_deg,
                beyond_any_design,
            })
        };
        let blend = loops[0][i].blend;
        let gyro_weights = blend.weights;
        times.push(TimeEntry { time_s: p.time_s, kind: "point", gyro_weights, pitch: entry(0)?, yaw: entry(1)? });
        if let (Some(m), Some(next)) = (s[0].midpoints.get(i), loops[0].get(i + 1)) {
            let entry = |k: usize| PlaneEntry {
                tuning: None,
                margins: s[k].midpoints[i].margins.clone(),
                baseline: None,
                filter_phase_at_crossover_deg: None,
                beyond_any_design: None,
            };
            let gyro_weights = blend.mix(&next.blend, 0.5).weights;
            times.push(TimeEntry { time_s: m.time_s, kind: "midpoint", gyro_weights, pitch: entry(0), yaw: entry(1) });
        }
    }
    let mut violations = Vec::new();
    for t in &times {
        for (name, e) in [("pitch", &t.pitch), ("yaw", &t.yaw)] {
            for what in &e.margins.violations {
                violations.push(format!("t = {:.2} s ({}), {name}: {what}", t.time_s, t.kind));
            }
        }
    }
    Ok(MarginsReport {
        vehicle: v.spec.vehicle.name.clone(),
        method,
        controller_rate_hz: v.spec.design.controller_rate_hz,
        targets: *targets,
        rate_gyros: gyro_sensors(v).map(|(_, g)| g.name.clone()).collect(),
        meets_targets: violations.is_empty(),
        times,
        violations,
        beyond_any_design: sensitivity::beyond_any_design(&sensitivity),
        sensitivity,
        f32_tables: F32Check::default(),
        dispersed: DispersedReport::default(),
        fallback: Vec::new(),
    })
}

/// A plane's controller in the table's f32 layout.
fn gains(c: &PlaneController) -> Result<PlaneGains, String> {
    fn vec<const N: usize>(m: &nalgebra::DMatrix<f64>) -> Result<heapless::Vec<f32, N>, String> {
        // Row-major.
        let mut out = heapless::Vec::new();
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                out.push(m[(i, j)] as f32)
                    .map_err(|_| format!("a {}x{} matrix exceeds the table's capacity", m.nrows(), m.ncols()))?;
            }
        }
        Ok(out)
    }
    let filters = |k: usize| -> Result<heapless::Vec<Coefficients, { table::MAX_SECTIONS }>, String> {
        c.filters[k]
            .iter()
            .map(|q| Coefficients { b: q.b.map(|x| x as f32), a: q.a.map(|x| x as f32) })
            .try_fold(heapless::Vec::new(), |mut v, q| {
                v.push(q).map(|_| v).map_err(|_| "too many filter sections".to_string())
            })
    };
    Ok(PlaneGains {
        a: vec(&c.a)?,
        b: vec(&c.b)?,
        c: vec(&c.c)?,
        d: [c.d[(0, 0)] as f32, c.d[(1, 0)] as f32],
        k: vec(&c.k)?,
        l: vec(&c.l)?,
        filters: [filters(0)?, filters(1)?],
        y_ref: c.y_ref.map(|x| x as f32),
        u_ref: c.u_ref as f32,
    })
}

/// The mirror `tables.json`: the binary decoded back through fc-core's loader.
#[derive(Debug, Serialize)]
struct TablesMirror<'a> {
    header: &'a table::Header,
    limits: &'a Limits,
    states: &'a [crate::lti::Signal],
    program: Vec<ProgramPoint>,
    points: Vec<Point>,
}

/// `tables.bin` and its mirror `tables.json` of a synthesis.
pub fn tables(model: &Model, synthesis: &Synthesis) -> Result<(Vec<u8>, String), String> {
    let v = model.vehicle;
    let (s, program_times_s, program_elevation_rad) =
        (&synthesis.schedules, &synthesis.program_times_s, &synthesis.program_elevation_rad);
    let points: Vec<Point> = (0..s[0].points.len())
        .map(|i| {
            Ok(Point {
                time_s: s[0].points[i].time_s as f32,
                gyro_weights: synthesis.loops[0][i].blend.weights.map(|w| w as f32),
                planes: [gains(&s[0].points[i].controller)?, gains(&s[1].points[i].controller)?],
            })
        })
        .collect::<Result<_, String>>()?;
    let program: Vec<ProgramPoint> = program_times_s
        .iter()
        .zip(program_elevation_rad)
        .map(|(&t, &e)| ProgramPoint { time_s: t as f32, elevation_rad: e as f32 })
        .collect();
    let first = s[0].points[0].time_s;
    let burning: Vec<_> = v.spec.engines.iter().enumerate().filter(|(e, _)| model.burn.burning(*e, first)).collect();
    let limits = Limits {
        gimbal_rad: model.gimbal_limit_deg(first, first).to_radians() as f32,
        gimbal_rate_rad_s: burning
            .iter()
            .map(|(_, e)| e.gimbal_rate_limit_deg_s)
            .fold(f64::INFINITY, f64::min)
            .to_radians() as f32,
        engines: burning.iter().filter(|(e, _)| *e < 8).fold(0u8, |m, (e, _)| m | (1 << e)),
    };
    let name = if v.spec.vehicle.name.is_empty() { v.file.as_str() } else { v.spec.vehicle.name.as_str() };
    let mut buf = vec![0u8; 4096 + points.len() * 8192 + program.len() * 16];
    // Every rate gyro the frame carries, in the vehicle file's order: the first is the one the
    // design model measures with, the others its backups.
    let gyros = v.spec.sensors.iter().filter(|s| s.kind == SensorKind::RateGyro).count().min(MAX_GYROS);
    let contents = table::Contents {
        vehicle: name,
        rate_hz: v.spec.design.controller_rate_hz as f32,
        // What the verification flights fly: lift-off to the end of the first-stage burn.
        valid_s: [0.0, v.first_stage_end_s() as f32],
        gyros: ((1u16 << gyros) - 1) as u8,
        limits,
        program: &program,
        points: &points,
    };
    let n = table::write(&contents, &mut buf).map_err(|e| format!("cannot write the tables: {e:?}"))?;
    buf.truncate(n);
    let t = table::Table::load(&buf).map_err(|e| format!("the tables just written do not load back: {e:?}"))?;
    let mirror = TablesMirror {
        header: &t.header,
        limits: &t.limits,
        states: &s[0].points[0].controller.states,
        program: (0..t.program_len()).map(|i| t.program(i)).collect::<Result<_, _>>().map_err(|e| format!("{e:?}"))?,
        points: (0..t.points()).map(|i| t.point(i)).collect::<Result<_, _>>().map_err(|e| format!("{e:?}"))?,
    };
    let json = serde_json::to_string_pretty(&mirror).map_err(|e| e.to_string())? + "\n";
    Ok((buf, json))
}

impl MarginsReport {
    /// The line that says what the rate measurement is: the gyros blended, with their weights'
    /// ranges over the points, or the one gyro alone.
    fn rate_measurement(&self) -> String {
        let points: Vec<&TimeEntry> = self.times.iter().filter(|t| t.kind == "point").collect();
        let blended = points.iter().filter(|t| t.gyro_weights.iter().filter(|w| **w != 0.0).count() > 1).count();
        if blended == 0 {
            let first = self.rate_gyros.first().map_or("-", String::as_str);
            let why = if self.rate_gyros.len() < 2 {
                "the vehicle's only rate gyro"
            } else {
                "no two gyros see bending mode 1 with opposite slopes, or design.blend_gyros = false"
            };
            return format!("rate measurement: {first} alone ({why})\n");
        }
        let terms: Vec<String> = (self.rate_gyros.iter().enumerate())
            .filter_map(|(g, name)| {
                let [lo, hi] = crate::stats::extent(points.iter().map(|t| t.gyro_weights[g]));
                (hi > 0.0).then(|| if lo == hi { format!("{lo:.2} {name}") } else { format!("{lo:.2}-{hi:.2} {name}") })
            })
            .collect();
        format!(
            "rate measurement: {}, cancelling bending mode 1 at {blended} of {} points\n",
            terms.join(" + "),
            points.len()
        )
    }

    /// Per gyro fc-core may fall back to: at how many loops the tables still meet the nominal
    /// targets on it alone, and the worst.
    fn fallback_lines(&self) -> String {
        let mut gyros: Vec<&str> = self.fallback.iter().map(|c| c.gyro.as_str()).collect();
        gyros.sort_unstable();
        gyros.dedup();
        let mut s = String::new();
        if !gyros.is_empty() {
            s += "the tables on one gyro alone (fc-core's measurement when another fails; nominal targets, not gating):\n";
        }
        for gyro in gyros {
            let cases: Vec<&FallbackCase> = self.fallback.iter().filter(|c| c.gyro == gyro).collect();
            let met = cases.iter().filter(|c| c.violations.is_empty()).count();
            let unstable = cases.iter().filter(|c| !c.closed_loop_stable).count();
            s += &format!("  {gyro}: targets met at {met} of {} loops, {unstable} unstable", cases.len());
            if let Some(w) =
                cases.iter().min_by(|a, b| a.worst_slack.total_cmp(&b.worst_slack)).filter(|w| w.worst_slack < 0.0)
            {
                s += &format!("; worst t = {:.2} s {}: {}", w.time_s, w.plane, w.violations.join("; "));
            }
            s += "\n";
        }
        s
    }

    /// The closing summary: per time, the worse of the two planes.
    pub fn render(&self) -> String {
        let mut s = match self.method {
            Method::Lqg => String::new(),
            Method::Classical => {
                "classical design: PD behind searched filters at every point (--method classical)\n".into()
            }
        };
        s += &format!(
            "{:>8} {:>9} {:>10} {:>9} {:>26} {:>7} {:>9}\n",
            "t_s", "kind", "rigid_GM", "PM_deg", "worst flex margin", "stable", "PD_meets"
        );
        for t in &self.times {
            let (p, y) = (&t.pitch.margins, &t.yaw.margins);
            let gm = [p.rigid_gain_margin_db, y.rigid_gain_margin_db]
                .into_iter()
                .flatten()
                .map(f64::abs)
                .fold(f64::INFINITY, f64::min);
            let pm = [p.rigid_phase_margin_deg, y.rigid_phase_margin_deg]
                .into_iter()
                .flatten()
                .fold(f64::INFINITY, f64::min);
            let flex =
                [p.worst_mode(), y.worst_mode()].into_iter().flatten().min_by(|a, b| a.slack.total_cmp(&b.slack));
            let flex = flex.map_or("-".to_string(), |m| {
                let unit = if m.stabilization == crate::synth::verify::Stabilization::Gain { "dB" } else { "deg" };
                format!("{} {:.1} {unit}", m.mode, m.margin)
            });
            let fmt = |x: f64, unit: &str| if x.is_finite() { format!("{x:.1} {unit}") } else { "-".into() };
            let pd = match (&t.pitch.baseline, &t.yaw.baseline) {
                (Some(a), Some(b)) if a.margins.violations.is_empty() && b.margins.violations.is_empty() => "yes",
                (Some(_), Some(_)) => "no",
                _ => "",
            };
            s += &format!(
                "{:>8.2} {:>9} {:>10} {:>9} {:>26} {:>7} {:>9}\n",
                t.time_s,
                t.kind,
                fmt(gm, "dB"),
                fmt(pm, ""),
                flex,
                if p.closed_loop_stable && y.closed_loop_stable { "yes" } else { "NO" },
                pd
            );
        }
        s += &self.rate_measurement();
        s += "worst cases under one-at-a-time parameter changes (nominal controller, dispersed targets):\n";
        for c in self.sensitivity.iter().take(SENSITIVITY_SHOWN) {
            s += &format!(
                "  t = {:>6.2} s {:>5}  {:?} x{:<5} slack {:>6.2}  {}\n",
                c.time_s, c.plane, c.parameter, c.factor, c.worst_slack, c.worst
            );
        }
        if !self.beyond_any_design.is_empty() {
            s += "dispersed beyond what any design can hold (no linear controller of this loop meets the dispersed targets there):\n";
            for b in &self.beyond_any_design {
                s += &format!("  {}\n", b.render());
            }
        }
        s += &self.dispersed.render();
        let f = &self.f32_tables;
        s += &format!(
            "the f32 tables that fly, verified again at {} points and planes: worst slack within {:.2e} of the design's{}\n",
            f.loops,
            f.worst_slack_change,
            if f.violations.is_empty() { "" } else { "; they miss targets the design met" }
        );
        s += &self.fallback_lines();
        if self.violations.is_empty() {
            s += &format!("every point and midpoint meets its targets ({} times, both planes)\n", self.times.len());
        } else {
            s += &format!("{} targets missed:\n", self.violations.len());
            for v in &self.violations {
                s += &format!("  {v}\n");
            }
            for t in &self.times {
                for (plane, e) in [("pitch", &t.pitch), ("yaw", &t.yaw)] {
                    if let Some(b) = &e.beyond_any_design {
                        s += &format!(
                            "  t = {:.2} s ({}), {plane}: the vehicle's limit, {}\n",
                            t.time_s,
                            t.kind,
                            b.describe()
                        );
                    }
                }
            }
        }
        s
    }
}
