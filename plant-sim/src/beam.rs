//! Free-free beam finite elements for lateral bending (seed eqs. 3-9 in stiffness form).
//!
//! The vehicle is an Euler-Bernoulli beam on `[x_fore, x_aft]` cut into equal elements with two
//! degrees of freedom per node: lateral deflection w and slope theta = dw/dx (Timoshenko: the
//! section rotation). Element matrices use cubic Hermite shape functions N(xi):
//! `K_e = int EI N''^T N'' dx`, `M_e = int m' N^T N dx`, integrated by 4-point Gauss-Legendre
//! on each piece of the element between table stations, so the tabulated (piecewise-linear)
//! m'(x) is integrated exactly, steps included. A point mass m
//! with inertia J at x adds `m N(x)^T N(x) + J N'(x)^T N'(x)`, which is exact for a rigid
//! attachment anywhere in an element. Lumped mode diagonalizes each element matrix by HRZ
//! scaling (Hinton, Rock & Zienkiewicz 1976: diagonal terms scaled so the translational terms add
//! to the element mass). Shear flexibility uses the interdependent-interpolation Timoshenko
//! stiffness with `phi = 12 EI / (GA h^2)` (Przemieniecki, *Theory of Matrix Structural
//! Analysis*, sec. 5.6); mass stays Hermite-consistent.
//!
//! Stiffness zones multiply EI over a stretch (the Gauss points are split at their ends too). A
//! joint, a rotational spring of stiffness k in series with the beam, softens the element that
//! holds its station: under a constant moment that element's end rotations differ by
//! `M (h/EI + 1/k)`, so its stiffness is scaled by `1 / (1 + EI / (h k))` (exact for the
//! element's bending flexibility, spread over one element of length h).
//!
//! In flight the beam is compressed: a station carries the inertia of everything forward of it
//! and the drag on it, `N(x) = a m_fwd(x) + D_fwd(x)` (a the axial acceleration), which at the
//! gimbal is the thrust. The compression enters as the geometric stiffness
//! `K_G = -int N N'^T N' dx` (Przemieniecki, sec. 15.4), on the same Gauss points, split at the
//! stations of the concentrated loads where N steps. It lowers the bending frequencies; the
//! rigid translation stays free (K_G acts on slopes), the rotation does not, and the modes are
//! solved in the complement of both (`eigen`).

use crate::band::SymBand;
use crate::interp;
use crate::vehicle::spec::MassMatrix;

/// A rigid mass attached to the beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    pub x_m: f64,
    pub mass_kg: f64,
    /// Pitch inertia about its own centre.
    pub inertia_kg_m2: f64,
}

/// Uniform line mass over `[x0, x1]` (the non-sloshing part of a tank's liquid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMass {
    pub x0_m: f64,
    pub x1_m: f64,
    pub kg_per_m: f64,
}

/// Everything the beam model is built from.
#[derive(Debug, Clone)]
pub struct BeamSpec<'a> {
    pub x_fore_m: f64,
    pub x_aft_m: f64,
    pub elements: usize,
    /// Structural stations and their properties (piecewise linear).
    pub stations_m: &'a [f64],
    pub mass_per_length_kg_m: &'a [f64],
    pub ei_n_m2: &'a [f64],
    /// Shear stiffness kappa G A, when shear flexibility is on.
    pub ga_n: Option<&'a [f64]>,
    pub point_masses: Vec<PointMass>,
    pub line_masses: Vec<LineMass>,
    pub mass_matrix: MassMatrix,
    pub zones: Vec<ZoneFactor>,
    pub joints: Vec<JointSpring>,
    /// The axial compression in flight; `None` on the ground (and in a vibration test).
    pub axial_load: Option<AxialLoad>,
}

/// What compresses the beam in flight: the axial acceleration, the structure's line mass, and
/// concentrated masses and drag forces.
#[derive(Debug, Clone, PartialEq)]
pub struct AxialLoad {
    pub accel_m_s2: f64,
    /// (station, kg): point masses, engines, each tank's liquid at the tank's bottom.
    pub masses: Vec<(f64, f64)>,
    /// (station, N): the drag where it acts.
    pub drag: Vec<(f64, f64)>,
}

