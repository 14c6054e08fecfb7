//! Bending moments at chosen stations by force summation, the method of launch-vehicle loads
//! analysis (the mode-acceleration method): at a cut, the moment of the inertia forces of the
//! part of the body forward of it, less that of every force acting on that part,
//!
//! `M(s) = r_s^T M_fwd a - sum_fwd [F_i (x_i - s) + F_x,i w_i + M_i]`,
//!
//! the internal moment in the sign of `EI w''`, with M_fwd the mass matrix of the beam elements forward of the cut (structure, point masses,
//! engines, non-sloshing liquid: the body), r_s the rigid rotation about the cut (w = x - s,
//! theta = 1), and `a` the body's lateral acceleration field less gravity: the specific force at
//! the centre of mass, the angular acceleration about it and the modes' accelerations (the
//! dynamics' own, `eta''`). Unlike the mode-displacement moment `EI w''`, which needs many modes
//! to carry the quasi-static load, it is exact for the rigid part with any number of modes.
//!
//! The forces are those of the dynamics: the strips' normal force (the dynamics' strip sums,
//! restricted to the strips forward of the cut and weighted by their arm: `AeroSums::cuts`), the
//! slosh hinge forces, the vortex loads and any engine forward of the cut (thrust, its axial part
//! at the gimbal's bending deflection, and the engine's reaction). The cut sits at the beam node
//! nearest the station (nodes are the structure's length over its `elements` apart). Moments are
//! about the undeformed axis; the distributed axial inertia and drag at their deflections are
//! second order and left out (over the whole body the inertia term vanishes, by the mean axes).
//! At a cut aft of the whole body every load and inertia force is forward of it and M(s) is the
//! rigid-body moment equation, zero: the tests' check on the sign of every applied load. The
//! modes' own inertia, which sums to zero there, is checked against `EI w''` of a freely
//! vibrating mode. On the pad the pad's
//! reactions are not modelled, so moments start at lift-off.

use crate::aero::Strip;
use crate::beam::Beam;
use crate::coefficients::Sample;
use crate::dynamics::{Dynamics, MAX_PENDULUMS, Outputs, StepInputs, hinge_force};
use crate::modes::Mode;

/// Per cut in `Sample::cuts`: the cut's station, then the forward part's `r_s^T M_fwd` times the
/// translation, the rotation about the nose and each mode.
pub fn cut_stride(modes: usize) -> usize {
    3 + modes
}

/// Per cut in `AeroSums::cuts`: the forward strips' `sum c (x - s)`, `sum c x (x - s)`, then
/// `sum c phi_k (x - s)` and `sum c phi'_k (x - s)` per mode.
pub fn aero_cut_stride(modes: usize) -> usize {
    2 + 2 * modes
}

/// The inertia sums of every cut (layout `cut_stride`), at the beam nodes nearest `stations_m`.
pub fn inertia_sums(beam: &Beam, modes: &[Mode], stations_m: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(stations_m.len() * cut_stride(modes.len()));
    let [translation, about_nose] = beam.rigid_modes(0.0);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for &s in stations_m {
        let node = beam.nearest_node(s);
        let g = beam.forward_rotation_mass(node);
        out.extend([beam.nodes_m[node], dot(&g, &translation), dot(&g, &about_nose)]);
        out.extend(modes.iter().map(|m| dot(&g, &m.dofs)));
    }
    out
}

/// The arm-weighted strip sums of every cut (layout `aero_cut_stride`); `cuts` from
/// `inertia_sums`, `at_strips[i].1` the modes' (value, slope) at strip i.
pub fn aero_sums(cuts: &[f64], modes: usize, strips: &[Strip], at_strips: &[(f64, Vec<(f64, f64)>)]) -> Vec<f64> {
    let mut out = Vec::with_capacity(cuts.len() / cut_stride(modes) * aero_cut_stride(modes));
    for cut in cuts.chunks(cut_stride(modes)) {
        let s = cut[0];
        let mut sums = vec![0.0; aero_cut_stride(modes)];
        for (strip, (_, values)) in strips.iter().zip(at_strips).filter(|(strip, _)| strip.x_center_m < s) {
            let (c, x) = (strip.cn_alpha_dx, strip.x_center_m);
            let arm = x - s;
            sums[0] += c * arm;
            sums[1] += c * x * arm;
            for (k, &(p, d)) in values.iter().enumerate() {
                sums[2 + k] += c * p * arm;
                sums[2 + modes + k] += c * d * arm;
            }
        }
        out.extend(sums);
    }
    out
}

