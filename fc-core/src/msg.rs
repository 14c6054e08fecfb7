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
/// `Telemetry::gyro` when the tick measured with the tables' blend of several gyros.
pub const GYRO_BLEND: u8 = 0xFE;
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

/// Fault bits of `ActuatorCommand::faults` and `Telemetry::faults`: what the controller found
/// in this tick's frame and in its own state (`tick` documents what each one makes it do).
pub mod fault {
    /// A judged value in the frame (the INS or a gyro the tables use) is NaN or infinite.
    pub const NOT_FINITE: u32 = 1;
    /// The INS is flagged invalid, or no gyro the tables use is usable.
    pub const SENSOR_MISSING: u32 = 1 << 1;
    /// The sequence number skipped: frames were lost before this one. Reported, not refused: a
    /// frame on the timeline after a gap is flown, so a gap costs only the frames lost.
    pub const SEQUENCE_GAP: u32 = 1 << 2;
    /// The frame's time does not advance.
    pub const STALE: u32 = 1 << 3;
    /// The INS quaternion is far from unit length, or a gyro's rate beyond `tick::MAX_RATE_RAD_S`.
    pub const OUT_OF_RANGE: u32 = 1 << 4;
    /// A plane's estimate became non-finite, left its bounds or its innovations stayed beyond
    /// their gate: its estimator and filters were reset and the safe command flown until it
    /// recovers.
    pub const DIVERGED: u32 = 1 << 5;
    /// The frame's time is not where its sequence number puts it on the timeline (one controller
    /// period a frame, within half a period), or the sequence jumped more than `MAX_GAP_FRAMES`.
    pub const TIME_JUMP: u32 = 1 << 6;
    /// The flight time lies outside the tables' valid times (`table::Header::valid_s`).
    pub const OUT_OF_SCHEDULE: u32 = 1 << 7;
    /// No frame came within the tick's deadline (the flight processor's timer).
    pub const NO_FRAME: u32 = 1 << 8;
    /// A gyro the tables use has been declared failed (invalid, stuck, or outvoted for too long):
    /// control goes on with the others.
    pub const GYRO_FAILED: u32 = 1 << 9;
    /// A measurement's innovation was beyond its gate: the estimator predicted without it.
    pub const INNOVATION: u32 = 1 << 10;
    /// The estimate diverged `tick::RESETS_TO_LATCH` times within `tick::RESET_WINDOW_S`: the
    /// tables do not describe this vehicle, and the safe command stays for the rest of the flight.
    pub const LATCHED: u32 = 1 << 11;
}

/// Controller mode reported with each command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Mode {
    /// Normal closed-loop control on every sensor the tables use.
    #[default]
    Nominal,
    /// Closed loop on less than the nominal: on the estimator's prediction alone for a bounded
    /// time (no usable frame), or with a failed gyro.
    Degraded,
    /// No trusted feedback: the command ramps at the rate limit to the reference flight's command
    /// until the loop recovers.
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
    /// Fault bits ([`fault`]).
    pub faults: u32,
}

/// Counters since the controller started: its health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Health {
    pub ticks: u32,
    /// Frames refused by validation.
    pub bad_frames: u32,
    /// Estimator resets after a divergence.
    pub resets: u32,
    /// Ticks with no frame within the deadline.
    pub missed: u32,
    /// Bit i: gyro i of the frame has been declared failed.
    pub gyros_failed: u8,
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
    /// Per plane and channel, the estimator's innovation (measured minus predicted).
    pub innovation: [[f32; 2]; 2],
    /// The frame's gyro the tick measured with (`u8::MAX`: none; `GYRO_BLEND`: the tables'
    /// blend of several).
    pub gyro: u8,
    /// The identity of the tables flown (`table::Table::crc`).
    pub tables_crc: u32,
    pub health: Health,
}

/// The control channel between the plant and a controller elsewhere (another process, the
/// flight processor), beside the frames and commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Control {
    /// Sent by each side when it is ready, and answered with the other's: the CRC and format
    /// version of the tables it flies (`table::Table::crc` and the header's `version`). The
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
    /// From the plant: how long the controller waits for a frame before it ticks without one
    /// (`tick::Controller::missed`), us after its last tick; 0 suspends the deadline, for a
    /// lockstep run in which the plant holds the clock. Answered with the deadline now in force.
    /// A flight processor's deadline is on from boot (`DEFAULT_DEADLINE_PERIODS` periods), armed
    /// by the first frame.
    Deadline { us: u32 },
    /// From a flight processor that took a fault (`FAULT_HARD`, `FAULT_WATCHDOG`) at program
    /// counter `pc`: it resets after sending this, and says hello again.
    Fault { kind: u8, pc: u32 },
}

/// `Control::Fault::kind` of a HardFault (a bus, memory or usage fault escalated).
pub const FAULT_HARD: u8 = 1;
/// `Control::Fault::kind` of the watchdog: the main loop stopped running.
pub const FAULT_WATCHDOG: u8 = 2;

/// A flight processor's deadline, in controller periods after its last tick: a frame due at the
/// next period may be half a period late.
pub const DEFAULT_DEADLINE_PERIODS: f32 = 1.5;
