//! Every kind of bad vehicle input gets one line on stderr naming the file, the field (or CSV
//! line) and the reason, and a non-zero exit; plausible-but-odd values get a warning only.

use std::path::{Path, PathBuf};
use std::process::Command;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher")
}

/// Copies the launcher example into a temporary folder, applies `edit` to one of its files and
/// runs `gen model` on it. Returns (exit code, stderr).
fn run_edited(file: &str, edit: impl Fn(&str) -> String) -> (i32, String) {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(examples()).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        let text = if name == file { edit(&text) } else { text };
        std::fs::write(dir.path().join(&name), text).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_gen"))
        .current_dir(dir.path())
        .args(["model", "kestrel2.toml", "--time", "10"])
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Replaces the first occurrence of `from` (which must exist) in the vehicle file.
fn toml_edit(from: &'static str, to: &'static str) -> impl Fn(&str) -> String {
    move |text: &str| {
        assert!(text.contains(from), "example no longer has `{from}`");
        text.replacen(from, to, 1)
    }
}

/// Asserts a failure with exactly one stderr line that contains every `want` fragment.
fn assert_error(result: (i32, String), want: &[&str]) {
    let (code, stderr) = result;
    assert_eq!(code, 1, "exit code; stderr: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected: {stderr}");
    for w in want {
        assert!(lines[0].contains(w), "`{w}` missing in: {}", lines[0]);
    }
}

#[test]
fn missing_field() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("radius_m = 1.78\n", "")),
        &["kestrel2.toml", "tanks[0]", "missing field `radius_m`"],
    );
}

#[test]
fn wrong_type() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("mass_kg = 4000.0", "mass_kg = \"heavy\"")),
        &["kestrel2.toml", "line", "point_masses[0].mass_kg", "invalid type"],
    );
}

#[test]
fn unknown_field_is_a_typo() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("dome_height_m = 0.9", "dome_heigth_m = 0.9")),
        &["kestrel2.toml", "tanks[0]", "unknown field `dome_heigth_m`"],
    );
}

#[test]
fn nan_and_inf_are_refused() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("mass_kg = 4000.0", "mass_kg = nan")),
        &["kestrel2.toml", "point_masses[0].mass_kg", "not finite"],
    );
    assert_error(
        run_edited("kestrel2.toml", toml_edit("radius_m = 1.78", "radius_m = inf")),
        &["tanks[0].radius_m", "not finite"],
    );
}

#[test]
fn non_positive_mass_density_radius() {
    let text = std::fs::read_to_string(examples().join("kestrel2.toml")).unwrap();
    let line = format!("line {}", text.lines().position(|l| l == "mass_kg = 4000.0").unwrap() + 1);
    assert_error(
        run_edited("kestrel2.toml", toml_edit("mass_kg = 4000.0", "mass_kg = -4000.0")),
        &[&line, "point_masses[0].mass_kg", "-4000 must be positive"],
    );
    assert_error(
        run_edited("kestrel2.toml", toml_edit("radius_m = 1.78", "radius_m = 0.0")),
        &["tanks[0].radius_m", "0 must be positive"],
    );
    assert_error(
        run_edited(
            "kestrel2.toml",
            toml_edit("propellant = \"lox\"\n", "propellant = \"lox\"\ndensity_kg_m3 = -1141.0\n"),
        ),
        &["tanks[0].density_kg_m3", "must be positive"],
    );
    assert_error(
        run_edited("kestrel2.toml", toml_edit("mass_kg = 3500.0", "mass_kg = 0.0")),
        &["engines[1].mass_kg", "must be positive"],
    );
}

#[test]
fn zero_stiffness_in_csv_names_the_line() {
    assert_error(
        run_edited("structure.csv", |t| t.replacen("6.0,250,5.0e9", "6.0,250,0", 1)),
        &["structure.csv", "line 6", "column `ei_n_m2`", "0 must be positive"],
    );
}

#[test]
fn stations_not_increasing() {
    assert_error(
        run_edited("structure.csv", |t| t.replacen("9.0,250,5.0e9", "5.5,250,5.0e9", 1)),
        &["structure.csv", "line 7", "column `x_m`", "5.5 does not increase"],
    );
}

