//! Bending and slosh filters: second-order notch and low-pass sections, discretized by the
//! Tustin transform with prewarping at the centre frequency.
//!
//! The continuous notch `N(s) = (s^2 + 2 zz w0 s + w0^2) / (s^2 + 2 zp w0 s + w0^2)` has gain
//! `zz/zp` at w0 and a width set by zp (the attenuation and phase cost away from w0 follow from
//! the same formula). Tustin `s = K (z - 1)/(z + 1)` with `K = w0 / tan(w0 dt / 2)` maps w0 onto
//! itself exactly (prewarping), so the discrete notch keeps its depth at the mode; without
//! prewarping the centre shifts and the depth is lost. Coefficients are normalized to a0 = 1:
//! `y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2` (the biquads fc-core runs). `cascade` realizes a
//! chain of them as a state-space model for the loop analyses.

use crate::lti::Lti;
use crate::lti::connect::series;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// A discrete biquad, a0 = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
}

/// A continuous second-order section `(s^2 + n1 s + n0) / (s^2 + d1 s + d0)` (numerator leading
/// coefficient `n2`, 0 for a low-pass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    pub n: [f64; 3],
    pub d: [f64; 3],
}

impl Section {
    /// Notch at w0 with numerator and denominator damping.
    pub fn notch(w0_rad_s: f64, zeta_zero: f64, zeta_pole: f64) -> Self {
        Self {
            n: [1.0, 2.0 * zeta_zero * w0_rad_s, w0_rad_s * w0_rad_s],
            d: [1.0, 2.0 * zeta_pole * w0_rad_s, w0_rad_s * w0_rad_s],
        }
    }

    /// Unit-DC-gain second-order low-pass.
    pub fn low_pass(w_rad_s: f64, zeta: f64) -> Self {
        Self { n: [0.0, 0.0, w_rad_s * w_rad_s], d: [1.0, 2.0 * zeta * w_rad_s, w_rad_s * w_rad_s] }
    }

    /// Response at s.
    pub fn at(&self, s: Complex<f64>) -> Complex<f64> {
        (s * s * self.n[0] + s * self.n[1] + self.n[2]) / (s * s * self.d[0] + s * self.d[1] + self.d[2])
    }

    /// Tustin discretization at `dt`, prewarped at `w_warp` (or not, with `None`).
    pub fn tustin(&self, dt: f64, w_warp_rad_s: Option<f64>) -> Biquad {
        let k = match w_warp_rad_s {
            Some(w) => w / (w * dt / 2.0).tan(),
            None => 2.0 / dt,
        };
        let k2 = k * k;
        // s = k (z - 1)/(z + 1); multiply through by (z + 1)^2.
        let num = [
            self.n[0] * k2 + self.n[1] * k + self.n[2],
            2.0 * (self.n[2] - self.n[0] * k2),
            self.n[0] * k2 - self.n[1] * k + self.n[2],
        ];
        let den = [
            self.d[0] * k2 + self.d[1] * k + self.d[2],
            2.0 * (self.d[2] - self.d[0] * k2),
            self.d[0] * k2 - self.d[1] * k + self.d[2],
        ];
        Biquad { b: [num[0] / den[0], num[1] / den[0], num[2] / den[0]], a: [den[1] / den[0], den[2] / den[0]] }
    }
}

impl Biquad {
    /// Response at angular frequency w for sample time dt.
    pub fn at(&self, w_rad_s: f64, dt: f64) -> Complex<f64> {
        let z1 = Complex::from_polar(1.0, -w_rad_s * dt);
        let z2 = z1 * z1;
        (z1 * self.b[1] + z2 * self.b[2] + self.b[0]) / (z1 * self.a[0] + z2 * self.a[1] + 1.0)
    }
}

/// Response of a cascade of biquads at angular frequency w for sample time dt.
pub fn cascade_at(sections: &[Biquad], w_rad_s: f64, dt: f64) -> Complex<f64> {
    sections.iter().fold(Complex::new(1.0, 0.0), |acc, s| acc * s.at(w_rad_s, dt))
}

