//! The classical controller: PD on attitude and rate behind second-order filter sections,
//! `u = -(kp theta_f + kd q_f)`, in two roles.
//!
//! - **The baseline** beside every LQG point (`tune`): the same filters as the LQG, gains from a
//!   rigid-loop placement scanned over `WN_GRID_RAD_S`, the one with the largest worst slack kept.
//!   It is the comparison a GNC engineer expects beside the LQG: same plant, same filters, same
//!   verification.
//! - **The design** of `gen design --method classical` (`optimize`): the placement's natural
//!   frequency and damping, a low-pass's corner and damping, a phase-shaping section's centre and
//!   pole/zero ratio and a gain-shaping section's centre and depth (`Knobs`), behind the LQG's
//!   bending notches, chosen by a compass search (Kolda, Lewis and Torczon, SIAM Review 45, 2003:
//!   the objective, a minimum over margins and cases, has no useful gradient). It maximizes the
//!   worst normalized slack over the nominal loop against the nominal targets (a nominal
//!   shortfall weighs `NOMINAL_FIRST` times more) and every linear-model dispersion extreme
//!   against the dispersed targets, with every bending mode above the first held to gain
//!   stabilization (`score`). Each point starts from a grid of knobs and from its predecessor's,
//!   so neighbouring points stay alike and their interpolation is sound.
//!
//! Placement: with the design model's rigid pitch terms, `q' = mu_alpha theta + mu_c delta`
//! (aerodynamic and control moment per inertia), the gains place the rigid characteristic
//! `s^2 + mu_c kd s + (mu_c kp - mu_alpha)` at natural frequency wn and damping zeta:
//! `kp = (wn^2 + mu_alpha) / mu_c`, `kd = 2 zeta wn / mu_c`.
//!
//! The design flies as fc-core's predictor (`PlaneController` with `A = C = L = I`, `B = D = 0`,
//! `K = [kp kd]`): the command of a tick uses the filtered measurements of the tick before, as the
//! LQG's prediction does, and a tick without a measurement holds them. The verification sees
//! exactly that one-tick delay.

use super::lqg::PlaneController;
use super::notch::{Biquad, Section, cascade};
use super::plane::{ModeKind, PlaneLoop};
use super::schedule::{PointSpec, notches_of_width};
use super::verify::{LoopMargins, Stabilization, Targets, verify};
use crate::lti::connect::{diag, series};
use crate::lti::{Lti, LtiError, Signal};
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;

/// Bending notches the classical filters hold: the tables' sections per channel less the
/// low-pass and the two shaping sections.
pub const NOTCHES: usize = fc_core::table::MAX_SECTIONS - 3;

/// Rigid-loop frequencies scanned.
pub const WN_GRID_RAD_S: [f64; 7] = [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0];
pub const ZETA: f64 = 0.7;

/// A tuned PD point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pd {
    pub wn_rad_s: f64,
    pub zeta: f64,
    pub kp: f64,
    pub kd: f64,
}

impl Pd {
    /// Gains from the design model's rigid terms, the rigid pair at wn with damping zeta.
    pub fn place(design: &Lti, wn: f64, zeta: f64) -> Result<Self, LtiError> {
        let find = |role: fn(&Signal) -> bool| design.states.iter().position(role);
        let (Some(theta), Some(rate)) =
            (find(|s| matches!(s, Signal::Attitude(_))), find(|s| matches!(s, Signal::Rate(_))))
        else {
            return Err(LtiError::Unsupported("the design model has no attitude and rate".into()));
        };
        let mu_alpha = design.a[(rate, theta)];
        // At low frequency the gimbal (and a compliant actuator's nozzle) follows its command,
        // and the engine's inertia reaction to the command (the direct term in B) and to the
        // angles cancel: the static control moment is the sum of all of them.
        let angle = |s: &Signal| matches!(s, Signal::Gimbal { rate: false, .. } | Signal::Nozzle { rate: false, .. });
        let mu_c: f64 =
            (0..design.order()).filter(|&j| angle(&design.states[j])).map(|j| design.a[(rate, j)]).sum::<f64>()
                + design.b[(rate, 0)];
        if mu_c.abs() < 1e-9 {
            return Err(LtiError::Unsupported("no control moment from the gimbals".into()));
        }
        Ok(Self { wn_rad_s: wn, zeta, kp: (wn * wn + mu_alpha) / mu_c, kd: 2.0 * zeta * wn / mu_c })
    }

