//! Lowest eigenpairs of the banded generalized symmetric problem `K x = lambda M x`.
//!
//! Shift-invert Lanczos (Ericsson & Ruhe 1980; the ARPACK "mode 3" idea): with a shift sigma
//! below the spectrum, the operator `(K - sigma M)^-1 M` is symmetric in the M inner product and
//! its largest eigenvalues `theta = 1/(lambda - sigma)` are the wanted lowest lambdas, which a
//! Krylov space finds in a few dozen steps. Each step is one banded Cholesky solve. Known
//! vectors (the beam's rigid motions) are deflated: the problem is restricted to their
//! M-orthogonal complement by a bordered solve, so the free-free singularity never reaches the
//! iteration, and a geometric stiffness that couples the rigid rotation to bending is restricted
//! exactly. Full reorthogonalization
//! (twice, "twice is enough") keeps the basis orthogonal. Each pair is checked by its true
//! residual in the operator, `|OP x - theta x|_M / theta`: this bounds the relative error of
//! `lambda - sigma` and so of the low eigenvalues, which a residual scaled by |K| cannot do (a
//! stiff beam's |K| is 10^8 times its lowest eigenvalue). Solves with the Cholesky factor are
//! backward stable, so the check holds however ill-conditioned the beam (an EI entered a
//! million times too large still solves). An unconverged space is enlarged, and a failure is
//! reported, never returned.
//!
//! Written here because no maintained Rust crate solves banded generalized eigenproblems
//! (nalgebra's `SymmetricEigen` is dense, O(n^3), and serves as the cross-check).

use crate::band::SymBand;

/// Eigenvalues (ascending) and M-orthonormal eigenvectors.
#[derive(Debug, Clone)]
pub struct EigenPairs {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    /// Worst relative operator residual of the returned pairs.
    pub residual: f64,
}

/// Why the solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum EigenFailure {
    /// `K - sigma M` had a non-positive pivot.
    NotPositiveDefinite {
        dof: usize,
        pivot: f64,
    },
    NotConverged {
        residual: f64,
    },
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(y: &mut [f64], s: f64, x: &[f64]) {
    for (a, b) in y.iter_mut().zip(x) {
        *a += s * b;
    }
}

/// M-orthonormalizes `basis` in place (modified Gram-Schmidt).
fn m_orthonormalize(m: &SymBand, basis: &mut [Vec<f64>]) {
    let mut mv = vec![0.0; m.n];
    for i in 0..basis.len() {
        let (done, rest) = basis.split_at_mut(i);
        let v = &mut rest[0];
        for u in done.iter() {
            m.mul(u, &mut mv);
            let c = dot(&mv, v);
            axpy(v, -c, u);
        }
        m.mul(v, &mut mv);
        let norm = dot(&mv, v).sqrt();
        v.iter_mut().for_each(|x| *x /= norm);
    }
}

