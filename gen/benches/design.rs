//! Benchmark of the whole `gen design` of the example launcher (issue 5 target: <= 10 s with
//! at least 30 schedule points): reference flight and linearization at 61 times, the tuning scan
//! and verification of 31 points and 30 midpoints in both planes, the classical baseline, the
//! sensitivity cases and the tables. Uses every core rayon finds (2 on the CI machine).
//! Run: `cargo bench -p gen --bench design`. Figures go to docs/PERFORMANCE.md.

use plant_sim::{Model, Vehicle};

#[path = "common.rs"]
mod common;
use common::best;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let vehicle = Vehicle::load(&path).expect("example");
    let model = Model::new(&vehicle);
    let mut points = 0;
    let t = best(3, || {
        let outcome = lvgen::design::run(&model, lvgen::synth::schedule::Method::Lqg, &|_| {}).expect("design");
        points = outcome.report.times.len();
        std::hint::black_box(outcome);
    });
    println!(
        "gen design, Kestrel-2 ({points} points and midpoints, {} threads): {:.2} s",
        rayon::current_num_threads(),
        t
    );
}
