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
        #[command(flatten)]
        common: Common,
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
            let hello = table.header.hello(std::process::id());
            let mut controller = fc_core::tick::Controller::new(table)
                .map_err(|e| format!("{}: {e:?} (code {})", tables.display(), e.code()))?;
            serve_port(&common, &mut controller, hello)
        }
        Role::Target { firmware, serial, uart_timeout_ms, common } => {
            let timeout = Duration::from_millis(uart_timeout_ms);
            // Kept alive for the run; ends the emulator when dropped.
            let mut emulator = None;
            let mut link = match (&firmware, &serial) {
                (Some(elf), _) => {
                    let qemu =
                        hil_bridge::qemu::Emulator::start(elf, "mps2-an386", "cortex-m4", Duration::from_secs(10))?;
                    let link = UartLink::connect(&qemu.socket, timeout).map_err(|e| e.to_string())?;
                    emulator = Some(qemu);
                    link
                }
                (None, Some(device)) => UartLink::open_serial(device, timeout).map_err(|e| e.to_string())?,
                (None, None) => return Err("give --firmware ELF or --serial DEVICE".into()),
            };
            let ask = Control::Hello {
                tables_crc: 0,
                format_version: fc_core::TABLE_FORMAT_VERSION,
                process_id: std::process::id(),
            };
            let hello = link
                .hello(&ask)
                .map_err(|e| format!("the flight processor did not say which tables it flies ({e})"))?;
            if let Control::Refused { code } = hello {
                return Err(match fc_core::table::TableError::from_code(code) {
                    Some(e) => format!("the flight processor refuses its tables: {e:?} (code {code})"),
                    None if code == 0 => "the flight processor could not set its floating-point mode".to_owned(),
                    None => format!("the flight processor refuses to fly: unknown code {code}"),
                });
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
    }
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
