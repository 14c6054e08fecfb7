//! Checks of the vehicle file that the command-line tests do not reach: stages, references
//! between parts, flow fractions, corrections, and the table correction layer itself.

use plant_sim::Vehicle;
use std::path::{Path, PathBuf};

fn launcher_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher")
}

fn launcher_text() -> String {
    std::fs::read_to_string(launcher_dir().join("kestrel2.toml")).unwrap()
}

/// Loads the launcher with one textual edit; returns the error message or "ok".
fn load_edited(from: &str, to: &str) -> Result<Vehicle, String> {
    let text = launcher_text();
    assert!(text.contains(from), "example no longer has `{from}`");
    Vehicle::from_text(&text.replacen(from, to, 1), "kestrel2.toml", &launcher_dir()).map_err(|e| e.to_string())
}

fn assert_err(result: Result<Vehicle, String>, want: &[&str]) {
    let err = result.expect_err("the edit must be refused");
    for w in want {
        assert!(err.contains(w), "`{w}` missing in: {err}");
    }
}

#[test]
fn stages_must_separate_in_order() {
    assert_err(
        load_edited("separation_station_m = 17.0", "separation_station_m = 70.0"),
        &["stages[0].separation_station_m", "outside the body"],
    );
    assert_err(load_edited("separation_time_s = 151.0\n", ""), &["stages[0].separation_time_s", "missing"]);
    assert_err(
        load_edited("name = \"S2\"\n", "name = \"S2\"\nseparation_station_m = 5.0\nseparation_time_s = 300.0\n"),
        &["stages[1]", "last stage does not separate"],
    );
    assert_err(load_edited("name = \"S2\"\n", "name = \"S1\"\n"), &["stages[1].name", "used twice"]);
}

#[test]
fn references_between_parts_resolve() {
    assert_err(
        load_edited("engines = [\"S1 engine cluster\"]", "engines = [\"S1 engine\"]"),
        &["tanks[2].engines[0]", "no engine named `S1 engine`"],
    );
    assert_err(
        load_edited("flow_fraction = 0.2976\nslosh_harmonics = 2", "flow_fraction = 0.4\nslosh_harmonics = 2"),
        &["engines[1]", "add to at most 1"],
    );
    assert_err(load_edited("tank = \"S1 LOX\"", "tank = \"S1 LOXX\""), &["corrections.slosh[0].tank", "no tank named"]);
    assert_err(
        load_edited("harmonic = 1\ndamping = 0.01", "harmonic = 3\ndamping = 0.01"),
        &["corrections.slosh[0].harmonic", "not modelled"],
    );
}

#[test]
fn engine_thrust_is_a_table_or_constants() {
    assert_err(
        load_edited("thrust_table = \"s1_thrust.csv\"", "thrust_table = \"s1_thrust.csv\"\nburn_time_s = 10.0"),
        &["engines[1].thrust_table", "not both"],
    );
    assert_err(load_edited("burn_time_s = 290.0\n", ""), &["engines[0].thrust_table", "missing"]);
}

#[test]
fn flight_program_is_a_kick_or_a_table() {
    assert_err(load_edited("pitch_kick_deg = 2.5\n", ""), &["flight_program", "give vertical_rise_s"]);
    assert_err(
        load_edited("kick_duration_s = 8.0\n", "kick_duration_s = 8.0\npitch_table = \"pitch-program.csv\"\n"),
        &["flight_program.pitch_table", "not both"],
    );
    assert_err(
        load_edited("kick_duration_s = 8.0", "kick_duration_s = 0.0"),
        &["flight_program.kick_duration_s", "must be positive"],
    );
}

#[test]
fn controller_rate_divides_the_plant_step() {
    assert_err(
        load_edited("controller_rate_hz = 100.0", "controller_rate_hz = 300.0"),
        &["design.controller_rate_hz", "300 Hz is not"],
    );
    assert!(load_edited("controller_rate_hz = 100.0", "controller_rate_hz = 250.0").is_ok());
}

