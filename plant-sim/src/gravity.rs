//! Gravity: inverse-square central field of the WGS-84 Earth.
//!
//! `g(r) = mu / r^2`, mu = 3.986004418e14 m^3/s^2; the J2 term and the rotating Earth belong
//! to the 6-DOF flight dynamics, where the position vector is known.

/// Earth's gravitational parameter (WGS-84).
pub const MU_EARTH_M3_S2: f64 = 3.986_004_418e14;
/// Equatorial radius (WGS-84).
pub const R_EARTH_M: f64 = 6_378_137.0;

/// Gravitational acceleration at altitude `h_m` above the equatorial radius.
pub fn acceleration_m_s2(h_m: f64) -> f64 {
    let r = R_EARTH_M + h_m;
    MU_EARTH_M3_S2 / (r * r)
}

#[cfg(test)]
mod tests {
    #[test]
    fn surface_and_orbit_values() {
        assert!((super::acceleration_m_s2(0.0) - 9.798).abs() < 1e-3);
        // Inverse square: 400 km up, (6378.137 / 6778.137)^2 of the surface value.
        assert!((super::acceleration_m_s2(400e3) - 8.676).abs() < 1e-3);
    }
}
