//! The controller's mode: a state machine over what each tick found, which says which law flies.
//!
//! ```text
//!              usable frame                      no usable frame
//! Nominal   -> Nominal, closed loop           -> Coasting, predict
//! Coasting  -> Nominal, closed loop           -> Coasting while under the coast limit, predict;
//!                                                then Safe (estimator reset)
//! Safe      -> Safe, safe law measuring; after -> Safe (good count restarts), safe law
//!              `recover` good ones in a row
//!              (innovations inside the gate):
//!              Nominal
//! Latched   -> Latched, safe law (no estimator) -> Latched, safe law
//! ```
//!
//! A divergence in the closed loop resets the estimator and goes to Safe, which needs the recovery
//! count of good frames again; `RESETS_TO_LATCH` divergences within the reset window latch Safe
//! for the rest of the flight. A time outside the tables' valid times is flown as Safe without
//! measurement (the model there is not the design's). The limits are in ticks, from seconds and
//! the tables' controller rate, so they mean the same time at any rate.

use crate::msg::Mode;

/// Longest time flown on the estimator's prediction alone, s.
pub const COAST_S: f32 = 0.25;
/// Good frames in a row, in seconds of flight, after which Safe returns to the closed loop.
pub const RECOVER_S: f32 = 0.25;
/// Divergences within `RESET_WINDOW_S` that latch Safe.
pub const RESETS_TO_LATCH: usize = 3;
pub const RESET_WINDOW_S: f32 = 10.0;

/// Which law a tick flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// LQR on the estimate, the estimator updated with the measurement.
    Closed,
    /// LQR on the estimate, the estimator predicting without a measurement.
    Predict,
    /// The command ramps at the rate limit toward the reference flight's; with `measure`, the
    /// estimator converges on the measurement (and the applied command), else it is reset.
    Safe { measure: bool },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Nominal,
    Coasting { ticks: u32 },
    Safe { good: u32 },
    Latched,
}

/// The mode state machine.
#[derive(Debug, Clone)]
pub struct Modes {
    phase: Phase,
    coast_ticks: u32,
    recover_ticks: u32,
    window_ticks: u64,
    /// Ticks of the last divergences (oldest first).
    resets: heapless::Deque<u64, RESETS_TO_LATCH>,
}

/// Whole ticks in `seconds` at `rate_hz` (at least one).
fn ticks(seconds: f32, rate_hz: f32) -> u32 {
    ((seconds * rate_hz + 0.5) as u32).max(1)
}

impl Modes {
    pub fn new(rate_hz: f32) -> Self {
        Self {
            phase: Phase::Nominal,
            coast_ticks: ticks(COAST_S, rate_hz),
            recover_ticks: ticks(RECOVER_S, rate_hz),
            window_ticks: u64::from(ticks(RESET_WINDOW_S, rate_hz)),
            resets: heapless::Deque::new(),
        }
    }

    /// The law for this tick: `usable` whether its frame can be measured with, `valid` whether
    /// its time lies in the tables' valid times.
    pub fn next(&mut self, usable: bool, valid: bool) -> Law {
        let (phase, law) = match (self.phase, usable && valid) {
            (Phase::Latched, _) => (Phase::Latched, Law::Safe { measure: false }),
            (_, false) if usable => (Phase::Safe { good: 0 }, Law::Safe { measure: false }),
            (Phase::Nominal | Phase::Coasting { .. }, true) => (Phase::Nominal, Law::Closed),
            (Phase::Safe { good }, true) => {
                let good = good.saturating_add(1);
                if good >= self.recover_ticks {
                    (Phase::Nominal, Law::Closed)
                } else {
                    (Phase::Safe { good }, Law::Safe { measure: true })
                }
            }
            (Phase::Nominal, false) => (Phase::Coasting { ticks: 1 }, Law::Predict),
            (Phase::Coasting { ticks }, false) if ticks < self.coast_ticks => {
                (Phase::Coasting { ticks: ticks.saturating_add(1) }, Law::Predict)
            }
            (Phase::Coasting { .. } | Phase::Safe { .. }, false) => {
                (Phase::Safe { good: 0 }, Law::Safe { measure: false })
            }
        };
        self.phase = phase;
        law
    }

    /// A divergence at tick `now`: Safe until the loop recovers, or latched when it is the
    /// `RESETS_TO_LATCH`-th within the window.
    pub fn diverged(&mut self, now: u64) {
        if self.resets.is_full() {
            self.resets.pop_front();
        }
        let _ = self.resets.push_back(now);
        let oldest = self.resets.front().copied().unwrap_or(now);
        self.phase = if self.resets.is_full() && now.saturating_sub(oldest) <= self.window_ticks {
            Phase::Latched
        } else {
            Phase::Safe { good: 0 }
        };
    }

    /// A frame of the recovery whose innovation was beyond the gate: it does not count as good.
    pub fn doubt(&mut self) {
        if let Phase::Safe { .. } = self.phase {
            self.phase = Phase::Safe { good: 0 };
        }
    }

    pub fn latched(&self) -> bool {
        self.phase == Phase::Latched
    }

    /// The mode reported.
    pub fn mode(&self) -> Mode {
        match self.phase {
            Phase::Nominal => Mode::Nominal,
            Phase::Coasting { .. } => Mode::Degraded,
            Phase::Safe { .. } | Phase::Latched => Mode::Safe,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At 100 Hz: 25 ticks of prediction, then Safe; 25 good frames back to Nominal.
    #[test]
    fn coast_then_safe_then_recovery_with_hysteresis() {
        let mut m = Modes::new(100.0);
        assert_eq!(m.next(true, true), Law::Closed);
        for _ in 0..25 {
            assert_eq!((m.next(false, true), m.mode()), (Law::Predict, Mode::Degraded));
        }
        assert_eq!((m.next(false, true), m.mode()), (Law::Safe { measure: false }, Mode::Safe));
        for _ in 0..24 {
            assert_eq!(m.next(true, true), Law::Safe { measure: true });
        }
        // One bad frame restarts the count, as does one whose innovation is doubtful.
        assert_eq!(m.next(false, true), Law::Safe { measure: false });
        for _ in 0..10 {
            assert_eq!(m.next(true, true), Law::Safe { measure: true });
        }
        m.doubt();
        for _ in 0..24 {
            assert_eq!(m.next(true, true), Law::Safe { measure: true });
        }
        assert_eq!((m.next(true, true), m.mode()), (Law::Closed, Mode::Nominal));
        // A short outage is bridged by prediction and closes again at once.
        assert_eq!(m.next(false, true), Law::Predict);
        assert_eq!(m.next(true, true), Law::Closed);
    }

    #[test]
    fn outside_the_valid_times_is_safe_without_measurement() {
        let mut m = Modes::new(100.0);
        assert_eq!((m.next(true, false), m.mode()), (Law::Safe { measure: false }, Mode::Safe));
        assert_eq!(m.next(true, true), Law::Safe { measure: true });
    }

    /// Three divergences within 10 s latch Safe; spread wider, each one recovers.
    #[test]
    fn repeated_divergence_latches() {
        let mut m = Modes::new(100.0);
        for now in [0, 2000, 4000, 6000] {
            m.diverged(now);
            assert!(!m.latched(), "{now}");
        }
        m.diverged(6500);
        m.diverged(6900);
        assert!(m.latched());
        assert_eq!((m.next(true, true), m.mode()), (Law::Safe { measure: false }, Mode::Safe));
    }
}
