//! The plant's side of the iceoryx2 transport: a `ControllerPort` whose controller is in
//! another process.
//!
//! Lockstep by default: frame k is published and the plant waits for command k (up to the
//! timeout) before it advances, so a run is as deterministic as in one process. With a
//! real-time deadline the plant keeps wall-clock time instead: frame k leaves at the wall time of
//! its flight time, and a command that misses the deadline is a slip, answered with the held
//! command. A command that never comes, or comes corrupted, is a lost frame (held command); a
//! controller process found dead is an outage (safe command) until a controller says hello
//! again, which the port can bring about itself (`respawn`).

use super::{Endpoint, IpcError, Peer, Received, Side, config, peer};
use fc_core::msg::{ActuatorCommand, Control, SensorFrame};
use fc_core::port::{ControllerPort, safe_command};
use iceoryx2::prelude::Config;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the link saw during a run.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LinkReport {
    /// The run id naming the services (and the shared-memory files).
    pub run_id: String,
    /// Frames sent.
    pub ticks: u64,
    /// Commands that missed the real-time deadline (the held command was applied).
    pub late_ticks: u64,
    /// Frames whose command never came (lost or corrupted on the way, either direction).
    pub lost_frames: u64,
    /// Messages refused by their CRC.
    pub corrupt: u64,
    /// Commands that arrived for an earlier frame (duplicated, reordered or late), dropped.
    pub stale: u64,
    /// Ticks flown on the safe command while no controller was there.
    pub outage_ticks: u64,
    /// Controllers that said hello mid-flight and were taken back.
    pub resyncs: u64,
    /// Round trips from frame out to command in, ns: median, 99th percentile, max.
    pub latency_ns: Latency,
    /// What happened and when, in flight time.
    pub events: Vec<String>,
}

/// A latency distribution.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Latency {
    pub median_ns: u64,
    pub p99_ns: u64,
    pub max_ns: u64,
}

impl Latency {
    /// The distribution of `samples` (sorted here).
    pub fn of(samples: &mut [u64]) -> Self {
        samples.sort_unstable();
        let at = |q: f64| samples.get(((samples.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0);
        Self { median_ns: at(0.5), p99_ns: at(0.99), max_ns: samples.last().copied().unwrap_or(0) }
    }
}

/// How the plant side waits.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// Longest wait for a command (lockstep), or for a hello.
    pub timeout: Duration,
    /// Keep wall-clock time with this deadline per command (`None`: lockstep).
    pub realtime_deadline: Option<Duration>,
}

/// Restarts the controller after it died; the port then waits for its hello.
pub type Respawn = Box<dyn FnMut() -> Result<(), String>>;

/// The plant's port to a controller in another process.
pub struct IpcPort {
    /// The plant's ports on the run's services.
    endpoint: Option<Endpoint>,
    config: Config,
    hello: Control,
    timing: Timing,
    held: ActuatorCommand,
    connected: bool,
    /// Wall time of flight time zero, in real time.
    epoch: Option<Instant>,
    latencies: Vec<u64>,
    report: LinkReport,
    failure: Option<String>,
    interrupted: Option<Arc<AtomicBool>>,
    respawn: Option<Respawn>,
}

impl IpcPort {
    /// Joins run `run_id` as the plant and waits for the controller's hello: `hello` names the
    /// tables this plant was given, and a controller flying other tables is refused.
    pub fn connect(run_id: &str, hello: Control, timing: Timing) -> Result<Self, String> {
        let config = config(run_id).map_err(|e| e.to_string())?;
        let endpoint = Endpoint::open(&config, Side::Plant).map_err(|e| e.to_string())?;
        let mut port = Self {
            endpoint: Some(endpoint),
            config,
            hello,
            timing,
            held: ActuatorCommand::default(),
            connected: false,
            epoch: None,
            latencies: Vec::new(),
            report: LinkReport { run_id: run_id.to_owned(), ..LinkReport::default() },
            failure: None,
            interrupted: None,
            respawn: None,
        };
        port.handshake()?;
        Ok(port)
    }

