//! Biquad filter cascades on the sensor channels (bending notches, slosh and anti-alias
//! low-passes), f32, direct form I.
//!
//! `y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2` (a0 = 1). The state is the signal's own history
//! (last two inputs and outputs), independent of the coefficients, so the gain schedule can move
//! the coefficients every tick: a steady signal passes a change between two sections of equal DC
//! gain without any transient (a transposed form would carry coefficient-dependent state and
//! jump). Arithmetic is plain multiply and
//! add in a fixed order (no fused multiply-add), so the host and the flight processor give the
//! same bits.

use serde::{Deserialize, Serialize};

/// Coefficients of one section, normalized to a0 = 1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Coefficients {
    pub b: [f32; 3],
    pub a: [f32; 2],
}

impl Coefficients {
    /// The section that passes its input unchanged.
    pub const IDENTITY: Self = Self { b: [1.0, 0.0, 0.0], a: [0.0, 0.0] };
}

/// The state of one section: the last two inputs and outputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    x: [f32; 2],
    y: [f32; 2],
}

impl State {
    /// Filters one sample through `c`.
    pub fn step(&mut self, c: &Coefficients, x: f32) -> f32 {
        let y = c.b[0] * x + c.b[1] * self.x[0] + c.b[2] * self.x[1] - c.a[0] * self.y[0] - c.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// Runs a cascade: `coefficients[k]` with `states[k]`, in order; extra states are untouched.
pub fn cascade(coefficients: &[Coefficients], states: &mut [State], x: f32) -> f32 {
    coefficients.iter().zip(states.iter_mut()).fold(x, |v, (c, s)| s.step(c, v))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// The reference notch (w0 = 2 pi 8, zz = 0.02, zp = 0.5) by prewarped Tustin at 100 Hz:
    /// gain 0.04 at 8 Hz.
    const NOTCH: Coefficients = Coefficients { b: [0.813_646_5, -1.412_399, 0.798_117], a: [-1.412_399, 0.611_763_5] };

    /// The exact frequency response magnitude of a cascade at `f_hz` (f64, from the f32
    /// coefficients), sampled at 100 Hz.
    fn response(c: &[Coefficients], f_hz: f64) -> f64 {
        let w = core::f64::consts::TAU * f_hz * 0.01;
        let z1 = (w.cos(), -w.sin()); // z^-1
        let z2 = ((2.0 * w).cos(), -(2.0 * w).sin()); // z^-2
        c.iter()
            .map(|q| {
                let [b0, b1, b2] = q.b.map(f64::from);
                let [a1, a2] = q.a.map(f64::from);
                let num = (b0 + b1 * z1.0 + b2 * z2.0, b1 * z1.1 + b2 * z2.1);
                let den = (1.0 + a1 * z1.0 + a2 * z2.0, a1 * z1.1 + a2 * z2.1);
                num.0.hypot(num.1) / den.0.hypot(den.1)
            })
            .product()
    }

    /// The amplitude of the cascade's steady-state output for a unit sine at `f_hz` (the f32
    /// implementation), by a least-squares fit of a sine and a cosine over the last 1000 of 4000
    /// samples: exact for a sampled sinusoid, unlike the largest sample.
    fn amplitude(c: &[Coefficients], f_hz: f32) -> f64 {
        let mut s = [State::default(); 2];
        let w = f64::from(core::f32::consts::TAU * f_hz * 0.01);
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..4000 {
            let x = (w * k as f64).sin();
            let y = f64::from(cascade(c, &mut s, x as f32));
            if k >= 3000 {
                let (sk, ck) = ((w * k as f64).sin(), (w * k as f64).cos());
                (ss, sc, cc, ys, yc) = (ss + sk * sk, sc + sk * ck, cc + ck * ck, ys + y * sk, yc + y * ck);
            }
        }
        let det = ss * cc - sc * sc;
        let (alpha, beta) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
        alpha.hypot(beta)
    }

    /// The notch's exact response: 0.04 deep at 8 Hz (zz / zp, which prewarping keeps exact; the
    /// f32 coefficients move it by 2e-6) and unit gain at DC; and the f32 recursion follows the
    /// exact response to 1e-5 (f32 rounding), an identity section changing nothing.
    #[test]
    fn notch_depth_and_passband() {
        assert!((response(&[NOTCH], 8.0) - 0.04).abs() < 1e-5, "{}", response(&[NOTCH], 8.0));
        assert!((response(&[NOTCH], 0.0) - 1.0).abs() < 1e-6, "{}", response(&[NOTCH], 0.0));
        for f in [0.5f32, 4.0, 8.0, 12.0, 30.0] {
            let (got, want) = (amplitude(&[NOTCH], f), response(&[NOTCH], f64::from(f)));
            assert!((got - want).abs() < 1e-5, "{f} Hz: {got} against {want}");
        }
        assert_eq!(amplitude(&[Coefficients::IDENTITY, NOTCH], 8.0), amplitude(&[NOTCH], 8.0));
    }

    #[test]
    fn state_is_kept_when_coefficients_move() {
        // A constant input through a unit-DC-gain section: switching between two such sections
        // leaves the output continuous (no reset transient to zero).
        let lp1 = Coefficients { b: [0.2, 0.4, 0.2], a: [-0.4, 0.2] };
        let lp2 = Coefficients { b: [0.25, 0.5, 0.25], a: [-0.3, 0.3] };
        let mut s = State::default();
        let mut y = 0.0;
        for _ in 0..200 {
            y = s.step(&lp1, 1.0);
        }
        let after = s.step(&lp2, 1.0);
        assert!((y - 1.0).abs() < 1e-5 && (after - 1.0).abs() < 1e-5, "{y} {after}");
    }
}
