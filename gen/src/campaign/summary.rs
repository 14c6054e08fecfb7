//! What a campaign says: percentiles (50 / 95 / 99.73, the 3-sigma level of launch-vehicle
//! practice) of every peak, the failing runs with their dispersed parameters, and the ranking of
//! the parameters by their rank correlation with each limit's peak and with failure (or, when
//! every run passes, with the run's severity: its worst peak as a fraction of its limit).
//! Computed from the results table alone, so a merged table summarizes exactly as one machine's.

use super::table::{
    METRICS, NO_RINGING, RINGING_LINEAR_DAMPING_FRACTION, RINGING_WITHOUT_FREE_PLAY, Table, bending_moment_columns,
};
use crate::stats::{percentile, rank_correlation};
use plant_sim::ringing::RINGING_FRACTION;
use plant_sim::vehicle::spec::BendingMomentLimit;
use serde::{Deserialize, Serialize};

/// The limits a campaign judges its runs against (the vehicle file's and the gimbal's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub attitude_error_deg: Option<f64>,
    pub alpha_deg: Option<f64>,
    pub q_alpha_pa_rad: Option<f64>,
    pub gimbal_deg: f64,
    pub modal_amplitude: Option<f64>,
    /// The share of an allowable bending moment from which a ringing mode fails a run.
    pub ringing_moment_fraction: f64,
    /// The stations whose bending moment the runs report, with their allowables.
    pub bending_moment: Vec<BendingMomentLimit>,
}

impl Limits {
    /// The limit of a metric column, if it has one.
    pub fn of(&self, metric: &str) -> Option<f64> {
        match metric {
            "max_attitude_error_deg" => self.attitude_error_deg,
            "max_alpha_deg" => self.alpha_deg,
            "max_q_alpha_pa_rad" => self.q_alpha_pa_rad,
            "max_gimbal_deg" => Some(self.gimbal_deg),
            "max_bending_eta" => self.modal_amplitude,
            "max_ringing_moment_fraction" => Some(self.ringing_moment_fraction),
            _ => self.bending_moment.iter().find(|b| bending_moment_columns(b.station_m)[0] == metric)?.limit_n_m,
        }
    }