    /// The controller from the two measurements to the command.
    pub fn lti(&self, filters: &[Vec<Biquad>; 2], dt: f64) -> Result<Lti, LtiError> {
        let f = diag(&[cascade(&filters[0], dt, "attitude"), cascade(&filters[1], dt, "rate")]);
        let gains = Lti {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, 2),
            c: DMatrix::zeros(1, 0),
            d: DMatrix::from_row_slice(1, 2, &[-self.kp, -self.kd]),
            dt: Some(dt),
            states: Vec::new(),
            inputs: vec!["attitude".into(), "rate".into()],
            outputs: vec!["command".into()],
        };
        series(&f, &gains)
    }
}

/// The best PD of the scan at one point, with its verification.
pub fn tune(
    plane: &PlaneLoop,
    filters: &[Vec<Biquad>; 2],
    dt: f64,
    targets: &Targets,
) -> Result<(Pd, LoopMargins), LtiError> {
    let mut best: Option<(Pd, LoopMargins)> = None;
    for &wn in &WN_GRID_RAD_S {
        let pd = Pd::place(&plane.design, wn, ZETA)?;
        let m = verify(plane, &pd.lti(filters, dt)?, dt, targets)?;
        if best.as_ref().is_none_or(|(_, b)| m.worst_slack(targets) > b.worst_slack(targets)) {
            best = Some((pd, m));
        }
    }
    best.ok_or_else(|| LtiError::Unsupported("empty frequency grid".into()))
}

/// What the search chooses at a point: the placement's rigid pair, the low-pass and the
/// phase-shaping section `r^2 (s^2 + 2 z wz s + wz^2) / (s^2 + 2 z wp s + wp^2)` with
/// `wz = w / sqrt(r)`, `wp = w sqrt(r)` and `z = SHAPING_ZETA` (unit gain at rest; `r > 1` leads
/// around w, `r < 1` lags, `r = 1` passes everything).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Knobs {
    pub wn_rad_s: f64,
    pub zeta: f64,
    pub low_pass_rad_s: f64,
    pub low_pass_zeta: f64,
    pub shaping_rad_s: f64,
    pub shaping_ratio: f64,
    /// The gain-shaping section `(s^2 + 2 d BUMP_ZETA wb s + wb^2) / (s^2 + 2 BUMP_ZETA wb s +
    /// wb^2)`: unit gain at rest and far above, a bump (`d > 1`) or a dip (`d < 1`) of `d` at wb,
    /// with the phase lead or lag it brings on either side, where the search needs it (by a
    /// pendulum near the crossover) without raising the loop's gain at the bending modes.
    pub bump_rad_s: f64,
    pub bump_depth: f64,
    /// The first bending mode's notch as a multiple of the LQG's width (the same depth): a narrow
    /// one costs the rigid loop less phase and leaves the mode to phase stabilization beside it.
    pub notch_width: f64,
}

/// Number of knobs.
const KNOBS: usize = 9;
/// The low-pass corner's place among them (`logs`, `BOUNDS`).
const LOW_PASS_KNOB: usize = 2;

/// The grid of starts (`Knobs::starts`).
pub const START_WN_RAD_S: [f64; 4] = [0.8, 1.2, 1.8, 2.8];
pub const START_ZETA: [f64; 2] = [0.6, 1.0];
pub const START_SHAPING_RATIO: [f64; 2] = [0.6, 1.6];
pub const START_BUMP_DEPTH: [f64; 3] = [0.5, 1.0, 2.0];

/// Damping of the phase-shaping section's zeros and poles.
pub const SHAPING_ZETA: f64 = 0.7;

