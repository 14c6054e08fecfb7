//! Frequency response through the Hessenberg form, O(n^2) per frequency.
//!
//! `A = Q H Q^T` with H upper Hessenberg (orthogonal similarity, backward stable), so
//! `G(s) = (C Q) (s I - H)^-1 (Q^T B) + D`. Each evaluation eliminates the single subdiagonal of
//! `s I - H` with partial pivoting between neighbouring rows, then back-substitutes: no dense
//! solve per frequency, and rigid-body (defective) modes need no special case because no
//! eigenvectors are used. Continuous models are evaluated at `s = j omega`, discrete ones at
//! `z = exp(j omega dt)`. A point on a pole is reported, not returned as a huge number.

use super::{Lti, LtiError};
use nalgebra::{Complex, DMatrix};

/// Evaluates G at many points of one model.
#[derive(Debug, Clone)]
pub struct Evaluator {
    h: DMatrix<f64>,
    bq: DMatrix<f64>,
    cq: DMatrix<f64>,
    d: DMatrix<f64>,
    pub dt: Option<f64>,
    scale: f64,
    work: Vec<Complex<f64>>,
    rhs: Vec<Complex<f64>>,
}

impl Evaluator {
    pub fn new(sys: &Lti) -> Self {
        let n = sys.order();
        let (h, q) = if n > 0 {
            let hess = nalgebra::linalg::Hessenberg::new(sys.a.clone());
            let (q, h) = hess.unpack();
            (h, q)
        } else {
            (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0))
        };
        let bq = q.transpose() * &sys.b;
        let cq = &sys.c * &q;
        let scale = h.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1.0);
        let m = sys.b.ncols();
        Self {
            h,
            bq,
            cq,
            d: sys.d.clone(),
            dt: sys.dt,
            scale,
            work: vec![Complex::new(0.0, 0.0); n * n],
            rhs: vec![Complex::new(0.0, 0.0); n * m],
        }
    }

    /// The complex variable for angular frequency omega.
    pub fn point(&self, omega_rad_s: f64) -> Complex<f64> {
        match self.dt {
            None => Complex::new(0.0, omega_rad_s),
            Some(dt) => Complex::from_polar(1.0, omega_rad_s * dt),
        }
    }

    /// G(s) as a p x m complex matrix.
    pub fn at(&mut self, s: Complex<f64>) -> Result<DMatrix<Complex<f64>>, LtiError> {
        let n = self.h.nrows();
        let m = self.bq.ncols();
        let p = self.cq.nrows();
        let w = &mut self.work;
        for i in 0..n {
            for j in 0..n {
                let v = if j + 1 < i { 0.0 } else { -self.h[(i, j)] };
                w[i * n + j] = Complex::new(v, 0.0);
            }
            w[i * n + i] += s;
        }
        let r = &mut self.rhs;
        for i in 0..n {
            for k in 0..m {
                r[i * m + k] = Complex::new(self.bq[(i, k)], 0.0);
            }
        }
        let tiny = 1e-14 * (self.scale + s.norm());
        // Eliminate the subdiagonal: rows k and k+1 only.
        for k in 0..n.saturating_sub(1) {
            if w[(k + 1) * n + k].norm() > w[k * n + k].norm() {
                for j in k..n {
                    w.swap(k * n + j, (k + 1) * n + j);
                }
                for c in 0..m {
                    r.swap(k * m + c, (k + 1) * m + c);
                }
            }
            let pivot = w[k * n + k];
            if pivot.norm() <= tiny {
                return Err(LtiError::OnPole(format!("s = {s}")));
            }
            let f = w[(k + 1) * n + k] / pivot;
            if f != Complex::new(0.0, 0.0) {
                for j in k..n {
                    let v = w[k * n + j];
                    w[(k + 1) * n + j] -= f * v;
                }
                for c in 0..m {
                    let v = r[k * m + c];
                    r[(k + 1) * m + c] -= f * v;
                }
            }
        }
        if n > 0 && w[(n - 1) * n + n - 1].norm() <= tiny {
            return Err(LtiError::OnPole(format!("s = {s}")));
        }
        // Back substitution.
        for i in (0..n).rev() {
            for c in 0..m {
                let mut acc = r[i * m + c];
                for j in i + 1..n {
                    acc -= w[i * n + j] * r[j * m + c];
                }
                r[i * m + c] = acc / w[i * n + i];
            }
        }
        Ok(DMatrix::from_fn(p, m, |i, k| {
            let mut acc = Complex::new(self.d[(i, k)], 0.0);
            for j in 0..n {
                acc += r[j * m + k] * self.cq[(i, j)];
            }
            acc
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss(a: &[&[f64]], b: &[&[f64]], c: &[&[f64]]) -> Lti {
        let m = |x: &[&[f64]]| DMatrix::from_fn(x.len(), x[0].len(), |i, j| x[i][j]);
        let (a, b, c) = (m(a), m(b), m(c));
        let d = DMatrix::zeros(c.nrows(), b.ncols());
        Lti {
            states: vec![String::new(); a.nrows()],
            inputs: vec![String::new(); b.ncols()],
            outputs: vec![String::new(); c.nrows()],
            a,
            b,
            c,
            d,
            dt: None,
        }
    }

    #[test]
    fn slicot_tb05ad_example() {
        // SLICOT TB05AD example: G at s = 0.5 j, outputs [re, im].
        let sys = ss(
            &[&[1.0, 2.0, 0.0], &[4.0, -1.0, 0.0], &[0.0, 0.0, 1.0]],
            &[&[1.0], &[0.0], &[1.0]],
            &[&[1.0, 0.0, -1.0], &[0.0, 0.0, 1.0]],
        );
        let g = Evaluator::new(&sys).at(Complex::new(0.0, 0.5)).unwrap();
        let want = [(0.691891891892, 0.345945945946), (-0.8, -0.4)];
        for (i, (re, im)) in want.iter().enumerate() {
            assert!((g[(i, 0)].re - re).abs() < 5e-13 && (g[(i, 0)].im - im).abs() < 5e-13, "{}", g[(i, 0)]);
        }
    }

    #[test]
    fn second_order_example() {
        // slycot example: 100 / (s^2 + 20.1 s + 100) at omega = 11 and 15.
        let sys = ss(&[&[0.0, 1.0], &[-100.0, -20.1]], &[&[0.0], &[100.0]], &[&[1.0, 0.0]]);
        let mut e = Evaluator::new(&sys);
        for (w, re, im) in
            [(11.0, -0.042573714866802, -0.448240397954759), (15.0, -0.117340868181616, -0.283026174054057)]
        {
            let g = e.at(e.point(w)).unwrap()[(0, 0)];
            assert!((g.re - re).abs() < 1e-14 && (g.im - im).abs() < 1e-14, "{g}");
        }
    }

    #[test]
    fn a_point_on_a_pole_is_an_error() {
        let sys = ss(&[&[0.0, 1.0], &[0.0, 0.0]], &[&[0.0], &[1.0]], &[&[1.0, 0.0]]);
        assert!(matches!(Evaluator::new(&sys).at(Complex::new(0.0, 0.0)), Err(LtiError::OnPole(_))));
    }
}
