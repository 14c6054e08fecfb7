//! Aerodynamics: the distributed normal-force coefficient along the body, its integral
//! coefficients, and drag.
//!
//! The body is cut into strips. Each strip carries `c_n dx`, the normal-force-curve slope of the
//! strip (1/rad, on the reference area S), and the station of its force centroid. The local
//! normal force per strip is `q S (c_n dx) alpha_local` (seed eq. 11); the flight dynamics adds
//! body rate and bending to alpha_local (seed eq. 14). The integral coefficients are sums over the
//! same strips (seed eqs. 12-13), so the rigid and the distributed load agree exactly:
//! - `C_N_alpha = sum c_n dx`,
//! - `x_cp = sum (c_n dx) x / C_N_alpha`,
//! - `C_m_alpha(x_cg) = sum (c_n dx)(x_cg - x) / d` (nose-up positive: > 0 is statically
//!   unstable, the centre of pressure ahead of the centre of mass),
//! - `C_m_q(x_cg) = -2 sum (c_n dx)(x_cg - x)^2 / d^2` (per `q d / (2V)`), d the reference diameter.
//!
//! Default distribution: slender-body theory (Munk 1924; Nielsen, *Missile Aerodynamics*, ch. 3),
//! `c_n(x) = (2/S) dA/dx`, so a strip carries `2 (A(x1) - A(x0)) / S` with its centroid at the
//! A-weighted centre `x1 - (x1 A1 - x0 A0 - int A dx)/(A1 - A0)`: cones and flares lift,
//! cylinders carry none, boat-tails lift negatively. It is Mach independent; a `cn_table` gives
//! c_n(x) per Mach number (linear in Mach, clamped), and so does linearized supersonic theory
//! (`aero_supersonic`, which writes such a table). Drag is `q S C_D(M)` from a table, or the
//! generic launch-vehicle curve below.

use crate::geometry::Body;
use crate::interp;
use crate::table::Table;
use serde::Serialize;

/// One strip of the distributed load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Strip {
    pub x_fore_m: f64,
    pub x_aft_m: f64,
    /// Station where the strip's normal force acts.
    pub x_center_m: f64,
    /// Integral of c_n over the strip (1/rad, on the reference area).
    pub cn_alpha_dx: f64,
}

/// Integral coefficients about a centre-of-mass station.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coefficients {
    pub cn_alpha_per_rad: f64,
    pub x_cp_m: f64,
    pub cm_alpha_per_rad: f64,
    pub cmq: f64,
}

/// Generic drag curve of a slender launch vehicle (C_D against Mach), used when the vehicle
/// gives none: subsonic about 0.3, a transonic peak near 0.6 at Mach 1.2, supersonic decay.
/// It is a typical shape, not data: the model output flags it as a default.
pub const DEFAULT_CD: [(f64, f64); 9] = [
    (0.0, 0.30),
    (0.6, 0.30),
    (0.8, 0.35),
    (1.0, 0.52),
    (1.2, 0.60),
    (1.5, 0.52),
    (2.0, 0.42),
    (3.0, 0.32),
    (5.0, 0.25),
];

/// The strips of the slender-body distribution over `[0, x_aft]`.
pub fn slender_body_strips(body: &Body, x_aft_m: f64, count: usize, ref_area_m2: f64) -> Vec<Strip> {
    let area = |x: f64| std::f64::consts::PI * body.radius_m(x).powi(2);
    // Integral of A(x) over [a, b]: A is quadratic per segment, Simpson per piece is exact.
    let area_integral = |a: f64, b: f64| {
        let mut cuts = vec![a];
        cuts.extend(body.segments.iter().map(|s| s.x_fore_m).filter(|&x| x > a && x < b));
        cuts.push(b);
        cuts.windows(2)
            .map(|w| (w[1] - w[0]) / 6.0 * (area(w[0]) + 4.0 * area(0.5 * (w[0] + w[1])) + area(w[1])))
            .sum::<f64>()
    };
    strips(x_aft_m, count, |x0, x1| {
        let (a0, a1) = (area(x0), area(x1));
        let da = a1 - a0;
        let centre = if da.abs() > 1e-12 * a1.max(1e-12) {
            (x1 * a1 - x0 * a0 - area_integral(x0, x1)) / da
        } else {
            0.5 * (x0 + x1)
        };
        (2.0 * da / ref_area_m2, centre)
    })
}

/// The strips of a tabulated distribution at Mach `mach`.
pub fn table_strips(table: &Table, mach: f64, x_aft_m: f64, count: usize) -> Vec<Strip> {
    let machs: Vec<(f64, &str)> = table
        .names()
        .iter()
        .filter_map(|n| n.strip_prefix("mach_").and_then(|m| m.parse().ok()).map(|m| (m, n.as_str())))
        .collect();
    let mut sorted = machs;
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ms: Vec<f64> = sorted.iter().map(|m| m.0).collect();
    let (i, f) = interp::locate(&ms, mach);
    let xs = table.column("x_m");
    let lo = table.column(sorted[i].1);
    let hi = table.column(sorted[(i + 1).min(sorted.len() - 1)].1);
    let cn: Vec<f64> = lo.iter().zip(hi).map(|(a, b)| a + f * (b - a)).collect();
    strips(x_aft_m, count, |x0, x1| {
        let s0 = interp::integral(xs, &cn, x0, x1);
        let s1 = interp::moment_integral(xs, &cn, x0, x1, 1);
        let centre = if s0.abs() > 0.0 { s1 / s0 } else { 0.5 * (x0 + x1) };
        (s0, centre)
    })
}

