//! The health of the controller's inputs: whether a frame lies on the timeline, whether its INS
//! can be used, and which of its rate gyros to measure with.
//!
//! **Timeline.** A frame is on the timeline when its time lies `steps` controller periods after
//! the last frame on it (within half a period), `steps` being how far its sequence number moved
//! (at most `MAX_GAP_FRAMES`). Frames off it (stale, or a time jump) are refused; after
//! `RESYNC_AFTER_FRAMES` of them in a row that agree among themselves (a restarted plant, a clock
//! step) their timeline becomes the timeline.
//!
//! **Gyros.** Every gyro the tables name (`Header::gyros`) is judged each frame: flagged valid,
//! finite, within `MAX_RATE_RAD_S`. Usable gyros are voted on their pitch and yaw rates: a gyro
//! that agrees (within `AGREE_RAD_S`) with no other usable gyro is outvoted; of two that disagree,
//! the one farther from the estimator's predicted rate is. A gyro unusable or outvoted gains a
//! point, one that is fine loses one; at `FAIL_SCORE` points it is failed for the rest of the
//! flight. A gyro whose readings repeat bit for bit for `STUCK_FRAMES` frames while another usable
//! gyro's move (by `MOTION_RAD_S` at least) is failed as stuck (a quiet, quantized gyro on the
//! pad repeats too, so repeats alone prove nothing; one gyro alone cannot be judged stuck). The tick measures with
//! the first gyro in the tables' order that is usable and not outvoted.

use crate::msg::{MAX_GYROS, SensorFrame, fault, valid};

/// The longest run of lost frames after which the timeline still continues (1 s at 100 Hz);
/// beyond it a frame is a time jump until the timeline is re-established.
pub const MAX_GAP_FRAMES: u32 = 100;

/// Frames in a row, each one period after the one before, that establish a new timeline after
/// a time jump: the frames until then are refused, the next one is flown.
pub const RESYNC_AFTER_FRAMES: u32 = 10;

/// The largest body rate a frame may report, rad/s (570 deg/s: a rate gyro's full scale, far
/// beyond any launcher's motion).
pub const MAX_RATE_RAD_S: f32 = 10.0;

/// The INS quaternion's squared norm must lie in this range (norm 0.9 to 1.1).
const QUATERNION_NORM_SQ: (f32, f32) = (0.81, 1.21);

/// Two gyros agree when their pitch and yaw rates differ by at most this, rad/s (1.1 deg/s: far
/// above what bending between two stations and sensor noise make them differ by in flight, far
/// below what a failed gyro reads).
pub const AGREE_RAD_S: f32 = 0.02;

/// Points at which a gyro is failed (one per frame it is unusable or outvoted, minus one per
/// frame it is fine).
pub const FAIL_SCORE: u8 = 25;

/// Bit-identical readings in a row after which a gyro is failed as stuck (while another's move).
pub const STUCK_FRAMES: u8 = 25;

/// The least change of a reading, on some axis, that is motion, rad/s (0.2 deg/h): far below any
/// launch vehicle gyro's noise, and no finer than `f32`'s step at full scale (9.5e-7 rad/s). A
/// noiseless gyro of a quiet vehicle reads the rate's round-off (1e-22 rad/s) as bits that change
/// every frame, while one with a bias rounds it away and repeats: that is not one frozen while
/// the other moves.
pub const MOTION_RAD_S: f32 = 1e-6;

/// What `Monitor::timeline` found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// `STALE`, `TIME_JUMP` or `SEQUENCE_GAP` bits.
    pub faults: u32,
    /// Whether the frame is on the timeline (its time is the tick's time).
    pub on_timeline: bool,
}

/// What `Monitor::sensors` found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sensing {
    pub faults: u32,
    /// The gyro to measure with, if the frame can be flown.
    pub gyro: Option<usize>,
    /// Bit i: gyro i is usable and not outvoted (what a blend of gyros may measure with).
    pub good: u8,
}

