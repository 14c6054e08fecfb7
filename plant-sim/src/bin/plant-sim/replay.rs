//! `plant-sim replay`: a logged run's frames fed to a controller again, its commands compared
//! with the logged ones bit for bit (their postcard bytes), naming the first tick that differs.
//! The controller may run in this process, in another over iceoryx2, or on the emulated flight
//! processor: a replay is also a determinism test of a transport.

use anyhow::{Context, Result, anyhow, bail};
use fc_core::digest::CommandDigest;
use fc_core::msg::ActuatorCommand;
use fc_core::port::ControllerPort;
use fc_core::table::Table;
use hil_bridge::remote::{Bridge, BridgeOptions, Where};
use plant_sim::log::LogFile;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Replay {
    /// Log written by `plant-sim run --log` (every tick logged).
    log: PathBuf,
    /// The tables the logged run flew (tables.bin).
    #[arg(long)]
    tables: PathBuf,
    /// Where the controller runs.
    #[arg(long, value_enum, default_value = "in-process")]
    controller: Where,
    #[command(flatten)]
    bridge: BridgeOptions,
    /// Machine-readable result.
    #[arg(long)]
    json: bool,
}

/// Loads tables through fc-core's validating loader; with `period_s`, refuses tables of
/// another controller rate.
pub fn load_tables<'b>(bytes: &'b [u8], path: &Path, period_s: f64) -> Result<Table<'b>> {
    let table = Table::load(bytes)
        .map_err(|e| anyhow!("{}: the tables are refused: {e:?} (code {})", path.display(), e.code()))?;
    let rate = f64::from(table.header.rate_hz);
    if (rate * period_s - 1.0).abs() > 1e-6 {
        bail!("{}: the tables run at {rate} Hz, the vehicle's controller at {} Hz", path.display(), 1.0 / period_s);
    }
    Ok(table)
}

/// What a replay found.
#[derive(Debug, serde::Serialize)]
struct Outcome {
    ticks: usize,
    differing_ticks: usize,
    first_difference: Option<Difference>,
    command_digest: String,
}

#[derive(Debug, serde::Serialize)]
struct Difference {
    tick: usize,
    time_s: f64,
    logged: ActuatorCommand,
    replayed: ActuatorCommand,
}

fn bytes_of(command: &ActuatorCommand) -> Vec<u8> {
    postcard::to_allocvec(command).unwrap_or_default()
}

impl Replay {
    pub fn run(self) -> Result<String> {
        let bytes = std::fs::read(&self.log).with_context(|| format!("cannot read {}", self.log.display()))?;
        let log =
            LogFile::from_bytes(&bytes).map_err(anyhow::Error::msg).with_context(|| self.log.display().to_string())?;
        let Some(period_s) = log.exchanges.get(..2).and_then(|w| match w {
            [a, b] => Some((b.0.time_us.saturating_sub(a.0.time_us)) as f64 * 1e-6),
            _ => None,
        }) else {
            bail!("{}: the log holds fewer than two ticks", self.log.display());
        };
        let table_bytes =
            std::fs::read(&self.tables).with_context(|| format!("cannot read {}", self.tables.display()))?;
        let table = load_tables(&table_bytes, &self.tables, period_s)?;
        let mut bridge = None;
        let mut local = None;
        if self.controller == Where::InProcess {
            local = Some(
                fc_core::tick::Controller::new(table.clone())
                    .map_err(|e| anyhow!("{}: {e:?} (code {})", self.tables.display(), e.code()))?,
            );
        } else {
            bridge = Some(Bridge::start(
                self.controller,
                &self.tables,
                table.hello(std::process::id()),
                &self.bridge,
                period_s,
            )?);
        }
        let port: &mut dyn ControllerPort = match (bridge.as_mut(), local.as_mut()) {
            (Some(b), _) => &mut b.port,
            (None, Some(c)) => c,
            (None, None) => bail!("no controller"),
        };
        let mut digest = CommandDigest::default();
        let mut outcome =
            Outcome { ticks: 0, differing_ticks: 0, first_difference: None, command_digest: String::new() };
        for (tick, (frame, logged)) in log.exchanges.iter().enumerate() {
            let replayed = port.tick(frame);
            if let Some(why) = port.failure() {
                bail!("tick {tick}: the controller stopped answering: {why}");
            }
            digest.push(&replayed);
            outcome.ticks += 1;
            if bytes_of(&replayed) != bytes_of(logged) {
                outcome.differing_ticks += 1;
                outcome.first_difference.get_or_insert(Difference {
                    tick,
                    time_s: frame.time_us as f64 * 1e-6,
                    logged: *logged,
                    replayed,
                });
            }
        }
        drop(bridge.map(Bridge::finish));
        outcome.command_digest = format!("{:016x}", digest.value());
        let text = match &outcome.first_difference {
            None => format!(
                "replayed {} ticks: every command bit-identical to the log (digest {})\n",
                outcome.ticks, outcome.command_digest
            ),
            Some(d) => format!(
                "replayed {} ticks: {} differ, the first at tick {} (t = {:.3} s): logged {:?}, replayed {:?}\n",
                outcome.ticks, outcome.differing_ticks, d.tick, d.time_s, d.logged, d.replayed
            ),
        };
        let out = if self.json { serde_json::to_string_pretty(&outcome)? + "\n" } else { text.clone() };
        if outcome.first_difference.is_some() {
            // The finding is the error: one line, exit 1.
            bail!("{}", text.trim_end());
        }
        Ok(out)
    }
}
