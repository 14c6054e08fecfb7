//! Structural model updating from ground vibration tests.
//!
//! The vehicle file may mark stiffness zones (an EI factor) and joints (a rotational spring) as
//! free, and give measured free-free modes of one or more test configurations (the vehicle's
//! mass state at a flight time). The free parameters are found by damped least squares
//! (Levenberg-Marquardt, Jacobian by forward differences) on
//! - each measured frequency's relative error, `f_model / f_test - 1`,
//! - each measured shape's distance from the model's, `sqrt(1 - MAC)` times `SHAPE_WEIGHT`
//!   (MAC is quadratic near a perfect match; its root is linear, as Gauss-Newton wants),
//! - a small pull of every parameter towards the file's value, `PRIOR_WEIGHT` times the change of
//!   its logarithm, which keeps directions the test cannot see where the file put them,
//!
//! the parameters being the logarithms of the factors and stiffnesses (both stay positive, and
//! a factor of 2 weighs the same either way). Model modes are paired with measured ones by MAC
//! where a shape was measured, by order otherwise (the sensitivity-based updating of Friswell &
//! Mottershead, "Finite Element Model Updating in Structural Dynamics", 1995, ch. 7).

use crate::error::ModelError;
use crate::model::{Model, Stiffness};
use crate::modes::{self, ModeSet};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

/// Weight of a shape residual against a frequency's relative error.
const SHAPE_WEIGHT: f64 = 0.1;
/// Weight of the pull towards the file's parameters, per unit of log-parameter.
const PRIOR_WEIGHT: f64 = 1e-3;
/// Forward-difference step in log-parameter.
const STEP: f64 = 1e-5;
/// Iterations of the damped least squares, at most.
const ITERATIONS: usize = 40;
/// Relative fall of the cost below which the iteration has converged.
const CONVERGED: f64 = 1e-8;
/// Model modes solved beyond the measured count, so that pairing by MAC can choose.
const SPARE_MODES: usize = 2;

/// What the update found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Update {
    pub parameters: Vec<ParameterChange>,
    pub modes: Vec<ModeMatch>,
    pub iterations: usize,
    /// Root mean square of the relative frequency errors before and after, percent.
    pub rms_freq_error_before_pct: f64,
    pub rms_freq_error_after_pct: f64,
}

/// One free parameter, before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterChange {
    pub name: String,
    /// "EI factor" or "joint stiffness N m/rad".
    pub kind: &'static str,
    pub before: f64,
    pub after: f64,
}

/// One measured mode and the model mode it is paired with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeMatch {
    pub test_time_s: f64,
    /// Position of the measured mode in its test (1-based).
    pub measured: usize,
    /// The model's flexible mode (1-based) it pairs with after the update.
    pub model_mode: usize,
    pub measured_hz: f64,
    pub before_hz: f64,
    pub after_hz: f64,
    pub mac_before: Option<f64>,
    pub mac_after: Option<f64>,
    pub damping: Option<f64>,
}

/// The free parameters of a vehicle: (index into zones or joints, is a joint).
fn free_parameters(model: &Model) -> Vec<(usize, bool)> {
    let st = &model.vehicle.spec.structure;
    let zones = st.zones.iter().enumerate().filter(|(_, z)| z.update).map(|(i, _)| (i, false));
    zones.chain(st.joints.iter().enumerate().filter(|(_, j)| j.update).map(|(i, _)| (i, true))).collect()
}

/// The stiffness with the free parameters at `log_p`.
fn with_parameters(base: &Stiffness, free: &[(usize, bool)], log_p: &[f64]) -> Stiffness {
    let mut s = base.clone();
    for (&(i, joint), &lp) in free.iter().zip(log_p) {
        if joint {
            s.joint_stiffness_n_m_per_rad[i] = lp.exp();
        } else {
            s.zone_factors[i] = lp.exp();
        }
    }
    s
}

/// Every measured mode's model partner (mode index, frequency Hz, MAC where a shape was
/// measured), and the residuals of the fit.
#[derive(Clone)]
struct Evaluation {
    pairs: Vec<(usize, f64, Option<f64>)>,
    residuals: Vec<f64>,
}

fn evaluate(model: &Model, stiffness: &Stiffness, log_p: &[f64], log_p0: &[f64]) -> Result<Evaluation, ModelError> {
    let mut pairs = Vec::new();
    let mut residuals = Vec::new();
    for test in &model.vehicle.spec.vibration_tests {
        let count = test.modes.len() + SPARE_MODES;
        // A vibration test is on the ground: no thrust, no axial load.
        let set = modes::solve(model.beam_with(test.time_s, stiffness, false), count, test.time_s)?;
        let mut used = vec![false; set.modes.len()];
        for measured in &test.modes {
            let mac = |k: usize| {
                (!measured.shape.is_empty()).then(|| {
                    let model_shape = shape_at(&set, k, &test.shape_stations_m);
                    modes::mac(&model_shape, &measured.shape)
                })
            };
            // By MAC where a shape was measured, else the lowest unused mode.
            let k = (0..set.modes.len())
                .filter(|&k| !used[k])
                .max_by(|&a, &b| mac(a).unwrap_or(0.0).total_cmp(&mac(b).unwrap_or(0.0)).then(b.cmp(&a)))
                .unwrap_or(0);
            used[k] = true;
            let f = set.modes[k].freq_hz();
            residuals.push(f / measured.freq_hz - 1.0);
            let m = mac(k);
            if let Some(m) = m {
                residuals.push(SHAPE_WEIGHT * (1.0 - m).max(0.0).sqrt());
            }
            pairs.push((k, f, m));
        }
    }
    residuals.extend(log_p.iter().zip(log_p0).map(|(p, p0)| PRIOR_WEIGHT * (p - p0)));
    Ok(Evaluation { pairs, residuals })
}

