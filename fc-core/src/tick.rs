//! The control tick: from a sensor frame to a gimbal command, with the loaded tables.
//!
//! In a fixed order: validate the frame (stale or repeated time, sequence gap, NaN or infinite
//! values, out of range, missing INS or first rate gyro) -> scheduling variable (flight time) -> the two
//! bracketing schedule points (decoded from the table when the segment changes) and the
//! interpolation fraction -> per plane: attitude error against the program and rate, minus the
//! reference flight's values, through the biquad cascades (coefficients interpolated, state
//! kept) -> LQR command on the predicted state plus the reference command -> position and rate
//! limits -> Kalman predictor update with the applied command (its anti-windup) -> command.
//!
//! Degraded modes are explicit: a bad frame holds the last command (`Mode::Degraded`, the fault
//! bits say why); after `SAFE_AFTER_BAD_TICKS` bad frames in a row the gimbals go to zero
//! (`Mode::Safe`) until a good frame arrives. An estimate that becomes non-finite is reset and
//! its command held (`fault::DIVERGED`), so no command is ever NaN. Matrices are interpolated elementwise inside the
//! products, so no interpolated copy is stored; the work scales with the table's dimensions.

use crate::filter::{Coefficients, State};
use crate::math;
use crate::msg::{ActuatorCommand, MAX_ENGINES, Mode, SensorFrame, Telemetry, valid};
use crate::table::{MAX_SECTIONS, MAX_STATES, MEASUREMENTS, PLANES, ProgramPoint, Table, TableError};
use crate::view::{PlaneView, PointView, floats};

/// Fault bits of `ActuatorCommand::faults`.
pub mod fault {
    /// A value in the frame is NaN or infinite.
    pub const NOT_FINITE: u32 = 1;
    /// The INS or the first rate gyro is flagged invalid.
    pub const SENSOR_MISSING: u32 = 1 << 1;
    /// The sequence number skipped: frames were lost before this one. Reported, not refused: a
    /// frame on the timeline after a gap is flown, so a gap costs only the frames lost.
    pub const SEQUENCE_GAP: u32 = 1 << 2;
    /// The frame's time does not advance.
    pub const STALE: u32 = 1 << 3;
    /// The INS quaternion is far from unit length, or a body rate beyond `MAX_RATE_RAD_S`.
    pub const OUT_OF_RANGE: u32 = 1 << 4;
    /// A plane's estimate became non-finite: its estimator and filters were reset, the command
    /// held.
    pub const DIVERGED: u32 = 1 << 5;
    /// The frame's time is not where its sequence number puts it on the timeline (one controller
    /// period a frame, within half a period), or the sequence jumped more than `MAX_GAP_FRAMES`.
    pub const TIME_JUMP: u32 = 1 << 6;
}

/// The longest run of lost frames after which the timeline still continues (1 s at 100 Hz);
/// beyond it a frame is a time jump until the timeline is re-established.
pub const MAX_GAP_FRAMES: u32 = 100;

/// Frames in a row, each one period after the one before, that establish a new timeline after
/// a time jump (a restarted plant, a clock step): the frames until then are refused, the next
/// one is flown.
pub const RESYNC_AFTER_FRAMES: u32 = 10;

/// The largest body rate a frame may report, rad/s (570 deg/s: a rate gyro's full scale, far
/// beyond any launcher's motion).
pub const MAX_RATE_RAD_S: f32 = 10.0;

/// The INS quaternion's squared norm must lie in this range (norm 0.9 to 1.1).
const QUATERNION_NORM_SQ: (f32, f32) = (0.81, 1.21);

/// Consecutive bad frames after which the gimbals go to their safe (zero) position.
pub const SAFE_AFTER_BAD_TICKS: u32 = 10;

/// One plane's controller state.
#[derive(Debug, Clone, Copy, Default)]
struct PlaneState {
    /// Predicted design-model state.
    x: [f32; MAX_STATES],
    filters: [[State; MAX_SECTIONS]; MEASUREMENTS],
    /// Last applied command (absolute), rad.
    u: f32,
}

/// The controller running a table.
#[derive(Debug, Clone)]
pub struct Controller<'a> {
    table: Table<'a>,
    /// Index i of the bracketing points [i, i + 1] held in `lo`, `hi`.
    segment: usize,
    lo: PointView<'a>,
    hi: PointView<'a>,
    program_segment: usize,
    program: [ProgramPoint; 2],
    planes: [PlaneState; PLANES],
    /// The last frame on the timeline (sequence, time): the one later frames are judged against.
    last: Option<(u32, u64)>,
    /// Frames off the timeline that agree among themselves: the last one and how many in a row.
    candidate: Option<(u32, u64, u32)>,
    /// The controller period, us.
    period_us: u64,
    bad_ticks: u32,
    command: ActuatorCommand,
    telemetry: Telemetry,
}

