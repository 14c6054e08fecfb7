//! The report's plots as SVG files (`OUTDIR/plots` of `gen design` and `gen report`), for papers
//! and reviews: drawn from the very data the page carries (`report::data`), so a file and the
//! page's plot show the same numbers.
//!
//! Files: the margins over the ascent (`margins_*.svg`), the vehicle's mass properties and
//! frequencies over the burn, both planes' open loop at every schedule time overlaid
//! (`bode_*_all.svg`) and at each time (`bode_gain_*`, `bode_phase_*`, `nichols_*` with the
//! critical point and the rigid targets' exclusion zone, the time in the name), the
//! verification flights' time histories (`flight_<case>_*.svg`), the trade studies of `gen trade`
//! (`trade_<study>_*.svg`), and with a campaign its envelopes (`campaign_envelope_*.svg`).

use crate::plot::{Curve, Figure};
use anyhow::{Context, Result};
use serde_json::Value;
use std::path::Path;

/// The numbers of a JSON array (null where one is not a number).
fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().map_or_else(Vec::new, |a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
}

fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// A file name's safe form of a case or time.
fn slug(text: &str) -> String {
    text.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '-' { c } else { '_' }).collect()
}

const PLANES: [&str; 2] = ["pitch", "yaw"];

/// Writes every figure of the report's `data` into `dir` (created if missing); returns how many.
pub fn write_all(data: &Value, dir: &Path) -> Result<usize> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let vehicle = data["vehicle"].as_str().unwrap_or("vehicle");
    let mut figures: Vec<(String, Figure)> = Vec::new();
    figures.extend(margins(data, vehicle));
    figures.extend(vehicle_history(data, vehicle));
    figures.extend(open_loops(data, vehicle));
    figures.extend(flights(data, vehicle));
    figures.extend(envelopes(data, vehicle));
    for trade in data["trades"].as_array().into_iter().flatten() {
        figures.extend(trade_figures(trade, vehicle));
    }
    for (name, figure) in &figures {
        figure.write(&dir.join(name))?;
    }
    Ok(figures.len())
}

/// Rigid gain and phase margins and the worst flexible slack over the ascent, both planes.
fn margins(data: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let times = data["times"].as_array().cloned().unwrap_or_default();
    let t: Vec<f64> = times.iter().map(|e| number(&e["time_s"])).collect();
    let targets = &data["targets"];
    let curves = |value: &dyn Fn(&Value) -> f64| -> Vec<Curve> {
        PLANES
            .iter()
            .enumerate()
            .map(|(k, plane)| Curve {
                label: Some((*plane).into()),
                points: t.iter().copied().zip(times.iter().map(|e| value(&e[*plane]["margins"]))).collect(),
                dashed: k == 1,
                color: k,
            })
            .collect()
    };
    let worst_slack = |m: &Value| {
        m["modes"]
            .as_array()
            .map_or(f64::NAN, |modes| modes.iter().map(|x| number(&x["slack"])).fold(f64::INFINITY, f64::min))
    };
    let gm = number(&targets["rigid_gain_margin_db"]);
    let figure = |caption: &str, y: &str, targets: Vec<f64>, curves: Vec<Curve>| Figure {
        targets,
        ..Figure::against_time(format!("{vehicle}: {caption}"), y, curves)
    };
    vec![
        (
            "margins_rigid_gain.svg".into(),
            figure("rigid gain margin", "dB", vec![gm, -gm], curves(&|m| number(&m["rigid_gain_margin_db"]))),
        ),
        (
            "margins_rigid_phase.svg".into(),
            figure(
                "rigid phase margin",
                "deg",
                vec![number(&targets["rigid_phase_margin_deg"])],
                curves(&|m| number(&m["rigid_phase_margin_deg"])),
            ),
        ),
        (
            "margins_flexible_slack.svg".into(),
            figure("worst flexible-mode slack over its target", "dB or deg", vec![0.0], curves(&worst_slack)),
        ),
    ]
}