/// Model translations of mode k at the stations.
fn shape_at(set: &ModeSet, k: usize, stations_m: &[f64]) -> Vec<f64> {
    stations_m.iter().map(|&x| set.beam.interpolate(&set.modes[k].dofs, x).0).collect()
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Updates the free parameters of `model`'s structure to its vibration tests; `None` when the
/// vehicle has no test or nothing to update.
pub fn update(model: &Model) -> Option<Result<(Stiffness, Update), ModelError>> {
    let free = free_parameters(model);
    let tests = &model.vehicle.spec.vibration_tests;
    if free.is_empty() || tests.is_empty() {
        return None;
    }
    Some(solve(model, &free))
}

fn solve(model: &Model, free: &[(usize, bool)]) -> Result<(Stiffness, Update), ModelError> {
    let base = model.stiffness.clone();
    let st = &model.vehicle.spec.structure;
    let value = |&(i, joint): &(usize, bool)| {
        if joint { base.joint_stiffness_n_m_per_rad[i] } else { base.zone_factors[i] }
    };
    let log_p0: Vec<f64> = free.iter().map(|p| value(p).ln()).collect();
    let eval = |lp: &[f64]| evaluate(model, &with_parameters(&base, free, lp), lp, &log_p0);
    let before = eval(&log_p0)?;
    let mut p = log_p0.clone();
    let mut current = before.clone();
    let mut mu = 1e-3;
    let mut iterations = 0;
    for _ in 0..ITERATIONS {
        iterations += 1;
        let r = DVector::from_column_slice(&current.residuals);
        // The Jacobian's columns by forward differences, each an independent solve (in parallel).
        let shifted = (0..p.len())
            .into_par_iter()
            .map(|c| {
                let mut q = p.clone();
                q[c] += STEP;
                eval(&q)
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        let mut j = DMatrix::zeros(r.len(), p.len());
        for (c, shifted) in shifted.iter().enumerate() {
            for (row, (a, b)) in shifted.residuals.iter().zip(&current.residuals).enumerate() {
                j[(row, c)] = (a - b) / STEP;
            }
        }
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        while mu < 1e8 {
            let mut a = jtj.clone();
            for d in 0..p.len() {
                a[(d, d)] += mu * jtj[(d, d)].max(1e-12);
            }
            let Some(delta) = a.lu().solve(&(-&g)) else { break };
            let q: Vec<f64> = p.iter().zip(delta.iter()).map(|(a, b)| a + b).collect();
            match eval(&q) {
                Ok(trial) if cost(&trial.residuals) < cost(&current.residuals) => {
                    let gain = cost(&current.residuals) - cost(&trial.residuals);
                    (p, current) = (q, trial);
                    mu = (mu / 3.0).max(1e-9);
                    improved = gain > CONVERGED * cost(&current.residuals).max(1e-30);
                    break;
                }
                _ => mu *= 4.0,
            }
        }
        if !improved {
            break;
        }
    }
    let stiffness = with_parameters(&base, free, &p);
    let rms = |e: &Evaluation| {
        let errs: Vec<f64> =
            tests_flat(model).map(|(_, _, m)| m.freq_hz).zip(&e.pairs).map(|(fm, (_, f, _))| f / fm - 1.0).collect();
        100.0 * (errs.iter().map(|x| x * x).sum::<f64>() / errs.len() as f64).sqrt()
    };
    let modes = tests_flat(model)
        .zip(before.pairs.iter().zip(&current.pairs))
        .map(|((time, k, m), (b, a))| ModeMatch {
            test_time_s: time,
            measured: k + 1,
            model_mode: a.0 + 1,
            measured_hz: m.freq_hz,
            before_hz: b.1,
            after_hz: a.1,
            mac_before: b.2,
            mac_after: a.2,
            damping: m.damping,
        })
        .collect();
    let parameters = free
        .iter()
        .zip(&p)
        .map(|(&(i, joint), &lp)| ParameterChange {
            name: if joint { st.joints[i].name.clone() } else { st.zones[i].name.clone() },
            kind: if joint { "joint stiffness N m/rad" } else { "EI factor" },
            before: value(&(i, joint)),
            after: lp.exp(),
        })
        .collect();
    let update = Update {
        parameters,
        modes,
        iterations,
        rms_freq_error_before_pct: rms(&before),
        rms_freq_error_after_pct: rms(&current),
    };
    Ok((stiffness, update))
}

/// Every measured mode of every test: (test time, position in its test, the mode).
fn tests_flat<'a>(model: &'a Model) -> impl Iterator<Item = (f64, usize, &'a crate::vehicle::spec::MeasuredMode)> {
    model
        .vehicle
        .spec
        .vibration_tests
        .iter()
        .flat_map(|t| t.modes.iter().enumerate().map(move |(k, m)| (t.time_s, k, m)))
}
