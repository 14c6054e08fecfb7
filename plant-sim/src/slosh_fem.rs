//! Lateral slosh modes of a liquid in an axisymmetric tank of any meridian, by finite elements,
//! and their table over fill (built once per tank, so a flight only interpolates).
//!
//! Linear potential flow (Abramson, NASA SP-106, 1966, ch. 2; Ibrahim, "Liquid Sloshing
//! Dynamics", 2005, ch. 2). The potential of a lateral (first azimuthal) mode is
//! `psi(r, z) cos(theta)`; in the liquid's meridian (r from the axis to the wall radius R(z), z
//! up from the tank's lowest point to the free surface) it is harmonic,
//! `(r psi_r)_r / r + psi_zz - psi / r^2 = 0`, with `d psi/dn = 0` on the wall and
//! `psi_z = lambda psi` on the free surface, `omega^2 = lambda g*`. The weak form
//! `int (psi_r^2 + psi_z^2 + psi^2 / r^2) r dr dz = lambda int_surface psi^2 r dr`
//! is discretized with linear triangles on a mesh that follows the wall (radial lines at
//! fixed fractions of R(z); layers thin at the surface and thickening smoothly down to three
//! wall radii, geometrically coarser below, where a mode has decayed by e^-5), `psi = 0` on
//! the axis. The
//! interior unknowns are condensed onto the surface (the trailing block of one banded Cholesky
//! factor, `band`), which leaves a small dense generalized problem for nalgebra.
//!
//! The pendulum analog follows from the modes by matching, for any lateral motion of the tank,
//! the liquid's centre of mass and its angular momentum (the derivation Dodge, "The New Dynamic
//! Behavior of Liquids in Moving Containers", SwRI 2000, ch. 3, gives for the cylinder). With
//! `c_n = int_S psi_n r^2 dr` and `N_n = int_S psi_n^2 r dr` on the surface:
//! - the sloshing mass is `m_n = rho pi lambda_n c_n^2 / N_n` (incompressible liquid in a rigid
//!   tank moves its centre only through the free surface),
//! - the pendulum length is `L_n = 1 / lambda_n`,
//! - the bob sits `I_n / (lambda_n c_n)` above the surface, with
//!   `I_n = int (z (r psi_r + psi) - r^2 psi_z) dr dz` (z from the surface): the mode's flow
//!   carries the angular momentum a bob there would.
//!
//! For the flat-bottom cylinder these are the closed forms of `slosh`, which the tests reproduce
//! to 0.1 %; the half-full sphere gives Budiansky's `omega^2 a / g = 1.5602`. Written here
//! because no Rust crate solves free-surface eigenproblems.

use crate::band::SymBand;
use crate::slosh::SloshMode;
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::f64::consts::PI;

/// Mesh density: divisions along the surface radius; three times as many layers down to three
/// wall radii below the surface (or to the bottom), so that in a deep tank layers are as thick
/// as the divisions are wide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mesh {
    pub divisions: usize,
}

/// The mesh the model solves on, twice (this and half as fine) for Richardson's extrapolation:
/// the cylinder's first mode within 1e-5 of its closed forms, the second within 0.07 %, at
/// about 0.3 ms a solve (see tests).
pub const MESH: Mesh = Mesh { divisions: 20 };

/// Depth below which the deep part of the liquid is meshed coarsely, in wall radii.
const FINE_DEPTH_RADII: f64 = 3.0;
/// Layers in the fine zone per radial division.
const LAYERS_PER_DIVISION: f64 = 1.5;
/// The fine zone's layers thicken from the surface down as exp(LAYER_GRADING * j / layers).
const LAYER_GRADING: f64 = 2.0;
/// Growth of the layer thickness below the fine zone.
const COARSE_GROWTH: f64 = 1.3;