/// Mass, centre of mass, inertia, bending and slosh frequencies over the burn.
fn vehicle_history(data: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let history = data["model"]["history"].as_array().cloned().unwrap_or_default();
    let t: Vec<f64> = history.iter().map(|h| number(&h["time_s"])).collect();
    let series = |label: Option<String>, color: usize, f: &dyn Fn(&Value) -> f64| Curve {
        label,
        points: t.iter().copied().zip(history.iter().map(f)).collect(),
        color,
        ..Curve::default()
    };
    let figure =
        |caption: &str, y: &str, curves: Vec<Curve>| Figure::against_time(format!("{vehicle}: {caption}"), y, curves);
    let modes = history.first().and_then(|h| h["modes"].as_array()).map_or(0, Vec::len);
    let bending = (0..modes)
        .map(|k| series(Some(format!("mode {}", k + 1)), k, &|h: &Value| number(&h["modes"][k]["freq_hz"])))
        .collect();
    let mut pendulums: Vec<(String, usize)> = Vec::new();
    for h in &history {
        for p in h["pendulums"].as_array().into_iter().flatten() {
            let key = (p["tank"].as_str().unwrap_or("").to_owned(), p["harmonic"].as_u64().unwrap_or(1) as usize);
            if !pendulums.contains(&key) {
                pendulums.push(key);
            }
        }
    }
    let slosh = pendulums
        .iter()
        .enumerate()
        .map(|(k, (tank, harmonic))| {
            series(Some(format!("{tank} {harmonic}")), k, &|h: &Value| {
                h["pendulums"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .find(|p| p["tank"] == tank.as_str() && p["harmonic"] == *harmonic)
                    .map_or(f64::NAN, |p| number(&p["freq_hz"]))
            })
        })
        .collect();
    vec![
        ("mass.svg".into(), figure("mass", "t", vec![series(None, 0, &|h| number(&h["mass_kg"]) / 1000.0)])),
        (
            "centre_of_mass.svg".into(),
            figure("centre of mass station", "m from the nose", vec![series(None, 0, &|h| number(&h["cg_station_m"]))]),
        ),
        (
            "pitch_inertia.svg".into(),
            figure(
                "pitch inertia about the centre of mass",
                "10^6 kg m^2",
                vec![series(None, 0, &|h| number(&h["pitch_inertia_kg_m2"]) / 1e6)],
            ),
        ),
        ("bending_frequencies.svg".into(), figure("bending frequencies", "Hz", bending)),
        ("slosh_frequencies.svg".into(), figure("slosh pendulum frequencies", "Hz", slosh)),
    ]
}

/// Both planes' open loop: every time overlaid, and each time's Bode gain, phase and Nichols.
fn open_loops(data: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let points = data["openloop"].as_array().cloned().unwrap_or_default();
    let nyquist = std::f64::consts::PI * number(&data["controller_rate_hz"]);
    let targets = &data["targets"];
    let bode = |caption: String, y: &str, curves: Vec<Curve>, targets: Vec<f64>| Figure {
        caption,
        x_label: "frequency [rad/s]".into(),
        y_label: y.into(),
        log_x: true,
        x_range: Some(0.05..nyquist),
        targets,
        curves,
        ..Figure::default()
    };
    let curve = |r: &Value, field: &str, color: usize, label: Option<String>| Curve {
        label,
        points: numbers(&r["omega_rad_s"]).into_iter().zip(numbers(&r[field])).collect(),
        color,
        ..Curve::default()
    };
    let gain_targets = vec![0.0, -number(&targets["flex_attenuation_db"])];
    // The rigid targets' exclusion zone around the critical point.
    let (gm, pm) = (number(&targets["rigid_gain_margin_db"]), number(&targets["rigid_phase_margin_deg"]));
    let mut out = Vec::new();
    for plane in PLANES {
        for (field, y, what) in [("gain_db", "dB", "gain"), ("phase_deg", "deg", "phase")] {
            let curves = points
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    curve(&p[plane], field, k, (k % 10 == 0).then(|| format!("t = {:.1} s", number(&p["time_s"]))))
                })
                .collect();
            let targets = if what == "gain" { gain_targets.clone() } else { Vec::new() };
            out.push((
                format!("bode_{what}_{plane}_all.svg"),
                bode(format!("{vehicle}, {plane}: open-loop {what} at every schedule time"), y, curves, targets),
            ));
        }
        for p in &points {
            let t = number(&p["time_s"]);
            let tag = slug(&format!("{plane}_t{t:.2}"));
            let r = &p[plane];
            out.push((
                format!("bode_gain_{tag}.svg"),
                bode(
                    format!("{vehicle}, {plane}, t = {t:.2} s: open-loop gain"),
                    "dB",
                    vec![curve(r, "gain_db", 0, None)],
                    gain_targets.clone(),
                ),
            ));
            out.push((
                format!("bode_phase_{tag}.svg"),
                bode(
                    format!("{vehicle}, {plane}, t = {t:.2} s: open-loop phase"),
                    "deg",
                    vec![curve(r, "phase_deg", 0, None)],
                    Vec::new(),
                ),
            ));
            // Phase modulo 360 into (-360, 0], broken where it wraps.
            let mut points = Vec::new();
            let mut previous: Option<f64> = None;
            for (phase, gain) in numbers(&r["phase_deg"]).into_iter().zip(numbers(&r["gain_db"])) {
                let wrapped = phase - 360.0 * (phase / 360.0).ceil();
                if previous.is_some_and(|p| (wrapped - p).abs() > 90.0) {
                    points.push((f64::NAN, f64::NAN));
                }
                points.push((wrapped, gain));
                previous = Some(wrapped);
            }
            out.push((
                format!("nichols_{tag}.svg"),
                Figure {
                    caption: format!("{vehicle}, {plane}, t = {t:.2} s: Nichols chart"),
                    x_label: "phase [deg, modulo 360]".into(),
                    y_label: "gain [dB]".into(),
                    x_range: Some(-360.0..0.0),
                    y_range: Some(-60.0..60.0),
                    targets: vec![0.0],
                    zones: vec![((-180.0 - pm)..(-180.0 + pm), (-gm)..gm)],
                    marks: vec![(-180.0, 0.0)],
                    curves: vec![Curve { points, ..Curve::default() }],
                    ..Figure::default()
                },
            ));
        }
    }
    out
}

