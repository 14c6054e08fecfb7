//! `plant-sim`: fly a vehicle closed loop, replay a logged run, and handle run logs (see
//! `docs/cli.md`).

mod replay;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use fc_core::port::{ControllerPort, Digested};
use hil_bridge::remote::{Bridge, BridgeOptions, Where};
use indicatif::{ProgressBar, ProgressStyle};
use plant_sim::baseline::Baseline;
use plant_sim::coefficients::Coefficients;
use plant_sim::log::{LogFile, write_atomically};
use plant_sim::recording::Recorded;
use plant_sim::scenario::Scenario;
use plant_sim::sim::Simulation;
use plant_sim::wind::Wind;
use plant_sim::{Model, Vehicle};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "plant-sim", version, about = "Fly the flexible launch vehicle closed loop")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress display on stderr (`--json` implies it).
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly the vehicle closed loop (the baseline attitude controller, or fc-core running the
    /// tables of `gen design` with `--tables`) and print the run summary.
    Run {
        /// Vehicle description (TOML).
        vehicle: PathBuf,
        /// Controller tables written by `gen design` (tables.bin): fly fc-core with them.
        #[arg(long)]
        tables: Option<PathBuf>,
        /// Where fc-core runs the tables: in this process, in a second process over iceoryx2, or
        /// on the emulated flight processor behind the same bridge (with `--firmware`).
        #[arg(long, value_enum, default_value = "in-process", requires = "tables")]
        controller: Where,
        #[command(flatten)]
        bridge: BridgeOptions,
        /// Flight time to simulate, s (default: the first-stage burn).
        #[arg(long)]
        duration: Option<f64>,
        /// Seed of the run's random streams (turbulence, sensor noise).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Wind file (TOML: profile, gusts, turbulence).
        #[arg(long)]
        wind: Option<PathBuf>,
        /// Write the run log (postcard) here.
        #[arg(long)]
        log: Option<PathBuf>,
        /// Fly the controller on the emulated flight processor directly over its UART: the
        /// firmware `serve` (with its embedded tables) in QEMU, whose UART0 is this Unix socket.
        #[arg(long, conflicts_with = "tables")]
        pil: Option<PathBuf>,
        /// Write every sensor frame the controller received here, as the framed byte stream a
        /// transport carries (for replay on the flight processor: `fc-core/firmware`).
        #[arg(long)]
        record_frames: Option<PathBuf>,
        /// Turn sensor noise off.
        #[arg(long)]
        no_noise: bool,
        /// Fail a sensor from a flight time on: `NAME:invalid|stuck|noise=STD@SECONDS` (NAME as
        /// in the vehicle's [[sensors]]); repeatable.
        #[arg(long, value_name = "FAULT")]
        sensor_fault: Vec<String>,
        /// Gravity with the J2 term instead of inverse-square.
        #[arg(long)]
        j2: bool,
        /// Rotating Earth (the atmosphere turns with it).
        #[arg(long)]
        rotating_earth: bool,
        /// Machine-readable summary.
        #[arg(long)]
        json: bool,
    },
    /// Feed a logged run's frames to a controller again and compare its commands bit for bit.
    Replay(replay::Replay),
    /// Convert a run log to CSV (one column per channel).
    Csv {
        /// Log written by `plant-sim run --log`.
        log: PathBuf,
        /// Output CSV file.
        #[arg(short, long)]
        output: PathBuf,
        /// What was written as JSON (`{"file","rows","channels"}`).
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    plant_sim::exit::finish(run(Cli::parse()))
}

fn run(cli: Cli) -> Result<String> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Run {
            vehicle,
            tables,
            controller: place,
            bridge,
            pil,
            duration,
            seed,
            wind,
            log,
            record_frames,
            no_noise,
            sensor_fault,
            j2,
            rotating_earth,
            json,
        } => {
            let v = Vehicle::load(&vehicle)?;
            v.require_engines()?;
            for w in &v.warnings {
                eprintln!("warning: {w}");
            }
            let wind = match &wind {
                Some(path) => Wind::load(path)?,
                None => Wind::default(),
            };
            let model = Model::new(&v);
            let coefficients = Coefficients::new(&model, v.spec.design.bending_modes)
                .with_context(|| vehicle.display().to_string())?;
            let duration = duration.unwrap_or_else(|| v.first_stage_end_s());
            let mut scenario = Scenario::nominal(&model, duration);
            scenario.seed = seed;
            scenario.wind = wind;
            scenario.sensor_noise = !no_noise;
            scenario.sensor_faults = sensor_fault
                .iter()
                .map(|f| plant_sim::sensor::SensorFault::parse(f, &v.spec.sensors))
                .collect::<std::result::Result<_, _>>()
                .map_err(|e| anyhow::anyhow!("{}: {e}", vehicle.display()))?;
            scenario.environment.rotating_earth = rotating_earth;
            if j2 {
                scenario.environment.gravity = plant_sim::dynamics::Gravity::J2;
            }
            let period_s = scenario.controller_period_us as f64 * 1e-6;
            let bytes = match &tables {
                Some(path) => Some(std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?),
                None => None,
            };
            let table = match (&bytes, &tables) {
                (Some(b), Some(path)) => Some(replay::load_tables(b, path, period_s)?),
                _ => None,
            };
            let started = std::time::Instant::now();
            let mut remote = None;
            let mut local: Option<Box<dyn ControllerPort>> = None;
            match (&table, &tables, &pil) {
                (_, _, Some(socket)) => {
                    let mut link = hil_bridge::uart::UartLink::connect(socket, std::time::Duration::from_secs(10))?;
                    // Lockstep: the plant holds the clock, so the processor's own deadline is off.
                    link.set_deadline(0).map_err(|e| {
                        anyhow::anyhow!("{}: the flight processor did not suspend its deadline: {e}", socket.display())
                    })?;
                    local = Some(Box::new(hil_bridge::uart::UartPort::new(link)));
                }
                (Some(t), Some(path), None) if place != Where::InProcess => {
                    let hello = t.hello(std::process::id());
                    remote = Some(Bridge::start(place, path, hello, &bridge, period_s)?);
                }
                (Some(t), Some(path), None) => {
                    local = Some(Box::new(
                        fc_core::tick::Controller::new(t.clone())
                            .map_err(|e| anyhow::anyhow!("{}: {e:?} (code {})", path.display(), e.code()))?,
                    ))
                }
                _ => local = Some(Box::new(Baseline::new(&model, &coefficients, period_s))),
            }
            let port: &mut dyn ControllerPort = match (remote.as_mut(), local.as_mut()) {
                (Some(b), _) => &mut b.port,
                (None, Some(c)) => c.as_mut(),
                (None, None) => anyhow::bail!("no controller"),
            };
            let mut sim = Simulation::new(&model, &coefficients, scenario);
            let mut log_file = LogFile::new(sim.channel_names());
            let mut recorded = Recorded::new(port, record_frames.is_some());
            let mut digested = Digested::new(&mut recorded);
            let bar = if quiet || json { ProgressBar::hidden() } else { ProgressBar::new(duration.ceil() as u64) };
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} s of flight, {eta} left")
                    .map_err(|e| anyhow::anyhow!("{e}"))?,
            );
            let summary = sim.run_observed(&mut digested, log.as_ref().map(|_| &mut log_file), &mut |t_s| {
                bar.set_position(t_s as u64)
            });
            bar.finish_and_clear();
            let command_digest = format!("{:016x}", digested.digest.value());
            let failure = digested.failure().map(|f| f.to_string());
            let stream = recorded.stream.take();
            let link = remote.map(Bridge::finish);
            let wall_s = started.elapsed().as_secs_f64();
            if let Some(why) = failure {
                let via = match (&pil, place) {
                    (Some(socket), _) => format!("{}: the flight processor stopped answering", socket.display()),
                    (None, Where::Pil) => "the flight processor behind the bridge".into(),
                    _ => "the controller over iceoryx2".into(),
                };
                anyhow::bail!("{via}: {why}");
            }
            if let (Some(path), Some(stream)) = (&record_frames, &stream) {
                write_atomically(path, stream).with_context(|| format!("cannot write {}", path.display()))?;
            }
            if let Some(path) = &log {
                write_atomically(path, &log_file.to_bytes().map_err(anyhow::Error::msg)?)
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            if !summary.finite {
                let logged =
                    log.as_ref().map(|p| format!(" (the log up to then: {})", p.display())).unwrap_or_default();
                anyhow::bail!(
                    "{}: the state became non-finite at t = {} s{logged}",
                    vehicle.display(),
                    summary.duration_s
                );
            }
            let exceeded = summary.exceeded(&v.spec.limits, model.gimbal_limit_deg(0.0, summary.duration_s));
            if json {
                #[derive(serde::Serialize)]
                struct Report<'a> {
                    #[serde(flatten)]
                    summary: &'a plant_sim::summary::Summary,
                    command_digest: &'a str,
                    limits_exceeded: &'a [String],
                    controller: &'a str,
                    ticks: u64,
                    late_ticks: u64,
                    lost_frames: u64,
                    wall_s: f64,
                    /// The bridge's link: faults seen, latencies, events (ipc and pil).
                    link: Option<&'a hil_bridge::ipc::plant::LinkReport>,
                }
                let ticks = summary.steps.div_ceil((period_s * 1e3).round() as u64);
                return Ok(serde_json::to_string_pretty(&Report {
                    summary: &summary,
                    command_digest: &command_digest,
                    limits_exceeded: &exceeded,
                    controller: controller_name(tables.is_some(), place, pil.is_some()),
                    ticks: link.as_ref().map_or(ticks, |l| l.ticks),
                    late_ticks: link.as_ref().map_or(0, |l| l.late_ticks),
                    lost_frames: link.as_ref().map_or(0, |l| l.lost_frames),
                    wall_s,
                    link: link.as_ref(),
                })? + "\n");
            }
            let limits = if exceeded.is_empty() {
                "within the vehicle's limits".to_string()
            } else {
                format!("limits exceeded: {}", exceeded.join("; "))
            };
            Ok(format!(
                "flew {:.1} s ({} steps), lift-off at {:.2} s, staging at {:?} s\n\
                 max q {:.0} Pa at {:.1} s (Mach {:.2}), max q-alpha {:.0} Pa rad, max alpha {:.2} deg\n\
                 max gimbal {:.2} deg, max gimbal rate {:.2} deg/s, max body rate {:.2} deg/s\n\
                 max modal amplitude {:.3e}, max slosh displacement {:.3} m\n\
                 {}max attitude error {:.2} deg, {} faulted commands after lift-off, {}\n\
                 final altitude {:.0} m, speed {:.1} m/s, mass {:.0} kg\n\
                 command digest {}\n{}",
                summary.duration_s,
                summary.steps,
                summary.liftoff_s,
                summary.staging_times_s,
                summary.max_dynamic_pressure_pa,
                summary.max_q_time_s,
                summary.max_q_mach,
                summary.max_q_alpha_pa_rad,
                summary.max_alpha_deg,
                summary.max_gimbal_deg,
                summary.max_gimbal_rate_deg_s,
                summary.max_rate_deg_s,
                summary.max_bending_eta,
                summary.max_slosh_m,
                match summary.bending_moment_line() {
                    line if line.is_empty() => line,
                    line => line + "\n",
                },
                summary.max_attitude_error_deg,
                summary.fault_ticks,
                limits,
                summary.final_altitude_m,
                summary.final_speed_m_s,
                summary.final_mass_kg,
                command_digest,
                link.as_ref().map(render_link).unwrap_or_default()
            ))
        }
        Command::Replay(replay) => replay.run(),
        Command::Csv { log, output, json } => {
            let bytes = std::fs::read(&log).with_context(|| format!("cannot read {}", log.display()))?;
            let file =
                LogFile::from_bytes(&bytes).map_err(anyhow::Error::msg).with_context(|| log.display().to_string())?;
            write_atomically(&output, file.to_csv().as_bytes())
                .with_context(|| format!("cannot write {}", output.display()))?;
            if json {
                let written =
                    serde_json::json!({"file": output, "rows": file.rows.len(), "channels": file.names.len()});
                return Ok(serde_json::to_string_pretty(&written)? + "\n");
            }
            Ok(format!("{} rows of {} channels written to {}\n", file.rows.len(), file.names.len(), output.display()))
        }
    }
}

/// The controller's name in the JSON summary.
fn controller_name(tables: bool, place: Where, pil_socket: bool) -> &'static str {
    match (tables, place, pil_socket) {
        (_, _, true) => "pil-uart",
        (false, _, _) => "baseline",
        (true, Where::InProcess, _) => "in-process",
        (true, Where::Ipc, _) => "ipc",
        (true, Where::Pil, _) => "pil",
    }
}

/// The link's lines of the text summary.
fn render_link(link: &hil_bridge::ipc::plant::LinkReport) -> String {
    let l = &link.latency_ns;
    let mut out = format!(
        "link: {} ticks, {} late, {} lost, {} corrupt, {} stale, {} outage ticks, {} resyncs; round trip median {:.1} us, p99 {:.1} us, max {:.1} us\n",
        link.ticks,
        link.late_ticks,
        link.lost_frames,
        link.corrupt,
        link.stale,
        link.outage_ticks,
        link.resyncs,
        l.median_ns as f64 * 1e-3,
        l.p99_ns as f64 * 1e-3,
        l.max_ns as f64 * 1e-3
    );
    for e in &link.events {
        out += &format!("link: {e}\n");
    }
    out
}
