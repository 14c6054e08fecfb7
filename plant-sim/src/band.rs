//! Symmetric banded matrices and their Cholesky factor.
//!
//! A beam with two degrees of freedom per node couples only neighbouring nodes, so its stiffness
//! and mass matrices have half-bandwidth 3. Storing and factoring the band costs O(n kd^2)
//! instead of O(n^3), which is what makes a modal analysis at a hundred flight times cheap.
//! No maintained pure-Rust crate offers a banded symmetric factorization (nalgebra and faer are
//! dense or general-sparse), so this small LAPACK-`pbtrf`-style routine is written here.

/// Lower band of a symmetric matrix: `a[j * (kd + 1) + d] = A[j + d][j]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SymBand {
    pub n: usize,
    pub kd: usize,
    data: Vec<f64>,
}

impl SymBand {
    pub fn zeros(n: usize, kd: usize) -> Self {
        Self { n, kd, data: vec![0.0; n * (kd + 1)] }
    }

    fn idx(&self, i: usize, j: usize) -> usize {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        debug_assert!(r - c <= self.kd, "entry ({i}, {j}) outside the band");
        c * (self.kd + 1) + (r - c)
    }

    /// `A[i][j]` (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i.abs_diff(j) > self.kd { 0.0 } else { self.data[self.idx(i, j)] }
    }

    /// Adds `v` to `A[i][j]` (and so to `A[j][i]`); i and j must be inside the band.
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// `self + s * other` for matrices of the same shape.
    pub fn plus_scaled(&self, s: f64, other: &Self) -> Self {
        let data = self.data.iter().zip(&other.data).map(|(a, b)| a + s * b).collect();
        Self { n: self.n, kd: self.kd, data }
    }

    /// `y = A x`.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        let w = self.kd + 1;
        for j in 0..self.n {
            let col = &self.data[j * w..(j + 1) * w];
            y[j] += col[0] * x[j];
            for d in 1..w.min(self.n - j) {
                y[j + d] += col[d] * x[j];
                y[j] += col[d] * x[j + d];
            }
        }
    }

    /// Dense copy (for the reference dense eigen-solve and tests).
    pub fn to_dense(&self) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_fn(self.n, self.n, |i, j| self.get(i, j))
    }

    /// Cholesky factor `A = L L^T`; `Err((dof, pivot))` if A is not positive definite.
    pub fn cholesky(&self) -> Result<BandCholesky, (usize, f64)> {
        let (n, kd, w) = (self.n, self.kd, self.kd + 1);
        let mut l = self.data.clone();
        for j in 0..n {
            let k0 = j.saturating_sub(kd);
            let mut d = l[j * w];
            for k in k0..j {
                let ljk = l[k * w + (j - k)];
                d -= ljk * ljk;
            }
            if d <= 0.0 || !d.is_finite() {
                return Err((j, d));
            }
            let d = d.sqrt();
            l[j * w] = d;
            for i in j + 1..(j + w).min(n) {
                let mut s = l[j * w + (i - j)];
                for k in i.saturating_sub(kd)..j {
                    s -= l[k * w + (i - k)] * l[k * w + (j - k)];
                }
                l[j * w + (i - j)] = s / d;
            }
        }
        Ok(BandCholesky { n, kd, l })
    }
}

/// Lower-triangular banded Cholesky factor.
#[derive(Debug, Clone)]
pub struct BandCholesky {
    n: usize,
    kd: usize,
    l: Vec<f64>,
}

impl BandCholesky {
    /// Solves `A x = b` in place.
    pub fn solve(&self, x: &mut [f64]) {
        let w = self.kd + 1;
        for j in 0..self.n {
            x[j] /= self.l[j * w];
            let xj = x[j];
            for d in 1..w.min(self.n - j) {
                x[j + d] -= self.l[j * w + d] * xj;
            }
        }
        self.solve_transposed(x);
    }

    /// `L[i][j]` (zero above the diagonal and outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i < j || i - j > self.kd { 0.0 } else { self.l[j * (self.kd + 1) + (i - j)] }
    }

    /// Solves `L^T x = b` in place.
    pub fn solve_transposed(&self, x: &mut [f64]) {
        let w = self.kd + 1;
        for j in (0..self.n).rev() {
            let mut s = x[j];
            for d in 1..w.min(self.n - j) {
                s -= self.l[j * w + d] * x[j + d];
            }
            x[j] = s / self.l[j * w];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_solves_like_dense() {
        // A tridiagonal-plus SPD matrix with half-bandwidth 2.
        let n = 7;
        let mut a = SymBand::zeros(n, 2);
        for i in 0..n {
            a.add(i, i, 6.0 + i as f64);
            if i + 1 < n {
                a.add(i + 1, i, -1.5);
            }
            if i + 2 < n {
                a.add(i + 2, i, 0.5);
            }
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let mut x = b.clone();
        a.cholesky().unwrap().solve(&mut x);
        let mut ax = vec![0.0; n];
        a.mul(&x, &mut ax);
        for (p, q) in ax.iter().zip(&b) {
            assert!((p - q).abs() < 1e-12);
        }
        let dense = a.to_dense().lu().solve(&nalgebra::DVector::from_vec(b)).unwrap();
        for (p, q) in x.iter().zip(dense.iter()) {
            assert!((p - q).abs() < 1e-12);
        }
    }

    #[test]
    fn refuses_indefinite() {
        let mut a = SymBand::zeros(2, 1);
        a.add(0, 0, 1.0);
        a.add(1, 0, 2.0);
        a.add(1, 1, 1.0);
        assert_eq!(a.cholesky().unwrap_err().0, 1);
    }
}
