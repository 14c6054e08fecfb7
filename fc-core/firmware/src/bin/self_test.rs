//! The semihosting self-test: the embedded tables run a recorded frame sequence, then the fault
//! drill on it, then the watchdog and HardFault drills; the digests, instruction counts and stack
//! depth are printed for the host to compare.
//!
//! Reads `frames.bin` (the framed stream `plant-sim run --record-frames` writes) from QEMU's
//! working directory twice and prints, in order:
//! - `self-test ticks N bad-frames B digest D instructions-mean M instructions-max X stack-max S
//!   calibration C fp-mode M frame-receive-mean R command-frame-mean F`: the recorded flight as
//!   flown (R and F: instructions per tick to receive a frame, COBS, CRC and postcard, and to
//!   frame the command);
//! - `drill ticks N digest D` then per path `NAME COUNT MAX-INSTRUCTIONS` (nominal, search,
//!   predict, safe, diverge) and `stack-max S`: the same frames through `fc_core::drill`, whose
//!   host twin (`fc-core/examples/drill.rs`) must give the same digest and counts;
//! - `watchdog fired-after-instructions N`: the watchdog started and not fed, its NMI taken;
//! - `hard-fault pc P`: an undefined instruction executed, the HardFault handler's report; the
//!   run then exits 0 if everything before passed.
//!
//! Exits 1 if the tables are refused, the file cannot be read, or a drill does not fire.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use cortex_m_rt::entry;
use fc_core::digest::CommandDigest;
use fc_core::drill::{Drill, Path, Step};
use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{ActuatorCommand, FAULT_HARD, FAULT_WATCHDOG, SensorFrame};
use fc_core::table::Table;
use fc_core::tick::Controller;
use fc_firmware::fault::Fault;
use fc_firmware::text::Line;
use fc_firmware::{TABLES, clock, fpu, host, stack, watchdog};

const FRAMES_FILE: &[u8] = b"frames.bin\0";

/// Watchdog counts the drill lets run out (40,000 instructions).
const WATCHDOG_DRILL_COUNTS: u32 = 1000;

/// SysTick when the watchdog drill started, and whether its NMI came.
static WATCHDOG_STARTED: AtomicU32 = AtomicU32::new(0);
static WATCHDOG_FIRED: AtomicBool = AtomicBool::new(false);
/// Whether the runs before the HardFault drill passed (the HardFault report ends the program).
static PASSED: AtomicBool = AtomicBool::new(false);

/// What a run measured.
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
    /// Per drill path (`Path::ALL`): ticks, and the most counts one took.
    path_ticks: [u64; Path::ALL.len()],
    path_max: [u32; Path::ALL.len()],
}

/// The tick or the tick without a frame, out of line so that all of its stack lies below the
/// caller's painted pointer.
#[inline(never)]
fn tick(controller: &mut Controller, step: &Step) -> ActuatorCommand {
    match step {
        Step::Frame(frame) => controller.tick(frame),
        Step::Missed => controller.missed(),
    }
}

impl Run {
    /// One step, counted and its stack measured.
    #[inline(always)]
    fn measure(&mut self, controller: &mut Controller, step: &Step) -> ActuatorCommand {
        let segment = controller.telemetry().segment;
        let sp = stack::pointer();
        // SAFETY: `sp` is the stack pointer just taken; the window below it is free RAM.
        unsafe { stack::paint(sp) };
        let t0 = clock::now();
        let command = black_box(tick(controller, black_box(step)));
        let counts = clock::counts_between(t0, clock::now());
        // SAFETY: the `sp` painted above, in this frame.
        self.stack_max = self.stack_max.max(unsafe { stack::used(sp) });
        self.counts_total += u64::from(counts);
        self.counts_max = self.counts_max.max(counts);
        self.ticks += 1;
        self.digest.push(&command);
        let path = Path::of(&command, controller.telemetry(), segment);
        let i = Path::ALL.iter().position(|p| *p == path).unwrap_or(0);
        if let (Some(n), Some(m)) = (self.path_ticks.get_mut(i), self.path_max.get_mut(i)) {
            *n += 1;
            *m = (*m).max(counts);
        }
        // Framing the command as `serve` does, counted apart from the tick.
        let mut out = [0u8; MAX_FRAME];
        let t0 = clock::now();
        let framed = black_box(encode(black_box(&command), &mut out));
        self.encode_counts += u64::from(clock::counts_between(t0, clock::now()));
        let _ = black_box(framed);
        command
    }

