//! The LQG controller of one plane at one schedule point: discrete LQR state feedback and a
//! steady-state Kalman predictor on the estimator's model (the design model with its pendulums
//! damped to at least `[design] slosh_estimate_damping`, `estimator_model`), behind the
//! sensor-channel filters.
//!
//! The design model is discretized by ZOH at the controller period. With `x` the design states
//! (deviations from the reference flight), the controller fc-core runs is, per tick k:
//!
//! ```text
//! y_f = F(y - y_ref)                       notch / low-pass biquads per channel
//! u   = u_ref - K x^                       LQR on the predicted state
//! x^ <- A x^ + B du + L (y_f - C x^ - D du)     Kalman predictor, du = u - u_ref applied
//! ```
//!
//! The command uses only the prediction made at the previous tick, so it is ready the moment the
//! frame arrives (a computation time up to one period costs no phase), and the estimator is fed
//! the command actually applied after limiting, which is its anti-windup.
//!
//! Weights: LQR on attitude and rate, `Q = diag(1/theta_s^2, 1/rate_s^2)` on those states, and a
//! control weight `R = rho / delta_s^2`, with `rho` the one tuning knob (`gen design` scans it per
//! point for the best margins). Kalman: process noise through the wind input (a wind angle of
//! attack of `WIND_ALPHA_RAD` per sample), through the command input (`COMMAND_NOISE_RAD`,
//! which keeps the loop at the plant input close to the LQR's, loop transfer recovery in the
//! Doyle-Stein sense) and on the pendulum velocities (a tuning knob, `SLOSH_RATE_NOISE_M_S` at
//! least); measurement noise the sensors' own `noise_std` times a tuning factor.

use super::lqr::{SynthError, dkalman_gain, dlqr_gain};
use super::notch::Biquad;
use super::notch::cascade;
use super::plane::PlaneLoop;
use crate::lti::c2d::c2d;
use crate::lti::connect::{diag, series};
use crate::lti::{Lti, LtiError, Signal};
use nalgebra::DMatrix;

/// Attitude error that weighs as much as `DELTA_SCALE_RAD` of gimbal.
pub const THETA_SCALE_RAD: f64 = 0.017_453_292_519_943_295;
/// Rate error with the same weight.
pub const RATE_SCALE_RAD_S: f64 = 0.034_906_585_039_886_59;
/// Lateral velocity scale.
pub const VELOCITY_SCALE_M_S: f64 = 10.0;
/// Gimbal angle scale of the control weight.
pub const DELTA_SCALE_RAD: f64 = 0.017_453_292_519_943_295;
/// Standard deviation of the wind angle of attack per sample, for the Kalman filter.
pub const WIND_ALPHA_RAD: f64 = 0.02;
/// Standard deviation of the process noise on each pendulum's velocity per sample: the estimator
/// then tracks the pendulums instead of cancelling them at one frequency, which a pendulum that
/// moves by percents between schedule points defeats. The lower of the levels the schedule tries
/// (`schedule::SLOSH_RATE_NOISES_M_S`).
pub const SLOSH_RATE_NOISE_M_S: f64 = 0.03;
/// Standard deviation of the fictitious command noise per sample (loop transfer recovery).
pub const COMMAND_NOISE_RAD: f64 = 0.01;

/// One plane's controller at one schedule point: what the tables carry, in f64.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneController {
    /// Discrete design model (n states, one command, two measurements).
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    /// Feedthrough of the command to the measurements (the residualized bending), 2 x 1.
    pub d: DMatrix<f64>,
    /// LQR gain, 1 x n.
    pub k: DMatrix<f64>,
    /// Kalman predictor gain, n x 2.
    pub l: DMatrix<f64>,
    /// Biquads of the attitude and the rate channel.
    pub filters: [Vec<Biquad>; 2],
    /// Measurements and command on the reference flight.
    pub y_ref: [f64; 2],
    pub u_ref: f64,
    pub states: Vec<Signal>,
}

