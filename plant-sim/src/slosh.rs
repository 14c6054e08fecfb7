//! Propellant slosh: the pendulum analog of a settled liquid in a cylindrical tank.
//!
//! For a flat-bottom circular cylinder of radius R holding liquid of depth h under axial
//! acceleration g*, the n-th lateral slosh mode (Abramson, NASA SP-106, 1966, ch. 6; seed paper
//! section 3) has, with xi_n the n-th root of J1' and `t_n = tanh(xi_n h / R)`:
//! - frequency `omega_n^2 = (g* xi_n / R) t_n`,
//! - sloshing mass `m_n = m_liquid * 2 t_n / (xi_n (xi_n^2 - 1) h / R)`,
//! - pendulum length `L_n = R / (xi_n t_n)`,
//! - hinge height above the liquid centre `h/2 - (R/xi_n) [tanh(xi_n h/(2R)) - csch(xi_n h/R)]`,
//!   bob height `hinge - L_n`;
//! - the fixed (non-sloshing) mass `m_0 = m_liquid - sum m_n` sits where it keeps the liquid's
//!   centre of mass: `m_0 h_0 + sum m_n h_bob,n = 0` (heights above the liquid centre).
//!
//! Damping defaults to the Mikishev-Dorozhkin correlation for a smooth-wall cylinder
//! `zeta = 0.79 sqrt(nu / sqrt(g* R^3)) [1 + 0.318/sinh(1.84 h/R) (1 + (1 - h/R)/cosh(1.84 h/R))]`
//! (SP-106, eq. 4.11), which is stated for the first mode and applied to every harmonic here.
//! Without settling acceleration (g* <= 0, coast) the frequencies are zero and the damping is
//! whatever the vehicle file gives (zero otherwise).
//!
//! A tank with domes gets its modes from the numerical solution in its real meridian
//! (`slosh_fem`, tabulated over fill by its `FillTable`); `slosh_model = "equivalent_column"` in
//! the vehicle file keeps the flat-bottom column of the same volume instead (see `tank`). The
//! damping correlation takes the wall radius and the column's depth in both cases.

use serde::Serialize;

/// Roots of J1'(x) = 0 (Abramowitz & Stegun, table 9.5); the seed paper's 8.564 is a misprint.
pub const J1_PRIME_ROOTS: [f64; 4] = [1.841_183_8, 5.331_442_8, 8.536_316_4, 11.706_004_9];

/// One pendulum of a tank.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pendulum {
    pub harmonic: usize,
    pub freq_hz: f64,
    pub omega_rad_s: f64,
    pub mass_kg: f64,
    pub length_m: f64,
    pub hinge_station_m: f64,
    /// Station of the bob at rest.
    pub bob_station_m: f64,
    pub damping: f64,
}

/// The analog of one tank: pendulums plus the fixed mass.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TankSlosh {
    pub tank: String,
    pub liquid_mass_kg: f64,
    pub liquid_cg_station_m: f64,
    /// Station of the settled liquid's free surface.
    pub surface_station_m: f64,
    /// Depth of the flat-bottom column of the same volume.
    pub depth_m: f64,
    pub pendulums: Vec<Pendulum>,
    pub fixed_mass_kg: f64,
    pub fixed_mass_station_m: f64,
}

/// One lateral mode of a tank's liquid, per unit density and axial acceleration: what the
/// tank's shape and fill alone fix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SloshMode {
    /// `omega^2 / g*`, 1/m; the pendulum length is its inverse.
    pub lambda_per_m: f64,
    /// Sloshing mass over density.
    pub moving_volume_m3: f64,
    /// Height of the bob above the free surface (negative: below it).
    pub bob_above_surface_m: f64,
}