    /// Every peak column of the table: the fixed ones, then each station's bending moment.
    pub fn peaks(&self) -> Vec<String> {
        let mut out: Vec<String> = METRICS.map(String::from).to_vec();
        out.extend(self.bending_moment.iter().map(|b| bending_moment_columns(b.station_m)[0].clone()));
        out
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Percentiles {
    pub metric: String,
    pub limit: Option<f64>,
    pub p50: f64,
    pub p95: f64,
    pub p99_73: f64,
    pub max: f64,
}

/// A parameter's rank correlation with a quantity over every run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Driver {
    pub parameter: String,
    pub correlation: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailingRun {
    pub run: usize,
    pub exceeded: String,
    /// The table's `ringing_without_free_play`: empty, `none` or the modes that still ring.
    pub ringing_without_free_play: String,
    /// The table's `ringing_linear_damping_fraction` (for a run that still rings without the
    /// free play).
    pub ringing_linear_damping_fraction: Option<f64>,
    /// Every dispersed parameter's value, in the order of the ranking.
    pub parameters: Vec<(String, f64)>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub runs: usize,
    pub failed: usize,
    pub percentiles: Vec<Percentiles>,
    /// `failure` (the ranking separates the failed runs from the others) when runs failed, else
    /// `severity`.
    pub ranked_against: &'static str,
    /// Parameters by |rank correlation| with failure, or with the runs' severity.
    pub ranking: Vec<Driver>,
    /// Per limited metric, its parameters by |correlation|.
    pub ranking_per_limit: Vec<(String, Vec<Driver>)>,
    pub failing: Vec<FailingRun>,
    /// Runs that failed on a ringing mode and were flown again without the actuators' free play
    /// and friction, and how many of them still ring there: not the free play's, so the linear
    /// loop's (which the frequency-domain verification models) or the monitor's scatter on the
    /// same noise and turbulence; the others are the free play's.
    pub ringing_reflown: usize,
    pub ringing_without_free_play: usize,
    /// Of those that still ring, how many the draw's linear loop also leaves below the
    /// monitor's floor (`RINGING_FRACTION` of the structural damping: the frequency domain
    /// agrees) and how many it damps above it (the flight and the linear loop differ: the
    /// monitor's call on that run's forcing, or a nonlinearity besides the free play).
    pub ringing_in_linear_loop: usize,
    pub ringing_damped_in_linear_loop: usize,
    /// What the ringing runs were found to be, in one sentence (`None` without ringing runs): the
    /// text summary's line and the report's paragraph.
    pub ringing_finding: Option<String>,
    /// Each envelope quantity's percentiles across the runs, second by second (`envelopes`).
    pub envelopes: super::envelopes::Bands,
}

/// Parameters ordered by |rank correlation| with `y` (the larger first; ties in column order).
fn drivers(table: &Table, columns: &[String], y: &[f64]) -> Vec<Driver> {
    let mut out: Vec<Driver> = columns
        .iter()
        .filter_map(|c| {
            let x = table.column(c)?;
            Some(Driver { parameter: c.clone(), correlation: rank_correlation(&x, y) })
        })
        .collect();
    out.sort_by(|a, b| b.correlation.abs().total_cmp(&a.correlation.abs()));
    out
}

/// NaN (a diverged run's peak) as the worst value.
fn worst_if_nan(v: f64) -> f64 {
    if v.is_nan() { f64::INFINITY } else { v }
}

/// The campaign's summary from its table.
pub fn summarize(table: &Table, limits: &Limits) -> Summary {
    let runs = table.rows.len();
    let passed: Vec<bool> = table.text_column("pass").unwrap_or_default().iter().map(|p| *p == "true").collect();
    let columns = table.parameter_names().to_vec();
    let mut severity = vec![0.0_f64; runs];
    let mut percentiles = Vec::new();
    let mut ranking_per_limit = Vec::new();
    for metric in limits.peaks() {
        let metric = metric.as_str();
        let values: Vec<f64> = table.column(metric).unwrap_or_default().into_iter().map(worst_if_nan).collect();
        let limit = limits.of(metric);
        if let Some(l) = limit {
            for (s, v) in severity.iter_mut().zip(&values) {
                *s = s.max(v / l);
            }
            ranking_per_limit.push((metric.to_string(), drivers(table, &columns, &values)));
        }
        let at = |p| percentile(&values, p).unwrap_or(f64::NAN);
        percentiles.push(Percentiles {
            metric: metric.to_string(),
            limit,
            p50: at(50.0),
            p95: at(95.0),
            p99_73: at(99.73),
            max: at(100.0),
        });
    }
    // With failures, what separates the failed runs from the others; else what drives the peaks.
    let any_failed = passed.iter().any(|p| !p);
    let ranked_against = if any_failed { "failure" } else { "severity" };
    let failed: Vec<f64> = passed.iter().map(|&p| if p { 0.0 } else { 1.0 }).collect();
    let ranking = drivers(table, &columns, if any_failed { &failed } else { &severity });
    let exceeded = table.text_column("exceeded").unwrap_or_default();
    let smooth = table.text_column(RINGING_WITHOUT_FREE_PLAY).unwrap_or_default();
    let linear: Vec<Option<f64>> = (table.text_column(RINGING_LINEAR_DAMPING_FRACTION).unwrap_or_default().iter())
        .map(|f| f.parse().ok())
        .collect();
    let linear_count = |holds: fn(f64) -> bool| linear.iter().flatten().filter(|&&f| holds(f)).count();
    // The ranked parameters' columns, read once.
    let ranked: Vec<(&str, Vec<f64>)> =
        ranking.iter().filter_map(|d| Some((d.parameter.as_str(), table.column(&d.parameter)?))).collect();
    let failing = (0..runs)
        .filter(|&k| !passed[k])
        .map(|k| FailingRun {
            run: table.rows[k].0,
            exceeded: exceeded.get(k).copied().unwrap_or_default().to_string(),
            ringing_without_free_play: smooth.get(k).copied().unwrap_or_default().to_string(),
            ringing_linear_damping_fraction: linear.get(k).copied().flatten(),
            parameters: ranked.iter().map(|(name, values)| (name.to_string(), values[k])).collect(),
        })
        .collect::<Vec<_>>();
    let reflown = smooth.iter().filter(|s| !s.is_empty()).count();
    let still = smooth.iter().filter(|s| !s.is_empty() && **s != NO_RINGING).count();
    let (in_linear_loop, damped) = (linear_count(|f| f < RINGING_FRACTION), linear_count(|f| f >= RINGING_FRACTION));
    Summary {
        runs,
        failed: failing.len(),
        percentiles,
        ranked_against,
        ranking,
        ranking_per_limit,
        failing,
        ringing_reflown: reflown,
        ringing_without_free_play: still,
        ringing_in_linear_loop: in_linear_loop,
        ringing_damped_in_linear_loop: damped,
        ringing_finding: (reflown > 0).then(|| {
            format!(
                "ringing runs flown again without the actuators' free play and friction: {reflown}; {} no longer ring (the free play's cycle, or the monitor's scatter), {still} still ring: {in_linear_loop} in the draw's linear loop too (closed-loop damping of the mode under {RINGING_FRACTION} of the structural), {damped} damped there (the monitor's call on that run's forcing, or another nonlinearity)",
                reflown - still
            )
        }),
        envelopes: super::envelopes::Bands::default(),
    }
}

/// Failing runs the text lists (the JSON has all).
const LISTED_FAILURES: usize = 10;

impl Summary {
    pub fn render(&self) -> String {
        let mut out = format!("{} runs, {} passed, {} failed\n", self.runs, self.runs - self.failed, self.failed);
        let w = self.percentiles.iter().map(|p| p.metric.len()).max().unwrap_or(0).max(24);
        out +=
            &format!("  {:<w$} {:>12} {:>12} {:>12} {:>12} {:>12}\n", "peak", "p50", "p95", "p99.73", "max", "limit");
        // Moments in N m need no decimals; angles and amplitudes four.
        let number = |v: f64| if v.abs() >= 1e5 { format!("{v:.4e}") } else { format!("{v:.4}") };
        for p in &self.percentiles {
            let limit = p.limit.map_or("-".to_string(), number);
            out += &format!(
                "  {:<w$} {:>12} {:>12} {:>12} {:>12} {:>12}\n",
                p.metric,
                number(p.p50),
                number(p.p95),
                number(p.p99_73),
                number(p.max),
                limit
            );
        }
        out += if self.ranked_against == "failure" {
            "parameters by rank correlation with failure:\n"
        } else {
            "parameters by rank correlation with the runs' severity (worst peak / limit):\n"
        };
        for d in self.ranking.iter().take(5) {
            out += &format!("  {:<28} {:+.2}\n", d.parameter, d.correlation);
        }
        if let Some(finding) = &self.ringing_finding {
            out += &format!("{finding}\n");
        }
        for f in self.failing.iter().take(LISTED_FAILURES) {
            let top: Vec<String> = f.parameters.iter().take(3).map(|(p, v)| format!("{p} {v:.3}")).collect();
            let smooth = match (f.ringing_without_free_play.as_str(), f.ringing_linear_damping_fraction) {
                ("", _) => String::new(),
                (NO_RINGING, _) => " [without free play: no ringing]".into(),
                (_, Some(x)) => format!(" [without free play: rings; linear loop {x:.2} of the structural damping]"),
                (_, None) => " [without free play: rings]".into(),
            };
            out += &format!("  FAIL run {}: {}{smooth} ({})\n", f.run, f.exceeded, top.join(", "));
        }
        if self.failing.len() > LISTED_FAILURES {
            out += &format!("  ... {} more failing runs in summary.json\n", self.failing.len() - LISTED_FAILURES);
        }
        out
    }
}
