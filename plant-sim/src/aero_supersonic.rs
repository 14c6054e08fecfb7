//! Mach-dependent normal-force distribution of a pointed body of revolution: slender-body theory
//! up to Mach 1, linearized supersonic theory above it, tabulated as a `c_n(x, M)` table.
//!
//! Supersonic: the crossflow potential of the linearized equation
//! `beta^2 phi_xx = phi_rr + phi_r / r + phi_tt / r^2` (beta^2 = M^2 - 1) is a line of doublets
//! on the axis (Tsien 1938, J. Aero. Sci. 5; Ward, *Linearized theory of steady high-speed flow*,
//! 1955, ch. 9): `phi = U alpha cos(theta) psi`, with doublet strength `g(xi)` and, after the
//! substitution `x - xi = beta r cosh u`, `psi(x, r) = beta int_0^{u_max} g(xi) cosh u du`, so
//! - `psi_r = -beta^2 int_0^{u_max} g'(xi) cosh^2 u du`, `psi_x = beta int_0^{u_max} g'(xi) cosh u du`,
//!
//! `u_max = acosh(x / (beta r))`, for a pointed body (`g(0) = 0`; as beta -> 0, `psi -> g/r`,
//! the slender body's two-dimensional crossflow). The doublet slope `g'` is
//! piecewise constant between nodes `xi_j`; the integrals are then closed forms, and the boundary
//! condition of no flow through the body, `psi_r(x, R(x)) = -1`, is met at evenly spaced stations,
//! each where a node's Mach cone meets the body (Karman-Moore marching, one new slope per node). The pressure
//! `C_p = -2 phi_x / U` gives the local normal force per length on the reference area S,
//! `c_n = 2 pi R psi_x / S`. Behind a shoulder the cylinder carries lift (the afterbody carry-over
//! that slender-body theory, where cylinders carry none, misses), and the centre of pressure moves
//! aft with Mach number.
//!
//! Checks (tests): a pointed cone is a conical flow with the closed form
//! `C_N_alpha = 2 sqrt(1 - a^2) / (a^2 acosh(1/a) + sqrt(1 - a^2))`, `a = beta tan(delta)`, which
//! the marching reproduces; as M -> 1 both go to slender-body theory's 2.
//!
//! Limits, documented where the table is used: linear theory holds while the body lies well inside
//! its Mach cones. For a cone the parameter `a = beta tan(delta)` must stay below 1 (at 1 the Mach
//! cone lies on the surface); the table stops at `a` = [`CONE_PARAMETER_LIMIT`] and is held
//! constant at higher Mach number (where q is small on an ascent). Between Mach 1 and the first
//! supersonic column it is interpolated: no linear theory describes transonic flow. Thickness
//! effects make linear theory low on the cone itself (exact cone solutions stay near 2 cos^2
//! delta); the afterbody's carry-over is its main contribution. Written by hand: no crate solves
//! the linearized supersonic body problem.

use crate::geometry::Body;
use crate::table::Table;

/// Largest `beta * dR/dx` on the body for which a column is computed.
pub const CONE_PARAMETER_LIMIT: f64 = 0.9;

/// Supersonic Mach numbers of the table below its upper limit (the limit itself is added).
const SUPERSONIC_MACHS: [f64; 11] = [1.1, 1.2, 1.35, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0];

/// Doublet nodes along the body (the marching's resolution).
pub const DOUBLET_NODES: usize = 400;

/// Output stations of the table along the body (besides both sides of every joint).
const TABLE_STATIONS: usize = 100;

/// Half-width of the step the table takes at a joint of sections.
const JOINT_HALF_WIDTH_M: f64 = 1e-6;

/// Why linear theory cannot describe a body.
#[derive(Debug, Clone, PartialEq)]
pub enum Unsuitable {
    /// The first section does not start at a point.
    BluntNose,
    /// The radius jumps at the station between two sections.
    RadiusStep { station_m: f64 },
}

impl std::fmt::Display for Unsuitable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BluntNose => write!(f, "linear theory needs a pointed nose (the first section a cone)"),
            Self::RadiusStep { station_m } => {
                write!(f, "linear theory needs a continuous radius: the radius steps at {station_m} m (add a frustum)")
            }
        }
    }
}

/// The body's steepest expansion `dR/dx`, after checking it is pointed and continuous.
fn steepest_slope(body: &Body) -> Result<f64, Unsuitable> {
    if body.segments.first().is_none_or(|s| s.r_fore_m > 0.0) {
        return Err(Unsuitable::BluntNose);
    }
    for w in body.segments.windows(2) {
        if (w[0].r_aft_m - w[1].r_fore_m).abs() > 1e-9 * w[0].r_aft_m.max(w[1].r_fore_m) {
            return Err(Unsuitable::RadiusStep { station_m: w[1].x_fore_m });
        }
    }
    Ok(body.segments.iter().map(|s| (s.r_aft_m - s.r_fore_m) / (s.x_aft_m - s.x_fore_m)).fold(0.0, f64::max))
}

