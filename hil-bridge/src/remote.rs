//! A controller elsewhere, started for one run: fc-core in a second process over iceoryx2
//! (`hil-bridge controller`) or the flight processor behind the same bridge (`hil-bridge
//! target`), chosen by the programs that fly the plant (`plant-sim run --controller`, `gen
//! montecarlo --controller`).
//!
//! This starts the `hil-bridge` program (beside the running one, or `$HIL_BRIDGE`) with a fresh
//! run id, waits for its hello, and restarts it if it dies mid-flight; the child's process group
//! is ended when the run ends, however it ends.

use crate::ipc::plant::{IpcPort, LinkReport, Timing};
use crate::process::ChildGuard;
use anyhow::{Context, Result, anyhow, bail};
use fc_core::msg::Control;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Where the controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Where {
    /// fc-core's tick in this process (software in the loop).
    InProcess,
    /// fc-core's tick in a second process over iceoryx2 (`hil-bridge controller`).
    Ipc,
    /// The flight processor (the `serve` firmware on QEMU) behind iceoryx2 (`hil-bridge target`).
    Pil,
}

/// How the bridge is run: real time or lockstep, timeouts, test switches.
#[derive(Debug, Clone, clap::Args)]
pub struct BridgeOptions {
    /// The `serve` firmware (ELF) for `--controller pil`: run on QEMU's Cortex-M4F.
    #[arg(long)]
    pub firmware: Option<PathBuf>,
    /// For `--controller pil`: the flight processor on this serial port instead (raw mode).
    #[arg(long, conflicts_with = "firmware")]
    pub serial: Option<PathBuf>,
    /// Keep wall-clock time: each command must arrive within the deadline or the held command is
    /// applied (a slip). Without it the plant waits for each command (lockstep).
    #[arg(long)]
    pub realtime: bool,
    /// The real-time deadline as a fraction of the controller period.
    #[arg(long, default_value_t = 1.0)]
    pub deadline_fraction: f64,
    /// Longest wait for one command in lockstep, and for the controller's hello, ms.
    #[arg(long, default_value_t = 2000)]
    pub timeout_ms: u64,
    /// The run id naming the iceoryx2 services (default: a fresh one).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Start no bridge: join the one already serving `--run-id` (started by hand). A controller
    /// that dies is then waited for, not restarted.
    #[arg(long, requires = "run_id")]
    pub attach: bool,
    /// Test switch: faults on the bridge's link, drop:P,duplicate:P,reorder:P,corrupt:P.
    #[arg(long, help_heading = "Test switches")]
    pub inject: Option<String>,
    /// Test switch: seed of the injected faults.
    #[arg(long, default_value_t = 1, help_heading = "Test switches")]
    pub inject_seed: u64,
    /// Test switch: the controller sleeps this long before each answer, us.
    #[arg(long, help_heading = "Test switches")]
    pub slow_controller_us: Option<u64>,
    /// Test switch: the controller process exits without clean-up after this many ticks (it is
    /// then restarted).
    #[arg(long, help_heading = "Test switches")]
    pub crash_controller_after: Option<u64>,
}

/// The options' defaults, read from their `clap` attributes (one source for both).
#[derive(clap::Parser)]
struct DefaultOptions {
    #[command(flatten)]
    options: BridgeOptions,
}

impl Default for BridgeOptions {
    fn default() -> Self {
        <DefaultOptions as clap::Parser>::parse_from(["bridge"]).options
    }
}

/// The remote side of a run: the port and the bridge process behind it.
pub struct Bridge {
    pub port: IpcPort,
    child: Rc<RefCell<Option<ChildGuard>>>,
}

