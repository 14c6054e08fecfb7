//! Every message between the plant and the controller, defined once.
//!
//! The plant (in-process, another process, or the emulated flight processor's UART) sends one
//! `SensorFrame` per controller tick and receives one `ActuatorCommand` for it. Values are `f32`,
//! the controller's arithmetic; angles in radians, times in integer microseconds. The controller
//! also keeps a `Telemetry` record of its last tick (the project's log record, with the `Health`
//! counters). All derive serde so that postcard carries them unchanged over every transport.

use serde::{Deserialize, Serialize};

/// Most sensors of each kind a frame carries.
pub const MAX_GYROS: usize = 4;
pub const MAX_ACCELEROMETERS: usize = 2;
/// Most gimballed engines a command drives.
pub const MAX_ENGINES: usize = 2;

/// Validity bit of each sensor channel in `SensorFrame::valid`.
pub mod valid {
    pub const INS: u32 = 1;
    /// Gyro i is bit `GYRO0 << i`.
    pub const GYRO0: u32 = 1 << 1;
    /// Accelerometer i is bit `ACCEL0 << i`.
    pub const ACCEL0: u32 = 1 << (1 + super::MAX_GYROS as u32);
}

/// What the sensors read at one controller tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorFrame {
    pub sequence: u32,
    /// Flight time of the sample, microseconds from lift-off.
    pub time_us: u64,
    /// INS attitude of the body in the launch frame, quaternion (w, x, y, z).
    pub attitude: [f32; 4],
    /// Body rates of each rate gyro (x roll, y pitch, z yaw), rad/s.
    pub gyro_rad_s: [[f32; 3]; MAX_GYROS],
    /// Lateral specific force of each accelerometer (body y, z), m/s^2.
    pub accel_m_s2: [[f32; 2]; MAX_ACCELEROMETERS],
    /// Bit set of valid channels (see [`valid`]).
    pub valid: u32,
}

/// Controller mode reported with each command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Mode {
    /// Normal closed-loop control.
    #[default]
    Nominal,
    /// Running on held estimates after a sensor fault.
    Degraded,
    /// Gimbals commanded to their safe position.
    Safe,
}

/// What the controller commands for one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActuatorCommand {
    /// Sequence number of the frame this answers.
    pub sequence: u32,
    pub time_us: u64,
    /// Gimbal angle commands per engine: [pitch, yaw], rad.
    pub gimbal_rad: [[f32; 2]; MAX_ENGINES],
    pub mode: Mode,
    /// Fault bits (`tick::fault`).
    pub faults: u32,
}

/// Counters since the controller started: its health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Health {
    pub ticks: u32,
    /// Frames refused by validation.
    pub bad_frames: u32,
    /// Estimator resets after a non-finite estimate.
    pub resets: u32,
}

/// The controller's record of one tick. Plane index 0 is pitch, 1 yaw; channel 0 is the attitude
/// error, 1 the body rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Telemetry {
    pub sequence: u32,
    pub time_us: u64,
    pub mode: Mode,
    pub faults: u32,
    /// Schedule segment i (between points i and i + 1) and the fraction of the way through it.
    pub segment: u16,
    pub fraction: f32,
    /// Per plane, the filtered deviations from the reference flight the estimator took (rad, rad/s).
    pub measured: [[f32; 2]; 2],
    /// Per plane, the command applied, rad.
    pub command_rad: [f32; 2],
    pub health: Health,
}

/// The control channel between the plant and a controller elsewhere (another process, the
/// flight processor), beside the frames and commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// Sent by each side when it is ready, and answered with the other's: the CRC and format
    /// version of the tables it flies (the table header's `payload_crc` and `version`). The
    /// plant refuses a controller whose tables are not the ones it was given.
    Hello { tables_crc: u32, format_version: u16, process_id: u32 },
    /// The plant has finished: the controller side exits.
    Stop,
    /// Sent by an idle controller side while it waits, so the plant can tell a slow controller
    /// from a dead one; `ticks` answered so far.
    Heartbeat { ticks: u32 },
    /// The answer to hello of a controller that flies nothing: the code of the error its table
    /// loader found (`table::TableError::code`), or 0 when the processor's floating-point mode
    /// could not be set.
    Refused { code: u8 },
}
