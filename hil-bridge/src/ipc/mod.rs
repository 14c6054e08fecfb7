//! The iceoryx2 transport: the plant and a controller in two host processes, over shared memory.
//!
//! Each run has its own iceoryx2 instance: a `Config` built in code whose file prefix carries the
//! run id, so two runs on one machine never meet and the files of a run are found (and shown to
//! be gone) by that prefix. Four publish-subscribe services carry fc-core's messages, each framed
//! by `fc_core::frame` (sequence number, postcard, CRC-32) inside a fixed `Wire` slot: the frames
//! (plant to controller), the commands (back), and a control channel each way (`Control`: hello
//! with the tables' CRC, stop, heartbeat). The CRC is what detects a corrupted message; the
//! message types stay defined once, in `fc_core::msg`. Two event services wake the side that
//! waits, after a short spin (`Endpoint::receive_raw`), so a lockstep tick costs a few microseconds on an idle
//! machine and no busy core when the peer is slow.
//!
//! `plant` is the plant's side (a `ControllerPort`), `serve` the controller's side (the loop of
//! the `hil-bridge` program, around any `ControllerPort`: fc-core's tick or the UART link).

pub mod plant;
pub mod serve;

use fc_core::frame::{Decoder, FrameError, MAX_FRAME, encode};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::time::{Duration, Instant};

/// One framed message in shared memory: `len` bytes of `fc_core::frame` encoding.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Wire {
    pub len: u32,
    pub bytes: [u8; MAX_FRAME],
}

impl Default for Wire {
    fn default() -> Self {
        Self { len: 0, bytes: [0; MAX_FRAME] }
    }
}

impl Wire {
    /// The framed message in this slot.
    pub fn framed(&self) -> &[u8] {
        self.bytes.get(..self.len as usize).unwrap_or_default()
    }
}

/// Why the transport failed.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("run id {0:?}: use 1 to 32 letters, digits or '-'")]
    BadRunId(String),
    #[error("iceoryx2 {what}: {detail}")]
    Iceoryx { what: &'static str, detail: String },
    #[error("message does not fit a frame: {0:?}")]
    Frame(FrameError),
}

/// An iceoryx2 error with what was being done.
fn ice<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError::Iceoryx { what, detail: format!("{e:?}") }
}

/// The iceoryx2 configuration of run `run_id`: its own file prefix. Built in code: the file
/// lookup of iceoryx2's own configuration depends on the working directory.
pub fn config(run_id: &str) -> Result<Config, IpcError> {
    let valid =
        !run_id.is_empty() && run_id.len() <= 32 && run_id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-');
    if !valid {
        return Err(IpcError::BadRunId(run_id.to_owned()));
    }
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix(run_id).as_bytes()).map_err(ice("prefix"))?;
    Ok(config)
}

/// The file-name prefix of every shared-memory and lock file of a run.
pub fn prefix(run_id: &str) -> String {
    format!("fcrun_{run_id}_")
}

/// A fresh run id: this process and the clock, unique on one machine.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    format!("{}-{nanos:x}", std::process::id())
}

/// Node names: each side finds the other's by name to tell whether it is alive.
pub const PLANT_NODE: &str = "plant";
pub const CONTROLLER_NODE: &str = "controller";

/// Whether the node named `name` of this run is alive, dead (killed, its resources left) or
/// absent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Peer {
    Alive,
    Dead,
    Absent,
}

/// The state of the node `name` under `config`.
pub fn peer(config: &Config, name: &str) -> Peer {
    let mut found = Peer::Absent;
    let _ = Node::<ipc::Service>::list(config, |state| {
        let (named, now) = match &state {
            NodeState::Alive(v) => (name_of(v.details()) == Some(name), Peer::Alive),
            NodeState::Dead(v) => (name_of(v.details()) == Some(name), Peer::Dead),
            _ => (false, Peer::Absent),
        };
        // A live node of that name wins over a dead one left by an earlier process.
        if named && found != Peer::Alive {
            found = now;
        }
        CallbackProgression::Continue
    });
    found
}

fn name_of(details: &Option<iceoryx2::node::NodeDetails>) -> Option<&str> {
    details.as_ref().map(|d| d.name().as_str())
}

/// Removes what dead processes of this run left behind (a killed peer's shared memory).
pub fn remove_dead_nodes(config: &Config) {
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            let _ = view.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
}