/// The first `count` modes of a flat-bottom cylinder of radius `radius_m` holding liquid
/// `depth_m` deep, in closed form (module doc).
pub fn flat_bottom_modes(radius_m: f64, depth_m: f64, count: usize) -> Vec<SloshMode> {
    let (r, h) = (radius_m, depth_m);
    if h <= 0.0 {
        return Vec::new();
    }
    J1_PRIME_ROOTS
        .iter()
        .take(count)
        .map(|&xi| {
            let t = (xi * h / r).tanh();
            // Bob above the liquid centre: h/2 - (2R/xi) tanh(xi h / 2R), the hinge L_n higher.
            SloshMode {
                lambda_per_m: xi / r * t,
                moving_volume_m3: std::f64::consts::PI * r.powi(3) * 2.0 * t / (xi * (xi * xi - 1.0)),
                bob_above_surface_m: -2.0 * r / xi * (xi * h / (2.0 * r)).tanh(),
            }
        })
        .collect()
}

/// Inputs of the analogy for one tank at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SloshInput<'a> {
    pub modes: &'a [SloshMode],
    pub density_kg_m3: f64,
    pub surface_station_m: f64,
    /// Wall radius and flat-bottom equivalent depth, for the damping correlation.
    pub radius_m: f64,
    pub depth_m: f64,
    pub liquid_mass_kg: f64,
    pub liquid_cg_station_m: f64,
    pub axial_accel_m_s2: f64,
    pub kinematic_viscosity_m2_s: f64,
    /// Damping from data; `None` for the correlation.
    pub damping: Option<f64>,
}

/// Mikishev-Dorozhkin damping ratio.
#[allow(clippy::approx_constant, reason = "0.318 is the correlation's empirical coefficient, not 1/pi")]
pub fn mikishev_damping(nu_m2_s: f64, g_m_s2: f64, radius_m: f64, depth_m: f64) -> f64 {
    let hr = depth_m / radius_m;
    let bracket = 1.0 + 0.318 / (1.84 * hr).sinh() * (1.0 + (1.0 - hr) / (1.84 * hr).cosh());
    0.79 * (nu_m2_s / (g_m_s2 * radius_m.powi(3)).sqrt()).sqrt() * bracket
}