// The telemetry record's arrays are per plane and per channel.
const _: () = assert!(PLANES == 2 && MEASUREMENTS == 2);

/// `a + f (b - a)`.
fn mix(a: f32, b: f32, f: f32) -> f32 {
    a + f * (b - a)
}

/// `x` limited to `[lo, hi]` as `f32::clamp` does, without its panic when `lo > hi` (then `hi`).
fn limit(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi { hi } else { x }
}

/// Whether segment `i` of `n` points, from `t_lo` to `t_hi`, holds `t` (the first and last
/// segments reach out to hold the times before and after the schedule).
fn holds(i: usize, n: usize, t_lo: f32, t_hi: f32, t: f32) -> bool {
    (i == 0 || t > t_lo) && (i.saturating_add(2) >= n || t <= t_hi)
}

/// The segment [i, i + 1] of a schedule of `n` ascending times that holds `t`: the first whose
/// end is not before `t`, clamped to the first and last segments. By bisection, so a jump
/// either way costs log2(n) reads, never a walk.
fn bracket(n: usize, t: f32, time_of: impl Fn(usize) -> Result<f32, TableError>) -> Result<usize, TableError> {
    let (mut lo, mut hi) = (0usize, n.saturating_sub(2));
    while lo < hi {
        let mid = lo.saturating_add(hi.saturating_sub(lo) / 2);
        if t <= time_of(mid.saturating_add(1))? {
            hi = mid;
        } else {
            lo = mid.saturating_add(1);
        }
    }
    Ok(lo)
}

/// The interpolated values of two rows read in place.
fn mixed<'r>(lo: &'r [u8], hi: &'r [u8], f: f32) -> impl Iterator<Item = f32> + 'r {
    floats(lo).zip(floats(hi)).map(move |(a, b)| mix(a, b, f))
}

/// Rotation-vector components (body axes) of `conj(r) * q`, both unit quaternions (w, x, y, z),
/// with nalgebra's no_std `UnitQuaternion` (its angle is `2 atan2(|v|, |w|)`, the shorter
/// rotation, accurate at the milliradian errors the tick acts on). Measured on the M4F: 120
/// instructions a tick more than the hand-written product (1.1 %), 96 B of flash.
fn attitude_error(r: [f32; 4], q: [f32; 4]) -> [f32; 3] {
    use nalgebra::{Quaternion, UnitQuaternion};
    let unit = |a: [f32; 4]| UnitQuaternion::new_unchecked(Quaternion::new(a[0], a[1], a[2], a[3]));
    // A product of f32 quaternions: floating point, it neither overflows nor panics.
    #[allow(clippy::arithmetic_side_effects)]
    let e = (unit(r).inverse() * unit(q)).scaled_axis();
    [e.x, e.y, e.z]
}

impl<'a> Controller<'a> {
    /// A controller over a validated table, at its first schedule segment.
    pub fn new(table: Table<'a>) -> Result<Self, TableError> {
        let lo = table.point_view(0)?;
        let hi = if table.points() > 1 { table.point_view(1)? } else { lo };
        let program = [table.program(0)?, if table.program_len() > 1 { table.program(1)? } else { table.program(0)? }];
        // The loader refuses a rate that is not positive and finite; rounded to the microsecond,
        // through u32 (one VCVT on the M4F; LLVM's f32 -> u64 sequence broke the Thumb assembler:
        // "out of range pc-relative fixup value").
        let period_us = u64::from(((1e6 / table.header.rate_hz + 0.5) as u32).max(1));
        Ok(Self {
            table,
            segment: 0,
            lo,
            hi,
            program_segment: 0,
            program,
            planes: [PlaneState::default(); PLANES],
            last: None,
            candidate: None,
            period_us,
            bad_ticks: 0,
            command: ActuatorCommand::default(),
            telemetry: Telemetry::default(),
        })
    }

