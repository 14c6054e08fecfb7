//! `gen design`'s closing verification flight is the flight a user gets from `plant-sim run
//! --tables`: the digest `flights.json` records for the calm case equals that of the release
//! `plant-sim` flying the same tables, through its own command line and code path
//! (plant-sim/src/bin), not the design's.

use serde_json::Value;
use tests::{example, example_tables, run};

#[test]
fn the_design_s_calm_flight_is_plant_sim_s() {
    let tables = example_tables();
    let flights: Value =
        serde_json::from_slice(&std::fs::read(tables.with_file_name("flights.json")).unwrap()).unwrap();
    let calm = flights.as_array().unwrap().iter().find(|f| f["case"] == "calm").expect("a calm case");
    let vehicle = example("launcher/kestrel2.toml");
    let out = run("plant-sim", &["run", vehicle.to_str().unwrap(), "--tables", tables.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["command_digest"], calm["command_digest"], "plant-sim and gen design's calm flight");
    assert_eq!(json["duration_s"], calm["summary"]["duration_s"]);
}
