//! The control tick: from a sensor frame (or its absence) to a gimbal command, with the loaded
//! tables, as a fixed sequence over the components that each own one concern:
//!
//! 1. `health::Monitor::timeline`: is the frame on the timeline (else the tick runs on the
//!    controller's own clock, one period after the last tick)?
//! 2. `schedule::Schedule::at`: the bracketing points, the interpolation fraction, the program's
//!    elevation, and whether the time is one the tables are valid for (`OUT_OF_SCHEDULE`).
//! 3. `health::Monitor::sensors`: the INS judged, the gyros voted against each other and the
//!    estimator's predicted rate; which gyros to measure with: the tables' blend when every gyro
//!    it weighs is good, else the preferred good gyro alone (`measured_rate`).
//! 4. `mode::Modes::next`: which law flies (closed loop, prediction only, safe).
//! 5. per plane, `law::Between`: attitude error against the program and rate, minus the reference
//!    flight's, through the biquad cascades; the LQR command on the predicted state; the position
//!    and rate limits (in every mode); the innovation gate; the predictor update with the command
//!    applied (its anti-windup).
//! 6. divergence (a non-finite or out-of-bounds estimate, a command that is not finite, or
//!    `GATE_TICKS` gated ticks in a row) resets the plane and tells the mode machine, which
//!    escalates repeated divergence.
//!
//! The command is never NaN and never moves faster than the rate limit; what the tick applied is
//! what the estimator and the telemetry record.

use crate::health::{Monitor, Sensing};
use crate::law::{Between, PlaneState, limit};
use crate::math;
use crate::mode::{Law, Modes};
use crate::msg::{ActuatorCommand, GYRO_BLEND, Mode, SensorFrame, Telemetry, fault};
use crate::schedule::{Place, Schedule};
use crate::table::{MAX_STATES, MEASUREMENTS, PLANES, Table, TableError};
use crate::view::mixed;

pub use crate::health::{MAX_GAP_FRAMES, MAX_RATE_RAD_S, RESYNC_AFTER_FRAMES};
pub use crate::mode::{RESET_WINDOW_S, RESETS_TO_LATCH};

/// The innovation gate per channel (attitude error, rad; rate, rad/s): a measurement whose
/// innovation exceeds it is not used that tick (`INNOVATION`). Set far above the innovations of
/// the example's design-wind and dispersed flights (docs/firmware.md gives the measured margin).
pub const INNOVATION_GATE: [f32; MEASUREMENTS] = [0.05, 0.1];

/// Gated ticks in a row that count as a divergence.
pub const GATE_TICKS: u32 = 10;

/// The largest magnitude an estimate's component may reach before it counts as diverged.
pub const ESTIMATE_BOUND: f32 = 1.0e4;

/// The controller running a table.
#[derive(Debug, Clone)]
pub struct Controller<'a> {
    table: Table<'a>,
    schedule: Schedule<'a>,
    monitor: Monitor,
    modes: Modes,
    planes: [PlaneState; PLANES],
    /// Gated ticks in a row, per plane.
    gated: [u32; PLANES],
    /// The time of the last tick, us (none before the first).
    clock_us: Option<u64>,
    /// The controller period, us, and in seconds.
    period_us: u64,
    dt: f32,
    ticks: u64,
    command: ActuatorCommand,
    telemetry: Telemetry,
}

// The telemetry record's arrays are per plane and per channel.
const _: () = assert!(PLANES == 2 && MEASUREMENTS == 2);

/// Rotation-vector components (body axes) of `conj(r) * q`, both unit quaternions (w, x, y, z):
/// the product with nalgebra's no_std `UnitQuaternion` (arithmetic only), the angle
/// `2 atan2(|v|, w)` of the shorter rotation (w made non-negative) with `fc_core::math`'s libm,
/// accurate at the milliradian errors the tick acts on.
fn attitude_error(r: [f32; 4], q: [f32; 4]) -> [f32; 3] {
    use nalgebra::{Quaternion, UnitQuaternion};
    let unit = |a: [f32; 4]| UnitQuaternion::new_unchecked(Quaternion::new(a[0], a[1], a[2], a[3]));
    // A product of f32 quaternions: floating point, it neither overflows nor panics.
    #[allow(clippy::arithmetic_side_effects)]
    let e = unit(r).inverse() * unit(q);
    let sign = if e.w < 0.0 { -1.0 } else { 1.0 };
    let (w, v) = (sign * e.w, [sign * e.i, sign * e.j, sign * e.k]);
    let norm = math::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if norm == 0.0 {
        return [0.0; 3];
    }
    let scale = 2.0 * math::atan2(norm, w) / norm;
    [v[0] * scale, v[1] * scale, v[2] * scale]
}

