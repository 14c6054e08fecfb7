//! The `gen` command line: argument parsing, output format and exit codes.
//!
//! Every command prints a human-readable report, or JSON with `--json`; a failure prints one
//! line `error: ...` on stderr and exits 1 (2 for bad arguments, from clap). Vehicle warnings
//! go to stderr as `warning: ...` lines and never change the exit code.

use crate::{inspect, plot, times};
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use plant_sim::log::write_atomically;
use plant_sim::{Model, Vehicle};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "gen",
    version,
    about = "Model, design and verify the stabilization system of a flexible launch vehicle"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, clap::Args)]
pub struct Common {
    /// Vehicle description (TOML; see docs/vehicle-format.md).
    pub vehicle: PathBuf,
    /// Machine-readable JSON on stdout instead of the report.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Mass properties, flight condition, aerodynamics, modes and slosh at one flight time.
    Model {
        #[command(flatten)]
        common: Common,
        /// Flight time in seconds.
        #[arg(long, default_value_t = 0.0)]
        time: f64,
        /// Flexible modes per plane (default: the vehicle's design.bending_modes).
        #[arg(long)]
        count: Option<usize>,
    },
    /// Free-free bending modes: shapes at one time, or the frequency table over times.
    Modes {
        #[command(flatten)]
        common: Common,
        /// Flight time in seconds.
        #[arg(long, conflicts_with = "times")]
        time: Option<f64>,
        /// Flight times `a:b:n` (n evenly spaced, ends included) for a frequency table.
        #[arg(long)]
        times: Option<String>,
        /// Flexible modes per plane (default: the vehicle's design.bending_modes).
        #[arg(long)]
        count: Option<usize>,
        /// Also draw the shapes (or, with --times, the frequencies) to this SVG file.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Fly the reference trajectory (baseline attitude loop, calm air) and save its history.
    Trajectory {
        #[command(flatten)]
        common: Common,
        /// CSV file of the state history; the binary log goes beside it with extension `.bin`.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Slosh pendulum analog of every tank at one flight time.
    Slosh {
        #[command(flatten)]
        common: Common,
        /// Flight time in seconds.
        #[arg(long, default_value_t = 0.0)]
        time: f64,
    },
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            let chain: Vec<String> = e.chain().map(ToString::to_string).collect();
            eprintln!("error: {}", chain.join(": ").replace('\n', " "));
            ExitCode::FAILURE
        }
    }
}

fn load(common: &Common) -> Result<Vehicle> {
    let vehicle = Vehicle::load(&common.vehicle)?;
    for w in &vehicle.warnings {
        eprintln!("warning: {w}");
    }
    Ok(vehicle)
}

/// The vehicle's name for figure titles (its file name when it has none).
fn title(vehicle: &Vehicle) -> String {
    if vehicle.spec.vehicle.name.is_empty() { vehicle.file.clone() } else { vehicle.spec.vehicle.name.clone() }
}

fn output_fmt<T: Serialize>(json: bool, value: &T, render: impl Fn(&T) -> String) -> Result<String> {
    if json { Ok(serde_json::to_string_pretty(value)? + "\n") } else { Ok(render(value)) }
}

/// Runs a parsed command and returns what it prints on stdout.
pub fn run(cli: &Cli) -> Result<String> {
    match &cli.command {
        Command::Model { common, time, count } => {
            let vehicle = load(common)?;
            let model = Model::new(&vehicle);
            let count = count.unwrap_or(vehicle.spec.design.bending_modes);
            let report =
                inspect::model_report(&model, *time, count).with_context(|| common.vehicle.display().to_string())?;
            output_fmt(common.json, &report, inspect::ModelReport::render)
        }
        Command::Modes { common, time, times: range, count, plot: figure } => {
            let vehicle = load(common)?;
            let model = Model::new(&vehicle);
            let count = count.unwrap_or(vehicle.spec.design.bending_modes);
            let context = || common.vehicle.display().to_string();
            match range {
                Some(range) => {
                    let list = times::parse(range).map_err(anyhow::Error::msg).context("--times")?;
                    let table = inspect::modes_table(&model, &list, count).with_context(context)?;
                    if let Some(path) = figure {
                        plot::frequencies(&table, &title(&vehicle), path)?;
                    }
                    output_fmt(common.json, &table, inspect::ModesTable::render)
                }
                None => {
                    let report = inspect::modes_report(&model, time.unwrap_or(0.0), count).with_context(context)?;
                    if let Some(path) = figure {
                        plot::mode_shapes(&report, &title(&vehicle), path)?;
                    }
                    output_fmt(common.json, &report, inspect::ModesReport::render)
                }
            }
        }
        Command::Trajectory { common, output } => {
            let vehicle = load(common)?;
            let model = Model::new(&vehicle);
            let reference = plant_sim::trajectory::fly(&model, vehicle.spec.design.bending_modes)
                .with_context(|| common.vehicle.display().to_string())?;
            if !reference.summary.finite {
                anyhow::bail!(
                    "{}: the reference flight diverged at t = {} s",
                    common.vehicle.display(),
                    reference.summary.duration_s
                );
            }
            let binary = output.with_extension("bin");
            write_atomically(output, reference.log.to_csv().as_bytes())
                .with_context(|| format!("cannot write {}", output.display()))?;
            write_atomically(&binary, &reference.log.to_bytes())
                .with_context(|| format!("cannot write {}", binary.display()))?;
            let report = inspect::TrajectoryReport::new(&vehicle, &reference, output, &binary);
            output_fmt(common.json, &report, inspect::TrajectoryReport::render)
        }
        Command::Slosh { common, time } => {
            let vehicle = load(common)?;
            let model = Model::new(&vehicle);
            let report = inspect::slosh_report(&model, *time).with_context(|| common.vehicle.display().to_string())?;
            output_fmt(common.json, &report, inspect::SloshReport::render)
        }
    }
}
