//! The design report (`report.html` of `gen design`, rebuilt by `gen report`, with a campaign's
//! summary when given): one self-contained file holding every schedule time's open loop, and a
//! page that draws and answers in a browser (headless Chromium, the Debian package the test
//! command installs).

use nalgebra::Complex;
use std::path::{Path, PathBuf};
use std::process::Command;
use tests::{example_tables, root, run};

/// The example's design directory (shared by the test binaries).
fn design_dir() -> &'static Path {
    example_tables().parent().expect("the design directory")
}

/// A copy of the example's design with a sensor trade study beside it (`gen trade sensor`,
/// the gyro and INS at 30 m), and its report with a 2-run campaign of its tables (built once per
/// test process, in a folder of its own): the page with every section.
fn full_report() -> &'static Path {
    static REPORT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    REPORT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let design = dir.join("design");
        std::fs::create_dir(&design).unwrap();
        for entry in std::fs::read_dir(design_dir()).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "json" || e == "bin") {
                std::fs::copy(&path, design.join(path.file_name().unwrap())).unwrap();
            }
        }
        let vehicle = tests::example("launcher/kestrel2.toml");
        let out = run(
            "gen",
            &[
                "trade",
                "sensor",
                vehicle.to_str().unwrap(),
                "--stations",
                "30",
                "-o",
                design.to_str().unwrap(),
                "--quiet",
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let campaign = dir.join("campaign");
        let out = run(
            "gen",
            &[
                "montecarlo",
                vehicle.to_str().unwrap(),
                "--tables",
                example_tables().to_str().unwrap(),
                "--runs",
                "2",
                "-o",
                campaign.to_str().unwrap(),
                "--allow-failures",
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let with = dir.join("with-campaign.html");
        let args = ["report", design.to_str().unwrap(), "--campaign", campaign.to_str().unwrap(), "-o"];
        let out = run("gen", &[&args[..], &[with.to_str().unwrap()]].concat());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        with
    })
}

/// The JSON data the page carries.
fn embedded_data(html: &str) -> serde_json::Value {
    let start = html.find(r#"<script id="data" type="application/json">"#).expect("the data element")
        + r#"<script id="data" type="application/json">"#.len();
    let end = start + html[start..].find("</script>").expect("the data's end");
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).expect("the data is JSON")
}

#[test]
fn the_report_is_one_self_contained_file_with_every_schedule_time() {
    let html = std::fs::read_to_string(design_dir().join("report.html")).expect("gen design writes report.html");
    assert!(html.len() < 20_000_000, "{} bytes", html.len());
    // Nothing fetched at view time: no external script, style, image or link.
    for outside in ["http://", "https://", " src=", "<link", "@import"] {
        assert!(!html.contains(outside), "the page refers outside itself: {outside}");
    }
    let data = embedded_data(&html);
    let margins: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(design_dir().join("margins.json")).unwrap()).unwrap();
    let points: Vec<f64> = margins["times"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kind"] == "point")
        .map(|t| t["time_s"].as_f64().unwrap())
        .collect();
    let open: Vec<&serde_json::Value> = data["openloop"].as_array().unwrap().iter().collect();
    assert_eq!(open.iter().map(|p| p["time_s"].as_f64().unwrap()).collect::<Vec<_>>(), points);
    for p in &open {
        for plane in ["pitch", "yaw"] {
            let r = &p[plane];
            let n = r["omega_rad_s"].as_array().unwrap().len();
            assert!(
                n >= 600
                    && r["gain_db"].as_array().unwrap().len() == n
                    && r["phase_deg"].as_array().unwrap().len() == n
            );
            // Unwrapped: no jump of half a turn or more between neighbouring samples.
            let phase: Vec<f64> = r["phase_deg"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            assert!(phase.windows(2).all(|w| (w[1] - w[0]).abs() <= 180.0), "t = {}: {plane}", p["time_s"]);
        }
    }
    // `gen report` rebuilds the very page from the directory.
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("report.html");
    let out = run("gen", &["report", design_dir().to_str().unwrap(), "-o", again.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&again).unwrap(), html);
    // With a campaign of the same tables, the page carries its summary (runs, percentiles,
    // envelopes) and `plots/` beside it the envelopes' figures.
    let with = full_report();
    let data = embedded_data(&std::fs::read_to_string(with).unwrap());
    assert_eq!(data["campaign"]["runs"], 2);
    let bands = data["campaign"]["envelopes"]["bands"].as_array().unwrap();
    assert_eq!(bands.len(), 7, "four quantities and the three stations' moments");
    for band in bands {
        let figure =
            with.with_file_name("plots").join(format!("campaign_envelope_{}.svg", band["quantity"].as_str().unwrap()));
        assert!(figure.is_file(), "{}", figure.display());
    }
    let metrics: Vec<&str> =
        data["campaign"]["percentiles"].as_array().unwrap().iter().map(|p| p["metric"].as_str().unwrap()).collect();
    assert!(
        metrics.contains(&"max_q_alpha_pa_rad") && metrics.contains(&"max_bending_moment_n_m_at_17m"),
        "{metrics:?}"
    );
    // A directory without a design is refused with the file it lacks, and nothing is written.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = run("gen", &["report", empty.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("margins.json") && err.lines().count() == 1, "{err}");
    assert!(!empty.join("report.html").exists());
}

/// `plots/` beside the report holds every plot of the page as an SVG file: the margins, the
/// vehicle's histories, both planes' open loop overlaid and at each schedule time, each flight's
/// time histories; a Bode file draws the point's response whole (one polyline with every
/// frequency).
#[test]
fn the_reports_plots_are_svg_files_beside_it() {
    let plots = design_dir().join("plots");
    let data = embedded_data(&std::fs::read_to_string(design_dir().join("report.html")).unwrap());
    let points = data["openloop"].as_array().unwrap();
    let flights = data["histories"].as_array().unwrap().len();
    let mut files: Vec<String> = std::fs::read_dir(&plots)
        .expect("gen design writes plots/")
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3 + 5 + 2 * (2 + 3 * points.len()) + 7 * flights, "{files:?}");
    for name in
        ["margins_rigid_phase.svg", "bending_frequencies.svg", "bode_gain_yaw_all.svg", "flight_calm_q_alpha.svg"]
    {
        assert!(files.contains(&name.to_string()), "{name} in {files:?}");
    }
    for name in &files {
        let svg = std::fs::read_to_string(plots.join(name)).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{name}");
        assert!(svg.contains("<polyline"), "{name} draws no curve");
    }
    let first = points[0]["time_s"].as_f64().unwrap();
    let svg = std::fs::read_to_string(plots.join(format!("bode_gain_pitch_t{first:.2}.svg"))).unwrap();
    let drawn: Vec<usize> = svg
        .split("<polyline")
        .skip(1)
        .map(|p| p.split("points=\"").nth(1).unwrap().split('"').next().unwrap().split_whitespace().count())
        .collect();
    let samples = points[0]["pitch"]["omega_rad_s"].as_array().unwrap().len();
    assert!(drawn.contains(&samples), "a polyline of {samples} points among {drawn:?}");
}

/// A command's JSON output.
fn json_of(name: &str, args: &[&str]) -> serde_json::Value {
    let out = run(name, args);
    assert!(out.status.success(), "{name} {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// `a` equals `b` to the six significant digits the page keeps.
fn six_digits(a: f64, b: f64) -> bool {
    (a - b).abs() <= 5e-6 * b.abs().max(1e-12)
}

/// The page's vehicle and flight histories are the numbers the tools print one at a time:
/// `gen modes`, `gen slosh` and `gen model` at chosen times, and the log of `plant-sim run` with
/// the same tables (its channels by name, its values at t = 60 s).
#[test]
fn the_report_carries_the_model_and_the_flight_as_the_tools_print_them() {
    let data = embedded_data(&std::fs::read_to_string(design_dir().join("report.html")).unwrap());
    let vehicle = tests::example("launcher/kestrel2.toml");
    let vehicle = vehicle.to_str().unwrap();
    let history = data["model"]["history"].as_array().unwrap();
    let at = |t: f64| history.iter().find(|h| h["time_s"].as_f64() == Some(t)).expect("a history entry at t");
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    assert_eq!(num(&history[0]["time_s"]), 0.0);
    assert!(num(&history[history.len() - 1]["time_s"]) > 140.0, "the history spans the first-stage burn");
    let modes = json_of("gen", &["modes", vehicle, "--times", "0:120:3", "--json"]);
    for (i, t) in [0.0, 60.0, 120.0].into_iter().enumerate() {
        for (k, mode) in modes["modes"].as_array().unwrap().iter().enumerate() {
            let (page, printed) = (num(&at(t)["modes"][k]["freq_hz"]), num(&mode["freq_hz"][i]));
            assert!((page - printed).abs() < 1e-9 * printed, "t = {t} mode {}: {page} against {printed}", k + 1);
        }
    }
    let slosh = json_of("gen", &["slosh", vehicle, "--time", "60", "--json"]);
    let printed: Vec<&serde_json::Value> =
        slosh["tanks"].as_array().unwrap().iter().flat_map(|t| t["pendulums"].as_array().unwrap()).collect();
    let page = at(60.0)["pendulums"].as_array().unwrap();
    assert_eq!(page.len(), printed.len());
    for (p, q) in page.iter().zip(printed) {
        for field in ["freq_hz", "mass_kg", "length_m", "hinge_station_m"] {
            assert_eq!(p[field], q[field], "{field}");
        }
    }
    let model = json_of("gen", &["model", vehicle, "--time", "60", "--json"]);
    for field in ["mass_kg", "cg_station_m", "pitch_inertia_kg_m2"] {
        assert_eq!(at(60.0)[field], model["mass"][field], "{field}");
    }
    // The calm verification flight's history against plant-sim's log of the same flight.
    let dir = tempfile::tempdir().unwrap();
    let (log, csv) = (dir.path().join("flight.bin"), dir.path().join("flight.csv"));
    let tables = example_tables().to_str().unwrap();
    let out =
        run("plant-sim", &["run", vehicle, "--tables", tables, "--duration", "60.5", "--log", log.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = run("plant-sim", &["csv", log.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let names: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let flight = &data["histories"][0];
    assert_eq!(flight["case"], "calm");
    let page_names: Vec<&str> = flight["names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    assert_eq!(page_names, names, "the page's channels are the log's");
    let row: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>())
        .find(|r| r[0] == 60.0)
        .expect("the log's row at 60 s");
    let period = num(&flight["period_s"]);
    let index = (60.0 / period).round() as usize;
    for (k, name) in names.iter().enumerate() {
        let page = num(&flight["columns"][k][index]);
        assert!(six_digits(page, row[k]), "{name} at 60 s: {page} on the page, {} in the log", row[k]);
    }
}

/// The loop's parts on the page are the design's: the filters' response is that of the biquads
/// `tables.bin` carries (evaluated here from `tables.json`'s f32 coefficients), the modes are the
/// ones the margins judged (same frequency, their band the dispersions' extremes around it), the
/// design model's states are a subset of the plant's order, and the free play's bands name them.
#[test]
fn the_reports_loop_parts_are_the_tables_filters_and_the_judged_modes() {
    let data = embedded_data(&std::fs::read_to_string(design_dir().join("report.html")).unwrap());
    let tables: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(design_dir().join("tables.json")).unwrap()).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let rate_hz = num(&data["controller_rate_hz"]);
    let loops = data["loops"].as_array().unwrap();
    assert_eq!(loops.len(), tables["points"].as_array().unwrap().len());
    for (point, table) in loops.iter().zip(tables["points"].as_array().unwrap()) {
        // The tables carry times in f32.
        assert!((num(&point["time_s"]) - num(&table["time_s"])).abs() < 1e-5);
        let entry = data["times"].as_array().unwrap().iter().find(|e| e["time_s"] == point["time_s"]).unwrap();
        for (p, plane) in ["pitch", "yaw"].into_iter().enumerate() {
            let view = &point[plane];
            let omega: Vec<f64> = view["omega_rad_s"].as_array().unwrap().iter().map(num).collect();
            for channel in 0..2 {
                let sections = table["planes"][p]["filters"][channel].as_array().unwrap();
                let page = view["filters"][channel]["gain_db"].as_array().unwrap();
                for (w, shown) in omega.iter().zip(page).step_by(7) {
                    let z1 = Complex::from_polar(1.0, -w / rate_hz);
                    let h = sections.iter().fold(Complex::new(1.0, 0.0), |h, s| {
                        let (b, a) = (&s["b"], &s["a"]);
                        h * (num(&b[0]) + z1 * num(&b[1]) + z1 * z1 * num(&b[2]))
                            / (1.0 + z1 * num(&a[0]) + z1 * z1 * num(&a[1]))
                    });
                    let gain_db = 20.0 * h.norm().log10();
                    assert!((num(shown) - gain_db).abs() < 1e-3, "t = {} {plane} at {w} rad/s", point["time_s"]);
                }
                for part in ["plant", "design"] {
                    assert_eq!(view[part][channel]["gain_db"].as_array().unwrap().len(), omega.len());
                }
            }
            assert!(view["design_states"].as_array().unwrap().len() == num(&view["design_order"]) as usize);
            assert!(num(&view["design_order"]) < num(&view["plant_order"]));
            let judged = entry[plane]["margins"]["modes"].as_array().unwrap();
            let modes = view["modes"].as_array().unwrap();
            assert_eq!(modes.len(), judged.len());
            for (m, j) in modes.iter().zip(judged) {
                assert_eq!((&m["name"], &m["omega_rad_s"]), (&j["mode"], &j["omega_rad_s"]));
                let [lo, hi] = [num(&m["band_rad_s"][0]), num(&m["band_rad_s"][1])];
                assert!(lo < num(&m["omega_rad_s"]) && num(&m["omega_rad_s"]) < hi);
                for measure in [&m["controllability"], &m["observability"][0], &m["observability"][1]] {
                    assert!(num(measure) > 0.0 && num(measure) <= 1.0, "{}: {measure}", m["name"]);
                }
            }
            // The free play's bands: inside the sweep, the cycle's stretch beyond the free play,
            // named by one of the loop's modes.
            for band in view["free_play"].as_array().unwrap() {
                let [lo, hi] = [num(&band["linkage_fraction"][0]), num(&band["linkage_fraction"][1])];
                assert!((0.0099..1.0).contains(&lo) && lo <= hi && hi < 1.0, "{band}");
                assert!(num(&band["stretch_over_half_free_play"]) > 1.0);
                assert!(modes.iter().any(|m| m["name"] == band["nearest_mode"]), "{band}");
            }
        }
    }
}

/// Headless Chromium opens the page with `#selftest`: the page checks that every plot is drawn,
/// that the time selectors redraw the open loop, the side view and the flight, that the
/// animations advance (timers run in the browser's virtual time), and writes its verdict into
/// the page, which `--dump-dom` prints; the browser's console must hold no error. The
/// any-variable picker offers exactly the channels of the flight's log. A screenshot goes to
/// `target/tests/report.png`.
#[test]
fn the_report_draws_and_answers_in_a_browser() {
    let page = design_dir().join("report.html");
    let browser = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|b| Command::new(b).arg("--version").output().is_ok_and(|o| o.status.success()))
        .expect("headless Chromium is needed: apt-get install chromium (tests/run.sh does)");
    let profile = tempfile::tempdir().unwrap();
    let chromium = |extra: &[&str], url: String| {
        Command::new(browser)
            .args(["--headless=new", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0"])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .args(extra)
            .arg(url)
            .output()
            .expect("chromium runs")
    };
    let out = chromium(&["--virtual-time-budget=10000", "--dump-dom"], format!("file://{}#selftest", page.display()));
    let dom = String::from_utf8_lossy(&out.stdout);
    let verdict = dom.split("<pre id=\"selftest\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("");
    assert!(verdict.starts_with("selftest ok"), "the page says: {verdict:?}");
    let offered: Vec<&str> = dom
        .split("<select id=\"yvar\">")
        .nth(1)
        .and_then(|s| s.split("</select>").next())
        .unwrap_or("")
        .split("<option value=\"")
        .skip(1)
        .filter_map(|o| o.split('"').next())
        .collect();
    let data = embedded_data(&std::fs::read_to_string(&page).unwrap());
    let logged: Vec<&str> =
        data["histories"][0]["names"].as_array().unwrap().iter().filter_map(|n| n.as_str()).collect();
    assert!(logged.len() > 40 && offered == logged, "the picker offers {offered:?}");
    let console = String::from_utf8_lossy(&out.stderr);
    let errors: Vec<&str> =
        console.lines().filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error"))).collect();
    assert!(errors.is_empty(), "console errors: {errors:?}");
    // With a campaign and a trade study, their plots are drawn too (the selftest checks every
    // canvas, and that the trade's time selector redraws the modes' gains along the body).
    let out = chromium(
        &["--virtual-time-budget=10000", "--dump-dom"],
        format!("file://{}#selftest", full_report().display()),
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    let verdict = dom.split("<pre id=\"selftest\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("");
    assert!(
        verdict.starts_with("selftest ok")
            && dom.contains("id=\"envelope_q_alpha_pa_rad\"")
            && dom.contains("id=\"trade_sensor_gain\""),
        "with a campaign and a trade: {verdict:?}"
    );
    let shot: PathBuf = root().join("target/tests/report.png");
    let out = chromium(
        &["--hide-scrollbars", "--window-size=1150,2000", &format!("--screenshot={}", shot.display())],
        format!("file://{}", page.display()),
    );
    assert!(out.status.success() && shot.is_file(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `gen trade` designs each changed vehicle as `gen design` does: the filed vehicle's case has
/// `margins.json`'s worst margins (the rigid ones and each mode's, over every time and plane) and
/// `flights.json`'s calm flight (the same tables fly the same air). The moved sensors' case is
/// judged both ways: designed again at every point and midpoint, and with the filed controller
/// at the points. The modes' slopes the study reports at the filed gyro station are those the
/// linearized plant's gyro reads, sign included (`gen linearize`: its output row on the modal
/// rates, through the plant's own sensor model).
#[test]
fn a_trade_study_designs_as_gen_design_does_and_reads_the_slopes_the_plant_flies() {
    let dir = full_report().parent().unwrap().join("design");
    let trade: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("trade-sensor.json")).unwrap()).unwrap();
    let margins: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(design_dir().join("margins.json")).unwrap()).unwrap();
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::INFINITY);
    let (mut gm, mut pm) = (f64::INFINITY, f64::INFINITY);
    let mut modes: Vec<(String, f64, f64)> = Vec::new();
    for t in margins["times"].as_array().unwrap() {
        for plane in ["pitch", "yaw"] {
            let m = &t[plane]["margins"];
            gm = gm.min(num(&m["rigid_gain_margin_db"]).abs());
            pm = pm.min(num(&m["rigid_phase_margin_deg"]));
            for mode in m["modes"].as_array().unwrap() {
                let (name, slack, margin) = (mode["mode"].as_str().unwrap(), num(&mode["slack"]), num(&mode["margin"]));
                match modes.iter_mut().find(|w| w.0 == name) {
                    Some(w) if w.1 > slack => *w = (name.into(), slack, margin),
                    Some(_) => {}
                    None => modes.push((name.into(), slack, margin)),
                }
            }
        }
    }
    let filed = &trade["baseline"]["redesigned"];
    assert_eq!(num(&filed["margins"]["rigid_gain_margin_db"]), gm);
    assert_eq!(num(&filed["margins"]["rigid_phase_margin_deg"]), pm);
    let judged = filed["margins"]["modes"].as_array().unwrap();
    assert_eq!(judged.len(), modes.len());
    for (name, slack, margin) in &modes {
        let w = judged.iter().find(|w| w["mode"] == name.as_str()).unwrap_or_else(|| panic!("{name}"));
        assert_eq!((num(&w["slack"]), num(&w["margin"])), (*slack, *margin), "{name}");
    }
    let flights: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(design_dir().join("flights.json")).unwrap()).unwrap();
    let calm = &flights[0]["summary"];
    for peak in ["max_dynamic_pressure_pa", "max_q_alpha_pa_rad", "max_gimbal_deg", "max_attitude_error_deg"] {
        assert_eq!(num(&filed["flight"][peak]), num(&calm[peak]), "{peak}");
    }
    let points = margins["times"].as_array().unwrap().iter().filter(|t| t["kind"] == "point").count();
    let moved = &trade["cases"][0];
    assert_eq!(moved["values"][0], 30.0);
    assert_eq!(moved["redesigned"]["margins"]["loops"], 2 * margins["times"].as_array().unwrap().len());
    assert_eq!(moved["as_designed"]["margins"]["loops"], 2 * points);

    let slopes = &trade["slopes"];
    let times = slopes["times_s"].as_array().unwrap();
    let k = times.len() / 2;
    let t = num(&times[k]);
    let station = slopes["stations_m"].as_array().unwrap().iter().position(|x| num(x) == 9.3).expect("9.3 m listed");
    let lti = tempfile::tempdir().unwrap();
    let file = lti.path().join("lin.json");
    let vehicle = tests::example("launcher/kestrel2.toml");
    let out = run(
        "gen",
        &[
            "linearize",
            vehicle.to_str().unwrap(),
            "--time",
            &t.to_string(),
            "--outputs",
            "rate_gyro_fwd_pitch_rate_rad_s",
            "-o",
            file.to_str().unwrap(),
            "--quiet",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let lin: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let states: Vec<&str> = lin["states"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
    for mode in slopes["modes"].as_array().unwrap() {
        let index = mode["index"].as_u64().unwrap();
        let column = states.iter().position(|s| *s == format!("eta_dot_pitch_{index}")).unwrap();
        let read = num(&lin["C"][0][column]);
        let reported = num(&mode["slope"][k][station]);
        assert!(
            // Six digits in the JSON, and the plant's coefficients interpolated between modes
            // solved on its own time grid: 1.4e-5 to 8.8e-5 apart at 75.5 s (mode 1 to 4), with
            // the same signs (both track the modes from lift-off); a station 0.5 m off is
            // several per cent.
            (reported - read).abs() <= 3e-4 * read.abs(),
            "bending {index} at t = {t} s: slope {reported} against the gyro's {read}"
        );
    }
}
