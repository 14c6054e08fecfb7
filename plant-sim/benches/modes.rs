//! Benchmark: the lowest 10 flexible modes of a 200-node beam (400 DOF) at 100 flight times.
//!
//! Target (issue 2): 0.5 s on one core for the 100 times. Beside it, the dense symmetric
//! eigen-solve of the same matrices (nalgebra, L^-1 K L^-T), measured in the same run.
//! Run: `cargo bench -p plant-sim --bench modes`. Figures go to docs/PERFORMANCE.md.

use plant_sim::{Model, Vehicle, modes};
use std::path::Path;
use std::time::Instant;

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let mut vehicle = Vehicle::load(&path).expect("example loads");
    vehicle.spec.structure.elements = Some(199);
    let model = Model::new(&vehicle);
    let times: Vec<f64> = (0..100).map(|i| 150.0 * f64::from(i) / 99.0).collect();

    // Banded shift-invert Lanczos, one independent solve per time (assembly included).
    let best_of = |runs: usize, f: &dyn Fn()| {
        (0..runs)
            .map(|_| {
                let t0 = Instant::now();
                f();
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let banded = best_of(5, &|| {
        for &t in &times {
            let set = modes::solve(model.beam(t), 10, t).expect("solves");
            std::hint::black_box(set);
        }
    });
    // The same with MAC tracking from lift-off (steps of at most 1 s: 151 solves).
    let tracked = best_of(3, &|| {
        std::hint::black_box(model.modes(&times, 10).expect("tracks"));
    });
    // Assembly alone, to separate it from the eigen-solve.
    let assembly = best_of(5, &|| {
        for &t in &times {
            std::hint::black_box(model.beam(t));
        }
    });
    // Dense reference on a few of the same matrices.
    let dense_times = [0.0, 50.0, 100.0, 150.0];
    let t0 = Instant::now();
    let mut worst_rel = 0.0_f64;
    for &t in &dense_times {
        let beam = model.beam(t);
        let dense = modes::dense_frequencies(&beam, 10).expect("dense solve");
        let set = modes::solve(beam, 10, t).expect("solves");
        let mut banded: Vec<f64> = set.modes.iter().map(|m| m.omega_rad_s).collect();
        banded.sort_by(f64::total_cmp);
        for (b, d) in banded.iter().zip(&dense) {
            worst_rel = worst_rel.max((b - d).abs() / d);
        }
    }
    let dense_per_time = t0.elapsed().as_secs_f64() / dense_times.len() as f64;

    println!("lowest 10 flexible modes, 200-node beam (400 DOF), Kestrel-2 mass at 100 flight times");
    println!(
        "  banded Lanczos, 100 independent solves : {:8.1} ms total, {:6.3} ms per time (assembly {:.3} ms)",
        banded * 1e3,
        banded * 10.0,
        assembly * 10.0
    );
    println!("  banded Lanczos, tracked by MAC          : {:8.1} ms total (151 solves)", tracked * 1e3);
    println!(
        "  dense SymmetricEigen, same matrices     : {:8.1} ms per time, {:8.1} ms for 100 times",
        dense_per_time * 1e3,
        dense_per_time * 100.0 * 1e3
    );
    println!("  speed-up over dense                     : {:8.0}x", dense_per_time * 100.0 / banded);
    println!("  largest relative frequency difference   : {worst_rel:.1e}");
    println!("  target: 100 times in <= 500 ms on one core");
}
