//! The changed vehicles of each study, from the command line's grids: every value checked as
//! `Vehicle::load` would check the field it replaces, the error naming the option and the value.

use super::Variant;
use crate::synth::plane::controller_sensors;
use plant_sim::Vehicle;
use plant_sim::vehicle::spec::FlightProgram;

/// A study's grid: the parameters' names with units, the filed vehicle's values, the variants.
pub struct Grid {
    pub parameters: Vec<String>,
    pub baseline: Vec<f64>,
    pub variants: Vec<Variant>,
}

/// A grid, or the filed value alone when the grid is left out.
fn or_filed(grid: &[f64], filed: f64) -> Vec<f64> {
    if grid.is_empty() { vec![filed] } else { grid.to_vec() }
}

/// Every value finite and positive (or at least zero), else the option's error.
fn check(option: &str, values: &[f64], zero_ok: bool) -> Result<(), String> {
    match values.iter().find(|v| !v.is_finite() || **v < 0.0 || (**v == 0.0 && !zero_ok)) {
        Some(v) => Err(format!("{option}: {v} must be {}", if zero_ok { "zero or more" } else { "positive" })),
        None => Ok(()),
    }
}

/// The named sensors (default: the INS and the rate gyro the controller measures with) moved
/// together to each station.
pub fn sensor(filed: &Vehicle, names: &[String], stations_m: &[f64]) -> Result<Grid, String> {
    if stations_m.is_empty() {
        return Err("--stations: give at least one station (m)".into());
    }
    let used: Vec<String> = controller_sensors(filed)?.iter().map(|s| s.name.clone()).collect();
    let names = if names.is_empty() { used.clone() } else { names.to_vec() };
    let mut indices = Vec::new();
    for name in &names {
        let i = filed.spec.sensors.iter().position(|s| &s.name == name).ok_or_else(|| {
            let all: Vec<&str> = filed.spec.sensors.iter().map(|s| s.name.as_str()).collect();
            format!("--sensor: {}: no sensor `{name}` (it has {})", filed.file, all.join(", "))
        })?;
        if !used.contains(name) {
            return Err(format!(
                "--sensor: `{name}` is not one the controller measures with ({}): moving it changes nothing the design sees",
                used.join(", ")
            ));
        }
        indices.push(i);
    }
    let (fore, aft) = (filed.fore_station_m(), filed.aft_station_m());
    if let Some(x) = stations_m.iter().find(|x| !x.is_finite() || **x < fore || **x > aft) {
        return Err(format!("--stations: {x} m is outside the body ({fore} to {aft} m)"));
    }
    let variants = stations_m
        .iter()
        .map(|&x| {
            let mut vehicle = filed.clone();
            for &i in &indices {
                vehicle.spec.sensors[i].station_m = x;
            }
            Variant { label: format!("station {x} m"), values: vec![x], vehicle }
        })
        .collect();
    Ok(Grid {
        parameters: vec![format!("{} station (m)", names.join(" + "))],
        baseline: vec![filed.spec.sensors[indices[0]].station_m],
        variants,
    })
}

/// The named engines' actuators (default: every engine burning at the first schedule time) at
/// each bandwidth and rate limit (an empty grid keeps the filed value).
pub fn actuator(filed: &Vehicle, names: &[String], bandwidth_hz: &[f64], rate_deg_s: &[f64]) -> Result<Grid, String> {
    check("--bandwidth-hz", bandwidth_hz, false)?;
    check("--rate-limit-deg-s", rate_deg_s, false)?;
    if bandwidth_hz.is_empty() && rate_deg_s.is_empty() {
        return Err("give --bandwidth-hz or --rate-limit-deg-s (or both)".into());
    }
    let engines: Vec<usize> = if names.is_empty() {
        let first = filed.schedule_times_s()[0];
        let burn = plant_sim::burn::Burn::new(filed);
        (0..filed.spec.engines.len()).filter(|&e| burn.burning(e, first)).collect()
    } else {
        names
            .iter()
            .map(|n| {
                filed.spec.engines.iter().position(|e| &e.name == n).ok_or_else(|| {
                    let all: Vec<&str> = filed.spec.engines.iter().map(|e| e.name.as_str()).collect();
                    format!("--engine: {}: no engine `{n}` (it has {})", filed.file, all.join(", "))
                })
            })
            .collect::<Result<_, _>>()?
    };
    let first = &filed.spec.engines[*engines.first().ok_or("--engine: no engine burns at the first schedule time")?];
    let variants = grid(
        filed,
        ["Hz", "deg/s"],
        &or_filed(bandwidth_hz, first.actuator_bandwidth_hz),
        &or_filed(rate_deg_s, first.gimbal_rate_limit_deg_s),
        |v, hz, rate| {
            for &e in &engines {
                v.spec.engines[e].actuator_bandwidth_hz = hz;
                v.spec.engines[e].gimbal_rate_limit_deg_s = rate;
            }
        },
    );
    Ok(Grid {
        parameters: vec!["actuator bandwidth (Hz)".into(), "gimbal rate limit (deg/s)".into()],
        baseline: vec![first.actuator_bandwidth_hz, first.gimbal_rate_limit_deg_s],
        variants,
    })
}

/// The flight program's vertical rise and pitch kick at each value (an empty grid keeps the
/// filed value). The vehicle must fly the kick program, not a pitch table.
pub fn program(filed: &Vehicle, rise_s: &[f64], kick_deg: &[f64]) -> Result<Grid, String> {
    check("--vertical-rise-s", rise_s, true)?;
    check("--pitch-kick-deg", kick_deg, false)?;
    if rise_s.is_empty() && kick_deg.is_empty() {
        return Err("give --vertical-rise-s or --pitch-kick-deg (or both)".into());
    }
    let kick = |p: &FlightProgram| Some((p.vertical_rise_s?, p.pitch_kick_deg?)).filter(|_| p.pitch_table.is_none());
    let (rise, angle) = filed.spec.flight_program.as_ref().and_then(kick).ok_or_else(|| {
        format!(
            "{}: flight_program: the program trade varies vertical_rise_s and pitch_kick_deg; this vehicle has none (or a pitch_table)",
            filed.file
        )
    })?;
    if let Some(k) = kick_deg.iter().find(|k| **k >= 90.0) {
        return Err(format!("--pitch-kick-deg: {k} must be below 90"));
    }
    let variants =
        grid(filed, ["s rise", "deg kick"], &or_filed(rise_s, rise), &or_filed(kick_deg, angle), |v, rise, kick| {
            if let Some(p) = v.spec.flight_program.as_mut() {
                p.vertical_rise_s = Some(rise);
                p.pitch_kick_deg = Some(kick);
            }
        });
    Ok(Grid {
        parameters: vec!["vertical rise (s)".into(), "pitch kick (deg)".into()],
        baseline: vec![rise, angle],
        variants,
    })
}

/// The cartesian product of two grids, as variants of `filed` made by `apply`, labelled
/// `x units[0], y units[1]`.
fn grid(
    filed: &Vehicle,
    units: [&str; 2],
    a: &[f64],
    b: &[f64],
    apply: impl Fn(&mut Vehicle, f64, f64),
) -> Vec<Variant> {
    a.iter()
        .flat_map(|&x| b.iter().map(move |&y| (x, y)))
        .map(|(x, y)| {
            let mut vehicle = filed.clone();
            apply(&mut vehicle, x, y);
            Variant { label: format!("{x} {}, {y} {}", units[0], units[1]), values: vec![x, y], vehicle }
        })
        .collect()
}
