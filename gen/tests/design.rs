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
        let wind = examples().join("../wind/design-wind.toml");
        let out = design(dir.path(), &["--allow-violations", "--wind", wind.to_str().unwrap()]);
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
fn the_design_closes_with_two_passing_flights_of_the_tables() {
    let (dir, out) = run_once();
    let flights: Value = serde_json::from_slice(&std::fs::read(dir.path().join("flights.json")).unwrap()).unwrap();
    let f = flights.as_array().unwrap();
    assert_eq!(f.len(), 2);
    assert_eq!((f[0]["case"].as_str(), f[1]["case"].as_str()), (Some("calm"), Some("design-wind.toml")));
    for flight in f {
        assert_eq!(flight["pass"], true);
        assert_eq!(flight["exceeded"].as_array().map(Vec::len), Some(0));
        assert!(flight["summary"]["max_gimbal_deg"].as_f64().unwrap() < 6.0);
        assert_eq!(flight["command_digest"].as_str().unwrap().len(), 16);
    }
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("verification flights") && text.contains(f[1]["command_digest"].as_str().unwrap()));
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

#[test]
fn fc_core_flies_the_tables_through_the_design_wind_deterministically() {
    let (dir, _) = run_once();
    let bytes = std::fs::read(dir.path().join("tables.bin")).unwrap();
    let v = plant_sim::Vehicle::load(&examples().join("kestrel2.toml")).unwrap();
    let model = plant_sim::Model::new(&v);
    let coefficients = plant_sim::coefficients::Coefficients::new(&model, v.spec.design.bending_modes).unwrap();
    let wind = plant_sim::wind::Wind::load(&examples().join("../wind/design-wind.toml")).unwrap();
    let run = |seed| lvgen::flight::fly(&model, &coefficients, &bytes, &wind, seed).unwrap();
    let (s, digest) = run(1);
    assert!(s.finite && s.duration_s > 150.0, "{s:?}");
    // Through the 60 m/s shear and the gust at max q: well inside the 6 deg gimbal limit, and
    // the loads below those of the baseline PD loop on the same wind (q-alpha 3591 Pa rad,
    // gimbal 1.72 deg; docs/PERFORMANCE.md and README).
    assert!(s.max_gimbal_deg < 3.0, "{}", s.max_gimbal_deg);
    assert!(s.max_q_alpha_pa_rad < 3591.0, "{}", s.max_q_alpha_pa_rad);
    assert!(s.max_alpha_deg < 10.0, "{}", s.max_alpha_deg);
    // Within every limit of the vehicle file, and no faulted command.
    assert_eq!(s.exceeded(&v.spec.limits, 6.0), Vec::<String>::new());
    assert!(v.spec.limits.q_alpha_pa_rad.is_some() && s.max_attitude_error_deg > 0.0);
    // The same seed gives the same command stream, and the same one as `gen design`'s own
    // verification flight through this wind; another seed (turbulence, noise) another.
    let flights: Value = serde_json::from_slice(&std::fs::read(dir.path().join("flights.json")).unwrap()).unwrap();
    assert_eq!(flights[1]["command_digest"].as_str().unwrap(), format!("{digest:016x}"));
    assert_eq!(run(1).1, digest);
    assert_ne!(run(2).1, digest);
}

