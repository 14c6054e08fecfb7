//! Continuous turbulence: the Dryden and von Kármán spectra (MIL-F-8785C sec. 3.7.2,
//! MIL-HDBK-1797), in three components along the flight path: longitudinal `u` along the
//! velocity relative to the steady air, transverse `v` and `w` across it.
//!
//! Each component is white noise through a shaping filter `G(s')` in the distance flown, counted
//! in scale lengths (`theta = x / L`): the process is stationary in theta whatever the airspeed,
//! and its spatial one-sided PSD is `Phi(Omega) = (L / pi) S |G(j Omega L)|^2` for noise of
//! two-sided intensity S. Dryden: `S = 2 sigma^2`, `G = 1 / (1 + s')` (longitudinal) and
//! `S = sigma^2`, `G = (1 + sqrt(3) s') / (1 + s')^2` (transverse), which are the spectra exactly.
//! Von Kármán's irrational spectra use the rational approximations of MIL-HDBK-1797 (the ones
//! MATLAB's "Von Karman Wind Turbulence Model" uses), a second-order longitudinal and a
//! third-order transverse filter.
//!
//! A step of `dt` at airspeed V advances theta by `V dt / L`; the filter state is advanced
//! exactly in distribution, `x <- Phi x + chol(P - Phi P Phi^T) n`, with P the stationary
//! covariance and `Phi = exp(A dtheta)` (scaling and squaring of a Taylor series), so the
//! statistics do not depend on the step. The step's factors are recomputed when dtheta moves by
//! more than 0.1 % (the airspeed changes slowly against a 1 ms step), so a step costs a few
//! multiply-adds and one normal draw per filter state. Written by hand: no crate generates these
//! processes.

use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

/// The spectrum's form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Spectrum {
    #[default]
    Dryden,
    VonKarman,
}

/// Turbulence parameters of a wind file: isotropic intensity and scale length (the
/// MIL-F-8785C model above 2000 ft: sigma_u = sigma_v = sigma_w, L = 533 m for Dryden, 762 m for
/// von Kármán, the default when `length_m` is not given).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Turbulence {
    pub sigma_m_s: f64,
    pub length_m: Option<f64>,
    #[serde(default)]
    pub model: Spectrum,
}

impl Turbulence {
    /// The scale length in use.
    pub fn scale_m(&self) -> f64 {
        self.length_m.unwrap_or(match self.model {
            Spectrum::Dryden => 533.0,
            Spectrum::VonKarman => 762.0,
        })
    }

    /// The analytic one-sided spatial PSD of a component (`transverse` for v and w) at spatial
    /// frequency `omega_rad_m`, (m/s)^2 per rad/m: what the generated process must have.
    pub fn psd(&self, transverse: bool, omega_rad_m: f64) -> f64 {
        let (s2, l) = (self.sigma_m_s * self.sigma_m_s, self.scale_m());
        let x = l * omega_rad_m;
        match (self.model, transverse) {
            (Spectrum::Dryden, false) => s2 * 2.0 * l / std::f64::consts::PI / (1.0 + x * x),
            (Spectrum::Dryden, true) => s2 * l / std::f64::consts::PI * (1.0 + 3.0 * x * x) / (1.0 + x * x).powi(2),
            (Spectrum::VonKarman, false) => {
                let k = (1.339 * x).powi(2);
                s2 * 2.0 * l / std::f64::consts::PI / (1.0 + k).powf(5.0 / 6.0)
            }
            (Spectrum::VonKarman, true) => {
                let k = (1.339 * x).powi(2);
                s2 * l / std::f64::consts::PI * (1.0 + 8.0 / 3.0 * k) / (1.0 + k).powf(11.0 / 6.0)
            }
        }
    }