/// Degree-5 seven-point rule on a triangle (Dunavant 1985): barycentric points and weights.
const TRIANGLE_RULE: [([f64; 3], f64); 7] = {
    const A1: f64 = 0.059_715_871_789_770;
    const B1: f64 = 0.470_142_064_105_115;
    const A2: f64 = 0.797_426_985_353_087;
    const B2: f64 = 0.101_286_507_323_456;
    const W1: f64 = 0.132_394_152_788_506;
    const W2: f64 = 0.125_939_180_544_827;
    [
        ([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], 0.225),
        ([A1, B1, B1], W1),
        ([B1, A1, B1], W1),
        ([B1, B1, A1], W1),
        ([A2, B2, B2], W2),
        ([B2, A2, B2], W2),
        ([B2, B2, A2], W2),
    ]
};

/// Largest error of the fill table's linear interpolation, as a fraction of the tank radius
/// (pendulum length, bob height) and of the largest moving volume: checked at the midpoint of
/// every interval, which is split until it holds. The pendulum length, not the frequency, is
/// interpolated: it goes smoothly to zero as the surface closes at the top of a dome.
const TABLE_TOLERANCE: f64 = 2e-3;
/// Deepest interval splitting of the fill table.
const TABLE_SPLITS: usize = 10;
/// Fill depths nearer than this (in tank radii) to empty or full are interpolated towards no
/// sloshing mass, with the modes of the nearest solved depth.
const TABLE_END_RADII: f64 = 0.01;

/// Two-point Gauss rule on [0, 1]: exact for the cubic surface integrands.
const LINE_RULE: [(f64, f64); 2] = [(0.211_324_865_405_187, 0.5), (0.788_675_134_594_813, 0.5)];

/// The meshed liquid: node coordinates (r, height above the surface), the unknown of each node
/// (`None` on the axis, where psi = 0, and at a dome's apex), and the triangles. Unknowns are
/// numbered from the bottom layer up with the surface's last, so that one banded Cholesky
/// factor of the stiffness holds the condensed surface problem in its trailing block.
struct Meridian {
    nodes: Vec<(f64, f64)>,
    dofs: Vec<Option<usize>>,
    triangles: Vec<[usize; 3]>,
    unknowns: usize,
    surface: usize,
    half_band: usize,
}

/// Depths of the mesh layers below the surface, from 0 to `depth_m`.
fn layer_depths(depth_m: f64, scale_m: f64, divisions: usize) -> Vec<f64> {
    // A fixed count of fine layers: the mesh, and so its error, moves continuously with the
    // depth (a count that jumped would put steps into the fill table).
    let fine = depth_m.min(FINE_DEPTH_RADII * scale_m);
    let layers = (LAYERS_PER_DIVISION * divisions as f64).ceil() as usize;
    let g = LAYER_GRADING;
    let at = |j: usize| fine * ((g * j as f64 / layers as f64).exp() - 1.0) / (g.exp() - 1.0);
    let mut d: Vec<f64> = (0..=layers).map(at).collect();
    let mut thickness = d[layers] - d[layers - 1];
    while d[d.len() - 1] < depth_m * (1.0 - 1e-12) {
        thickness *= COARSE_GROWTH;
        let last = d[d.len() - 1];
        // The last layer takes the rest if less than one more would remain.
        let next = if depth_m - last < 2.0 * thickness { depth_m } else { last + thickness };
        d.push(next);
    }
    d
}