/// Each verification flight's time histories.
fn flights(data: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let mut out = Vec::new();
    for h in data["histories"].as_array().into_iter().flatten() {
        let case = h["case"].as_str().unwrap_or("flight");
        let names: Vec<&str> = h["names"].as_array().into_iter().flatten().filter_map(Value::as_str).collect();
        let column = |name: &str| names.iter().position(|n| *n == name).map(|k| numbers(&h["columns"][k]));
        let Some(t) = column("t_s") else { continue };
        let q = column("dynamic_pressure_pa").unwrap_or_default();
        let line = |name: &str, color: usize, dashed: bool, scale: f64, aloft_only: bool| Curve {
            label: Some(name.into()),
            points: t
                .iter()
                .copied()
                .zip(column(name).unwrap_or_default())
                .enumerate()
                .map(|(i, (x, y))| {
                    (x, if aloft_only && q.get(i).is_none_or(|q| *q <= 1000.0) { f64::NAN } else { y * scale })
                })
                .collect(),
            dashed,
            color,
        };
        // The pitch channels of a family and their yaw twins, dashed (a pair that stays zero, an
        // engine that does not burn, left out).
        let moving = |name: &str| column(name).is_some_and(|c| c.iter().any(|v| *v != 0.0));
        let planes = |pitch: &str, yaw: &str, scale: f64| -> Vec<Curve> {
            names
                .iter()
                .filter_map(|n| n.strip_prefix(pitch))
                .filter(|suffix| moving(&format!("{pitch}{suffix}")) || moving(&format!("{yaw}{suffix}")))
                .enumerate()
                .flat_map(|(k, suffix)| {
                    [
                        line(&format!("{pitch}{suffix}"), k, false, scale, false),
                        line(&format!("{yaw}{suffix}"), k, true, scale, false),
                    ]
                })
                .collect()
        };
        let figure = |what: &str, y: &str, curves: Vec<Curve>| {
            Figure::against_time(format!("{vehicle}, {case}: {what}"), y, curves)
        };
        let rad_to_deg = 180.0 / std::f64::consts::PI;
        let slug = slug(case);
        out.extend([
            (
                format!("flight_{slug}_attitude_error.svg"),
                figure("attitude error", "deg", vec![line("attitude_error_deg", 0, false, 1.0, false)]),
            ),
            (
                format!("flight_{slug}_alpha.svg"),
                figure(
                    "angle of attack and sideslip (where q > 1 kPa)",
                    "deg",
                    vec![line("alpha_deg", 0, false, 1.0, true), line("beta_deg", 1, true, 1.0, true)],
                ),
            ),
            (
                format!("flight_{slug}_q_alpha.svg"),
                figure("q-alpha", "Pa rad", vec![line("q_alpha_pa_rad", 0, false, 1.0, false)]),
            ),
            (
                format!("flight_{slug}_gimbal.svg"),
                figure("gimbal angle", "deg", planes("gimbal_pitch_rad_", "gimbal_yaw_rad_", rad_to_deg)),
            ),
            (
                format!("flight_{slug}_bending.svg"),
                figure("bending mode coordinates", "kg^0.5 m", planes("eta_pitch_", "eta_yaw_", 1.0)),
            ),
            (
                format!("flight_{slug}_slosh.svg"),
                figure("slosh bob displacement", "m", planes("slosh_z_m_", "slosh_y_m_", 1.0)),
            ),
            (
                format!("flight_{slug}_bending_moment.svg"),
                figure(
                    "bending moment at each cut",
                    "MN m",
                    planes("bending_moment_pitch_n_m_at_", "bending_moment_yaw_n_m_at_", 1e-6),
                ),
            ),
        ]);
    }
    out
}

