//! `gen design` on the example launcher: the files it writes, that fc-core loads the tables it
//! wrote, that a second run is byte-identical, its exit status, and its refusals.

use fc_core::table::Table;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher")
}

/// The `gen` program these tests run: the release build when it is newer than every source it is
/// built from (`tests/run.sh` builds it first; it runs a design in two thirds of the time), else
/// this build's own.
fn gen_program() -> PathBuf {
    use std::time::{SystemTime, UNIX_EPOCH};
    fn modified(path: &Path) -> SystemTime {
        std::fs::metadata(path).and_then(|m| m.modified()).unwrap_or(UNIX_EPOCH)
    }
    fn newest(dir: &Path) -> SystemTime {
        let entries = std::fs::read_dir(dir).into_iter().flatten().flatten();
        entries
            .map(|e| if e.path().is_dir() { newest(&e.path()) } else { modified(&e.path()) })
            .max()
            .unwrap_or(UNIX_EPOCH)
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let release = root.join("target/release/gen");
    // What the gen program is built from: its crate, the two it depends on, and the manifests.
    let sources = ["gen", "plant-sim", "fc-core"]
        .iter()
        .flat_map(|c| [newest(&root.join(c).join("src")), modified(&root.join(c).join("Cargo.toml"))])
        .chain(["Cargo.toml", "Cargo.lock"].map(|f| modified(&root.join(f))))
        .max()
        .unwrap_or(UNIX_EPOCH);
    let fresh = release.is_file() && modified(&release) >= sources;
    if fresh { release } else { PathBuf::from(env!("CARGO_BIN_EXE_gen")) }
}

/// Dispersed draws per point and plane in these tests' runs of the example (the vehicle file's 40
/// are the README's run, `tests/tests/readme.rs`): enough to check the Monte Carlo's structure and
/// its independence of the thread count.
const DRAWS: usize = 10;

/// `gen design` of the example into `dir` on `threads` worker threads (rayon's pool, which
/// faer's parallel kernels share).
fn design(dir: &Path, threads: usize, extra: &[&str]) -> Output {
    let vehicle = examples().join("kestrel2.toml");
    Command::new(gen_program())
        .env("RAYON_NUM_THREADS", threads.to_string())
        .args(["design", vehicle.to_str().unwrap(), "-o", dir.to_str().unwrap(), "--draws", &DRAWS.to_string()])
        .args(extra)
        .output()
        .unwrap()
}

/// A copy of the example's folder in a temporary directory, its vehicle file edited by `edit`
/// (which must change it).
fn variant(edit: impl Fn(&str) -> String) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(examples()).unwrap() {
        let path = entry.unwrap().path();
        let mut text = std::fs::read_to_string(&path).unwrap();
        if path.file_name().unwrap() == "kestrel2.toml" {
            let edited = edit(&text);
            assert_ne!(edited, text, "the edit changed nothing");
            text = edited;
        }
        std::fs::write(dir.path().join(path.file_name().unwrap()), text).unwrap();
    }
    dir
}

/// The vehicle file's text with three schedule points. The exit-status tests below check how a
/// missed target and a failed flight are reported, and a target no tuning meets (20 dB then) cost 104 s
/// over the example's 31 points against 17 s over three.
fn short_schedule(text: &str) -> String {
    assert!(text.contains("[design]\n"), "the example has a [design] table");
    text.replacen("[design]\n", "[design]\nschedule_times_s = [1.0, 60.0, 120.0]\n", 1)
}

/// `gen design kestrel2.toml -o out` in a variant's folder, without the dispersed Monte Carlo
/// (what these runs check does not depend on it; the example's run has it).
fn design_variant(dir: &Path, extra: &[&str]) -> Output {
    Command::new(gen_program())
        .current_dir(dir)
        .args(["design", "kestrel2.toml", "-o", "out", "--draws", "0"])
        .args(extra)
        .output()
        .unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// One run of the whole design, shared by the checks below (it is the slow part).
fn run_once() -> &'static (tempfile::TempDir, Output) {
    static RUN: std::sync::OnceLock<(tempfile::TempDir, Output)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let wind = examples().join("../wind/design-wind.toml");
        let out = design(dir.path(), 2, &["--allow-violations", "--wind", wind.to_str().unwrap()]);
        (dir, out)
    })
}

