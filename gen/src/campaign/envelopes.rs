//! The campaign's envelopes (`envelopes.csv`): every run's per-second peaks
//! (`plant_sim::envelope`), one row per run and quantity, a column per second of flight time; and
//! their percentiles across the runs at each second, which the summary carries and the report
//! draws against the limits.
//!
//! The peaks are kept to six significant digits (they are drawn, and a campaign of 1000 runs
//! writes 7000 rows of 151 of them). Shards write their runs' rows; merged, the rows in run order
//! are exactly one machine's file.

use super::Run;
use crate::report::six_digits;
use crate::stats::percentile;
use plant_sim::envelope::BIN_S;
use serde::Serialize;
use std::path::Path;

/// Every run's envelope: `rows[k] = (run, quantity, peaks per bin)`, in run then quantity order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Envelopes {
    pub rows: Vec<(usize, String, Vec<f64>)>,
}

/// One quantity's percentiles across the runs at each second.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Band {
    pub quantity: String,
    pub p50: Vec<f64>,
    pub p95: Vec<f64>,
    pub p99_73: Vec<f64>,
    pub max: Vec<f64>,
}

/// The percentiles of every quantity, bin by bin.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Bands {
    /// Start of each bin, s.
    pub time_s: Vec<f64>,
    pub bands: Vec<Band>,
}

impl Envelopes {
    pub fn from_runs(runs: &[Run]) -> Self {
        let rows = runs
            .iter()
            .flat_map(|r| {
                let e = &r.summary.envelope;
                e.names.iter().enumerate().map(move |(q, name)| {
                    (r.index, name.clone(), e.peaks.iter().map(|bin| six_digits(bin[q])).collect())
                })
            })
            .collect();
        Self { rows }
    }

    fn bins(&self) -> usize {
        self.rows.iter().map(|r| r.2.len()).max().unwrap_or(0)
    }

    /// The CSV text: `run,quantity,<bin start s>...`; a run that ended early leaves its later
    /// fields empty.
    pub fn to_csv(&self) -> Result<String, String> {
        let bins = self.bins();
        let mut w = csv::Writer::from_writer(Vec::new());
        let header = ["run".to_string(), "quantity".to_string()]
            .into_iter()
            .chain((0..bins).map(|b| (b as f64 * BIN_S).to_string()));
        w.write_record(header).map_err(|e| e.to_string())?;
        for (run, quantity, peaks) in &self.rows {
            let fields = [run.to_string(), quantity.clone()]
                .into_iter()
                .chain((0..bins).map(|b| peaks.get(b).map_or_else(String::new, f64::to_string)));
            w.write_record(fields).map_err(|e| e.to_string())?;
        }
        String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
    }

    /// Reads `to_csv`'s file; errors name the file and line.
    pub fn read(path: &Path) -> Result<Self, String> {
        let file = path.display();
        let mut r = csv::Reader::from_path(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
        let mut rows = Vec::new();
        for (i, record) in r.records().enumerate() {
            let line = i + 2;
            let record = record.map_err(|e| format!("{file}: line {line}: {e}"))?;
            let run =
                record[0].parse().map_err(|_| format!("{file}: line {line}: run `{}` is not an index", &record[0]))?;
            let peaks = record
                .iter()
                .skip(2)
                .take_while(|f| !f.is_empty())
                .map(|f| f.parse::<f64>().map_err(|_| format!("{file}: line {line}: `{f}` is not a number")))
                .collect::<Result<_, _>>()?;
            rows.push((run, record[1].to_string(), peaks));
        }
        Ok(Self { rows })
    }

    /// The shards' envelopes as one campaign's, in run order (each shard keeps its quantities'
    /// order).
    pub fn merge(parts: Vec<Self>) -> Self {
        let mut rows: Vec<_> = parts.into_iter().flat_map(|p| p.rows).collect();
        rows.sort_by_key(|r| r.0);
        Self { rows }
    }

    /// The percentiles across the runs at each bin, per quantity in the order of the first run.
    pub fn bands(&self) -> Bands {
        let bins = self.bins();
        let mut quantities: Vec<&str> = Vec::new();
        for (_, q, _) in &self.rows {
            if !quantities.contains(&q.as_str()) {
                quantities.push(q);
            }
        }
        let bands = quantities
            .into_iter()
            .map(|q| {
                let at_bin: Vec<Vec<f64>> = (0..bins)
                    .map(|b| self.rows.iter().filter(|r| r.1 == q).filter_map(|r| r.2.get(b).copied()).collect())
                    .collect();
                let level = |p: f64| at_bin.iter().map(|v| percentile(v, p).unwrap_or(f64::NAN)).collect();
                Band {
                    quantity: q.to_string(),
                    p50: level(50.0),
                    p95: level(95.0),
                    p99_73: level(99.73),
                    max: level(100.0),
                }
            })
            .collect();
        Bands { time_s: (0..bins).map(|b| b as f64 * BIN_S).collect(), bands }
    }
}