/// The files of a run still on the machine (in /dev/shm and iceoryx2's root folder), except the
/// one small management file iceoryx2 keeps per prefix on purpose. Empty once the run has been
/// cleaned up.
pub fn leftover_files(run_id: &str) -> Vec<std::path::PathBuf> {
    let prefix = prefix(run_id);
    let mut out = Vec::new();
    let mut scan = |dir: std::path::PathBuf| {
        let mut stack = vec![dir];
        while let Some(dir) = stack.pop() {
            let Ok(entries) = std::fs::read_dir(&dir) else { continue };
            for entry in entries.flatten() {
                let path = entry.path();
                let name = entry.file_name().to_string_lossy().into_owned();
                if path.is_dir() {
                    stack.push(path);
                } else if name.starts_with(&prefix) && !name.ends_with(".global_mgmt") {
                    out.push(path);
                }
            }
        }
    };
    scan("/dev/shm".into());
    scan(String::from_utf8_lossy(Config::default().global.root_path().as_bytes()).into_owned().into());
    out
}

/// The direction a side sends in; the other side takes the other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Plant,
    Controller,
}

/// One side's ports on the run's services.
pub struct Endpoint {
    /// The node the ports belong to (kept for their lifetime).
    _node: Node<ipc::Service>,
    /// Frames (plant side) or commands (controller side) out, and the other in.
    data_out: Publisher<ipc::Service, Wire, ()>,
    data_in: Subscriber<ipc::Service, Wire, ()>,
    control_out: Publisher<ipc::Service, Wire, ()>,
    control_in: Subscriber<ipc::Service, Wire, ()>,
    wake_peer: Notifier<ipc::Service>,
    woken: Listener<ipc::Service>,
}

/// How long a wait spins before it blocks on the listener: an idle peer answers within it.
const SPIN: Duration = Duration::from_micros(50);

/// What a wait found.
#[derive(Debug)]
pub enum Received<T> {
    Data(T),
    Control(fc_core::msg::Control),
    /// A message whose CRC or payload failed: counted, dropped.
    Corrupt,
    Timeout,
}