impl AxialLoad {
    /// Compression at station x (positive: compressed).
    fn compression_n(&self, spec: &BeamSpec, x_m: f64) -> f64 {
        let line = interp::integral(spec.stations_m, spec.mass_per_length_kg_m, spec.x_fore_m, x_m);
        let masses: f64 = self.masses.iter().filter(|(xm, _)| *xm < x_m).map(|(_, m)| m).sum();
        let drag: f64 = self.drag.iter().filter(|(xd, _)| *xd < x_m).map(|(_, d)| d).sum();
        self.accel_m_s2 * (line + masses) + drag
    }
}

/// EI times `factor` over `[x0_m, x1_m]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneFactor {
    pub x0_m: f64,
    pub x1_m: f64,
    pub factor: f64,
}

/// A rotational spring in series with the beam at `x_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpring {
    pub x_m: f64,
    pub stiffness_n_m_per_rad: f64,
}

impl BeamSpec<'_> {
    /// Factor of EI at x (1 outside every zone).
    fn ei_factor(&self, x_m: f64) -> f64 {
        self.zones.iter().filter(|z| x_m >= z.x0_m && x_m < z.x1_m).map(|z| z.factor).product()
    }

    /// The zone ends and table stations: where a property may change slope or step.
    fn breaks_m(&self) -> Vec<f64> {
        let mut cuts = self.stations_m.to_vec();
        cuts.extend(self.zones.iter().flat_map(|z| [z.x0_m, z.x1_m]));
        if let Some(load) = &self.axial_load {
            cuts.extend(load.masses.iter().chain(&load.drag).map(|(x, _)| *x));
        }
        cuts.sort_by(f64::total_cmp);
        cuts
    }
}

/// Assembled beam: node stations and banded stiffness and mass matrices.
#[derive(Debug, Clone)]
pub struct Beam {
    pub nodes_m: Vec<f64>,
    pub k: SymBand,
    pub m: SymBand,
    /// Each element's mass matrix as assembled (DOFs w0, theta0, w1, theta1): the mass of a part
    /// of the beam, for the loads at a cut (`forward_rotation_mass`).
    pub element_mass: Vec<[[f64; 4]; 4]>,
}

/// Half-bandwidth of a two-DOF-per-node beam.
pub const HALF_BANDWIDTH: usize = 3;

const GAUSS_XI: [f64; 4] =
    [0.069_431_844_202_973_71, 0.330_009_478_207_571_9, 0.669_990_521_792_428_1, 0.930_568_155_797_026_3];
const GAUSS_W: [f64; 4] =
    [0.173_927_422_568_726_9, 0.326_072_577_431_273_1, 0.326_072_577_431_273_1, 0.173_927_422_568_726_9];

/// The Hermite shape functions of one station (`Beam::shape_at`): its deflection and slope of
/// any DOF vector are two 4-term dot products.
#[derive(Debug, Clone, Copy)]
pub struct ShapeAt {
    first_dof: usize,
    value: [f64; 4],
    slope: [f64; 4],
}

impl ShapeAt {
    /// Deflection and slope of the DOF vector `dofs` at the station.
    pub fn of(&self, dofs: &[f64]) -> (f64, f64) {
        let q = &dofs[self.first_dof..self.first_dof + 4];
        (q.iter().zip(self.value).map(|(a, b)| a * b).sum(), q.iter().zip(self.slope).map(|(a, b)| a * b).sum())
    }
}

/// Hermite shape functions at xi in [0, 1] of an element of length h: [N1, N2, N3, N4].
pub fn shape(xi: f64, h: f64) -> [f64; 4] {
    let (x2, x3) = (xi * xi, xi * xi * xi);
    [1.0 - 3.0 * x2 + 2.0 * x3, h * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, h * (x3 - x2)]
}

/// First x-derivatives of the shape functions.
pub fn shape_dx(xi: f64, h: f64) -> [f64; 4] {
    let x2 = xi * xi;
    [(6.0 * x2 - 6.0 * xi) / h, 1.0 - 4.0 * xi + 3.0 * x2, (6.0 * xi - 6.0 * x2) / h, 3.0 * x2 - 2.0 * xi]
}

/// Second x-derivatives of the shape functions.
fn shape_dxx(xi: f64, h: f64) -> [f64; 4] {
    [(12.0 * xi - 6.0) / (h * h), (6.0 * xi - 4.0) / h, (6.0 - 12.0 * xi) / (h * h), (6.0 * xi - 2.0) / h]
}

