//! The vehicle description: reading the TOML file and its CSV tables, applying the table
//! corrections, and checking every value before any model is built from it.
//!
//! `Vehicle::load` is the only way in: it returns either a vehicle whose every number has been
//! checked (finite, positive where it must be, stations increasing, parts inside the body, tanks
//! not overfilled, references between parts resolved) or one error that names the file, the
//! field or CSV line and the reason. Implausible but legal values (an EI far off for the body
//! diameter) become warnings.

pub mod locate;
pub mod spec;
mod validate;

use crate::aero_supersonic;
use crate::engine::ThrustCurve;
use crate::error::InputError;
use crate::geometry::Body;
use crate::table::Table;
use spec::{NormalForce, Propellant, Tank, VehicleSpec};
use std::path::{Path, PathBuf};

/// A checked vehicle: the file's content plus its tables, with corrections applied.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// The vehicle file as the user named it.
    pub file: String,
    pub spec: VehicleSpec,
    /// Outer mould line; `None` for a bare structure.
    pub body: Option<Body>,
    /// `x_m, mass_per_length_kg_m, ei_n_m2 [, ga_n]`.
    pub structure: Table,
    /// Thrust curve of each engine, in the order of `spec.engines`.
    pub thrust: Vec<ThrustCurve>,
    pub cn_table: Option<Table>,
    pub cd_table: Option<Table>,
    pub pitch_table: Option<Table>,
    /// Plausibility warnings (the vehicle is still usable).
    pub warnings: Vec<String>,
}

/// Columns of the structure table.
pub const STRUCTURE_COLUMNS: [&str; 3] = ["x_m", "mass_per_length_kg_m", "ei_n_m2"];

