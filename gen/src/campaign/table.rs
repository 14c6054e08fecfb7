//! The results table of a campaign: one CSV row per run (its draw, its peaks, its verdict), and
//! the identity of the campaign it belongs to (`campaign.json`), so that shards flown anywhere
//! merge into exactly the table one machine writes.
//!
//! Numbers are written in Rust's shortest round-trip form: reading a row back gives the very
//! values flown, so the summary of a merged table is the summary of the single run, byte for byte.

use super::summary::Limits;
use super::{Campaign, Run, SCALAR_FLIGHT_PARAMETERS};
use plant_sim::dispersion::{FlightParameter, Parameter};
use plant_sim::vehicle::spec::VehicleSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What makes two tables parts of one campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// The vehicle file's name.
    pub vehicle: String,
    /// CRC-32 of the tables flown (fc-core's frame CRC), hex.
    pub tables_crc: String,
    pub seed: u64,
    /// Runs of the whole campaign.
    pub runs: usize,
    /// The winds' names (empty: calm air).
    pub winds: Vec<String>,
    pub limits: Limits,
    /// `K/M` for a shard; absent for a whole campaign.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<String>,
}

/// A column's type in the Parquet file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Integer,
    Unsigned,
    Boolean,
    Text,
    Double,
    /// A double or nothing (an empty CSV field, a null in Parquet).
    OptionalDouble,
}

impl Kind {
    fn of(column: &str) -> Self {
        match column {
            "run" | "fault_ticks" => Self::Integer,
            "seed" => Self::Unsigned,
            "pass" => Self::Boolean,
            "wind" | "command_digest" | "exceeded" | RINGING_WITHOUT_FREE_PLAY => Self::Text,
            RINGING_LINEAR_DAMPING_FRACTION => Self::OptionalDouble,
            _ => Self::Double,
        }
    }
}

/// A results table: its columns and, per run, the run index and the row's fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<(usize, Vec<String>)>,
}

/// The column of a ringing run's second flight without the actuators' free play and friction
/// (`Run::ringing_without_free_play`): empty when the run failed on no ringing mode,
/// [`NO_RINGING`] when the second flight rings nowhere, else its ringing modes.
pub const RINGING_WITHOUT_FREE_PLAY: &str = "ringing_without_free_play";

/// `ringing_without_free_play` of a second flight that rings nowhere.
pub const NO_RINGING: &str = "none";

/// The column of `Run::ringing_linear_damping_fraction`: empty unless the run's modes still ring
/// without the free play.
pub const RINGING_LINEAR_DAMPING_FRACTION: &str = "ringing_linear_damping_fraction";

/// The peaks of a run, as named in the table, with their values.
pub const METRICS: [&str; 10] = [
    "max_attitude_error_deg",
    "max_alpha_deg",
    "max_q_alpha_pa_rad",
    "max_gimbal_deg",
    "max_gimbal_rate_deg_s",
    "max_rate_deg_s",
    "max_bending_eta",
    "max_ringing_moment_fraction",
    "max_slosh_m",
    "max_dynamic_pressure_pa",
];

/// A station's bending-moment peak column and the column of its time.
pub fn bending_moment_columns(station_m: f64) -> [String; 2] {
    [format!("max_bending_moment_n_m_at_{station_m}m"), format!("bending_moment_time_s_at_{station_m}m")]
}

fn metric_values(r: &Run) -> [f64; 10] {
    let s = &r.summary;
    [
        s.max_attitude_error_deg,
        s.max_alpha_deg,
        s.max_q_alpha_pa_rad,
        s.max_gimbal_deg,
        s.max_gimbal_rate_deg_s,
        s.max_rate_deg_s,
        s.max_bending_eta,
        s.max_ringing_moment_fraction(),
        s.max_slosh_m,
        s.max_dynamic_pressure_pa,
    ]
}