impl Endpoint {
    /// Opens (or creates) the run's services for `side`, after removing what dead processes
    /// of the run left.
    pub fn open(config: &Config, side: Side) -> Result<Self, IpcError> {
        remove_dead_nodes(config);
        let name = match side {
            Side::Plant => PLANT_NODE,
            Side::Controller => CONTROLLER_NODE,
        };
        let node = NodeBuilder::new()
            .name(&NodeName::new(name).map_err(ice("node name"))?)
            .config(config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(ice("node"))?;
        let pubsub = |service: &str| -> Result<_, IpcError> {
            node.service_builder(&ServiceName::new(service).map_err(ice("service name"))?)
                .publish_subscribe::<Wire>()
                .history_size(0)
                .subscriber_max_buffer_size(8)
                // One port each side, and room for a side that joins afresh while its old ports
                // are still being dropped.
                .max_publishers(2)
                .max_subscribers(2)
                .open_or_create()
                .map_err(ice("service"))
        };
        let event = |service: &str| -> Result<_, IpcError> {
            node.service_builder(&ServiceName::new(service).map_err(ice("service name"))?)
                .event()
                .open_or_create()
                .map_err(ice("event service"))
        };
        let frames = pubsub("fc/frames")?;
        let commands = pubsub("fc/commands")?;
        let to_controller = pubsub("fc/control/to-controller")?;
        let to_plant = pubsub("fc/control/to-plant")?;
        let wake_controller = event("fc/wake/controller")?;
        let wake_plant = event("fc/wake/plant")?;
        let (data_out, data_in, control_out, control_in, notify, listen) = match side {
            Side::Plant => (&frames, &commands, &to_controller, &to_plant, &wake_controller, &wake_plant),
            Side::Controller => (&commands, &frames, &to_plant, &to_controller, &wake_plant, &wake_controller),
        };
        Ok(Self {
            data_out: data_out.publisher_builder().create().map_err(ice("publisher"))?,
            data_in: data_in.subscriber_builder().buffer_size(8).create().map_err(ice("subscriber"))?,
            control_out: control_out.publisher_builder().create().map_err(ice("publisher"))?,
            control_in: control_in.subscriber_builder().buffer_size(8).create().map_err(ice("subscriber"))?,
            wake_peer: notify.notifier_builder().create().map_err(ice("notifier"))?,
            woken: listen.listener_builder().create().map_err(ice("listener"))?,
            _node: node,
        })
    }

    /// Sends a data message (a frame or a command), framed straight into the loaned
    /// shared-memory slot, and wakes the peer.
    pub fn send_data<T: Serialize>(&self, msg: &T) -> Result<(), IpcError> {
        send(&self.data_out, msg)?;
        self.wake()
    }

    /// Sends already framed bytes as a data message (the fault injector's path).
    pub fn send_data_bytes(&self, framed: &[u8]) -> Result<(), IpcError> {
        send_with(&self.data_out, |slot| {
            let n = framed.len().min(MAX_FRAME);
            slot[..n].copy_from_slice(&framed[..n]);
            Ok(n)
        })?;
        self.wake()
    }

    /// Sends a control message and wakes the peer.
    pub fn send_control(&self, msg: &fc_core::msg::Control) -> Result<(), IpcError> {
        send(&self.control_out, msg)?;
        self.wake()
    }

    fn wake(&self) -> Result<(), IpcError> {
        self.wake_peer.notify().map(|_| ()).map_err(ice("notify"))
    }

    /// Waits until `deadline` for the next message: a control message first, then data, as
    /// its framed bytes (the fault injector works on those).
    pub fn receive_raw(&self, deadline: Instant) -> Result<Received<Vec<u8>>, IpcError> {
        let spin_until = Instant::now() + SPIN;
        loop {
            if let Some(sample) = self.control_in.receive().map_err(ice("receive"))? {
                return Ok(match decode::<fc_core::msg::Control>(sample.payload().framed()) {
                    Ok(control) => Received::Control(control),
                    Err(_) => Received::Corrupt,
                });
            }
            if let Some(sample) = self.data_in.receive().map_err(ice("receive"))? {
                return Ok(Received::Data(sample.payload().framed().to_vec()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(Received::Timeout);
            }
            if now < spin_until {
                std::hint::spin_loop();
            } else {
                // Sleep until woken (a message may already be waiting: the loop looks again).
                let wait = (deadline - now).min(Duration::from_millis(20));
                self.woken.timed_wait(|_| {}, wait).map_err(ice("wait"))?;
            }
        }
    }

    /// Waits until `deadline` for the next message, data decoded as `T`.
    pub fn receive<T: DeserializeOwned>(&self, deadline: Instant) -> Result<Received<T>, IpcError> {
        Ok(match self.receive_raw(deadline)? {
            Received::Data(bytes) => match decode::<T>(&bytes) {
                Ok(msg) => Received::Data(msg),
                Err(_) => Received::Corrupt,
            },
            Received::Control(c) => Received::Control(c),
            Received::Corrupt => Received::Corrupt,
            Received::Timeout => Received::Timeout,
        })
    }

    /// Drops every message waiting on both inputs (the stale answers of an earlier exchange).
    pub fn drain(&self) -> Result<usize, IpcError> {
        let mut n = 0;
        while self.data_in.receive().map_err(ice("receive"))?.is_some() {
            n += 1;
        }
        self.woken.try_wait(|_| {}).map_err(ice("wait"))?;
        Ok(n)
    }
}

/// Frames `msg` straight into a loaned slot of `publisher` and sends it.
fn send<T: Serialize>(publisher: &Publisher<ipc::Service, Wire, ()>, msg: &T) -> Result<(), IpcError> {
    send_with(publisher, |slot| encode(msg, slot).map_err(IpcError::Frame))
}

/// Loans a slot of `publisher`, lets `fill` write its bytes (returning their length), sends it.
fn send_with(
    publisher: &Publisher<ipc::Service, Wire, ()>,
    fill: impl FnOnce(&mut [u8; MAX_FRAME]) -> Result<usize, IpcError>,
) -> Result<(), IpcError> {
    let mut sample = publisher.loan().map_err(ice("loan"))?;
    let wire = sample.payload_mut();
    wire.len = fill(&mut wire.bytes)? as u32;
    sample.send().map_err(ice("send"))?;
    Ok(())
}

/// Decodes one framed message (frames and commands carry their own sequence number inside).
pub fn decode<T: DeserializeOwned>(framed: &[u8]) -> Result<T, FrameError> {
    let mut decoder = Decoder::new();
    for &b in framed {
        if let Some(frame) = decoder.push(b) {
            let frame = frame?;
            return frame.message();
        }
    }
    Err(FrameError::TooShort)
}
