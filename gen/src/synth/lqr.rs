//! LQR and steady-state Kalman gains, continuous and discrete, in python-control's conventions.
//!
//! - `lqr`: minimizes `int x^T Q x + u^T R u + 2 x^T N u`; `K = R^-1 (B^T X + N^T)`, from the CARE
//!   with `A - B R^-1 N^T` and `Q - N R^-1 N^T`; closed loop `A - B K`.
//! - `dlqr`: `K = (R + B^T X B)^-1 (B^T X A + N^T)` from the DARE; closed loop `A - B K`.
//! - `kalman` (`lqe`): by duality, `P` from the CARE of `(A^T, C^T)` with `G Qn G^T`,
//!   `L = P C^T Rn^-1`; estimator `A - L C`.
//! - `dkalman` (`dlqe`): `P` the predicted covariance from the DARE of `(A^T, C^T)`,
//!   `L = A P C^T (C P C^T + Rn)^-1` (the gain on the innovation after the prediction);
//!   estimator `A - L C`.
//!
//! Problems are JSON (`{"A","B","Q","R","N"}` or `{"A","C","G","Qn","Rn"}`); every field is
//! checked for shape and finiteness, and every Riccati solve for the conditions in `riccati`.

use crate::linalg::riccati::{self, RiccatiError};
use crate::lti::{LtiError, rows, sorted_eigenvalues};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthError {
    #[error("field `{0}`: {1}")]
    Field(String, String),
    #[error(transparent)]
    Riccati(#[from] RiccatiError),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RegulatorJson {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "Q")]
    q: Vec<Vec<f64>>,
    #[serde(rename = "R")]
    r: Vec<Vec<f64>>,
    #[serde(rename = "N", default)]
    n: Option<Vec<Vec<f64>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EstimatorJson {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    #[serde(rename = "G")]
    g: Vec<Vec<f64>>,
    #[serde(rename = "Qn")]
    qn: Vec<Vec<f64>>,
    #[serde(rename = "Rn")]
    rn: Vec<Vec<f64>>,
}

/// `{"K","X","closed_loop_poles","residual"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Regulator {
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
    #[serde(rename = "X")]
    pub x: Vec<Vec<f64>>,
    pub closed_loop_poles: Vec<[f64; 2]>,
    pub residual: f64,
}

/// `{"L","P","estimator_poles","residual"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimator {
    #[serde(rename = "L")]
    pub l: Vec<Vec<f64>>,
    #[serde(rename = "P")]
    pub p: Vec<Vec<f64>>,
    pub estimator_poles: Vec<[f64; 2]>,
    pub residual: f64,
}

fn matrix(field: &str, data: &[Vec<f64>], shape: (Option<usize>, Option<usize>)) -> Result<DMatrix<f64>, SynthError> {
    crate::lti::matrix(field, data, shape.0, shape.1).map_err(|e| match e {
        LtiError::Field { field, reason } => SynthError::Field(field, reason),
        other => SynthError::Field(field.into(), other.to_string()),
    })
}

fn poles(m: &DMatrix<f64>) -> Vec<[f64; 2]> {
    sorted_eigenvalues(m).iter().map(|p| [p.re, p.im]).collect()
}

fn inverse(field: &str, m: &DMatrix<f64>) -> Result<DMatrix<f64>, SynthError> {
    m.clone().try_inverse().ok_or_else(|| SynthError::Field(field.into(), "is singular".into()))
}

/// The regulator problem's matrices.
struct Regulation {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    n: DMatrix<f64>,
}

fn parse_regulator(text: &str) -> Result<Regulation, SynthError> {
    let p: RegulatorJson =
        serde_json::from_str(text).map_err(|e| SynthError::Field("problem".into(), e.to_string()))?;
    let a = matrix("A", &p.a, (None, Some(p.a.len())))?;
    let nx = a.nrows();
    let b = matrix("B", &p.b, (Some(nx), None))?;
    let nu = b.ncols();
    let q = matrix("Q", &p.q, (Some(nx), Some(nx)))?;
    let r = matrix("R", &p.r, (Some(nu), Some(nu)))?;
    let n = match &p.n {
        Some(n) => matrix("N", n, (Some(nx), Some(nu)))?,
        None => DMatrix::zeros(nx, nu),
    };
    Ok(Regulation { a, b, q, r, n })
}

/// The regulator problem with its cross term N removed, in the form both Riccati equations take.
struct Decoupled {
    /// `A - B R^-1 N^T`.
    a: DMatrix<f64>,
    /// `B R^-1 B^T`.
    g: DMatrix<f64>,
    /// `Q - N R^-1 N^T`.
    q: DMatrix<f64>,
    r_inv: DMatrix<f64>,
}