    /// Ends the run early, with a failure, once `flag` is set (Ctrl-C).
    pub fn interrupt_on(&mut self, flag: Arc<AtomicBool>) {
        self.interrupted = Some(flag);
    }

    /// Waits as `timing` says from now on (the first hello may be given longer).
    pub fn set_timing(&mut self, timing: Timing) {
        self.timing = timing;
    }

    /// Restarts the controller with `respawn` when it is found dead.
    pub fn respawn_with(&mut self, respawn: Respawn) {
        self.respawn = Some(respawn);
    }

    /// The link's report so far, with the latency distribution.
    pub fn report(&self) -> LinkReport {
        let mut r = self.report.clone();
        r.latency_ns = Latency::of(&mut self.latencies.clone());
        r
    }

    /// Says hello until the controller answers with its own, within the timeout.
    fn handshake(&mut self) -> Result<(), String> {
        let deadline = Instant::now() + self.timing.timeout;
        let mut next_hello = Instant::now();
        while Instant::now() < deadline {
            if Instant::now() >= next_hello {
                self.ports().and_then(|p| p.send_control(&self.hello)).map_err(|e| e.to_string())?;
                next_hello = Instant::now() + Duration::from_millis(10);
            }
            let wait = next_hello.min(deadline);
            if let Received::Control(theirs @ Control::Hello { .. }) =
                self.ports().and_then(|p| p.receive::<ActuatorCommand>(wait)).map_err(|e| e.to_string())?
            {
                return self.accept(theirs);
            }
        }
        Err(format!("no controller said hello within {} ms", self.timing.timeout.as_millis()))
    }

    /// Takes a controller's hello if it flies our tables.
    fn accept(&mut self, theirs: Control) -> Result<(), String> {
        let (
            Control::Hello { tables_crc: ours, format_version: our_version, .. },
            Control::Hello { tables_crc, format_version, .. },
        ) = (self.hello, theirs)
        else {
            return Err("not a hello".into());
        };
        if (tables_crc, format_version) != (ours, our_version) {
            return Err(format!(
                "the controller flies tables with CRC {tables_crc:08x} (format {format_version}), the plant was given {ours:08x} (format {our_version})"
            ));
        }
        self.ports().and_then(Endpoint::drain).map_err(|e| e.to_string())?;
        self.connected = true;
        Ok(())
    }

    /// Leaves the run's services and joins them afresh. Removing a dead controller's resources
    /// can remove the services it created while the plant still holds them; the plant's old
    /// ports would then never meet a new controller's.
    fn rejoin(&mut self) -> Result<(), IpcError> {
        self.endpoint = None;
        super::remove_dead_nodes(&self.config);
        self.endpoint = Some(Endpoint::open(&self.config, Side::Plant)?);
        Ok(())
    }

    /// The plant's ports (absent only inside `rejoin`).
    fn ports(&self) -> Result<&Endpoint, IpcError> {
        self.endpoint.as_ref().ok_or(IpcError::Iceoryx { what: "ports", detail: "not joined".into() })
    }

    fn event(&mut self, frame: &SensorFrame, what: &str) {
        self.report.events.push(format!("{:.3} s (frame {}): {what}", frame.time_us as f64 * 1e-6, frame.sequence));
    }