    /// Moves the bracketing points to the segment that contains t (clamped at the ends), either
    /// way in time.
    fn schedule(&mut self, t: f32) -> Result<f32, TableError> {
        let (t_lo, t_hi) = (self.lo.time_s(), self.hi.time_s());
        let table = &self.table;
        let n = table.points();
        if !holds(self.segment, n, t_lo, t_hi, t) {
            self.segment = bracket(n, t, |i| Ok(table.point_view(i)?.time_s()))?;
            self.lo = table.point_view(self.segment)?;
            self.hi = table.point_view(self.segment.saturating_add(1).min(n.saturating_sub(1)))?;
        }
        let (t_lo, t_hi) = (self.lo.time_s(), self.hi.time_s());
        let span = t_hi - t_lo;
        Ok(if span > 0.0 { ((t - t_lo) / span).clamp(0.0, 1.0) } else { 0.0 })
    }

    /// The program's elevation at t (linear between entries, held at the ends).
    fn elevation(&mut self, t: f32) -> Result<f32, TableError> {
        let table = &self.table;
        let n = table.program_len();
        if !holds(self.program_segment, n, self.program[0].time_s, self.program[1].time_s, t) {
            let segment = bracket(n, t, |i| Ok(table.program(i)?.time_s))?;
            self.program_segment = segment;
            self.program =
                [table.program(segment)?, table.program(segment.saturating_add(1).min(n.saturating_sub(1)))?];
        }
        let [a, b] = self.program;
        let span = b.time_s - a.time_s;
        let f = if span > 0.0 { ((t - a.time_s) / span).clamp(0.0, 1.0) } else { 0.0 };
        Ok(mix(a.elevation_rad, b.elevation_rad, f))
    }

    /// Why the frame cannot be used (fault bits; 0 when it can).
    fn check(&self, frame: &SensorFrame) -> u32 {
        let mut faults = 0;
        let finite = frame.attitude.iter().chain(frame.gyro_rad_s[0].iter()).all(|v| v.is_finite());
        if !finite {
            faults |= fault::NOT_FINITE;
        }
        if frame.valid & valid::INS == 0 || frame.valid & valid::GYRO0 == 0 {
            faults |= fault::SENSOR_MISSING;
        }
        // Only the channels flagged valid are judged.
        let norm_sq: f32 = frame.attitude.iter().map(|v| v * v).sum();
        let bad_attitude =
            frame.valid & valid::INS != 0 && !(QUATERNION_NORM_SQ.0..=QUATERNION_NORM_SQ.1).contains(&norm_sq);
        let too_fast = frame.valid & valid::GYRO0 != 0 && frame.gyro_rad_s[0].iter().any(|w| w.abs() > MAX_RATE_RAD_S);
        if finite && (bad_attitude || too_fast) {
            faults |= fault::OUT_OF_RANGE;
        }
        if let Some((seq, time)) = self.last {
            let steps = frame.sequence.wrapping_sub(seq);
            if steps == 0 || frame.time_us <= time {
                faults |= fault::STALE;
            } else {
                if steps != 1 {
                    faults |= fault::SEQUENCE_GAP;
                }
                if steps > MAX_GAP_FRAMES || !self.on_time(frame.time_us, time, steps) {
                    faults |= fault::TIME_JUMP;
                }
            }
        }
        faults
    }

    /// Whether `time_us` lies `steps` periods after `since_us`, within half a period.
    fn on_time(&self, time_us: u64, since_us: u64, steps: u32) -> bool {
        let expected = since_us.saturating_add(u64::from(steps).saturating_mul(self.period_us));
        time_us.abs_diff(expected) <= self.period_us / 2
    }

    /// Keeps the timeline: a frame on it moves it on; frames off it (stale, or a time jump)
    /// leave it, unless `RESYNC_AFTER_FRAMES` of them in a row agree on a new one.
    fn follow_timeline(&mut self, frame: &SensorFrame, faults: u32) {
        if faults & (fault::STALE | fault::TIME_JUMP) == 0 {
            self.last = Some((frame.sequence, frame.time_us));
            self.candidate = None;
            return;
        }
        let run = match self.candidate {
            Some((seq, time, run))
                if frame.sequence == seq.wrapping_add(1)
                    && frame.time_us > time
                    && self.on_time(frame.time_us, time, 1) =>
            {
                run.saturating_add(1)
            }
            _ => 1,
        };
        self.candidate = Some((frame.sequence, frame.time_us, run));
        if run >= RESYNC_AFTER_FRAMES {
            self.last = Some((frame.sequence, frame.time_us));
            self.candidate = None;
        }
    }