/// The highest Mach number linear theory is used at on this body.
pub fn highest_mach(body: &Body) -> Result<f64, Unsuitable> {
    let slope = steepest_slope(body)?;
    Ok((1.0 + (CONE_PARAMETER_LIMIT / slope).powi(2)).sqrt())
}

/// Local normal-force-curve slope per length (1/rad/m, on `ref_area_m2`) at the stations `at_m`,
/// at supersonic Mach `mach` (`beta dR/dx < 1` on the whole body), with `nodes` doublet nodes.
pub fn supersonic_load_per_length(body: &Body, mach: f64, ref_area_m2: f64, nodes: usize, at_m: &[f64]) -> Vec<f64> {
    let beta = (mach * mach - 1.0).sqrt();
    // Node j's Mach cone meets the body at station x_j, evenly spaced along the body (x - beta R
    // increases along it while beta dR/dx < 1).
    let length = body.length_m();
    let stations: Vec<f64> = (0..=nodes).map(|j| length * j as f64 / nodes as f64).collect();
    let xi: Vec<f64> = stations.iter().map(|&x| x - beta * body.radius_m(x)).collect();
    // beta^2 F(u) and beta sinh(u) of the closed-form integrals, in the distance d = x - xi
    // along the axis from a node to the station, finite as beta -> 0.
    let beta2_f = |d: f64, r: f64| {
        let e = (d * d - beta * beta * r * r).max(0.0).sqrt();
        0.5 * (beta * beta * ((d + e) / (beta * r)).ln() + d * e / (r * r))
    };
    let beta_sinh = |d: f64, r: f64| (d * d - beta * beta * r * r).max(0.0).sqrt() / r;
    // March: at x_i the slopes up to node i are known.
    let mut slope = Vec::with_capacity(nodes);
    for (i, &x) in stations.iter().enumerate().skip(1) {
        let r = body.radius_m(x);
        let p: Vec<f64> = xi[..i].iter().map(|&n| beta2_f(x - n, r)).collect();
        let known: f64 = slope.iter().enumerate().map(|(j, c): (usize, &f64)| c * (p[j] - p[j + 1])).sum();
        // At x_i node i's own term vanishes (u = 0): the newest slope is the only unknown.
        slope.push((1.0 - known) / p[i - 1]);
    }
    at_m.iter()
        .map(|&x| {
            let r = body.radius_m(x);
            if r <= 0.0 {
                return 0.0;
            }
            let reach = x - beta * r;
            let psi_x: f64 = slope
                .iter()
                .enumerate()
                .take_while(|&(j, _)| xi[j] < reach)
                .map(|(j, c)| c * (beta_sinh(x - xi[j], r) - beta_sinh(x - xi[j + 1].min(reach), r)))
                .sum();
            2.0 * std::f64::consts::PI * r * psi_x / ref_area_m2
        })
        .collect()
}

/// Slender-body `c_n = (2/S) dA/dx` at the stations, the side of a joint taken as the station
/// lies (a station at a joint belongs to the section fore of it).
fn slender_load_per_length(body: &Body, ref_area_m2: f64, at_m: &[f64]) -> Vec<f64> {
    at_m.iter()
        .map(|&x| {
            body.segments.iter().find(|s| x >= s.x_fore_m && x <= s.x_aft_m).map_or(0.0, |s| {
                let slope = (s.r_aft_m - s.r_fore_m) / (s.x_aft_m - s.x_fore_m);
                4.0 * std::f64::consts::PI * body.radius_m(x) * slope / ref_area_m2
            })
        })
        .collect()
}

