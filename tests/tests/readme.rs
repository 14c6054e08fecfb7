//! The README's figures are the product's, not a copy: the example's flight through the design
//! wind is flown again and every command digest, the flight summary's figures and the design's
//! tightest margins that README.md quotes must be what this build gives. A change that moves
//! them fails here until the README is updated.

use serde_json::Value;
use tests::{example_flight, example_tables, root, run};

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

/// Every 16-hex-digit word that follows `after` in `text`.
fn words_after<'t>(text: &'t str, after: &str) -> Vec<&'t str> {
    text.match_indices(after)
        .filter_map(|(i, _)| text[i + after.len()..].split_whitespace().next())
        .filter(|w| w.len() == 16 && w.chars().all(|c| c.is_ascii_hexdigit()))
        .collect()
}

#[test]
fn the_readme_quotes_this_builds_flight() {
    let args = example_flight("151");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = readme();
    let digest = json["command_digest"].as_str().unwrap();
    let quoted = words_after(&text, "command digest ");
    assert!(quoted.len() >= 3, "the README quotes the digest {} times", quoted.len());
    for q in quoted {
        assert_eq!(q, digest, "README.md quotes command digest {q}; this build flies {digest}");
    }
    let f = |k: &str| json[k].as_f64().unwrap_or_else(|| panic!("no {k}"));
    for line in [
        format!("max q-alpha {:.0} Pa rad, max alpha {:.2} deg", f("max_q_alpha_pa_rad"), f("max_alpha_deg")),
        format!("max gimbal {:.2} deg, max gimbal rate {:.2} deg/s", f("max_gimbal_deg"), f("max_gimbal_rate_deg_s")),
        format!("max attitude error {:.2} deg", f("max_attitude_error_deg")),
        format!("final altitude {:.0} m, speed {:.1} m/s", f("final_altitude_m"), f("final_speed_m_s")),
    ] {
        assert!(text.contains(&line), "README.md does not say {line:?}");
    }
}

#[test]
fn the_readme_quotes_this_builds_tightest_margins() {
    let margins: Value =
        serde_json::from_slice(&std::fs::read(example_tables().with_file_name("margins.json")).unwrap()).unwrap();
    // The smallest rigid phase margin and |gain margin| over every time and plane, with their times.
    let mut pm = (f64::INFINITY, 0.0);
    let mut gm = (f64::INFINITY, 0.0);
    for t in margins["times"].as_array().unwrap() {
        let time = t["time_s"].as_f64().unwrap();
        for plane in ["pitch", "yaw"] {
            let m = &t[plane]["margins"];
            if let Some(p) = m["rigid_phase_margin_deg"].as_f64().filter(|p| *p < pm.0) {
                pm = (p, time);
            }
            if let Some(g) = m["rigid_gain_margin_db"].as_f64().map(f64::abs).filter(|g| *g < gm.0) {
                gm = (g, time);
            }
        }
    }
    let claim =
        format!("rigid phase margin {:.1} deg at {:.1} s and gain margin {:.1} dB at {:.1} s", pm.0, pm.1, gm.0, gm.1);
    assert!(readme().replace('\n', " ").contains(&claim), "README.md does not say {claim:?}");
}
