//! The README's figures are the product's, not a copy: the example's flights through the design
//! wind (the tables and the baseline PD loop) are flown again and every command digest, flight
//! summary and baseline figure, the design's closing summary and tightest margins, and the
//! model's printout that README.md quotes must be what this build gives (tests/cross.sh checks
//! the flight-processor block the same way). A change that moves them fails here until the README is updated.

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

/// `plant-sim run` of the example through the design wind: with the tables (`tables`) or the
/// baseline PD loop, as text or (`json`) a JSON summary.
fn fly(tables: bool, json: bool) -> String {
    let mut args = example_flight("151");
    if !tables {
        let at = args.iter().position(|a| a == "--tables").unwrap();
        args.drain(at..at + 2);
    }
    if !json {
        args.retain(|a| a != "--json");
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = run("plant-sim", &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// The README's code blocks whose first line starts with `start`, without their elisions
/// (`...` lines).
fn blocks<'t>(text: &'t str, start: &str) -> Vec<Vec<&'t str>> {
    text.split("```")
        .skip(1)
        .step_by(2)
        .map(|block| block.lines().skip(1).filter(|l| !l.is_empty() && l.trim() != "...").collect::<Vec<_>>())
        .filter(|lines| lines.first().is_some_and(|l| l.starts_with(start)))
        .collect()
}

/// Whether every line of `block` is a line of `output` (trailing blanks aside); a line that
/// ends in `...` quotes the start of one.
fn quotes(block: &[&str], output: &str) -> bool {
    block.iter().all(|line| {
        let line = line.trim_end();
        match line.strip_suffix("...") {
            Some(start) => output.lines().any(|o| o.starts_with(start.trim_end())),
            None => output.lines().any(|o| o.trim_end() == line),
        }
    })
}

/// Every summary the README prints is, line for line, what this build's `plant-sim` prints for
/// the tables or the baseline; each digest it quotes is the tables' flight.
#[test]
fn the_readme_quotes_this_builds_flights() {
    let text = readme();
    let flown = [fly(true, false), fly(false, false)];
    let summaries = blocks(&text, "flew ");
    assert_eq!(summaries.len(), 2, "the README's flight summaries");
    let mut matched = [false; 2];
    for block in &summaries {
        let Some(k) = flown.iter().position(|out| quotes(block, out)) else {
            panic!(
                "README.md prints a summary this build does not fly:\n{}\nflown:\n{}\n{}",
                block.join("\n"),
                flown[0],
                flown[1]
            );
        };
        matched[k] = true;
    }
    assert_eq!(matched, [true, true], "one summary of each flight");
    let digest = flown[0].lines().find_map(|l| l.strip_prefix("command digest ")).unwrap();
    let quoted = words_after(&text, "command digest ");
    assert!(quoted.len() >= 3, "the README quotes the digest {} times", quoted.len());
    for q in quoted {
        assert_eq!(q, digest, "README.md quotes command digest {q}; this build flies {digest}");
    }
}

/// The README's comparison with the baseline PD loop quotes the baseline's flight.
#[test]
fn the_readme_quotes_this_builds_baseline() {
    let json: Value = serde_json::from_str(&fly(false, true)).unwrap();
    let f = |k: &str| json[k].as_f64().unwrap_or_else(|| panic!("no {k}"));
    let claim = format!(
        "(the baseline PD on the same wind: q-alpha {:.0} Pa rad, gimbal {:.2} deg, modal amplitude {:.2}, slosh {:.3} m)",
        f("max_q_alpha_pa_rad"),
        f("max_gimbal_deg"),
        f("max_bending_eta"),
        f("max_slosh_m")
    );
    assert!(readme().replace('\n', " ").contains(&claim), "README.md does not say {claim:?}");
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

/// What `gen design` prints on the example with the design wind ("What comes out") and what
/// `gen model` prints at 60 s are, line for line, this build's.
#[test]
fn the_readme_quotes_this_builds_design_and_model() {
    let text = readme();
    let vehicle = tests::example("launcher/kestrel2.toml");
    let wind = tests::example("wind/design-wind.toml");
    let dir = root().join(format!("target/tests/readme-design-{}", std::process::id()));
    let (v, w, d) = (vehicle.to_str().unwrap(), wind.to_str().unwrap(), dir.to_str().unwrap());
    let design = run("gen", &["design", v, "-o", d, "--wind", w]);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(design.status.success(), "{}", String::from_utf8_lossy(&design.stderr));
    let model = run("gen", &["model", v, "--time", "60"]);
    assert!(model.status.success());
    for (start, out) in [("     t_s      kind", design.stdout), ("Kestrel-2 at t = 60 s", model.stdout)] {
        let out = String::from_utf8(out).unwrap();
        let found = blocks(&text, start);
        assert_eq!(found.len(), 1, "README blocks starting {start:?}");
        assert!(quotes(&found[0], &out), "README.md quotes\n{}\nthis build prints\n{out}", found[0].join("\n"));
    }
}

/// docs/testing.md names the test that holds each claim: every test function it names exists.
#[test]
fn docs_testing_names_tests_that_exist() {
    let table = std::fs::read_to_string(root().join("docs/testing.md")).unwrap();
    let mut sources = String::new();
    let mut folders = vec![root()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap().flatten() {
            let path = entry.path();
            let name = entry.file_name().to_string_lossy().into_owned();
            if path.is_dir() && !name.starts_with('.') && name != "target" {
                folders.push(path);
            } else if name.ends_with(".rs") {
                sources += &std::fs::read_to_string(&path).unwrap_or_default();
            }
        }
    }
    // Backticked snake_case names of three words or more are test functions.
    let named: Vec<&str> = table
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|w| {
            w.matches('_').count() >= 2 && w.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        })
        .collect();
    assert!(named.len() > 40, "{} test names", named.len());
    for name in named {
        assert!(sources.contains(&format!("fn {name}(")), "docs/testing.md names {name}, which is no function");
    }
}
