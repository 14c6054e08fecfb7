//! The flight firmware: serves control ticks over UART0.
//!
//! Every sensor frame that arrives (COBS/postcard, `fc_core::frame`) is ticked with the embedded
//! tables and answered with its actuator command, framed the same way and carrying the frame's
//! sequence number. A `Control::Hello` is answered with the firmware's own: the CRC and format
//! version of the tables it embeds, which the plant compares with the tables it was given.
//! Frames that fail their CRC or do not decode are dropped; the controller sees the gap in the
//! next frame's sequence number and reports it. If the embedded tables are refused the firmware
//! flies nothing and answers each hello with `Control::Refused` and the loader's error code.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{Control, SensorFrame};
use fc_core::table::Table;
use fc_core::tick::Controller;
use fc_firmware::{TABLES, fpu, uart};

/// With refused tables: answers every hello with the loader's error code, flies nothing.
fn refuse(code: u8) -> ! {
    let mut decoder = Decoder::new();
    let mut out = [0u8; MAX_FRAME];
    loop {
        let Some(b) = uart::try_read() else { continue };
        if let Some(Ok(frame)) = decoder.push(b)
            && let Ok(Control::Hello { .. }) = frame.message::<Control>()
            && let Ok(n) = encode(0, &Control::Refused { code }, &mut out)
        {
            uart::write_all(out.get(..n).unwrap_or_default());
        }
    }
}

#[entry]
fn main() -> ! {
    uart::init();
    // The tick's bits are the host's only in the IEEE mode: without it, fly nothing (code 0).
    if !fpu::set_ieee_mode() {
        refuse(0);
    }
    let table = match Table::load(TABLES) {
        Ok(table) => table,
        Err(e) => refuse(e.code()),
    };
    let hello = table.header.hello(0);
    let mut controller = match Controller::new(table) {
        Ok(controller) => controller,
        Err(e) => refuse(e.code()),
    };
    let mut decoder = Decoder::new();
    let mut out = [0u8; MAX_FRAME];
    loop {
        let Some(b) = uart::try_read() else { continue };
        let Some(Ok(frame)) = decoder.push(b) else { continue };
        // A sensor frame is longer than any control message, so the two never decode as each other.
        let Ok(sensor) = frame.message::<SensorFrame>() else {
            if let Ok(Control::Hello { .. }) = frame.message::<Control>()
                && let Ok(n) = encode(0, &hello, &mut out)
            {
                uart::write_all(out.get(..n).unwrap_or_default());
            }
            continue;
        };
        let command = controller.tick(&sensor);
        if let Ok(n) = encode(command.sequence, &command, &mut out) {
            uart::write_all(out.get(..n).unwrap_or_default());
        }
    }
}
