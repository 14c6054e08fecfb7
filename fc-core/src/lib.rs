//! The flight controller that runs on the flight processor.
//!
//! `fc-core` is `#![no_std]` with no allocator: it holds every message exchanged with the plant
//! (sensor frame, actuator command, telemetry and health records), the format of the
//! gain-scheduled tables that `gen` writes, and the fixed-order control tick that runs them
//! (frame validation, scheduling, gain interpolation, notch filters, Kalman filter, LQR command,
//! limits). The same code builds for the host and for Cortex-M targets.
//!
//! This crate is the foundation layer of the workspace: it depends on nothing that needs `std`
//! (serde, postcard, heapless, libm, nalgebra without its defaults, crc, cobs).
//! `msg` defines the messages every transport carries (with the fault bits) and `frame` how they
//! travel on a byte stream (COBS, CRC-32), `filter` the biquad cascades of the
//! sensor channels, `table` the gain-schedule format with its validating loader, `view` its
//! points read in place. The tick (`tick`) is a fixed sequence over four components: `health`
//! (the timeline, the INS, the gyros' vote), `schedule` (where a flight time lies in the tables),
//! `mode` (the mode state machine: which law flies) and `law` (one plane's filters, regulator
//! and estimator). `digest` is the fingerprint of a command sequence that host and target
//! compare, `math` the few transcendental functions it needs, and `port` the trait through which
//! the plant sees a controller wherever it runs (in process, another process, the flight
//! processor). With the `drills` feature, `drill` injects faults into a recorded flight so that
//! host and flight processor run every degraded path alike.
#![no_std]
#![forbid(unsafe_code)]
// The tests compute their references with std's float functions, which `clippy.toml` keeps out of
// the flight code.
#![cfg_attr(test, allow(clippy::disallowed_methods))]
// Nothing in the library may panic: no unwrap, expect, panic, unchecked indexing or integer
// arithmetic that can overflow (the tests may). The firmware's link proves the same for the image.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects
    )
)]

pub mod digest;
#[cfg(feature = "drills")]
pub mod drill;
pub mod filter;
pub mod frame;
pub mod health;
pub mod law;
pub mod math;
pub mod mode;
pub mod msg;
pub mod port;
pub mod schedule;
pub mod table;
pub mod tick;
pub mod view;

/// Version of the controller table format this build reads; `gen` writes the same number.
pub const TABLE_FORMAT_VERSION: u16 = 3;
