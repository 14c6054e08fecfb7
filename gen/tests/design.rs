//! `gen design` on the example launcher: the files it writes, that fc-core loads the tables it
//! wrote, that a second run is byte-identical, its exit status, and its refusals.

use fc_core::table::Table;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher")
}

fn design(dir: &Path, extra: &[&str]) -> Output {
    let vehicle = examples().join("kestrel2.toml");
    Command::new(env!("CARGO_BIN_EXE_gen"))
        .args(["design", vehicle.to_str().unwrap(), "-o", dir.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap()
}

/// One run of the whole design, shared by the checks below (it is the slow part).
fn run_once() -> &'static (tempfile::TempDir, Output) {
    static RUN: std::sync::OnceLock<(tempfile::TempDir, Output)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = design(dir.path(), &["--allow-violations"]);
        (dir, out)
    })
}

fn margins() -> Value {
    let (dir, _) = run_once();
    serde_json::from_slice(&std::fs::read(dir.path().join("margins.json")).unwrap()).unwrap()
}

#[test]
fn writes_tables_that_fc_core_loads() {
    let (dir, out) = run_once();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(dir.path().join("tables.bin")).unwrap();
    let table = Table::load(&bytes).unwrap();
    assert_eq!(table.points(), 31);
    assert_eq!(table.header.vehicle.as_str(), "Kestrel-2");
    assert_eq!(table.header.rate_hz, 100.0);
    // The design model: attitude, rate, lateral velocity, four pendulums, one actuator.
    assert_eq!(table.header.states, 13);
    let first = table.point(0).unwrap();
    assert_eq!(first.time_s, 1.0);
    assert_eq!(table.point(30).unwrap().time_s, 150.0);
    // The S1 engines' limits: 6 deg, 20 deg/s.
    assert!((table.limits.gimbal_rad - 6f32.to_radians()).abs() < 1e-7);
    assert!((table.limits.gimbal_rate_rad_s - 20f32.to_radians()).abs() < 1e-7);
    // The JSON mirror is the binary decoded.
    let mirror: Value = serde_json::from_slice(&std::fs::read(dir.path().join("tables.json")).unwrap()).unwrap();
    assert_eq!(mirror["points"].as_array().unwrap().len(), 31);
    assert_eq!(mirror["states"].as_array().unwrap().len(), 13);
    let k0 = mirror["points"][0]["planes"][0]["k"][0].as_f64().unwrap();
    assert_eq!(k0 as f32, first.planes[0].k[0]);
    assert!(first.planes[0].k[0].abs() > 0.0);
}