/// Sensor noise of the two channels (standard deviations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    pub attitude_rad: f64,
    pub rate_rad_s: f64,
}

/// The design knobs: the control weight and the factor on the measurement noise (a larger one
/// makes a slower estimator, whose loop rolls off earlier above the crossover).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tuning {
    pub rho: f64,
    pub measurement_scale: f64,
    pub velocity_weight: f64,
    /// Process noise on each pendulum's velocity per sample (m/s), see `SLOSH_RATE_NOISE_M_S`.
    pub slosh_rate_noise_m_s: f64,
    /// Least damping ratio of the pendulums in the estimator's model (`estimator_model`;
    /// `[design] slosh_estimate_damping`, 0 keeps the plant's own).
    pub slosh_estimate_damping: f64,
}

/// The estimator's model: the design model with each pendulum's own damping term raised to
/// `least_damping` times its critical value where it is lower. The controller carries this
/// model's copy of the pendulums; a copy as lightly damped as an unbaffled tank (0.0003) turns
/// the controller's phase by up to 80-180 deg within 5 % of frequency inside the pendulum's
/// dispersed band (the example at max q, docs/design.md), so a pendulum a few percent off its
/// design frequency meets another phase; a damped copy spreads that turn over the band.
pub fn estimator_model(design: &Lti, least_damping: f64) -> Lti {
    let mut m = design.clone();
    for i in design.oscillators(|s| matches!(s, Signal::Slosh { .. })) {
        let omega_rad_s = (-m.a[(i + 1, i)]).max(0.0).sqrt();
        m.a[(i + 1, i + 1)] = m.a[(i + 1, i + 1)].min(-2.0 * least_damping * omega_rad_s);
    }
    m
}

/// Designs the LQG of a plane: the LQR on the design model, the Kalman predictor on the
/// estimator's model (`estimator_model`).
pub fn design(
    plane: &PlaneLoop,
    dt: f64,
    tuning: Tuning,
    noise: Noise,
    filters: [Vec<Biquad>; 2],
) -> Result<PlaneController, SynthError> {
    let field = |e: LtiError| SynthError::Field("design model".into(), e.to_string());
    let d = c2d(&plane.design, dt, 0).map_err(field)?;
    let n = d.order();
    let mut q = DMatrix::zeros(n, n);
    for (i, s) in d.states.iter().enumerate() {
        match s {
            Signal::Attitude(_) => q[(i, i)] = THETA_SCALE_RAD.powi(-2),
            Signal::Rate(_) => q[(i, i)] = RATE_SCALE_RAD_S.powi(-2),
            Signal::Velocity(_) => q[(i, i)] = tuning.velocity_weight * VELOCITY_SCALE_M_S.powi(-2),
            _ => {}
        }
    }
    let r = DMatrix::from_element(1, 1, tuning.rho / (DELTA_SCALE_RAD * DELTA_SCALE_RAD));
    let k = dlqr_gain(&d.a, &d.b.columns(0, 1).into_owned(), &q, &r)
        .map_err(|e| SynthError::Field("LQR".into(), e.to_string()))?;
    let e = c2d(&estimator_model(&plane.design, tuning.slosh_estimate_damping), dt, 0).map_err(field)?;
    let (bu, bw) = (e.b.columns(0, 1).into_owned(), e.b.columns(1, 1));
    let mut w = bw * bw.transpose() * WIND_ALPHA_RAD.powi(2) + &bu * bu.transpose() * COMMAND_NOISE_RAD.powi(2);
    for (i, s) in e.states.iter().enumerate() {
        if matches!(s, Signal::Slosh { rate: true, .. }) {
            w[(i, i)] += tuning.slosh_rate_noise_m_s.powi(2);
        }
    }
    let s2 = tuning.measurement_scale.powi(2);
    let rn = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        noise.attitude_rad.max(1e-6).powi(2) * s2,
        noise.rate_rad_s.max(1e-6).powi(2) * s2,
    ]));
    let l = dkalman_gain(&e.a, &e.c, &w, &rn).map_err(|e| SynthError::Field("Kalman filter".into(), e.to_string()))?;
    Ok(PlaneController {
        d: e.d.columns(0, 1).into_owned(),
        a: e.a,
        b: bu,
        c: e.c,
        k,
        l,
        filters,
        y_ref: [0.0; 2],
        u_ref: 0.0,
        states: e.states,
    })
}

