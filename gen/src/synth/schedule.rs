//! The gain schedule of one plane: a controller per schedule point, tuned on the full-order loop,
//! then checked at every midpoint with the interpolated controller fc-core will run there.
//!
//! Per point, LQG designs over a grid of tunings (`RHO_GRID` x `MEASUREMENT_SCALES`, at the first
//! of `SLOSH_RATE_NOISES_M_S` that meets the targets) are each verified on the full plant. The
//! tuning path along the schedule is then chosen by dynamic programming: among the designs that
//! meet every target, the path with the least change of tuning (in decades) from point to point,
//! so that neighbouring controllers are alike and their interpolation is sound; a point with no
//! design that meets its targets takes its best (largest worst slack) and is reported. Each
//! midpoint's plant is linearized at the midpoint time and verified with the elementwise
//! interpolation of its two neighbours. Each point also gets the classical PD baseline with the
//! same filters (`classical`), verified the same way. With `Method::Classical` the points are the
//! searched PD designs instead (`design_classical`), and the midpoints are verified the same way
//! (`finish`).

use super::classical::{self, Cases, Classical, Knobs, Pd};
use super::lqg::{self, PlaneController, Tuning};
use super::notch::{Biquad, Section, cascade_at};
use super::plane::{ModeKind, PlaneLoop};
use super::sensitivity::{Parameter, linear_cases};
use super::verify::{LoopMargins, Targets, verify};
use rayon::prelude::*;

/// Control weights scanned per point.
pub const RHO_GRID: [f64; 6] = [3.162_277_66, 10.0, 31.622_776_6, 100.0, 316.227_766, 1000.0];
/// Factors on the sensors' noise for the Kalman filter, scanned per point.
pub const MEASUREMENT_SCALES: [f64; 3] = [15.0, 20.0, 30.0];
/// Weight of the lateral velocity in the LQR (relative, see `lqg`).
pub const VELOCITY_WEIGHT: f64 = 10.0;
/// Depth (numerator damping) of the bending notches.
pub const NOTCH_ZETA_ZERO: f64 = 0.05;
/// Width (denominator damping) of the notch for a mode that does not move; a mode that moves
/// across the interval widens it by the relative spread.
pub const NOTCH_ZETA_POLE: f64 = 0.5;
/// Corner of the second-order low-pass on both channels, relative to the first bending mode.
pub const LOW_PASS_RATIO: f64 = 1.5;
pub const LOW_PASS_ZETA: f64 = 0.7;

/// Which synthesis designs the schedule (`gen design --method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// LQR and Kalman predictor per point, tuned on the full-order loop (`lqg`).
    #[default]
    Lqg,
    /// PD behind shaped filters, optimized per point on the nominal and dispersed loops
    /// (`classical`).
    Classical,
}

/// What a point's synthesis chose.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Tuned {
    Lqg(Tuning),
    Classical(Classical),
}

/// One designed point.
#[derive(Debug, Clone)]
pub struct PointDesign {
    pub time_s: f64,
    pub tuning: Tuned,
    pub controller: PlaneController,
    pub margins: LoopMargins,
    /// The classical PD baseline with the same filters, for comparison (LQG points).
    pub baseline: Option<(Pd, LoopMargins)>,
    /// Phase of the attitude and rate filter cascades at the rigid crossover (deg): what the
    /// bending filters cost the rigid loop.
    pub filter_phase_at_crossover_deg: Option<[f64; 2]>,
}

/// The verification at a midpoint.
#[derive(Debug, Clone)]
pub struct Midpoint {
    pub time_s: f64,
    pub margins: LoopMargins,
}

/// The schedule of one plane.
#[derive(Debug, Clone)]
pub struct PlaneSchedule {
    pub points: Vec<PointDesign>,
    pub midpoints: Vec<Midpoint>,
}