/// Gauss points (station, weight) over `[x0, x1]`, split at the table stations inside it so
/// that a piecewise-linear property is integrated exactly against the cubic shape functions.
fn gauss_points(stations_m: &[f64], x0: f64, x1: f64) -> Vec<(f64, f64)> {
    let mut cuts = vec![x0];
    cuts.extend(stations_m.iter().copied().filter(|&x| x > x0 && x < x1));
    cuts.push(x1);
    cuts.windows(2)
        .flat_map(|c| GAUSS_XI.iter().zip(GAUSS_W).map(move |(g, w)| (c[0] + g * (c[1] - c[0]), w * (c[1] - c[0]))))
        .collect()
}

fn outer_add(e: &mut [[f64; 4]; 4], a: &[f64; 4], s: f64) {
    for i in 0..4 {
        for j in 0..4 {
            e[i][j] += s * a[i] * a[j];
        }
    }
}

/// Mean of a piecewise-linear property over `[a, b]`.
fn mean(xs: &[f64], ys: &[f64], a: f64, b: f64) -> f64 {
    interp::integral(xs, ys, a, b) / (b - a)
}

impl Beam {
    /// Assembles the stiffness and mass matrices.
    pub fn assemble(spec: &BeamSpec) -> Self {
        let ne = spec.elements;
        let h = (spec.x_aft_m - spec.x_fore_m) / ne as f64;
        let nodes_m: Vec<f64> = (0..=ne).map(|i| spec.x_fore_m + h * i as f64).collect();
        let n = 2 * (ne + 1);
        let mut k = SymBand::zeros(n, HALF_BANDWIDTH);
        let mut m = SymBand::zeros(n, HALF_BANDWIDTH);
        let mut element_mass = Vec::with_capacity(ne);
        let breaks = spec.breaks_m();
        let ei_at = |x: f64| interp::linear(spec.stations_m, spec.ei_n_m2, x) * spec.ei_factor(x);
        for e in 0..ne {
            let x0 = nodes_m[e];
            let x1 = nodes_m[e + 1];
            let mut ke = [[0.0; 4]; 4];
            let mut me = [[0.0; 4]; 4];
            let stiffness_points = gauss_points(&breaks, x0, x1);
            let ei_mean = stiffness_points.iter().map(|&(x, w)| w * ei_at(x)).sum::<f64>() / h;
            match spec.ga_n {
                Some(ga) => timoshenko_stiffness(&mut ke, ei_mean, mean(spec.stations_m, ga, x0, x1), h),
                None => {
                    for &(x, w) in &stiffness_points {
                        outer_add(&mut ke, &shape_dxx((x - x0) / h, h), w * ei_at(x));
                    }
                }
            }
            let last = e + 1 == ne;
            let holds = |x: f64| x >= x0 && (x < x1 || (last && x <= x1 + 1e-9));
            for j in spec.joints.iter().filter(|j| holds(j.x_m)) {
                let scale = 1.0 / (1.0 + ei_mean / (h * j.stiffness_n_m_per_rad));
                ke.iter_mut().flatten().for_each(|v| *v *= scale);
            }
            if let Some(load) = &spec.axial_load {
                for &(x, w) in &stiffness_points {
                    outer_add(&mut ke, &shape_dx((x - x0) / h, h), -w * load.compression_n(spec, x));
                }
            }
            for (x, w) in gauss_points(spec.stations_m, x0, x1) {
                let mp = interp::linear(spec.stations_m, spec.mass_per_length_kg_m, x);
                outer_add(&mut me, &shape((x - x0) / h, h), w * mp);
            }
            // Line masses are integrated over their overlap with the element, exactly.
            for l in &spec.line_masses {
                let (a, b) = (l.x0_m.max(x0), l.x1_m.min(x1));
                for (g, w) in GAUSS_XI.iter().zip(GAUSS_W).filter(|_| b > a) {
                    outer_add(&mut me, &shape((a + g * (b - a) - x0) / h, h), w * (b - a) * l.kg_per_m);
                }
            }
            for p in &spec.point_masses {
                if holds(p.x_m) {
                    let xi = ((p.x_m - x0) / h).clamp(0.0, 1.0);
                    outer_add(&mut me, &shape(xi, h), p.mass_kg);
                    outer_add(&mut me, &shape_dx(xi, h), p.inertia_kg_m2);
                }
            }
            if spec.mass_matrix == MassMatrix::Lumped {
                hrz_lump(&mut me);
            }
            let dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3];
            for a in 0..4 {
                for b in 0..=a {
                    k.add(dofs[a], dofs[b], ke[a][b]);
                    m.add(dofs[a], dofs[b], me[a][b]);
                }
            }
            element_mass.push(me);
        }
        Self { nodes_m, k, m, element_mass }
    }

    /// Element and local coordinate of station x.
    pub fn locate(&self, x_m: f64) -> (usize, f64, f64) {
        let ne = self.nodes_m.len() - 1;
        let x0 = self.nodes_m[0];
        let h = (self.nodes_m[ne] - x0) / ne as f64;
        let e = (((x_m - x0) / h).floor().max(0.0) as usize).min(ne - 1);
        (e, ((x_m - self.nodes_m[e]) / h).clamp(0.0, 1.0), h)
    }

    /// Deflection and slope at station x of a DOF vector (Hermite interpolation).
    pub fn interpolate(&self, dofs: &[f64], x_m: f64) -> (f64, f64) {
        self.shape_at(x_m).of(dofs)
    }

    /// Station x's element and shape functions, located once for the DOF vectors of many modes.
    pub fn shape_at(&self, x_m: f64) -> ShapeAt {
        let (e, xi, h) = self.locate(x_m);
        ShapeAt { first_dof: 2 * e, value: shape(xi, h), slope: shape_dx(xi, h) }
    }

    /// The node nearest station x.
    pub fn nearest_node(&self, x_m: f64) -> usize {
        let (e, xi, _) = self.locate(x_m);
        if xi > 0.5 { e + 1 } else { e }
    }

    /// `M_fwd r`: the mass matrix of the elements forward of `node` times the rigid rotation `r`
    /// about that node (w = x - x_node, theta = 1), a DOF vector. Its product with an
    /// acceleration field is the moment about the cut of the forward part's inertia forces.
    pub fn forward_rotation_mass(&self, node: usize) -> Vec<f64> {
        let x_cut = self.nodes_m[node];
        let mut out = vec![0.0; 2 * self.nodes_m.len()];
        for (e, me) in self.element_mass.iter().enumerate().take(node) {
            let r = [self.nodes_m[e] - x_cut, 1.0, self.nodes_m[e + 1] - x_cut, 1.0];
            for (a, row) in me.iter().enumerate() {
                out[2 * e + a] += row.iter().zip(&r).map(|(m, r)| m * r).sum::<f64>();
            }
        }
        out
    }

    /// Mass, centre of mass and pitch inertia about it, through the mass matrix (the one the
    /// modes are normalized with).
    pub fn rigid_properties(&self) -> (f64, f64, f64) {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let [translation, about_nose] = self.rigid_modes(0.0);
        let mut mt = vec![0.0; translation.len()];
        self.m.mul(&translation, &mut mt);
        let mass = dot(&mt, &translation);
        let cg = dot(&mt, &about_nose) / mass;
        let [_, rotation] = self.rigid_modes(cg);
        let mut mr = vec![0.0; rotation.len()];
        self.m.mul(&rotation, &mut mr);
        (mass, cg, dot(&mr, &rotation))
    }

    /// The two rigid-body motions as DOF vectors: translation and rotation about `x_ref`.
    pub fn rigid_modes(&self, x_ref_m: f64) -> [Vec<f64>; 2] {
        let translation = self.nodes_m.iter().flat_map(|_| [1.0, 0.0]).collect();
        let rotation = self.nodes_m.iter().flat_map(|x| [x - x_ref_m, 1.0]).collect();
        [translation, rotation]
    }
}