impl Bridge {
    /// Starts `hil-bridge` for `place` with `tables` (the file and its hello) and connects to it.
    pub fn start(place: Where, tables: &Path, hello: Control, options: &BridgeOptions, period_s: f64) -> Result<Self> {
        let run_id = options.run_id.clone().unwrap_or_else(crate::ipc::new_run_id);
        let program = bridge_program()?;
        let mut args: Vec<String> = match place {
            Where::Ipc => vec!["controller".into(), "--tables".into(), tables.display().to_string()],
            Where::Pil => match (&options.firmware, &options.serial) {
                (Some(elf), _) => vec!["target".into(), "--firmware".into(), elf.display().to_string()],
                (None, Some(device)) => vec!["target".into(), "--serial".into(), device.display().to_string()],
                (None, None) => bail!("--controller pil needs --firmware ELF or --serial DEVICE"),
            },
            Where::InProcess => bail!("the in-process controller needs no bridge"),
        };
        args.extend(["--run-id".into(), run_id.clone()]);
        if place == Where::Pil && options.realtime {
            // In real time the processor keeps its own deadline; in lockstep the plant holds the
            // clock and the bridge suspends it.
            args.push("--processor-clock".into());
        }
        if let Some(spec) = &options.inject {
            args.extend(["--inject".into(), spec.clone(), "--inject-seed".into(), options.inject_seed.to_string()]);
        }
        if let Some(us) = options.slow_controller_us {
            args.extend(["--delay-us".into(), us.to_string()]);
        }
        let spawn = {
            let (program, args) = (program.clone(), args.clone());
            move |crash: Option<u64>| {
                let mut command = std::process::Command::new(&program);
                command.args(&args).stdin(std::process::Stdio::null());
                if let Some(n) = crash {
                    command.args(["--crash-after-ticks", &n.to_string()]);
                }
                ChildGuard::spawn(command, &format!("{} (hil-bridge)", program.display()), true)
            }
        };
        let first_child = if options.attach {
            None
        } else {
            Some(spawn(options.crash_controller_after).map_err(anyhow::Error::msg)?)
        };
        let child = Rc::new(RefCell::new(first_child));
        let timing = Timing {
            timeout: Duration::from_millis(options.timeout_ms).max(Duration::from_millis(1)),
            realtime_deadline: options.realtime.then(|| Duration::from_secs_f64(period_s * options.deadline_fraction)),
        };
        // QEMU's boot and the first tick take longer than a command: a generous first hello.
        let first = Timing { timeout: timing.timeout.max(Duration::from_secs(20)), ..timing };
        let mut port = IpcPort::connect(&run_id, hello, first).map_err(|e| {
            let exited = child.borrow_mut().as_mut().and_then(ChildGuard::exited);
            anyhow!("{e}{}", exited.map(|s| format!(" (hil-bridge exited: {s})")).unwrap_or_default())
        })?;
        port.set_timing(timing);
        port.interrupt_on(interrupt_flag()?);
        if !options.attach {
            let restarted = Rc::clone(&child);
            port.respawn_with(Box::new(move || {
                // The dead one is reaped before its successor starts.
                restarted.borrow_mut().take();
                *restarted.borrow_mut() = Some(spawn(None)?);
                Ok(())
            }));
        }
        Ok(Self { port, child })
    }

    /// Ends the run: stops the bridge (its own clean exit, else its process group is killed) and
    /// returns the link's report.
    pub fn finish(self) -> LinkReport {
        let report = self.port.report();
        drop(self.port);
        if let Some(child) = self.child.borrow_mut().take() {
            child.finish(Duration::from_secs(5));
        }
        report
    }
}

/// The `hil-bridge` program: `$HIL_BRIDGE`, or beside the running program.
fn bridge_program() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os("HIL_BRIDGE") {
        return Ok(path.into());
    }
    let here = std::env::current_exe().context("cannot locate the running program")?;
    let beside = here.with_file_name("hil-bridge");
    if beside.is_file() {
        return Ok(beside);
    }
    bail!(
        "{}: no hil-bridge program beside {}; build it (cargo build --release -p hil-bridge) or set HIL_BRIDGE",
        beside.display(),
        here.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    )
}

/// A flag that Ctrl-C (or SIGTERM) sets while a bridge runs: the run then ends through the port
/// and every child is ended. Only then: a run without a bridge keeps the default (it just ends).
fn interrupt_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&flag)).context("cannot handle Ctrl-C")?;
    }
    Ok(flag)
}
