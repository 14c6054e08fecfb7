//! The engineer's report: one self-contained HTML file (`report.html`) from a design's output
//! directory, and from a campaign's when one is given.
//!
//! It holds the data as JSON in the page (the margins of every point and midpoint, the open loop
//! of every point and plane, the verification flights, a campaign's percentiles) and a small
//! canvas plotter in inline JavaScript: no network at view time, nothing to install. The plots:
//! the vehicle's side view with its mode shapes and slosh pendulums animated at any flight time;
//! its mass properties, bending and slosh frequencies over the ascent; margins over the ascent
//! with their targets, the open loop's Bode gain and phase and its Nichols chart at any schedule
//! time (a time selector, or every time overlaid) with the critical point and the exclusion zone
//! of the targets; the verification flights' time histories, any logged variable against any
//! other, and the flexible vehicle flying them (deformation magnified); the trade studies of
//! `gen trade` found beside the design, and a campaign's envelopes. Written by hand: the
//! charting crates draw static images, and the page must let the engineer pick the time.

use crate::trade::StudyKind;
use serde_json::{Value, json};
use std::path::Path;

/// The page with its data; the script reads the JSON in `#data`.
const TEMPLATE: &str = include_str!("report.html");

/// Reads a JSON file of an output directory; the error names it.
fn read_json(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The data of the report of the design in `design_dir` (its `margins.json`, `openloop.json`,
/// `loops.json`, `flights.json`, `histories.json` and `vehicle.json`, and the `trade-STUDY.json`
/// of `gen trade` found there), with the campaign in `campaign_dir` when given (its
/// `summary.json`): what the page plots, and `figures` too.
pub fn data(design_dir: &Path, campaign_dir: Option<&Path>) -> Result<Value, String> {
    let margins = read_json(&design_dir.join("margins.json"))?;
    let openloop = read_json(&design_dir.join("openloop.json"))?;
    let loops = read_json(&design_dir.join("loops.json"))?;
    let flights = read_json(&design_dir.join("flights.json"))?;
    let histories = read_json(&design_dir.join("histories.json"))?;
    let vehicle = read_json(&design_dir.join("vehicle.json"))?;
    let campaign = campaign_dir.map(|d| read_json(&d.join("summary.json"))).transpose()?;
    let trades = StudyKind::ALL
        .into_iter()
        .map(|k| design_dir.join(format!("trade-{}.json", k.name())))
        .filter(|p| p.exists())
        .map(|p| read_json(&p))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(json!({
        "vehicle": margins["vehicle"],
        "controller_rate_hz": margins["controller_rate_hz"],
        "targets": margins["targets"],
        "meets_targets": margins["meets_targets"],
        "violations": margins["violations"],
        "times": margins["times"],
        "openloop": openloop["points"],
        "loops": loops["points"],
        "sensitivity": margins["sensitivity"],
        "dispersed_drivers": margins["dispersed"]["drivers"],
        "flights": flights,
        "histories": histories,
        "model": vehicle,
        "campaign": campaign,
        "trades": trades,
    }))
}

/// The page of the report's `data`.
pub fn html(data: &Value) -> Result<String, String> {
    // Inside a script element only `</` can end it early.
    let embedded = serde_json::to_string(data).map_err(|e| e.to_string())?.replace("</", "<\\/");
    Ok(TEMPLATE.replace("/*DATA*/", &embedded))
}

/// `v` to six significant digits: a shorter JSON number for what the page draws (it computes
/// nothing from it).
pub fn six_digits(v: f64) -> f64 {
    if v.is_finite() { format!("{v:.5e}").parse().unwrap_or(v) } else { v }
}
