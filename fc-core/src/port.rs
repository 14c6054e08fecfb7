//! The controller port: how the plant sees a flight controller, wherever it runs.
//!
//! One sensor frame in, one actuator command out, per tick. The plant's loop is written once
//! against this trait; fc-core's own tick implements it here (software in the loop), and
//! `hil-bridge` implements it for a controller in another process (iceoryx2) and for the flight
//! processor behind its UART. It lives in fc-core, below the plant and every transport, so that
//! neither depends on the other.

use crate::digest::CommandDigest;
use crate::msg::{ActuatorCommand, Mode, SensorFrame};

/// A flight controller as the plant sees it.
pub trait ControllerPort {
    /// The command for `frame`. A port that cannot reach its controller answers with a command
    /// of its own (`safe_command`, or the last one held) and says why in `failure`.
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand;

    /// Why the controller stopped answering, for a port that can fail (a remote link); the run
    /// that used it is then void.
    fn failure(&self) -> Option<&dyn core::fmt::Display> {
        None
    }
}

/// The command a plant side applies when no controller answered `frame`: gimbals to their
/// safe (zero) position, mode `Safe`.
pub fn safe_command(frame: &SensorFrame) -> ActuatorCommand {
    ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, mode: Mode::Safe, ..ActuatorCommand::default() }
}

/// fc-core's tick running its tables in the plant's own process.
impl ControllerPort for crate::tick::Controller<'_> {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        crate::tick::Controller::tick(self, frame)
    }
}

/// A port that digests every command it passes on (`crate::digest`), so that two runs, or two
/// transports, can be compared bit for bit.
pub struct Digested<'c> {
    pub inner: &'c mut dyn ControllerPort,
    pub digest: CommandDigest,
}

impl<'c> Digested<'c> {
    pub fn new(inner: &'c mut dyn ControllerPort) -> Self {
        Self { inner, digest: CommandDigest::default() }
    }
}

impl ControllerPort for Digested<'_> {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        let command = self.inner.tick(frame);
        self.digest.push(&command);
        command
    }

    fn failure(&self) -> Option<&dyn core::fmt::Display> {
        self.inner.failure()
    }
}
