//! Structural model updating against known answers: test data made with the tool's own beam
//! from a structure whose stiffness is known, and the example's (synthetic) vibration test.

use plant_sim::modes;
use plant_sim::{Model, Vehicle};
use std::path::{Path, PathBuf};

fn example_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher")
}

/// The example's text without its vibration test (which closes the file).
fn example_without_test() -> String {
    let text = std::fs::read_to_string(example_dir().join("kestrel2.toml")).unwrap();
    let end = text.find("# Ground vibration test").expect("the example ends with its vibration test");
    text[..end].to_owned()
}

fn load(text: &str) -> Vehicle {
    Vehicle::from_text(text, "kestrel2.toml", &example_dir()).unwrap()
}

/// The example with its two shell factors and two joint stiffnesses fixed at `values`.
fn fixed(values: [f64; 4]) -> String {
    let mut text = example_without_test();
    for (zone, value) in ["x_to_m = 17.0\n", "x_to_m = 50.0\n"].iter().zip(&values[..2]) {
        text = text.replacen(zone, &format!("{zone}ei_factor = {value}\nupdate = false\n"), 1);
    }
    for value in &values[2..] {
        let at = text.find("stiffness_n_m_per_rad = 5.0e9\n").unwrap();
        let line = format!("stiffness_n_m_per_rad = {value:e}\nupdate = false\n");
        text.replace_range(at..at + "stiffness_n_m_per_rad = 5.0e9\n".len(), &line);
    }
    text
}

const STATIONS_M: [f64; 10] = [0.5, 5.0, 9.5, 15.0, 20.0, 26.0, 32.0, 37.0, 42.0, 47.5];

/// A vibration test at t = 0 of the vehicle in `text`: its first four modes on the ground,
/// exactly.
fn test_data(text: &str) -> String {
    let vehicle = load(text);
    let model = Model::new(&vehicle);
    // On the ground: the unloaded beam (no thrust compresses it).
    let set = &modes::solve(model.beam_with(0.0, &model.stiffness, false), 4, 0.0).unwrap();
    let mut out = format!("\n[[vibration_tests]]\ntime_s = 0.0\nshape_stations_m = {STATIONS_M:?}\n");
    for mode in &set.modes {
        let shape: Vec<f64> = STATIONS_M.iter().map(|&x| set.beam.interpolate(&mode.dofs, x).0).collect();
        out += &format!("\n[[vibration_tests.modes]]\nfreq_hz = {}\nshape = {shape:?}\n", mode.freq_hz());
    }
    out
}

#[test]
fn recovers_known_stiffness_from_exact_test_data() {
    let truth = [0.8, 0.65, 7.0e8, 4.0e9];
    let text = example_without_test() + &test_data(&fixed(truth));
    let vehicle = load(&text);
    let model = Model::new(&vehicle);
    let update = model.structural_update.clone().unwrap().unwrap();
    // Measured: every parameter within 9e-4 of the truth (the pull towards the file's values),
    // frequencies within 2.3e-5.
    for (p, want) in update.parameters.iter().zip(truth) {
        assert!((p.after / want - 1.0).abs() < 2e-3, "{}: {} vs {want}", p.name, p.after);
    }
    for m in &update.modes {
        assert!((m.after_hz / m.measured_hz - 1.0).abs() < 1e-4, "{m:?}");
        assert!(m.mac_after.unwrap() > 0.999_99, "{m:?}");
    }
    assert!(update.rms_freq_error_before_pct > 10.0, "{update:?}");
}

#[test]
fn the_example_matches_its_vibration_test() {
    let vehicle = load(&std::fs::read_to_string(example_dir().join("kestrel2.toml")).unwrap());
    let model = Model::new(&vehicle);
    let update = model.structural_update.clone().unwrap().unwrap();
    // The data carry 0.3 % frequency and 1.5 % shape noise (examples/README.md).
    for m in &update.modes {
        assert!((m.after_hz / m.measured_hz - 1.0).abs() < 3e-3, "{m:?}");
        assert!(m.mac_after.unwrap() > 0.998, "{m:?}");
        assert!(m.mac_after > m.mac_before, "{m:?}");
    }
    assert!(update.rms_freq_error_after_pct < 0.2, "{update:?}");
    // The structure the data were made from: shells x0.8 and x0.65, interstage 7.24e8 N m/rad,
    // intertank 4e9 N m/rad; the noise moves the estimate by a few percent (measured 3.0 %,
    // 0.5 %, 3.9 %, 4.3 %).
    for (p, (want, tol)) in update.parameters.iter().zip([(0.8, 0.05), (0.65, 0.05), (7.237e8, 0.1), (4.0e9, 0.15)]) {
        assert!((p.after / want - 1.0).abs() < tol, "{}: {} vs {want}", p.name, p.after);
    }
    // The measured damping reaches the flight model's modes.
    let history = model.modes(&[0.0, 60.0], 4).unwrap();
    assert_eq!(history.damping[0], vec![0.012, 0.014, 0.017, 0.02]);
}

#[test]
fn a_shape_of_the_wrong_length_is_refused_with_its_field() {
    let text = example_without_test()
        + "[[vibration_tests]]\ntime_s = 0.0\nshape_stations_m = [1.0, 2.0]\n\n[[vibration_tests.modes]]\nfreq_hz = 2.3\nshape = [1.0]\n";
    let err = Vehicle::from_text(&text, "kestrel2.toml", &example_dir()).unwrap_err().to_string();
    assert!(
        err.contains("vibration_tests[0].modes[0].shape") && err.contains("1 values for 2 shape stations"),
        "{err}"
    );
}