impl Meridian {
    fn new(wall_radius_m: &dyn Fn(f64) -> f64, depth_m: f64, scale_m: f64, mesh: Mesh) -> Self {
        let n = mesh.divisions;
        let depths = layer_depths(depth_m, scale_m, n);
        let mut nodes = Vec::new();
        // Numbered from the surface down first, reversed below.
        let mut dofs = Vec::new();
        let mut rows: Vec<Vec<usize>> = Vec::new();
        let mut unknowns = 0;
        for &d in &depths {
            let radius = wall_radius_m(depth_m - d).max(0.0);
            let apex = radius <= 1e-12 * scale_m;
            let mut row = Vec::with_capacity(n + 1);
            for i in 0..=n {
                if apex && i > 0 {
                    row.push(row[0]);
                    continue;
                }
                row.push(nodes.len());
                nodes.push((radius * i as f64 / n as f64, -d));
                dofs.push((i > 0).then(|| {
                    unknowns += 1;
                    unknowns - 1
                }));
            }
            rows.push(row);
        }
        let dofs = dofs.into_iter().map(|k| k.map(|k| unknowns - 1 - k)).collect();
        let surface = if rows.first().is_some_and(|r| r[0] != r[n]) { n } else { 0 };
        let mut triangles = Vec::new();
        for pair in rows.windows(2) {
            let (up, down) = (&pair[0], &pair[1]);
            for i in 0..n {
                if down[i] == down[i + 1] {
                    triangles.push([up[i], down[i], up[i + 1]]);
                } else {
                    triangles.push([up[i], down[i], down[i + 1]]);
                    triangles.push([up[i], down[i + 1], up[i + 1]]);
                }
            }
        }
        // Neighbours are at most one layer plus one node apart.
        Self { nodes, dofs, triangles, unknowns, surface, half_band: n + 1 }
    }

    /// Shape-function gradients (d/dr, d/dz) and area of a triangle.
    fn gradients(&self, t: &[usize; 3]) -> ([(f64, f64); 3], f64) {
        let p = t.map(|k| self.nodes[k]);
        let det = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
        let grad = |a: usize| {
            let (b, c) = (p[(a + 1) % 3], p[(a + 2) % 3]);
            ((b.1 - c.1) / det, (c.0 - b.0) / det)
        };
        ([grad(0), grad(1), grad(2)], 0.5 * det.abs())
    }
}

/// The lowest `count` lateral modes of liquid `depth_m` deep in a tank whose wall radius at
/// height z above its lowest point is `wall_radius_m(z)`; `scale_m` is the tank's radius.
/// Modes are per unit density and axial acceleration (`SloshMode`). Solved on `mesh` and on
/// half its divisions and extrapolated (Richardson): linear elements converge as the square of
/// the element size, which the tests show.
pub fn lateral_modes(
    wall_radius_m: &dyn Fn(f64) -> f64,
    depth_m: f64,
    scale_m: f64,
    count: usize,
    mesh: Mesh,
) -> Vec<SloshMode> {
    let fine = solve_on(wall_radius_m, depth_m, scale_m, count, mesh);
    let coarse = solve_on(wall_radius_m, depth_m, scale_m, count, Mesh { divisions: mesh.divisions / 2 });
    if coarse.len() != fine.len() {
        return fine;
    }
    // (4 fine - coarse) / 3 removes the h^2 term.
    let extrapolate = |f: f64, c: f64| (4.0 * f - c) / 3.0;
    fine.iter()
        .zip(&coarse)
        .map(|(f, c)| SloshMode {
            lambda_per_m: extrapolate(f.lambda_per_m, c.lambda_per_m),
            moving_volume_m3: extrapolate(f.moving_volume_m3, c.moving_volume_m3),
            bob_above_surface_m: extrapolate(f.bob_above_surface_m, c.bob_above_surface_m),
        })
        .collect()
}

