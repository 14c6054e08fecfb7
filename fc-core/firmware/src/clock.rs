//! Instruction counts from SysTick.
//!
//! Under QEMU's `-icount shift=0` virtual time advances exactly one nanosecond per executed
//! instruction, and SysTick, clocked from the processor clock (25 MHz on the mps2 boards),
//! counts once every 40 instructions. So a SysTick difference times 40 is the instruction count
//! of the code between the reads, to 40 instructions, and the same on every run. (On silicon the
//! same counter counts cycles.) `calibrate` checks the factor on a run of known length.

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;

/// Instructions per SysTick count under `-icount shift=0` on the mps2 boards.
pub const INSTRUCTIONS_PER_COUNT: u32 = 40;

const RELOAD: u32 = 0x00FF_FFFF;

/// Starts SysTick free-running from the processor clock, without interrupts.
pub fn start(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_counter();
}

/// The counter now (it counts down).
pub fn now() -> u32 {
    SYST::get_current()
}

/// Counts from `start` to `end` (one wrap at most: 16.7 M counts, 0.67 s of 25 MHz).
pub fn counts_between(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & RELOAD
}

/// SysTick counts over 4000 `nop`s: 100 when a count is 40 instructions.
pub fn calibrate() -> u32 {
    let t0 = now();
    // SAFETY: `nop`s only; no memory, registers or flags change.
    unsafe { core::arch::asm!(".rept 4000", "nop", ".endr", options(nomem, nostack, preserves_flags)) };
    counts_between(t0, now())
}

/// SysTick extended to 64 bits: counts since `new`, exact as long as it is read at least once
/// every wrap (0.67 s), which the main loop does on every pass.
#[derive(Debug, Clone, Copy)]
pub struct Monotonic {
    last: u32,
    counts: u64,
}

impl Monotonic {
    pub fn new() -> Self {
        Self { last: now(), counts: 0 }
    }

    /// Counts since `new`.
    pub fn read(&mut self) -> u64 {
        let t = now();
        self.counts = self.counts.wrapping_add(u64::from(counts_between(self.last, t)));
        self.last = t;
        self.counts
    }
}

impl Default for Monotonic {
    fn default() -> Self {
        Self::new()
    }
}

/// SysTick counts per microsecond (25 MHz).
pub const COUNTS_PER_US: u64 = 25;
