//! Classical fourth-order Runge-Kutta with preallocated stages.
//!
//! The step is fixed and given by the caller (an integer number of microseconds in the
//! simulation); no stage allocates, so a step costs four derivative evaluations and a few vector
//! updates.

/// RK4 work buffers for a state of fixed length.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k: [Vec<f64>; 4],
    tmp: Vec<f64>,
}

impl Rk4 {
    pub fn new(len: usize) -> Self {
        Self { k: std::array::from_fn(|_| vec![0.0; len]), tmp: vec![0.0; len] }
    }

    /// Advances `x` by `h` with the derivative `f(x, dx)`.
    pub fn step(&mut self, x: &mut [f64], h: f64, mut f: impl FnMut(&[f64], &mut [f64])) {
        let [k1, k2, k3, k4] = &mut self.k;
        f(x, k1);
        for ((t, xi), k) in self.tmp.iter_mut().zip(x.iter()).zip(k1.iter()) {
            *t = xi + 0.5 * h * k;
        }
        f(&self.tmp, k2);
        for ((t, xi), k) in self.tmp.iter_mut().zip(x.iter()).zip(k2.iter()) {
            *t = xi + 0.5 * h * k;
        }
        f(&self.tmp, k3);
        for ((t, xi), k) in self.tmp.iter_mut().zip(x.iter()).zip(k3.iter()) {
            *t = xi + h * k;
        }
        f(&self.tmp, k4);
        let sixth = h / 6.0;
        for ((((xi, a), b), c), d) in x.iter_mut().zip(k1.iter()).zip(k2.iter()).zip(k3.iter()).zip(k4.iter()) {
            *xi += sixth * (a + 2.0 * b + 2.0 * c + d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Rk4;

    #[test]
    fn harmonic_oscillator_reference_values() {
        // x'' = -x, x(0) = 1, x'(0) = 0, to t = 10: RK4 gives -0.839075464413 with h = 0.1 and
        // -0.839071793964 with h = 0.05 (exact cos 10 = -0.839071529076).
        for (h, want) in [(0.1, -0.839_075_464_413), (0.05, -0.839_071_793_964)] {
            let mut x = [1.0, 0.0];
            let mut rk = Rk4::new(2);
            let steps = (10.0_f64 / h).round() as usize;
            for _ in 0..steps {
                rk.step(&mut x, h, |s, d| {
                    d[0] = s[1];
                    d[1] = -s[0];
                });
            }
            assert!((x[0] - want).abs() < 1e-11, "h = {h}: {}", x[0]);
        }
    }
}