/// The search's box, each knob's (lowest, highest); the low-pass's highest is also kept below
/// 0.8 times the Nyquist frequency. A lead (`r > 1`) raises the loop's gain at every bending mode
/// above it: on the example, before `score` held the higher modes to gain stabilization, the
/// search met its nominal targets with modes 2 to 4 phase-stabilized at high gain, which rang
/// through the actuators' free play in the design-wind flight. The rigid pair stays at 0.6 rad/s
/// or more: at 0.36 rad/s late in the burn the gimbal hardly moved, and bending mode 1 rang
/// through the free play with the loop's gain 30 dB below 0 dB at the mode.
pub const BOUNDS: [(f64, f64); KNOBS] =
    [(0.6, 6.0), (0.3, 1.5), (3.0, 400.0), (0.2, 1.0), (0.3, 60.0), (0.3, 3.0), (0.5, 60.0), (0.25, 4.0), (0.1, 2.0)];

/// Damping of the gain-shaping section's poles.
pub const BUMP_ZETA: f64 = 0.5;

/// The compass search's first and last step, in the knobs' natural logarithms, and its budget of
/// objective evaluations per search.
pub const FIRST_STEP: f64 = 0.4;
pub const LAST_STEP: f64 = 0.01;
pub const MAX_EVALUATIONS: usize = 400;

/// Searches per point, each from one of the best starts: the objective has local optima, and the
/// predecessor's knobs (one of the starts) can lead into a worse one than a start of the grid.
pub const SEARCHES: usize = 2;

/// The worst normalized slack at which a point's search stops: margin beyond it buys nothing the
/// midpoints need.
pub const SLACK_GOAL: f64 = 0.3;

impl Knobs {
    /// The search's starts on `plane`: the grid `START_WN_RAD_S` x `START_ZETA` x
    /// `START_SHAPING_RATIO` x `START_BUMP_DEPTH`, the shaping centred at twice wn and the bump at
    /// the plant's lowest mode (a pendulum, near the crossover), behind the LQG's low-pass.
    pub fn starts(plane: &PlaneLoop, low_pass_rad_s: f64) -> Vec<Self> {
        let lowest = plane.modes.iter().map(|m| m.omega_rad_s).fold(f64::INFINITY, f64::min);
        let bump_rad_s = if lowest.is_finite() { lowest } else { low_pass_rad_s / 3.0 };
        let mut out = Vec::new();
        for &wn_rad_s in &START_WN_RAD_S {
            for &zeta in &START_ZETA {
                for &shaping_ratio in &START_SHAPING_RATIO {
                    for &bump_depth in &START_BUMP_DEPTH {
                        out.push(Self {
                            wn_rad_s,
                            zeta,
                            low_pass_rad_s,
                            low_pass_zeta: super::schedule::LOW_PASS_ZETA,
                            shaping_rad_s: 2.0 * wn_rad_s,
                            shaping_ratio,
                            bump_rad_s,
                            bump_depth,
                            notch_width: 1.0,
                        });
                    }
                }
            }
        }
        out
    }

    fn logs(&self) -> [f64; KNOBS] {
        [
            self.wn_rad_s,
            self.zeta,
            self.low_pass_rad_s,
            self.low_pass_zeta,
            self.shaping_rad_s,
            self.shaping_ratio,
            self.bump_rad_s,
            self.bump_depth,
            self.notch_width,
        ]
        .map(f64::ln)
    }

    /// The knobs at the logarithms `x`, each held inside `BOUNDS` (and the low-pass below the
    /// Nyquist frequency's 0.8).
    fn at(x: [f64; KNOBS], dt: f64) -> Self {
        let mut k = [0.0; KNOBS];
        for (i, v) in k.iter_mut().enumerate() {
            let (lo, mut hi) = BOUNDS[i];
            if i == LOW_PASS_KNOB {
                hi = hi.min(0.8 * std::f64::consts::PI / dt);
            }
            *v = x[i].exp().clamp(lo, hi);
        }
        Self {
            wn_rad_s: k[0],
            zeta: k[1],
            low_pass_rad_s: k[2],
            low_pass_zeta: k[3],
            shaping_rad_s: k[4],
            shaping_ratio: k[5],
            bump_rad_s: k[6],
            bump_depth: k[7],
            notch_width: k[8],
        }
    }