/// The parameter columns of a vehicle: the design's and the scalar flight parameters, each
/// engine's misalignment and each sensor's bias (`<sensor>_bias_<unit>`, spaces as `_`).
pub fn parameter_columns(spec: &VehicleSpec) -> Vec<String> {
    let mut c: Vec<String> = Parameter::ALL.iter().map(|p| p.field().to_string()).collect();
    c.extend(SCALAR_FLIGHT_PARAMETERS.iter().map(|p| p.field().to_string()));
    for e in 1..=spec.engines.len() {
        c.push(format!("misalignment_pitch_deg_{e}"));
        c.push(format!("misalignment_yaw_deg_{e}"));
    }
    c.extend(spec.sensors.iter().map(|s| {
        let field = FlightParameter::bias_of(s.kind).0.field();
        let unit = field.split_once("_bias").map_or("", |(_, unit)| unit);
        format!("{}_bias{unit}", s.name.replace(' ', "_"))
    }));
    c
}

impl Table {
    /// The table of flown runs (in the order given).
    pub fn from_runs(campaign: &Campaign, runs: &[Run]) -> Self {
        let mut header = vec!["run".to_string(), "pass".to_string()];
        header.extend(parameter_columns(&campaign.model.vehicle.spec));
        header.extend(["wind", "seed"].map(String::from));
        header.extend(METRICS.map(String::from));
        for b in &campaign.model.vehicle.spec.limits.bending_moment {
            header.extend(bending_moment_columns(b.station_m));
        }
        header.extend(
            ["fault_ticks", "command_digest", "exceeded", RINGING_WITHOUT_FREE_PLAY, RINGING_LINEAR_DAMPING_FRACTION]
                .map(String::from),
        );
        let rows = runs
            .iter()
            .map(|r| {
                let d = &r.draw;
                let mut f = vec![r.index.to_string(), r.exceeded.is_empty().to_string()];
                f.extend(d.design.iter().chain(&d.flight).map(f64::to_string));
                f.extend(d.misalignment_deg.iter().flatten().chain(&d.sensor_bias).map(f64::to_string));
                f.push(campaign.winds.get(d.wind).map_or_else(|| "calm".to_string(), |(n, _)| n.clone()));
                f.push(d.seed.to_string());
                f.extend(metric_values(r).iter().map(f64::to_string));
                f.extend(r.summary.bending_moments.iter().flat_map(|p| [p.max_n_m.to_string(), p.time_s.to_string()]));
                f.push(r.summary.fault_ticks.to_string());
                f.push(format!("{:016x}", r.command_digest));
                f.push(r.exceeded.join("; "));
                f.push(match &r.ringing_without_free_play {
                    None => String::new(),
                    Some(calls) if calls.is_empty() => NO_RINGING.to_string(),
                    Some(calls) => calls.join("; "),
                });
                f.push(r.ringing_linear_damping_fraction.map_or_else(String::new, |x| x.to_string()));
                (r.index, f)
            })
            .collect();
        Self { header, rows }
    }