/// The `c_n(x, M)` table of the body: column `mach_1` from slender-body theory (held below
/// Mach 1), then linear theory at supersonic Mach numbers up to [`highest_mach`].
pub fn table(body: &Body, ref_area_m2: f64) -> Result<Table, Unsuitable> {
    let top = highest_mach(body)?;
    let length = body.length_m();
    let mut at: Vec<f64> = (0..=TABLE_STATIONS).map(|i| length * i as f64 / TABLE_STATIONS as f64).collect();
    for s in &body.segments[1..] {
        at.extend([s.x_fore_m - JOINT_HALF_WIDTH_M, s.x_fore_m + JOINT_HALF_WIDTH_M]);
    }
    at.sort_by(f64::total_cmp);
    at.dedup_by(|a, b| (*a - *b).abs() < 0.5 * JOINT_HALF_WIDTH_M);
    let slender = slender_load_per_length(body, ref_area_m2, &at);
    // One subsonic column: the table holds its first column below Mach 1.
    let mut names = vec!["x_m".to_owned(), "mach_1".to_owned()];
    let mut columns = vec![at.clone(), slender];
    let supersonic = SUPERSONIC_MACHS.iter().copied().filter(|&m| m < top - 0.05).chain([top]);
    for mach in supersonic {
        names.push(format!("mach_{mach}"));
        columns.push(supersonic_load_per_length(body, mach, ref_area_m2, DOUBLET_NODES, &at));
    }
    Ok(Table::from_columns("linear theory", names, columns))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aero;
    use crate::vehicle::spec::Section;

    fn cone_cylinder(cone_m: f64, cylinder_m: f64) -> Body {
        let d = 3.7;
        Body::from_sections(&[
            Section::Cone { length_m: cone_m, diameter_m: d },
            Section::Cylinder { length_m: cylinder_m, diameter_m: d },
        ])
    }

    /// The conical flow's closed form, independent of the marching.
    fn cone_closed_form(a: f64) -> f64 {
        let s = (1.0 - a * a).sqrt();
        2.0 * s / (a * a * (1.0 / a).acosh() + s)
    }

    fn totals(body: &Body, mach: f64, nodes: usize, x_aft_m: f64) -> (f64, f64) {
        let s_ref = std::f64::consts::PI * 1.85 * 1.85;
        let at: Vec<f64> = (0..=2000).map(|i| x_aft_m * i as f64 / 2000.0).collect();
        let cn = supersonic_load_per_length(body, mach, s_ref, nodes, &at);
        let t = Table::from_columns("t", vec!["x_m".into(), "mach_2".into()], vec![at, cn]);
        let c = aero::coefficients(&aero::table_strips(&t, mach, x_aft_m, 50), 20.0, 3.7);
        (c.cn_alpha_per_rad, c.x_cp_m)
    }

    #[test]
    fn pointed_cone_matches_the_conical_closed_form() {
        let body = cone_cylinder(6.0, 44.0);
        for mach in [1.05, 1.5, 2.0, 3.0] {
            let a = (mach * mach - 1.0f64).sqrt() * 1.85 / 6.0;
            let (cn, x_cp) = totals(&body, mach, DOUBLET_NODES, 6.0);
            assert!((cn - cone_closed_form(a)).abs() < 2e-3, "M {mach}: {cn} vs {}", cone_closed_form(a));
            // A conical flow loads the cone linearly in x: the centre at 2/3 of its length.
            assert!((x_cp - 4.0).abs() < 5e-3, "M {mach}: x_cp {x_cp}");
        }
    }

    #[test]
    fn tends_to_slender_body_theory_at_mach_one_and_converges_with_the_nodes() {
        let body = cone_cylinder(6.0, 44.0);
        let (cn, x_cp) = totals(&body, 1.0 + 1e-6, DOUBLET_NODES, 50.0);
        assert!((cn - 2.0).abs() < 1e-3 && (x_cp - 4.0).abs() < 1e-2, "{cn} {x_cp}");
        // Converged: half and twice the nodes move C_N_alpha by under 1e-4 of itself, x_cp by under 5 mm.
        let used = totals(&body, 2.0, DOUBLET_NODES, 50.0);
        for other in [DOUBLET_NODES / 2, DOUBLET_NODES * 2] {
            let (cn, x_cp) = totals(&body, 2.0, other, 50.0);
            assert!(
                (cn - used.0).abs() < 1e-4 * used.0 && (x_cp - used.1).abs() < 5e-3,
                "{other}: {cn} {x_cp} vs {used:?}"
            );
        }
    }

    #[test]
    fn the_cylinder_carries_lift_and_moves_the_centre_of_pressure_aft() {
        let body = cone_cylinder(6.0, 44.0);
        let nose = totals(&body, 2.0, DOUBLET_NODES, 6.0);
        let whole = totals(&body, 2.0, DOUBLET_NODES, 50.0);
        assert!(whole.0 > nose.0 + 0.5 && whole.1 > nose.1, "{nose:?} {whole:?}");
    }

    #[test]
    fn refuses_blunt_and_stepped_bodies() {
        let blunt = Body::from_sections(&[Section::Cylinder { length_m: 10.0, diameter_m: 2.0 }]);
        assert_eq!(highest_mach(&blunt), Err(Unsuitable::BluntNose));
        let stepped = Body::from_sections(&[
            Section::Cone { length_m: 4.0, diameter_m: 2.0 },
            Section::Cylinder { length_m: 10.0, diameter_m: 3.0 },
        ]);
        assert_eq!(highest_mach(&stepped), Err(Unsuitable::RadiusStep { station_m: 4.0 }));
        let a = (highest_mach(&cone_cylinder(6.0, 44.0)).unwrap().powi(2) - 1.0).sqrt() * 1.85 / 6.0;
        assert!((a - CONE_PARAMETER_LIMIT).abs() < 1e-12);
    }
}