/// The notch of a mode whose frequency lies in `[lo, hi]`: centred on their geometric mean, as
/// wide as their ratio.
/// `width` scales both dampings: the same depth, a band `width` times as wide.
fn notch(lo: f64, hi: f64, width: f64, dt: f64) -> Biquad {
    let w0 = (lo * hi).sqrt();
    Section::notch(w0, width * NOTCH_ZETA_ZERO, width * (NOTCH_ZETA_POLE + (hi / lo - 1.0))).tustin(dt, Some(w0))
}

/// The filters of a point, the same on both channels. `bending_rad_s[k]` holds bending mode k + 1
/// at the point and its neighbours: the first mode is notched over its range across the
/// neighbouring interval (it sits near the rigid crossover, where a wider notch costs phase); each
/// further one over its range widened by the bending frequency's dispersion (`dispersed`, its
/// extreme factors), so that it stays gain-stabilized in every dispersed vehicle; a low-pass
/// above the first mode.
pub fn filters(bending_rad_s: &[Vec<f64>], dispersed: [f64; 2], dt: f64) -> [Vec<Biquad>; 2] {
    let mut sections = notches(bending_rad_s, dispersed, dt);
    let lp = low_pass_rad_s(bending_rad_s, dt);
    sections.push(Section::low_pass(lp, LOW_PASS_ZETA).tustin(dt, Some(lp)));
    [sections.clone(), sections]
}

/// The (lowest, highest) of a mode's frequencies.
fn range(w: &[f64]) -> (f64, f64) {
    (w.iter().copied().fold(f64::INFINITY, f64::min), w.iter().copied().fold(0.0, f64::max))
}

/// The bending notches of `filters`, without its low-pass.
pub fn notches(bending_rad_s: &[Vec<f64>], dispersed: [f64; 2], dt: f64) -> Vec<Biquad> {
    notches_of_width(bending_rad_s, dispersed, 1.0, dt)
}

/// `notches` with the first mode's notch `first_width` times as wide (the same depth).
pub fn notches_of_width(bending_rad_s: &[Vec<f64>], dispersed: [f64; 2], first_width: f64, dt: f64) -> Vec<Biquad> {
    bending_rad_s
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let (lo, hi) = range(w);
            if k == 0 { notch(lo, hi, first_width, dt) } else { notch(lo * dispersed[0], hi * dispersed[1], 1.0, dt) }
        })
        .collect()
}

/// The low-pass corner of `filters`: `LOW_PASS_RATIO` above the first mode's highest frequency,
/// below the Nyquist frequency's 0.8.
pub fn low_pass_rad_s(bending_rad_s: &[Vec<f64>], dt: f64) -> f64 {
    let first_hi = bending_rad_s.first().map_or(0.0, |w| range(w).1);
    (LOW_PASS_RATIO * first_hi).min(0.8 * std::f64::consts::PI / dt)
}

/// The frequencies of the `notched` bending modes at every point of a schedule and its two
/// neighbours, what `filters` of each point is made of: `[point][mode][neighbour]`.
pub fn notched_frequencies(loops: &[PlaneLoop], notched: usize) -> Result<Vec<Vec<Vec<f64>>>, String> {
    let bending: Vec<Vec<f64>> = loops
        .iter()
        .map(|plane| {
            let w: Vec<f64> =
                plane.modes.iter().filter(|m| m.kind == ModeKind::Bending).map(|m| m.omega_rad_s).take(notched).collect();
            if w.len() < notched {
                return Err(format!(
                    "design.notched_bending_modes = {notched}, but the model has {} bending modes (design.bending_modes)",
                    w.len()
                ));
            }
            Ok(w)
        })
        .collect::<Result<_, String>>()?;
    let n = loops.len();
    Ok((0..n)
        .map(|i| {
            let near = &bending[i.saturating_sub(1)..(i + 2).min(n)];
            (0..notched).map(|k| near.iter().map(|w| w[k]).collect()).collect()
        })
        .collect())
}