/// The body rates to measure with and the telemetry's gyro: the blend `weights` of the frame's
/// gyros when each gyro it weighs is good (`good`), else gyro `fallback` alone. A blend of one
/// gyro of weight 1 reads that gyro's bits exactly.
fn measured_rate(frame: &SensorFrame, weights: impl Iterator<Item = f32>, good: u8, fallback: usize) -> ([f32; 3], u8) {
    let mut rate: Option<[f32; 3]> = None;
    let (mut weighed, mut count, mut only) = (0u8, 0u8, 0u8);
    for ((i, w), g) in (0u8..).zip(weights).zip(frame.gyro_rad_s.iter()) {
        if w == 0.0 {
            continue;
        }
        weighed |= 1u8.checked_shl(u32::from(i)).unwrap_or(0);
        (count, only) = (count.saturating_add(1), i);
        rate = Some(match rate {
            None => g.map(|x| w * x),
            Some(r) => [r[0] + w * g[0], r[1] + w * g[1], r[2] + w * g[2]],
        });
    }
    match rate {
        Some(r) if weighed & !good == 0 => (r, if count == 1 { only } else { GYRO_BLEND }),
        _ => (frame.gyro_rad_s.get(fallback).copied().unwrap_or_default(), u8::try_from(fallback).unwrap_or(u8::MAX)),
    }
}

/// Whether every innovation lies inside its channel's gate.
fn inside_gate(r: &[f32; MEASUREMENTS]) -> bool {
    r.iter().zip(INNOVATION_GATE).all(|(r, g)| r.abs() <= g)
}

/// Whether every component of an estimate is finite and within `ESTIMATE_BOUND`.
fn bounded(x: &[f32; MAX_STATES]) -> bool {
    x.iter().all(|v| v.abs() <= ESTIMATE_BOUND)
}

impl<'a> Controller<'a> {
    /// A controller over a validated table, at its first schedule segment.
    pub fn new(table: Table<'a>) -> Result<Self, TableError> {
        let rate_hz = table.header.rate_hz;
        // The loader refuses a rate outside 1 Hz to 10 kHz; rounded to the microsecond, through
        // u32 (one VCVT on the M4F; LLVM's f32 -> u64 sequence broke the Thumb assembler: "out of
        // range pc-relative fixup value").
        let period_us = u64::from(((1e6 / rate_hz + 0.5) as u32).max(1));
        let telemetry = Telemetry { tables_crc: table.crc, gyro: u8::MAX, ..Telemetry::default() };
        Ok(Self {
            schedule: Schedule::new(&table)?,
            monitor: Monitor::new(period_us, table.header.gyros),
            modes: Modes::new(rate_hz),
            planes: [PlaneState::default(); PLANES],
            gated: [0; PLANES],
            clock_us: None,
            period_us,
            dt: 1.0 / rate_hz,
            ticks: 0,
            command: ActuatorCommand::default(),
            telemetry,
            table,
        })
    }

    /// The record of the last tick.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// The time one period after the last tick (0 before the first).
    fn next_time_us(&self) -> u64 {
        self.clock_us.map_or(0, |t| t.saturating_add(self.period_us))
    }

