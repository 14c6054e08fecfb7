//! U.S. Standard Atmosphere 1976, 0 to 86 km geometric altitude.
//!
//! Seven layers of linear temperature in geopotential altitude H (NOAA/NASA/USAF, *U.S. Standard
//! Atmosphere, 1976*, tables 1 and 4): in a layer with lapse rate L from base (H_b, T_b, p_b),
//! `T = T_b + L (H - H_b)`, `p = p_b (T_b/T)^(g0 M0 / (R* L))`, or `p = p_b exp(-g0 M0 (H - H_b) /
//! (R* T_b))` when L = 0; density from the ideal gas law and speed of sound `sqrt(gamma R T)`.
//! Geopotential from geometric altitude z with `H = r0 z / (r0 + z)`, r0 = 6356.766 km. The small
//! molecular-weight change between 80 and 86 km is neglected (under 0.04 % in temperature).
//! Above 86 km the 86 km temperature is held and pressure decays isothermally: aerodynamic loads
//! there are negligible for attitude control.

/// State of the air at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Air {
    pub temperature_k: f64,
    pub pressure_pa: f64,
    pub density_kg_m3: f64,
    pub speed_of_sound_m_s: f64,
}

const G0: f64 = 9.80665;
const R_STAR: f64 = 8.31432;
const M0: f64 = 28.9644e-3;
const GAMMA: f64 = 1.4;
const R0_M: f64 = 6_356_766.0;
/// Layer bases: geopotential altitude (m) and lapse rate (K/m).
const LAYERS: [(f64, f64); 8] = [
    (0.0, -0.0065),
    (11_000.0, 0.0),
    (20_000.0, 0.001),
    (32_000.0, 0.0028),
    (47_000.0, 0.0),
    (51_000.0, -0.0028),
    (71_000.0, -0.002),
    (84_852.0, 0.0),
];

/// The atmosphere at geometric altitude `z_m` (clamped at 0 below sea level).
pub fn at_altitude(z_m: f64) -> Air {
    let z = z_m.max(0.0);
    let h = R0_M * z / (R0_M + z);
    let k = G0 * M0 / R_STAR;
    let mut t_b = 288.15;
    let mut p_b = 101_325.0;
    let mut layer = 0;
    while layer + 1 < LAYERS.len() && h >= LAYERS[layer + 1].0 {
        let (h0, lapse) = LAYERS[layer];
        let dh = LAYERS[layer + 1].0 - h0;
        (t_b, p_b) = layer_top(t_b, p_b, lapse, dh, k);
        layer += 1;
    }
    let (h0, lapse) = LAYERS[layer];
    let (t, p) = layer_top(t_b, p_b, lapse, h - h0, k);
    let r_air = R_STAR / M0;
    Air {
        temperature_k: t,
        pressure_pa: p,
        density_kg_m3: p / (r_air * t),
        speed_of_sound_m_s: (GAMMA * r_air * t).sqrt(),
    }
}

/// Temperature and pressure `dh` above a layer base.
fn layer_top(t_b: f64, p_b: f64, lapse: f64, dh: f64, k: f64) -> (f64, f64) {
    if lapse == 0.0 {
        (t_b, p_b * (-k * dh / t_b).exp())
    } else {
        let t = t_b + lapse * dh;
        (t, p_b * (t_b / t).powf(k / lapse))
    }
}

#[cfg(test)]
mod tests {
    use super::at_altitude;

    /// U.S. Standard Atmosphere 1976 table rows (geometric km, T K, p Pa, rho kg/m^3, a m/s),
    /// four significant digits, from the published tables.
    const US76_ROWS: [[f64; 5]; 10] = [
        [0.0, 288.1, 101_300.0, 1.225, 340.3],
        [10.0, 223.3, 26_500.0, 0.4135, 299.5],
        [14.0, 216.6, 14_170.0, 0.2279, 295.1],
        [16.0, 216.6, 10_350.0, 0.1665, 295.1],
        [20.0, 216.6, 5_529.0, 0.088_91, 295.1],
        [30.0, 226.5, 1_197.0, 0.018_41, 301.7],
        [40.0, 250.4, 287.1, 0.003_995, 317.2],
        [50.0, 270.6, 79.77, 0.001_027, 329.8],
        [70.0, 219.6, 5.22, 8.281e-5, 297.1],
        [86.0, 186.9, 0.3732, 6.955e-6, 274.1],
    ];

    #[test]
    fn matches_us76_table_to_a_tenth_of_a_percent() {
        for row in US76_ROWS {
            let air = at_altitude(row[0] * 1000.0);
            let got = [air.temperature_k, air.pressure_pa, air.density_kg_m3, air.speed_of_sound_m_s];
            for (k, (&g, &want)) in got.iter().zip(&row[1..]).enumerate() {
                let rel = (g - want).abs() / want;
                assert!(rel < 1.0e-3, "z = {} km, column {k}: {g} vs {want} ({rel:.2e})", row[0]);
            }
        }
    }

    #[test]
    fn layer_base_densities() {
        // Published densities at the layer bases (geopotential km).
        for (h_km, rho) in [(11.0, 0.36392), (20.0, 0.088_035), (32.0, 0.013_225), (47.0, 0.001_427_5)] {
            let h = h_km * 1000.0;
            let z = 6_356_766.0 * h / (6_356_766.0 - h);
            let got = at_altitude(z).density_kg_m3;
            assert!((got - rho).abs() / rho < 2e-4, "H = {h_km} km: {got} vs {rho}");
        }
    }
}
