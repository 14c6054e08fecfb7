//! Mass properties at a flight time: mass, centre-of-mass station and pitch/yaw inertia.
//!
//! The vehicle is the sum of what is still attached (staging drops everything aft of the
//! separation station): the structure's line mass m'(x) integrated exactly over the piecewise-
//! linear table, point masses, engines (mass at `gimbal + cg offset`, inertia about their own
//! centre from the inertia about the gimbal by the parallel-axis rule) and the liquid in every tank
//! frozen as a solid. Pitch and yaw inertia are equal (axisymmetric vehicle) and taken about the
//! vehicle's centre of mass: `I = sum(I_own + m (x - x_cg)^2)`.

use crate::burn::Burn;
use crate::interp;
use crate::tank;
use crate::vehicle::{Vehicle, density_kg_m3};
use serde::Serialize;

/// What a mass item is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MassKind {
    Structure,
    PointMass,
    Engine,
    Propellant,
}

/// One contribution to the mass properties.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MassItem {
    pub name: String,
    pub kind: MassKind,
    pub mass_kg: f64,
    pub cg_station_m: f64,
    /// About the item's own centre.
    pub inertia_kg_m2: f64,
}

/// Mass properties of the whole vehicle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub cg_station_m: f64,
    /// Pitch (= yaw) moment of inertia about the centre of mass.
    pub pitch_inertia_kg_m2: f64,
    pub dry_mass_kg: f64,
    pub propellant_kg: f64,
    pub items: Vec<MassItem>,
}

/// Every attached mass at time t: structure, point masses, engines, then each tank's liquid.
pub fn items(v: &Vehicle, burn: &Burn, t_s: f64) -> Vec<MassItem> {
    let mut out = Vec::new();
    let x_aft = v.aft_station_at_m(t_s);
    let xs = v.structure.column("x_m");
    let mp = v.structure.column("mass_per_length_kg_m");
    let x0 = xs[0];
    let m = interp::integral(xs, mp, x0, x_aft);
    let s1 = interp::moment_integral(xs, mp, x0, x_aft, 1);
    let s2 = interp::moment_integral(xs, mp, x0, x_aft, 2);
    let cg = s1 / m;
    out.push(MassItem {
        name: "structure".into(),
        kind: MassKind::Structure,
        mass_kg: m,
        cg_station_m: cg,
        inertia_kg_m2: s2 - m * cg * cg,
    });
    for p in v.spec.point_masses.iter().filter(|p| v.attached(p.station_m, t_s)) {
        out.push(MassItem {
            name: p.name.clone(),
            kind: MassKind::PointMass,
            mass_kg: p.mass_kg,
            cg_station_m: p.station_m,
            inertia_kg_m2: p.inertia_kg_m2,
        });
    }
    for e in v.spec.engines.iter().filter(|e| v.attached(e.gimbal_station_m, t_s)) {
        out.push(MassItem {
            name: e.name.clone(),
            kind: MassKind::Engine,
            mass_kg: e.mass_kg,
            cg_station_m: e.gimbal_station_m + e.cg_aft_of_gimbal_m,
            inertia_kg_m2: (e.inertia_about_gimbal_kg_m2 - e.mass_kg * e.cg_aft_of_gimbal_m.powi(2)).max(0.0),
        });
    }
    for (k, t) in v.spec.tanks.iter().enumerate().filter(|(_, t)| v.attached(t.bottom_station_m, t_s)) {
        let liquid = tank::liquid(t, density_kg_m3(t), burn.remaining_kg(v, k, t_s));
        out.push(MassItem {
            name: t.name.clone(),
            kind: MassKind::Propellant,
            mass_kg: liquid.mass_kg,
            cg_station_m: liquid.cg_station_m,
            inertia_kg_m2: liquid.inertia_kg_m2,
        });
    }
    out
}

/// Sums items into mass, centre and inertia about the centre.
pub fn combine(items: &[MassItem]) -> (f64, f64, f64) {
    let mass: f64 = items.iter().map(|i| i.mass_kg).sum();
    let cg = items.iter().map(|i| i.mass_kg * i.cg_station_m).sum::<f64>() / mass;
    let inertia = items.iter().map(|i| i.inertia_kg_m2 + i.mass_kg * (i.cg_station_m - cg).powi(2)).sum();
    (mass, cg, inertia)
}

/// Mass properties of the vehicle at flight time t.
pub fn at(v: &Vehicle, burn: &Burn, t_s: f64) -> MassProperties {
    let items = items(v, burn, t_s);
    let (mass_kg, cg_station_m, pitch_inertia_kg_m2) = combine(&items);
    let propellant_kg = items.iter().filter(|i| i.kind == MassKind::Propellant).fold(0.0, |s, i| s + i.mass_kg);
    MassProperties {
        mass_kg,
        cg_station_m,
        pitch_inertia_kg_m2,
        dry_mass_kg: mass_kg - propellant_kg,
        propellant_kg,
        items,
    }
}

/// Total mass at t, without the per-item breakdown (cheap enough for trajectory integration).
pub fn total_kg(v: &Vehicle, burn: &Burn, t_s: f64) -> f64 {
    let x_aft = v.aft_station_at_m(t_s);
    let xs = v.structure.column("x_m");
    let structure = interp::integral(xs, v.structure.column("mass_per_length_kg_m"), xs[0], x_aft);
    let points: f64 = v.spec.point_masses.iter().filter(|p| v.attached(p.station_m, t_s)).map(|p| p.mass_kg).sum();
    let engines: f64 = v.spec.engines.iter().filter(|e| v.attached(e.gimbal_station_m, t_s)).map(|e| e.mass_kg).sum();
    let propellant: f64 = (0..v.spec.tanks.len())
        .filter(|&k| v.attached(v.spec.tanks[k].bottom_station_m, t_s))
        .map(|k| burn.remaining_kg(v, k, t_s))
        .sum();
    structure + points + engines + propellant
}