    /// The CSV text.
    pub fn to_csv(&self) -> Result<String, String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header).map_err(|e| e.to_string())?;
        for (_, row) in &self.rows {
            w.write_record(row).map_err(|e| e.to_string())?;
        }
        String::from_utf8(w.into_inner().map_err(|e| e.to_string())?).map_err(|e| e.to_string())
    }

    /// The Parquet file of the table (one row group, uncompressed, the columns typed: `run`,
    /// `seed` and `fault_ticks` integers, `pass` a boolean, `wind`, `command_digest`,
    /// `exceeded` and `ringing_without_free_play` text, `ringing_linear_damping_fraction` an
    /// optional double (null where the CSV field is empty), every other column a double with the
    /// CSV's exact value). The bytes
    /// depend on the rows only, so a merged campaign's file is the single run's.
    pub fn to_parquet(&self) -> Result<Vec<u8>, String> {
        use parquet::basic::{ConvertedType, Repetition, Type as Physical};
        use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
        use parquet::file::properties::WriterProperties;
        use parquet::file::writer::SerializedFileWriter;
        use parquet::schema::types::Type;
        use std::sync::Arc;
        let kinds: Vec<Kind> = self.header.iter().map(|h| Kind::of(h)).collect();
        let fields = self
            .header
            .iter()
            .zip(&kinds)
            .map(|(name, kind)| {
                let repetition =
                    if *kind == Kind::OptionalDouble { Repetition::OPTIONAL } else { Repetition::REQUIRED };
                let (physical, converted) = match kind {
                    Kind::Integer => (Physical::INT64, ConvertedType::NONE),
                    Kind::Unsigned => (Physical::INT64, ConvertedType::UINT_64),
                    Kind::Boolean => (Physical::BOOLEAN, ConvertedType::NONE),
                    Kind::Text => (Physical::BYTE_ARRAY, ConvertedType::UTF8),
                    Kind::Double | Kind::OptionalDouble => (Physical::DOUBLE, ConvertedType::NONE),
                };
                Type::primitive_type_builder(name, physical)
                    .with_repetition(repetition)
                    .with_converted_type(converted)
                    .build()
                    .map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let schema = Type::group_type_builder("results").with_fields(fields).build().map_err(|e| e.to_string())?;
        let properties = WriterProperties::builder().set_created_by("gen montecarlo".into()).build();
        let mut writer =
            SerializedFileWriter::new(Vec::new(), Arc::new(schema), Arc::new(properties)).map_err(|e| e.to_string())?;
        let mut group = writer.next_row_group().map_err(|e| e.to_string())?;
        let mut k = 0;
        while let Some(mut column) = group.next_column().map_err(|e| e.to_string())? {
            let (name, fields) = (&self.header[k], self.rows.iter().map(|(_, f)| f[k].as_str()));
            let bad = |v: &str| format!("column `{name}`: `{v}` is not a {:?} value", kinds[k]);
            let written = match kinds[k] {
                Kind::Integer => {
                    let v = fields.map(|f| f.parse::<i64>().map_err(|_| bad(f))).collect::<Result<Vec<_>, _>>()?;
                    column.typed::<Int64Type>().write_batch(&v, None, None)
                }
                Kind::Unsigned => {
                    // UINT_64 is stored in the INT64 bits.
                    let v = fields
                        .map(|f| f.parse::<u64>().map(|u| u as i64).map_err(|_| bad(f)))
                        .collect::<Result<Vec<_>, _>>()?;
                    column.typed::<Int64Type>().write_batch(&v, None, None)
                }
                Kind::Boolean => {
                    let v = fields.map(|f| f.parse::<bool>().map_err(|_| bad(f))).collect::<Result<Vec<_>, _>>()?;
                    column.typed::<BoolType>().write_batch(&v, None, None)
                }
                Kind::Text => {
                    let v: Vec<ByteArray> = fields.map(ByteArray::from).collect();
                    column.typed::<ByteArrayType>().write_batch(&v, None, None)
                }
                Kind::Double => {
                    let v = fields.map(|f| f.parse::<f64>().map_err(|_| bad(f))).collect::<Result<Vec<_>, _>>()?;
                    column.typed::<DoubleType>().write_batch(&v, None, None)
                }
                Kind::OptionalDouble => {
                    let present: Vec<&str> = fields.clone().filter(|f| !f.is_empty()).collect();
                    let levels: Vec<i16> = fields.map(|f| i16::from(!f.is_empty())).collect();
                    let v =
                        present.iter().map(|f| f.parse::<f64>().map_err(|_| bad(f))).collect::<Result<Vec<_>, _>>()?;
                    column.typed::<DoubleType>().write_batch(&v, Some(&levels), None)
                }
            };
            written.map_err(|e| e.to_string())?;
            column.close().map_err(|e| e.to_string())?;
            k += 1;
        }
        group.close().map_err(|e| e.to_string())?;
        writer.into_inner().map_err(|e| e.to_string())
    }

    /// Reads a table written by `to_csv`; errors name the file and line.
    pub fn read(path: &Path) -> Result<Self, String> {
        let file = path.display();
        let mut r = csv::Reader::from_path(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
        let header: Vec<String> = r.headers().map_err(|e| format!("{file}: {e}"))?.iter().map(String::from).collect();
        if header.first().map(String::as_str) != Some("run") {
            return Err(format!("{file}: line 1: the first column must be `run`"));
        }
        let mut rows = Vec::new();
        for (i, record) in r.records().enumerate() {
            let record = record.map_err(|e| format!("{file}: line {}: {e}", i + 2))?;
            let index = record[0]
                .parse()
                .map_err(|_| format!("{file}: line {}: run `{}` is not an index", i + 2, &record[0]))?;
            rows.push((index, record.iter().map(String::from).collect()));
        }
        Ok(Self { header, rows })
    }

    /// The dispersed parameters' columns: those between `pass` and `wind`.
    pub fn parameter_names(&self) -> &[String] {
        let end = self.header.iter().position(|h| h == "wind").unwrap_or(2);
        self.header.get(2..end).unwrap_or_default()
    }

    /// A column's values as numbers (NaN where a field does not parse).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|(_, f)| f[k].parse().unwrap_or(f64::NAN)).collect())
    }

    /// A column's fields.
    pub fn text_column(&self, name: &str) -> Option<Vec<&str>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|(_, f)| f[k].as_str()).collect())
    }
}

