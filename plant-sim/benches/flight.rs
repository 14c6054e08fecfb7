//! Benchmark: the closed-loop flexible flight of the example launcher's first-stage burn.
//!
//! Kestrel-2 with 4 bending modes per plane, every tank sloshing in both planes (6 pendulums
//! in stage 1, 2 harmonics in the first-stage tanks), 50 aerodynamic strips, 1 ms RK4, four
//! sensors, the baseline controller at 100 Hz, in calm air and in Dryden and von Kármán
//! turbulence (what the three shaping filters cost a step). Target (issue 3): at least 1000
//! times faster than real time on one core (150 s in under 0.15 s).
//! Run: `cargo bench -p plant-sim --bench flight`. Figures go to docs/PERFORMANCE.md.

use plant_sim::baseline::Baseline;
use plant_sim::coefficients::Coefficients;
use plant_sim::scenario::Scenario;
use plant_sim::sim::Simulation;
use plant_sim::turbulence::{Spectrum, Turbulence};
use plant_sim::{Model, Vehicle};
use std::path::Path;
use std::time::Instant;

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let vehicle = Vehicle::load(&path).expect("example loads");
    let t0 = Instant::now();
    let model = Model::new(&vehicle);
    let coefficients = Coefficients::new(&model, 4).expect("coefficients");
    let setup = t0.elapsed().as_secs_f64();
    let duration = 150.0;
    // The best of five flights: seconds and steps.
    let fly = |turbulence: Option<Turbulence>| {
        let mut best = f64::INFINITY;
        let mut steps = 0;
        for _ in 0..5 {
            let mut scenario = Scenario::nominal(&model, duration);
            scenario.wind.turbulence = turbulence;
            let mut controller = Baseline::new(&model, &coefficients, scenario.controller_period_us as f64 * 1e-6);
            let mut sim = Simulation::new(&model, &coefficients, scenario);
            let t = Instant::now();
            let summary = sim.run(&mut controller, None);
            best = best.min(t.elapsed().as_secs_f64());
            steps = summary.steps;
            assert!(summary.finite);
        }
        (best, steps)
    };
    println!("closed-loop flexible flight, Kestrel-2 first stage, 150 s at 1 ms RK4");
    println!("  4 bending modes per plane, 6 slosh pendulums x 2 planes, 50 aero strips, 4 sensors");
    let turbulent = |model| Some(Turbulence { sigma_m_s: 1.0, length_m: None, model });
    for (name, turbulence) in
        [("calm air", None), ("Dryden", turbulent(Spectrum::Dryden)), ("von Karman", turbulent(Spectrum::VonKarman))]
    {
        let (best, steps) = fly(turbulence);
        println!(
            "  run, {name:<10}: {:8.1} ms, {:.3} us per step, {:.0}x faster than real time ({steps} steps)",
            best * 1e3,
            best / steps as f64 * 1e6,
            duration / best
        );
    }
    println!("  setup (model, coefficients on a 1 s grid, once per vehicle): {:.1} ms", setup * 1e3);
    println!("  target: >= 1000x real time (150 s in <= 150 ms)");
    println!(
        "  peers on this machine class (issue 3): JSBSim ~6.7 us/step rigid, Basilisk ~52 us/step with 3 slosh masses, RocketPy ~255 us/step rigid"
    );
}