/// The pendulum analog of one tank (`tank` names it in the output).
pub fn analog(tank: &str, s: &SloshInput) -> TankSlosh {
    let m = s.liquid_mass_kg;
    let mut pendulums = Vec::new();
    if s.depth_m > 0.0 && m > 0.0 {
        for (n, mode) in s.modes.iter().enumerate() {
            let omega2 = s.axial_accel_m_s2.max(0.0) * mode.lambda_per_m;
            let length = 1.0 / mode.lambda_per_m;
            let damping = match s.damping {
                Some(z) => z,
                None if s.axial_accel_m_s2 > 0.0 => {
                    mikishev_damping(s.kinematic_viscosity_m2_s, s.axial_accel_m_s2, s.radius_m, s.depth_m)
                }
                None => 0.0,
            };
            // Heights are positive up, that is towards the nose: station = surface - height.
            let bob_station_m = s.surface_station_m - mode.bob_above_surface_m;
            pendulums.push(Pendulum {
                harmonic: n + 1,
                freq_hz: omega2.sqrt() / std::f64::consts::TAU,
                omega_rad_s: omega2.sqrt(),
                mass_kg: s.density_kg_m3 * mode.moving_volume_m3,
                length_m: length,
                hinge_station_m: bob_station_m - length,
                bob_station_m,
                damping,
            });
        }
    }
    let moving: f64 = pendulums.iter().map(|p| p.mass_kg).sum();
    let fixed_mass_kg = m - moving;
    let moment: f64 = pendulums.iter().map(|p| p.mass_kg * p.bob_station_m).sum();
    let fixed_mass_station_m =
        if fixed_mass_kg > 0.0 { (m * s.liquid_cg_station_m - moment) / fixed_mass_kg } else { s.liquid_cg_station_m };
    TankSlosh {
        tank: tank.to_owned(),
        liquid_mass_kg: m,
        liquid_cg_station_m: s.liquid_cg_station_m,
        surface_station_m: s.surface_station_m,
        depth_m: s.depth_m,
        pendulums,
        fixed_mass_kg,
        fixed_mass_station_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference cylinders (water, R = 1 m, g = 9.80665), derived from the closed-form formulas
    /// of NASA SP-106 ch. 6 and given to 4 digits in the project's reference set.
    struct Case {
        h: f64,
        omega_1: f64,
        f_1_hz: f64,
        m1_over_m: f64,
        l_1: f64,
        hinge_above_cg: f64,
        bob_above_cg: f64,
        zeta_1: f64,
        m2_over_m: f64,
    }

    const CASES: [Case; 2] = [
        Case {
            h: 1.0,
            omega_1: 4.1436,
            f_1_hz: 0.6595,
            m1_over_m: 0.4322,
            l_1: 0.5712,
            hinge_above_cg: 0.2824,
            bob_above_cg: -0.2888,
            zeta_1: 0.000_493,
            m2_over_m: 0.0137,
        },
        Case {
            h: 2.0,
            omega_1: 4.2465,
            f_1_hz: 0.6759,
            m1_over_m: 0.227,
            l_1: 0.5438,
            hinge_above_cg: 0.5109,
            bob_above_cg: -0.0329,
            zeta_1: 0.000_453,
            m2_over_m: 0.0068,
        },
    ];

    /// Water `depth_m` deep in a cylinder of radius 1 m, its centre at station 10 m, at 1 g.
    fn water_column(depth_m: f64, mass_kg: f64, modes: &[SloshMode]) -> SloshInput<'_> {
        SloshInput {
            modes,
            density_kg_m3: 1000.0,
            surface_station_m: 10.0 - depth_m / 2.0,
            radius_m: 1.0,
            depth_m,
            liquid_mass_kg: mass_kg,
            liquid_cg_station_m: 10.0,
            axial_accel_m_s2: 9.80665,
            kinematic_viscosity_m2_s: 1e-6,
            damping: None,
        }
    }

    /// Agreement to the decimals the reference states (4, damping ratios 6): half a unit in
    /// the last.
    fn close(got: f64, want: f64, decimals: i32, what: &str) {
        let tol = 0.5 * 10f64.powi(-decimals);
        assert!((got - want).abs() <= tol * (1.0 + 1e-9), "{what}: {got} vs {want} (tolerance {tol:e})");
    }

    #[test]
    fn reference_cylinders_to_four_digits() {
        for c in CASES {
            let m = 1000.0 * std::f64::consts::PI * c.h;
            let a = analog("t", &water_column(c.h, m, &flat_bottom_modes(1.0, c.h, 2)));
            let p = &a.pendulums[0];
            close(p.omega_rad_s, c.omega_1, 4, "omega_1");
            close(p.freq_hz, c.f_1_hz, 4, "f_1");
            close(p.mass_kg / m, c.m1_over_m, 4, "m1/m");
            close(p.length_m, c.l_1, 4, "L_1");
            close(10.0 - p.hinge_station_m, c.hinge_above_cg, 4, "hinge");
            close(10.0 - p.bob_station_m, c.bob_above_cg, 4, "bob");
            close(p.damping, c.zeta_1, 6, "zeta_1");
            close(a.pendulums[1].mass_kg / m, c.m2_over_m, 4, "m2/m");
            // The analog keeps the liquid's mass and centre.
            let total = a.fixed_mass_kg + a.pendulums.iter().map(|p| p.mass_kg).sum::<f64>();
            let moment = a.fixed_mass_kg * a.fixed_mass_station_m
                + a.pendulums.iter().map(|p| p.mass_kg * p.bob_station_m).sum::<f64>();
            assert!((total - m).abs() < 1e-9 * m);
            assert!((moment / total - 10.0).abs() < 1e-12);
        }
    }

    #[test]
    fn mikishev_bracket_check_value() {
        // Published check value of the bracket at h/R = 0.5: 1.405.
        let bracket = mikishev_damping(1.0, 1.0, 1.0, 0.5) / 0.79;
        assert!((bracket - 1.405).abs() < 5e-4, "{bracket}");
    }

    #[test]
    fn second_harmonic_frequency() {
        // omega_2 for h = R = 1 m: 7.2306 rad/s.
        let modes = flat_bottom_modes(1.0, 1.0, 2);
        close(
            analog("t", &water_column(1.0, 1000.0 * std::f64::consts::PI, &modes)).pendulums[1].omega_rad_s,
            7.2306,
            4,
            "omega_2",
        );
    }
}