/// A campaign's envelopes, one figure per quantity (none without a campaign).
fn envelopes(data: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let campaign = &data["campaign"];
    let envelopes = &campaign["envelopes"];
    let t = numbers(&envelopes["time_s"]);
    let limit = |quantity: &str| {
        campaign["percentiles"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|p| p["metric"] == format!("max_{quantity}").as_str())
            .and_then(|p| p["limit"].as_f64())
    };
    envelopes["bands"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|band| {
            let quantity = band["quantity"].as_str().unwrap_or("quantity");
            let scale = if quantity.starts_with("bending_moment") { 1e-6 } else { 1.0 };
            let level = |field: &str, label: &str, color: usize, dashed: bool| Curve {
                label: Some(label.into()),
                points: t.iter().copied().zip(numbers(&band[field]).into_iter().map(|v| v * scale)).collect(),
                dashed,
                color,
            };
            let unit = match quantity {
                q if q.starts_with("bending_moment") => "MN m",
                q if q.ends_with("_pa_rad") => "Pa rad",
                q => q.rsplit('_').next().unwrap_or(""),
            };
            let curves = vec![
                level("p50", "median", 0, false),
                level("p95", "95 %", 2, false),
                level("p99_73", "99.73 %", 1, false),
                level("max", "largest", 3, true),
            ];
            let caption = format!("{vehicle}: {} over {} runs", quantity.replace('_', " "), campaign["runs"]);
            let figure = Figure {
                targets: limit(quantity).map(|l| l * scale).into_iter().collect(),
                ..Figure::against_time(caption, unit, curves)
            };
            (format!("campaign_envelope_{}.svg", slug(quantity)), figure)
        })
        .collect()
}

/// The flight peaks each study plots besides its margins: (field, scale, caption, unit).
fn trade_flight(study: &str) -> &'static [(&'static str, f64, &'static str, &'static str)] {
    match study {
        "actuator" => &[
            ("max_gimbal_rate_deg_s", 1.0, "max gimbal rate", "deg/s"),
            ("max_gimbal_deg", 1.0, "max gimbal angle", "deg"),
        ],
        "program" => &[
            ("max_dynamic_pressure_pa", 1e-3, "max dynamic pressure", "kPa"),
            ("max_q_alpha_pa_rad", 1.0, "max q-alpha", "Pa rad"),
        ],
        _ => &[],
    }
}