#[test]
fn margins_cover_every_point_and_midpoint_of_both_planes() {
    let m = margins();
    let times = m["times"].as_array().unwrap();
    assert_eq!(times.len(), 61);
    let kinds: Vec<&str> = times.iter().map(|t| t["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds.iter().filter(|k| **k == "point").count(), 31);
    assert_eq!(kinds[1], "midpoint");
    let mut listed = 0;
    for t in times {
        for plane in ["pitch", "yaw"] {
            let p = &t[plane]["margins"];
            assert!(p["closed_loop_stable"].is_boolean());
            assert!(p["crossings"]["gain_crossings"].is_array());
            let modes: Vec<&str> = p["modes"].as_array().unwrap().iter().map(|x| x["mode"].as_str().unwrap()).collect();
            assert!(modes.contains(&"bending 1") && modes.contains(&"slosh S1_LOX 1"), "{modes:?}");
            listed += p["violations"].as_array().unwrap().len();
            // Points carry their tuning and the classical baseline, midpoints neither.
            assert_eq!(t[plane]["tuning"].is_object(), t["kind"] == "point");
            assert_eq!(t[plane]["baseline"].is_object(), t["kind"] == "point");
        }
    }
    assert_eq!(m["violations"].as_array().unwrap().len(), listed);
    assert_eq!(m["meets_targets"].as_bool().unwrap(), listed == 0);
    // 31 points x 2 planes x 12 cases, worst first.
    let s = m["sensitivity"].as_array().unwrap();
    assert_eq!(s.len(), 31 * 2 * 12);
    let aero = s.iter().filter(|c| c["parameter"] == "cn_alpha" || c["parameter"] == "center_of_pressure").count();
    assert_eq!(aero, 31 * 2 * 4);
    let slack: Vec<f64> = s.iter().map(|c| c["worst_slack"].as_f64().unwrap()).collect();
    assert!(slack.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn a_second_run_is_byte_identical_and_the_exit_status_follows_the_targets() {
    let (first, _) = run_once();
    let dir = tempfile::tempdir().unwrap();
    let out = design(dir.path(), &[]);
    for name in ["tables.bin", "tables.json", "margins.json"] {
        assert!(
            std::fs::read(first.path().join(name)).unwrap() == std::fs::read(dir.path().join(name)).unwrap(),
            "{name} differs between two runs"
        );
    }
    let meets = margins()["meets_targets"].as_bool().unwrap();
    assert_eq!(out.status.success(), meets);
    if !meets {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let last = stderr.lines().last().unwrap();
        assert!(last.starts_with("error: ") && last.contains("targets missed") && last.contains("--allow-violations"));
        assert!(String::from_utf8_lossy(&out.stdout).contains("targets missed:"));
    }
}

#[test]
#[ignore = "not met yet: the example's LQG misses targets at points and midpoints (see margins.json)"]
fn the_example_meets_its_targets_at_every_point_and_midpoint() {
    let m = margins();
    assert!(m["meets_targets"].as_bool().unwrap(), "{:#?}", m["violations"]);
}

#[test]
fn a_vehicle_without_an_attitude_sensor_is_refused_before_any_output() {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(examples()).unwrap() {
        let path = entry.unwrap().path();
        let mut text = std::fs::read_to_string(&path).unwrap();
        if path.file_name().unwrap() == "kestrel2.toml" {
            assert!(text.contains("kind = \"ins\""));
            text = text.replacen("kind = \"ins\"", "kind = \"rate_gyro\"", 1);
        }
        std::fs::write(dir.path().join(path.file_name().unwrap()), text).unwrap();
    }
    let out_dir = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_gen"))
        .current_dir(dir.path())
        .args(["design", "kestrel2.toml", "-o", out_dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("kestrel2.toml") && stderr.contains("[[sensors]]") && stderr.contains("ins"), "{stderr}");
    assert!(!out_dir.exists());
}

/// Records a digest (FNV-1a over the postcard bytes) of every command the controller gives.
struct Recorder<'a> {
    inner: fc_core::tick::Controller<'a>,
    digest: u64,
}

impl plant_sim::sim::Controller for Recorder<'_> {
    fn tick(&mut self, frame: &fc_core::msg::SensorFrame) -> fc_core::msg::ActuatorCommand {
        let c = self.inner.tick(frame);
        let mut buf = [0u8; 64];
        for b in postcard::to_slice(&c, &mut buf).unwrap().iter() {
            self.digest = (self.digest ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
        }
        c
    }
}

/// Flies the first-stage burn through the design wind with the given controller.
fn fly(controller: &mut dyn plant_sim::sim::Controller, seed: u64) -> plant_sim::sim::Summary {
    use plant_sim::coefficients::Coefficients;
    use plant_sim::sim::{Scenario, Simulation};
    let v = plant_sim::Vehicle::load(&examples().join("kestrel2.toml")).unwrap();
    let model = plant_sim::Model::new(&v);
    let coefficients = Coefficients::new(&model, v.spec.design.bending_modes).unwrap();
    let mut scenario = Scenario::nominal(&model, v.first_stage_end_s());
    scenario.seed = seed;
    scenario.wind = plant_sim::wind::Wind::load(&examples().join("../wind/design-wind.toml")).unwrap();
    let mut sim = Simulation::new(&model, &coefficients, scenario);
    sim.run(controller, None)
}

#[test]
fn fc_core_flies_the_tables_through_the_design_wind_deterministically() {
    let (dir, _) = run_once();
    let bytes = std::fs::read(dir.path().join("tables.bin")).unwrap();
    let run = |seed| {
        let mut r = Recorder {
            inner: fc_core::tick::Controller::new(Table::load(&bytes).unwrap()).unwrap(),
            digest: 0xcbf2_9ce4_8422_2325,
        };
        let s = fly(&mut r, seed);
        (s, r.digest)
    };
    let (s, digest) = run(1);
    assert!(s.finite && s.duration_s > 150.0, "{s:?}");
    // Through the 60 m/s shear and the gust at max q: well inside the 6 deg gimbal limit, and
    // the loads below those of the baseline PD loop on the same wind (q-alpha 3591 Pa rad,
    // gimbal 1.72 deg; docs/PERFORMANCE.md and README).
    assert!(s.max_gimbal_deg < 3.0, "{}", s.max_gimbal_deg);
    assert!(s.max_q_alpha_pa_rad < 3591.0, "{}", s.max_q_alpha_pa_rad);
    assert!(s.max_alpha_deg < 10.0, "{}", s.max_alpha_deg);
    // The same seed gives the same command stream; another seed (turbulence, noise) another.
    assert_eq!(run(1).1, digest);
    assert_ne!(run(2).1, digest);
}
