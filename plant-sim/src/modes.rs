//! Free-free bending modes of the beam, their normalization, sign and tracking over flight time.
//!
//! The generalized symmetric eigenproblem `K phi = omega^2 M phi` is solved for its lowest
//! flexible pairs by banded shift-invert Lanczos with the two rigid motions (translation and
//! rotation, which have zero eigenvalue) deflated (`eigen`). Each mode is scaled to unit
//! generalized mass, `phi^T M phi = 1 kg`.
//!
//! Sign convention: a mode's translation at the aft end of the beam (the gimbal end) is positive;
//! where that end is within 1e-3 of the mode's peak the largest translation is made positive.
//! Over flight time the convention is applied at the first time only: later times take the sign
//! and order that match the previous time best by the modal assurance criterion
//! `MAC(a, b) = (a.b)^2 / ((a.a)(b.b))` on the translations at common stations, so that mode k
//! at 60 s is the same physical mode as mode k at 61 s even where frequencies cross.

use crate::beam::Beam;
use crate::eigen;
use crate::error::ModelError;

/// One flexible mode at one flight time.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    pub omega_rad_s: f64,
    /// DOF vector (w, theta per node), unit generalized mass.
    pub dofs: Vec<f64>,
}

impl Mode {
    pub fn freq_hz(&self) -> f64 {
        self.omega_rad_s / std::f64::consts::TAU
    }
}

/// The flexible modes of one beam.
#[derive(Debug, Clone)]
pub struct ModeSet {
    pub beam: Beam,
    pub modes: Vec<Mode>,
    /// Worst relative eigen-residual.
    pub residual: f64,
}

/// Relative operator residual accepted from the eigen-solver (see `eigen`): the relative
/// error of each eigenvalue is of this order or smaller.
const RESIDUAL_TOL: f64 = 1e-10;

/// The `count` lowest flexible modes, ordered by frequency and signed by the convention.
/// `time_s` only labels errors.
pub fn solve(beam: Beam, count: usize, time_s: f64) -> Result<ModeSet, ModelError> {
    let n = beam.k.n;
    if count + 2 > n {
        return Err(ModelError::TooManyModes { requested: count, available: n - 2 });
    }
    let x_mid = 0.5 * (beam.nodes_m[0] + beam.nodes_m[beam.nodes_m.len() - 1]);
    let rigid = beam.rigid_modes(x_mid).to_vec();
    let sigma = -0.5 * rayleigh_estimate(&beam, &rigid);
    let pairs = eigen::lowest(&beam.k, &beam.m, count, rigid, sigma, RESIDUAL_TOL).map_err(|f| match f {
        eigen::EigenFailure::NotPositiveDefinite { dof, pivot } => ModelError::NotPositiveDefinite { dof, pivot },
        eigen::EigenFailure::NotConverged { residual } => ModelError::EigenNotConverged { time_s, residual },
    })?;
    let modes = pairs
        .values
        .iter()
        .zip(pairs.vectors)
        .map(|(&lambda, mut dofs)| {
            if convention_sign(&dofs) < 0.0 {
                dofs.iter_mut().for_each(|v| *v = -*v);
            }
            Mode { omega_rad_s: lambda.max(0.0).sqrt(), dofs }
        })
        .collect();
    Ok(ModeSet { beam, modes, residual: pairs.residual })
}

/// Rayleigh quotient of a parabolic bending shape, an upper bound of the first flexible
/// eigenvalue, used to place the shift just below the spectrum.
fn rayleigh_estimate(beam: &Beam, rigid: &[Vec<f64>]) -> f64 {
    let x0 = beam.nodes_m[0];
    let len = beam.nodes_m[beam.nodes_m.len() - 1] - x0;
    let mut w: Vec<f64> = beam
        .nodes_m
        .iter()
        .flat_map(|x| {
            let s = (x - x0) / len - 0.5;
            [s * s, 2.0 * s / len]
        })
        .collect();
    let mut mv = vec![0.0; w.len()];
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for r in rigid {
        beam.m.mul(r, &mut mv);
        let c = dot(&mv, &w) / dot(&mv, r);
        w.iter_mut().zip(r).for_each(|(a, b)| *a -= c * b);
    }
    let mut kv = vec![0.0; w.len()];
    beam.k.mul(&w, &mut kv);
    beam.m.mul(&w, &mut mv);
    dot(&kv, &w) / dot(&mv, &w)
}

