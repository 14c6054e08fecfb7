//! The cost of the process boundary: the example's first-stage burn (151 s, 15,100 ticks) flown
//! with fc-core in process, then in a second process over iceoryx2 in lockstep, then (when the
//! firmware is built) on the emulated flight processor behind the bridge. Prints wall time,
//! ticks per second, the added cost per tick and the round-trip distribution.
//!
//! `cargo build --release --bins && cargo bench -p tests --bench lockstep` (figures in
//! docs/PERFORMANCE.md). Each flight is run three times and the fastest kept.

use serde_json::Value;
use tests::{example, example_tables, run};

fn fly(extra: &[&str]) -> Value {
    let vehicle = example("launcher/kestrel2.toml");
    let wind = example("wind/design-wind.toml");
    let mut args = vec![
        "run",
        vehicle.to_str().unwrap(),
        "--tables",
        example_tables().to_str().unwrap(),
        "--wind",
        wind.to_str().unwrap(),
        "--json",
    ];
    args.extend(extra);
    let out = run("plant-sim", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn best_of_three(extra: &[&str]) -> Value {
    (0..3)
        .map(|_| fly(extra))
        .min_by(|a, b| a["wall_s"].as_f64().unwrap().total_cmp(&b["wall_s"].as_f64().unwrap()))
        .unwrap()
}

fn main() {
    let local = best_of_three(&["--controller", "in-process"]);
    let ticks = local["ticks"].as_f64().unwrap();
    let local_s = local["wall_s"].as_f64().unwrap();
    println!("in process:  {:.3} s for {ticks} ticks, {:.0} ticks/s", local_s, ticks / local_s);
    let mut runs = vec![("ipc", best_of_three(&["--controller", "ipc"]))];
    let firmware = tests::root().join("fc-core/firmware/target/thumbv7em-none-eabihf/release/serve");
    if firmware.is_file() {
        runs.push(("pil", fly(&["--controller", "pil", "--firmware", firmware.to_str().unwrap()])));
    } else {
        println!("pil: skipped, no firmware at {} (tests/cross.sh builds it)", firmware.display());
    }
    for (name, json) in runs {
        let wall_s = json["wall_s"].as_f64().unwrap();
        let added_us = (wall_s - local_s) / ticks * 1e6;
        let l = &json["link"]["latency_ns"];
        let us = |k: &str| l[k].as_f64().unwrap() * 1e-3;
        println!(
            "{name:<4} {wall_s:.3} s for {ticks} ticks, {:.0} ticks/s, {added_us:.1} us a tick more than in process; \
             round trip median {:.1} us, p99 {:.1} us, max {:.1} us; digest {} (in process {})",
            ticks / wall_s,
            us("median_ns"),
            us("p99_ns"),
            us("max_ns"),
            json["command_digest"],
            local["command_digest"]
        );
    }
}