/// The modes on one mesh (`lateral_modes`).
pub fn solve_on(
    wall_radius_m: &dyn Fn(f64) -> f64,
    depth_m: f64,
    scale_m: f64,
    count: usize,
    mesh: Mesh,
) -> Vec<SloshMode> {
    let m = Meridian::new(wall_radius_m, depth_m, scale_m, mesh);
    let (n, ns) = (m.unknowns, m.surface);
    if ns == 0 || count == 0 {
        return Vec::new();
    }
    let first_surface = n - ns;
    let mut stiffness = SymBand::zeros(n, m.half_band);
    for t in &m.triangles {
        let (grad, area) = m.gradients(t);
        if area <= 0.0 {
            continue;
        }
        let r = t.map(|k| m.nodes[k].0);
        let r_mean = (r[0] + r[1] + r[2]) / 3.0;
        // int N_a N_b / r dA by quadrature; int grad N_a . grad N_b r dA is exact.
        let mut over_r = [[0.0; 3]; 3];
        for (w, weight) in TRIANGLE_RULE {
            let rq = w[0] * r[0] + w[1] * r[1] + w[2] * r[2];
            for a in 0..3 {
                for b in 0..3 {
                    over_r[a][b] += weight * area * w[a] * w[b] / rq;
                }
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                if let (Some(i), Some(j)) = (m.dofs[t[a]], m.dofs[t[b]])
                    && i >= j
                {
                    let k = (grad[a].0 * grad[b].0 + grad[a].1 * grad[b].1) * area * r_mean + over_r[a][b];
                    stiffness.add(i, j, k);
                }
            }
        }
    }
    // Surface mass int N_a N_b r dr and lateral moment int N_a r^2 dr along the surface edges.
    let surface_nodes: Vec<usize> = (0..m.nodes.len()).filter(|&k| m.nodes[k].1 == 0.0).collect();
    let mut mass = DMatrix::<f64>::zeros(ns, ns);
    let mut moment = DVector::<f64>::zeros(ns);
    for pair in surface_nodes.windows(2) {
        let (r0, r1) = (m.nodes[pair[0]].0, m.nodes[pair[1]].0);
        let index = |k: usize| m.dofs[pair[k]].map(|d| d - first_surface);
        for (s, w) in LINE_RULE {
            let rq = r0 + s * (r1 - r0);
            let shape = [1.0 - s, s];
            for a in 0..2 {
                let Some(i) = index(a) else { continue };
                moment[i] += w * (r1 - r0) * shape[a] * rq * rq;
                for b in 0..2 {
                    if let Some(j) = index(b) {
                        mass[(i, j)] += w * (r1 - r0) * shape[a] * shape[b] * rq;
                    }
                }
            }
        }
    }
    let Ok(factor) = stiffness.cholesky() else {
        return Vec::new();
    };
    // The condensed stiffness is L22 L22^T, L22 the factor's trailing block.
    let l22 = DMatrix::from_fn(ns, ns, |i, j| factor.get(first_surface + i, first_surface + j));
    let Some(mass_factor) = mass.cholesky() else {
        return Vec::new();
    };
    // C^-1 L22, C the mass's Cholesky factor: the problem is (C^-1 L22)(C^-1 L22)^T y = lambda y.
    let mut b = l22;
    mass_factor.l().solve_lower_triangular_mut(&mut b);
    let eigen = SymmetricEigen::new(&b * b.transpose());
    let mut order: Vec<usize> = (0..ns).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]));
    order
        .into_iter()
        .take(count)
        .map(|k| {
            let lambda = eigen.eigenvalues[k];
            // Mass-normalized surface values (N = 1): psi_s = C^-T y.
            let mut surface = eigen.eigenvectors.column(k).into_owned();
            mass_factor.l().tr_solve_lower_triangular_mut(&mut surface);
            let c = surface.dot(&moment);
            // The whole field: L^T psi = [0; L22^T psi_s] (the interior follows the surface).
            let mut psi = vec![0.0; n];
            for i in 0..ns {
                psi[first_surface + i] =
                    (0..ns).map(|j| factor.get(first_surface + j, first_surface + i) * surface[j]).sum();
            }
            factor.solve_transposed(&mut psi);
            let value = |node: usize| m.dofs[node].map_or(0.0, |d| psi[d]);
            let mut angular = 0.0;
            for t in &m.triangles {
                let (grad, area) = m.gradients(t);
                let psi = t.map(value);
                let (psi_r, psi_z) =
                    (0..3).fold((0.0, 0.0), |(a, b), k| (a + psi[k] * grad[k].0, b + psi[k] * grad[k].1));
                for (w, weight) in TRIANGLE_RULE {
                    let (rq, zq) =
                        (0..3).fold((0.0, 0.0), |(a, b), k| (a + w[k] * m.nodes[t[k]].0, b + w[k] * m.nodes[t[k]].1));
                    let psi_q = w[0] * psi[0] + w[1] * psi[1] + w[2] * psi[2];
                    angular += weight * area * (zq * (rq * psi_r + psi_q) - rq * rq * psi_z);
                }
            }
            SloshMode {
                lambda_per_m: lambda,
                moving_volume_m3: PI * lambda * c * c,
                bob_above_surface_m: angular / (lambda * c),
            }
        })
        .collect()
}

