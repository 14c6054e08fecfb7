//! The controller's redundancy management on the example, in the nonlinear closed loop: the
//! forward rate gyro (the one the design measures with) fails 60 s into the design-wind ascent,
//! invalid, stuck or noisy, and the controller flies on the aft gyro within the vehicle's limits
//! (attitude error 5 deg, angle of attack 10 deg, q-alpha 4000 Pa rad), every command after the
//! failure reporting the degraded redundancy.

use serde_json::Value;
use tests::{example_flight, run};

/// The example's flight with `extra` arguments: exit status, JSON summary and stderr.
fn fly(extra: &[&str]) -> (bool, Value, String) {
    let mut args = example_flight("151");
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    let json = serde_json::from_slice(&out.stdout).unwrap_or(Value::Null);
    (out.status.success(), json, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_gyro_failed_mid_flight_leaves_the_vehicle_flown_on_the_other() {
    let (ok, nominal, err) = fly(&[]);
    assert!(ok, "{err}");
    assert_eq!(nominal["fault_ticks"], 0);
    for kind in ["invalid", "stuck", "noise=0.05"] {
        let fault = format!("rate gyro fwd:{kind}@60");
        let (ok, json, err) = fly(&["--sensor-fault", &fault]);
        assert!(ok, "{fault}: {err}");
        assert_eq!(json["finite"], true, "{fault}");
        let value = |k: &str| json[k].as_f64().unwrap_or_else(|| panic!("{fault}: no {k}"));
        assert!(value("max_attitude_error_deg") < 5.0, "{fault}: {json}");
        assert!(value("max_alpha_deg") < 10.0, "{fault}: {json}");
        assert!(value("max_q_alpha_pa_rad") < 4000.0, "{fault}: {json}");
        // From the failure (noisy: once outvoted, within half a second) to the end, 91 s at
        // 100 Hz, every command says GYRO_FAILED: the only limit the flight exceeds.
        let faulted = json["fault_ticks"].as_u64().unwrap();
        assert!((9000..=9101).contains(&faulted), "{fault}: {faulted} faulted commands");
        let exceeded: Vec<&str> =
            json["limits_exceeded"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
        assert_eq!(exceeded, [format!("{faulted} commands after lift-off reported faults")], "{fault}");
    }
}

#[test]
fn a_sensor_fault_that_names_no_sensor_is_refused_in_one_line() {
    let (ok, _, err) = fly(&["--sensor-fault", "rate gyro mid:stuck@60"]);
    assert!(!ok);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("\"rate gyro mid:stuck@60\"") && err.contains("no sensor of that name"), "{err}");
}