    /// The shaping filter of a component: numerator and denominator coefficients in s' (lowest
    /// power first, denominator constant 1) and the noise intensity S.
    fn filter(&self, transverse: bool) -> (&'static [f64], &'static [f64], f64) {
        const SQRT3: f64 = 1.732_050_807_568_877_2;
        let s2 = self.sigma_m_s * self.sigma_m_s;
        match (self.model, transverse) {
            (Spectrum::Dryden, false) => (&[1.0], &[1.0, 1.0], 2.0 * s2),
            (Spectrum::Dryden, true) => (&[1.0, SQRT3], &[1.0, 2.0, 1.0], s2),
            (Spectrum::VonKarman, false) => (&[1.0, 0.25], &[1.0, 1.357, 0.1987], 2.0 * s2),
            (Spectrum::VonKarman, true) => (&[1.0, 2.7478, 0.3398], &[1.0, 2.9958, 1.9754, 0.1539], s2),
        }
    }
}

/// One component's shaping filter in theta, at most third order (unused states stay zero).
#[derive(Debug, Clone)]
struct Shaping {
    order: usize,
    a: Matrix3<f64>,
    c: Vector3<f64>,
    /// Stationary covariance of the state.
    p: Matrix3<f64>,
    /// The step's transition and noise factor, for `dtheta`.
    dtheta: f64,
    phi: Matrix3<f64>,
    noise: Matrix3<f64>,
    x: Vector3<f64>,
}

impl Shaping {
    /// The filter `num / den` (den[0] = 1) in controllable canonical form, driven by noise of
    /// intensity `intensity`, started from a draw of its stationary distribution.
    fn new(num: &[f64], den: &[f64], intensity: f64, rng: &mut ChaCha8Rng) -> Self {
        let order = den.len() - 1;
        let lead = den[order];
        let mut a = Matrix3::zeros();
        let mut b = Vector3::zeros();
        let mut c = Vector3::zeros();
        for i in 0..order.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..order {
            a[(order - 1, j)] = -den[j] / lead;
            c[j] = num.get(j).copied().unwrap_or(0.0) / lead;
        }
        b[order - 1] = 1.0;
        // A P + P A^T + S b b^T = 0, as a linear system on the order x order block.
        let n = order;
        let mut kron = DMatrix::<f64>::zeros(n * n, n * n);
        let mut rhs = DMatrix::<f64>::zeros(n * n, 1);
        for i in 0..n {
            for j in 0..n {
                let row = i * n + j;
                for k in 0..n {
                    kron[(row, k * n + j)] += a[(i, k)];
                    kron[(row, i * n + k)] += a[(j, k)];
                }
                rhs[row] = -intensity * b[i] * b[j];
            }
        }
        // The filters are fixed and stable, so the system is regular.
        let vec_p = kron.lu().solve(&rhs).expect("a stable shaping filter has a stationary covariance");
        let p = Matrix3::from_fn(|i, j| if i < n && j < n { 0.5 * (vec_p[i * n + j] + vec_p[j * n + i]) } else { 0.0 });
        let mut shaping = Self {
            order,
            a,
            c,
            p,
            dtheta: f64::NAN,
            phi: Matrix3::identity(),
            noise: Matrix3::zeros(),
            x: Vector3::zeros(),
        };
        shaping.x = factor(&p, order) * shaping.draw(rng);
        shaping
    }

    /// `order` standard normal draws (the rest zero).
    fn draw(&self, rng: &mut ChaCha8Rng) -> Vector3<f64> {
        let mut n = Vector3::zeros();
        for k in 0..self.order {
            n[k] = StandardNormal.sample(rng);
        }
        n
    }

    /// Advances the state by `dtheta` scale lengths.
    fn step(&mut self, dtheta: f64, rng: &mut ChaCha8Rng) {
        if !(dtheta > 0.0 && dtheta.is_finite()) {
            return;
        }
        if self.dtheta.is_nan() || (dtheta - self.dtheta).abs() > 1e-3 * self.dtheta {
            self.dtheta = dtheta;
            self.phi = exp(&(self.a * dtheta));
            self.noise = factor(&(self.p - self.phi * self.p * self.phi.transpose()), self.order);
        }
        self.x = self.phi * self.x + self.noise * self.draw(rng);
    }

