//! Tank geometry: where the liquid sits for a given propellant mass.
//!
//! A tank is a circular cylinder of radius R with flat ends or ellipsoidal domes of height a at
//! both ends. Under axial acceleration the liquid settles aft (towards larger x): it fills from
//! the lowest point, the bottom station. For a liquid depth y measured up from that point the
//! wetted volume is, in the bottom dome (y <= a), the ellipsoidal cap
//! `V = pi R^2 (y^2/a - y^3/(3 a^2))`, then the barrel adds `pi R^2` per metre, then the top dome
//! adds `pi R^2 (z - z^3/(3 a^2))` at height z above its base. The liquid centre follows from the
//! same integrals. Depth from volume is found by Newton's method inside a bisection bracket
//! (volume is strictly increasing).
//!
//! The flat-bottom column of the same volume (the damping correlation's depth, and the slosh
//! analogy of a tank with `slosh_model = "equivalent_column"`),
//! `h_eq = V / (pi R^2)` (NASA SP-106, Abramson 1966, ch. 2: equivalent-depth approximation,
//! accurate once the liquid is well above the dome).

use crate::vehicle::spec::{Bottom, Tank};
use std::f64::consts::PI;

/// The settled liquid of one tank at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Liquid {
    pub mass_kg: f64,
    /// Station of the free surface (forward end of the liquid).
    pub surface_station_m: f64,
    /// Depth of the liquid above the tank's lowest point.
    pub depth_m: f64,
    /// Station of the liquid centre of mass.
    pub cg_station_m: f64,
    /// Depth of the flat-bottom column of the same volume (slosh analogy).
    pub equivalent_depth_m: f64,
    /// Pitch moment of inertia of the liquid frozen as a solid, about its own centre,
    /// taken as that of the equivalent cylinder: `m (3 R^2 + h_eq^2) / 12`.
    pub inertia_kg_m2: f64,
}

/// Dome height (0 for flat ends).
fn dome_m(tank: &Tank) -> f64 {
    if tank.bottom == Bottom::Dome { tank.dome_height_m } else { 0.0 }
}

/// Total internal volume.
pub fn capacity_m3(tank: &Tank) -> f64 {
    let area = PI * tank.radius_m * tank.radius_m;
    area * (tank.cylinder_length_m + 4.0 / 3.0 * dome_m(tank))
}

/// Full length from the bottom point to the top point.
pub fn length_m(tank: &Tank) -> f64 {
    tank.cylinder_length_m + 2.0 * dome_m(tank)
}

/// Radius of the tank's wall at height `y_m` above its lowest point (0 at a dome's apex).
pub fn wall_radius_m(tank: &Tank, y_m: f64) -> f64 {
    let a = dome_m(tank);
    let l = tank.cylinder_length_m;
    let r = tank.radius_m;
    // Distance into a dome from its base, as a fraction of the dome height.
    let into_dome = if y_m < a {
        (a - y_m) / a
    } else if y_m > a + l {
        (y_m - a - l) / a
    } else {
        0.0
    };
    r * (1.0 - into_dome.min(1.0).powi(2)).max(0.0).sqrt()
}

/// The heights above the lowest point where the wall's slope jumps (the domes' bases).
pub fn wall_breaks_m(tank: &Tank) -> Vec<f64> {
    let a = dome_m(tank);
    if a > 0.0 { vec![a, a + tank.cylinder_length_m] } else { Vec::new() }
}

/// Volume and first moment (about the bottom point, positive up) of liquid of depth y.
fn volume_and_moment(tank: &Tank, y_m: f64) -> (f64, f64) {
    let area = PI * tank.radius_m * tank.radius_m;
    let a = dome_m(tank);
    let l = tank.cylinder_length_m;
    let mut v = 0.0;
    let mut s = 0.0;
    // Bottom dome: cross-section area(y) = area * (2y/a - y^2/a^2).
    if a > 0.0 {
        let y = y_m.min(a);
        v += area * (y * y / a - y.powi(3) / (3.0 * a * a));
        s += area * (2.0 * y.powi(3) / (3.0 * a) - y.powi(4) / (4.0 * a * a));
    }
    // Barrel.
    let yb = (y_m - a).clamp(0.0, l);
    v += area * yb;
    s += area * (a * yb + 0.5 * yb * yb);
    // Top dome: area(z) = area * (1 - z^2/a^2), z above the barrel top.
    if a > 0.0 {
        let z = (y_m - a - l).clamp(0.0, a);
        let base = a + l;
        v += area * (z - z.powi(3) / (3.0 * a * a));
        s += area * (base * (z - z.powi(3) / (3.0 * a * a)) + z * z / 2.0 - z.powi(4) / (4.0 * a * a));
    }
    (v, s)
}