    /// With the controller gone: restart it if we can and wait for its hello; else wait for a
    /// hello up to the timeout (lockstep), or say hello and look for an answer without waiting
    /// (real time: the plant flies on).
    fn reconnect(&mut self, frame: &SensorFrame) {
        if let Some(respawn) = self.respawn.as_mut() {
            if peer(&self.config, super::CONTROLLER_NODE) != Peer::Alive {
                if let Err(e) = respawn() {
                    self.failure = Some(format!("cannot restart the controller: {e}"));
                    return;
                }
                self.event(frame, "controller restarted");
            }
            if let Err(e) = self.handshake() {
                self.failure = Some(e);
            }
        } else if self.timing.realtime_deadline.is_some() {
            // Real time flies on: say hello (a new controller answers it) and look for an answer.
            if let Err(e) = self.ports().and_then(|p| p.send_control(&self.hello)) {
                self.failure = Some(e.to_string());
                return;
            }
            while let Ok(received) = self.ports().and_then(|p| p.receive::<ActuatorCommand>(Instant::now())) {
                match received {
                    Received::Control(hello @ Control::Hello { .. }) => {
                        if let Err(e) = self.accept(hello) {
                            self.failure = Some(e);
                        }
                        break;
                    }
                    Received::Timeout => break,
                    _ => {}
                }
            }
        } else if let Err(e) = self.handshake() {
            self.failure = Some(format!("{e} after the controller was lost"));
        }
        if self.connected {
            self.report.resyncs += 1;
            self.event(frame, "controller said hello: resynchronised");
        }
    }

    /// In real time, waits for the wall time of `frame`'s flight time (the first frame sets the
    /// epoch), whether or not a controller is there.
    fn pace(&mut self, frame: &SensorFrame) {
        if self.timing.realtime_deadline.is_some() {
            let epoch = *self.epoch.get_or_insert_with(|| Instant::now() - Duration::from_micros(frame.time_us));
            let due = epoch + Duration::from_micros(frame.time_us);
            while Instant::now() < due {
                std::thread::sleep((due - Instant::now()).min(Duration::from_micros(200)));
            }
        }
    }

    /// The command for `frame` from the controller, or what to apply without one.
    fn exchange(&mut self, frame: &SensorFrame) -> Result<ActuatorCommand, IpcError> {
        let sent = Instant::now();
        self.ports()?.send_data(frame)?;
        self.report.ticks += 1;
        let wait = self.timing.realtime_deadline.unwrap_or(self.timing.timeout);
        let deadline = sent + wait;
        loop {
            match self.ports()?.receive::<ActuatorCommand>(deadline)? {
                Received::Data(command) if command.sequence == frame.sequence => {
                    self.latencies.push(sent.elapsed().as_nanos() as u64);
                    self.held = command;
                    return Ok(command);
                }
                Received::Data(_) => self.report.stale += 1,
                Received::Corrupt => self.report.corrupt += 1,
                Received::Control(_) => {}
                Received::Timeout => break,
            }
        }
        let held = ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, ..self.held };
        // A live controller that missed: a slip in real time, a lost frame in lockstep.
        match peer(&self.config, super::CONTROLLER_NODE) {
            Peer::Alive if self.timing.realtime_deadline.is_some() => {
                self.report.late_ticks += 1;
                Ok(held)
            }
            Peer::Alive => {
                self.report.lost_frames += 1;
                Ok(held)
            }
            state => {
                self.connected = false;
                let what = if state == Peer::Dead { "died" } else { "is gone" };
                self.event(
                    frame,
                    &format!("the controller process {what}: safe command until a controller says hello"),
                );
                self.rejoin()?;
                Ok(safe_command(frame))
            }
        }
    }
}

impl ControllerPort for IpcPort {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        if self.interrupted.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)) {
            self.failure.get_or_insert_with(|| "the run was interrupted (SIGINT or SIGTERM)".into());
        }
        if self.failure.is_some() {
            return safe_command(frame);
        }
        self.pace(frame);
        if !self.connected {
            self.reconnect(frame);
            if !self.connected {
                self.report.outage_ticks += 1;
                return safe_command(frame);
            }
        }
        match self.exchange(frame) {
            Ok(command) => command,
            Err(e) => {
                self.failure = Some(e.to_string());
                safe_command(frame)
            }
        }
    }

    fn failure(&self) -> Option<&dyn core::fmt::Display> {
        self.failure.as_ref().map(|s| s as &dyn core::fmt::Display)
    }
}

impl Drop for IpcPort {
    /// Tells the controller side the run is over.
    fn drop(&mut self) {
        if let Ok(p) = self.ports() {
            let _ = p.send_control(&Control::Stop);
        }
    }
}