/// Timoshenko beam element stiffness (interdependent interpolation).
fn timoshenko_stiffness(ke: &mut [[f64; 4]; 4], ei: f64, ga: f64, h: f64) {
    let phi = 12.0 * ei / (ga * h * h);
    let c = ei / ((1.0 + phi) * h * h * h);
    let h2 = h * h;
    let k = [
        [12.0, 6.0 * h, -12.0, 6.0 * h],
        [6.0 * h, (4.0 + phi) * h2, -6.0 * h, (2.0 - phi) * h2],
        [-12.0, -6.0 * h, 12.0, -6.0 * h],
        [6.0 * h, (2.0 - phi) * h2, -6.0 * h, (4.0 + phi) * h2],
    ];
    for i in 0..4 {
        for j in 0..4 {
            ke[i][j] += c * k[i][j];
        }
    }
}

/// HRZ lumping: keep the diagonal, scaled so the translational terms sum to the element mass.
fn hrz_lump(me: &mut [[f64; 4]; 4]) {
    // Element mass = translation-translation block summed (N1 + N3 = 1 everywhere).
    let mass = me[0][0] + me[0][2] + me[2][0] + me[2][2];
    let diag_t = me[0][0] + me[2][2];
    let s = if diag_t > 0.0 { mass / diag_t } else { 0.0 };
    let diag = [me[0][0] * s, me[1][1] * s, me[2][2] * s, me[3][3] * s];
    *me = [[0.0; 4]; 4];
    for i in 0..4 {
        me[i][i] = diag[i];
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A uniform beam, 2 m long, 3 kg/m, EI 1 N m^2, free at both ends.
    pub(crate) fn uniform(elements: usize, mass_matrix: MassMatrix, points: Vec<PointMass>) -> Beam {
        let xs = [0.0, 2.0];
        Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: 2.0,
            elements,
            stations_m: &xs,
            mass_per_length_kg_m: &[3.0, 3.0],
            ei_n_m2: &[1.0, 1.0],
            ga_n: None,
            point_masses: points,
            line_masses: vec![],
            mass_matrix,
            zones: vec![],
            joints: vec![],
            axial_load: None,
        })
    }

    /// Rigid-body mass and inertia seen through the mass matrix.
    fn rigid_mass(beam: &Beam) -> (f64, f64) {
        let [t, r] = beam.rigid_modes(0.0);
        let mut mt = vec![0.0; t.len()];
        beam.m.mul(&t, &mut mt);
        let mut mr = vec![0.0; r.len()];
        beam.m.mul(&r, &mut mr);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        (dot(&t, &mt), dot(&r, &mr))
    }

    #[test]
    fn mass_matrix_reproduces_rigid_mass_and_inertia() {
        // 6 kg rod of length 2 plus a 5 kg point with inertia 0.7 at x = 0.77: mass 11,
        // inertia about x = 0: 6 * 4/3 + 5 * 0.77^2 + 0.7.
        let p = vec![PointMass { x_m: 0.77, mass_kg: 5.0, inertia_kg_m2: 0.7 }];
        let (m, i) = rigid_mass(&uniform(10, MassMatrix::Consistent, p.clone()));
        assert!((m - 11.0).abs() < 1e-12);
        assert!((i - (8.0 + 5.0 * 0.77 * 0.77 + 0.7)).abs() < 1e-12, "{i}");
        let (m, _) = rigid_mass(&uniform(10, MassMatrix::Lumped, p));
        assert!((m - 11.0).abs() < 1e-12);
    }

    #[test]
    fn rigid_motions_have_no_strain_energy() {
        let beam = uniform(8, MassMatrix::Consistent, vec![]);
        for r in beam.rigid_modes(0.3) {
            let mut kr = vec![0.0; r.len()];
            beam.k.mul(&r, &mut kr);
            assert!(kr.iter().all(|v| v.abs() < 1e-9), "{kr:?}");
        }
    }

    #[test]
    fn partial_line_mass_is_exact() {
        // A 2 kg/m line mass over [0.35, 1.1] adds 1.5 kg at centre 0.725.
        let xs = [0.0, 2.0];
        let beam = Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: 2.0,
            elements: 4,
            stations_m: &xs,
            mass_per_length_kg_m: &[3.0, 3.0],
            ei_n_m2: &[1.0, 1.0],
            ga_n: None,
            point_masses: vec![],
            line_masses: vec![LineMass { x0_m: 0.35, x1_m: 1.1, kg_per_m: 2.0 }],
            mass_matrix: MassMatrix::Consistent,
            zones: vec![],
            joints: vec![],
            axial_load: None,
        });
        let [t, r] = beam.rigid_modes(0.0);
        let mut mt = vec![0.0; t.len()];
        beam.m.mul(&t, &mut mt);
        let total: f64 = t.iter().zip(&mt).map(|(a, b)| a * b).sum();
        let first: f64 = r.iter().zip(&mt).map(|(a, b)| a * b).sum();
        assert!((total - 7.5).abs() < 1e-12);
        assert!((first - (6.0 + 1.5 * 0.725)).abs() < 1e-12);
    }
}