/// The SISO realization of a cascade of biquads at sample time dt (direct form: each section's
/// state is its last two internal values); an empty cascade is a unit gain.
pub fn cascade(sections: &[Biquad], dt: f64, name: &str) -> Lti {
    let unit = Lti {
        a: DMatrix::zeros(0, 0),
        b: DMatrix::zeros(0, 1),
        c: DMatrix::zeros(1, 0),
        d: DMatrix::from_element(1, 1, 1.0),
        dt: Some(dt),
        states: Vec::new(),
        inputs: vec![name.into()],
        outputs: vec![name.into()],
    };
    sections.iter().enumerate().fold(unit, |acc, (k, q)| {
        let [b0, b1, b2] = q.b;
        let [a1, a2] = q.a;
        let section = Lti {
            a: DMatrix::from_row_slice(2, 2, &[-a1, -a2, 1.0, 0.0]),
            b: DMatrix::from_row_slice(2, 1, &[1.0, 0.0]),
            c: DMatrix::from_row_slice(1, 2, &[b1 - b0 * a1, b2 - b0 * a2]),
            d: DMatrix::from_element(1, 1, b0),
            dt: Some(dt),
            states: vec![format!("{name}_filter{}_w1", k + 1).into(), format!("{name}_filter{}_w2", k + 1).into()],
            inputs: vec![name.into()],
            outputs: vec![name.into()],
        };
        // Both have one input and one output, sampled at dt: the connection cannot fail.
        series(&acc, &section).unwrap_or(acc)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::freqresp::Evaluator;

    #[test]
    fn cascade_realizes_the_biquads_response() {
        let w0 = std::f64::consts::TAU * 8.0;
        let dt = 0.01;
        let q = [Section::notch(w0, 0.02, 0.5).tustin(dt, Some(w0)), Section::low_pass(60.0, 0.7).tustin(dt, None)];
        let sys = cascade(&q, dt, "y");
        let mut eval = Evaluator::new(&sys);
        for w in [0.3, 10.0, w0, 120.0] {
            let got = eval.at(eval.point(w)).unwrap()[(0, 0)];
            let want = q[0].at(w, dt) * q[1].at(w, dt);
            assert!((got - want).norm() < 1e-12 * want.norm().max(1.0), "{w}: {got} vs {want}");
        }
    }

    /// The reference notch: w0 = 2 pi 8 rad/s, zz = 0.02, zp = 0.5.
    fn reference() -> (Section, f64) {
        let w0 = std::f64::consts::TAU * 8.0;
        (Section::notch(w0, 0.02, 0.5), w0)
    }

    #[test]
    fn continuous_notch_gain_and_phase() {
        let (n, w0) = reference();
        assert!((n.at(Complex::new(0.0, w0)).norm() - 0.04).abs() < 1e-12);
        for (f, gain, phase) in [(0.9, 0.210233406795, -67.35040216), (1.1, 0.191594353935, 67.35812375)] {
            let v = n.at(Complex::new(0.0, f * w0));
            assert!((v.norm() - gain).abs() < 1e-11, "{}", v.norm());
            assert!((v.arg().to_degrees() - phase).abs() < 1e-7, "{}", v.arg().to_degrees());
        }
    }

    #[test]
    fn tustin_prewarped_coefficients_and_depth() {
        let (n, w0) = reference();
        let q = n.tustin(0.01, Some(w0));
        for (g, w) in q.b.iter().chain(&q.a).zip([
            0.813646482339,
            -1.412399125971,
            0.798117022534,
            -1.412399125971,
            0.611763504872,
        ]) {
            assert!((g - w).abs() < 1e-11, "{q:?}");
        }
        assert!((q.at(w0, 0.01).norm() - 0.04).abs() < 1e-12);
        // Without prewarping the depth at w0 is lost: 0.0585.
        let plain = n.tustin(0.01, None);
        assert!((plain.at(w0, 0.01).norm() - 0.0585).abs() < 5e-5, "{}", plain.at(w0, 0.01).norm());
    }

    #[test]
    fn low_pass_has_unit_dc_gain() {
        let q = Section::low_pass(60.0, 0.7).tustin(0.01, Some(60.0));
        assert!((q.at(0.0, 0.01).norm() - 1.0).abs() < 1e-12);
    }
}
