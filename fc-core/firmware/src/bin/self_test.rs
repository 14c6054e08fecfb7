//! The semihosting self-test: the embedded tables run a recorded frame sequence, and the run's
//! command digest, instruction counts and stack depth are printed for the host to compare.
//!
//! Reads `frames.bin` (the framed stream `plant-sim run --record-frames` writes) from QEMU's
//! working directory, ticks the controller on every frame, and prints one line:
//! `self-test ticks N bad-frames B digest D instructions-mean M instructions-max X stack-max S
//! calibration C fp-mode M frame-receive-mean R command-frame-mean F` (R and F: instructions per tick to
//! receive a frame, COBS, CRC and postcard, and to frame the command). Exits 1 if the tables are refused or the file cannot be read.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use fc_core::digest::CommandDigest;
use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{ActuatorCommand, SensorFrame};
use fc_core::table::Table;
use fc_core::tick::Controller;
use fc_firmware::text::Line;
use fc_firmware::{TABLES, clock, fpu, host, stack};

const FRAMES_FILE: &[u8] = b"frames.bin\0";

/// What the run measured.
#[derive(Default)]
struct Run {
    ticks: u64,
    bad_frames: u64,
    counts_total: u64,
    counts_max: u32,
    stack_max: u32,
    digest: CommandDigest,
    /// Counts spent receiving frames (COBS, CRC, postcard) and framing the commands.
    decode_counts: u64,
    encode_counts: u64,
}

/// The tick, out of line so that all of its stack lies below the caller's painted pointer.
#[inline(never)]
fn tick(controller: &mut Controller, frame: &SensorFrame) -> ActuatorCommand {
    controller.tick(frame)
}

impl Run {
    /// One tick, counted and its stack measured.
    #[inline(always)]
    fn measure(&mut self, controller: &mut Controller, frame: &SensorFrame) -> ActuatorCommand {
        let sp = stack::pointer();
        // SAFETY: `sp` is the stack pointer just taken; the window below it is free RAM.
        unsafe { stack::paint(sp) };
        let t0 = clock::now();
        let command = black_box(tick(controller, black_box(frame)));
        let counts = clock::counts_between(t0, clock::now());
        // SAFETY: the `sp` painted above, in this frame.
        self.stack_max = self.stack_max.max(unsafe { stack::used(sp) });
        self.counts_total += u64::from(counts);
        self.counts_max = self.counts_max.max(counts);
        self.ticks += 1;
        self.digest.push(&command);
        // Framing the command as `serve` does, counted apart from the tick.
        let mut out = [0u8; MAX_FRAME];
        let t0 = clock::now();
        let framed = black_box(encode(command.sequence, black_box(&command), &mut out));
        self.encode_counts += u64::from(clock::counts_between(t0, clock::now()));
        let _ = black_box(framed);
        command
    }
}

fn fail(what: &str, code: u64) -> ! {
    host::print(Line::default().str("self-test failed: ").str(what).str(" ").dec(code).str("\n").as_bytes());
    host::exit(false)
}

#[entry]
fn main() -> ! {
    let ieee = fpu::set_ieee_mode();
    let table = Table::load(TABLES).unwrap_or_else(|e| fail("embedded tables refused, code", u64::from(e.code())));
    let mut controller = Controller::new(table).unwrap_or_else(|e| fail("tables refused, code", u64::from(e.code())));
    // SAFETY: the only user of the core peripherals; nothing else runs.
    let mut syst = unsafe { cortex_m::Peripherals::steal() }.SYST;
    clock::start(&mut syst);
    let calibration = clock::calibrate();
    let mut file = host::File::open(FRAMES_FILE).unwrap_or_else(|| fail("cannot open frames.bin", 0));
    let mut decoder = Decoder::new();
    let mut run = Run::default();
    let mut chunk = [0u8; 512];
    loop {
        let n = file.read(&mut chunk);
        if n == 0 {
            break;
        }
        for &b in chunk.get(..n).unwrap_or_default() {
            // Each byte's reception is counted (one count is 40 instructions: short spans read
            // 0 or 1 count with the right odds, so the sum is unbiased).
            let t0 = clock::now();
            let received = decoder.push(b).map(|decoded| decoded.and_then(|f| f.message::<SensorFrame>()));
            run.decode_counts += u64::from(clock::counts_between(t0, clock::now()));
            match received {
                None => {}
                Some(Ok(frame)) => {
                    run.measure(&mut controller, &frame);
                }
                Some(Err(_)) => run.bad_frames += 1,
            }
        }
    }
    let per_tick = |counts: u64| counts * u64::from(clock::INSTRUCTIONS_PER_COUNT) / run.ticks.max(1);
    let mean = per_tick(run.counts_total);
    let mut line = Line::default();
    line.str("self-test ticks ")
        .dec(run.ticks)
        .str(" bad-frames ")
        .dec(run.bad_frames)
        .str(" digest ")
        .hex64(run.digest.value())
        .str(" instructions-mean ")
        .dec(mean)
        .str(" instructions-max ")
        .dec(u64::from(run.counts_max) * u64::from(clock::INSTRUCTIONS_PER_COUNT))
        .str(" stack-max ")
        .dec(u64::from(run.stack_max))
        .str(" calibration ")
        .dec(u64::from(calibration))
        .str(" fp-mode ")
        .str(if ieee { "ieee" } else { "WRONG" })
        .str(" frame-receive-mean ")
        .dec(per_tick(run.decode_counts))
        .str(" command-frame-mean ")
        .dec(per_tick(run.encode_counts))
        .str("\n");
    host::print(line.as_bytes());
    host::exit(run.ticks > 0)
}