/// One gyro's record.
#[derive(Debug, Clone, Copy, Default)]
struct Gyro {
    score: u8,
    /// The last reading's bits and how many frames in a row it repeated.
    last: [u32; 3],
    repeats: u8,
    /// Whether the last reading moved by at least `MOTION_RAD_S` from the one before.
    moved: bool,
}

/// The input monitor's state.
#[derive(Debug, Clone)]
pub struct Monitor {
    /// The controller period, us.
    period_us: u64,
    /// The last frame on the timeline (sequence, time).
    last: Option<(u32, u64)>,
    /// Frames off the timeline that agree among themselves: the last one and how many in a row.
    candidate: Option<(u32, u64, u32)>,
    gyros: [Gyro; MAX_GYROS],
    /// The gyros the tables use, and those failed.
    used: u8,
    pub failed: u8,
}

/// The larger pitch/yaw difference of two rate readings.
fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let (dy, dz) = ((a[1] - b[1]).abs(), (a[2] - b[2]).abs());
    if dy > dz { dy } else { dz }
}

impl Monitor {
    pub fn new(period_us: u64, used: u8) -> Self {
        Self { period_us, last: None, candidate: None, gyros: [Gyro::default(); MAX_GYROS], used, failed: 0 }
    }

    /// Whether `time_us` lies `steps` periods after `since_us`, within half a period.
    fn on_time(&self, time_us: u64, since_us: u64, steps: u32) -> bool {
        let expected = since_us.saturating_add(u64::from(steps).saturating_mul(self.period_us));
        time_us.abs_diff(expected) <= self.period_us / 2
    }

