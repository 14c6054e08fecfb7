//! One plane's control law between two schedule points: the measurement filters, the LQR command
//! on the predicted state, and the Kalman predictor's update with or without a measurement.
//!
//! The matrices are interpolated elementwise inside the products (`view::mixed`), so no
//! interpolated copy is stored; the work scales with the table's dimensions. Arithmetic is plain
//! multiply and add in a fixed order, so the host and the flight processor give the same bits.

use crate::filter::{Coefficients, State};
use crate::table::{MAX_SECTIONS, MAX_STATES, MEASUREMENTS};
use crate::view::{PlaneView, mix, mixed};

/// One plane's controller state.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlaneState {
    /// Predicted design-model state.
    pub x: [f32; MAX_STATES],
    pub filters: [[State; MAX_SECTIONS]; MEASUREMENTS],
    /// Last applied command (absolute), rad.
    pub u: f32,
}

impl PlaneState {
    /// The estimator and filters back to the reference flight's (zero deviation), the applied
    /// command kept.
    pub fn reset(&mut self) {
        *self = Self { u: self.u, ..Self::default() };
    }
}

/// One plane's law a fraction `f` of the way between two points.
#[derive(Debug, Clone, Copy)]
pub struct Between<'a> {
    pub lo: PlaneView<'a>,
    pub hi: PlaneView<'a>,
    pub f: f32,
    /// Design-model states and biquads per channel.
    pub n: usize,
    pub sections: usize,
}

/// `x` limited to `[lo, hi]` as `f32::clamp` does, without its panic when `lo > hi` (then `hi`).
pub fn limit(x: f32, lo: f32, hi: f32) -> f32 {
    let x = if x < lo { lo } else { x };
    if x > hi { hi } else { x }
}

impl Between<'_> {
    /// The command on the reference flight, rad.
    pub fn u_ref(&self) -> f32 {
        mix(self.lo.u_ref(), self.hi.u_ref(), self.f)
    }

    /// The measurements on the reference flight (attitude error, rate).
    pub fn y_ref(&self) -> [f32; MEASUREMENTS] {
        let mut y = [0.0; MEASUREMENTS];
        for (slot, v) in y.iter_mut().zip(mixed(self.lo.y_ref(), self.hi.y_ref(), self.f)) {
            *slot = v;
        }
        y
    }

    /// Deviations of `measured` from the reference flight through each channel's cascade
    /// (coefficients interpolated, the state kept).
    pub fn filter(&self, state: &mut PlaneState, measured: [f32; MEASUREMENTS]) -> [f32; MEASUREMENTS] {
        let mut y = [0.0; MEASUREMENTS];
        let f = self.f;
        for (c, ((y_c, r), m)) in y.iter_mut().zip(self.y_ref()).zip(measured).enumerate() {
            let mut v = m - r;
            let Some(states) = state.filters.get_mut(c) else { continue };
            for (q, s) in states.iter_mut().enumerate().take(self.sections) {
                let (a, b) = (self.lo.section(c, q), self.hi.section(c, q));
                let q = Coefficients {
                    b: [mix(a.b[0], b.b[0], f), mix(a.b[1], b.b[1], f), mix(a.b[2], b.b[2], f)],
                    a: [mix(a.a[0], b.a[0], f), mix(a.a[1], b.a[1], f)],
                };
                v = s.step(&q, v);
            }
            *y_c = v;
        }
        y
    }

    /// The LQR command on the predicted state: `u_ref - K x`.
    pub fn regulate(&self, x: &[f32; MAX_STATES]) -> f32 {
        let mut du = 0.0;
        for (k_j, xj) in mixed(self.lo.k(), self.hi.k(), self.f).zip(x.iter()) {
            du -= k_j * xj;
        }
        self.u_ref() + du
    }

    /// The predicted filtered measurements `C x + D du`.
    pub fn predict(&self, x: &[f32; MAX_STATES], du: f32) -> [f32; MEASUREMENTS] {
        let mut y = [0.0; MEASUREMENTS];
        let feedthrough = mixed(self.lo.d(), self.hi.d(), self.f);
        for (c, (y_c, d_c)) in y.iter_mut().zip(feedthrough).enumerate() {
            let mut v = d_c * du;
            for (c_j, xj) in mixed(self.lo.c_row(c), self.hi.c_row(c), self.f).zip(x.iter()) {
                v += c_j * xj;
            }
            *y_c = v;
        }
        y
    }

    /// The innovation of the filtered measurements `y`: `y - (C x + D du)`.
    pub fn innovation(&self, x: &[f32; MAX_STATES], y: [f32; MEASUREMENTS], du: f32) -> [f32; MEASUREMENTS] {
        let predicted = self.predict(x, du);
        [y[0] - predicted[0], y[1] - predicted[1]]
    }

    /// The predictor's step with the applied command's deviation `du`: `x = A x + B du + L r`
    /// with the innovation `r`, or without it (prediction only) when there is no measurement.
    pub fn update(&self, state: &mut PlaneState, innovation: Option<[f32; MEASUREMENTS]>, du: f32) {
        let x = state.x;
        let b = mixed(self.lo.b(), self.hi.b(), self.f);
        for ((i, slot), b_i) in state.x.iter_mut().enumerate().take(self.n).zip(b) {
            let mut v = b_i * du;
            for (a_ij, xj) in mixed(self.lo.a_row(i), self.hi.a_row(i), self.f).zip(x.iter()) {
                v += a_ij * xj;
            }
            if let Some(r) = &innovation {
                for (l_ic, r_c) in mixed(self.lo.l_row(i), self.hi.l_row(i), self.f).zip(r.iter()) {
                    v += l_ic * r_c;
                }
            }
            *slot = v;
        }
    }
}