/// The liquid depth that holds `volume_m3`: Newton's method on V(y), whose slope is the wetted
/// cross-section pi R(y)^2, kept inside a bisection bracket (V is strictly increasing); a few
/// steps where bisection to the same precision takes fifty, and the model asks at every step of
/// its ascent.
fn depth_of(tank: &Tank, volume_m3: f64) -> f64 {
    let length = length_m(tank);
    let (mut lo, mut hi) = (0.0, length);
    let mut y = 0.5 * length;
    for _ in 0..100 {
        let v = volume_and_moment(tank, y).0 - volume_m3;
        if v < 0.0 {
            lo = y
        } else {
            hi = y
        }
        let area = PI * wall_radius_m(tank, y).powi(2);
        let newton = y - v / area;
        let next = if area > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - y).abs() <= 1e-14 * length || hi - lo <= 1e-14 * length {
            return next;
        }
        y = next;
    }
    y
}

/// Where `mass_kg` of propellant of `density_kg_m3` settles in the tank.
pub fn liquid(tank: &Tank, density_kg_m3: f64, mass_kg: f64) -> Liquid {
    let volume = (mass_kg / density_kg_m3).clamp(0.0, capacity_m3(tank));
    let depth = depth_of(tank, volume);
    let (v, s) = volume_and_moment(tank, depth);
    let cg_above_bottom = if v > 0.0 { s / v } else { 0.0 };
    let r = tank.radius_m;
    let h_eq = volume / (PI * r * r);
    Liquid {
        mass_kg,
        surface_station_m: tank.bottom_station_m - depth,
        depth_m: depth,
        cg_station_m: tank.bottom_station_m - cg_above_bottom,
        equivalent_depth_m: h_eq,
        inertia_kg_m2: mass_kg * (3.0 * r * r + h_eq * h_eq) / 12.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::spec::Propellant;

    fn tank(bottom: Bottom, dome: f64) -> Tank {
        Tank {
            name: "t".into(),
            propellant: Propellant::Water,
            density_kg_m3: None,
            kinematic_viscosity_m2_s: None,
            radius_m: 1.0,
            bottom_station_m: 20.0,
            cylinder_length_m: 4.0,
            bottom,
            dome_height_m: dome,
            initial_mass_kg: 0.0,
            engines: vec![],
            flow_fraction: 1.0,
            slosh_harmonics: None,
            slosh_damping: None,
            slosh_model: Default::default(),
        }
    }

    #[test]
    fn flat_cylinder_column() {
        let t = tank(Bottom::Flat, 0.0);
        let l = liquid(&t, 1000.0, 1000.0 * PI * 2.0);
        assert!((l.surface_station_m - 18.0).abs() < 1e-9);
        assert!((l.cg_station_m - 19.0).abs() < 1e-9);
        assert!((l.equivalent_depth_m - 2.0).abs() < 1e-12);
    }

    #[test]
    fn domed_tank_volume_and_centre() {
        // Hemispherical domes (a = R = 1): full bottom dome is a half sphere, 2/3 pi, with
        // its centre 3/8 R from the flat face, i.e. 5/8 above the apex.
        let t = tank(Bottom::Dome, 1.0);
        assert!((capacity_m3(&t) - PI * (4.0 + 4.0 / 3.0)).abs() < 1e-12);
        let l = liquid(&t, 1.0, 2.0 / 3.0 * PI);
        assert!((l.surface_station_m - 19.0).abs() < 1e-9);
        assert!((l.cg_station_m - (20.0 - 0.625)).abs() < 1e-9);
        // Full tank: centre in the middle by symmetry.
        let full = liquid(&t, 1.0, capacity_m3(&t));
        assert!((full.cg_station_m - (20.0 - 3.0)).abs() < 1e-9);
    }
}
