//! What the firmware does when the processor faults or its main loop stops: the HardFault and
//! NMI (watchdog) handlers, which hand a `Fault` to the program's own `report_fault`.
//!
//! Each program defines `report_fault` (as the panic handler's trick, by symbol): `serve` sends
//! it over the UART as `Control::Fault` and resets, so the plant can say what happened; the
//! self-test prints it over semihosting.

use cortex_m_rt::{ExceptionFrame, exception};
use fc_core::msg::{FAULT_HARD, FAULT_WATCHDOG};

/// A fault: its kind (`msg::FAULT_*`) and the program counter it interrupted (0 if unknown).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    pub kind: u8,
    pub pc: u32,
}

unsafe extern "Rust" {
    /// Defined by each program: report the fault. For a HardFault it must not return.
    fn report_fault(fault: Fault);
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    // SAFETY: `report_fault` is defined by the program linked with this library.
    unsafe { report_fault(Fault { kind: FAULT_HARD, pc: frame.pc() }) };
    cortex_m::peripheral::SCB::sys_reset()
}

/// The watchdog's NMI: the main loop stopped feeding it. Its report carries no program counter
/// (0): cortex-m-rt gives this handler no exception frame.
///
/// # Safety
/// cortex-m-rt asks an NMI handler to be `unsafe`: it can preempt anything, including a
/// critical section. It touches no state of the interrupted code: it only reports.
#[exception]
unsafe fn NonMaskableInt() {
    // SAFETY: as above.
    unsafe { report_fault(Fault { kind: FAULT_WATCHDOG, pc: 0 }) };
}