/// What a schedule point's design starts from besides its loop: its flight time, the measurements
/// and command on the reference flight, the notched modes' frequencies there and at its
/// neighbours (`notched_frequencies`) and the bending frequency's dispersion (its extreme
/// factors), which make its filters.
#[derive(Debug, Clone)]
pub struct PointSpec {
    pub time_s: f64,
    pub reference: ([f64; 2], f64),
    pub bending_rad_s: Vec<Vec<f64>>,
    pub bending_spread: [f64; 2],
}

impl PointSpec {
    /// The LQG's filters (`filters`).
    pub fn filters(&self, dt: f64) -> [Vec<Biquad>; 2] {
        filters(&self.bending_rad_s, self.bending_spread, dt)
    }
}

/// Every candidate design at one point, verified; or, when none can be made, the first reason.
/// Where no design of the grid meets the targets, the grid is refined around the best one
/// (`REFINEMENTS` times, each a finer step in both knobs).
fn candidates(
    plane: &PlaneLoop,
    filters: &[Vec<Biquad>; 2],
    dt: f64,
    targets: &Targets,
    slosh_estimate_damping: f64,
) -> Result<Vec<Candidate>, String> {
    let grid: Vec<(f64, f64)> =
        MEASUREMENT_SCALES.iter().flat_map(|&m| RHO_GRID.iter().map(move |&r| (r, m))).collect();
    let mut all = Vec::new();
    for &noise_m_s in &SLOSH_RATE_NOISES_M_S {
        let pendulum = Pendulums { rate_noise_m_s: noise_m_s, estimate_damping: slosh_estimate_damping };
        let mut out = designs(plane, filters, dt, targets, &grid, pendulum)?;
        for round in 0..REFINEMENTS as u32 {
            if out.iter().any(|c| c.2.violations.is_empty()) {
                break;
            }
            let Some(best) = out.iter().max_by(|a, b| a.2.worst_slack(targets).total_cmp(&b.2.worst_slack(targets)))
            else {
                break;
            };
            out.extend(designs(plane, filters, dt, targets, &near(&best.0, round), pendulum).unwrap_or_default());
        }
        let met = out.iter().any(|c| c.2.violations.is_empty());
        all.extend(out);
        if met {
            break;
        }
    }
    Ok(all)
}

/// The process noise on the pendulums' velocities, tried in this order at each point: the first
/// whose grid (refined) meets the nominal targets is the point's. A faster pendulum estimate
/// tolerates the pendulum's frequency error but costs rigid margin where the pendulums sit near
/// the crossover (docs/design.md measures the levels: on the example 0.06 then 0.03 m/s cut the
/// dispersed misses from 34 % to 14 % of the draws; 0.1 and 0.15 did worse).
pub const SLOSH_RATE_NOISES_M_S: [f64; 2] = [0.06, super::lqg::SLOSH_RATE_NOISE_M_S];

/// Six tunings around `t`, closer at each refinement round: rho by a quarter decade and the
/// measurement scale by 30 %, halved each round.
fn near(t: &Tuning, round: u32) -> Vec<(f64, f64)> {
    let step = 10f64.powf(0.25 / f64::from(1 << round));
    let scale = 1.0 + 0.3 / f64::from(1 << round);
    [(step, 1.0), (1.0 / step, 1.0), (1.0, scale), (1.0, 1.0 / scale), (step, scale), (1.0 / step, 1.0 / scale)]
        .iter()
        .map(|&(fr, fm)| (t.rho * fr, t.measurement_scale * fm))
        .collect()
}

/// Grid refinements at a point where no design meets the targets.
pub const REFINEMENTS: usize = 3;

/// Refinements of the points beside midpoints that still miss a target after the repair.
pub const MIDPOINT_REFINEMENTS: usize = 2;