fn strips(x_aft_m: f64, count: usize, f: impl Fn(f64, f64) -> (f64, f64)) -> Vec<Strip> {
    let dx = x_aft_m / count as f64;
    (0..count)
        .map(|i| {
            let (x0, x1) = (i as f64 * dx, (i + 1) as f64 * dx);
            let (cn_alpha_dx, x_center_m) = f(x0, x1);
            Strip { x_fore_m: x0, x_aft_m: x1, x_center_m, cn_alpha_dx }
        })
        .collect()
}

/// Integral coefficients of a distribution about `x_cg`, with reference diameter `d`.
pub fn coefficients(strips: &[Strip], x_cg_m: f64, d_m: f64) -> Coefficients {
    let cn: f64 = strips.iter().map(|s| s.cn_alpha_dx).sum();
    let first: f64 = strips.iter().map(|s| s.cn_alpha_dx * s.x_center_m).sum();
    let cm: f64 = strips.iter().map(|s| s.cn_alpha_dx * (x_cg_m - s.x_center_m)).sum::<f64>() / d_m;
    let cmq = -2.0 * strips.iter().map(|s| s.cn_alpha_dx * (x_cg_m - s.x_center_m).powi(2)).sum::<f64>() / (d_m * d_m);
    Coefficients {
        cn_alpha_per_rad: cn,
        x_cp_m: if cn != 0.0 { first / cn } else { f64::NAN },
        cm_alpha_per_rad: cm,
        cmq,
    }
}

/// Drag coefficient at Mach `mach` from the table, or the default curve.
pub fn drag_coefficient(table: Option<&Table>, mach: f64) -> f64 {
    match table {
        Some(t) => interp::linear(t.column("mach"), t.column("cd"), mach),
        None => {
            let (ms, cds): (Vec<f64>, Vec<f64>) = DEFAULT_CD.iter().copied().unzip();
            interp::linear(&ms, &cds, mach)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::spec::Section;

    fn cone_cylinder() -> Body {
        Body::from_sections(&[
            Section::Cone { length_m: 6.0, diameter_m: 3.0 },
            Section::Cylinder { length_m: 30.0, diameter_m: 3.0 },
        ])
    }

    #[test]
    fn slender_cone_lift_and_centre_of_pressure() {
        // Slender-body theory: C_N_alpha = 2 on the base area, x_cp at 2/3 of the cone length.
        let body = cone_cylinder();
        let s_ref = std::f64::consts::PI * 1.5 * 1.5;
        for count in [7, 50, 333] {
            let c = coefficients(&slender_body_strips(&body, 36.0, count, s_ref), 20.0, 3.0);
            assert!((c.cn_alpha_per_rad - 2.0).abs() < 1e-12, "{count}: {}", c.cn_alpha_per_rad);
            assert!((c.x_cp_m - 4.0).abs() < 1e-9, "{count}: {}", c.x_cp_m);
        }
    }

    #[test]
    fn tabulated_distribution_integrates_exactly_and_interpolates_in_mach() {
        // c_n = 0.5 /rad/m on [0, 4] m at Mach 0.5 and 1.0 /rad/m at Mach 1.5, zero aft of 4.01 m.
        let csv = "x_m,mach_0.5,mach_1.5\n0,0.5,1.0\n4,0.5,1.0\n4.01,0,0\n20,0,0\n";
        let table = Table::parse(csv, "cn.csv", &["x_m"], &["mach_0.5", "mach_1.5"]).unwrap();
        let tail = 0.5 * 0.01; // the linear ramp from 4 to 4.01 m
        for (mach, level) in [(0.0, 0.5), (0.5, 0.5), (1.0, 0.75), (3.0, 1.0)] {
            let c = coefficients(&table_strips(&table, mach, 20.0, 40), 10.0, 2.0);
            let want = level * (4.0 + tail);
            assert!((c.cn_alpha_per_rad - want).abs() < 1e-12, "Mach {mach}: {}", c.cn_alpha_per_rad);
            // Centre of the rectangle plus the ramp's small triangle at 4.00333 m.
            let x_cp = (level * 4.0 * 2.0 + level * tail * (4.0 + 0.01 / 3.0)) / want;
            assert!((c.x_cp_m - x_cp).abs() < 1e-9, "{} vs {x_cp}", c.x_cp_m);
        }
    }

    #[test]
    fn pitch_damping_converges_to_the_analytic_cone_integral() {
        // c_n(x) = 4 x / Lc^2 on the cone (S_ref = base area): the exact
        // -2/d^2 int c_n (x_cg - x)^2 dx = -2/d^2 * 4/Lc^2 (x_cg^2 Lc^2/2 - 2 x_cg Lc^3/3 + Lc^4/4).
        let (lc, d, x_cg): (f64, f64, f64) = (6.0, 3.0, 20.0);
        let exact = -2.0 / (d * d) * 4.0 / (lc * lc)
            * (x_cg * x_cg * lc * lc / 2.0 - 2.0 * x_cg * lc.powi(3) / 3.0 + lc.powi(4) / 4.0);
        let s_ref = std::f64::consts::PI * 1.5 * 1.5;
        let c = coefficients(&slender_body_strips(&cone_cylinder(), 36.0, 3600, s_ref), x_cg, d);
        assert!((c.cmq - exact).abs() < 1e-5 * exact.abs(), "{} vs {exact}", c.cmq);
    }
}