/// A depth and the modes solved there.
type Solved = (f64, Vec<SloshMode>);

/// The modes of one tank over its fill, interpolated linearly in depth.
#[derive(Debug, Clone, PartialEq)]
pub struct FillTable {
    length_m: f64,
    depths_m: Vec<f64>,
    modes: Vec<Vec<SloshMode>>,
}

impl FillTable {
    /// Tabulates the lowest `count` modes of a tank of full length `length_m` (lowest to highest
    /// point), wall radius `wall_radius_m(z)` and radius `scale_m`; `breaks_m` are the heights
    /// where the wall's slope jumps (dome to barrel), always table points.
    pub fn new(
        wall_radius_m: &dyn Fn(f64) -> f64,
        length_m: f64,
        scale_m: f64,
        breaks_m: &[f64],
        count: usize,
        mesh: Mesh,
    ) -> Self {
        let solve = |y: f64| lateral_modes(wall_radius_m, y, scale_m, count, mesh);
        let (lo, hi) = (TABLE_END_RADII * scale_m, length_m - TABLE_END_RADII * scale_m);
        let mut start: Vec<f64> = (0..=8).map(|k| lo + (hi - lo) * k as f64 / 8.0).collect();
        start.extend(breaks_m.iter().copied().filter(|b| *b > lo && *b < hi));
        start.sort_by(f64::total_cmp);
        start.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * length_m);
        let mut points: Vec<Solved> = start.iter().map(|&y| (y, solve(y))).collect();
        let volume_scale = points.iter().flat_map(|(_, m)| m.iter().map(|m| m.moving_volume_m3)).fold(0.0, f64::max);
        // Each interval's midpoint is solved (and kept); where linear interpolation missed it
        // the two halves are examined in turn.
        let mut work: Vec<(Solved, Solved, usize)> =
            points.windows(2).map(|w| (w[0].clone(), w[1].clone(), 0)).collect();
        while let Some((lower, upper, splits)) = work.pop() {
            let depth = 0.5 * (lower.0 + upper.0);
            let mid = (depth, solve(depth));
            if splits < TABLE_SPLITS && !within(&mid.1, &blend(&lower.1, &upper.1, 0.5), volume_scale, scale_m) {
                work.push((lower, mid.clone(), splits + 1));
                work.push((mid.clone(), upper, splits + 1));
            }
            points.push(mid);
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (depths_m, modes) = points.into_iter().unzip();
        Self { length_m, depths_m, modes }
    }

    /// The modes at liquid depth `depth_m`.
    pub fn at(&self, depth_m: f64) -> Vec<SloshMode> {
        let (d, m) = (&self.depths_m, &self.modes);
        let last = d.len() - 1;
        // Towards empty or full, the end point's modes with the moving volume going to zero.
        let fade = |k: usize, f: f64| {
            m[k].iter().map(|x| SloshMode { moving_volume_m3: x.moving_volume_m3 * f.clamp(0.0, 1.0), ..*x }).collect()
        };
        if depth_m <= d[0] {
            return fade(0, depth_m / d[0]);
        }
        if depth_m >= d[last] {
            return fade(last, (self.length_m - depth_m) / (self.length_m - d[last]));
        }
        let k = d.partition_point(|&x| x <= depth_m) - 1;
        blend(&m[k], &m[k + 1], (depth_m - d[k]) / (d[k + 1] - d[k]))
    }
}

