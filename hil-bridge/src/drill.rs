//! The loss-of-input drill on a flight processor: what its own deadline does when the plant falls
//! silent.
//!
//! Frames of a recorded flight go out in lockstep with the processor's deadline left on (the
//! flight processor's default), then none. The processor must go on ticking without frames: its
//! first command unasked one period after its last tick on the controller's clock (it ticks one
//! deadline after the last frame on its own clock), then one per period with `NO_FRAME`, flown on
//! the estimator's prediction (`Degraded`) for at most `mode::COAST_S`, then `Safe`; every command
//! within the position limit and one rate-limit step of the one before.

use crate::uart::UartLink;
use fc_core::frame::Decoder;
use fc_core::msg::{ActuatorCommand, Mode, SensorFrame, fault};
use fc_core::table::Table;
use serde::Serialize;
use std::time::Instant;

/// What the drill saw.
#[derive(Debug, Clone, Serialize)]
pub struct DrillReport {
    pub frames_sent: usize,
    pub last_frame_time_us: u64,
    /// Commands the processor sent unasked during the silence.
    pub silent_ticks: usize,
    /// Of those, flown on the prediction (`Degraded`), and the index of the first `Safe` one.
    pub predicted_ticks: usize,
    pub first_safe_tick: Option<usize>,
    /// The largest change between two commands, and the rate limit's step, rad.
    pub max_step_rad: f32,
    pub limit_step_rad: f32,
    /// Wall time from the last answer to the first unasked command, ms (the processor's own
    /// clock runs on emulated time: informative only).
    pub first_silent_after_ms: f64,
    /// What broke the rules, in order (empty: the drill passed).
    pub violations: Vec<String>,
}

/// Every sensor frame in a framed recording.
pub fn read_frames(bytes: &[u8]) -> Vec<SensorFrame> {
    let mut decoder = Decoder::new();
    bytes.iter().filter_map(|&b| decoder.push(b).and_then(Result::ok).and_then(|f| f.message().ok())).collect()
}

/// Runs the drill: `before_silence` frames of `frames`, then `ticks` unasked commands awaited.
pub fn run(
    link: &mut UartLink,
    table: &Table,
    frames: &[SensorFrame],
    before_silence: usize,
    ticks: usize,
) -> Result<DrillReport, String> {
    let sent = frames.get(..before_silence).ok_or_else(|| {
        format!("the recording holds {} frames, fewer than the {before_silence} to send", frames.len())
    })?;
    let mut last = ActuatorCommand::default();
    for frame in sent {
        last = link.exchange(frame).map_err(|e| format!("frame {}: {e}", frame.sequence))?;
    }
    let answered = Instant::now();
    let last_frame_time_us = sent.last().map_or(0, |f| f.time_us);
    let period_us = (1e6 / f64::from(table.header.rate_hz)).round() as u64;
    let coast_ticks = (fc_core::mode::COAST_S * table.header.rate_hz).round() as usize;
    let limit_step_rad = table.limits.gimbal_rate_rad_s / table.header.rate_hz;
    let mut report = DrillReport {
        frames_sent: sent.len(),
        last_frame_time_us,
        silent_ticks: 0,
        predicted_ticks: 0,
        first_safe_tick: None,
        max_step_rad: 0.0,
        limit_step_rad,
        first_silent_after_ms: 0.0,
        violations: Vec::new(),
    };
    for i in 0..ticks {
        let command = link.next_command(last.sequence).map_err(|e| format!("silent tick {i}: {e}"))?;
        if i == 0 {
            report.first_silent_after_ms = answered.elapsed().as_secs_f64() * 1e3;
        }
        report.silent_ticks += 1;
        let mut broke = |what: String| report.violations.push(format!("silent tick {i}: {what}"));
        let due_us = last_frame_time_us + (i as u64 + 1) * period_us;
        if command.time_us != due_us {
            broke(format!("time {} us, expected {due_us} (one period a tick)", command.time_us));
        }
        if command.faults & fault::NO_FRAME == 0 {
            broke(format!("faults {:#x} without NO_FRAME", command.faults));
        }
        match command.mode {
            Mode::Degraded if report.first_safe_tick.is_none() => report.predicted_ticks += 1,
            Mode::Safe => {
                report.first_safe_tick.get_or_insert(i);
            }
            mode => broke(format!("mode {mode:?} after {} predicted ticks", report.predicted_ticks)),
        }
        for (a, b) in last.gimbal_rad.iter().flatten().zip(command.gimbal_rad.iter().flatten()) {
            let step = (b - a).abs();
            report.max_step_rad = report.max_step_rad.max(step);
            if step > limit_step_rad * 1.0001 || b.abs() > table.limits.gimbal_rad * 1.0001 {
                broke(format!("gimbal {a} -> {b} rad beyond the limits"));
            }
        }
        last = command;
    }
    if report.predicted_ticks > coast_ticks {
        report.violations.push(format!("{} ticks on the prediction, more than {coast_ticks}", report.predicted_ticks));
    }
    if report.first_safe_tick.is_none() && ticks > coast_ticks {
        report.violations.push(format!("no safe command in {ticks} silent ticks"));
    }
    Ok(report)
}