/// How a point's estimator treats the pendulums: the process noise on their velocities and their
/// least damping in its model.
#[derive(Debug, Clone, Copy)]
struct Pendulums {
    rate_noise_m_s: f64,
    estimate_damping: f64,
}

/// The designs of the given (rho, measurement scale) pairs that can be made, verified; or, when
/// none can, the first reason.
fn designs(
    plane: &PlaneLoop,
    filters: &[Vec<Biquad>; 2],
    dt: f64,
    targets: &Targets,
    tunings: &[(f64, f64)],
    pendulums: Pendulums,
) -> Result<Vec<Candidate>, String> {
    let mut out = Vec::new();
    let mut first_error = None;
    for &(rho, measurement_scale) in tunings {
        let tuning = Tuning {
            rho,
            measurement_scale,
            velocity_weight: VELOCITY_WEIGHT,
            slosh_rate_noise_m_s: pendulums.rate_noise_m_s,
            slosh_estimate_damping: pendulums.estimate_damping,
        };
        let made =
            lqg::design(plane, dt, tuning, plane.noise, filters.clone()).map_err(|e| e.to_string()).and_then(|c| {
                let m = c.lti(dt).and_then(|k| verify(plane, &k, dt, targets)).map_err(|e| e.to_string())?;
                Ok((tuning, c, m))
            });
        match made {
            Ok(c) => out.push(c),
            Err(e) => {
                first_error.get_or_insert(format!("rho {rho}, measurement scale {measurement_scale}: {e}"));
            }
        }
    }
    if out.is_empty() { Err(first_error.unwrap_or_default()) } else { Ok(out) }
}

/// A tuning, its controller and the controller's verification.
type Candidate = (Tuning, PlaneController, LoopMargins);

/// Alternatives tried per point in the window around a midpoint that misses a target.
pub const REPAIR_CANDIDATES: usize = 6;

/// Points on each side of a failing midpoint whose designs the repair may change.
pub const REPAIR_REACH: usize = 3;

/// How good a verification is, for the choices: `SLACK_REWARD` times its slack (up to the cap)
/// when it meets every target, `-VIOLATION_COST` times (1 + shortfall) when it does not. A
/// point's cost in the tuning path is its negative.
fn quality(m: &LoopMargins, targets: &Targets) -> f64 {
    let s = m.worst_slack(targets);
    if m.violations.is_empty() { SLACK_REWARD * s.min(SLACK_REWARD_CAP) } else { -VIOLATION_COST * (1.0 - s.min(0.0)) }
}