    /// The record of the last tick.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// One tick.
    pub fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        let out = self.command_for(frame);
        let t = &mut self.telemetry;
        t.sequence = out.sequence;
        t.time_us = out.time_us;
        t.mode = out.mode;
        t.faults = out.faults;
        t.segment = u16::try_from(self.segment).unwrap_or(u16::MAX);
        t.health.ticks = t.health.ticks.wrapping_add(1);
        if out.faults & !(fault::DIVERGED | fault::SEQUENCE_GAP) != 0 {
            t.health.bad_frames = t.health.bad_frames.wrapping_add(1);
        }
        if out.faults & fault::DIVERGED != 0 {
            t.health.resets = t.health.resets.wrapping_add(1);
        }
        for (c, p) in t.command_rad.iter_mut().zip(self.planes.iter()) {
            *c = p.u;
        }
        out
    }

    fn command_for(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        let faults = self.check(frame);
        self.follow_timeline(frame, faults);
        let mut out = ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, ..self.command };
        out.faults = faults;
        // A gap alone is reported and the frame flown; every other fault refuses it.
        if faults & !fault::SEQUENCE_GAP != 0 {
            self.bad_ticks = self.bad_ticks.saturating_add(1);
            if self.bad_ticks >= SAFE_AFTER_BAD_TICKS {
                out.mode = Mode::Safe;
                out.gimbal_rad = [[0.0; 2]; MAX_ENGINES];
            } else {
                out.mode = Mode::Degraded;
            }
            self.command = out;
            return out;
        }
        self.bad_ticks = 0;
        match self.control(frame) {
            Ok((u, diverged)) => {
                out.mode = if diverged { Mode::Degraded } else { Mode::Nominal };
                if diverged {
                    out.faults |= fault::DIVERGED;
                }
                let mask = self.table.limits.engines;
                for (e, g) in out.gimbal_rad.iter_mut().enumerate() {
                    *g = if mask & (1 << e) != 0 { u } else { [0.0; 2] };
                }
            }
            Err(_) => out.mode = Mode::Safe,
        }
        self.command = out;
        out
    }

    /// The commands of both planes for a valid frame, and whether a plane diverged (its state is
    /// then reset and its last command held).
    fn control(&mut self, frame: &SensorFrame) -> Result<([f32; PLANES], bool), TableError> {
        let t = frame.time_us as f32 * 1e-6;
        let f = self.schedule(t)?;
        self.telemetry.fraction = f;
        let half = 0.5 * (self.elevation(t)? - core::f32::consts::FRAC_PI_2);
        let reference = [math::cos(half), 0.0, math::sin(half), 0.0];
        let error = attitude_error(reference, frame.attitude);
        let dt = 1.0 / self.table.header.rate_hz;
        let n = usize::from(self.table.header.states);
        let sections = usize::from(self.table.header.sections);
        let limits = self.table.limits;
        let mut u = [0.0; PLANES];
        let mut diverged = false;
        for (p, u_p) in u.iter_mut().enumerate() {
            let axis = p.saturating_add(1);
            let (lo, hi) = (self.lo.plane(p), self.hi.plane(p));
            let Some(state) = self.planes.get_mut(p) else { continue };
            let measured =
                [error.get(axis).copied().unwrap_or(0.0), frame.gyro_rad_s[0].get(axis).copied().unwrap_or(0.0)];
            let previous = state.u;
            let y = filtered(&lo, &hi, f, sections, state, measured);
            if let Some(slot) = self.telemetry.measured.get_mut(p) {
                *slot = y;
            }
            let command = step(&lo, &hi, f, n, state, y, dt, limits.gimbal_rad, limits.gimbal_rate_rad_s);
            if command.is_finite() && state.x.iter().all(|v| v.is_finite()) {
                *u_p = command;
            } else {
                *state = PlaneState { u: previous, ..PlaneState::default() };
                *u_p = previous;
                diverged = true;
            }
        }
        Ok((u, diverged))
    }
}

/// Deviations from the reference flight through each channel's cascade.
fn filtered(
    lo: &PlaneView,
    hi: &PlaneView,
    f: f32,
    sections: usize,
    state: &mut PlaneState,
    measured: [f32; MEASUREMENTS],
) -> [f32; MEASUREMENTS] {
    let mut y = [0.0; MEASUREMENTS];
    let references = mixed(lo.y_ref(), hi.y_ref(), f).zip(measured.iter());
    for (c, (y_c, (r, m))) in y.iter_mut().zip(references).enumerate() {
        let mut v = m - r;
        let Some(states) = state.filters.get_mut(c) else { continue };
        for (q, s) in states.iter_mut().enumerate().take(sections) {
            let (a, b) = (lo.section(c, q), hi.section(c, q));
            let q = Coefficients {
                b: [mix(a.b[0], b.b[0], f), mix(a.b[1], b.b[1], f), mix(a.b[2], b.b[2], f)],
                a: [mix(a.a[0], b.a[0], f), mix(a.a[1], b.a[1], f)],
            };
            v = s.step(&q, v);
        }
        *y_c = v;
    }
    y
}