/// A notch per filter section, less the low-pass: fc-core carries four sections per channel, and
/// a notch needs a modelled mode.
#[test]
fn notched_bending_modes_fit_the_filters_and_the_model() {
    // The example notches two.
    for bad in ["notched_bending_modes = 0", "notched_bending_modes = 4"] {
        assert_err(
            load_edited("notched_bending_modes = 2", bad),
            &["design.notched_bending_modes", "must be between 1 and 3"],
        );
    }
    assert_err(
        load_edited("\nbending_modes = 4", "\nbending_modes = 1"),
        &["design.notched_bending_modes", "2 must be between 1 and 1"],
    );
    assert!(load_edited("notched_bending_modes = 2", "notched_bending_modes = 3").is_ok());
}

/// The estimator's least pendulum damping is a damping ratio.
#[test]
fn the_slosh_estimate_damping_is_a_damping_ratio() {
    let set = |z: &str| format!("notched_bending_modes = 2\nslosh_estimate_damping = {z}");
    for bad in ["-0.01", "1.5"] {
        assert_err(
            load_edited("notched_bending_modes = 2", &set(bad)),
            &["design.slosh_estimate_damping", bad, "must be in [0, 1)"],
        );
    }
    assert!(load_edited("notched_bending_modes = 2", &set("0.0")).is_ok());
}

#[test]
fn flight_limits_are_positive_and_named() {
    assert_err(
        load_edited("q_alpha_pa_rad = 4000.0", "q_alpha_pa_rad = -4000.0"),
        &["limits.q_alpha_pa_rad", "must be positive"],
    );
    assert_err(
        load_edited(
            "alpha_deg = 10.0",
            "alpha_deg = 10.0
beta_deg = 3.0",
        ),
        &["limits", "beta_deg"],
    );
    // Bending-moment stations inside the body, each once, with positive allowables.
    let station = "    { station_m = 17.0, limit_n_m = 1.2e6 },";
    assert_err(
        load_edited(station, "    { station_m = 60.0, limit_n_m = 1.2e6 },"),
        &["limits.bending_moment[0].station_m", "station 60 m is outside the body"],
    );
    assert_err(
        load_edited(station, "    { station_m = 17.0, limit_n_m = 0.0 },"),
        &["limits.bending_moment[0].limit_n_m", "must be positive"],
    );
    assert_err(
        load_edited(station, "    { station_m = 26.0 },"),
        &["limits.bending_moment[1].station_m", "station 26 m is listed twice"],
    );
    // The ringing floor is a share of an allowable.
    assert_err(
        load_edited("q_alpha_pa_rad = 4000.0", "q_alpha_pa_rad = 4000.0\nringing_moment_fraction = 1.5"),
        &["limits.ringing_moment_fraction", "1.5 must be in [0, 1)"],
    );
}

#[test]
fn tank_must_fit_the_body() {
    assert_err(load_edited("radius_m = 1.78", "radius_m = 1.9"), &["tanks[0].radius_m", "larger than the body radius"]);
}

#[test]
fn table_correction_overrides_one_value() {
    let v = load_edited(
        "[[corrections.slosh]]",
        "[[corrections.table]]\nfile = \"cd.csv\"\nline = 9\ncolumn = \"cd\"\nvalue = 0.7\n\n[[corrections.slosh]]",
    )
    .unwrap();
    let table = v.cd_table.as_ref().unwrap();
    // CSV line 9 is `1.2,0.60` (three comment/header lines before the data).
    let row = (0..table.len()).find(|&r| table.line(r) == 9).unwrap();
    assert_eq!(table.column("mach")[row], 1.2);
    assert_eq!(table.column("cd")[row], 0.7);
    assert_err(
        load_edited(
            "[[corrections.slosh]]",
            "[[corrections.table]]\nfile = \"cdd.csv\"\nline = 9\ncolumn = \"cd\"\nvalue = 0.7\n\n[[corrections.slosh]]",
        ),
        &["corrections.table[0]", "not a table of this vehicle"],
    );
    assert_err(
        load_edited(
            "[[corrections.slosh]]",
            "[[corrections.table]]\nfile = \"cd.csv\"\nline = 99\ncolumn = \"cd\"\nvalue = 0.7\n\n[[corrections.slosh]]",
        ),
        &["no data on line 99"],
    );
}