    /// Both channels' filters: the notches, the low-pass and the two shaping sections (every point
    /// has the same sections, as the tables need; with `r = 1` and `d = 1` the shaping passes
    /// everything).
    pub fn filters(&self, point: &PointSpec, dt: f64) -> [Vec<Biquad>; 2] {
        let mut sections = notches_of_width(&point.bending_rad_s, point.bending_spread, self.notch_width, dt);
        let lp = self.low_pass_rad_s;
        sections.push(Section::low_pass(lp, self.low_pass_zeta).tustin(dt, Some(lp)));
        let (w, r) = (self.shaping_rad_s, self.shaping_ratio);
        let (wz, wp) = (w / r.sqrt(), w * r.sqrt());
        let shaping = Section {
            n: [r * r, 2.0 * SHAPING_ZETA * wz * r * r, wp * wp],
            d: [1.0, 2.0 * SHAPING_ZETA * wp, wp * wp],
        };
        sections.push(shaping.tustin(dt, Some(w)));
        let wb = self.bump_rad_s;
        sections.push(Section::notch(wb, self.bump_depth * BUMP_ZETA, BUMP_ZETA).tustin(dt, Some(wb)));
        [sections.clone(), sections]
    }
}

/// A designed classical point: its knobs and gains.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classical {
    pub knobs: Knobs,
    pub kp: f64,
    pub kd: f64,
}

/// The PD as fc-core's predictor (see the module doc): the state holds the last filtered
/// measurements.
pub fn controller(plane: &PlaneLoop, pd: &Pd, filters: [Vec<Biquad>; 2]) -> Result<PlaneController, LtiError> {
    let held = |role: fn(&Signal) -> bool, what: &str| {
        plane
            .design
            .states
            .iter()
            .find(|s| role(s))
            .cloned()
            .ok_or_else(|| LtiError::Unsupported(format!("the design model has no {what}")))
    };
    let states =
        vec![held(|s| matches!(s, Signal::Attitude(_)), "attitude")?, held(|s| matches!(s, Signal::Rate(_)), "rate")?];
    Ok(PlaneController {
        a: DMatrix::identity(2, 2),
        b: DMatrix::zeros(2, 1),
        c: DMatrix::identity(2, 2),
        d: DMatrix::zeros(2, 1),
        k: DMatrix::from_row_slice(1, 2, &[pd.kp, pd.kd]),
        l: DMatrix::identity(2, 2),
        filters,
        y_ref: [0.0; 2],
        u_ref: 0.0,
        states,
    })
}

/// The loops a classical point is judged on: the nominal one against `targets`, and each
/// dispersed one (the linear-model extremes) against `dispersed_targets`.
pub struct Cases<'a> {
    pub nominal: &'a PlaneLoop,
    /// The point's notched bending frequencies and their dispersion.
    pub point: &'a PointSpec,
    pub targets: &'a Targets,
    pub dispersed: Vec<PlaneLoop>,
    pub dispersed_targets: &'a Targets,
}

/// The weight of a nominal shortfall over a dispersed one: the search meets the nominal targets
/// first (they gate the design), then gains what it can on the dispersed ones.
pub const NOMINAL_FIRST: f64 = 10.0;

/// How far below `UNSTABLE_SLACK` an unstable loop scores per unit of its worst pole's distance
/// outside the unit circle.
pub const INSTABILITY_WEIGHT: f64 = 100.0;

/// The search's score of a verification on `plane`: its worst slack; for a bending mode above
/// the first that is phase-stabilized, no more than its shortfall from gain stabilization (the
/// practice of the Ares I filters: phase-stabilize the first mode, gain-stabilize the rest; a
/// higher mode held by its phase at high gain rings through the actuators' free play); and for an
/// unstable loop below `UNSTABLE_SLACK` by how far its worst pole lies outside the unit circle,
/// so that the search finds its way toward stability where every neighbour is unstable too.
fn score(m: &LoopMargins, plane: &PlaneLoop, t: &Targets) -> f64 {
    let mut worst = m.worst_slack(t);
    if m.closed_loop_stable {
        let first_bending = plane
            .modes
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == ModeKind::Bending)
            .min_by(|a, b| a.1.omega_rad_s.total_cmp(&b.1.omega_rad_s))
            .map(|(k, _)| k);
        for (k, (mode, margin)) in plane.modes.iter().zip(&m.modes).enumerate() {
            if mode.kind == ModeKind::Bending
                && Some(k) != first_bending
                && margin.stabilization == Stabilization::Phase
            {
                worst = worst.min((-margin.peak_gain_db - t.flex_attenuation_db) / t.flex_attenuation_db);
            }
        }
        return worst;
    }
    let radius = m.crossings.closed_loop_poles.iter().map(|p| p[0].hypot(p[1])).fold(1.0, f64::max);
    worst - INSTABILITY_WEIGHT * (radius - 1.0)
}

