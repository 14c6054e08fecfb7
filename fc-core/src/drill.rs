//! Fault drills: a recorded flight's frames with faults injected at fixed ticks, so that every
//! degraded path of the tick runs, the same way on the host and on the flight processor.
//!
//! The flight processor's self-test runs the drill on the frames it replays and reports, per
//! path, how many ticks took it and the most instructions one of them cost; the host runs the
//! same drill (`examples/drill.rs`) and the two digests must agree bit for bit: the differential
//! test of the degraded, safe and diverged paths, with subnormal inputs. Built only with the
//! `drills` feature; the flight image has none of it.
//!
//! At 100 Hz, from the recording's frame 1500 (15 s) on, every 15 s: 30 frames missing (the
//! prediction, then the safe command, then recovery), one frame 1000 s ahead, 15 frames 20 s
//! back (a restarted plant: the timeline moves back after 10 frames, the schedule with it, then
//! forward again), gyro 0 NaN for 40 frames (failed, the rest of the flight on gyro 1), 50 frames
//! with subnormal attitude and rate components, gyro 1 reading 2 rad/s high for 40 frames (the
//! innovation gate, then a divergence), the INS invalid for 5 frames.

use crate::msg::{ActuatorCommand, Mode, SensorFrame, Telemetry, fault, valid};

/// The path a tick took, for the worst-case accounting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    Nominal,
    /// The schedule searched by bisection (the segment moved by more than one).
    Search,
    /// Flown on the prediction alone.
    Predict,
    Safe,
    /// A divergence reset.
    Diverge,
}

impl Path {
    pub const ALL: [Self; 5] = [Self::Nominal, Self::Search, Self::Predict, Self::Safe, Self::Diverge];

    pub const fn name(self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::Search => "search",
            Self::Predict => "predict",
            Self::Safe => "safe",
            Self::Diverge => "diverge",
        }
    }

    /// The path of a tick that commanded `command` with `telemetry`, the tick before it having
    /// been on segment `previous_segment`.
    pub fn of(command: &ActuatorCommand, telemetry: &Telemetry, previous_segment: u16) -> Self {
        if command.faults & fault::DIVERGED != 0 {
            Self::Diverge
        } else if telemetry.segment.abs_diff(previous_segment) > 1 {
            Self::Search
        } else if command.mode == Mode::Safe {
            Self::Safe
        } else if telemetry.gyro == u8::MAX {
            Self::Predict
        } else {
            Self::Nominal
        }
    }
}

/// One step of a drill: a frame for the tick, or none (the tick runs without one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    Frame(SensorFrame),
    Missed,
}

/// Where each injection starts (recorded frame index) and how many frames it lasts.
const OUTAGE: (u32, u32) = (1500, 30);
const JUMP: (u32, u32) = (3000, 1);
const RESTART: (u32, u32) = (4500, 15);
const GYRO0_NAN: (u32, u32) = (6000, 40);
const SUBNORMAL: (u32, u32) = (7500, 50);
const GYRO1_OFFSET: (u32, u32) = (9000, 40);
const INS_LOST: (u32, u32) = (10500, 5);

/// The drill's state: which recorded frame comes next.
#[derive(Debug, Clone, Default)]
pub struct Drill {
    k: u32,
}

impl Drill {
    /// The step for the next recorded frame.
    pub fn step(&mut self, mut frame: SensorFrame) -> Step {
        let k = self.k;
        self.k = self.k.saturating_add(1);
        let during = |(start, len): (u32, u32)| k >= start && k < start.saturating_add(len);
        if during(OUTAGE) {
            return Step::Missed;
        }
        if during(JUMP) {
            frame.time_us = frame.time_us.saturating_add(1_000_000_000);
        }
        if during(RESTART) {
            frame.time_us = frame.time_us.saturating_sub(20_000_000);
        }
        if during(GYRO0_NAN) {
            frame.gyro_rad_s[0][1] = f32::NAN;
        }
        if during(SUBNORMAL) {
            // Below f32::MIN_POSITIVE (1.18e-38): subnormal, kept (not flushed) in IEEE mode.
            frame.attitude[1] = 1.0e-40;
            frame.attitude[3] = -3.0e-42;
            for w in frame.gyro_rad_s.iter_mut() {
                w[0] = 2.0e-41;
            }
        }
        if during(GYRO1_OFFSET) {
            frame.gyro_rad_s[1][1] += 2.0;
        }
        if during(INS_LOST) {
            frame.valid &= !valid::INS;
        }
        Step::Frame(frame)
    }
}