/// fc-core's tick (f32) against an independent f64 implementation of the same controller
/// equations on the written tables: program, attitude error, reference subtraction, interpolated
/// filters, LQR, limits and predictor, over half a second between two schedule points.
#[test]
fn the_tick_matches_an_f64_reimplementation_of_the_tables() {
    use nalgebra::{DMatrix, UnitQuaternion, Vector3};
    let (dir, _) = run_once();
    let bytes = std::fs::read(dir.path().join("tables.bin")).unwrap();
    let table = Table::load(&bytes).unwrap();
    let n = usize::from(table.header.states);
    let points: Vec<_> = (0..table.points()).map(|i| table.point(i).unwrap()).collect();
    let program: Vec<_> = (0..table.program_len()).map(|i| table.program(i).unwrap()).collect();
    let mut tick = fc_core::tick::Controller::new(Table::load(&bytes).unwrap()).unwrap();
    let lerp = |a: f64, b: f64, f: f64| a + f * (b - a);
    let elevation = |t: f64| {
        let k = program.iter().rposition(|p| f64::from(p.time_s) <= t).unwrap();
        let (a, b) = (program[k], program[(k + 1).min(program.len() - 1)]);
        let span = f64::from(b.time_s - a.time_s);
        let f = if span > 0.0 { ((t - f64::from(a.time_s)) / span).clamp(0.0, 1.0) } else { 0.0 };
        lerp(f64::from(a.elevation_rad), f64::from(b.elevation_rad), f)
    };
    let mut x = [DMatrix::<f64>::zeros(n, 1), DMatrix::<f64>::zeros(n, 1)];
    let mut hist = [[[[0.0f64; 4]; 2]; 2]; 2]; // plane, channel, section: x1 x2 y1 y2
    let mut worst = 0.0f64;
    let mut u_prev = [0.0f64; 2];
    // The commanded engine: the S1 cluster, the second in the vehicle file.
    let engine = (0..8).find(|e| table.limits.engines & (1 << e) != 0).unwrap();
    assert_eq!(engine, 1);
    for k in 0..50u32 {
        let t_us = 60_000_000 + u64::from(k) * 10_000;
        let t = t_us as f64 * 1e-6;
        let reference =
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, elevation(t) - std::f64::consts::FRAC_PI_2, 0.0));
        let wobble = Vector3::new(0.0, 2e-3 * (3.0 * t).sin(), 1e-3 * (5.0 * t).cos());
        let q = reference * UnitQuaternion::from_scaled_axis(wobble);
        let gyro = [0.0, 1e-3 * (4.0 * t).cos(), -2e-3 * (2.0 * t).sin()];
        let mut frame = fc_core::msg::SensorFrame {
            sequence: k,
            time_us: t_us,
            attitude: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
            // Both of the example's gyros, reading alike (the tables use both).
            valid: fc_core::msg::valid::INS | fc_core::msg::valid::GYRO0 | fc_core::msg::valid::GYRO0 << 1,
            ..Default::default()
        };
        frame.gyro_rad_s[0] = gyro.map(|g| g as f32);
        frame.gyro_rad_s[1] = frame.gyro_rad_s[0];
        let got = tick.tick(&frame);
        assert_eq!(got.mode, fc_core::msg::Mode::Nominal);
        // The f64 reference: frame values as the tick sees them (f32), arithmetic in f64.
        let tf = f64::from(t_us as f32 * 1e-6);
        let i = points.iter().rposition(|p| f64::from(p.time_s) <= tf).unwrap();
        let (lo, hi) = (&points[i], &points[i + 1]);
        let f = (tf - f64::from(lo.time_s)) / f64::from(hi.time_s - lo.time_s);
        let [qw, qx, qy, qz] = frame.attitude.map(f64::from);
        let measured = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz));
        let e = (reference.inverse() * measured).scaled_axis();
        for p in 0..2 {
            let (a, b) = (&lo.planes[p], &hi.planes[p]);
            let m = |va: &[f32], vb: &[f32], r: usize, c: usize| {
                DMatrix::from_fn(r, c, |ri, ci| lerp(f64::from(va[ri * c + ci]), f64::from(vb[ri * c + ci]), f))
            };
            let raw = [e[p + 1], f64::from(frame.gyro_rad_s[0][p + 1])];
            let mut y = [0.0; 2];
            for ch in 0..2 {
                let mut v = raw[ch] - lerp(f64::from(a.y_ref[ch]), f64::from(b.y_ref[ch]), f);
                for (s, (qa, qb)) in a.filters[ch].iter().zip(&b.filters[ch]).enumerate() {
                    let cb = [0, 1, 2].map(|j| lerp(f64::from(qa.b[j]), f64::from(qb.b[j]), f));
                    let ca = [0, 1].map(|j| lerp(f64::from(qa.a[j]), f64::from(qb.a[j]), f));
                    let h = &mut hist[p][ch][s];
                    let out = cb[0] * v + cb[1] * h[0] + cb[2] * h[1] - ca[0] * h[2] - ca[1] * h[3];
                    *h = [v, h[0], out, h[2]];
                    v = out;
                }
                y[ch] = v;
            }
            let (am, bm, cm, km, lm) = (
                m(&a.a, &b.a, n, n),
                m(&a.b, &b.b, n, 1),
                m(&a.c, &b.c, 2, n),
                m(&a.k, &b.k, 1, n),
                m(&a.l, &b.l, n, 2),
            );
            let dm = DMatrix::from_fn(2, 1, |r, _| lerp(f64::from(a.d[r]), f64::from(b.d[r]), f));
            let u_ref = lerp(f64::from(a.u_ref), f64::from(b.u_ref), f);
            let step = f64::from(table.limits.gimbal_rate_rad_s) / f64::from(table.header.rate_hz);
            let limit = f64::from(table.limits.gimbal_rad);
            let u = (u_ref - (&km * &x[p])[(0, 0)]).clamp(u_prev[p] - step, u_prev[p] + step).clamp(-limit, limit);
            u_prev[p] = u;
            let du = u - u_ref;
            let innovation = DMatrix::from_row_slice(2, 1, &y) - &cm * &x[p] - &dm * du;
            x[p] = &am * &x[p] + &bm * du + &lm * innovation;
            let diff = (f64::from(got.gimbal_rad[engine][p]) - u).abs();
            worst = worst.max(diff);
        }
    }
    // f32 against f64 through 50 ticks of a 13-state predictor (2e-8 rad here, commands of
    // about 5e-4 rad): agreement to f32 rounding.
    assert!(worst < 2e-7, "largest command difference {worst:e} rad");
}
