//! `gen montecarlo` as a determinism test: a run flown alone is the run flown in the campaign,
//! one thread flies what two do, the controller over iceoryx2 what it flies in process, shards
//! merged are the campaign one machine flies, byte for byte, with the bending moments at the
//! vehicle's stations; a deliberately bad dispersion fails runs and heads the ranking; and the
//! free play rings a soft, half-damped corner of the dispersions with one-notch tables, not with
//! the example's.

use std::path::{Path, PathBuf};
use tests::{example, example_tables, one_notch_tables, run};

fn path(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// `gen montecarlo` of `vehicle` with the example's tables and the design wind into `out`.
fn campaign(vehicle: &Path, runs: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    campaign_with(example_tables(), vehicle, runs, out, extra)
}

/// The same with `tables`.
fn campaign_with(tables: &Path, vehicle: &Path, runs: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let wind = example("wind/design-wind.toml");
    let mut args = vec![
        "montecarlo",
        path(vehicle),
        "--tables",
        path(tables),
        "--runs",
        runs,
        "--wind",
        path(&wind),
        "-o",
        path(out),
    ];
    args.extend(extra);
    run("gen", &args)
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

fn read_bytes(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

/// The files a campaign writes.
const OUTPUTS: [&str; 5] = ["campaign.json", "results.csv", "results.parquet", "envelopes.csv", "summary.json"];

/// Each run's envelope agrees with its peaks in `results.csv`: the attitude error, taken at the
/// same controller ticks, has the same largest value (to the envelope's six digits); the gimbal, whose peak the run takes at
/// every plant step, peaks in the envelope at most that and within 2 % of it. Every run has every
/// quantity, and the summary's bands lie in order (median <= 95 % <= 99.73 % <= largest).
fn assert_envelopes_follow_the_runs(dir: &Path) {
    let table = read(dir, "results.csv");
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let runs: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let envelopes = read(dir, "envelopes.csv");
    let peak = |run: usize, quantity: &str| -> f64 {
        let row = envelopes
            .lines()
            .skip(1)
            .find(|l| l.starts_with(&format!("{run},{quantity},")))
            .unwrap_or_else(|| panic!("run {run} has no {quantity}"));
        row.split(',').skip(2).filter(|f| !f.is_empty()).map(|f| f.parse::<f64>().unwrap()).fold(0.0, f64::max)
    };
    for row in &runs {
        let run: usize = row[0].parse().unwrap();
        let attitude: f64 = row[column("max_attitude_error_deg")].parse().unwrap();
        let enveloped = peak(run, "attitude_error_deg");
        assert!((enveloped - attitude).abs() <= 5e-6 * attitude, "run {run}: {enveloped} against {attitude}");
        let gimbal: f64 = row[column("max_gimbal_deg")].parse().unwrap();
        let enveloped = peak(run, "gimbal_deg");
        assert!(
            enveloped <= gimbal * (1.0 + 5e-6) && enveloped >= 0.98 * gimbal,
            "run {run}: {enveloped} against {gimbal}"
        );
        for quantity in ["alpha_deg", "q_alpha_pa_rad", "bending_moment_n_m_at_26m"] {
            assert!(peak(run, quantity) > 0.0, "run {run}: {quantity}");
        }
    }
    let summary: serde_json::Value = serde_json::from_str(&read(dir, "summary.json")).unwrap();
    let bands = summary["envelopes"]["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 4 + 3, "four quantities and three stations");
    for band in bands {
        let level = |k: &str| band[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
        let (p50, p95, p99, max) = (level("p50"), level("p95"), level("p99_73"), level("max"));
        assert_eq!(p50.len(), summary["envelopes"]["time_s"].as_array().unwrap().len());
        for k in 0..p50.len() {
            assert!(p50[k] <= p95[k] && p95[k] <= p99[k] && p99[k] <= max[k], "{}: bin {k}", band["quantity"]);
        }
    }
}

/// `results.csv`'s header and rows, read as CSV: a failing run's `exceeded` text holds commas,
/// quoted.
fn results(dir: &Path) -> (Vec<String>, Vec<csv::StringRecord>) {
    let text = read(dir, "results.csv");
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    (header, reader.records().map(Result::unwrap).collect())
}

/// Every field of `results.parquet`, read by the parquet crate's record reader, is the CSV's
/// field: the same columns, the integers and booleans as written, the doubles bit for bit.
fn assert_parquet_is_the_csv(dir: &Path) {
    use parquet::file::reader::SerializedFileReader;
    use parquet::record::Field;
    let (header, csv_rows) = results(dir);
    let file = std::fs::File::open(dir.join("results.parquet")).unwrap();
    let rows: Vec<_> = SerializedFileReader::try_from(file).unwrap().into_iter().map(Result::unwrap).collect();
    assert_eq!(rows.len(), csv_rows.len());
    for (row, record) in rows.iter().zip(&csv_rows) {
        let fields: Vec<&str> = record.iter().collect();
        let columns: Vec<_> = row.get_column_iter().collect();
        assert_eq!(columns.len(), header.len());
        for ((name, field), (want_name, text)) in columns.into_iter().zip(header.iter().zip(&fields)) {
            assert_eq!(name, want_name);
            let same = match field {
                Field::Double(v) => v.to_bits() == text.parse::<f64>().unwrap().to_bits(),
                Field::Long(v) => v.to_string() == *text,
                Field::ULong(v) => v.to_string() == *text,
                Field::Bool(v) => v.to_string() == *text,
                Field::Str(v) => v == text,
                Field::Null => text.is_empty(),
                other => panic!("{name}: unexpected {other:?}"),
            };
            assert!(same, "{name}: {field:?} against `{text}`");
        }
    }
}

#[test]
fn campaign_runs_are_the_same_alone_on_any_thread_count_over_ipc_and_in_shards() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = example("launcher/kestrel2.toml");
    let at = |name: &str| -> PathBuf { dir.path().join(name) };
    // A run that fails its limits (the dispersions may draw one) must agree bit for bit as well.
    let fly = |out: &Path, extra: &[&str]| {
        let o = campaign(&vehicle, "6", out, &[extra, &["--allow-failures"]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    fly(&at("one"), &["--threads", "1"]);
    fly(&at("two"), &["--threads", "2"]);
    for name in OUTPUTS {
        assert_eq!(read_bytes(&at("one"), name), read_bytes(&at("two"), name), "{name}: 1 thread against 2");
    }
    assert_parquet_is_the_csv(&at("one"));
    assert_envelopes_follow_the_runs(&at("one"));
    let table = read(&at("one"), "results.csv");
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 7, "{table}");
    let (header, records) = results(&at("one"));
    let column = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    // Every run flew its own draw and noise: no two command streams alike.
    let digest = column("command_digest");
    let digests: std::collections::HashSet<&str> = records.iter().map(|r| &r[digest]).collect();
    assert_eq!(digests.len(), 6, "{table}");
    // Each station of the vehicle's `[limits] bending_moment` has its peak and time per run, and
    // its percentiles beside the vehicle file's allowable.
    let time = column("bending_moment_time_s_at_26m");
    for r in &records {
        let t: f64 = r[time].parse().unwrap();
        assert!(t > 1.0 && t < 152.0, "{r:?}");
    }
    let summary: serde_json::Value = serde_json::from_str(&read(&at("one"), "summary.json")).unwrap();
    let interstage = summary["percentiles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["metric"] == "max_bending_moment_n_m_at_17m")
        .expect("the interstage's moment");
    assert_eq!(interstage["limit"].as_f64(), Some(1.2e6));
    assert!(interstage["p50"].as_f64().unwrap() > 1e4, "{interstage}");

    fly(&at("alone"), &["--run", "4"]);
    let alone = read(&at("alone"), "results.csv");
    assert_eq!(alone.lines().nth(1), Some(rows[5]), "run 4 alone against run 4 in the campaign");

    // The controller over iceoryx2, a hil-bridge process per run: the same rows.
    fly(&at("ipc"), &["--shard", "3/3", "--controller", "ipc"]);
    let ipc = read(&at("ipc"), "results.csv");
    assert_eq!(ipc.lines().skip(1).collect::<Vec<_>>(), [rows[3], rows[6]], "runs 2 and 5 over iceoryx2");

    fly(&at("shard1"), &["--shard", "1/2"]);
    fly(&at("shard2"), &["--shard", "2/2"]);
    assert_eq!(read(&at("shard2"), "results.csv").lines().count(), 4);
    let merged = at("merged");
    let out = run("gen", &["montecarlo-merge", path(&at("shard2")), path(&at("shard1")), "-o", path(&merged)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for name in OUTPUTS {
        assert_eq!(read_bytes(&merged, name), read_bytes(&at("one"), name), "{name}: shards merged against one run");
    }
    // A shard missing, or one given twice, is refused with the run it concerns.
    let out = run("gen", &["montecarlo-merge", path(&at("shard1")), "-o", path(&at("half"))]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("3 of 6 runs (run 1 is missing)"), "{err}");
    let out = run("gen", &["montecarlo-merge", path(&at("shard1")), path(&at("shard1")), "-o", path(&at("twice"))]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("run 0 is in more than one shard"), "{err}");
    assert!(!at("half").exists() && !at("twice").exists());
}

/// A copy of the example's launcher folder in `dir`, its `[dispersions]` lines `old` replaced by
/// `new`; the vehicle file's path.
fn dispersed_copy(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    for entry in std::fs::read_dir(example("launcher")).unwrap().flatten() {
        std::fs::copy(entry.path(), dir.join(entry.file_name())).unwrap();
    }
    let vehicle = dir.join("kestrel2.toml");
    let mut text = std::fs::read_to_string(&vehicle).unwrap();
    for (old, new) in edits {
        assert!(text.contains(old), "{old}");
        text = text.replace(old, new);
    }
    std::fs::write(&vehicle, text).unwrap();
    vehicle
}

/// The example's bending-frequency dispersion, and its modal damping's.
const BENDING: &str = "bending_frequency = { distribution = \"uniform\", low = 0.8, high = 1.2 }";
const DAMPING: &str = "modal_damping = { distribution = \"uniform\", low = 0.5, high = 1.0 }";
/// The example's wind-speed dispersion, and the same below 80 % of the design wind: the
/// example's campaign exceeds the angle-of-attack limit at 90 % of it or more (docs/montecarlo.md),
/// which the tests of the flexible response keep out of their draws.
const WIND: &str = "wind_speed = { distribution = \"uniform\", low = 0.0, high = 1.0 }";
const CALMER_WIND: &str = "wind_speed = { distribution = \"uniform\", low = 0.0, high = 0.8 }";

#[test]
fn a_bad_dispersion_fails_runs_and_heads_the_ranking() {
    let dir = tempfile::tempdir().unwrap();
    // The example with its bending frequencies dispersed down to 0.4: the draws below about 0.52
    // lose the vehicle (measured on the example's tables: 5 of these 24). Down to 0.5, 2 of 24
    // had failed before the gyro blend took bending mode 1 out of the rate, and none since.
    let bad = "bending_frequency = { distribution = \"uniform\", low = 0.4, high = 1.0 }";
    let vehicle = dispersed_copy(dir.path(), &[(BENDING, bad), (WIND, CALMER_WIND)]);
    let out_dir = dir.path().join("campaign");
    let out = campaign(&vehicle, "24", &out_dir, &["--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("runs failed") && stderr.contains("--allow-failures"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&read(&out_dir, "summary.json")).unwrap();
    let failed = summary["failed"].as_u64().unwrap();
    assert!((2..=20).contains(&failed), "{failed} of 24 failed");
    assert_eq!(summary["ranked_against"], "failure");
    assert_eq!(summary["ranking"][0]["parameter"], "bending_frequency", "{}", summary["ranking"]);
    assert!(summary["ranking"][0]["correlation"].as_f64().unwrap() < -0.3, "{}", summary["ranking"]);
    // Each failing run is listed with what it exceeded and its parameters, the driver first.
    for f in summary["failing"].as_array().unwrap() {
        assert!(!f["exceeded"].as_str().unwrap().is_empty());
        assert_eq!(f["parameters"][0][0], "bending_frequency");
        assert!(f["parameters"][0][1].as_f64().unwrap() < 0.65, "{f}");
    }
    assert_parquet_is_the_csv(&out_dir);
}

/// The corner of the dispersions issue 15 found (every bending mode 16-20 % low, the modal damping
/// at half): the one-notch tables fail runs on bending mode 2 ringing, each flown again without
/// the free play and friction and ringing nowhere there (the free play's cycle); the example's
/// tables, whose second notch gain-stabilizes mode 2 over its dispersed band, fly the same draws
/// without a ringing call. Measured: 5 of the 24 ring with one notch (4 before the damped pendulum
/// copy and the calmer wind).
#[test]
fn the_free_play_rings_a_soft_corner_with_one_notch_and_not_with_two() {
    let dir = tempfile::tempdir().unwrap();
    let vehicle = dispersed_copy(
        dir.path(),
        &[
            (BENDING, "bending_frequency = { distribution = \"uniform\", low = 0.8, high = 0.84 }"),
            (DAMPING, "modal_damping = { distribution = \"uniform\", low = 0.5, high = 0.55 }"),
            (WIND, CALMER_WIND),
        ],
    );
    let one = dir.path().join("one-notch");
    let out = campaign_with(one_notch_tables(), &vehicle, "24", &one, &["--json", "--allow-failures"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&read(&one, "summary.json")).unwrap();
    let failing = summary["failing"].as_array().unwrap();
    assert!(failing.len() >= 2, "{failing:?}");
    for f in failing {
        assert!(f["exceeded"].as_str().unwrap().starts_with("bending mode 2 ("), "{f}");
        assert_eq!(f["ringing_without_free_play"], "none", "{f}");
        assert!(f["ringing_linear_damping_fraction"].is_null(), "{f}");
    }
    assert_eq!(summary["ringing_reflown"].as_u64().unwrap() as usize, failing.len());
    assert_eq!(summary["ringing_without_free_play"], 0);
    assert_eq!(summary["ringing_in_linear_loop"], 0);
    let finding = summary["ringing_finding"].as_str().unwrap();
    assert!(finding.ends_with(&format!("flown again without the actuators' free play and friction: {0}; {0} no longer ring (the free play's cycle, or the monitor's scatter), 0 still ring: 0 in the draw's linear loop too (closed-loop damping of the mode under 0.25 of the structural), 0 damped there (the monitor's call on that run's forcing, or another nonlinearity)", failing.len())), "{finding}");
    let csv = read(&one, "results.csv");
    assert!(csv.lines().next().unwrap().ends_with(",ringing_without_free_play,ringing_linear_damping_fraction"));
    assert_parquet_is_the_csv(&one);
    let two = dir.path().join("two-notch");
    let out = campaign(&vehicle, "24", &two, &["--json", "--allow-failures"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(&read(&two, "summary.json")).unwrap();
    assert_eq!(summary["ringing_reflown"], 0, "{}", summary["failing"]);
    assert!(summary["ringing_finding"].is_null());
}