impl Regulation {
    /// The discrete gain and the DARE solution.
    fn discrete(&self) -> Result<(DMatrix<f64>, riccati::Solution), SynthError> {
        let d = self.without_cross_term()?;
        let s = riccati::dare(&d.a, &d.g, &d.q)?;
        let k = inverse("R + B^T X B", &(&self.r + self.b.transpose() * &s.x * &self.b))?
            * (self.b.transpose() * &s.x * &self.a + self.n.transpose());
        Ok((k, s))
    }

    fn without_cross_term(&self) -> Result<Decoupled, SynthError> {
        let r_inv = inverse("R", &self.r)?;
        let a = &self.a - &self.b * &r_inv * self.n.transpose();
        let g = &self.b * &r_inv * self.b.transpose();
        let q = &self.q - &self.n * &r_inv * self.n.transpose();
        Ok(Decoupled { a, g, q, r_inv })
    }
}

/// Continuous LQR from a JSON problem.
pub fn lqr(text: &str) -> Result<Regulator, SynthError> {
    let p = parse_regulator(text)?;
    let d = p.without_cross_term()?;
    let s = riccati::care(&d.a, &d.g, &d.q)?;
    let k = &d.r_inv * (p.b.transpose() * &s.x + p.n.transpose());
    Ok(Regulator { closed_loop_poles: poles(&(&p.a - &p.b * &k)), k: rows(&k), x: rows(&s.x), residual: s.residual })
}

/// Discrete LQR from a JSON problem.
pub fn dlqr(text: &str) -> Result<Regulator, SynthError> {
    let p = parse_regulator(text)?;
    let (k, s) = p.discrete()?;
    Ok(Regulator { closed_loop_poles: poles(&(&p.a - &p.b * &k)), k: rows(&k), x: rows(&s.x), residual: s.residual })
}

/// Discrete LQR gain K (`u = -K x`) of `(A, B)` with weights Q, R (no cross term).
pub fn dlqr_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, SynthError> {
    let n = DMatrix::zeros(b.nrows(), b.ncols());
    let p = Regulation { a: a.clone(), b: b.clone(), q: q.clone(), r: r.clone(), n };
    Ok(p.discrete()?.0)
}

/// The estimator problem: A, C, the process noise `G Qn G^T` and the measurement noise Rn.
struct Estimation {
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    w: DMatrix<f64>,
    rn: DMatrix<f64>,
}

fn parse_estimator(text: &str) -> Result<Estimation, SynthError> {
    let p: EstimatorJson =
        serde_json::from_str(text).map_err(|e| SynthError::Field("problem".into(), e.to_string()))?;
    let a = matrix("A", &p.a, (None, Some(p.a.len())))?;
    let nx = a.nrows();
    let c = matrix("C", &p.c, (None, Some(nx)))?;
    let g = matrix("G", &p.g, (Some(nx), None))?;
    let qn = matrix("Qn", &p.qn, (Some(g.ncols()), Some(g.ncols())))?;
    let rn = matrix("Rn", &p.rn, (Some(c.nrows()), Some(c.nrows())))?;
    Ok(Estimation { w: &g * qn * g.transpose(), a, c, rn })
}

/// Continuous steady-state Kalman filter from a JSON problem.
pub fn kalman(text: &str) -> Result<Estimator, SynthError> {
    let Estimation { a, c, w, rn } = parse_estimator(text)?;
    let rn_inv = inverse("Rn", &rn)?;
    let s = riccati::care(&a.transpose(), &(c.transpose() * &rn_inv * &c), &w)?;
    let l = &s.x * c.transpose() * rn_inv;
    Ok(Estimator { estimator_poles: poles(&(&a - &l * &c)), l: rows(&l), p: rows(&s.x), residual: s.residual })
}

/// Discrete steady-state Kalman filter (python-control `dlqe`) from a JSON problem.
pub fn dkalman(text: &str) -> Result<Estimator, SynthError> {
    let e = parse_estimator(text)?;
    let (l, s) = e.discrete()?;
    Ok(Estimator { estimator_poles: poles(&(&e.a - &l * &e.c)), l: rows(&l), p: rows(&s.x), residual: s.residual })
}

/// Discrete steady-state Kalman gain of the predictor `x' = A x + B u + L (y - C x)`, for process
/// noise covariance W (on the states) and measurement noise covariance Rn.
pub fn dkalman_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    w: &DMatrix<f64>,
    rn: &DMatrix<f64>,
) -> Result<DMatrix<f64>, SynthError> {
    let e = Estimation { a: a.clone(), c: c.clone(), w: w.clone(), rn: rn.clone() };
    Ok(e.discrete()?.0)
}