#[test]
fn tabulated_pitch_program_flies() {
    let v = load_edited(
        "vertical_rise_s = 8.0\npitch_kick_deg = 2.5\nkick_duration_s = 8.0\n",
        "pitch_table = \"pitch-program.csv\"\n",
    )
    .unwrap();
    let model = plant_sim::Model::new(&v);
    // The point-mass ascent follows the table: 70.5 deg of pitch at 60 s, flown near zero alpha.
    let f = model.flight(60.0);
    assert!((f.flight_path_deg - 70.5).abs() < 3.0, "{}", f.flight_path_deg);
}

#[test]
fn linear_theory_needs_a_pointed_continuous_body_and_no_table() {
    // A readable c_n table next to a copy of the example.
    let dir = tempfile::tempdir().unwrap();
    for f in std::fs::read_dir(launcher_dir()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, dir.path().join(f.file_name().unwrap())).unwrap();
    }
    std::fs::write(dir.path().join("cn.csv"), "x_m,mach_1\n0,0\n50,0\n").unwrap();
    let linear = "normal_force = \"linear_theory\"";
    let both = launcher_text().replacen(linear, &format!("{linear}\ncn_table = \"cn.csv\""), 1);
    assert_err(
        Vehicle::from_text(&both, "kestrel2.toml", dir.path()).map_err(|e| e.to_string()),
        &["kestrel2.toml", "aero.normal_force", "keep one"],
    );
    assert_err(
        load_edited(
            "kind = \"cone\"\nlength_m = 6.0\ndiameter_m = 3.7",
            "kind = \"cylinder\"\nlength_m = 6.0\ndiameter_m = 3.7",
        ),
        &["aero.normal_force", "pointed nose"],
    );
    assert_err(
        load_edited(
            "kind = \"cylinder\"\nlength_m = 44.0\ndiameter_m = 3.7",
            "kind = \"cylinder\"\nlength_m = 44.0\ndiameter_m = 3.9",
        ),
        &["aero.normal_force", "steps at 6 m"],
    );
    // The example's table: slender-body columns, then supersonic ones up to the cone's limit.
    let v = load_edited("", "").unwrap();
    let table = v.cn_table.as_ref().unwrap();
    assert_eq!(table.names()[..2], ["x_m", "mach_1"]);
    let top: f64 = table.names().last().unwrap()["mach_".len()..].parse().unwrap();
    assert!((top - (1.0 + (0.9f64 * 6.0 / 1.85).powi(2)).sqrt()).abs() < 1e-12, "{top}");
}

#[test]
fn anti_alias_filters_are_positive_and_not_on_an_ins() {
    assert_err(
        load_edited("anti_alias_hz = 100.0", "anti_alias_hz = 0.0"),
        &["sensors[1].anti_alias_hz", "must be positive"],
    );
    assert_err(
        load_edited("bandwidth_hz = 50.0\n", "bandwidth_hz = 50.0\nanti_alias_hz = 80.0\n"),
        &["sensors[0].anti_alias_hz", "navigation solution"],
    );
}

#[test]
fn dispersions_are_checked_with_their_field() {
    let thrust = "thrust = { distribution = \"truncated_normal\", mean = 1.0, sigma = 0.016666666666666666, low = 0.95, high = 1.05 }";
    let err = load_edited(thrust, "thrust = { distribution = \"uniform\", low = 1.1, high = 0.9 }").unwrap_err();
    assert!(
        err.contains("kestrel2.toml") && err.contains("dispersions.thrust") && err.contains("low <= high"),
        "{err}"
    );
    let err = load_edited(thrust, "thrust = { distribution = \"beta\", low = 0.9, high = 1.1 }").unwrap_err();
    assert!(err.contains("dispersions") && err.contains("beta"), "{err}");
}

/// The example writes the documented defaults out: the same table as none at all.
#[test]
fn the_example_writes_out_the_default_dispersions() {
    use plant_sim::dispersion::{Dispersions, Parameter};
    let (given, default) = (load_edited("", "").unwrap().spec.dispersions, Dispersions::default());
    assert_eq!((given.seed, given.draws), (default.seed, default.draws));
    for p in Parameter::ALL {
        assert_eq!(given.of(p), default.of(p), "{p:?}");
    }
}