/// The `count` lowest eigenpairs of `K x = lambda M x` in the M-orthogonal complement of
/// `deflate`. `sigma` must lie below the wanted eigenvalues (K - sigma M positive definite).
pub fn lowest(
    k: &SymBand,
    m: &SymBand,
    count: usize,
    mut deflate: Vec<Vec<f64>>,
    sigma: f64,
    tol: f64,
) -> Result<EigenPairs, EigenFailure> {
    let n = k.n;
    m_orthonormalize(m, &mut deflate);
    let m_times = |v: &[f64]| {
        let mut out = vec![0.0; n];
        m.mul(v, &mut out);
        out
    };
    // Each basis vector is kept with its product by M, so projections cost two dot products.
    let m_deflate: Vec<Vec<f64>> = deflate.iter().map(|u| m_times(u)).collect();
    let project = |w: &mut [f64], basis: &[Vec<f64>], m_basis: &[Vec<f64>]| {
        for (u, mu) in basis.iter().zip(m_basis) {
            let c = dot(mu, w);
            axpy(w, -c, u);
        }
    };
    let shifted = k.plus_scaled(-sigma, m);
    let chol = shifted.cholesky().map_err(|(dof, pivot)| EigenFailure::NotPositiveDefinite { dof, pivot })?;
    // The shift-invert operator of the problem restricted to the complement V of the deflated
    // vectors U: y in V with z^T (K - sigma M) y = z^T M x for every z in V, the bordered system
    // `(K - sigma M) y + M U c = M x, U^T M y = 0`. With Z = (K - sigma M)^-1 M U and
    // G = U^T M Z: y = y0 - Z G^-1 U^T M y0, y0 = (K - sigma M)^-1 M x. Where K U = 0 (a free
    // beam's rigid motions) this is y0's M-orthogonal projection; a geometric stiffness
    // couples the rotation to the bending, and then only the restriction is exact.
    let z: Vec<Vec<f64>> = m_deflate
        .iter()
        .map(|mu| {
            let mut w = mu.clone();
            chol.solve(&mut w);
            w
        })
        .collect();
    let g = nalgebra::DMatrix::from_fn(deflate.len(), deflate.len(), |i, j| dot(&m_deflate[i], &z[j]));
    let g_inv = g.clone().try_inverse().unwrap_or(g);
    let op = |x: &[f64]| {
        let mut w = m_times(x);
        chol.solve(&mut w);
        let u_m_y0 = nalgebra::DVector::from_iterator(deflate.len(), m_deflate.iter().map(|mu| dot(mu, &w)));
        let c = &g_inv * u_m_y0;
        for (zj, cj) in z.iter().zip(c.iter()) {
            axpy(&mut w, -cj, zj);
        }
        project(&mut w, &deflate, &m_deflate);
        w
    };
    let room = n - deflate.len();
    let mut steps = (count + count / 2 + 12).min(room);
    loop {
        // Deterministic, generic start vector.
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut q0: Vec<f64> = (0..n)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        project(&mut q0, &deflate, &m_deflate);
        let norm = dot(&m_times(&q0), &q0).sqrt();
        q0.iter_mut().for_each(|x| *x /= norm);
        let mut mq = vec![m_times(&q0)];
        let mut q: Vec<Vec<f64>> = vec![q0];
        let mut alpha = Vec::with_capacity(steps);
        let mut beta: Vec<f64> = Vec::with_capacity(steps);
        for j in 0..steps {
            let mut w = op(&q[j]);
            let a = dot(&mq[j], &w);
            alpha.push(a);
            for _ in 0..2 {
                project(&mut w, &q, &mq);
            }
            let mw = m_times(&w);
            let b = dot(&mw, &w).max(0.0).sqrt();
            if j + 1 == steps || b <= 1e-14 * a.abs() {
                break;
            }
            beta.push(b);
            w.iter_mut().for_each(|x| *x /= b);
            mq.push(mw.into_iter().map(|x| x / b).collect());
            q.push(w);
        }
        let size = alpha.len();
        let t = nalgebra::DMatrix::from_fn(size, size, |i, j| match i.abs_diff(j) {
            0 => alpha[i],
            1 => beta[i.min(j)],
            _ => 0.0,
        });
        let eig = nalgebra::SymmetricEigen::new(t);
        let mut order: Vec<usize> = (0..size).filter(|&i| eig.eigenvalues[i] > 0.0).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        order.truncate(count);
        let mut values = Vec::with_capacity(count);
        let mut vectors = Vec::with_capacity(count);
        let mut worst: f64 = 0.0;
        for &i in &order {
            let theta = eig.eigenvalues[i];
            let mut x = vec![0.0; n];
            for (j, qj) in q.iter().enumerate().take(size) {
                axpy(&mut x, eig.eigenvectors[(j, i)], qj);
            }
            let norm = dot(&m_times(&x), &x).sqrt();
            x.iter_mut().for_each(|v| *v /= norm);
            // True residual of the operator, relative: |OP x - theta x|_M / theta.
            let mut r = op(&x);
            axpy(&mut r, -theta, &x);
            worst = worst.max(dot(&m_times(&r), &r).max(0.0).sqrt() / theta);
            values.push(sigma + 1.0 / theta);
            vectors.push(x);
        }
        if values.len() == count && worst <= tol {
            return Ok(EigenPairs { values, vectors, residual: worst });
        }
        if steps >= room {
            return Err(EigenFailure::NotConverged { residual: worst });
        }
        steps = (2 * steps).min(room);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_dense_generalized_solve() {
        // Random-ish SPD banded pair, no deflation.
        let n = 40;
        let (mut k, mut m) = (SymBand::zeros(n, 3), SymBand::zeros(n, 3));
        for i in 0..n {
            k.add(i, i, 4.0 + (i as f64 * 0.37).sin());
            m.add(i, i, 2.0 + (i as f64 * 0.11).cos());
            for d in 1..=3 {
                if i + d < n {
                    k.add(i + d, i, -0.3 / d as f64);
                    m.add(i + d, i, 0.1 / d as f64);
                }
            }
        }
        let got = lowest(&k, &m, 6, vec![], 0.0, 1e-10).unwrap();
        // Dense reference: L^-1 K L^-T.
        let l = m.to_dense().cholesky().unwrap();
        let li = l.l().try_inverse().unwrap();
        let a = &li * k.to_dense() * li.transpose();
        let mut dense: Vec<f64> = nalgebra::SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
        dense.sort_by(f64::total_cmp);
        for (g, d) in got.values.iter().zip(&dense) {
            assert!((g - d).abs() < 1e-10 * d.abs(), "{g} vs {d}");
        }
    }
}
