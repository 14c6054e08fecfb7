//! The flight firmware: serves control ticks over UART0, under its own clock.
//!
//! Every sensor frame that arrives (COBS/postcard, `fc_core::frame`) is ticked at once with the
//! embedded tables and answered with its actuator command, framed the same way and carrying the
//! frame's sequence number. The deadline: when no frame has come `deadline` after the last tick
//! (`DEFAULT_DEADLINE_PERIODS` controller periods, armed by the first frame), the controller
//! ticks without one (`Controller::missed`) on SysTick's time, once a period, and each such
//! command is sent unasked: the degraded and safe sequence runs on the processor's own clock
//! while the plant is silent. `Control::Deadline` sets the deadline (0 suspends it, for lockstep
//! runs in which the plant holds the clock) and is answered with the deadline in force. A
//! `Control::Hello` is answered with the firmware's own: the identity (CRC) and format version of
//! the tables it embeds, which the plant compares with the tables it was given.
//!
//! The UART is polled, never waited on. The main loop feeds the watchdog on every pass; a loop
//! that stops (a tick that never returns, a transmitter that never drains) raises the watchdog's
//! NMI, which sends `Control::Fault` and resets, as the HardFault handler does. Frames that fail
//! their CRC or do not decode are dropped; the controller sees the gap in the next frame's
//! sequence number. If the embedded tables are refused the firmware flies nothing and answers
//! each hello with `Control::Refused` and the loader's error code.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{Control, DEFAULT_DEADLINE_PERIODS, SensorFrame};
use fc_core::table::Table;
use fc_core::tick::Controller;
use fc_firmware::clock::{self, COUNTS_PER_US, Monotonic};
use fc_firmware::fault::Fault;
use fc_firmware::{TABLES, fpu, uart, watchdog};
use serde::Serialize;

/// The watchdog's time without a feed before its NMI, ms (a pass of the loop takes microseconds;
/// a tick about 12).
const WATCHDOG_MS: u32 = 50;

/// Frames `msg` and sends it.
fn send<M: Serialize>(msg: &M) {
    let mut out = [0u8; MAX_FRAME];
    if let Ok(n) = encode(msg, &mut out) {
        uart::write_all(out.get(..n).unwrap_or_default());
    }
}

/// Reports a fault to the plant and resets.
#[unsafe(no_mangle)]
fn report_fault(fault: Fault) {
    send(&Control::Fault { kind: fault.kind, pc: fault.pc });
    cortex_m::peripheral::SCB::sys_reset()
}

/// With refused tables: answers every hello with the loader's error code, flies nothing.
fn refuse(code: u8) -> ! {
    let mut decoder = Decoder::new();
    loop {
        let Some(b) = uart::try_read() else { continue };
        if let Some(Ok(frame)) = decoder.push(b)
            && let Ok(Control::Hello { .. }) = frame.message::<Control>()
        {
            send(&Control::Refused { code });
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
    let hello = table.hello(0);
    // The loader keeps the rate within 1 Hz to 10 kHz: periods of 100 us to 1 s.
    let period_us = (1e6 / table.header.rate_hz + 0.5) as u32;
    let mut deadline_us = (DEFAULT_DEADLINE_PERIODS * 1e6 / table.header.rate_hz + 0.5) as u32;
    let mut controller = match Controller::new(table) {
        Ok(controller) => controller,
        Err(e) => refuse(e.code()),
    };
    // SAFETY: the only user of the core peripherals.
    let mut syst = unsafe { cortex_m::Peripherals::steal() }.SYST;
    clock::start(&mut syst);
    let mut time = Monotonic::new();
    watchdog::start(WATCHDOG_MS.saturating_mul(watchdog::COUNTS_PER_MS));
    let mut decoder = Decoder::new();
    // When the controller ticks without a frame next (SysTick counts); none before the first.
    let mut next_missed: Option<u64> = None;
    loop {
        // A frame's bytes are read to its end before anything else.
        if let Some(b) = uart::try_read() {
            let Some(Ok(frame)) = decoder.push(b) else { continue };
            watchdog::feed();
            let now = time.read();
            // A sensor frame is longer than any control message, so the two never decode as
            // each other.
            if let Ok(sensor) = frame.message::<SensorFrame>() {
                let command = controller.tick(&sensor);
                send(&command);
                next_missed = Some(now.saturating_add(u64::from(deadline_us).saturating_mul(COUNTS_PER_US)));
            } else if let Ok(control) = frame.message::<Control>() {
                match control {
                    Control::Hello { .. } => send(&hello),
                    Control::Deadline { us } => {
                        deadline_us = us;
                        next_missed =
                            next_missed.map(|_| now.saturating_add(u64::from(us).saturating_mul(COUNTS_PER_US)));
                        send(&Control::Deadline { us });
                    }
                    _ => {}
                }
            }
            continue;
        }
        watchdog::feed();
        let now = time.read();
        if deadline_us > 0
            && let Some(at) = next_missed
            && now >= at
        {
            let command = controller.missed();
            send(&command);
            next_missed = Some(at.saturating_add(u64::from(period_us).saturating_mul(COUNTS_PER_US)));
        }
        idle();
    }
}

/// A pause between polls of an idle line: about 250 instructions (10 us at 25 MHz, shorter than a
/// byte's time at 115200 baud). Under QEMU's `-icount` the emulated clock advances only with
/// instructions executed; polling device registers alone would slow it far below wall time.
fn idle() {
    cortex_m::asm::delay(250);
}
