//! The CMSDK APB UART (ARM DDI 0479, section 4.3) at polled byte level: UART0 of the mps2 boards,
//! at 0x4000_4000. QEMU connects it to a character device (a Unix socket for processor-in-the-loop
//! runs). No interrupts, no FIFO: one byte in the receive and one in the transmit register.

use core::ptr::{read_volatile, write_volatile};

const UART0: usize = 0x4000_4000;
const DATA: usize = UART0;
const STATE: usize = UART0 + 0x04;
const CTRL: usize = UART0 + 0x08;
const BAUDDIV: usize = UART0 + 0x10;

const STATE_TX_FULL: u32 = 1;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_ENABLE: u32 = 1;
const CTRL_RX_ENABLE: u32 = 1 << 1;

/// The smallest divider the UART accepts (QEMU refuses to transmit below it).
const MIN_BAUDDIV: u32 = 16;

fn read(reg: usize) -> u32 {
    // SAFETY: a device register of the UART, always mapped on the mps2 boards.
    unsafe { read_volatile(reg as *const u32) }
}

fn write(reg: usize, value: u32) {
    // SAFETY: as in `read`.
    unsafe { write_volatile(reg as *mut u32, value) }
}

/// Enables transmit and receive.
pub fn init() {
    write(BAUDDIV, MIN_BAUDDIV);
    write(CTRL, CTRL_TX_ENABLE | CTRL_RX_ENABLE);
}

/// The received byte, if one is waiting.
pub fn try_read() -> Option<u8> {
    if read(STATE) & STATE_RX_FULL != 0 { Some((read(DATA) & 0xFF) as u8) } else { None }
}

/// Sends bytes, waiting for the transmit register each time.
pub fn write_all(bytes: &[u8]) {
    for &b in bytes {
        while read(STATE) & STATE_TX_FULL != 0 {}
        write(DATA, u32::from(b));
    }
}