impl PlaneController {
    /// A plane's controller as the tables carry it (f32, row-major), back in f64 for
    /// verification; `states` names the table's n design-model states.
    pub fn from_gains(g: &fc_core::table::PlaneGains, states: Vec<Signal>) -> Self {
        let n = states.len();
        let matrix = |rows: usize, cols: usize, v: &[f32]| {
            DMatrix::from_row_iterator(rows, cols, v.iter().map(|&x| f64::from(x)))
        };
        let filters = |k: usize| -> Vec<Biquad> {
            g.filters[k].iter().map(|q| Biquad { b: q.b.map(f64::from), a: q.a.map(f64::from) }).collect()
        };
        Self {
            a: matrix(n, n, &g.a),
            b: matrix(n, 1, &g.b),
            c: matrix(2, n, &g.c),
            d: matrix(2, 1, &g.d),
            k: matrix(1, n, &g.k),
            l: matrix(n, 2, &g.l),
            filters: [filters(0), filters(1)],
            y_ref: g.y_ref.map(f64::from),
            u_ref: f64::from(g.u_ref),
            states,
        }
    }

    /// The controller as a discrete model from the two measurements to the command (deviations):
    /// filters, then the predictor; no direct feedthrough.
    pub fn lti(&self, dt: f64) -> Result<Lti, LtiError> {
        let filters = diag(&[cascade(&self.filters[0], dt, "attitude"), cascade(&self.filters[1], dt, "rate")]);
        let estimator = Lti {
            a: &self.a - &self.b * &self.k - &self.l * (&self.c - &self.d * &self.k),
            b: self.l.clone(),
            c: -&self.k,
            d: DMatrix::zeros(1, 2),
            dt: Some(dt),
            states: self.states.iter().map(|s| format!("{s}_estimate").into()).collect(),
            inputs: vec!["attitude".into(), "rate".into()],
            outputs: vec!["command".into()],
        };
        series(&filters, &estimator)
    }

    /// Elementwise interpolation toward `other`: `(1 - f) self + f other`, the controller fc-core
    /// runs between two schedule points.
    pub fn lerp(&self, other: &Self, f: f64) -> Self {
        let mix = |a: &DMatrix<f64>, b: &DMatrix<f64>| a * (1.0 - f) + b * f;
        let mix_filters = |a: &[Biquad], b: &[Biquad]| -> Vec<Biquad> {
            a.iter()
                .zip(b)
                .map(|(p, q)| Biquad {
                    b: [0, 1, 2].map(|i| p.b[i] * (1.0 - f) + q.b[i] * f),
                    a: [0, 1].map(|i| p.a[i] * (1.0 - f) + q.a[i] * f),
                })
                .collect()
        };
        Self {
            a: mix(&self.a, &other.a),
            b: mix(&self.b, &other.b),
            c: mix(&self.c, &other.c),
            d: mix(&self.d, &other.d),
            k: mix(&self.k, &other.k),
            l: mix(&self.l, &other.l),
            filters: [
                mix_filters(&self.filters[0], &other.filters[0]),
                mix_filters(&self.filters[1], &other.filters[1]),
            ],
            y_ref: [0, 1].map(|i| self.y_ref[i] * (1.0 - f) + other.y_ref[i] * f),
            u_ref: self.u_ref * (1.0 - f) + other.u_ref * f,
            states: self.states.clone(),
        }
    }
}
