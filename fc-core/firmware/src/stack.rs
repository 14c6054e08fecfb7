//! The stack a call uses, by painting.
//!
//! Before the call the `WINDOW_BYTES` below the stack pointer are filled with a pattern; after
//! it, the lowest word that no longer holds the pattern is as deep as the call went. Nothing else
//! runs in between (the firmware enables no interrupts), so the depth is the call's own. A
//! result of `WINDOW_BYTES` means the window was too small, not that the call used that much.

use core::ptr::{read_volatile, write_volatile};

/// The painted window: larger than the 8 KiB a tick may use.
pub const WINDOW_BYTES: u32 = 16 * 1024;

/// Words just below the stack pointer left unpainted, for the painting code's own frame.
const GUARD_BYTES: u32 = 64;

const PATTERN: u32 = 0x5AA5_C33C;

/// The current (main) stack pointer.
pub fn pointer() -> u32 {
    cortex_m::register::msp::read()
}

/// Paints the window below `sp`.
///
/// # Safety
/// `sp` must be the current stack pointer, taken with `pointer()` just before, with at least
/// `WINDOW_BYTES` of RAM below it that nothing live occupies (the stack grows down from the top
/// of the 4 MiB data RAM, and nothing else runs).
pub unsafe fn paint(sp: u32) {
    let mut at = sp.wrapping_sub(WINDOW_BYTES);
    while at < sp.wrapping_sub(GUARD_BYTES) {
        // SAFETY: the window lies below the live stack and inside RAM (the caller's contract).
        unsafe { write_volatile(at as *mut u32, PATTERN) };
        at = at.wrapping_add(4);
    }
}

/// Bytes below `sp` used since `paint(sp)`.
///
/// # Safety
/// `sp` must be the value `paint` was given, in the same stack frame.
pub unsafe fn used(sp: u32) -> u32 {
    let mut at = sp.wrapping_sub(WINDOW_BYTES);
    // SAFETY: the same words `paint` wrote (the caller's contract).
    while at < sp.wrapping_sub(GUARD_BYTES) && unsafe { read_volatile(at as *const u32) } == PATTERN {
        at = at.wrapping_add(4);
    }
    sp.wrapping_sub(at)
}