#[test]
fn ragged_csv_row() {
    assert_error(
        run_edited("s1_thrust.csv", |t| t.replacen("45,4.10e6,1344", "45,4.10e6", 1)),
        &["s1_thrust.csv", "line 5", "ragged row"],
    );
}

#[test]
fn tank_and_point_mass_outside_the_body() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("bottom_station_m = 43.6", "bottom_station_m = 60.0")),
        &["tanks[3].bottom_station_m", "outside the body (0 m to 50 m)"],
    );
    assert_error(
        run_edited("kestrel2.toml", toml_edit("station_m = 5.0", "station_m = -2.0")),
        &["point_masses[0].station_m", "outside the body"],
    );
}

#[test]
fn overfilled_tank() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("initial_mass_kg = 141600.0", "initial_mass_kg = 180000.0")),
        &["tanks[2].initial_mass_kg", "overfills the tank"],
    );
}

#[test]
fn engine_outside_the_body() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("gimbal_station_m = 47.5", "gimbal_station_m = 51.0")),
        &["engines[1].gimbal_station_m", "outside the body"],
    );
}

#[test]
fn missing_table_and_syntax_error() {
    assert_error(
        run_edited("kestrel2.toml", toml_edit("table = \"structure.csv\"", "table = \"structur.csv\"")),
        &["structur.csv", "cannot read table"],
    );
    assert_error(run_edited("kestrel2.toml", toml_edit("[design]", "[design")), &["kestrel2.toml", "line"]);
}

#[test]
fn stiffness_in_the_wrong_unit_is_a_warning() {
    // EI given in N mm^2 (10^6 too large) for the nose region.
    let (code, stderr) = run_edited("structure.csv", |t| t.replacen("3.0,150,1.5e9", "3.0,150,1.5e15", 1));
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.starts_with("warning: structure.csv: line 5, column `ei_n_m2`"), "{stderr}");
    assert!(stderr.contains("check the unit"));
}

#[test]
fn flight_dispersion_out_of_range_names_its_field() {
    assert_error(
        run_edited(
            "kestrel2.toml",
            toml_edit(
                "wind_speed = { distribution = \"uniform\", low = 0.0, high = 1.0 }",
                "wind_speed = { distribution = \"uniform\", low = -0.2, high = 1.0 }",
            ),
        ),
        &["kestrel2.toml", "dispersions.wind_speed", "at least 0", "-0.2"],
    );
}

/// `gen montecarlo` with `args` after the example vehicle: (exit code, stderr, whether the
/// output directory exists).
fn montecarlo(args: &[&str]) -> (i32, String, bool) {
    let dir = tempfile::tempdir().unwrap();
    let tables = dir.path().join("tables.bin");
    std::fs::write(&tables, b"not tables").unwrap();
    let out_dir = dir.path().join("campaign");
    let vehicle = examples().join("kestrel2.toml");
    let mut all = vec!["montecarlo", vehicle.to_str().unwrap(), "-o", out_dir.to_str().unwrap()];
    all.extend(args.iter().map(|a| if *a == "TABLES" { tables.to_str().unwrap() } else { a }));
    let out = Command::new(env!("CARGO_BIN_EXE_gen")).args(&all).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned(), out_dir.exists())
}

#[test]
fn montecarlo_refuses_bad_arguments_and_tables_with_one_line_and_no_output() {
    for (args, want) in [
        (vec!["--tables", "TABLES", "--runs", "0"], vec!["--runs", "at least one run"]),
        (vec!["--tables", "TABLES", "--runs", "4", "--run", "4"], vec!["--run", "run 4", "0 to 3"]),
        (vec!["--tables", "TABLES", "--runs", "4", "--shard", "3/2"], vec!["--shard", "3/2"]),
        (vec!["--tables", "/nonexistent/tables.bin", "--runs", "4"], vec!["/nonexistent/tables.bin", "cannot read"]),
        (vec!["--tables", "TABLES", "--runs", "4"], vec!["kestrel2.toml", "tables.bin", "do not load"]),
    ] {
        let (code, stderr, written) = montecarlo(&args);
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        for w in want {
            assert!(stderr.contains(w), "{args:?}: `{w}` missing in {stderr}");
        }
        assert!(!written, "{args:?} wrote its output directory");
    }
}
