//! Host time per control tick: the example's tables over the frames of a recorded closed-loop
//! flight (both made by `tests/cross.sh`, which also measures the same tick's instructions on the
//! emulated Cortex-M4F), with the tick's floating-point operation count beside it.
//!
//! `cargo bench -p fc-core --bench tick [TABLES FRAMES]`

use fc_core::frame::Decoder;
use fc_core::msg::SensorFrame;
use fc_core::table::Table;
use fc_core::tick::Controller;
use std::hint::black_box;
use std::time::Instant;

/// Floating-point operations of one plane's tick at n states and s sections per channel, counted
/// from the code (an interpolated element `a + f (b - a)` is 3): two channels of reference
/// subtraction and s interpolated biquads (4 + 24 s each), the LQR row (5 n), reference command
/// and limits (7), the innovation (2 (5 + 5 n)) and the predictor rows (n (14 + 5 n)).
fn flops_per_plane(n: u64, s: u64) -> u64 {
    5 * n * n + 29 * n + 48 * s + 25
}

/// The attitude error (quaternion product, norm, its rotation vector) and the program's
/// interpolation, with sqrt, sin, cos and atan2 counted as one each.
const FLOPS_ATTITUDE: u64 = 45;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let tables = args.first().map_or("target/cross/design/tables.bin", String::as_str);
    let frames = args.get(1).map_or("target/cross/frames.bin", String::as_str);
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../");
    let read = |p: &str| {
        std::fs::read(p).or_else(|_| std::fs::read(format!("{root}{p}"))).unwrap_or_else(|e| {
            eprintln!("{p}: {e} (run `bash tests/cross.sh` first, or pass TABLES FRAMES)");
            std::process::exit(1)
        })
    };
    let table_bytes = read(tables);
    let stream = read(frames);
    let mut decoder = Decoder::new();
    let frames: Vec<SensorFrame> =
        stream.iter().filter_map(|&b| decoder.push(b).and_then(|r| r.ok()?.message().ok())).collect();
    let table = Table::load(&table_bytes).expect("the tables load");
    let (n, s) = (u64::from(table.header.states), u64::from(table.header.sections));
    let mut best = f64::INFINITY;
    for _ in 0..20 {
        let mut controller = Controller::new(table.clone()).expect("the tables run");
        let t = Instant::now();
        for f in &frames {
            black_box(controller.tick(black_box(f)));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let flops = 2 * flops_per_plane(n, s) + FLOPS_ATTITUDE;
    println!(
        "{} ticks of {} ({n} states, {s} sections per channel, 2 planes): {:.0} ns per tick (best of 20); \
         {flops} floating-point operations per tick",
        frames.len(),
        table.header.vehicle,
        best / frames.len() as f64 * 1e9
    );
}