/// A trade study's figures, as the page draws them: the margins against the first parameter
/// (one curve per value of the second; redesigned solid, the filed controller dashed), the
/// flight's peaks, and for the sensor study each mode's gain relative to the rigid body along the
/// body at every schedule time.
fn trade_figures(trade: &Value, vehicle: &str) -> Vec<(String, Figure)> {
    let study = trade["study"].as_str().unwrap_or("study");
    let parameters: Vec<String> =
        trade["parameters"].as_array().into_iter().flatten().map(|p| p.as_str().unwrap_or("").to_owned()).collect();
    let x_label = parameters.first().cloned().unwrap_or_default();
    let mut cases: Vec<&Value> = trade["cases"].as_array().into_iter().flatten().collect();
    if !cases.iter().any(|c| c["values"] == trade["baseline"]["values"]) {
        cases.push(&trade["baseline"]);
    }
    cases.sort_by(|a, b| number(&a["values"][0]).total_cmp(&number(&b["values"][0])));
    // The second parameter's values (NaN alone for a one-parameter study).
    let mut seconds: Vec<f64> = cases.iter().map(|c| number(&c["values"][1])).collect();
    seconds.sort_by(f64::total_cmp);
    seconds.dedup_by(|a, b| a == b || (a.is_nan() && b.is_nan()));
    let flex_target = |w: &Value| {
        let t = &trade["targets"];
        number(if w["stabilization"] == "gain" { &t["flex_attenuation_db"] } else { &t["flex_phase_margin_deg"] })
    };
    // One curve per value of the second parameter (or one), of `y` of each case's `evaluation`.
    let curves = |y: &dyn Fn(&Value) -> f64, evaluation: &str, dashed: bool, color: usize| -> Vec<Curve> {
        seconds
            .iter()
            .enumerate()
            .map(|(k, &second)| Curve {
                label: (!dashed && second.is_finite())
                    .then(|| format!("{} {second}", parameters.get(1).map_or("", String::as_str))),
                points: cases
                    .iter()
                    .filter(|c| {
                        let v = number(&c["values"][1]);
                        (v == second || (v.is_nan() && second.is_nan())) && c[evaluation].is_object()
                    })
                    .map(|c| (number(&c["values"][0]), y(&c[evaluation])))
                    .collect(),
                dashed,
                color: color + k,
            })
            .collect()
    };
    let figure = |caption: String, y: &str, curves: Vec<Curve>| Figure {
        caption,
        x_label: x_label.clone(),
        y_label: y.into(),
        curves,
        ..Figure::default()
    };
    let mut out = Vec::new();
    if study == "sensor" {
        let modes: Vec<&str> = trade["baseline"]["redesigned"]["margins"]["modes"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|m| m["mode"].as_str())
            .collect();
        let mut all = Vec::new();
        for (k, mode) in modes.iter().enumerate() {
            let slack = |e: &Value| {
                e["margins"]["modes"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .find(|w| w["mode"] == *mode)
                    .map_or(f64::NAN, |w| number(&w["slack"]) / flex_target(w))
            };
            let mut solid = curves(&slack, "redesigned", false, k);
            solid[0].label = Some((*mode).into());
            all.extend(solid);
            all.extend(curves(&slack, "as_designed", true, k));
        }
        let caption =
            format!("{vehicle}: each mode's worst slack against the sensor station (filed controller dashed)");
        out.push((
            "trade_sensor_modes.svg".to_string(),
            Figure { targets: vec![0.0], ..figure(caption, "slack / target", all) },
        ));
        let slopes = &trade["slopes"];
        let stations = numbers(&slopes["stations_m"]);
        for (i, t) in numbers(&slopes["times_s"]).into_iter().enumerate() {
            let curves = slopes["modes"]
                .as_array()
                .into_iter()
                .flatten()
                .enumerate()
                .map(|(k, m)| Curve {
                    label: Some(format!("bending {} ({:.2} Hz)", m["index"], number(&m["freq_hz"][i]))),
                    points: stations.iter().copied().zip(numbers(&m["relative_gain"][i])).collect(),
                    dashed: false,
                    color: k,
                })
                .collect();
            let caption = format!("{vehicle}: each mode's gain relative to the rigid body at a gyro, t = {t:.2} s");
            out.push((
                format!("trade_sensor_gain_{}s.svg", slug(&format!("{t:.2}"))),
                Figure {
                    targets: vec![0.0],
                    x_label: "station from the nose [m]".into(),
                    ..figure(caption, "g_k (above 0: in phase)", curves)
                },
            ));
        }
    } else {
        let slack = |e: &Value| number(&e["margins"]["worst_slack"]);
        let all = [curves(&slack, "redesigned", false, 0), curves(&slack, "as_designed", true, 0)].concat();
        let caption = format!("{vehicle}: worst slack over every target (filed controller dashed)");
        out.push((
            format!("trade_{study}_slack.svg"),
            Figure { targets: vec![0.0], ..figure(caption, "slack / target", all) },
        ));
        for &(field, scale, caption, unit) in trade_flight(study) {
            let y = |e: &Value| number(&e["flight"][field]) * scale;
            let all = [curves(&y, "redesigned", false, 0), curves(&y, "as_designed", true, 0)].concat();
            out.push((format!("trade_{study}_{field}.svg"), figure(format!("{vehicle}: {caption}"), unit, all)));
        }
    }
    out
}