impl Vehicle {
    /// Reads and checks a vehicle file and the tables it names (paths relative to the file).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| InputError::new(&file, "", format!("cannot read: {e}")))?;
        let dir = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        Self::from_text(&text, &file, &dir)
    }

    /// Parses vehicle TOML text; tables are looked up in `dir`.
    pub fn from_text(text: &str, file: &str, dir: &Path) -> Result<Self, InputError> {
        let spec = parse_spec(text, file)?;
        let loader = TableLoader { dir };
        let mut structure = loader.read(&spec.structure.table, &STRUCTURE_COLUMNS, &["ga_n"])?;
        let mut thrust_tables = Vec::new();
        for engine in &spec.engines {
            let table = match &engine.thrust_table {
                Some(name) => Some(loader.read(name, &["time_s", "thrust_vac_n", "mass_flow_kg_s"], &[])?),
                None => None,
            };
            thrust_tables.push(table);
        }
        let mut cn_table = match &spec.aero.cn_table {
            Some(name) => Some(loader.read_cn(name)?),
            None => None,
        };
        let mut cd_table = match &spec.aero.cd_table {
            Some(name) => Some(loader.read(name, &["mach", "cd"], &[])?),
            None => None,
        };
        let mut pitch_table = match spec.flight_program.as_ref().and_then(|p| p.pitch_table.as_ref()) {
            Some(name) => Some(loader.read(name, &["time_s", "pitch_deg"], &[])?),
            None => None,
        };
        // Corrections edit the tables before anything is checked or derived from them.
        for (k, c) in spec.corrections.table.iter().enumerate() {
            let at = || field_at(text, &format!("corrections.table[{k}]"));
            let mut matched = false;
            let tables = std::iter::once(&mut structure)
                .chain(thrust_tables.iter_mut().flatten())
                .chain(cn_table.iter_mut())
                .chain(cd_table.iter_mut())
                .chain(pitch_table.iter_mut());
            // A file shared by several engines is corrected in every copy.
            for table in tables.filter(|t| t.file == c.file) {
                table
                    .set(c.line, &c.column, c.value)
                    .map_err(|reason| InputError::new(file, at(), format!("`{}`: {reason}", c.file)))?;
                matched = true;
            }
            if !matched {
                return Err(InputError::new(file, at(), format!("`{}` is not a table of this vehicle", c.file)));
            }
        }
        let thrust = spec
            .engines
            .iter()
            .zip(&thrust_tables)
            .map(|(e, t)| match t {
                Some(t) => ThrustCurve {
                    time_s: t.column("time_s").to_vec(),
                    thrust_vac_n: t.column("thrust_vac_n").to_vec(),
                    mass_flow_kg_s: t.column("mass_flow_kg_s").to_vec(),
                },
                None => ThrustCurve::constant(
                    e.thrust_vac_n.unwrap_or(0.0),
                    e.mass_flow_kg_s.unwrap_or(0.0),
                    e.burn_time_s.unwrap_or(0.0),
                ),
            })
            .collect();
        let body = (!spec.sections.is_empty()).then(|| Body::from_sections(&spec.sections));
        let mut vehicle = Self {
            file: file.to_owned(),
            spec,
            body,
            structure,
            thrust,
            cn_table,
            cd_table,
            pitch_table,
            warnings: Vec::new(),
        };
        if vehicle.spec.aero.normal_force == NormalForce::LinearTheory {
            let at = || field_at(text, "aero.normal_force");
            if vehicle.cn_table.is_some() {
                return Err(InputError::new(file, at(), "`linear_theory` and a `cn_table` both give c_n(x): keep one"));
            }
            let Some(body) = &vehicle.body else {
                return Err(InputError::new(file, at(), "`linear_theory` needs the body's [[sections]]"));
            };
            let table = aero_supersonic::table(body, vehicle.reference_area_m2())
                .map_err(|e| InputError::new(file, at(), e.to_string()))?;
            vehicle.cn_table = Some(table);
        }
        vehicle.warnings = validate::check(&vehicle, &thrust_tables, text)?;
        Ok(vehicle)
    }

    /// Refuses a vehicle without engines for the commands that fly it.
    pub fn require_engines(&self) -> Result<(), InputError> {
        if self.spec.engines.is_empty() {
            return Err(InputError::new(
                &self.file,
                "field `engines`",
                "the vehicle has no engines: there is no flight to simulate",
            ));
        }
        Ok(())
    }

    /// Station of the nose end of the structure.
    pub fn fore_station_m(&self) -> f64 {
        self.structure.column("x_m")[0]
    }

    /// Station of the aft end of the vehicle at lift-off.
    pub fn aft_station_m(&self) -> f64 {
        *self.structure.column("x_m").last().unwrap_or(&0.0)
    }

    /// Station of the aft end of what is still attached at flight time `t_s` (stages drop off).
    pub fn aft_station_at_m(&self, t_s: f64) -> f64 {
        self.spec
            .stages
            .iter()
            .filter_map(|s| match (s.separation_station_m, s.separation_time_s) {
                (Some(x), Some(ts)) if t_s >= ts => Some(x),
                _ => None,
            })
            .fold(self.aft_station_m(), f64::min)
    }

    /// Whether a part at station x is still on the vehicle at time t.
    pub fn attached(&self, x_m: f64, t_s: f64) -> bool {
        x_m <= self.aft_station_at_m(t_s)
    }

    /// Time of the last event of the flight the file describes: the end of the last engine burn.
    pub fn end_time_s(&self) -> f64 {
        self.spec.engines.iter().zip(&self.thrust).map(|(e, c)| e.ignition_time_s + c.end_s()).fold(0.0, f64::max)
    }

    /// End of the first-stage burn (or of the whole flight for a single stage).
    pub fn first_stage_end_s(&self) -> f64 {
        self.spec.stages.first().and_then(|s| s.separation_time_s).unwrap_or_else(|| self.end_time_s())
    }

    /// Flight times of the gain schedule: the file's list, or 31 evenly spaced points over the
    /// first-stage burn from one second after lift-off to one second before its end. At lift-off
    /// the vehicle has no velocity and its attitude and lateral velocity are a bare chain of
    /// integrators that the design's controllability check rates as barely stabilizable; the
    /// last second is burnout and staging, when the thrust that steers is gone. The controller
    /// holds the first and the last point's gains outside the schedule.
    pub fn schedule_times_s(&self) -> Vec<f64> {
        self.spec.design.schedule_times_s.clone().unwrap_or_else(|| {
            let (start, end) = (1.0, (self.first_stage_end_s() - 1.0).max(2.0));
            (0..31).map(|i| start + (end - start) * f64::from(i) / 30.0).collect()
        })
    }

    /// Reference area for aerodynamic coefficients.
    pub fn reference_area_m2(&self) -> f64 {
        let d = self.reference_diameter_m();
        std::f64::consts::PI * d * d / 4.0
    }

    /// Reference length (diameter) for aerodynamic moment coefficients.
    pub fn reference_diameter_m(&self) -> f64 {
        self.spec.vehicle.reference_diameter_m.unwrap_or_else(|| self.body.as_ref().map_or(1.0, Body::max_diameter_m))
    }
}

