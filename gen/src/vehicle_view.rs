//! The vehicle as the report draws it (`vehicle.json` of `gen design`): its outline, tanks,
//! engines and sensors from the vehicle file, and over the first-stage burn, every
//! `VIEW_STEP_S`, its mass properties, its bending modes (frequency, damping, tracking MAC and
//! shape at the beam nodes) and each tank's liquid and slosh pendulums.
//!
//! The numbers are the model's own (`Model::mass`, `Model::modes` tracked from lift-off and read
//! by `inspect::shapes`, `Model::slosh`), as `gen model`, `gen modes` and `gen slosh` print them
//! at one time; this file gathers them over the ascent so the page can plot their histories and
//! animate the mode shapes and pendulums at any time.

use plant_sim::vehicle::spec::SensorKind;
use plant_sim::{Model, ModelError};
use serde::Serialize;

/// The time step of the histories, s.
pub const VIEW_STEP_S: f64 = 1.0;

/// Points along a tank's wall on each side (the domes' curvature drawn smooth).
const TANK_WALL_POINTS: usize = 41;

/// One body segment of the outer mould line.
#[derive(Debug, Clone, Serialize)]
pub struct Segment {
    pub x_fore_m: f64,
    pub x_aft_m: f64,
    pub r_fore_m: f64,
    pub r_aft_m: f64,
}

/// A tank's wall as (station, radius) from its aft apex forward.
#[derive(Debug, Clone, Serialize)]
pub struct TankOutline {
    pub name: String,
    pub bottom_station_m: f64,
    pub wall_station_m: Vec<f64>,
    pub wall_radius_m: Vec<f64>,
}

/// A marked station: an engine's gimbal, a sensor, a bending-moment cut.
#[derive(Debug, Clone, Serialize)]
pub struct Mark {
    pub name: String,
    pub kind: String,
    pub station_m: f64,
}

/// One bending mode at one time.
#[derive(Debug, Clone, Serialize)]
pub struct ModeAt {
    pub freq_hz: f64,
    pub damping: f64,
    /// Smallest MAC with itself along the tracking walk since the previous time.
    pub tracking_mac: f64,
    /// Lateral displacement at each of the time's `node_station_m`.
    pub shape: Vec<f64>,
}

/// One slosh pendulum at one time.
#[derive(Debug, Clone, Serialize)]
pub struct PendulumAt {
    pub tank: String,
    pub harmonic: usize,
    pub freq_hz: f64,
    pub mass_kg: f64,
    pub length_m: f64,
    pub hinge_station_m: f64,
}

/// One tank's liquid at one time.
#[derive(Debug, Clone, Serialize)]
pub struct LiquidAt {
    pub tank: String,
    pub mass_kg: f64,
    pub surface_station_m: f64,
}

/// The model at one flight time.
#[derive(Debug, Clone, Serialize)]
pub struct ModelAt {
    pub time_s: f64,
    pub mass_kg: f64,
    pub cg_station_m: f64,
    pub pitch_inertia_kg_m2: f64,
    pub propellant_kg: f64,
    pub node_station_m: Vec<f64>,
    pub modes: Vec<ModeAt>,
    pub liquids: Vec<LiquidAt>,
    pub pendulums: Vec<PendulumAt>,
}

/// `vehicle.json`.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleView {
    pub vehicle: String,
    pub length_m: f64,
    pub outline: Vec<Segment>,
    pub tanks: Vec<TankOutline>,
    pub marks: Vec<Mark>,
    pub history: Vec<ModelAt>,
}

/// The flight times of the histories: every `VIEW_STEP_S` from lift-off to just before the end
/// of the first-stage burn (at the separation itself the second stage flies alone).
fn times_s(model: &Model) -> Vec<f64> {
    let end_s = model.vehicle.first_stage_end_s();
    (0..).map(|k| k as f64 * VIEW_STEP_S).take_while(|&t| t < end_s).collect()
}

/// The view of the vehicle with its first `modes` bending modes.
pub fn view(model: &Model, modes: usize) -> Result<VehicleView, ModelError> {
    let v = model.vehicle;
    let outline = v.body.iter().flat_map(|b| &b.segments).map(|s| Segment {
        x_fore_m: s.x_fore_m,
        x_aft_m: s.x_aft_m,
        r_fore_m: s.r_fore_m,
        r_aft_m: s.r_aft_m,
    });
    let tanks = v.spec.tanks.iter().map(|t| {
        let heights: Vec<f64> = (0..TANK_WALL_POINTS)
            .map(|i| plant_sim::tank::length_m(t) * i as f64 / (TANK_WALL_POINTS - 1) as f64)
            .collect();
        TankOutline {
            name: t.name.clone(),
            bottom_station_m: t.bottom_station_m,
            wall_station_m: heights.iter().map(|y| t.bottom_station_m - y).collect(),
            wall_radius_m: heights.iter().map(|&y| plant_sim::tank::wall_radius_m(t, y)).collect(),
        }
    });
    let sensor_kind = |k: SensorKind| match k {
        SensorKind::Ins => "ins",
        SensorKind::RateGyro => "rate_gyro",
        SensorKind::Accelerometer => "accelerometer",
    };
    let marks = v
        .spec
        .engines
        .iter()
        .map(|e| Mark { name: e.name.clone(), kind: "engine".into(), station_m: e.gimbal_station_m })
        .chain(v.spec.sensors.iter().map(|s| Mark {
            name: s.name.clone(),
            kind: sensor_kind(s.kind).into(),
            station_m: s.station_m,
        }))
        .chain(v.spec.limits.bending_moment.iter().map(|b| Mark {
            name: format!("cut {} m", b.station_m),
            kind: "bending_moment".into(),
            station_m: b.station_m,
        }));
    let times = times_s(model);
    let modes_history = model.modes(&times, modes)?;
    let history = times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let mass = model.mass(t);
            let shapes = crate::inspect::shapes(&modes_history, i);
            let slosh = model.slosh(t);
            ModelAt {
                time_s: t,
                mass_kg: mass.mass_kg,
                cg_station_m: mass.cg_station_m,
                pitch_inertia_kg_m2: mass.pitch_inertia_kg_m2,
                propellant_kg: mass.propellant_kg,
                node_station_m: modes_history.sets[i].beam.nodes_m.clone(),
                modes: shapes
                    .into_iter()
                    .map(|m| ModeAt {
                        freq_hz: m.freq_hz,
                        damping: m.damping,
                        tracking_mac: m.tracking_mac,
                        shape: m.shape.into_iter().map(crate::report::six_digits).collect(),
                    })
                    .collect(),
                liquids: slosh
                    .iter()
                    .map(|s| LiquidAt {
                        tank: s.tank.clone(),
                        mass_kg: s.liquid_mass_kg,
                        surface_station_m: s.surface_station_m,
                    })
                    .collect(),
                pendulums: slosh
                    .iter()
                    .flat_map(|s| {
                        s.pendulums.iter().map(|p| PendulumAt {
                            tank: s.tank.clone(),
                            harmonic: p.harmonic,
                            freq_hz: p.freq_hz,
                            mass_kg: p.mass_kg,
                            length_m: p.length_m,
                            hinge_station_m: p.hinge_station_m,
                        })
                    })
                    .collect(),
            }
        })
        .collect();
    Ok(VehicleView {
        vehicle: v.spec.vehicle.name.clone(),
        length_m: v.body.as_ref().map_or(0.0, |b| b.length_m()),
        outline: outline.collect(),
        tanks: tanks.collect(),
        marks: marks.collect(),
        history,
    })
}