/// Local repair of the path at midpoints that miss a target. Around each, the points within
/// `REPAIR_REACH` choose again among their best few designs that meet their own targets: an exact
/// chain optimization (dynamic programming) of the points' and the window's midpoints' qualities,
/// the window's ends joined to the path outside it. The points stay designs that meet their
/// targets (or keep their own when none does); only midpoint verifications are added, a few
/// hundred per failing midpoint. Returns the midpoints that still miss a target.
fn repair_midpoints(
    all: &[Vec<Candidate>],
    path: &mut [usize],
    mid_loops: &[PlaneLoop],
    dt: f64,
    targets: &Targets,
) -> Vec<usize> {
    let mid = |i: usize, a: usize, b: usize| -> f64 {
        let c = all[i][a].1.lerp(&all[i + 1][b].1, 0.5);
        c.lti(dt).and_then(|k| verify(&mid_loops[i], &k, dt, targets)).map_or(-1e3, |m| quality(&m, targets))
    };
    let node = |p: usize, a: usize| quality(&all[p][a].2, targets);
    let n_mid = mid_loops.len();
    let mut scores: Vec<f64> = (0..n_mid).into_par_iter().map(|i| mid(i, path[i], path[i + 1])).collect();
    for i in 0..n_mid {
        if scores[i] >= 0.0 {
            continue;
        }
        // Points lo..=hi may change; midpoints lo - 1 and hi join the window to the fixed path.
        let lo = (i + 1).saturating_sub(REPAIR_REACH);
        let hi = (i + REPAIR_REACH).min(n_mid);
        let options: Vec<Vec<usize>> = (lo..=hi)
            .map(|p| {
                let mut o: Vec<usize> = (0..all[p].len()).filter(|&k| all[p][k].2.violations.is_empty()).collect();
                o.sort_by(|&a, &b| all[p][b].2.worst_slack(targets).total_cmp(&all[p][a].2.worst_slack(targets)));
                o.truncate(REPAIR_CANDIDATES);
                if !o.contains(&path[p]) {
                    o.push(path[p]);
                }
                o
            })
            .collect();
        // The window's value now: its points and every midpoint it touches.
        let before: f64 = (lo..=hi).map(|p| node(p, path[p])).sum::<f64>()
            + (lo.saturating_sub(1)..=hi.min(n_mid - 1)).map(|m| scores[m]).sum::<f64>();
        // value[j][a]: the best value of points lo..=lo + j with option a at lo + j, and its choice.
        let mut value: Vec<Vec<(f64, usize)>> = vec![
            options[0]
                .par_iter()
                .map(|&a| (node(lo, a) + if lo > 0 { mid(lo - 1, path[lo - 1], a) } else { 0.0 }, usize::MAX))
                .collect(),
        ];
        for j in 1..options.len() {
            let prev = &value[j - 1];
            let row: Vec<(f64, usize)> = options[j]
                .par_iter()
                .map(|&b| {
                    let (best, from) = options[j - 1]
                        .iter()
                        .enumerate()
                        .map(|(k, &a)| (prev[k].0 + mid(lo + j - 1, a, b), k))
                        .max_by(|x, y| x.0.total_cmp(&y.0))
                        .unwrap_or((f64::NEG_INFINITY, 0));
                    (best + node(lo + j, b), from)
                })
                .collect();
            value.push(row);
        }
        let last = options.len() - 1;
        let tail = |b: usize| if hi < n_mid { mid(hi, b, path[hi + 1]) } else { 0.0 };
        let ends: Vec<f64> = options[last].par_iter().map(|&b| tail(b)).collect();
        let Some((mut k, best)) =
            value[last].iter().zip(&ends).map(|(v, t)| v.0 + t).enumerate().max_by(|x, y| x.1.total_cmp(&y.1))
        else {
            continue;
        };
        let mut choice = vec![0; options.len()];
        for j in (0..options.len()).rev() {
            choice[j] = options[j][k];
            k = value[j][k].1;
        }
        if best > before + 1e-12 {
            for (j, &a) in choice.iter().enumerate() {
                path[lo + j] = a;
            }
            for m in lo.saturating_sub(1)..=hi.min(n_mid - 1) {
                scores[m] = mid(m, path[m], path[m + 1]);
            }
        }
    }
    (0..n_mid).filter(|&i| scores[i] < 0.0).collect()
}

/// Distance between two tunings in decades.
fn distance(a: &Tuning, b: &Tuning) -> f64 {
    (a.rho / b.rho).log10().abs()
        + (a.measurement_scale / b.measurement_scale).log10().abs()
        + (a.slosh_rate_noise_m_s / b.slosh_rate_noise_m_s).log10().abs()
}

