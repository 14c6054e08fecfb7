//! The controller's side of the iceoryx2 transport: the loop of the `hil-bridge` program.
//!
//! It answers every sensor frame with the command of the `ControllerPort` it serves (fc-core's
//! tick on the host, or the flight processor behind its UART), answers each hello with its own
//! (the tables' CRC: a plant that flies other tables is refused), sends a heartbeat while idle,
//! and ends on the plant's stop, or when the plant's process is gone. Test switches: a fault
//! injector on both directions, a delay per tick (a slow controller), and a crash after a
//! number of ticks (a killed process: no clean-up).

use super::{Endpoint, Peer, Received, Side, config, decode, peer};
use crate::inject::{Injected, Injector};
use fc_core::frame::{MAX_FRAME, encode};
use fc_core::msg::{Control, SensorFrame};
use fc_core::port::ControllerPort;
use std::time::{Duration, Instant};

/// How the controller side behaves.
#[derive(Debug, Clone, Copy)]
pub struct ServeOptions {
    /// This side's hello: the CRC and format version of the tables it flies.
    pub hello: Control,
    /// Longest the plant may be absent before it has said hello (its start-up).
    pub startup_grace: Duration,
    /// Sleep this long before answering each frame (a slow controller, for timing tests).
    pub delay: Duration,
    /// Exit without clean-up after this many ticks (a killed process, for tests).
    pub crash_after_ticks: Option<u64>,
}

/// How a serving run ended.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ServeReport {
    pub ticks: u64,
    /// Frames refused by their CRC.
    pub corrupt_frames: u64,
    pub injected_frames: Injected,
    pub injected_commands: Injected,
    /// Why it ended: the plant's stop, or the plant's process gone.
    pub ended: String,
}

/// Serves `port` on run `run_id` until the plant stops or is gone. `inbound` and `outbound`
/// inject faults on the frames and on the commands.
pub fn serve(
    run_id: &str,
    port: &mut dyn ControllerPort,
    options: ServeOptions,
    mut inbound: Injector,
    mut outbound: Injector,
) -> Result<ServeReport, String> {
    let config = config(run_id).map_err(|e| e.to_string())?;
    let endpoint = Endpoint::open(&config, Side::Controller).map_err(|e| e.to_string())?;
    let err = |e: super::IpcError| e.to_string();
    // A plant already waiting hears this; a later one asks with its own hello.
    endpoint.send_control(&options.hello).map_err(err)?;
    let started = Instant::now();
    let mut greeted = false;
    let mut report = ServeReport::default();
    let mut out = [0u8; MAX_FRAME];
    loop {
        let received = endpoint.receive_raw(Instant::now() + Duration::from_millis(100)).map_err(err)?;
        match received {
            Received::Control(Control::Hello { tables_crc, format_version, .. }) => {
                endpoint.send_control(&options.hello).map_err(err)?;
                if let Control::Hello { tables_crc: ours, format_version: our_version, .. } = options.hello
                    && (tables_crc, format_version) != (ours, our_version)
                {
                    return Err(format!(
                        "the plant flies tables with CRC {tables_crc:08x} (format {format_version}), this controller {ours:08x} (format {our_version})"
                    ));
                }
                greeted = true;
            }
            Received::Control(Control::Stop) => {
                report.ended = "the plant stopped the run".into();
                break;
            }
            Received::Control(_) => {}
            Received::Corrupt => report.corrupt_frames += 1,
            Received::Data(bytes) => {
                for bytes in inbound.pass(bytes) {
                    let Ok(frame) = decode::<SensorFrame>(&bytes) else {
                        report.corrupt_frames += 1;
                        continue;
                    };
                    let command = port.tick(&frame);
                    if let Some(why) = port.failure() {
                        // The plant sees this process gone and flies on without it.
                        return Err(format!("the controller stopped answering at frame {}: {why}", frame.sequence));
                    }
                    report.ticks += 1;
                    if options.crash_after_ticks == Some(report.ticks) {
                        eprintln!("hil-bridge: crashing after {} ticks as asked (--crash-after-ticks)", report.ticks);
                        std::process::exit(3);
                    }
                    if !options.delay.is_zero() {
                        std::thread::sleep(options.delay);
                    }
                    let n = encode(&command, &mut out).map_err(|e| format!("{e:?}"))?;
                    for framed in outbound.pass(out.get(..n).unwrap_or_default().to_vec()) {
                        endpoint.send_data_bytes(&framed).map_err(err)?;
                    }
                }
            }
            Received::Timeout => {
                let ticks = u32::try_from(report.ticks).unwrap_or(u32::MAX);
                endpoint.send_control(&Control::Heartbeat { ticks }).map_err(err)?;
                let plant = peer(&config, super::PLANT_NODE);
                let waiting = !greeted && started.elapsed() < options.startup_grace;
                if plant != Peer::Alive && !waiting {
                    report.ended =
                        format!("the plant's process is {}", if plant == Peer::Dead { "dead" } else { "gone" });
                    super::remove_dead_nodes(&config);
                    break;
                }
            }
        }
    }
    report.injected_frames = inbound.injected;
    report.injected_commands = outbound.injected;
    Ok(report)
}
