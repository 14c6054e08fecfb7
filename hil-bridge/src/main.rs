//! `hil-bridge`: the controller side of a run over iceoryx2 (see docs/cli.md).
//!
//! `controller` serves fc-core's tick on the host in this process (software in the loop in a
//! second process); `target` forwards the same messages to the flight processor over its byte
//! stream, the `serve` firmware on QEMU's Cortex-M4F or a real board on a serial port. Both
//! answer the plant's hello with the CRC of the tables they fly. `plant-sim run --controller
//! ipc|pil` starts this program itself; it can also be started by hand with the run's id.

use clap::{Args, Parser, Subcommand};
use fc_core::msg::Control;
use fc_core::port::ControllerPort;
use hil_bridge::inject::{Faults, Injector};
use hil_bridge::ipc::serve::{ServeOptions, serve};
use hil_bridge::uart::{UartLink, UartPort};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Parser)]
#[command(name = "hil-bridge", version, about = "Serve a flight controller to the plant over iceoryx2")]
struct Cli {
    #[command(subcommand)]
    role: Role,
}

#[derive(Debug, Subcommand)]
enum Role {
    /// Run fc-core's tick on the host with these tables, as its own process.
    Controller {
        /// Controller tables written by `gen design` (tables.bin).
        #[arg(long)]
        tables: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Forward frames to the flight processor: the firmware on QEMU, or a serial port.
    Target {
        /// The `serve` firmware (ELF) to run on QEMU's mps2-an386 (Cortex-M4F).
        #[arg(long, conflicts_with = "serial", required_unless_present = "serial")]
        firmware: Option<PathBuf>,
        /// A serial port with the flight processor on it (raw mode, its baud rate as set up).
        #[arg(long)]
        serial: Option<PathBuf>,
        /// Longest wait for the processor's answer to one frame, ms.
        #[arg(long, default_value_t = 2000)]
        uart_timeout_ms: u64,
        /// Leave the processor's own deadline on (real-time runs): a frame late by more than it
        /// is flown without. By default the bridge suspends it, since in lockstep the plant
        /// holds the clock.
        #[arg(long)]
        processor_clock: bool,
        #[command(flatten)]
        common: Common,
    },
    /// The loss-of-input drill on the flight processor: frames of a recording in lockstep under
    /// the processor's own deadline, then silence. Checks that the processor ticks on its own
    /// from one deadline after the last frame, once a period, on the prediction and then the safe
    /// command, every step within the rate limit; prints what it saw, exit 1 naming a violation.
    Drill {
        /// The `serve` firmware (ELF) to run on QEMU's mps2-an386 (Cortex-M4F).
        #[arg(long, conflicts_with = "serial", required_unless_present = "serial")]
        firmware: Option<PathBuf>,
        /// A serial port with the flight processor on it.
        #[arg(long)]
        serial: Option<PathBuf>,
        /// The tables the processor flies (for their rate and limits).
        #[arg(long)]
        tables: PathBuf,
        /// The recorded frames (`plant-sim run --record-frames`).
        #[arg(long)]
        frames: PathBuf,
        /// Frames sent before the silence.
        #[arg(long, default_value_t = 2000)]
        frames_before_silence: usize,
        /// Commands the processor must send on its own during the silence.
        #[arg(long, default_value_t = 60)]
        ticks: usize,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
struct Common {
    /// The run's id (letters, digits, '-'): the plant's services are named by it.
    #[arg(long)]
    run_id: String,
    /// Test switch: faults on the link, both directions: drop:P,duplicate:P,reorder:P,corrupt:P.
    #[arg(long, default_value = "")]
    inject: Faults,
    /// Seed of the injected faults.
    #[arg(long, default_value_t = 1)]
    inject_seed: u64,
    /// Test switch: sleep this long before answering each frame, us (a slow controller).
    #[arg(long, default_value_t = 0)]
    delay_us: u64,
    /// Test switch: exit without clean-up after this many ticks (a killed process).
    #[arg(long)]
    crash_after_ticks: Option<u64>,
    /// Print the serving report as JSON on exit.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(report) => {
            eprint!("{report}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("hil-bridge: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<String, String> {
    match cli.role {
        Role::Controller { tables, common } => {
            let bytes = std::fs::read(&tables).map_err(|e| format!("cannot read {}: {e}", tables.display()))?;
            let table = fc_core::table::Table::load(&bytes)
                .map_err(|e| format!("{}: the tables are refused: {e:?} (code {})", tables.display(), e.code()))?;
            let hello = table.hello(std::process::id());
            let mut controller = fc_core::tick::Controller::new(table)
                .map_err(|e| format!("{}: {e:?} (code {})", tables.display(), e.code()))?;
            serve_port(&common, &mut controller, hello)
        }
        Role::Target { firmware, serial, uart_timeout_ms, processor_clock, common } => {
            let timeout = Duration::from_millis(uart_timeout_ms);
            // Kept alive for the run; ends the emulator when dropped.
            let (emulator, mut link) = connect(firmware.as_deref(), serial.as_deref(), timeout)?;
            let hello = greet(&mut link)?;
            if !processor_clock {
                link.set_deadline(0).map_err(|e| format!("the flight processor did not suspend its deadline ({e})"))?;
            }
            let mut port = UartPort::new(link);
            let report = serve_port(&common, &mut port, hello);
            let failure = port.failure().map(|f| f.to_string());
            drop(emulator);
            match failure {
                Some(f) => Err(format!("the flight processor stopped answering: {f}")),
                None => report,
            }
        }
        Role::Drill { firmware, serial, tables, frames, frames_before_silence, ticks, json } => {
            let bytes = std::fs::read(&tables).map_err(|e| format!("cannot read {}: {e}", tables.display()))?;
            let table = fc_core::table::Table::load(&bytes)
                .map_err(|e| format!("{}: the tables are refused: {e:?} (code {})", tables.display(), e.code()))?;
            let recording = std::fs::read(&frames).map_err(|e| format!("cannot read {}: {e}", frames.display()))?;
            let frames = hil_bridge::drill::read_frames(&recording);
            let (emulator, mut link) = connect(firmware.as_deref(), serial.as_deref(), Duration::from_secs(5))?;
            greet(&mut link)?;
            let report = hil_bridge::drill::run(&mut link, &table, &frames, frames_before_silence, ticks)?;
            drop(emulator);
            let text = if json {
                serde_json::to_string(&report).map_err(|e| e.to_string())? + "\n"
            } else {
                format!(
                    "drill: {} frames, then {} ticks without: {} on the prediction, safe from tick {}, largest step {:.6} rad (limit {:.6}), first unasked command {:.1} ms after the last answer\n",
                    report.frames_sent,
                    report.silent_ticks,
                    report.predicted_ticks,
                    report.first_safe_tick.map_or("-".to_owned(), |t| t.to_string()),
                    report.max_step_rad,
                    report.limit_step_rad,
                    report.first_silent_after_ms
                )
            };
            match report.violations.first() {
                None => Ok(text),
                Some(v) => Err(format!("{text}drill failed: {v}")),
            }
        }
    }
}

/// The link to the processor: the firmware started on QEMU (the emulator, kept alive while the
/// link is used), or a serial port.
fn connect(
    firmware: Option<&std::path::Path>,
    serial: Option<&std::path::Path>,
    timeout: Duration,
) -> Result<(Option<hil_bridge::qemu::Emulator>, UartLink), String> {
    match (firmware, serial) {
        (Some(elf), _) => {
            let qemu = hil_bridge::qemu::Emulator::start(elf, "mps2-an386", "cortex-m4", Duration::from_secs(10))?;
            let link = UartLink::connect(&qemu.socket, timeout).map_err(|e| e.to_string())?;
            Ok((Some(qemu), link))
        }
        (None, Some(device)) => Ok((None, UartLink::open_serial(device, timeout).map_err(|e| e.to_string())?)),
        (None, None) => Err("give --firmware ELF or --serial DEVICE".into()),
    }
}

/// Asks the processor which tables it flies; its hello, or why it flies nothing.
fn greet(link: &mut UartLink) -> Result<Control, String> {
    let ask =
        Control::Hello { tables_crc: 0, format_version: fc_core::TABLE_FORMAT_VERSION, process_id: std::process::id() };
    let hello =
        link.hello(&ask).map_err(|e| format!("the flight processor did not say which tables it flies ({e})"))?;
    if let Control::Refused { code } = hello {
        return Err(match fc_core::table::TableError::from_code(code) {
            Some(e) => format!("the flight processor refuses its tables: {e:?} (code {code})"),
            None if code == 0 => "the flight processor could not set its floating-point mode".to_owned(),
            None => format!("the flight processor refuses to fly: unknown code {code}"),
        });
    }
    Ok(hello)
}

fn serve_port(common: &Common, port: &mut dyn ControllerPort, hello: Control) -> Result<String, String> {
    let options = ServeOptions {
        hello,
        startup_grace: Duration::from_secs(30),
        delay: Duration::from_micros(common.delay_us),
        crash_after_ticks: common.crash_after_ticks,
    };
    // The two directions draw from two streams of the one seed.
    let inbound = Injector::new(common.inject, common.inject_seed);
    let outbound = Injector::new(common.inject, common.inject_seed.wrapping_add(0x9E37_79B9_7F4A_7C15));
    let report = serve(&common.run_id, port, options, inbound, outbound)?;
    Ok(if common.json {
        serde_json::to_string(&report).map_err(|e| e.to_string())? + "\n"
    } else {
        format!("hil-bridge: {} ticks served; {}\n", report.ticks, report.ended)
    })
}