    /// Flies the recording, through `drill` when given.
    fn fly(controller: &mut Controller, mut drill: Option<&mut Drill>) -> Self {
        let mut file = host::File::open(FRAMES_FILE).unwrap_or_else(|| fail("cannot open frames.bin", 0));
        let mut decoder = Decoder::new();
        let mut run = Self::default();
        let mut chunk = [0u8; 512];
        loop {
            let n = file.read(&mut chunk);
            if n == 0 {
                return run;
            }
            for &b in chunk.get(..n).unwrap_or_default() {
                // Each byte's reception is counted (one count is 40 instructions: short spans
                // read 0 or 1 count with the right odds, so the sum is unbiased).
                let t0 = clock::now();
                let received = decoder.push(b).map(|decoded| decoded.and_then(|f| f.message::<SensorFrame>()));
                run.decode_counts += u64::from(clock::counts_between(t0, clock::now()));
                match received {
                    None => {}
                    Some(Ok(frame)) => {
                        let step = match drill.as_deref_mut() {
                            Some(d) => d.step(frame),
                            None => Step::Frame(frame),
                        };
                        run.measure(controller, &step);
                    }
                    Some(Err(_)) => run.bad_frames += 1,
                }
            }
        }
    }
}

/// Prints a fault: the watchdog drill's NMI returns to the drill, a HardFault ends the run.
#[unsafe(no_mangle)]
fn report_fault(fault: Fault) {
    if fault.kind == FAULT_WATCHDOG {
        watchdog::stop();
        let spent = clock::counts_between(WATCHDOG_STARTED.load(Ordering::Relaxed), clock::now());
        host::print(
            Line::default()
                .str("watchdog fired-after-instructions ")
                .dec(u64::from(spent) * u64::from(clock::INSTRUCTIONS_PER_COUNT))
                .str("\n")
                .as_bytes(),
        );
        WATCHDOG_FIRED.store(true, Ordering::Relaxed);
        return;
    }
    let what = if fault.kind == FAULT_HARD { "hard-fault pc " } else { "fault pc " };
    host::print(Line::default().str(what).hex64(u64::from(fault.pc)).str("\n").as_bytes());
    host::exit(fault.kind == FAULT_HARD && PASSED.load(Ordering::Relaxed))
}

fn fail(what: &str, code: u64) -> ! {
    host::print(Line::default().str("self-test failed: ").str(what).str(" ").dec(code).str("\n").as_bytes());
    host::exit(false)
}

fn controller() -> Controller<'static> {
    let table = Table::load(TABLES).unwrap_or_else(|e| fail("embedded tables refused, code", u64::from(e.code())));
    Controller::new(table).unwrap_or_else(|e| fail("tables refused, code", u64::from(e.code())))
}

#[entry]
fn main() -> ! {
    let ieee = fpu::set_ieee_mode();
    // SAFETY: the only user of the core peripherals; nothing else runs.
    let mut syst = unsafe { cortex_m::Peripherals::steal() }.SYST;
    clock::start(&mut syst);
    let calibration = clock::calibrate();
    let run = Run::fly(&mut controller(), None);
    let per_tick = |counts: u64| counts * u64::from(clock::INSTRUCTIONS_PER_COUNT) / run.ticks.max(1);
    let instructions = |counts: u32| u64::from(counts) * u64::from(clock::INSTRUCTIONS_PER_COUNT);
    let mut line = Line::default();
    line.str("self-test ticks ")
        .dec(run.ticks)
        .str(" bad-frames ")
        .dec(run.bad_frames)
        .str(" digest ")
        .hex64(run.digest.value())
        .str(" instructions-mean ")
        .dec(per_tick(run.counts_total))
        .str(" instructions-max ")
        .dec(instructions(run.counts_max))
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

    let drill = Run::fly(&mut controller(), Some(&mut Drill::default()));
    let mut line = Line::default();
    line.str("drill ticks ").dec(drill.ticks).str(" digest ").hex64(drill.digest.value());
    for ((path, n), max) in Path::ALL.iter().zip(drill.path_ticks).zip(drill.path_max) {
        line.str(" ").str(path.name()).str(" ").dec(n).str(" ").dec(instructions(max));
    }
    line.str(" stack-max ").dec(u64::from(drill.stack_max)).str("\n");
    host::print(line.as_bytes());

    // The watchdog, started and never fed: its NMI must come.
    WATCHDOG_STARTED.store(clock::now(), Ordering::Relaxed);
    watchdog::start(WATCHDOG_DRILL_COUNTS);
    let mut spins: u32 = 0;
    while !WATCHDOG_FIRED.load(Ordering::Relaxed) && spins < 10_000_000 {
        spins = black_box(spins + 1);
    }
    if !WATCHDOG_FIRED.load(Ordering::Relaxed) {
        fail("the watchdog did not fire", 0);
    }
    PASSED.store(run.ticks > 0 && drill.ticks > 0, Ordering::Relaxed);
    // An undefined instruction: the HardFault handler reports it and ends the run.
    // SAFETY: raises a UsageFault, escalated to HardFault; its handler never returns.
    unsafe { core::arch::asm!("udf #0") };
    fail("no HardFault", 0)
}