/// One evaluation of the search: the controller, its nominal verification and the worst slack
/// over every case.
type Trial = (Classical, PlaneController, LoopMargins, f64);

impl Cases<'_> {
    /// The knobs' controller verified on every case. A trial whose nominal slack already lies
    /// below `floor` is not verified on the dispersed cases (its worst slack can only be lower).
    fn trial(&self, knobs: Knobs, dt: f64, floor: f64) -> Result<Trial, LtiError> {
        let pd = Pd::place(&self.nominal.design, knobs.wn_rad_s, knobs.zeta)?;
        let c = controller(self.nominal, &pd, knobs.filters(self.point, dt))?;
        let k = c.lti(dt)?;
        let m = verify(self.nominal, &k, dt, self.targets)?;
        let nominal = score(&m, self.nominal, self.targets);
        let mut worst = nominal + NOMINAL_FIRST * nominal.min(0.0);
        if worst > floor {
            let dispersed = self
                .dispersed
                .par_iter()
                .map(|l| verify(l, &k, dt, self.dispersed_targets).map(|d| score(&d, l, self.dispersed_targets)))
                .collect::<Result<Vec<f64>, LtiError>>()?;
            worst = dispersed.into_iter().fold(nominal, f64::min) + NOMINAL_FIRST * nominal.min(0.0);
        }
        Ok((Classical { knobs, kp: pd.kp, kd: pd.kd }, c, m, worst))
    }
}

/// The classical design of one point: a compass search from each of the `SEARCHES` best of
/// `starts` (see the module doc), the best result kept; a trial that cannot be made (no control
/// moment, a singular discretization) is not taken.
pub fn optimize(cases: &Cases, dt: f64, starts: &[Knobs]) -> Result<Trial, LtiError> {
    let run = |k: Knobs, floor: f64| cases.trial(k, dt, floor);
    let results: Vec<Result<Trial, LtiError>> = starts.par_iter().map(|&k| run(k, f64::NEG_INFINITY)).collect();
    let first_error = results.iter().find_map(|r| r.as_ref().err().cloned());
    let mut tried: Vec<Trial> = results.into_iter().filter_map(Result::ok).collect();
    if tried.is_empty() {
        return Err(first_error.unwrap_or_else(|| LtiError::Unsupported("no start for the search".into())));
    }
    // Best first; the sort is stable, so equals keep the starts' order whatever the threads' order.
    tried.sort_by(|a, b| b.3.total_cmp(&a.3));
    tried.truncate(SEARCHES);
    let found: Vec<Trial> = tried.into_par_iter().map(|t| compass(t, &run, dt)).collect();
    found
        .into_iter()
        .reduce(|a, b| if b.3 > a.3 { b } else { a })
        .ok_or_else(|| LtiError::Unsupported("no start for the search".into()))
}

/// The compass search from `best`: each knob's logarithm stepped either way, a step taken where
/// the worst slack improves, the step halved where none does, until `LAST_STEP`, `SLACK_GOAL` or
/// `MAX_EVALUATIONS`.
fn compass(mut best: Trial, run: &(impl Fn(Knobs, f64) -> Result<Trial, LtiError> + Sync), dt: f64) -> Trial {
    let mut x = best.0.knobs.logs();
    let mut step = FIRST_STEP;
    let mut evaluations = 0;
    'search: while step >= LAST_STEP && best.3 < SLACK_GOAL {
        let mut moved = false;
        for i in 0..KNOBS {
            for sign in [1.0, -1.0] {
                if evaluations >= MAX_EVALUATIONS {
                    break 'search;
                }
                let mut y = x;
                y[i] += sign * step;
                let knobs = Knobs::at(y, dt);
                if knobs == best.0.knobs {
                    continue;
                }
                evaluations += 1;
                if let Ok(t) = run(knobs, best.3)
                    && t.3 > best.3 + 1e-9
                {
                    x = knobs.logs();
                    best = t;
                    moved = true;
                }
            }
        }
        if !moved {
            step /= 2.0;
        }
    }
    best
}