/// Designs one plane's schedule. `loops` and `specs` are at the schedule times, `mid_loops` at
/// the midpoints; `slosh_estimate_damping` is the estimator's least pendulum damping
/// (`lqg::estimator_model`).
pub fn design(
    loops: &[PlaneLoop],
    mid_loops: &[PlaneLoop],
    specs: &[PointSpec],
    dt: f64,
    targets: &Targets,
    slosh_estimate_damping: f64,
) -> Result<PlaneSchedule, String> {
    let n = loops.len();
    let times_s: Vec<f64> = specs.iter().map(|p| p.time_s).collect();
    let filters: Vec<[Vec<Biquad>; 2]> = specs.iter().map(|s| s.filters(dt)).collect();
    let mut all: Vec<Vec<Candidate>> = (0..n)
        .into_par_iter()
        .map(|i| {
            candidates(&loops[i], &filters[i], dt, targets, slosh_estimate_damping)
                .map_err(|e| format!("t = {} s: no tuning gives a design ({e})", times_s[i]))
        })
        .collect::<Result<_, _>>()?;
    let mut path = choose(&all, targets);
    let mut failing = repair_midpoints(&all, &mut path, mid_loops, dt, targets);
    // Where a midpoint still misses, the points beside it get designs near their chosen ones
    // (margin to spare at the points is what the midpoint lives on), and the repair runs again.
    for round in 0..MIDPOINT_REFINEMENTS as u32 {
        if failing.is_empty() {
            break;
        }
        let mut neighbours: Vec<usize> = failing.iter().flat_map(|&i| [i, i + 1]).collect();
        neighbours.dedup();
        let added: Vec<(usize, Vec<Candidate>)> = neighbours
            .par_iter()
            .map(|&p| {
                let chosen = &all[p][path[p]].0;
                let tunings = near(chosen, round + 1);
                let pendulums = Pendulums {
                    rate_noise_m_s: chosen.slosh_rate_noise_m_s,
                    estimate_damping: chosen.slosh_estimate_damping,
                };
                (p, designs(&loops[p], &filters[p], dt, targets, &tunings, pendulums).unwrap_or_default())
            })
            .collect();
        for (p, c) in added {
            all[p].extend(c);
        }
        failing = repair_midpoints(&all, &mut path, mid_loops, dt, targets);
    }
    let points: Vec<PointDesign> = path
        .par_iter()
        .enumerate()
        .map(|(i, &k)| {
            let (tuning, controller, margins) = all[i][k].clone();
            let (y_ref, u_ref) = specs[i].reference;
            let controller = PlaneController { y_ref, u_ref, ..controller };
            let baseline = classical::tune(&loops[i], &controller.filters, dt, targets)
                .map_err(|e| format!("t = {} s: classical baseline: {e}", times_s[i]))?;
            Ok(point_design(times_s[i], Tuned::Lqg(tuning), controller, margins, Some(baseline), dt))
        })
        .collect::<Result<_, String>>()?;
    finish(points, mid_loops, dt, targets)
}

/// A point's design with the phase its filters cost at the rigid crossover.
fn point_design(
    time_s: f64,
    tuning: Tuned,
    controller: PlaneController,
    margins: LoopMargins,
    baseline: Option<(Pd, LoopMargins)>,
    dt: f64,
) -> PointDesign {
    let filter_phase_at_crossover_deg = margins
        .rigid_crossover_rad_s
        .map(|w| [0, 1].map(|c| cascade_at(&controller.filters[c], w, dt).arg().to_degrees()));
    PointDesign { time_s, tuning, controller, margins, baseline, filter_phase_at_crossover_deg }
}

