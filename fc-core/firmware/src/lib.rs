//! fc-core on the flight processor: what the firmware needs around the controller.
//!
//! The two programs in `src/bin` share these pieces: `host` talks to the debugger through ARM
//! semihosting (text out, files in, exit status), `uart` drives the CMSDK APB UART that carries
//! frames on the mps2 boards, `clock` reads SysTick as an instruction counter under QEMU's
//! `-icount` (and as the monotonic time of the serve loop's deadline), `stack` measures a tick's
//! stack by painting, `fpu` sets and checks the floating-point mode, `watchdog` drives the CMSDK
//! watchdog, `fault` holds the HardFault and watchdog (NMI) handlers, and `text` formats numbers
//! without `core::fmt` (which would pull formatting and its panics into the image).
//!
//! The panic handler calls a function that does not exist: if any panic path is left in the
//! optimized image (fc-core's, postcard's, or ours), the link fails with
//! `undefined reference to the_firmware_contains_a_panic_path`. The firmware that links is
//! proven panic-free by the linker.
#![no_std]

pub mod clock;
pub mod fault;
pub mod fpu;
pub mod host;
pub mod stack;
pub mod text;
pub mod uart;
pub mod watchdog;

/// The tables `gen design` wrote, embedded at build time (`FC_TABLES`).
pub static TABLES: &[u8] = include_bytes!(env!("FC_TABLES"));

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    unsafe extern "Rust" {
        fn the_firmware_contains_a_panic_path() -> !;
    }
    // SAFETY: never called in an image that links; the symbol exists nowhere.
    unsafe { the_firmware_contains_a_panic_path() }
}