fn margins() -> Value {
    let (dir, _) = run_once();
    json(&dir.path().join("margins.json"))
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
    // The design model: attitude, rate, lateral velocity, four pendulums, one actuator's rod
    // and its compliant nozzle, each with its rate.
    assert_eq!(table.header.states, 15);
    let first = table.point(0).unwrap();
    assert_eq!(first.time_s, 1.0);
    assert_eq!(table.point(30).unwrap().time_s, 150.0);
    // The S1 engines' limits: 6 deg, 20 deg/s.
    assert!((table.limits.gimbal_rad - 6f32.to_radians()).abs() < 1e-7);
    assert!((table.limits.gimbal_rate_rad_s - 20f32.to_radians()).abs() < 1e-7);
    // The JSON mirror is the binary decoded.
    let mirror: Value = json(&dir.path().join("tables.json"));
    assert_eq!(mirror["points"].as_array().unwrap().len(), 31);
    assert_eq!(mirror["states"].as_array().unwrap().len(), 15);
    let k0 = mirror["points"][0]["planes"][0]["k"][0].as_f64().unwrap();
    assert_eq!(k0 as f32, first.planes[0].k[0]);
    assert!(first.planes[0].k[0].abs() > 0.0);
}

#[test]
fn the_design_closes_with_two_passing_flights_of_the_tables() {
    let (dir, out) = run_once();
    let flights: Value = json(&dir.path().join("flights.json"));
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
    // The free play's line per mode counts the loops of loops.json that name it.
    let loops: Value = json(&dir.path().join("loops.json"));
    let naming = |mode: &str| {
        let planes = loops["points"].as_array().unwrap().iter().flat_map(|p| [&p["pitch"], &p["yaw"]]);
        planes.filter(|v| v["free_play"].as_array().unwrap().iter().any(|b| b["nearest_mode"] == mode)).count()
    };
    let n = naming("slosh S2_LOX 1");
    assert!(n > 0 && text.contains(&format!("  slosh S2_LOX 1 can be driven in {n}: ")), "{n}\n{text}");
    // The second notch leaves the free play no mode-2 band (it had 60 of the 62 loops with one),
    // and the gyro blend, which takes mode 1 out of the rate, no mode-1 band (62 of 62 without).
    assert_eq!((naming("bending 1"), naming("bending 2")), (0, 0), "{text}");
    assert!(!text.contains("bending 1 can be driven"), "{text}");
}

