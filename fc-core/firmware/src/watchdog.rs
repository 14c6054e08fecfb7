//! The CMSDK APB watchdog (ARM DDI 0479, section 4.5) of the mps2 boards, at 0x4000_8000.
//!
//! Its counter runs down from `LOAD` at the watchdog clock (the 25 MHz system clock on the mps2
//! boards: 40 instructions a count under QEMU's `-icount shift=0`). Reaching zero raises its
//! interrupt, wired to the processor's NMI, and reloads; reaching zero again with the interrupt
//! still raised resets the processor. `feed` clears the interrupt and reloads, so a main loop
//! that feeds it on every pass is reset (after the NMI has reported, `fault`) when it stops.

use core::ptr::write_volatile;

const BASE: usize = 0x4000_8000;
const LOAD: usize = BASE;
const CONTROL: usize = BASE + 0x08;
const INTCLR: usize = BASE + 0x0C;
const LOCK: usize = BASE + 0xC00;

const CONTROL_INTEN: u32 = 1;
const CONTROL_RESEN: u32 = 1 << 1;
const UNLOCK: u32 = 0x1ACC_E551;

/// Watchdog counts per millisecond (25 MHz).
pub const COUNTS_PER_MS: u32 = 25_000;

fn write(reg: usize, value: u32) {
    // SAFETY: a device register of the watchdog, always mapped on the mps2 boards.
    unsafe { write_volatile(reg as *mut u32, value) }
}

/// Starts the watchdog: NMI after `counts` without a feed, reset after twice that.
pub fn start(counts: u32) {
    write(LOCK, UNLOCK);
    write(LOAD, counts);
    write(INTCLR, 1);
    write(CONTROL, CONTROL_INTEN | CONTROL_RESEN);
}

/// Clears the interrupt and reloads the counter.
pub fn feed() {
    write(INTCLR, 1);
}

/// Stops the watchdog (the self-test's drill, after it has fired).
pub fn stop() {
    write(CONTROL, 0);
    write(INTCLR, 1);
}