/// The bending moment at every cut, [pitch plane, yaw plane] N m, into `moments` (one per cut),
/// at the state `x` with its derivative `dx` and side outputs `out` (module doc for the signs:
/// each plane's moment is the virtual work of the forward part's loads in a rotation about the
/// cut that bends it in that plane).
pub fn bending_moments(
    d: &Dynamics,
    c: &Sample,
    u: &StepInputs,
    x: &[f64],
    dx: &[f64],
    out: &Outputs,
    moments: &mut [[f64; 2]],
) {
    let (l, co) = (d.layout, d.coefficients);
    let n = l.modes;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let eta = [&x[l.eta(0)..l.eta(0) + n], &x[l.eta(1)..l.eta(1) + n]];
    let eta_dot = [&x[l.eta_dot(0)..l.eta_dot(0) + n], &x[l.eta_dot(1)..l.eta_dot(1) + n]];
    let eta_ddot = [&dx[l.eta_dot(0)..l.eta_dot(0) + n], &dx[l.eta_dot(1)..l.eta_dot(1) + n]];
    let (f, wd, w) = (out.specific_force, out.angular_accel, (x[10], x[11], x[12]));
    // The lateral acceleration field per plane: translation, slope of the linear part (the
    // angular acceleration and the centripetal term, about the centre of mass), modes.
    let translation = [f.z, f.y];
    let rotation = [wd.y - w.0 * w.2, -(wd.z + w.0 * w.1)];
    // The hinge forces, once for every cut.
    let g_star = f.x.max(0.0);
    let mut hinges = [(0.0, [0.0; 2]); MAX_PENDULUMS];
    let slosh = &x[l.slosh(0)..l.slosh(l.pendulums)];
    for ((p, y), h) in c.pendulums.iter().zip(slosh.chunks_exact(4)).zip(&mut hinges) {
        if p.mass_kg > 0.0 {
            *h = (p.hinge_station_m, hinge_force(p, g_star, y));
        }
    }
    let hinges = &hinges[..l.pendulums];
    let station = |i: usize| c.cuts[i * cut_stride(n)];
    for (i, m) in moments.iter_mut().enumerate() {
        let cut = &c.cuts[i * cut_stride(n)..(i + 1) * cut_stride(n)];
        let (s, a0, a_nose, a_modes) = (cut[0], cut[1], cut[2], &cut[3..]);
        for (plane, moment) in m.iter_mut().enumerate() {
            let inertia = translation[plane] * a0
                + rotation[plane] * (a_nose - c.cg_station_m * a0)
                + dot(a_modes, eta_ddot[plane]);
            let mut applied = 0.0;
            if let Some(field) = out.aero {
                let b = &u.aero.cuts[i * aero_cut_stride(n)..(i + 1) * aero_cut_stride(n)];
                let (b0, bx, bp, bd) = (b[0], b[1], &b[2..2 + n], &b[2 + n..]);
                let sum = field.incidence[plane] * b0
                    + field.incidence_per_xi_m[plane] * (c.cg_station_m * b0 - bx)
                    + dot(bp, eta_dot[plane]) * field.inv_airspeed_s_m
                    + dot(bd, eta[plane]);
                applied -= field.qs_n * sum;
            }
            for (x_h, force) in hinges.iter().filter(|(x_h, _)| *x_h < s) {
                applied += force[plane] * (x_h - s);
            }
            for (k, force) in u.vortex_force_n.iter().enumerate() {
                let x_v = co.vortex_stations_m[k];
                if x_v < s {
                    applied += force[plane] * (x_v - s);
                }
            }
            *moment = inertia - applied;
        }
    }
    // Engines forward of a cut (an upper stage's, for a cut in the stage below): each engine's
    // load computed once.
    for (e, eng) in d.engines.iter().enumerate() {
        let x_g = eng.gimbal_station_m;
        if d.engine_at_rest(e, u, x) || !(0..moments.len()).any(|i| x_g < station(i)) {
            continue;
        }
        let load = d.engine_load(c, e, u.thrust_n[e], x, dx);
        for (i, m) in moments.iter_mut().enumerate().filter(|(i, _)| x_g < station(*i)) {
            let lateral = [load.force.z, load.force.y];
            let about = [load.moment.y, -load.moment.z];
            for plane in 0..2 {
                m[plane] -=
                    lateral[plane] * (x_g - station(i)) + load.force.x * load.deflection_m[plane] + about[plane];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::spec::MassMatrix;

    /// A free-free uniform beam pushed sideways at its aft end by F accelerates rigidly; the
    /// moment at s from the free nose is `F s^2 (L - s) / L^2` (statics of the inertia load,
    /// largest `4 F L / 27` at s = 2L/3). The consistent mass matrix integrates the linear
    /// acceleration field exactly, so the cut sums give it to rounding at every node.
    #[test]
    fn a_rigid_uniform_beam_pushed_at_its_end_bends_as_statics_says() {
        // The beam module's uniform test beam: 2 m, 3 kg/m.
        let (length_m, mass_per_m, force_n) = (2.0, 3.0, 10.0);
        let beam = crate::beam::tests::uniform(12, MassMatrix::Consistent, vec![]);
        let mass = mass_per_m * length_m;
        let (x_cg, inertia) = (length_m / 2.0, mass * length_m * length_m / 12.0);
        // Translation F / m; rotation (F L / 2) / I, the aft end accelerating most.
        let (translation, rotation) = (force_n / mass, force_n * (length_m - x_cg) / inertia);
        let stations: Vec<f64> = beam.nodes_m.clone();
        let cuts = inertia_sums(&beam, &[], &stations);
        let mut largest: f64 = 0.0;
        for cut in cuts.chunks(cut_stride(0)) {
            let (s, a0, a_nose) = (cut[0], cut[1], cut[2]);
            let moment = translation * a0 + rotation * (a_nose - x_cg * a0);
            let expected = force_n * s * s * (length_m - s) / (length_m * length_m);
            assert!((moment - expected).abs() < 1e-12 * force_n * length_m, "s {s}: {moment} vs {expected}");
            largest = largest.max(moment.abs());
        }
        // Node 8 of 12 is at 2L/3.
        assert!((largest - 4.0 * force_n * length_m / 27.0).abs() < 1e-12 * force_n * length_m);
    }

    /// The arm-weighted strip sums are the plain sums over the strips forward of the cut.
    #[test]
    fn cut_strip_sums_weight_only_the_forward_strips() {
        let strips: Vec<Strip> = (0..4)
            .map(|i| {
                let x = f64::from(i);
                Strip { x_fore_m: x, x_aft_m: x + 1.0, x_center_m: x + 0.5, cn_alpha_dx: 1.0 + x }
            })
            .collect();
        let at_strips: Vec<(f64, Vec<(f64, f64)>)> = strips.iter().map(|s| (s.x_center_m, vec![(2.0, 0.5)])).collect();
        // A cut at 2 m: strips at 0.5 m (c 1) and 1.5 m (c 2).
        let cut = [2.0, 0.0, 0.0, 0.0];
        let b = aero_sums(&cut, 1, &strips, &at_strips);
        let expected = [1.0 * -1.5 + 2.0 * -0.5, 0.5 * -1.5 + 2.0 * 1.5 * -0.5, 2.0 * -2.5, 0.5 * -2.5];
        for (got, want) in b.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
    }
}