    fn output(&self) -> f64 {
        self.c.dot(&self.x)
    }
}

/// `exp(m)` by scaling and squaring a 12-term Taylor series (|m| scaled below 0.25: error far
/// below 1e-16).
fn exp(m: &Matrix3<f64>) -> Matrix3<f64> {
    let norm = m.abs().row_sum().max();
    let squarings = if norm > 0.25 { (norm / 0.25).log2().ceil() as i32 } else { 0 };
    let scaled = m / 2f64.powi(squarings);
    let mut term = Matrix3::identity();
    let mut sum = Matrix3::identity();
    for k in 1..=12 {
        term = term * scaled / f64::from(k);
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// A lower-triangular L with L L^T = q on the leading `order` block; pivots that rounding made
/// negative (q is semidefinite, nearly singular for small steps) count as zero.
fn factor(q: &Matrix3<f64>, order: usize) -> Matrix3<f64> {
    let mut l = Matrix3::zeros();
    for i in 0..order {
        let d = q[(i, i)] - (0..i).map(|k| l[(i, k)] * l[(i, k)]).sum::<f64>();
        if d <= 0.0 {
            continue;
        }
        l[(i, i)] = d.sqrt();
        for j in i + 1..order {
            l[(j, i)] = (q[(j, i)] - (0..i).map(|k| l[(j, k)] * l[(i, k)]).sum::<f64>()) / l[(i, i)];
        }
    }
    l
}

/// The turbulence of one run: the three components' filters and the seeded stream.
#[derive(Debug, Clone)]
pub struct TurbulenceState {
    /// Longitudinal, and the two transverse components.
    filters: Option<[Shaping; 3]>,
    scale_m: f64,
    rng: ChaCha8Rng,
}

impl TurbulenceState {
    /// Starts from a draw of the stationary distribution (none without turbulence).
    pub fn new(seed: u64, turbulence: Option<&Turbulence>) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        let filters = turbulence.map(|t| {
            [false, true, true].map(|transverse| {
                let (num, den, intensity) = t.filter(transverse);
                Shaping::new(num, den, intensity, &mut rng)
            })
        });
        Self { filters, scale_m: turbulence.map_or(1.0, Turbulence::scale_m), rng }
    }

    /// Advances over one step of `dt_s` at airspeed `speed_m_s`.
    pub fn step(&mut self, speed_m_s: f64, dt_s: f64) {
        let dtheta = speed_m_s.abs() * dt_s / self.scale_m;
        if let Some(filters) = &mut self.filters {
            for f in filters {
                f.step(dtheta, &mut self.rng);
            }
        }
    }

    /// The components (u, v, w), m/s.
    pub fn components_m_s(&self) -> [f64; 3] {
        self.filters.as_ref().map_or([0.0; 3], |f| [f[0].output(), f[1].output(), f[2].output()])
    }

    /// The turbulence velocity in the frame of `along` (the unit velocity relative to the steady
    /// air) and `across` (a unit direction across the path, e.g. the launch's cross-track
    /// direction, made perpendicular to `along` here): u along, v across, w completing the
    /// right-handed frame.
    pub fn velocity_m_s(&self, along: &Vector3<f64>, across: &Vector3<f64>) -> Vector3<f64> {
        if self.filters.is_none() {
            return Vector3::zeros();
        }
        let [u, v, w] = self.components_m_s();
        let side =
            (across - along * along.dot(across)).try_normalize(1e-9).unwrap_or_else(|| along.cross(&Vector3::z()));
        along * u + side * v + along.cross(&side) * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustfft::{FftPlanner, num_complex::Complex};

    /// One-sided PSD (per rad/s) of `x` sampled every `dt_s`: Welch's method with a Hann window,
    /// segments of `n`, half overlapping.
    fn welch(x: &[f64], dt_s: f64, n: usize) -> Vec<f64> {
        let fft = FftPlanner::new().plan_fft_forward(n);
        let window: Vec<f64> =
            (0..n).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos()).collect();
        let power: f64 = window.iter().map(|w| w * w).sum();
        let mut psd = vec![0.0; n / 2];
        let mut segments = 0;
        let mut start = 0;
        while start + n <= x.len() {
            let mut buf: Vec<Complex<f64>> = (0..n).map(|i| Complex::new(x[start + i] * window[i], 0.0)).collect();
            fft.process(&mut buf);
            for (k, p) in psd.iter_mut().enumerate() {
                *p += buf[k].norm_sqr();
            }
            segments += 1;
            start += n / 2;
        }
        // |X_k|^2 dt / (sum w^2): two-sided per Hz; one-sided per rad/s: times 2 / (2 pi).
        psd.iter().map(|p| p / f64::from(segments) * dt_s / power / std::f64::consts::PI).collect()
    }

    /// The generated components have the analytic spectra (spatial PSD over V, per rad/s) within
    /// 10 % over a decade around V/L: Dryden's exactly, von Kármán's irrational one through its
    /// rational approximation. About 2,000 half-overlapping segments of 4096 samples and 5
    /// neighbouring bins are averaged (a standard error of about 2 %, the segments and bins being
    /// correlated); measured: within 3.5 % (Dryden) and 5.2 % (von Kármán) at every bin.
    #[test]
    fn the_components_have_the_analytic_spectra() {
        let (speed, dt) = (300.0, 0.05);
        for model in [Spectrum::Dryden, Spectrum::VonKarman] {
            let t = Turbulence { sigma_m_s: 2.0, length_m: None, model };
            let mut s = TurbulenceState::new(11, Some(&t));
            let n = 4096;
            let count = n * 1000;
            let mut series = [Vec::with_capacity(count), Vec::with_capacity(count), Vec::with_capacity(count)];
            for _ in 0..count {
                s.step(speed, dt);
                for (x, c) in series.iter_mut().zip(s.components_m_s()) {
                    x.push(c);
                }
            }
            let corner = speed / t.scale_m(); // rad/s
            for (k, x) in series.iter().enumerate() {
                let psd = welch(x, dt, n);
                let dw = std::f64::consts::TAU / (n as f64 * dt);
                let mut checked = 0;
                for bin in 3..psd.len() - 3 {
                    let w = bin as f64 * dw;
                    if w < corner / 3.16 || w > corner * 3.16 {
                        continue;
                    }
                    let got = psd[bin - 2..=bin + 2].iter().sum::<f64>() / 5.0;
                    let want = t.psd(k > 0, w / speed) / speed;
                    assert!(
                        (got / want - 1.0).abs() < 0.1,
                        "{model:?} component {k} at {w:.3} rad/s: {got:e} vs {want:e}"
                    );
                    checked += 1;
                }
                assert!(checked > 20, "{checked} bins");
                let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
                assert!((var / 4.0 - 1.0).abs() < 0.06, "{model:?} component {k}: variance {var}");
            }
        }
    }

    /// Stepping in one step or in many small ones gives the same statistics: the variance is
    /// held at sigma^2 from the first step whatever dt (exact discretization), and no turbulence
    /// moves nothing.
    #[test]
    fn the_statistics_do_not_depend_on_the_step() {
        let t = Turbulence { sigma_m_s: 1.5, length_m: Some(400.0), model: Spectrum::Dryden };
        for dt in [1e-3, 0.1, 2.0] {
            let mut var = [0.0; 3];
            let runs: u32 = 4000;
            for seed in 0..u64::from(runs) {
                let mut s = TurbulenceState::new(seed, Some(&t));
                s.step(250.0, dt);
                for (v, c) in var.iter_mut().zip(s.components_m_s()) {
                    *v += c * c / f64::from(runs);
                }
            }
            for v in var {
                assert!((v / 2.25 - 1.0).abs() < 0.08, "dt {dt}: variance {v}");
            }
        }
        let mut calm = TurbulenceState::new(1, None);
        calm.step(300.0, 0.01);
        assert_eq!(calm.velocity_m_s(&Vector3::x(), &Vector3::y()), Vector3::zeros());
    }
}