/// +1 or -1: the sign that makes the mode follow the convention.
fn convention_sign(dofs: &[f64]) -> f64 {
    let translations = dofs.iter().step_by(2);
    let peak = translations.clone().fold(0.0_f64, |a, &b| if b.abs() > a.abs() { b } else { a });
    let aft = dofs[dofs.len() - 2];
    let reference = if aft.abs() >= 1e-3 * peak.abs() { aft } else { peak };
    if reference < 0.0 { -1.0 } else { 1.0 }
}

/// Translations of every mode of a set at the given stations.
fn translations(set: &ModeSet, stations: &[f64]) -> Vec<Vec<f64>> {
    set.modes.iter().map(|m| stations.iter().map(|&x| set.beam.interpolate(&m.dofs, x).0).collect()).collect()
}

/// Modal assurance criterion of two vectors.
pub fn mac(a: &[f64], b: &[f64]) -> f64 {
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let ab = dot(a, b);
    ab * ab / (dot(a, a) * dot(b, b))
}

/// Stations where two sets are compared: evenly spaced over the common extent.
fn common_stations(a: &ModeSet, b: &ModeSet) -> Vec<f64> {
    let lo = a.beam.nodes_m[0].max(b.beam.nodes_m[0]);
    let hi = a.beam.nodes_m[a.beam.nodes_m.len() - 1].min(b.beam.nodes_m[b.beam.nodes_m.len() - 1]);
    (0..=100).map(|i| lo + (hi - lo) * i as f64 / 100.0).collect()
}

/// Reorders and re-signs `next` to follow `prev`: each of the first `keep` modes of `prev`
/// takes the unused mode of `next` with the highest MAC (pairs taken best first). Returns the
/// tracked set holding `keep` modes and the MAC of each with its predecessor.
pub fn track(prev: &ModeSet, mut next: ModeSet, keep: usize) -> (ModeSet, Vec<f64>) {
    let stations = common_stations(prev, &next);
    let a = translations(prev, &stations);
    let b = translations(&next, &stations);
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, ai) in a.iter().enumerate().take(keep) {
        for (j, bj) in b.iter().enumerate() {
            pairs.push((mac(ai, bj), i, j));
        }
    }
    pairs.sort_by(|p, q| q.0.total_cmp(&p.0));
    let mut chosen: Vec<Option<(usize, f64)>> = vec![None; keep];
    let mut used = vec![false; b.len()];
    for (value, i, j) in pairs {
        if chosen[i].is_none() && !used[j] {
            chosen[i] = Some((j, value));
            used[j] = true;
        }
    }
    let mut macs = Vec::with_capacity(keep);
    let mut modes = Vec::with_capacity(keep);
    let mut pool: Vec<Option<Mode>> = next.modes.drain(..).map(Some).collect();
    for (i, c) in chosen.iter().enumerate() {
        let Some((j, value)) = *c else { continue };
        let Some(mut mode) = pool[j].take() else {
            continue;
        };
        let same_sign: f64 = a[i].iter().zip(&b[j]).map(|(p, q)| p * q).sum();
        if same_sign < 0.0 {
            mode.dofs.iter_mut().for_each(|v| *v = -*v);
        }
        macs.push(value);
        modes.push(mode);
    }
    next.modes = modes;
    (next, macs)
}

/// Reference solution by a dense symmetric eigen-solve of `L^-1 K L^-T` (M = L L^T), O(n^3):
/// the independent check of the banded solver and the baseline of its benchmark. Returns the
/// `count` lowest flexible angular frequencies (`None` if M is not positive definite).
pub fn dense_frequencies(beam: &Beam, count: usize) -> Option<Vec<f64>> {
    let l_inv = beam.m.to_dense().cholesky()?.l().try_inverse()?;
    let a = &l_inv * beam.k.to_dense() * l_inv.transpose();
    let mut values: Vec<f64> = nalgebra::SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
    values.sort_by(f64::total_cmp);
    Some(values.iter().skip(2).take(count).map(|v| v.max(0.0).sqrt()).collect())
}