impl Estimation {
    /// The predictor gain and the DARE solution (the predicted covariance).
    fn discrete(&self) -> Result<(DMatrix<f64>, riccati::Solution), SynthError> {
        let rn_inv = inverse("Rn", &self.rn)?;
        let s = riccati::dare(&self.a.transpose(), &(self.c.transpose() * &rn_inv * &self.c), &self.w)?;
        let innovation = inverse("C P C^T + Rn", &(&self.c * &s.x * self.c.transpose() + &self.rn))?;
        Ok((&self.a * &s.x * self.c.transpose() * innovation, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: &[Vec<f64>], want: &[f64], tol: f64) {
        let flat: Vec<f64> = got.iter().flatten().copied().collect();
        assert_eq!(flat.len(), want.len());
        for (g, w) in flat.iter().zip(want) {
            assert!((g - w).abs() <= tol * w.abs().max(1.0), "{flat:?} vs {want:?}");
        }
    }

    #[test]
    fn slicot_and_python_control_regulators() {
        // SLICOT SB02OD example: double integrator, Q = I, R = 1.
        let r = lqr(r#"{"A":[[0,1],[0,0]],"B":[[0],[1]],"Q":[[1,0],[0,1]],"R":[[1]]}"#).unwrap();
        close(&r.x, &[1.732050807569, 1.0, 1.0, 1.732050807569], 1e-11);
        close(&r.k, &[1.0, 1.732050807569], 1e-11);
        let mut p = r.closed_loop_poles.clone();
        p.sort_by(|a, b| a[1].total_cmp(&b[1]));
        assert!((p[0][0] + 0.8660254038).abs() < 1e-9 && (p[0][1] + 0.5).abs() < 1e-9);
        // python-control: scalar, X = sqrt(20), K = sqrt(5).
        let r = lqr(r#"{"A":[[0]],"B":[[1]],"Q":[[10]],"R":[[2]]}"#).unwrap();
        close(&r.x, &[4.472135954999579], 1e-13);
        close(&r.k, &[2.23606797749979], 1e-13);
        // ZOH double integrator at 0.1 s (scipy and SLICOT agree to 3e-13).
        let r = dlqr(r#"{"A":[[1,0.1],[0,1]],"B":[[0.005],[0.1]],"Q":[[1,0],[0,1]],"R":[[1]]}"#).unwrap();
        close(&r.k, &[0.917074563114, 1.635596185047], 1e-11);
        close(&r.x, &[17.834931322189, 10.012492197251, 10.012492197251, 17.856586460329], 1e-11);
        let mut p = r.closed_loop_poles.clone();
        p.sort_by(|a, b| a[1].total_cmp(&b[1]));
        assert!((p[1][0] - 0.91592750434).abs() < 1e-10 && (p[1][1] - 0.045853692377).abs() < 1e-10);
    }

    #[test]
    fn kalman_filters_by_duality_and_dlqe_convention() {
        let e = kalman(r#"{"A":[[0,1],[0,0]],"C":[[1,0]],"G":[[0],[1]],"Qn":[[1]],"Rn":[[1]]}"#).unwrap();
        // The reference gives sqrt(2) as 1.414213562373.
        let r2 = std::f64::consts::SQRT_2;
        close(&e.l, &[r2, 1.0], 1e-11);
        close(&e.p, &[r2, 1.0, 1.0, r2], 1e-11);
        let e =
            dkalman(r#"{"A":[[1,0.1],[0,1]],"C":[[1,0]],"G":[[1,0],[0,1]],"Qn":[[0.0001,0],[0,0.01]],"Rn":[[0.01]]}"#)
                .unwrap();
        close(&e.l, &[0.448141541066, 0.794552522616], 1e-10);
        close(&e.p, &[0.00583998545, 0.012585700398, 0.012585700398, 0.056401751717], 1e-9);
    }

    #[test]
    fn bad_problems_name_the_field() {
        let e = lqr(r#"{"A":[[0,1],[0,0]],"B":[[0],[1]],"Q":[[1,0],[0,1]],"R":[[0]]}"#).unwrap_err();
        assert!(e.to_string().contains("`R`: is singular"), "{e}");
        let e = lqr(r#"{"A":[[0,1],[0,0]],"B":[[0],[1]],"Q":[[1]],"R":[[1]]}"#).unwrap_err();
        assert!(e.to_string().contains("`Q`: has 1 rows, expected 2"), "{e}");
    }
}
