//! The fault drill on the host: the twin of the flight processor's self-test drill.
//!
//! `cargo run -p fc-core --features drills --example drill -- TABLES FRAMES` runs the recorded
//! frames (`plant-sim run --record-frames`) through `fc_core::drill` and the tables, and prints
//! `drill ticks N digest D` and, per path, `NAME COUNT`: the line `tests/cross.sh` compares with
//! the firmware's.

use fc_core::digest::CommandDigest;
use fc_core::drill::{Drill, Path, Step};
use fc_core::frame::Decoder;
use fc_core::msg::SensorFrame;
use fc_core::table::Table;
use fc_core::tick::Controller;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [tables, frames] = args.as_slice() else {
        eprintln!("usage: drill TABLES FRAMES");
        return ExitCode::from(2);
    };
    let read = |path: &str| std::fs::read(path).map_err(|e| format!("{path}: {e}"));
    let (tables_bytes, frame_bytes) = match (read(tables), read(frames)) {
        (Ok(t), Ok(f)) => (t, f),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("drill: {e}");
            return ExitCode::FAILURE;
        }
    };
    let table = match Table::load(&tables_bytes) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("drill: {tables}: the tables are refused: {e:?} (code {})", e.code());
            return ExitCode::FAILURE;
        }
    };
    let Ok(mut controller) = Controller::new(table) else { return ExitCode::FAILURE };
    let mut decoder = Decoder::new();
    let mut drill = Drill::default();
    let mut digest = CommandDigest::default();
    let mut counts = [0u64; Path::ALL.len()];
    let mut ticks = 0u64;
    let mut segment = 0;
    for &b in &frame_bytes {
        let Some(Ok(frame)) = decoder.push(b) else { continue };
        let Ok(frame) = frame.message::<SensorFrame>() else { continue };
        let command = match drill.step(frame) {
            Step::Frame(f) => controller.tick(&f),
            Step::Missed => controller.missed(),
        };
        let path = Path::of(&command, controller.telemetry(), segment);
        segment = controller.telemetry().segment;
        counts[Path::ALL.iter().position(|p| *p == path).unwrap_or(0)] += 1;
        digest.push(&command);
        if std::env::var("DRILL_DEBUG").is_ok() && (ticks % 1500 < 60) {
            eprintln!(
                "{ticks} {:?} {:#x} {:?} gyro {} seg {}",
                command.mode,
                command.faults,
                path,
                controller.telemetry().gyro,
                segment
            );
        }
        ticks += 1;
    }
    let mut line = format!("drill ticks {ticks} digest {:016x}", digest.value());
    for (p, n) in Path::ALL.iter().zip(counts) {
        line += &format!(" {} {n}", p.name());
    }
    println!("{line}");
    ExitCode::SUCCESS
}