    /// Judges the frame's place on the timeline and keeps the timeline.
    pub fn timeline(&mut self, frame: &SensorFrame) -> Timing {
        let mut faults = 0;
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
        let on_timeline = faults & (fault::STALE | fault::TIME_JUMP) == 0;
        if on_timeline {
            self.last = Some((frame.sequence, frame.time_us));
            self.candidate = None;
            return Timing { faults, on_timeline };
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
        Timing { faults, on_timeline }
    }

    /// Judges the INS and votes the gyros; `predicted` gives the estimator's pitch and yaw rate
    /// (asked only when two gyros disagree).
    pub fn sensors(&mut self, frame: &SensorFrame, predicted: impl Fn() -> [f32; 2]) -> Sensing {
        let mut faults = 0;
        if frame.valid & valid::INS == 0 {
            faults |= fault::SENSOR_MISSING;
        } else if !frame.attitude.iter().all(|v| v.is_finite()) {
            faults |= fault::NOT_FINITE;
        } else {
            let norm_sq: f32 = frame.attitude.iter().map(|v| v * v).sum();
            if !(QUATERNION_NORM_SQ.0..=QUATERNION_NORM_SQ.1).contains(&norm_sq) {
                faults |= fault::OUT_OF_RANGE;
            }
        }
        let ins_ok = faults == 0;
        // Judge each gyro alone.
        let mut usable = [false; MAX_GYROS];
        for (i, (ok, (w, g))) in usable.iter_mut().zip(frame.gyro_rad_s.iter().zip(self.gyros.iter_mut())).enumerate() {
            let bit = 1u8 << i;
            if self.used & bit == 0 || self.failed & bit != 0 {
                continue;
            }
            let flagged = frame.valid & (valid::GYRO0 << i) != 0;
            let finite = w.iter().all(|v| v.is_finite());
            let in_range = w.iter().all(|v| v.abs() <= MAX_RATE_RAD_S);
            if flagged && !finite {
                faults |= fault::NOT_FINITE;
            } else if flagged && !in_range {
                faults |= fault::OUT_OF_RANGE;
            }
            let bits = w.map(f32::to_bits);
            g.repeats = if flagged && bits == g.last { g.repeats.saturating_add(1) } else { 0 };
            g.moved = flagged && w.iter().zip(g.last).any(|(v, b)| (v - f32::from_bits(b)).abs() >= MOTION_RAD_S);
            g.last = bits;
            *ok = flagged && finite && in_range;
        }
        // A gyro frozen while another moves is stuck: failed before the vote.
        let moving = self.gyros.iter().zip(usable).any(|(g, u)| u && g.moved);
        for (i, (g, ok)) in self.gyros.iter().zip(usable.iter_mut()).enumerate() {
            if *ok && moving && g.repeats >= STUCK_FRAMES {
                self.failed |= 1 << i;
                *ok = false;
            }
        }
        // Vote: a usable gyro that agrees with no other usable one is outvoted (with two, only
        // the one farther from the prediction).
        let count = usable.iter().filter(|u| **u).count();
        let mut outvoted = [false; MAX_GYROS];
        if count >= 2 {
            let agrees = |i: usize| {
                let w = frame.gyro_rad_s.get(i);
                usable
                    .iter()
                    .zip(frame.gyro_rad_s.iter())
                    .enumerate()
                    .any(|(j, (u, v))| *u && j != i && w.is_some_and(|w| distance(w, v) <= AGREE_RAD_S))
            };
            let off = |i: usize, p: [f32; 2]| {
                frame.gyro_rad_s.get(i).map_or(f32::INFINITY, |w| distance(w, &[0.0, p[0], p[1]]))
            };
            let mut lonely = [false; MAX_GYROS];
            for (i, l) in lonely.iter_mut().enumerate() {
                *l = usable.get(i).copied().unwrap_or(false) && !agrees(i);
            }
            if count == 2 && lonely.iter().filter(|l| **l).count() == 2 {
                let mut pair = (0..MAX_GYROS).filter(|&i| lonely.get(i).copied().unwrap_or(false));
                if let (Some(a), Some(b)) = (pair.next(), pair.next()) {
                    let p = predicted();
                    let worse = if off(a, p) > off(b, p) { a } else { b };
                    if let Some(o) = outvoted.get_mut(worse) {
                        *o = true;
                    }
                }
            } else {
                outvoted = lonely;
            }
        }
        // Score, fail, select.
        let (mut gyro, mut good) = (None, 0u8);
        for (i, g) in self.gyros.iter_mut().enumerate() {
            let bit = 1u8 << i;
            if self.used & bit == 0 || self.failed & bit != 0 {
                continue;
            }
            let ok = usable.get(i).copied().unwrap_or(false);
            let out = outvoted.get(i).copied().unwrap_or(false);
            g.score = if ok && !out { g.score.saturating_sub(1) } else { g.score.saturating_add(1) };
            if g.score >= FAIL_SCORE {
                self.failed |= bit;
            } else if ok && !out {
                gyro = gyro.or(Some(i));
                good |= bit;
            }
        }
        if self.failed != 0 {
            faults |= fault::GYRO_FAILED;
        }
        if gyro.is_none() {
            faults |= fault::SENSOR_MISSING;
        }
        Sensing { faults, gyro: if ins_ok { gyro } else { None }, good }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(k: u32, rates: [f32; 2]) -> SensorFrame {
        let mut f = SensorFrame {
            sequence: k,
            time_us: u64::from(k) * 10_000,
            attitude: [1.0, 0.0, 0.0, 0.0],
            valid: valid::INS | valid::GYRO0 | valid::GYRO0 << 1 | valid::GYRO0 << 2,
            ..SensorFrame::default()
        };
        f.gyro_rad_s[0] = [0.0, rates[0], 0.001 * k as f32];
        f.gyro_rad_s[1] = [0.0, rates[1], 0.001 * k as f32];
        f.gyro_rad_s[2] = [0.0, 0.5 * (rates[0] + rates[1]), 0.001 * k as f32];
        f
    }

    /// Of two gyros that disagree, the one far from the prediction is failed after FAIL_SCORE
    /// frames, and the tick measures with the other from the first disagreeing frame.
    #[test]
    fn the_gyro_far_from_the_prediction_is_outvoted_then_failed() {
        let mut m = Monitor::new(10_000, 0b11);
        for k in 0..5 {
            let both = Sensing { faults: 0, gyro: Some(0), good: 0b11 };
            assert_eq!(m.sensors(&frame(k, [0.01, 0.011]), || [0.01, 0.0]), both);
        }
        for k in 5..5 + u32::from(FAIL_SCORE) {
            let s = m.sensors(&frame(k, [0.3, 0.011]), || [0.01, 0.0]);
            assert_eq!((s.gyro, s.good), (Some(1), 0b10), "frame {k}");
            assert_eq!(s.faults, if k == 4 + u32::from(FAIL_SCORE) { fault::GYRO_FAILED } else { 0 }, "frame {k}");
        }
        assert_eq!(m.failed, 0b01);
        // Failed for good: gyro 1 alone now, even when gyro 0 agrees again.
        assert_eq!(m.sensors(&frame(40, [0.011, 0.011]), || [0.01, 0.0]).gyro, Some(1));
    }

    /// With three gyros the one that agrees with nobody is outvoted whatever the prediction.
    #[test]
    fn three_gyros_vote_by_majority() {
        let mut m = Monitor::new(10_000, 0b111);
        let s = m.sensors(&frame(0, [0.5, 0.0]), || [0.5, 0.0]);
        // Gyro 2 reads the mean, 0.25: it agrees with neither, and neither with the other.
        assert_eq!(s.gyro, None);
        let mut f = frame(1, [0.5, 0.0]);
        f.gyro_rad_s[2][1] = 0.0;
        assert_eq!(m.sensors(&f, || [0.5, 0.0]).gyro, Some(1), "gyros 1 and 2 agree; 0 is outvoted");
    }

    /// A gyro whose readings repeat bit for bit while the other's move is stuck (two that both
    /// repeat are a quiet vehicle); an invalid one is not used and fails after FAIL_SCORE frames;
    /// with none left the frame cannot be flown.
    #[test]
    fn stuck_and_invalid_gyros_fail() {
        let mut m = Monitor::new(10_000, 0b11);
        let quiet = frame(0, [0.01, 0.01]);
        for k in 0..2 * u32::from(STUCK_FRAMES) {
            assert_eq!(m.sensors(&SensorFrame { sequence: k, ..quiet }, || [0.01, 0.0]).gyro, Some(0));
        }
        assert_eq!(m.failed, 0);
        for k in 0..3 {
            assert_eq!(m.sensors(&frame(100 + k, [0.01, 0.01]), || [0.01, 0.0]).gyro, Some(0), "both move again");
        }
        for k in 0..=u32::from(STUCK_FRAMES) {
            let mut f = frame(200 + k, [0.01, 0.01]);
            f.gyro_rad_s[0] = frame(200, [0.01, 0.01]).gyro_rad_s[0];
            let s = m.sensors(&f, || [0.01, 0.0]);
            assert_eq!(s.gyro, Some(if k < u32::from(STUCK_FRAMES) { 0 } else { 1 }), "frame {k}");
        }
        assert_eq!(m.failed, 0b01, "gyro 0 froze while gyro 1 moved");
        // A noiseless vehicle on the pad: a biased gyro repeats its bias, an unbiased one reads
        // round-off that changes every frame; neither is stuck.
        let mut m = Monitor::new(10_000, 0b11);
        for k in 0..2 * u32::from(STUCK_FRAMES) {
            let mut f = frame(k, [1e-4, 0.0]);
            f.gyro_rad_s[0] = [0.0, 1e-4, 1e-4];
            f.gyro_rad_s[1] = [0.0, 1e-22 * k as f32, -3e-21 * k as f32];
            assert_eq!(m.sensors(&f, || [0.0, 0.0]).gyro, Some(0), "frame {k}");
        }
        assert_eq!(m.failed, 0, "round-off is not motion");
        let mut m = Monitor::new(10_000, 0b11);
        for k in 0..u32::from(FAIL_SCORE) {
            let mut f = frame(k, [0.01, 0.01]);
            f.valid &= !valid::GYRO0;
            assert_eq!(m.sensors(&f, || [0.01, 0.0]).gyro, Some(1));
        }
        assert_eq!(m.failed, 0b01);
        let mut f = frame(30, [0.01, 0.01]);
        f.valid = valid::INS;
        assert_eq!(
            m.sensors(&f, || [0.0; 2]),
            Sensing { faults: fault::GYRO_FAILED | fault::SENSOR_MISSING, gyro: None, good: 0 }
        );
    }
}