/// The tables are verified on each gyro alone too, as fc-core flies them when the other gyro of
/// the blend fails: every point and plane on each of the two gyros, every loop closed-loop stable,
/// and the summary says so. Measured: the forward gyro alone meets the nominal targets at 60 of
/// the 62 loops, missing by 0.03 dB; the aft gyro at 36, with bending mode 1 barely
/// phase-stabilized at 55-85 s (0.1-0.4 deg; 0.0 deg with the tables of the forward gyro alone,
/// before the blend): a weakness of the degraded mode the fallback check found.
#[test]
fn the_tables_are_verified_on_each_gyro_alone() {
    let (_, out) = run_once();
    let m = margins();
    let cases = m["fallback"].as_array().unwrap();
    assert_eq!(cases.len(), 31 * 2 * 2);
    assert!(cases.iter().all(|c| c["closed_loop_stable"] == true), "an unstable fallback");
    let met = |gyro: &str| {
        cases.iter().filter(|c| c["gyro"] == gyro && c["violations"].as_array().unwrap().is_empty()).count()
    };
    let (fwd, aft) = (met("rate gyro fwd"), met("rate gyro aft"));
    assert!(fwd >= 55 && aft >= 25, "{fwd} {aft}");
    let fwd_worst = (cases.iter().filter(|c| c["gyro"] == "rate gyro fwd"))
        .map(|c| c["worst_slack"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(fwd_worst > -0.05, "the forward gyro's worst slack {fwd_worst}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains(&format!("  rate gyro fwd: targets met at {fwd} of 62 loops, 0 unstable")), "{text}");
}

#[test]
fn margins_cover_every_point_and_midpoint_of_both_planes() {
    let m = margins();
    assert_eq!(m["method"], "lqg");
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
    // 31 points x 2 planes x 17 cases (the dispersions' extremes: both of eight parameters, the
    // lower of the two damping factors and the actuator bandwidth), worst first; 8 of them flown
    // again (both extremes of the normal-force slope, the centre of pressure, the slosh masses
    // and the inertia).
    let s = m["sensitivity"].as_array().unwrap();
    assert_eq!(s.len(), 31 * 2 * 17);
    let flown = ["cn_alpha", "center_of_pressure", "slosh_mass", "inertia"];
    let flown = s.iter().filter(|c| flown.iter().any(|f| c["parameter"] == *f)).count();
    assert_eq!(flown, 31 * 2 * 8);
    let slack: Vec<f64> = s.iter().map(|c| c["worst_slack"].as_f64().unwrap()).collect();
    assert!(slack.windows(2).all(|w| w[0] <= w[1]));
    // The dispersed Monte Carlo: every point and plane, the run's draws of 10 parameters each,
    // and every parameter ranked.
    let d = &m["dispersed"];
    let points = d["points"].as_array().unwrap();
    assert_eq!(points.len(), 31 * 2);
    for p in points {
        let draws = p["draws"].as_array().unwrap();
        assert_eq!(draws.len(), DRAWS);
        assert!(draws.iter().all(|x| x["values"].as_array().unwrap().len() == 10 && x["worst_slack"].is_number()));
    }
    assert_eq!(d["drivers"].as_array().unwrap().len(), 10);
}

/// A second run, on one thread where the first had two (the parallel loops over points,
/// planes and cases, and their reductions, must not depend on the schedule), writes the same
/// bytes.
#[test]
fn a_second_run_on_one_thread_is_byte_identical_and_the_exit_status_follows_the_targets() {
    let (first, _) = run_once();
    let dir = tempfile::tempdir().unwrap();
    let out = design(dir.path(), 1, &[]);
    for name in ["tables.bin", "tables.json", "margins.json"] {
        assert!(
            std::fs::read(first.path().join(name)).unwrap() == std::fs::read(dir.path().join(name)).unwrap(),
            "{name} differs between a run on two threads and one on one"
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

/// And the faster pendulum estimate where it meets them: docs/design.md says at all 31 points
/// (with the estimator's pendulums damped to the default 0.03, which every point records).
#[test]
fn the_example_meets_its_targets_at_every_point_and_midpoint() {
    let m = margins();
    assert!(m["meets_targets"].as_bool().unwrap(), "{:#?}", m["violations"]);
    let tunings: Vec<&serde_json::Value> = m["times"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kind"] == "point")
        .map(|t| &t["pitch"]["tuning"]["lqg"])
        .collect();
    let noise: Vec<f64> = tunings.iter().map(|t| t["slosh_rate_noise_m_s"].as_f64().unwrap()).collect();
    let [fast, slow] = lvgen::synth::schedule::SLOSH_RATE_NOISES_M_S;
    assert!(noise.iter().all(|n| *n == fast || *n == slow), "{noise:?}");
    assert_eq!(noise.iter().filter(|n| **n == fast).count(), 31, "{noise:?}");
    assert!(tunings.iter().all(|t| t["slosh_estimate_damping"].as_f64() == Some(0.03)), "{tunings:?}");
}

/// The branch the example never takes: a vehicle whose targets no tuning meets (30 dB of rigid
/// gain margin and of attenuation) and whose calm flight must exceed its limits (q-alpha 100 Pa
/// rad; the calm flight reaches more than 100) exits 1, names both counts, and still writes every
/// output with the misses listed. Measuring with the forward gyro alone (`blend_gyros = false`),
/// at max q the targets are beyond the vehicle itself: its divergence pole (0.81 rad/s) and
/// right-half-plane zeros (11.9 rad/s and above) leave any linear controller at most 20.7 dB of
/// gain margin there (`lti::limits`), and the summary says so; at lift-off, with 39 dB to spare,
/// the miss is the design's. (The gyro blend lifts that limit: `tests/blend.rs`.)
#[test]
fn a_design_that_misses_its_targets_and_a_flight_that_fails_exit_1() {
    let dir = variant(|text| {
        short_schedule(
            &text
                .replacen("notched_bending_modes = 2", "notched_bending_modes = 2\nblend_gyros = false", 1)
                .replacen("rigid_gain_margin_db = 6.0", "rigid_gain_margin_db = 30.0", 1)
                .replacen("flex_attenuation_db = 6.0", "flex_attenuation_db = 30.0", 1)
                .replacen("q_alpha_pa_rad = 4000.0", "q_alpha_pa_rad = 100.0", 1),
        )
    });
    let out = design_variant(dir.path(), &[]);
    assert_eq!(out.status.code(), Some(1));
    let margins = json(&dir.path().join("out/margins.json"));
    let flights = json(&dir.path().join("out/flights.json"));
    let violations = margins["violations"].as_array().unwrap();
    assert!(!violations.is_empty() && margins["meets_targets"] == false);
    assert!(violations.iter().any(|v| v.to_string().contains("gain margin")), "{violations:?}");
    let calm = &flights[0];
    assert_eq!((calm["case"].as_str(), calm["pass"].as_bool()), (Some("calm"), Some(false)));
    assert!(calm["summary"]["max_q_alpha_pa_rad"].as_f64().unwrap() > 100.0);
    let exceeded = calm["exceeded"].as_array().unwrap();
    assert!(exceeded.len() == 1 && exceeded[0].as_str().unwrap().starts_with("q-alpha"), "{exceeded:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let last = stderr.lines().last().unwrap();
    let counts = format!("{} targets missed, 1 verification flights failed", violations.len());
    assert!(
        last.starts_with("error: kestrel2.toml: ") && last.contains(&counts) && last.contains("--allow-violations"),
        "{last}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("targets missed:") && stdout.contains("FAIL") && stdout.contains("exceeded: q-alpha"),
        "{stdout}"
    );
    let point = |t: f64| margins["times"].as_array().unwrap().iter().find(|e| e["time_s"] == t).unwrap().clone();
    for plane in ["pitch", "yaw"] {
        let limit = point(60.0)[plane]["beyond_any_design"]["gain_margin_db"].as_f64().unwrap();
        assert!((20.0..21.5).contains(&limit), "{plane}: {limit}");
        assert!(point(1.0)[plane].get("beyond_any_design").is_none());
        assert!(stdout.contains(&format!("t = 60.00 s (point), {plane}: the vehicle's limit, beyond any design")));
    }
}

/// `--allow-violations` accepts a design whose flight fails a limit (exit 0), and the failure
/// stays on record.
#[test]
fn allow_violations_accepts_a_failed_flight_on_record() {
    let dir = variant(|text| short_schedule(&text.replacen("q_alpha_pa_rad = 4000.0", "q_alpha_pa_rad = 100.0", 1)));
    let out = design_variant(dir.path(), &["--allow-violations"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let flights = json(&dir.path().join("out/flights.json"));
    assert_eq!(flights[0]["pass"], false);
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAIL"));
}

/// `--method classical` on three schedule points: the tables carry the PD as fc-core's predictor
/// (two held measurements, `A = C = L = I`, `K` the searched gains of margins.json), the points
/// record their knobs and no baseline, the points meet their nominal targets where the search
/// reports it, and the tables fly the design wind with the full verification.
#[test]
fn the_classical_method_writes_the_pd_it_searched_and_flies_it() {
    let dir = variant(short_schedule);
    let wind = examples().join("../wind/design-wind.toml");
    let out =
        design_variant(dir.path(), &["--method", "classical", "--allow-violations", "--wind", wind.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // The example notches two modes; the classical filters hold one, and the run says so.
    assert!(stderr.contains("classical filters: 1 bending notch beside the low-pass"), "{stderr}");
    let table_bytes = std::fs::read(dir.path().join("out/tables.bin")).unwrap();
    let table = Table::load(&table_bytes).unwrap();
    assert_eq!(table.header.states, 2);
    let m = json(&dir.path().join("out/margins.json"));
    assert_eq!(m["method"], "classical");
    let points: Vec<&Value> = m["times"].as_array().unwrap().iter().filter(|t| t["kind"] == "point").collect();
    assert_eq!(points.len(), 3);
    for (i, t) in points.iter().enumerate() {
        let g = &table.point(i).unwrap().planes[0];
        let tuned = &t["pitch"]["tuning"]["classical"];
        assert_eq!(g.k.as_slice(), [tuned["kp"].as_f64().unwrap() as f32, tuned["kd"].as_f64().unwrap() as f32]);
        assert_eq!(g.a.as_slice(), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(g.l.as_slice(), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(g.b.as_slice(), [0.0, 0.0]);
        // One notch (the example notches two modes for the LQG; the classical filters hold one),
        // the low-pass, the two shaping sections.
        assert_eq!(g.filters[0].len(), 4);
        assert!(t["pitch"]["baseline"].is_null());
        let knobs = &tuned["knobs"];
        let (wn, zeta) = (knobs["wn_rad_s"].as_f64().unwrap(), knobs["zeta"].as_f64().unwrap());
        let [(wn_lo, wn_hi), (zeta_lo, zeta_hi), ..] = lvgen::synth::classical::BOUNDS;
        assert!((wn_lo..=wn_hi).contains(&wn) && (zeta_lo..=zeta_hi).contains(&zeta), "{knobs}");
    }
    // The late point (120 s) meets the nominal targets; the report lists what the others miss.
    assert_eq!(points[2]["pitch"]["margins"]["violations"].as_array().map(Vec::len), Some(0));
    let flights = json(&dir.path().join("out/flights.json"));
    for f in flights.as_array().unwrap() {
        assert_eq!(f["pass"], true, "{}", f["case"]);
    }
}

#[test]
fn a_vehicle_without_an_attitude_sensor_is_refused_before_any_output() {
    let dir = variant(|text| text.replacen("kind = \"ins\"", "kind = \"rate_gyro\"", 1));
    let out_dir = dir.path().join("out");
    let out = design_variant(dir.path(), &[]);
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
    let run = |seed| {
        lvgen::flight::fly(&model, &coefficients, &bytes, lvgen::flight::first_stage(&model, &wind, seed)).unwrap()
    };
    let (s, digest) = run(1);
    assert!(s.finite && s.duration_s > 150.0, "{s:?}");
    // Through the 60 m/s shear and the gust at max q: well inside the 6 deg gimbal limit, and
    // the loads below those of the baseline PD loop flown through the same wind and seed (the
    // README's claim).
    let baseline = {
        let mut scenario = plant_sim::scenario::Scenario::nominal(&model, v.first_stage_end_s());
        scenario.seed = 1;
        scenario.wind = wind.clone();
        let mut pd =
            plant_sim::baseline::Baseline::new(&model, &coefficients, scenario.controller_period_us as f64 * 1e-6);
        plant_sim::sim::Simulation::new(&model, &coefficients, scenario).run(&mut pd, None)
    };
    assert!(baseline.finite && baseline.duration_s == s.duration_s, "{baseline:?}");
    assert!(
        s.max_gimbal_deg < 3.0 && s.max_gimbal_deg < baseline.max_gimbal_deg,
        "{} {}",
        s.max_gimbal_deg,
        baseline.max_gimbal_deg
    );
    assert!(
        s.max_q_alpha_pa_rad < baseline.max_q_alpha_pa_rad,
        "{} {}",
        s.max_q_alpha_pa_rad,
        baseline.max_q_alpha_pa_rad
    );
    assert!(s.max_bending_eta < baseline.max_bending_eta && s.max_slosh_m < baseline.max_slosh_m, "{s:?} {baseline:?}");
    assert!(s.max_alpha_deg < 10.0, "{}", s.max_alpha_deg);
    // Within every limit of the vehicle file, and no faulted command.
    assert_eq!(s.exceeded(&v.spec.limits, 6.0), Vec::<String>::new());
    assert!(v.spec.limits.q_alpha_pa_rad.is_some() && s.max_attitude_error_deg > 0.0);
    // The same seed gives the same command stream, and the same one as `gen design`'s own
    // verification flight through this wind; another seed (turbulence, noise) another.
    let flights: Value = json(&dir.path().join("flights.json"));
    assert_eq!(flights[1]["command_digest"].as_str().unwrap(), format!("{digest:016x}"));
    assert_eq!(run(1).1, digest);
    assert_ne!(run(2).1, digest);
}

/// fc-core's tick (f32) against an independent f64 implementation of the same controller
/// equations on the written tables: program, attitude error, reference subtraction, interpolated
/// filters, LQR, limits and predictor, over five seconds that cross a schedule point (60.6 s)
/// with an attitude wobble large enough to drive the command into its rate and gimbal limits.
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
    let mut hist = [[[[0.0f64; 4]; fc_core::table::MAX_SECTIONS]; 2]; 2]; // plane, channel, section: x1 x2 y1 y2
    let mut worst = 0.0f64;
    let mut u_prev = [0.0f64; 2];
    let (mut rate_limited, mut gimbal_limited, mut segments) = (0, 0, std::collections::BTreeSet::new());
    // The commanded engine: the S1 cluster, the second in the vehicle file.
    let engine = (0..8).find(|e| table.limits.engines & (1 << e) != 0).unwrap();
    assert_eq!(engine, 1);
    let attitude =
        |t: f64| UnitQuaternion::from_scaled_axis(Vector3::new(0.0, elevation(t) - std::f64::consts::FRAC_PI_2, 0.0));
    for k in 0..500u32 {
        let t_us = 58_000_000 + u64::from(k) * 10_000;
        let t = t_us as f64 * 1e-6;
        // A wobble growing over the first second to 0.1 rad at 2 rad/s in pitch (commands
        // past the 0.105 rad gimbal limit) and 0.02 rad at 7 rad/s in yaw (past the 0.35 rad/s
        // rate limit), the gyros reading its rate.
        let grow = (t - 58.0).min(1.0);
        let (pitch, yaw) = ((0.1 * grow, 2.0), (0.02 * grow, 7.0));
        let wobble = Vector3::new(0.0, pitch.0 * (pitch.1 * t).sin(), yaw.0 * (yaw.1 * t).cos());
        let q = attitude(t) * UnitQuaternion::from_scaled_axis(wobble);
        let gyro = [0.0, pitch.0 * pitch.1 * (pitch.1 * t).cos(), -yaw.0 * yaw.1 * (yaw.1 * t).sin()];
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
        let reference = attitude(tf);
        let i = points.iter().rposition(|p| f64::from(p.time_s) <= tf).unwrap();
        segments.insert(i);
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
            let wanted = u_ref - (&km * &x[p])[(0, 0)];
            let rated = wanted.clamp(u_prev[p] - step, u_prev[p] + step);
            let u = rated.clamp(-limit, limit);
            rate_limited += usize::from(rated != wanted);
            gimbal_limited += usize::from(u != rated);
            u_prev[p] = u;
            let du = u - u_ref;
            let innovation = DMatrix::from_row_slice(2, 1, &y) - &cm * &x[p] - &dm * du;
            x[p] = &am * &x[p] + &bm * du + &lm * innovation;
            let diff = (f64::from(got.gimbal_rad[engine][p]) - u).abs();
            worst = worst.max(diff);
        }
    }
    assert!(
        segments.len() == 2 && rate_limited > 50 && gimbal_limited > 50,
        "{segments:?} {rate_limited} {gimbal_limited}"
    );
    // f32 against f64 through 500 ticks of a 13-state predictor, commands of 0.1 rad: measured
    // 1.7e-7 rad (a relative 1.7e-6, some 14 f32 roundings); 3 times that is the bound, so a
    // missed term or a wrong interpolation (1e-4 and more) fails.
    assert!(worst < 5e-7, "largest command difference {worst:e} rad");
}

/// A copy of the example with every bending mode's measured frequency times `frequency` (the
/// structure's update follows) and the modal, measured and slosh damping halved.
fn dispersed_structure(frequency: f64) -> tempfile::TempDir {
    variant(|text| {
        text.lines()
            .map(|l| {
                let scaled = |key: &str, f: f64| {
                    l.strip_prefix(key).and_then(|v| v.trim().parse::<f64>().ok()).map(|v| format!("{key}{}", v * f))
                };
                scaled("freq_hz = ", frequency)
                    .or_else(|| scaled("damping = ", 0.5))
                    .or_else(|| scaled("modal_damping = ", 0.5))
                    .or_else(|| scaled("slosh_damping = ", 0.5))
                    .unwrap_or_else(|| l.to_owned())
                    + "\n"
            })
            .collect()
    })
}

/// The design wind.
fn wind_of() -> plant_sim::wind::Wind {
    plant_sim::wind::Wind::load(&examples().join("../wind/design-wind.toml")).unwrap()
}

/// `tables` flown through the design wind on `vehicle`, with the actuators' free play and
/// friction removed when `smooth`: the summary and the command digest.
fn fly_tables(tables: &[u8], vehicle: &Path, smooth: bool) -> (plant_sim::summary::Summary, u64) {
    let wind = wind_of();
    let v = plant_sim::Vehicle::load(vehicle).unwrap();
    let model = plant_sim::Model::new(&v);
    let co = plant_sim::coefficients::Coefficients::new(&model, v.spec.design.bending_modes).unwrap();
    let mut scenario = lvgen::flight::first_stage(&model, &wind, 1);
    scenario.perturbation.smooth_actuators = smooth;
    lvgen::flight::fly(&model, &co, tables, scenario).unwrap()
}

/// The example's own tables.
fn example_tables() -> Vec<u8> {
    std::fs::read(run_once().0.path().join("tables.bin")).unwrap()
}

/// Issue 15's dispersed structures (every bending mode 20 % low, and 20 % high, with the modal,
/// measured and slosh damping halved) fly the design wind with the example's nominal tables
/// without a ringing mode, as the nominal vehicle does. The example's second notch
/// (`notched_bending_modes = 2`) is what holds the soft one: see the next test.
#[test]
fn the_dispersed_structures_fly_the_design_wind_without_ringing() {
    let tables = example_tables();
    let nominal = fly_tables(&tables, &examples().join("kestrel2.toml"), false).0;
    assert!(nominal.ringing.is_empty(), "{:?}", nominal.ringing);
    for frequency in [0.8, 1.2] {
        let vehicle = dispersed_structure(frequency);
        let flown = fly_tables(&tables, &vehicle.path().join("kestrel2.toml"), false).0;
        assert!(flown.ringing.is_empty(), "bending x{frequency}: {:?}", flown.ringing);
    }
}

/// The design that notches mode 1 only (`notched_bending_modes = 1`, the example until
/// 2026-12-25) and measures with the forward gyro alone (`blend_gyros = false`), run once for the
/// two tests below. Its bending-frequency dispersion reaches down to
/// 0.3 of the nominal frequencies, which no design can hold (the next test); with one notch the
/// design does not see the dispersion, so its tables are those of the one-notch example.
fn one_notch_design() -> &'static (tempfile::TempDir, Output) {
    static RUN: std::sync::OnceLock<(tempfile::TempDir, Output)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir =
            variant(|text| {
                let soft = r#"bending_frequency = { distribution = "uniform", low = 0.3, high = 1.2 }"#;
                text.replacen("notched_bending_modes = 2", "notched_bending_modes = 1\nblend_gyros = false", 1)
                    .replacen(&soft.replace("0.3", "0.8"), soft, 1)
            });
        let out = design_variant(dir.path(), &[]);
        (dir, out)
    })
}

/// Issue 15: a parameter dispersed beyond what any design can hold is reported as such, at the
/// top of the ranking, and `gen design` exits 1. Every bending mode at 0.3 of its frequency makes
/// the soft structure diverge under the axial load and the air load (unstable poles of 0.6-12.6
/// rad/s among right-half-plane zeros of the same sizes), and no linear controller of the loop
/// gets 3 dB of gain margin or 20 deg of phase from that plant at any schedule point
/// (`lti::limits`). The nominal design meets every target and its calm flight passes, so the
/// exit is the dispersion's alone; the other extremes (0.8 to 1.2 of the other parameters) are
/// within what a design can hold.
#[test]
fn a_dispersion_beyond_any_design_heads_the_ranking_and_exits_1() {
    let (dir, out) = one_notch_design();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let last = stderr.lines().last().unwrap();
    assert!(
        last.starts_with("error: kestrel2.toml: ")
            && last.contains("[dispersions] bending_frequency at 0.3 beyond what any design can hold"),
        "{last}"
    );
    let margins = json(&dir.path().join("out/margins.json"));
    assert!(margins["meets_targets"].as_bool().unwrap(), "{:#?}", margins["violations"]);
    let flights = json(&dir.path().join("out/flights.json"));
    assert!(flights.as_array().unwrap().iter().all(|f| f["pass"] == true), "{flights:#?}");
    let beyond = margins["beyond_any_design"].as_array().unwrap();
    assert_eq!(beyond.len(), 1, "{beyond:?}");
    let b = &beyond[0];
    assert_eq!((b["field"].as_str(), b["value"].as_f64()), (Some("bending_frequency"), Some(0.3)), "{b}");
    assert_eq!((b["loops"].as_u64(), b["of_loops"].as_u64()), (Some(62), Some(62)), "{b}");
    // The ranking: every loop's bending-frequency 0.3 case first, each with its limits below
    // the dispersed targets; then the cases a design could hold.
    let ranking = margins["sensitivity"].as_array().unwrap();
    for case in &ranking[..62] {
        assert_eq!((case["parameter"].as_str(), case["factor"].as_f64()), (Some("bending_frequency"), Some(0.3)));
        let b = &case["beyond_any_design"];
        let gm = b["gain_margin_db"].as_f64().unwrap_or(f64::INFINITY);
        let pm = b["phase_margin_deg"].as_f64().unwrap_or(f64::INFINITY);
        assert!(gm < 3.0 || pm < 20.0, "{case}");
        assert!(!b["unstable_poles_rad_s"].as_array().unwrap().is_empty(), "{case}");
    }
    assert!(ranking[62..].iter().all(|c| c.get("beyond_any_design").is_none()));
    assert!(String::from_utf8_lossy(&out.stdout).contains("dispersed beyond what any design can hold"));
}

/// The flight judges the flexible response: the soft, half-damped vehicle above, flown through the
/// design wind with the tables of a design that notches mode 1 only (`notched_bending_modes = 1`,
/// the example until 2026-12-25), fails with bending mode 2 named as ringing in pitch. The ring is
/// a limit cycle through the actuators' free play and friction, which the linear verification
/// does not model (docs/design.md): without them the same vehicle does not ring.
#[test]
fn a_ringing_bending_mode_fails_the_flight_with_its_name() {
    let (one_notch, _) = one_notch_design();
    let tables = std::fs::read(one_notch.path().join("out/tables.bin")).unwrap();
    let soft = dispersed_structure(0.8);
    let path = soft.path().join("kestrel2.toml");
    let rang = fly_tables(&tables, &path, false).0;
    assert!(rang.ringing.iter().any(|r| r.plane == "pitch" && r.mode == 2), "{:?}", rang.ringing);
    // It fails the flight against the vehicle's own limits too: the oscillation carries more
    // than the ringing floor's share of an allowable bending moment.
    let limits = plant_sim::Vehicle::load(&path).unwrap().spec.limits;
    let exceeded = rang.exceeded(&limits, 6.0);
    assert!(exceeded.iter().any(|e| e.starts_with("bending mode 2 (pitch) rings at")), "{exceeded:?} {rang:?}");
    // `gen design`'s verification flight of that vehicle says what it is: flown again without the
    // free play and friction it rings nowhere.
    let v = plant_sim::Vehicle::load(&path).unwrap();
    let flights =
        lvgen::flight::verify(&plant_sim::Model::new(&v), &tables, &[("design wind".into(), wind_of())]).unwrap();
    let flight = &flights[0].0;
    assert!(!flight.pass && flight.ringing_without_free_play == Some(Vec::new()), "{flight:?}");
    assert!(flight.render().contains("it rings nowhere: the free play's cycle"), "{}", flight.render());
    // The frequency domain's word on the call: the vehicle's own loop without the free play,
    // linearized along its flight and closed with the tables at the call's time, damps mode 2
    // (measured 0.95 of its structural damping), far above the monitor's floor: the ring is the
    // free play's alone.
    let model = plant_sim::Model::new(&v);
    let co = plant_sim::coefficients::Coefficients::new(&model, v.spec.design.bending_modes).unwrap();
    let smooth = plant_sim::scenario::Perturbation {
        smooth_actuators: true,
        ..lvgen::flight::first_stage(&model, &wind_of(), 1).perturbation
    };
    let calls: Vec<_> = rang.ringing.iter().filter(|r| r.mode == 2).cloned().collect();
    let fractions = lvgen::diagnosis::damping_fractions(&model, &co, &smooth, &tables, &calls).unwrap();
    assert!(fractions.iter().all(|f| (0.6..1.3).contains(f)), "{fractions:?}");
    // The campaign's diagnosis flies the vehicle with its actuators smoothed: that is, bit for
    // bit, the vehicle filed without free play and friction (below).
    let (smoothed, smoothed_digest) = fly_tables(&tables, &path, true);
    let text = std::fs::read_to_string(&path).unwrap();
    let without: String = text
        .lines()
        .map(|l| match l.split_once(" = ") {
            Some(("backlash_deg", _)) => "backlash_deg = 0.0".to_owned(),
            Some(("friction_n_m", _)) => "friction_n_m = 0.0".to_owned(),
            _ => l.to_owned(),
        } + "\n")
        .collect();
    assert_eq!(without.matches("backlash_deg = 0.0").count(), 2, "both engines' free play");
    std::fs::write(&path, without).unwrap();
    let (smooth, smooth_digest) = fly_tables(&tables, &path, false);
    assert!(smooth.ringing.is_empty(), "{:?}", smooth.ringing);
    assert_eq!((smoothed_digest, smoothed.max_bending_eta), (smooth_digest, smooth.max_bending_eta));
}

/// A dispersion the design does not hold (the actuator down to a tenth of its bandwidth) heads
/// the ranking: dispersed draws miss, the actuator bandwidth drives them and its one-at-a-time
/// extreme misses. The slosh frequency is held at nominal here, because on today's design its
/// +-10 % dispersion drives the misses ahead of anything else. A slower actuator adds lag and no
/// right-half-plane pole or zero, so it is not beyond any design (`lti::limits`), and the
/// dispersed misses do not gate (docs/design.md): the run exits 0 on the nominal targets.
#[test]
fn a_dispersion_the_design_does_not_hold_is_ranked_first() {
    let dir = variant(|text| {
        text.replacen(
            "actuator_bandwidth = { distribution = \"uniform\", low = 0.7, high = 1.0 }",
            "actuator_bandwidth = { distribution = \"uniform\", low = 0.1, high = 1.0 }",
            1,
        )
        .replacen(
            "slosh_frequency = { distribution = \"uniform\", low = 0.9, high = 1.1 }",
            "slosh_frequency = { distribution = \"uniform\", low = 1.0, high = 1.0 }",
            1,
        )
    });
    let out = Command::new(gen_program())
        .current_dir(dir.path())
        .args(["design", "kestrel2.toml", "-o", "out", "--draws", "10"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let margins = json(&dir.path().join("out/margins.json"));
    let drivers = margins["dispersed"]["drivers"].as_array().unwrap();
    assert_eq!(drivers[0]["parameter"], "actuator_bandwidth", "{drivers:?}");
    let cases = margins["sensitivity"].as_array().unwrap();
    let slowest = |c: &&Value| c["parameter"] == "actuator_bandwidth" && c["factor"].as_f64() == Some(0.1);
    assert!(cases.iter().filter(slowest).any(|c| c["worst_slack"].as_f64().unwrap() < 0.0), "{:?}", &cases[..4]);
    assert!(cases.iter().all(|c| c.get("beyond_any_design").is_none()), "{:?}", &cases[..4]);
    assert_eq!(margins["beyond_any_design"].as_array().map(Vec::len), Some(0));
}

/// A campaign run drawing more mass flow than nominal burns the first stage out before its
/// separation time and ends its flight there; one drawing less flies to the separation.
#[test]
fn a_campaign_flight_with_a_faster_flow_ends_at_its_burnout() {
    use lvgen::campaign::{Campaign, ControllerPlace};
    let (dir, _) = run_once();
    let v = plant_sim::Vehicle::load(&examples().join("kestrel2.toml")).unwrap();
    let model = plant_sim::Model::new(&v);
    let campaign =
        Campaign::new(&model, &dir.path().join("tables.bin"), ControllerPlace::InProcess, vec![], None).unwrap();
    let mass_flow = |i: usize| campaign.draw(i).flight[5];
    let faster = (0..50).find(|&i| mass_flow(i) > 1.01).unwrap();
    let slower = (0..50).find(|&i| mass_flow(i) < 0.99).unwrap();
    let end = v.first_stage_end_s();
    let flown = campaign.fly(faster).unwrap().summary.duration_s;
    assert!((flown - end / mass_flow(faster)).abs() < 2e-3, "{flown} s at mass flow {}", mass_flow(faster));
    assert!((campaign.fly(slower).unwrap().summary.duration_s - end).abs() < 2e-3);
}