    /// One tick on a frame.
    pub fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        let timing = self.monitor.timeline(frame);
        let time_us = if timing.on_timeline { frame.time_us } else { self.next_time_us() };
        let mut out = self.run(timing.on_timeline.then_some(frame), timing.faults, time_us);
        // The command answers its frame.
        out.sequence = frame.sequence;
        out.time_us = frame.time_us;
        self.telemetry.sequence = frame.sequence;
        self.count_frame(out.faults);
        self.command = out;
        out
    }

    /// One tick with no frame: none came within the deadline (`NO_FRAME`). The tick runs on the
    /// controller's own clock, one period after the last.
    pub fn missed(&mut self) -> ActuatorCommand {
        self.telemetry.health.missed = self.telemetry.health.missed.wrapping_add(1);
        let mut out = self.run(None, fault::NO_FRAME, self.next_time_us());
        out.sequence = self.command.sequence.wrapping_add(1);
        self.telemetry.sequence = out.sequence;
        self.command = out;
        out
    }

    /// Counts a frame that was not measured with.
    fn count_frame(&mut self, faults: u32) {
        if self.telemetry.gyro == u8::MAX || faults & (fault::STALE | fault::TIME_JUMP) != 0 {
            self.telemetry.health.bad_frames = self.telemetry.health.bad_frames.wrapping_add(1);
        }
    }

    /// The tick's sequence for `frame` (none: refused by the timeline, or missing) at `time_us`.
    fn run(&mut self, frame: Option<&SensorFrame>, faults: u32, time_us: u64) -> ActuatorCommand {
        self.clock_us = Some(time_us);
        self.ticks = self.ticks.wrapping_add(1);
        let t = time_us as f32 * 1e-6;
        self.telemetry.gyro = u8::MAX;
        let mut out = ActuatorCommand { time_us, faults, ..self.command };
        let applied = match self.schedule.at(&self.table, t) {
            Ok(place) => self.control(frame, &place, &mut out.faults),
            // A validated table's records are always there; if one were not, hold.
            Err(_) => {
                out.faults |= fault::OUT_OF_SCHEDULE;
                self.planes.map(|p| p.u)
            }
        };
        out.mode = match self.modes.mode() {
            Mode::Nominal if self.monitor.failed != 0 => Mode::Degraded,
            mode => mode,
        };
        let mask = self.table.limits.engines;
        for (e, g) in out.gimbal_rad.iter_mut().enumerate() {
            *g = if mask & (1 << e) != 0 { applied } else { [0.0; 2] };
        }
        self.record(&out);
        out
    }

    /// The laws of both planes at `place`; returns the commands applied.
    fn control(&mut self, frame: Option<&SensorFrame>, place: &Place, faults: &mut u32) -> [f32; PLANES] {
        let (n, sections) = (usize::from(self.table.header.states), usize::from(self.table.header.sections));
        let (lo, hi) = (self.schedule.lo, self.schedule.hi);
        let between = |p: usize| Between { lo: lo.plane(p), hi: hi.plane(p), f: place.fraction, n, sections };
        // The estimator's rates, for the vote when two gyros disagree (computed only then).
        let planes = &self.planes;
        let predicted = || {
            let mut rates = [0.0; PLANES];
            for (p, (slot, state)) in rates.iter_mut().zip(planes.iter()).enumerate() {
                let b = between(p);
                let rate = |y: [f32; MEASUREMENTS]| y.get(1).copied().unwrap_or(0.0);
                *slot = rate(b.y_ref()) + rate(b.predict(&state.x, state.u - b.u_ref()));
            }
            rates
        };
        let sensing = frame.map_or(Sensing { faults: 0, gyro: None, good: 0 }, |f| self.monitor.sensors(f, predicted));
        *faults |= sensing.faults;
        let measured = match (frame, sensing.gyro) {
            (Some(f), Some(g)) => {
                let half = 0.5 * (place.elevation_rad - core::f32::consts::FRAC_PI_2);
                let error = attitude_error([math::cos(half), 0.0, math::sin(half), 0.0], f.attitude);
                let weights = mixed(lo.gyro_weights(), hi.gyro_weights(), place.fraction);
                let (rate, gyro) = measured_rate(f, weights, sensing.good, g);
                self.telemetry.gyro = gyro;
                Some([[error[1], rate[1]], [error[2], rate[2]]])
            }
            _ => None,
        };
        self.telemetry.fraction = place.fraction;
        if !place.valid {
            *faults |= fault::OUT_OF_SCHEDULE;
        }
        let law = self.modes.next(measured.is_some(), place.valid);
        let limits = self.table.limits;
        let step_max = limits.gimbal_rate_rad_s * self.dt;
        let mut applied = [0.0; PLANES];
        let mut diverged = false;
        let mut doubtful = false;
        for (p, ((state, gated), u_p)) in
            self.planes.iter_mut().zip(self.gated.iter_mut()).zip(applied.iter_mut()).enumerate()
        {
            let b = between(p);
            let u_ref = b.u_ref();
            let previous = state.u;
            // Every mode's command moves at most the rate limit a tick, within the position limit.
            let limited = |target: f32| {
                limit(limit(target, previous - step_max, previous + step_max), -limits.gimbal_rad, limits.gimbal_rad)
            };
            let plane_measured = measured.and_then(|m| m.get(p).copied());
            let x = state.x;
            let (u, y, innovation) = match (law, plane_measured) {
                (Law::Closed, Some(m)) => {
                    let y = b.filter(state, m);
                    let u = limited(b.regulate(&x));
                    let r = b.innovation(&x, y, u - u_ref);
                    let pass = inside_gate(&r);
                    *gated = if pass { 0 } else { gated.saturating_add(1) };
                    if !pass {
                        *faults |= fault::INNOVATION;
                    }
                    b.update(state, pass.then_some(r), u - u_ref);
                    (u, y, r)
                }
                (Law::Closed | Law::Predict, _) => {
                    let u = limited(b.regulate(&x));
                    b.update(state, None, u - u_ref);
                    (u, [0.0; MEASUREMENTS], [0.0; MEASUREMENTS])
                }
                (Law::Safe { measure: true }, Some(m)) => {
                    // The estimator converges on every measurement; one beyond the gate delays
                    // the recovery.
                    let u = limited(u_ref);
                    let y = b.filter(state, m);
                    let r = b.innovation(&x, y, u - u_ref);
                    if !inside_gate(&r) {
                        *faults |= fault::INNOVATION;
                        doubtful = true;
                    }
                    b.update(state, Some(r), u - u_ref);
                    (u, y, r)
                }
                (Law::Safe { .. }, _) => {
                    state.reset();
                    (limited(u_ref), [0.0; MEASUREMENTS], [0.0; MEASUREMENTS])
                }
            };
            if let (Some(y_slot), Some(r_slot)) =
                (self.telemetry.measured.get_mut(p), self.telemetry.innovation.get_mut(p))
            {
                *y_slot = y;
                *r_slot = innovation;
            }
            if u.is_finite() && bounded(&state.x) && *gated < GATE_TICKS {
                state.u = u;
            } else {
                state.reset();
                *gated = 0;
                diverged = true;
            }
            *u_p = state.u;
        }
        if doubtful {
            self.modes.doubt();
        }
        if diverged {
            *faults |= fault::DIVERGED;
            self.telemetry.health.resets = self.telemetry.health.resets.wrapping_add(1);
            self.modes.diverged(self.ticks);
        }
        if self.modes.latched() {
            *faults |= fault::LATCHED;
        }
        applied
    }

    /// The telemetry of the tick that commanded `out`.
    fn record(&mut self, out: &ActuatorCommand) {
        let t = &mut self.telemetry;
        t.sequence = out.sequence;
        t.time_us = out.time_us;
        t.mode = out.mode;
        t.faults = out.faults;
        t.segment = u16::try_from(self.schedule.segment()).unwrap_or(u16::MAX);
        t.health.ticks = t.health.ticks.wrapping_add(1);
        t.health.gyros_failed = self.monitor.failed;
        for (c, p) in t.command_rad.iter_mut().zip(self.planes.iter()) {
            *c = p.u;
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::filter::Coefficients;
    use crate::msg::valid;
    use crate::table::{Contents, FIRST_GYRO, Limits, PlaneGains, Point, ProgramPoint, write};
    use std::vec;
    use std::vec::Vec;

    const LIMITS: Limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 1 };
    /// The rate limit a tick at 100 Hz, with room for rounding.
    const STEP: f32 = 0.003 + 1e-6;

    /// A one-state table valid from 0 to 100 s: `x+ = a x + l (y_rate - x)`, command
    /// `u_ref - k x`. With l = 0 the command is `u_ref` (x = 0 forever).
    fn table(u_ref: f32, a: f32, l: f32, k: f32, gyros: u8) -> Vec<u8> {
        blended_table(u_ref, a, l, k, gyros, FIRST_GYRO)
    }

    /// `table` measuring the rate with the blend `gyro_weights` at both points.
    fn blended_table(u_ref: f32, a: f32, l: f32, k: f32, gyros: u8, gyro_weights: [f32; 4]) -> Vec<u8> {
        let g = PlaneGains {
            a: [a].into_iter().collect(),
            b: [0.0].into_iter().collect(),
            c: [0.0, 1.0].into_iter().collect(),
            d: [0.0, 0.0],
            k: [k].into_iter().collect(),
            l: [0.0, l].into_iter().collect(),
            filters: [[Coefficients::IDENTITY].into_iter().collect(), [Coefficients::IDENTITY].into_iter().collect()],
            y_ref: [0.0, 0.0],
            u_ref,
        };
        let points = [0.0f32, 100.0].map(|t| Point { time_s: t, gyro_weights, planes: [g.clone(), g.clone()] });
        let program = [
            ProgramPoint { time_s: 0.0, elevation_rad: core::f32::consts::FRAC_PI_2 },
            ProgramPoint { time_s: 100.0, elevation_rad: core::f32::consts::FRAC_PI_2 },
        ];
        let contents = Contents {
            vehicle: "t",
            rate_hz: 100.0,
            valid_s: [0.0, 100.0],
            gyros,
            limits: LIMITS,
            program: &program,
            points: &points,
        };
        let mut out = vec![0u8; 8192];
        let n = write(&contents, &mut out).unwrap();
        out.truncate(n);
        out
    }

    fn constant_table(u_ref: f32) -> Vec<u8> {
        table(u_ref, 0.5, 0.0, 1.0, 1)
    }

    fn frame(k: u32) -> SensorFrame {
        SensorFrame {
            sequence: k,
            time_us: u64::from(k) * 10_000,
            attitude: [1.0, 0.0, 0.0, 0.0],
            valid: valid::INS | valid::GYRO0,
            ..SensorFrame::default()
        }
    }

    /// Frame k with gyro 0 reading `rate_rad_s` in pitch and yaw.
    fn frame_with_rate(k: u32, rate_rad_s: f32) -> SensorFrame {
        let mut f = frame(k);
        f.gyro_rad_s[0] = [0.0, rate_rad_s, rate_rad_s];
        f
    }

    /// The commands of a run never move faster than the rate limit, never leave the position
    /// limit and are never NaN.
    fn assert_continuous(commands: &[ActuatorCommand]) {
        for w in commands.windows(2) {
            for (a, b) in w[0].gimbal_rad.iter().flatten().zip(w[1].gimbal_rad.iter().flatten()) {
                assert!(b.is_finite() && b.abs() <= LIMITS.gimbal_rad + 1e-7, "{b}");
                assert!((b - a).abs() <= STEP, "{a} -> {b} at frame {}", w[1].sequence);
            }
        }
    }

    #[test]
    fn limits_and_fault_transitions() {
        let bytes = constant_table(0.5);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        // The rate limit (0.3 rad/s, 0.003 rad per tick) ramps toward u_ref, the position limit
        // (0.1 rad) stops it; only engine 0 is commanded.
        let mut k = 0;
        let mut last = 0.0;
        for _ in 0..40 {
            let cmd = c.tick(&frame(k));
            k += 1;
            assert_eq!((cmd.mode, cmd.faults), (Mode::Nominal, 0));
            let u = cmd.gimbal_rad[0][0];
            assert!(u - last <= STEP && u <= 0.1, "{u}");
            assert_eq!(cmd.gimbal_rad[0][1], u);
            assert_eq!(cmd.gimbal_rad[1], [0.0, 0.0]);
            last = u;
        }
        assert!((last - 0.1).abs() < 1e-6);
        // A NaN in the only gyro: not measured with, flown on the prediction (degraded).
        let mut bad = frame(k);
        bad.gyro_rad_s[0][1] = f32::NAN;
        let cmd = c.tick(&bad);
        k += 1;
        assert_eq!((cmd.mode, cmd.faults), (Mode::Degraded, fault::NOT_FINITE | fault::SENSOR_MISSING));
        // A missing INS, a skipped sequence number, a repeated time: each its own bit.
        let mut missing = frame(k);
        missing.valid = valid::GYRO0;
        assert_eq!(c.tick(&missing).faults, fault::SENSOR_MISSING);
        k += 1;
        // The frame after a lost one is flown, the gap reported.
        let after_gap = c.tick(&frame(k + 1));
        assert_eq!((after_gap.mode, after_gap.faults), (Mode::Nominal, fault::SEQUENCE_GAP));
        let mut stale = frame(k + 2);
        stale.time_us = frame(k + 1).time_us;
        assert_eq!(c.tick(&stale).faults, fault::STALE);
        assert_eq!(c.telemetry().health.bad_frames, 3);
    }

    /// Frames stop: the prediction flies for COAST_S, then the command ramps at the rate limit
    /// to the reference flight's; when frames return, 25 good ones in a row close the loop, and
    /// one bad frame among them restarts the count.
    #[test]
    fn an_outage_coasts_then_ramps_to_the_reference_and_recovers_with_hysteresis() {
        // x tracks the rate deviation: with 0.08 rad/s measured, x = 0.08 / 1.5 and the command
        // u_ref - 1.2 x = 0.02 - 0.064 = -0.044.
        let bytes = table(0.02, 0.5, 1.0, 1.2, 1);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let with_rate = |k: u32| frame_with_rate(k, 0.08);
        let mut commands: Vec<ActuatorCommand> = (0..60).map(|k| c.tick(&with_rate(k))).collect();
        let held = commands.last().unwrap().gimbal_rad[0][0];
        assert!((held + 0.044).abs() < 1e-5, "{held}");
        for i in 0..25 {
            let cmd = c.missed();
            assert_eq!((cmd.mode, cmd.faults, cmd.sequence), (Mode::Degraded, fault::NO_FRAME, 60 + i));
            commands.push(cmd);
        }
        // Prediction alone: x decays by a = 0.5 a tick, the command returns toward u_ref.
        assert!(commands.last().unwrap().gimbal_rad[0][0] > held);
        for _ in 0..30 {
            let cmd = c.missed();
            assert_eq!(cmd.mode, Mode::Safe);
            commands.push(cmd);
        }
        assert!((commands.last().unwrap().gimbal_rad[0][0] - 0.02).abs() < 1e-6, "ramped to u_ref");
        assert_eq!(c.telemetry().health.missed, 55);
        // Frames return (the sequence and time carry on from the clock).
        let mut k = 115;
        for _ in 0..10 {
            commands.push(c.tick(&with_rate(k)));
            k += 1;
        }
        assert!(commands.last().unwrap().mode == Mode::Safe);
        let mut bad = with_rate(k);
        bad.valid = 0;
        commands.push(c.tick(&bad));
        k += 1;
        for i in 0..25 {
            let cmd = c.tick(&with_rate(k));
            k += 1;
            assert_eq!(cmd.mode, if i < 24 { Mode::Safe } else { Mode::Nominal }, "good frame {i}");
            commands.push(cmd);
        }
        for _ in 0..30 {
            commands.push(c.tick(&with_rate(k)));
            k += 1;
        }
        assert!((commands.last().unwrap().gimbal_rad[0][0] + 0.044).abs() < 1e-5);
        assert_continuous(&commands);
    }

    /// One frame 1000 s ahead is a time jump: refused with its bit, flown on the prediction, and
    /// the next frame on the timeline flies on the same segment. A new timeline (a plant
    /// restarted at another time) is taken after `RESYNC_AFTER_FRAMES` frames that agree on it,
    /// and the schedule follows it back in time.
    #[test]
    fn a_time_jump_is_refused_and_a_new_timeline_taken_after_agreeing_frames() {
        let bytes = constant_table(0.05);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        for k in 0..30 {
            assert_eq!(c.tick(&frame(k)).faults, 0);
        }
        let held = c.tick(&frame(30));
        let mut jump = frame(31);
        jump.time_us += 1_000_000_000;
        let cmd = c.tick(&jump);
        assert_eq!((cmd.mode, cmd.faults, cmd.gimbal_rad), (Mode::Degraded, fault::TIME_JUMP, held.gimbal_rad));
        assert_eq!(c.telemetry().time_us, 310_000, "the tick ran on the controller's clock");
        // The next frame is one gap after the last on the timeline: flown (the gap reported).
        let after = c.tick(&frame(32));
        assert_eq!((after.mode, after.faults), (Mode::Nominal, fault::SEQUENCE_GAP));
        assert_eq!(c.tick(&frame(33)).faults, 0);
        assert_eq!(c.telemetry().segment, 0);
        // Half a period off is still on time; more is a jump.
        let mut late = frame(34);
        late.time_us += 5_000;
        assert_eq!(c.tick(&late).faults, 0);
        let mut later = frame(35);
        later.time_us += 5_000 + 5_001;
        assert_eq!(c.tick(&later).faults, fault::TIME_JUMP);
        // A restarted plant: time starts again at 50 ms, the sequence goes on. Refused until
        // RESYNC_AFTER_FRAMES frames agree, then flown.
        let restarted = |i: u32| SensorFrame { time_us: 50_000 + u64::from(i) * 10_000, ..frame(36 + i) };
        for i in 0..RESYNC_AFTER_FRAMES {
            assert_ne!(c.tick(&restarted(i)).faults & fault::STALE, 0, "frame {i} of the new timeline");
        }
        let cmd = c.tick(&restarted(RESYNC_AFTER_FRAMES));
        assert_eq!((cmd.mode, cmd.faults), (Mode::Nominal, 0));
        assert!((c.telemetry().fraction - 0.0015).abs() < 1e-6, "{}", c.telemetry().fraction);
    }

    /// A long gap (200 frames lost, beyond MAX_GAP_FRAMES) is a time jump: the frames after it
    /// are refused and flown on the prediction, then the safe command, until RESYNC_AFTER_FRAMES
    /// agree on the timeline; then the loop closes again after the recovery, the command
    /// continuous throughout.
    #[test]
    fn a_long_gap_is_a_time_jump_until_the_timeline_is_taken_again() {
        let bytes = table(0.02, 0.5, 1.0, 1.2, 1);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let mut commands: Vec<ActuatorCommand> = (0..50).map(|k| c.tick(&frame(k))).collect();
        for k in 250..250 + RESYNC_AFTER_FRAMES {
            let cmd = c.tick(&frame(k));
            assert_eq!(
                cmd.faults & (fault::TIME_JUMP | fault::SEQUENCE_GAP),
                fault::TIME_JUMP | fault::SEQUENCE_GAP,
                "frame {k}"
            );
            assert_eq!(cmd.mode, Mode::Degraded, "frame {k}: on the prediction");
            commands.push(cmd);
        }
        let after: Vec<ActuatorCommand> = (260..300).map(|k| c.tick(&frame(k))).collect();
        assert_eq!(after[0].faults, 0, "the timeline is taken again");
        assert_eq!(after[0].mode, Mode::Nominal, "the prediction lasted less than COAST_S: the loop closes at once");
        commands.extend(after);
        assert_continuous(&commands);
    }

    /// Outside the tables' valid times (0 to 100 s) the controller says so and flies the safe
    /// command; back inside, it recovers.
    #[test]
    fn outside_the_valid_times_is_out_of_schedule() {
        let bytes = table(0.02, 0.5, 1.0, 1.2, 1);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let at = |k: u32, t0: u64| SensorFrame { time_us: t0 + u64::from(k) * 10_000, ..frame(k) };
        let beyond = 100_500_000;
        let commands: Vec<ActuatorCommand> = (0..20).map(|k| c.tick(&at(k, beyond))).collect();
        assert!(commands.iter().all(|c| c.mode == Mode::Safe && c.faults == fault::OUT_OF_SCHEDULE));
        assert!((commands[19].gimbal_rad[0][0] - 0.02).abs() < 1e-6, "the reference command, ramped");
        assert_continuous(&commands);
        let inside = 99_000_000;
        let back: Vec<ActuatorCommand> = (20..70).map(|k| c.tick(&at(k - 20 + 30, inside))).collect();
        assert!(back.iter().any(|c| c.mode == Mode::Nominal));
    }

    /// An estimator that grows without bound (A = 1e20) is reset before it overflows and the safe
    /// command flies; the third divergence within 10 s latches Safe.
    #[test]
    fn repeated_divergence_resets_then_latches() {
        let bytes = table(0.05, 1e20, 1.0, 0.0, 1);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let with_rate = |k: u32| frame_with_rate(k, 0.01);
        let commands: Vec<ActuatorCommand> = (0..200).map(|k| c.tick(&with_rate(k))).collect();
        assert_continuous(&commands);
        let diverged: Vec<usize> =
            commands.iter().enumerate().filter(|(_, c)| c.faults & fault::DIVERGED != 0).map(|(i, _)| i).collect();
        // The estimate leaves its bounds on the second tick after each reset, while the safe law
        // lets it converge too; the third time latches Safe, which runs no estimator.
        assert_eq!(diverged, [1, 3, 5]);
        let last = commands.last().unwrap();
        assert_eq!((last.mode, last.faults & fault::LATCHED), (Mode::Safe, fault::LATCHED));
        assert_eq!(c.telemetry().health.resets, RESETS_TO_LATCH as u32);
    }

    /// A rate far from what the estimator predicts is gated (not measured with); gated ticks in
    /// a row are a divergence.
    #[test]
    fn the_innovation_gate_refuses_outliers_and_persistent_ones_diverge() {
        let bytes = table(0.0, 0.5, 1.0, 0.0, 1);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        for k in 0..10 {
            assert_eq!(c.tick(&frame(k)).faults, 0);
        }
        let spike = |k: u32| {
            let mut f = frame(k);
            f.gyro_rad_s[0][1] = 2.0 * INNOVATION_GATE[1];
            f
        };
        assert_eq!(c.tick(&spike(10)).faults, fault::INNOVATION);
        assert_eq!(c.tick(&frame(11)).faults, 0, "one outlier costs one measurement");
        let faults: Vec<u32> = (12..12 + GATE_TICKS).map(|k| c.tick(&spike(k)).faults).collect();
        assert!(faults[..GATE_TICKS as usize - 1].iter().all(|&f| f == fault::INNOVATION), "{faults:?}");
        assert_eq!(faults[GATE_TICKS as usize - 1], fault::INNOVATION | fault::DIVERGED);
    }

    /// Gyro 0 reads NaN from frame 20: the tick measures with gyro 1 at once (reporting the
    /// NaN), fails gyro 0 after FAIL_SCORE frames and flies on, degraded, tracking gyro 1.
    #[test]
    fn a_failed_gyro_degrades_and_control_continues_on_the_other() {
        let bytes = table(0.0, 0.5, 1.0, 1.0, 0b11);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let two = |k: u32| {
            let mut f = frame(k);
            f.valid |= valid::GYRO0 << 1;
            f.gyro_rad_s[0] = [0.0, 0.03, 0.03];
            f.gyro_rad_s[1] = [0.0, 0.03, 0.03];
            if k >= 20 {
                f.gyro_rad_s[0][1] = f32::NAN;
            }
            f
        };
        let commands: Vec<ActuatorCommand> = (0..100).map(|k| c.tick(&two(k))).collect();
        assert_eq!((commands[19].mode, commands[19].faults, c.telemetry().gyro), (Mode::Nominal, 0, 1));
        assert_eq!((commands[20].mode, commands[20].faults), (Mode::Nominal, fault::NOT_FINITE));
        let failed = 20 + crate::health::FAIL_SCORE as usize - 1;
        assert_eq!(commands[failed].faults & fault::GYRO_FAILED, fault::GYRO_FAILED);
        assert_eq!((commands[99].mode, c.telemetry().health.gyros_failed), (Mode::Degraded, 0b01));
        assert!((commands[99].gimbal_rad[0][0] + 0.02).abs() < 1e-5, "{}", commands[99].gimbal_rad[0][0]);
        assert_continuous(&commands);
    }

    /// Tables that blend two gyros measure with the blend while both are good, and with the
    /// good one alone from the frame the other reads NaN.
    #[test]
    fn a_blend_of_gyros_is_measured_while_each_is_good_and_degrades_to_one() {
        let bytes = blended_table(0.0, 0.5, 1.0, 1.0, 0b11, [0.25, 0.75, 0.0, 0.0]);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let (fwd, aft) = (0.004f32, 0.012f32);
        for k in 0..30 {
            let mut f = frame(k);
            f.valid |= valid::GYRO0 << 1;
            f.gyro_rad_s[0] = [0.0, fwd, -fwd];
            f.gyro_rad_s[1] = [0.0, if k >= 20 { f32::NAN } else { aft }, -aft];
            c.tick(&f);
            let t = *c.telemetry();
            let (want, gyro) = if k >= 20 { (fwd, 0) } else { (0.25 * fwd + 0.75 * aft, GYRO_BLEND) };
            assert_eq!((t.measured[0][1], t.gyro), (want, gyro), "frame {k}");
            if k < 20 {
                assert_eq!(t.measured[1][1], -want, "frame {k}");
            }
        }
    }

    #[test]
    fn telemetry_reports_each_tick() {
        let bytes = constant_table(0.05);
        let table = Table::load(&bytes).unwrap();
        let crc = table.crc;
        let mut c = Controller::new(table).unwrap();
        for k in 0..5 {
            let cmd = c.tick(&frame(k));
            let t = *c.telemetry();
            assert_eq!((t.sequence, t.time_us, t.mode, t.faults), (k, cmd.time_us, Mode::Nominal, 0));
            assert_eq!(t.command_rad, [cmd.gimbal_rad[0][0], cmd.gimbal_rad[0][1]]);
            assert_eq!((t.tables_crc, t.gyro), (crc, 0));
            // Points at 0 and 100 s: the fraction is the time over 100 s.
            assert_eq!(t.segment, 0);
            assert!((t.fraction - k as f32 * 0.01 / 100.0).abs() < 1e-7, "{}", t.fraction);
            assert_eq!(t.measured, [[0.0; 2]; 2]);
        }
        let mut bad = frame(5);
        bad.valid = 0;
        c.tick(&bad);
        c.missed();
        let health = c.telemetry().health;
        assert_eq!((health.ticks, health.bad_frames, health.resets, health.missed), (7, 1, 0, 1));
        let mut buf = [0u8; crate::frame::MAX_PAYLOAD];
        assert!(postcard::to_slice(c.telemetry(), &mut buf).is_ok(), "a record fits a frame");
    }

    #[test]
    fn out_of_range_frames_are_refused() {
        let bytes = constant_table(0.0);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        let mut f = frame(0);
        f.attitude = [0.5, 0.0, 0.0, 0.0];
        assert_eq!(c.tick(&f).faults, fault::OUT_OF_RANGE);
        let mut f = frame(1);
        f.gyro_rad_s[0][2] = -1.01 * MAX_RATE_RAD_S;
        assert_eq!(c.tick(&f).faults, fault::OUT_OF_RANGE | fault::SENSOR_MISSING);
        let mut f = frame(2);
        f.gyro_rad_s[0][2] = 0.09;
        assert_eq!(c.tick(&f).faults, 0);
    }

    #[test]
    fn attitude_error_of_a_small_pitch_rotation() {
        // The body pitched 0.01 rad beyond a reference at -0.3 rad about y.
        let q = |a: f32| [math::cos(a / 2.0), 0.0, math::sin(a / 2.0), 0.0];
        let e = attitude_error(q(-0.3), q(-0.29));
        assert!((e[1] - 0.01).abs() < 1e-6 && e[0].abs() < 1e-7 && e[2].abs() < 1e-7, "{e:?}");
        assert_eq!(attitude_error(q(0.2), q(0.2)), [0.0, 0.0, 0.0]);
    }
}
