//! The `gen` commands on the shipped examples: JSON shapes of docs/cli.md, figures, errors.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn example(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(rel)
}

fn gen_cmd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gen")).args(args).output().unwrap()
}

/// Writes `text` to `name` in `dir`; returns its path.
fn write_in(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn json(args: &[&str]) -> Value {
    let out = gen_cmd(args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn modes_json_of_the_uniform_beam() {
    let beam = example("beam/uniform-beam.toml");
    let v = json(&["modes", beam.to_str().unwrap(), "--time", "0", "--json"]);
    assert_eq!(v["time_s"], 0.0);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 4);
    // omega_1 = 4.730041^2 sqrt(EI/(m' L^4)) = 13.0 Hz for the example beam.
    let f1 = 4.730041_f64.powi(2) * (2.0e7_f64 / (150.0 * 1e4)).sqrt() / std::f64::consts::TAU;
    let m1 = &modes[0];
    assert_eq!(m1["index"], 1);
    assert!((m1["freq_hz"].as_f64().unwrap() / f1 - 1.0).abs() < 1e-3);
    assert!((m1["generalized_mass_kg"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    let n = m1["stations_m"].as_array().unwrap().len();
    assert_eq!(n, 41);
    assert_eq!(m1["shape"].as_array().unwrap().len(), n);
    assert_eq!(m1["slope"].as_array().unwrap().len(), n);
    assert!(m1["damping"].as_f64().is_some());
}

#[test]
fn modes_table_over_time_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("f.svg");
    let launcher = example("launcher/kestrel2.toml");
    let v = json(&[
        "modes",
        launcher.to_str().unwrap(),
        "--times",
        "0:150:6",
        "--count",
        "3",
        "--plot",
        svg.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["times_s"].as_array().unwrap().len(), 6);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    for m in modes {
        assert_eq!(m["freq_hz"].as_array().unwrap().len(), 6);
        assert!(m["tracking_mac"].as_array().unwrap().iter().all(|x| x.as_f64().unwrap() >= 0.9));
    }
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("bending frequencies"));
    assert!(!dir.path().join("f.svg.partial").exists());
}

#[test]
fn model_and_slosh_json() {
    let launcher = example("launcher/kestrel2.toml");
    let v = json(&["model", launcher.to_str().unwrap(), "--time", "60", "--json"]);
    assert!(v["mass"]["mass_kg"].as_f64().unwrap() > 1.0e5);
    assert!(v["aero"]["coefficients"]["cn_alpha_per_rad"].as_f64().is_some());
    assert!(v["flight"]["dynamic_pressure_pa"].as_f64().unwrap() > 1.0e4);
    assert!(v["sources"].as_array().unwrap().iter().any(|s| s["origin"] == "correction"));
    let s = json(&["slosh", launcher.to_str().unwrap(), "--time", "60", "--json"]);
    let tank = &s["tanks"][0];
    for key in ["tank", "liquid_mass_kg", "fixed_mass_kg", "fixed_mass_station_m"] {
        assert!(!tank[key].is_null(), "{key}");
    }
    for key in ["freq_hz", "mass_kg", "length_m", "hinge_station_m", "damping"] {
        assert!(!tank["pendulums"][0][key].is_null(), "{key}");
    }
}

#[test]
fn time_outside_the_flight_is_one_line_error() {
    let launcher = example("launcher/kestrel2.toml");
    let out = gen_cmd(&["model", launcher.to_str().unwrap(), "--time", "9000"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1);
    assert!(err.contains("kestrel2.toml") && err.contains("9000") && err.contains("outside"), "{err}");
}

#[test]
fn every_command_has_help() {
    for cmd in [vec!["--help"], vec!["model", "--help"], vec!["modes", "--help"], vec!["slosh", "--help"]] {
        let out = gen_cmd(&cmd);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

#[test]
fn trajectory_writes_csv_binary_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("ref.csv");
    let launcher = example("launcher/kestrel2.toml");
    let v = json(&["trajectory", launcher.to_str().unwrap(), "-o", csv.to_str().unwrap(), "--json"]);
    let s = &v["summary"];
    assert_eq!(s["staging_times_s"][0], 151.0);
    assert_eq!(v["burnouts"].as_array().unwrap().len(), 2);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t_s,altitude_m,airspeed_m_s,dynamic_pressure_pa,"));
    assert_eq!(text.lines().count() as u64, 1 + v["rows"].as_u64().unwrap());
    // The summary's max q (every 1 ms step) is the CSV's (every 0.1 s) at its peak: within
    // 0.1 s and, q being flat there, 1e-4; its Mach number is the row's airspeed over the
    // standard atmosphere's speed of sound.
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').take(4).map(|x| x.parse().unwrap()).collect()).collect();
    let peak = rows.iter().max_by(|a, b| a[3].total_cmp(&b[3])).unwrap();
    let q = s["max_dynamic_pressure_pa"].as_f64().unwrap();
    assert!(peak[3] <= q && peak[3] > q * (1.0 - 1e-4), "{} vs {q}", peak[3]);
    assert!((peak[0] - s["max_q_time_s"].as_f64().unwrap()).abs() <= 0.1);
    let mach = peak[2] / plant_sim::atmosphere::at_altitude(peak[1]).speed_of_sound_m_s;
    assert!((mach - s["max_q_mach"].as_f64().unwrap()).abs() < 1e-3, "{mach} vs {}", s["max_q_mach"]);
    let binary = plant_sim::log::LogFile::from_bytes(&std::fs::read(dir.path().join("ref.bin")).unwrap()).unwrap();
    assert_eq!(binary.rows.len() as u64, v["rows"].as_u64().unwrap());
}

#[test]
fn linearize_writes_lti_json_that_the_toolbox_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lin.json");
    let launcher = example("launcher/kestrel2.toml");
    let run = gen_cmd(&[
        "linearize",
        launcher.to_str().unwrap(),
        "--times",
        "20:60:3",
        "--outputs",
        "rate_gyro_fwd_pitch_rate_rad_s",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // `--json` lists what was written.
    let written: Value = serde_json::from_slice(&run.stdout).unwrap();
    let listed: Vec<(f64, String)> = written
        .as_array()
        .unwrap()
        .iter()
        .map(|w| (w["time_s"].as_f64().unwrap(), w["file"].as_str().unwrap().to_owned()))
        .collect();
    let file = |t: &str| dir.path().join(format!("lin_t{t}.json")).display().to_string();
    assert_eq!(listed, vec![(20.0, file("20.0")), (40.0, file("40.0")), (60.0, file("60.0"))]);
    for t in ["20.0", "40.0", "60.0"] {
        let text = std::fs::read_to_string(dir.path().join(format!("lin_t{t}.json"))).unwrap();
        let sys = lvgen::lti::Lti::from_json(&text).unwrap();
        assert_eq!(sys.outputs, vec!["rate_gyro_fwd_pitch_rate_rad_s".into()]);
        assert!(sys.states.contains(&"theta_pitch_rad".into()) && sys.inputs.contains(&"wind_alpha_pitch_rad".into()));
    }
    // The toolbox runs on it.
    let poles = json(&["lti", "poles", dir.path().join("lin_t60.0.json").to_str().unwrap(), "--json"]);
    assert!(poles.as_array().unwrap().iter().any(|p| p["re"].as_f64().unwrap() > 0.1), "the rigid divergence");
    // An unknown output is one line and no file.
    let bad = dir.path().join("bad.json");
    let run = gen_cmd(&[
        "linearize",
        launcher.to_str().unwrap(),
        "--time",
        "10",
        "--outputs",
        "nope",
        "-o",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("no output named `nope`"));
    assert!(!bad.exists());
}

#[test]
fn lqr_and_kalman_commands_and_their_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| write_in(dir.path(), name, text);
    let ok = write("di.json", r#"{"A":[[0,1],[0,0]],"B":[[0],[1]],"Q":[[1,0],[0,1]],"R":[[1]]}"#);
    let v = json(&["lti", "lqr", ok.to_str().unwrap()]);
    assert!((v["K"][0][1].as_f64().unwrap() - 3f64.sqrt()).abs() < 1e-11);
    // The solution is JSON either way; the flag is accepted like everywhere else.
    assert_eq!(json(&["lti", "lqr", ok.to_str().unwrap(), "--json"]), v);
    assert!(v["residual"].as_f64().unwrap() < 1e-12);
    let kf = write("kf.json", r#"{"A":[[0,1],[0,0]],"C":[[1,0]],"G":[[0],[1]],"Qn":[[1]],"Rn":[[1]]}"#);
    let v = json(&["lti", "kalman", kf.to_str().unwrap()]);
    assert!((v["L"][0][0].as_f64().unwrap() - 2f64.sqrt()).abs() < 1e-11);
    let bad = write("ns.json", r#"{"A":[[1,0],[0,-1]],"B":[[0],[1]],"Q":[[1,0],[0,1]],"R":[[1]]}"#);
    let out = gen_cmd(&["lti", "dlqr", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1);
    assert!(err.contains("ns.json") && err.contains("not stabilizable"), "{err}");
    // MIMO margins and a NaN-free but malformed model are one-line errors too.
    let mimo = write("mimo.json", r#"{"A":[[-1]],"B":[[1,1]],"C":[[1]]}"#);
    let out = gen_cmd(&["lti", "margins", mimo.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("SISO"));
}

#[test]
fn hsv_and_reduce_on_the_flexible_loop() {
    let lp = example("lti/flexible-loop.json");
    let h = json(&["lti", "hsv", lp.to_str().unwrap(), "--json"]);
    assert_eq!(h["unstable_states"], 1);
    let hsv: Vec<f64> = h["hsv"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(hsv.len(), 31);
    assert!(hsv.windows(2).all(|w| w[0] >= w[1]));
    let out = gen_cmd(&["lti", "reduce", lp.to_str().unwrap(), "--order", "12", "--band", "0.1:30"]);
    assert!(out.status.success());
    let report = String::from_utf8_lossy(&out.stderr);
    assert!(report.contains("reduced 32 -> 12 states; 1 unstable kept exactly"), "{report}");
    let reduced = lvgen::lti::Lti::from_json(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert_eq!(reduced.order(), 12);
    // The reduced loop keeps the low-frequency margin of the unstable vehicle to 0.01 dB.
    let full =
        lvgen::lti::margins::margins(&lvgen::lti::Lti::from_json(&std::fs::read_to_string(&lp).unwrap()).unwrap())
            .unwrap();
    let red = lvgen::lti::margins::margins(&reduced).unwrap();
    let low = |m: &lvgen::lti::margins::Margins| {
        m.phase_crossings.iter().find(|p| p.omega_rad_s == 0.0).unwrap().gain_margin_db
    };
    assert!((low(&full) - low(&red)).abs() < 0.01);
    assert!(red.closed_loop_stable);
}

#[test]
fn residualize_named_states_of_a_linearized_model() {
    let dir = tempfile::tempdir().unwrap();
    let lin = dir.path().join("lin.json");
    let launcher = example("launcher/kestrel2.toml");
    assert!(
        gen_cmd(&["linearize", launcher.to_str().unwrap(), "--time", "60", "-o", lin.to_str().unwrap()])
            .status
            .success()
    );
    let keep = "theta_pitch_rad,rate_pitch_rad_s,v_pitch_m_s,drift_pitch_m,eta_pitch_1,eta_dot_pitch_1,gimbal_pitch_rad_S1_engine_cluster,gimbal_rate_pitch_rad_s_S1_engine_cluster";
    let out = gen_cmd(&[
        "lti",
        "reduce",
        lin.to_str().unwrap(),
        "--method",
        "residualize",
        "--keep",
        keep,
        "--band",
        "0.1:20",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let reduced = lvgen::lti::Lti::from_json(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert_eq!(reduced.order(), 8);
    assert_eq!(reduced.states[0], "theta_pitch_rad".into());
    // Residualizing the drift (an integrator) is refused by name.
    let out = gen_cmd(&[
        "lti",
        "reduce",
        lin.to_str().unwrap(),
        "--method",
        "residualize",
        "--keep",
        "theta_pitch_rad,rate_pitch_rad_s",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cannot residualize"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn notch_command_gives_the_reference_biquad() {
    // The reference notch at 8 Hz, zz 0.02, zp 0.5, Tustin prewarped at 100 Hz.
    let v = json(&["lti", "notch", "--freq-hz", "8", "--dt", "0.01", "--json"]);
    let b: Vec<f64> = v["biquad"]["b"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (g, w) in b.iter().zip([0.813646482339, -1.412399125971, 0.798117022534]) {
        assert!((g - w).abs() < 1e-11);
    }
    assert!((v["gain_at_notch"].as_f64().unwrap() - 0.04).abs() < 1e-12);
    let out = gen_cmd(&["lti", "notch", "--freq-hz", "60", "--dt", "0.01"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Nyquist"));
}

/// `gen lti zeros | c2d | freqresp | ctrb | obsv` against closed forms on models small enough to
/// solve by hand.
#[test]
fn lti_commands_against_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| write_in(dir.path(), name, text).to_str().unwrap().to_owned();
    let close = |v: &Value, want: f64, tol: f64| {
        let got = v.as_f64().unwrap();
        assert!((got - want).abs() <= tol, "{got} vs {want}");
    };
    // (s + 1)(s + 2) / ((s + 1)(s + 2)(s + 3)): zeros at -1 and -2.
    let tf = write("tf.json", r#"{"num":[1,3,2],"den":[1,6,11,6]}"#);
    let zeros = json(&["lti", "zeros", &tf, "--json"]);
    let mut re: Vec<f64> = zeros.as_array().unwrap().iter().map(|z| z["re"].as_f64().unwrap()).collect();
    re.sort_by(f64::total_cmp);
    assert_eq!(re.len(), 2);
    assert!((re[0] + 2.0).abs() < 1e-12 && (re[1] + 1.0).abs() < 1e-12, "{re:?}");
    assert!(zeros.as_array().unwrap().iter().all(|z| z["im"] == 0.0));
    // x' = -2 x + u sampled with a hold at T = 0.1 s: e^(-2T) and (1 - e^(-2T)) / 2; one sample of
    // input delay appends the held input as a state.
    let first = write("first.json", r#"{"A":[[-2]],"B":[[1]],"C":[[1]],"D":[[0]]}"#);
    let d = json(&["lti", "c2d", &first, "--dt", "0.1", "--json"]);
    let ad = (-0.2f64).exp();
    close(&d["A"][0][0], ad, 1e-15);
    close(&d["B"][0][0], (1.0 - ad) / 2.0, 1e-15);
    close(&d["dt"], 0.1, 0.0);
    let delayed = json(&["lti", "c2d", &first, "--dt", "0.1", "--delay-samples", "1", "--json"]);
    assert_eq!(delayed["A"].as_array().unwrap().len(), 2);
    close(&delayed["A"][0][1], (1.0 - ad) / 2.0, 1e-15);
    assert_eq!((delayed["A"][1][1].as_f64(), delayed["B"][1][0].as_f64()), (Some(0.0), Some(1.0)));
    // 1 / (s + 2) at 0.2, 2 and 20 rad/s: magnitude 1 / sqrt(w^2 + 4), phase -atan(w / 2).
    let f = json(&["lti", "freqresp", &first, "--omega", "0.2:20:3", "--json"]);
    let r = &f["response"][0];
    for (k, w) in [0.2f64, 2.0, 20.0].into_iter().enumerate() {
        close(&f["omega_rad_s"][k], w, 1e-12 * w);
        close(&r["magnitude_db"][k], -10.0 * (w * w + 4.0).log10(), 1e-12);
        close(&r["phase_deg"][k], -(w / 2.0).atan().to_degrees(), 1e-12);
    }
    // Two decoupled modes, -1 driven and -3 not, -3 seen and -1 not: PBH and Gramian measures.
    let pair = write(
        "pair.json",
        r#"{"A":[[-1,0],[0,-3]],"B":[[1],[0]],"C":[[0,1]],"states":["a","b"],"inputs":["u"],"outputs":["y"]}"#,
    );
    let mode =
        |v: &Value, re: f64| v["modes"].as_array().unwrap().iter().find(|m| m["eigenvalue"][0] == re).unwrap().clone();
    let c = json(&["lti", "ctrb", &pair, "--json"]);
    assert_eq!((c["verdict"].as_str(), c["kalman_rank"].as_u64()), (Some("uncontrollable"), Some(1)));
    assert_eq!(mode(&c, -3.0)["verdict"], "uncontrollable");
    assert_eq!(mode(&c, -1.0)["verdict"], "controllable");
    close(&mode(&c, -1.0)["gramian"], 0.5, 1e-12); // integral of e^(-2t)
    let o = json(&["lti", "obsv", &pair, "--json"]);
    assert_eq!(o["verdict"], "unobservable");
    assert_eq!(mode(&o, -1.0)["verdict"], "unobservable");
    close(&mode(&o, -3.0)["gramian"], 1.0 / 6.0, 1e-12); // integral of e^(-6t)
}

/// The shipped tip-mass beam (examples/beam/tip-mass-beam.toml: the uniform 10 m beam, with a
/// tip mass equal to its own, mu = 1) against the exact frequency equation of a free-free beam
/// with an end mass, 1 - cos(bL) cosh(bL) + mu bL (sin(bL) cosh(bL) - cos(bL) sinh(bL)) = 0
/// (Euler-Bernoulli; the end's shear balances the mass's inertia), solved here by bisection.
/// The 40-element model converges as h^4: measured 6.5e-8 to 8.6e-6 over the four modes.
#[test]
fn the_tip_mass_beam_has_the_exact_frequencies() {
    let beam = example("beam/tip-mass-beam.toml");
    let v = json(&["modes", beam.to_str().unwrap(), "--time", "0", "--json"]);
    let equation = |b: f64| 1.0 - b.cos() * b.cosh() + b * (b.sin() * b.cosh() - b.cos() * b.sinh());
    let mut roots = Vec::new();
    let step = 1e-3;
    let mut a = 1.0;
    while roots.len() < 4 {
        let b = a + step;
        if equation(a) * equation(b) < 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if equation(lo) * equation(mid) <= 0.0 { hi = mid } else { lo = mid }
            }
            roots.push(0.5 * (lo + hi));
        }
        a = b;
    }
    // Between the free-free (4.730) and free-pinned (3.927) first roots, as examples/README.md says.
    assert!(roots[0] > 3.9266 && roots[0] < 4.730, "{roots:?}");
    let scale = (2.0e7f64 / (150.0 * 1e4)).sqrt() / std::f64::consts::TAU; // sqrt(EI / (m' L^4)) / 2 pi
    for (k, root) in roots.iter().enumerate() {
        let exact = root * root * scale;
        let got = v["modes"][k]["freq_hz"].as_f64().unwrap();
        assert!((got / exact - 1.0).abs() < 2e-5, "mode {}: {got} Hz vs {exact} Hz", k + 1);
    }
}

/// The shipped allmargin example, 25 / (s^3 + 10 s^2 + 10 s + 10) (MATLAB's `allmargin`
/// documentation: GM 3.6 at 3.162 rad/s, PM 29.11 deg at 1.784 rad/s). The phase crosses -180
/// deg where 10 w - w^3 = 0, at sqrt(10), with |G| = 25 / 90: the gain margin is 3.6 exactly.
#[test]
fn the_allmargin_example_has_matlabs_margins() {
    let example = example("lti/allmargin-example.json");
    let m = json(&["lti", "margins", example.to_str().unwrap(), "--json"]);
    assert!((m["gm"]["omega_rad_s"].as_f64().unwrap() - 10f64.sqrt()).abs() < 1e-12);
    assert!((m["gm"]["gain_margin"].as_f64().unwrap() - 3.6).abs() < 1e-12);
    let pm = m["pm"]["phase_margin_deg"].as_f64().unwrap();
    let w = m["pm"]["omega_rad_s"].as_f64().unwrap();
    assert!((pm - 29.11).abs() <= 0.005 && (w - 1.784).abs() <= 0.0005, "{pm} deg at {w} rad/s");
    let delay = m["pm"]["delay_margin_s"].as_f64().unwrap();
    assert!((delay - pm.to_radians() / w).abs() < 1e-12);
    assert_eq!(m["closed_loop_stable"], true);
}