/// The schedule of the designed points, verified at every midpoint with the interpolated
/// controller; refused when the controller's states change between points.
fn finish(
    points: Vec<PointDesign>,
    mid_loops: &[PlaneLoop],
    dt: f64,
    targets: &Targets,
) -> Result<PlaneSchedule, String> {
    for w in points.windows(2) {
        if w[0].controller.states != w[1].controller.states {
            return Err(format!(
                "t = {} s to {} s: the design model's states change (an engine starts or stops): the schedule cannot interpolate across it",
                w[0].time_s, w[1].time_s
            ));
        }
    }
    let midpoints = mid_loops
        .par_iter()
        .enumerate()
        .map(|(i, plane)| {
            let c = points[i].controller.lerp(&points[i + 1].controller, 0.5);
            let margins = c.lti(dt).and_then(|k| verify(plane, &k, dt, targets)).map_err(|e| e.to_string())?;
            Ok(Midpoint { time_s: 0.5 * (points[i].time_s + points[i + 1].time_s), margins })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(PlaneSchedule { points, midpoints })
}

/// Designs one plane's classical schedule (`Method::Classical`, `classical::optimize`): point by
/// point along the flight, each search started from the grid of `Knobs::starts` and from its
/// predecessor's knobs, judged on the nominal loop against `targets` and on every linear-model extreme of
/// `extremes` against `dispersed_targets`.
pub fn design_classical(
    loops: &[PlaneLoop],
    mid_loops: &[PlaneLoop],
    specs: &[PointSpec],
    dt: f64,
    (targets, dispersed_targets): (&Targets, &Targets),
    extremes: &[(Parameter, f64)],
) -> Result<PlaneSchedule, String> {
    let mut points: Vec<PointDesign> = Vec::with_capacity(loops.len());
    for (plane, spec) in loops.iter().zip(specs) {
        let at = |e: crate::lti::LtiError| format!("t = {} s: classical design: {e}", spec.time_s);
        let low_pass = low_pass_rad_s(&spec.bending_rad_s, dt);
        let mut starts = Knobs::starts(plane, low_pass);
        if let Some(Tuned::Classical(before)) = points.last().map(|p| &p.tuning) {
            starts.push(before.knobs);
        }
        let cases = Cases {
            nominal: plane,
            point: spec,
            targets,
            dispersed: linear_cases(plane, extremes).map(|(_, changed)| changed).collect(),
            dispersed_targets,
        };
        let (tuned, controller, margins, _) = classical::optimize(&cases, dt, &starts).map_err(at)?;
        let controller = PlaneController { y_ref: spec.reference.0, u_ref: spec.reference.1, ..controller };
        points.push(point_design(spec.time_s, Tuned::Classical(tuned), controller, margins, None, dt));
    }
    finish(points, mid_loops, dt, targets)
}

/// Cost of a design that misses a target, per unit of (normalized) shortfall, against one decade
/// of tuning change between neighbours.
pub const VIOLATION_COST: f64 = 20.0;
/// Reward of a design that meets its targets, per unit of normalized slack up to the cap: margin
/// at the points is what the interpolated controller at the midpoints lives on.
pub const SLACK_REWARD: f64 = 1.0;
pub const SLACK_REWARD_CAP: f64 = 0.5;

/// The candidate index per point (Viterbi): each design costs `VIOLATION_COST` times its
/// shortfall below the targets, or earns `SLACK_REWARD` per unit of slack when it meets them, each
/// step the change of tuning in decades; the path of least total cost keeps neighbouring
/// controllers alike, which is what makes their interpolation sound.
fn choose(all: &[Vec<Candidate>], targets: &Targets) -> Vec<usize> {
    let node = |i: usize, k: usize| -quality(&all[i][k].2, targets);
    let mut cost: Vec<Vec<f64>> = vec![(0..all[0].len()).map(|k| node(0, k)).collect()];
    let mut back: Vec<Vec<usize>> = vec![vec![0; all[0].len()]];
    for i in 1..all.len() {
        let (mut ci, mut bi) = (Vec::new(), Vec::new());
        for k in 0..all[i].len() {
            let (j, c) = (0..all[i - 1].len())
                .map(|j| (j, cost[i - 1][j] + distance(&all[i - 1][j].0, &all[i][k].0)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, 0.0));
            ci.push(c + node(i, k));
            bi.push(j);
        }
        cost.push(ci);
        back.push(bi);
    }
    let last = cost.len() - 1;
    let mut j = (0..cost[last].len()).min_by(|&a, &b| cost[last][a].total_cmp(&cost[last][b])).unwrap_or(0);
    let mut path = vec![0; all.len()];
    for i in (0..all.len()).rev() {
        path[i] = j;
        j = back[i][j];
    }
    path
}