/// Density of a tank's propellant (the field, or the propellant's nominal value).
pub fn density_kg_m3(tank: &Tank) -> f64 {
    tank.density_kg_m3.unwrap_or(match tank.propellant {
        Propellant::Lox => 1141.0,
        Propellant::Rp1 => 810.0,
        Propellant::Lh2 => 70.85,
        Propellant::Water | Propellant::Custom => 1000.0,
    })
}

/// Kinematic viscosity of a tank's propellant (the field, or the propellant's nominal value at
/// its storage temperature: LOX 90 K, RP-1 293 K, LH2 20 K, water 293 K).
pub fn kinematic_viscosity_m2_s(tank: &Tank) -> f64 {
    tank.kinematic_viscosity_m2_s.unwrap_or(match tank.propellant {
        Propellant::Lox => 1.66e-7,
        Propellant::Rp1 => 2.3e-6,
        Propellant::Lh2 => 1.9e-7,
        Propellant::Water | Propellant::Custom => 1.0e-6,
    })
}

/// Line and field of a path, as used in messages.
fn field_at(text: &str, path: &str) -> String {
    match locate::line_of(text, path) {
        Some(line) => format!("line {line}, field `{path}`"),
        None => format!("field `{path}`"),
    }
}

/// Parses the TOML into the spec, with errors that carry the field path and line.
fn parse_spec(text: &str, file: &str) -> Result<VehicleSpec, InputError> {
    let to_line =
        |span: Option<std::ops::Range<usize>>| span.map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    // Non-finite numbers are legal TOML (nan, inf) but never a legal vehicle value.
    let value: toml::Table = toml::from_str(text).map_err(|e: toml::de::Error| {
        let at = to_line(e.span()).map_or(String::new(), |l| format!("line {l}"));
        InputError::new(file, at, e.message())
    })?;
    if let Some(path) = first_non_finite(&toml::Value::Table(value), String::new()) {
        return Err(InputError::new(file, field_at(text, &path), "value is not finite (nan or inf)"));
    }
    let de = toml::Deserializer::parse(text).map_err(|e| InputError::new(file, "", e.message()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let line = to_line(inner.span());
        let location = match (line, path.as_str()) {
            (Some(l), ".") => format!("line {l}"),
            (Some(l), p) => format!("line {l}, field `{p}`"),
            (None, p) => format!("field `{p}`"),
        };
        InputError::new(file, location, inner.message())
    })
}

/// Path of the first float that is NaN or infinite.
fn first_non_finite(value: &toml::Value, path: String) -> Option<String> {
    match value {
        toml::Value::Float(f) if !f.is_finite() => Some(path),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
            let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            first_non_finite(v, p)
        }),
        toml::Value::Array(a) => a.iter().enumerate().find_map(|(i, v)| first_non_finite(v, format!("{path}[{i}]"))),
        _ => None,
    }
}

/// Reads the CSV tables a vehicle file names, relative to the file's folder.
struct TableLoader<'a> {
    dir: &'a Path,
}

impl TableLoader<'_> {
    fn read(&self, name: &str, required: &[&str], optional: &[&str]) -> Result<Table, InputError> {
        Table::read(&self.dir.join(name), name, required, optional)
    }

    /// The c_n table has `x_m` and any number of `mach_<M>` columns.
    fn read_cn(&self, name: &str) -> Result<Table, InputError> {
        let path = self.dir.join(name);
        let text =
            std::fs::read_to_string(&path).map_err(|e| InputError::new(name, "", format!("cannot read table: {e}")))?;
        let header = text.lines().find(|l| !l.trim_start().starts_with('#')).unwrap_or("");
        let machs: Vec<&str> = header.split(',').map(str::trim).filter(|c| c.starts_with("mach_")).collect();
        for m in &machs {
            if m["mach_".len()..].parse::<f64>().map_or(true, |v| !v.is_finite() || v < 0.0) {
                return Err(InputError::new(name, "line 1 (header)", format!("column `{m}` must be mach_<number>")));
            }
        }
        if machs.is_empty() {
            return Err(InputError::new(name, "line 1 (header)", "needs at least one `mach_<M>` column"));
        }
        Table::parse(&text, name, &["x_m"], &machs)
    }
}