/// The shards' tables merged into the whole campaign's: the same identity but the shard, every
/// run exactly once, in run order.
pub fn merge(parts: Vec<(Identity, Table)>) -> Result<(Identity, Table), String> {
    let Some((first, _)) = parts.first() else { return Err("nothing to merge".into()) };
    let identity = Identity { shard: None, ..first.clone() };
    let mut header = None;
    let mut rows = Vec::new();
    for (id, table) in parts {
        let shard = id.shard.clone().unwrap_or_else(|| "(whole)".into());
        if (Identity { shard: None, ..id }) != identity {
            return Err(format!("shard {shard} is of another campaign than the first (campaign.json differs)"));
        }
        if header.get_or_insert_with(|| table.header.clone()) != &table.header {
            return Err(format!("shard {shard} has other columns"));
        }
        rows.extend(table.rows);
    }
    rows.sort_by_key(|(i, _)| *i);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(format!("run {} is in more than one shard", w[0].0));
    }
    if rows.len() != identity.runs || rows.iter().enumerate().any(|(k, (i, _))| *i != k) {
        let missing = (0..identity.runs).find(|k| rows.get(*k).is_none_or(|(i, _)| i != k)).unwrap_or(0);
        return Err(format!("the shards hold {} of {} runs (run {missing} is missing)", rows.len(), identity.runs));
    }
    Ok((identity, Table { header: header.unwrap_or_default(), rows }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::SerializedFileReader;
    use parquet::record::Field;

    #[test]
    fn the_linear_loop_column_is_null_where_the_csv_is_empty_and_the_value_where_not() {
        // Three runs: one that did not ring (empty field), one whose linear loop is unstable, one
        // that damps the mode; the last two values take every bit of their doubles.
        let header = ["run", "pass", "max_alpha_deg", RINGING_LINEAR_DAMPING_FRACTION].map(String::from).to_vec();
        let fields =
            [["0", "true", "5.25", ""], ["1", "false", "10.5", "-0.4412345678901234"], ["2", "false", "7", "0.953"]];
        let rows = fields.iter().enumerate().map(|(i, f)| (i, f.map(String::from).to_vec())).collect();
        let file = tempfile::tempfile().unwrap();
        let mut writer = std::io::BufWriter::new(&file);
        std::io::Write::write_all(&mut writer, &Table { header, rows }.to_parquet().unwrap()).unwrap();
        drop(writer);
        let read: Vec<Field> = SerializedFileReader::new(file)
            .unwrap()
            .into_iter()
            .map(|row| row.unwrap().get_column_iter().nth(3).unwrap().1.clone())
            .collect();
        assert_eq!(read, [Field::Null, Field::Double(-0.4412345678901234), Field::Double(0.953)]);
    }
}