/// The LQR command on the predicted state, limited, then the predictor update with it.
#[allow(clippy::too_many_arguments)]
fn step(
    lo: &PlaneView,
    hi: &PlaneView,
    f: f32,
    n: usize,
    state: &mut PlaneState,
    y: [f32; MEASUREMENTS],
    dt: f32,
    gimbal_rad: f32,
    rate_rad_s: f32,
) -> f32 {
    let x = state.x;
    let mut du = 0.0;
    for (k_j, xj) in mixed(lo.k(), hi.k(), f).zip(x.iter()) {
        du -= k_j * xj;
    }
    let u_ref = mix(lo.u_ref(), hi.u_ref(), f);
    let step_max = rate_rad_s * dt;
    let u = limit(limit(u_ref + du, state.u - step_max, state.u + step_max), -gimbal_rad, gimbal_rad);
    state.u = u;
    let du = u - u_ref;
    // Innovation y - C x - D du.
    let mut innovation = [0.0; MEASUREMENTS];
    let feedthrough = mixed(lo.d(), hi.d(), f).zip(y.iter());
    for (c, (r, (d_c, y_c))) in innovation.iter_mut().zip(feedthrough).enumerate() {
        let mut v = y_c - d_c * du;
        for (c_j, xj) in mixed(lo.c_row(c), hi.c_row(c), f).zip(x.iter()) {
            v -= c_j * xj;
        }
        *r = v;
    }
    let b = mixed(lo.b(), hi.b(), f);
    for ((i, slot), b_i) in state.x.iter_mut().enumerate().take(n).zip(b) {
        let mut v = b_i * du;
        for (a_ij, xj) in mixed(lo.a_row(i), hi.a_row(i), f).zip(x.iter()) {
            v += a_ij * xj;
        }
        for (l_ic, r) in mixed(lo.l_row(i), hi.l_row(i), f).zip(innovation.iter()) {
            v += l_ic * r;
        }
        *slot = v;
    }
    u
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::table::{Limits, PlaneGains, Point, write};
    use std::vec;
    use std::vec::Vec;

    /// A one-state table whose command is its reference `u_ref` (K x = 0 with x = 0 forever).
    fn constant_table(u_ref: f32) -> Vec<u8> {
        let g = PlaneGains {
            a: [0.5].into_iter().collect(),
            b: [0.0].into_iter().collect(),
            c: [0.0, 0.0].into_iter().collect(),
            d: [0.0, 0.0],
            k: [1.0].into_iter().collect(),
            l: [0.0, 0.0].into_iter().collect(),
            filters: [[Coefficients::IDENTITY].into_iter().collect(), [Coefficients::IDENTITY].into_iter().collect()],
            y_ref: [0.0, 0.0],
            u_ref,
        };
        let points = [0.0f32, 100.0].map(|t| Point { time_s: t, planes: [g.clone(), g.clone()] });
        let program = [ProgramPoint { time_s: 0.0, elevation_rad: core::f32::consts::FRAC_PI_2 }];
        let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 1 };
        let mut out = vec![0u8; 8192];
        let n = write("t", 100.0, &limits, &program, &points, &mut out).unwrap();
        out.truncate(n);
        out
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
            assert!(u - last <= 0.003 + 1e-6 && u <= 0.1, "{u}");
            assert_eq!(cmd.gimbal_rad[0][1], u);
            assert_eq!(cmd.gimbal_rad[1], [0.0, 0.0]);
            last = u;
        }
        assert!((last - 0.1).abs() < 1e-6);
        // A NaN holds the last command, degraded, with its fault bit.
        let mut bad = frame(k);
        bad.gyro_rad_s[0][1] = f32::NAN;
        let cmd = c.tick(&bad);
        k += 1;
        assert_eq!((cmd.mode, cmd.faults, cmd.gimbal_rad[0][0]), (Mode::Degraded, fault::NOT_FINITE, last));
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
        k += 3;
        // Ten bad frames in a row: safe position.
        let mut cmd = c.tick(&frame(k));
        for _ in 0..SAFE_AFTER_BAD_TICKS {
            k += 1;
            let mut bad = frame(k);
            bad.gyro_rad_s[0][1] = f32::NAN;
            cmd = c.tick(&bad);
        }
        assert_eq!((cmd.mode, cmd.gimbal_rad), (Mode::Safe, [[0.0; 2]; MAX_ENGINES]));
        // A good frame brings it back.
        assert_eq!(c.tick(&frame(k + 1)).mode, Mode::Nominal);
    }

    /// One frame 1000 s ahead is a time jump: refused with its bit, the command held, and the
    /// next frame on the timeline flies on the same segment. A new timeline (a plant restarted
    /// at another time) is taken after `RESYNC_AFTER_FRAMES` frames that agree on it, and the
    /// schedule follows it back in time.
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

    /// The bracketing segment of a schedule for times before, inside and after it.
    #[test]
    fn bracket_finds_the_segment_that_holds_a_time() {
        let times = [1.0f32, 2.0, 4.0, 8.0, 16.0];
        let at = |i: usize| Ok(times[i]);
        for (t, segment) in [(0.5, 0), (1.0, 0), (2.0, 0), (2.5, 1), (8.0, 2), (9.0, 3), (1e9, 3)] {
            assert_eq!(bracket(5, t, at).unwrap(), segment, "t = {t}");
            assert!(holds(segment, 5, times[segment], times[segment + 1], t), "t = {t}");
            assert!(!holds((segment + 1) % 4, 5, times[(segment + 1) % 4], times[(segment + 1) % 4 + 1], t));
        }
        assert_eq!(bracket(1, 3.0, |_| Ok(1.0)).unwrap(), 0);
    }

    #[test]
    fn telemetry_reports_each_tick() {
        let bytes = constant_table(0.05);
        let mut c = Controller::new(Table::load(&bytes).unwrap()).unwrap();
        for k in 0..5 {
            let cmd = c.tick(&frame(k));
            let t = *c.telemetry();
            assert_eq!((t.sequence, t.time_us, t.mode, t.faults), (k, cmd.time_us, Mode::Nominal, 0));
            assert_eq!(t.command_rad, [cmd.gimbal_rad[0][0], cmd.gimbal_rad[0][1]]);
            // Points at 0 and 100 s: the fraction is the time over 100 s.
            assert_eq!(t.segment, 0);
            assert!((t.fraction - k as f32 * 0.01 / 100.0).abs() < 1e-7, "{}", t.fraction);
            assert_eq!(t.measured, [[0.0; 2]; 2]);
        }
        let mut bad = frame(5);
        bad.valid = 0;
        c.tick(&bad);
        let health = c.telemetry().health;
        assert_eq!((health.ticks, health.bad_frames, health.resets), (6, 1, 0));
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
        assert_eq!(c.tick(&f).faults, fault::OUT_OF_RANGE);
        let mut f = frame(2);
        f.gyro_rad_s[0][2] = 0.99 * MAX_RATE_RAD_S;
        assert_eq!(c.tick(&f).faults, 0);
    }

    /// An estimator that overflows (A = 1e20) is reset and its command held, never NaN.
    #[test]
    fn a_diverging_estimate_is_reset_and_the_command_held() {
        let mut bytes = constant_table(0.5);
        let mut table = Table::load(&bytes).unwrap();
        let mut points = [table.point(0).unwrap(), table.point(1).unwrap()];
        for p in points.iter_mut() {
            for g in p.planes.iter_mut() {
                g.a[0] = 1e20;
                g.b[0] = 1.0;
                g.k[0] = 0.0;
            }
        }
        let program = [table.program(0).unwrap()];
        let limits = table.limits;
        bytes = vec![0u8; 8192];
        let n = write("t", 100.0, &limits, &program, &points, &mut bytes).unwrap();
        table = Table::load(&bytes[..n]).unwrap();
        let mut c = Controller::new(table).unwrap();
        let commands: Vec<ActuatorCommand> = (0..8).map(|k| c.tick(&frame(k))).collect();
        assert!(commands.iter().all(|c| c.gimbal_rad.iter().flatten().all(|g| g.is_finite() && g.abs() <= 0.1)));
        let diverged = commands.iter().position(|c| c.faults == fault::DIVERGED).expect("the estimate overflows");
        let held = &commands[diverged];
        assert_eq!((held.mode, held.gimbal_rad), (Mode::Degraded, commands[diverged - 1].gimbal_rad));
        assert!(c.telemetry().health.resets >= 1);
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