/// `(1 - s) a + s b`, mode by mode, in pendulum length, moving volume and bob height.
fn blend(a: &[SloshMode], b: &[SloshMode], s: f64) -> Vec<SloshMode> {
    let mix = |x: f64, y: f64| x + s * (y - x);
    a.iter()
        .zip(b)
        .map(|(a, b)| SloshMode {
            lambda_per_m: 1.0 / mix(1.0 / a.lambda_per_m, 1.0 / b.lambda_per_m),
            moving_volume_m3: mix(a.moving_volume_m3, b.moving_volume_m3),
            bob_above_surface_m: mix(a.bob_above_surface_m, b.bob_above_surface_m),
        })
        .collect()
}

/// Whether `guess` matches `solved` within the table's tolerance.
fn within(solved: &[SloshMode], guess: &[SloshMode], volume_scale_m3: f64, scale_m: f64) -> bool {
    let tol = TABLE_TOLERANCE;
    solved.len() == guess.len()
        && solved.iter().zip(guess).all(|(s, g)| {
            (1.0 / s.lambda_per_m - 1.0 / g.lambda_per_m).abs() <= tol * scale_m
                && (s.moving_volume_m3 - g.moving_volume_m3).abs() <= tol * volume_scale_m3
                && (s.bob_above_surface_m - g.bob_above_surface_m).abs() <= tol * scale_m
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slosh::flat_bottom_modes;

    fn rel(got: f64, want: f64) -> f64 {
        (got - want).abs() / want.abs()
    }

    fn sphere(z: f64) -> f64 {
        (2.0 * z - z * z).max(0.0).sqrt()
    }

    /// Budiansky (1960), "Sloshing of liquids in circular canals and spherical tanks", J. Aerospace
    /// Sci. 27: the half-full sphere's lowest lateral mode, omega^2 a / g.
    const HALF_SPHERE_LAMBDA_A: f64 = 1.5602;

    #[test]
    fn cylinder_closed_forms_to_a_tenth_of_a_percent() {
        // Shallow to deep (past the fine zone of three radii), both harmonics; measured worst
        // (mode 2, deepest): frequency parameter 1.3e-4, mass 6.6e-4, bob 1.7e-4 of the radius;
        // mode 1 within 4e-6, 3e-5 of the radius.
        for h in [0.05, 0.3, 0.5, 1.0, 2.0, 6.0] {
            let fem = lateral_modes(&|_| 1.0, h, 1.0, 2, MESH);
            let exact = flat_bottom_modes(1.0, h, 2);
            for (k, (f, e)) in fem.iter().zip(&exact).enumerate() {
                let what = format!("h = {h} R, mode {}", k + 1);
                assert!(rel(f.lambda_per_m, e.lambda_per_m) < 1e-3, "{what}: {f:?} vs {e:?}");
                assert!(rel(f.moving_volume_m3, e.moving_volume_m3) < 1e-3, "{what}: {f:?} vs {e:?}");
                assert!((f.bob_above_surface_m - e.bob_above_surface_m).abs() < 1e-3, "{what}: {f:?} vs {e:?}");
            }
        }
    }

    #[test]
    fn half_full_sphere() {
        // Measured 1.6e-4 below the published figure (finer meshes converge to 1.5601).
        let m = lateral_modes(&sphere, 1.0, 1.0, 1, MESH);
        assert!(rel(m[0].lambda_per_m, HALF_SPHERE_LAMBDA_A) < 5e-4, "{:?}", m[0]);
        // More than half the liquid sloshes, the bob below the surface inside the bowl.
        let ratio = m[0].moving_volume_m3 / (2.0 / 3.0 * PI);
        assert!((0.55..0.61).contains(&ratio), "{ratio}");
        assert!((-1.0..-0.5).contains(&m[0].bob_above_surface_m), "{:?}", m[0]);
    }

    #[test]
    fn linear_elements_converge_as_the_square_of_the_mesh() {
        // Each halving of the elements divides the error by about four (measured 3.9-4.0 on
        // the cylinder, 3.2 on the sphere, whose apex the radial lines crowd).
        let exact = flat_bottom_modes(1.0, 1.0, 1)[0].lambda_per_m;
        let cylinder: Vec<f64> = [12, 24, 48]
            .iter()
            .map(|&n| rel(solve_on(&|_| 1.0, 1.0, 1.0, 1, Mesh { divisions: n })[0].lambda_per_m, exact))
            .collect();
        assert!(cylinder[0] / cylinder[1] > 3.5 && cylinder[1] / cylinder[2] > 3.5, "{cylinder:?}");
        let sphere: Vec<f64> = [12, 24, 48, 96]
            .iter()
            .map(|&n| solve_on(&sphere, 1.0, 1.0, 1, Mesh { divisions: n })[0].lambda_per_m)
            .collect();
        let steps: Vec<f64> = sphere.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(steps.windows(2).all(|s| s[0] / s[1] > 3.0), "{sphere:?}");
        assert!(rel(sphere[3], HALF_SPHERE_LAMBDA_A) < 5e-4, "{sphere:?}");
    }

    #[test]
    fn fill_table_interpolates_within_its_tolerance() {
        // A tank of radius 1 with 0.6-high ellipsoidal domes and a 3 m barrel.
        let (a, l) = (0.6, 3.0);
        let wall = |y: f64| {
            let into = if y < a {
                (a - y) / a
            } else if y > a + l {
                (y - a - l) / a
            } else {
                0.0
            };
            (1.0 - into.min(1.0).powi(2)).max(0.0).sqrt()
        };
        let table = FillTable::new(&wall, l + 2.0 * a, 1.0, &[a, a + l], 2, MESH);
        let largest = flat_bottom_modes(1.0, l, 1)[0].moving_volume_m3;
        for k in 1..60 {
            let y = (l + 2.0 * a) * k as f64 / 60.0;
            if y < 0.02 || y > l + 2.0 * a - 0.02 {
                continue;
            }
            let direct = lateral_modes(&wall, y, 1.0, 2, MESH);
            // Checked at the midpoints while building; between them, within half as much again.
            let tol = 1.5 * TABLE_TOLERANCE;
            for (t, d) in table.at(y).iter().zip(&direct) {
                let length = (1.0 / t.lambda_per_m - 1.0 / d.lambda_per_m).abs();
                assert!(length < tol, "y = {y}: {t:?} vs {d:?}");
                assert!((t.moving_volume_m3 - d.moving_volume_m3).abs() < tol * largest, "y = {y}: {t:?} vs {d:?}");
                assert!((t.bob_above_surface_m - d.bob_above_surface_m).abs() < tol, "y = {y}: {t:?} vs {d:?}");
            }
        }
        // Three radii above the dome the liquid is the deep cylinder's.
        let deep = table.at(a + 3.0);
        let cylinder = flat_bottom_modes(1.0, 3.0, 2);
        assert!(rel(deep[0].lambda_per_m, cylinder[0].lambda_per_m) < 1e-3, "{deep:?}");
        assert!(rel(deep[0].moving_volume_m3, cylinder[0].moving_volume_m3) < 2e-3, "{deep:?}");
        // Empty and full: nothing sloshes.
        assert!(table.at(0.0).iter().chain(table.at(l + 2.0 * a).iter()).all(|m| m.moving_volume_m3 == 0.0));
    }
}
