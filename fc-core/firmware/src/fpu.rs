//! The floating-point mode the bit-identity of host and target rests on: round to nearest, no
//! flush to zero, no default NaN, IEEE half precision. Written at boot into FPSCR (the running
//! context) and FPDSCR (the default of every context the hardware creates for an exception), then
//! read back. These are the reset values; writing them makes the image independent of whatever
//! ran before it (a bootloader), and reading them back is the evidence.

/// FPSCR and FPDSCR bits that set the mode: AHP 26, DN 25, FZ 24, RMode 23:22.
#[cfg(target_abi = "eabihf")]
const MODE_BITS: u32 = (1 << 26) | (1 << 25) | (1 << 24) | (0b11 << 22);

/// FPDSCR, the Floating-Point Default Status Control Register (ARMv7-M B3.2.23).
#[cfg(target_abi = "eabihf")]
const FPDSCR: *mut u32 = 0xE000_EF3C as *mut u32;

/// Sets the IEEE mode (all mode bits clear) and says whether both registers hold it.
#[cfg(target_abi = "eabihf")]
pub fn set_ieee_mode() -> bool {
    use core::ptr::{read_volatile, write_volatile};
    use cortex_m::register::fpscr;
    let running = fpscr::Fpscr::from_bits(fpscr::read().bits() & !MODE_BITS);
    // SAFETY: only the mode bits change, to their reset values; nothing else uses the FPU yet.
    unsafe { fpscr::write(running) };
    // SAFETY: FPDSCR is a word-aligned System Control Space register present on every FPU core.
    unsafe { write_volatile(FPDSCR, read_volatile(FPDSCR) & !MODE_BITS) };
    // SAFETY: as above.
    let default = unsafe { read_volatile(FPDSCR) };
    fpscr::read().bits() & MODE_BITS == 0 && default & MODE_BITS == 0
}

/// Soft float (no FPU): the arithmetic is compiler-builtins' IEEE software, always this mode.
#[cfg(not(target_abi = "eabihf"))]
pub fn set_ieee_mode() -> bool {
    true
}
