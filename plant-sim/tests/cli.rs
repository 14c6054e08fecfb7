//! The `plant-sim` command line: a run with its summary and log, the CSV converter, and bad
//! wind files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

fn plant_sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plant-sim")).args(args).output().unwrap()
}

#[test]
fn run_summary_log_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let csv = dir.path().join("run.csv");
    let vehicle = examples().join("launcher/kestrel2.toml");
    let wind = examples().join("wind/design-wind.toml");
    let out = plant_sim(&[
        "run",
        vehicle.to_str().unwrap(),
        "--duration",
        "20",
        "--seed",
        "3",
        "--wind",
        wind.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["duration_s"], 20.0);
    assert_eq!(summary["steps"], 20_000);
    assert_eq!(summary["finite"], true);
    let out = plant_sim(&["csv", log.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for name in ["t_s", "altitude_m", "alpha_deg", "eta_pitch_1", "gyro0_y_rad_s", "ins_q_w"] {
        assert!(header.contains(&name), "{name}");
    }
    // One row per 10 ms controller tick.
    assert_eq!(text.lines().count(), 1 + 2000);
}

fn bad_wind(toml: &str, csv: Option<&str>) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("wind.toml"), toml).unwrap();
    if let Some(c) = csv {
        std::fs::write(dir.path().join("p.csv"), c).unwrap();
    }
    let vehicle = examples().join("launcher/kestrel2.toml");
    let out = plant_sim(&[
        "run",
        vehicle.to_str().unwrap(),
        "--duration",
        "1",
        "--wind",
        dir.path().join("wind.toml").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    err
}

#[test]
fn bad_wind_files_get_one_line_errors() {
    let err = bad_wind("profile = \"p.csv\"\n", Some("altitude_m,speed_m_s\n0,5\n"));
    assert!(err.contains("p.csv") && err.contains("missing column `direction_deg`"), "{err}");
    let err = bad_wind("profile = \"p.csv\"\n", Some("altitude_m,speed_m_s,direction_deg\n0,5,270\n0,6,270\n"));
    assert!(err.contains("p.csv: line 3, column `altitude_m`") && err.contains("does not increase"), "{err}");
    let err = bad_wind(
        "[[gusts]]\naltitude_m = 9000.0\nlength_m = -5.0\namplitude_m_s = 10.0\ndirection_deg = 270.0\n",
        None,
    );
    assert!(err.contains("wind.toml: line 3, field `gusts[0].length_m`") && err.contains("must be positive"), "{err}");
    let err = bad_wind("[turbulence]\nsigmma_m_s = 1.0\n", None);
    assert!(err.contains("wind.toml") && err.contains("unknown field `sigmma_m_s`"), "{err}");
    let err = bad_wind("[turbulence]\nsigma_m_s = nan\n", None);
    assert!(err.contains("turbulence.sigma_m_s"), "{err}");
}

#[test]
fn bad_log_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.log");
    std::fs::write(&log, b"not a log").unwrap();
    let out = plant_sim(&["csv", log.to_str().unwrap(), "-o", dir.path().join("x.csv").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a plant-sim log"));
    assert!(!dir.path().join("x.csv").exists());
}

#[test]
fn a_vehicle_without_engines_has_nothing_to_fly() {
    let beam = examples().join("beam/uniform-beam.toml");
    let out = plant_sim(&["run", beam.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("uniform-beam.toml") && err.contains("no engines"), "{err}");
}

#[test]
fn the_command_digest_repeats_with_the_seed() {
    let vehicle = examples().join("launcher/kestrel2.toml");
    let digest = |seed: &str| {
        let out = plant_sim(&["run", vehicle.to_str().unwrap(), "--duration", "3", "--seed", seed, "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["command_digest"].as_str().unwrap().to_string()
    };
    let a = digest("4");
    assert_eq!(a.len(), 16);
    assert_eq!(a, digest("4"));
    assert_ne!(a, digest("5"));
}

#[test]
fn bad_tables_are_refused_with_their_code() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = examples().join("launcher/kestrel2.toml");
    let tables = dir.path().join("tables.bin");
    std::fs::write(&tables, [7u8, 0, 1, 2, 3]).unwrap();
    let out = plant_sim(&["run", vehicle.to_str().unwrap(), "--duration", "1", "--tables", tables.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("tables.bin") && err.contains("Truncated (code 1)"), "{err}");
}

/// `--record-frames` writes the frames the controller received as a framed stream: every frame
/// decodes, in order, one per controller tick; and a `--pil` socket nobody serves is a one-line
/// error naming it.
#[test]
fn recorded_frames_replay_and_a_missing_processor_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = examples().join("launcher/kestrel2.toml");
    let frames = dir.path().join("frames.bin");
    let out =
        plant_sim(&["run", vehicle.to_str().unwrap(), "--duration", "2", "--record-frames", frames.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut decoder = fc_core::frame::Decoder::new();
    let decoded: Vec<fc_core::msg::SensorFrame> = std::fs::read(&frames)
        .unwrap()
        .iter()
        .filter_map(|&b| decoder.push(b).map(|r| r.unwrap().message().unwrap()))
        .collect();
    // 100 Hz over 2 s.
    assert_eq!(decoded.len(), 200);
    assert!(decoded.windows(2).all(|w| w[1].sequence == w[0].sequence + 1 && w[1].time_us == w[0].time_us + 10_000));
    let socket = dir.path().join("nobody.sock");
    let out = plant_sim(&["run", vehicle.to_str().unwrap(), "--duration", "1", "--pil", socket.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.lines().count() == 1 && err.contains("nobody.sock"), "{err}");
}

/// `--j2` and `--rotating-earth` reach the plant: each changes the flight (its final state),
/// and by the size its physics gives over 30 s (J2: about 1e-3 of gravity, metres; the
/// rotating Earth: the launch site's 408 m/s east, so the inertial speed grows by that order).
#[test]
fn the_environment_flags_change_the_flight() {
    let vehicle = examples().join("launcher/kestrel2.toml");
    let fly = |flag: Option<&str>| {
        let mut args = vec!["run", vehicle.to_str().unwrap(), "--duration", "30", "--no-noise", "--json"];
        args.extend(flag);
        let out = plant_sim(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (s["final_altitude_m"].as_f64().unwrap(), s["final_speed_m_s"].as_f64().unwrap())
    };
    let (h0, v0) = fly(None);
    let (h_j2, v_j2) = fly(Some("--j2"));
    let (_, v_rot) = fly(Some("--rotating-earth"));
    assert!((h_j2 - h0).abs() > 0.05 && (h_j2 - h0).abs() < 20.0, "J2 moved the altitude {} m", h_j2 - h0);
    assert!((v_j2 - v0).abs() < 1.0);
    assert!(v_rot - v0 > 200.0 && v_rot - v0 < 450.0, "the rotating Earth added {} m/s", v_rot - v0);
}
