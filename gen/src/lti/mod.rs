//! Linear time-invariant models: the JSON form users bring and the toolbox works on.
//!
//! A model is `{"A":[[..]],"B":[[..]],"C":[[..]],"D":[[..]],"dt":null,"states":[..],
//! "inputs":[..],"outputs":[..]}` (row-major; `dt` null or absent for continuous time) or a SISO
//! transfer function `{"num":[..],"den":[..],"dt":..}` (descending powers), which becomes the
//! controllable canonical realization. Loading checks every dimension and value and names the
//! field that is wrong; names default to `x1`, `u1`, `y1`.

pub mod c2d;
pub mod connect;
pub mod ctrb;
pub mod fixtures;
pub mod freqresp;
pub mod influence;
pub mod margins;
pub mod partition;
pub mod reduce;
pub mod show;
pub mod zeros;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// A state-space model.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// Sample time in seconds; `None` for continuous time.
    pub dt: Option<f64>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

/// Why a model is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    #[error("field `{field}`: {reason}")]
    Field { field: String, reason: String },
    #[error("not a state-space model ({{A,B,C,D}}) nor a transfer function ({{num,den}}): {0}")]
    Format(String),
    #[error("{0}")]
    Unsupported(String),
    #[error("the response is singular at {0}: an evaluation point lies on a pole")]
    OnPole(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SsJson {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    #[serde(rename = "D", default)]
    d: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    dt: Option<f64>,
    #[serde(default)]
    states: Option<Vec<String>>,
    #[serde(default)]
    inputs: Option<Vec<String>>,
    #[serde(default)]
    outputs: Option<Vec<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TfJson {
    num: Vec<f64>,
    den: Vec<f64>,
    #[serde(default)]
    dt: Option<f64>,
}

/// The JSON form written by the toolbox.
#[derive(Debug, Serialize)]
pub struct LtiJson<'a> {
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
    pub dt: Option<f64>,
    pub states: &'a [String],
    pub inputs: &'a [String],
    pub outputs: &'a [String],
}

/// The rows of a matrix, for JSON.
pub(crate) fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

/// Builds a matrix from JSON rows, checking shape and values; errors name the field.
pub(crate) fn matrix(
    field: &str,
    data: &[Vec<f64>],
    rows_expected: Option<usize>,
    cols_expected: Option<usize>,
) -> Result<DMatrix<f64>, LtiError> {
    let err = |reason: String| LtiError::Field { field: field.to_owned(), reason };
    let r = data.len();
    let c = data.first().map_or(0, Vec::len);
    if let Some(re) = rows_expected
        && r != re
    {
        return Err(err(format!("has {r} rows, expected {re}")));
    }
    for (i, row) in data.iter().enumerate() {
        if row.len() != c {
            return Err(err(format!("row {i} has {} columns, row 0 has {c}", row.len())));
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(err(format!("entry [{i}][{j}] is not finite")));
        }
    }
    if let Some(ce) = cols_expected
        && c != ce
        && r > 0
    {
        return Err(err(format!("has {c} columns, expected {ce}")));
    }
    Ok(DMatrix::from_fn(r, c, |i, j| data[i][j]))
}

fn names(given: Option<Vec<String>>, prefix: &str, n: usize, field: &str) -> Result<Vec<String>, LtiError> {
    match given {
        Some(v) if v.len() != n => {
            Err(LtiError::Field { field: field.to_owned(), reason: format!("has {} names for {n} entries", v.len()) })
        }
        Some(v) => Ok(v),
        None => Ok((1..=n).map(|i| format!("{prefix}{i}")).collect()),
    }
}

fn check_dt(dt: Option<f64>) -> Result<Option<f64>, LtiError> {
    match dt {
        Some(t) if !(t.is_finite() && t > 0.0) => {
            Err(LtiError::Field { field: "dt".into(), reason: format!("{t} must be a positive sample time or null") })
        }
        other => Ok(other),
    }
}

impl Lti {
    /// Parses JSON text: state space or transfer function.
    pub fn from_json(text: &str) -> Result<Self, LtiError> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| LtiError::Format(e.to_string()))?;
        if value.get("num").is_some() {
            let tf: TfJson = serde_json::from_value(value).map_err(|e| LtiError::Format(e.to_string()))?;
            return Self::from_tf(&tf.num, &tf.den, check_dt(tf.dt)?);
        }
        let ss: SsJson = serde_json::from_value(value).map_err(|e| LtiError::Format(e.to_string()))?;
        let a = matrix("A", &ss.a, None, Some(ss.a.len()))?;
        let n = a.nrows();
        let b = matrix("B", &ss.b, Some(n), None)?;
        let c = matrix("C", &ss.c, None, Some(n))?;
        let (m, p) = (b.ncols(), c.nrows());
        let d = match &ss.d {
            Some(d) => matrix("D", d, Some(p), Some(m))?,
            None => DMatrix::zeros(p, m),
        };
        Ok(Self {
            a,
            b,
            c,
            d,
            dt: check_dt(ss.dt)?,
            states: names(ss.states, "x", n, "states")?,
            inputs: names(ss.inputs, "u", m, "inputs")?,
            outputs: names(ss.outputs, "y", p, "outputs")?,
        })
    }

    /// Controllable canonical realization of `num(s)/den(s)` (descending powers, proper).
    pub fn from_tf(num: &[f64], den: &[f64], dt: Option<f64>) -> Result<Self, LtiError> {
        let field = |f: &str, reason: &str| LtiError::Field { field: f.to_owned(), reason: reason.to_owned() };
        if num.iter().chain(den).any(|v| !v.is_finite()) {
            return Err(field("num/den", "coefficients must be finite"));
        }
        let den: Vec<f64> = den.iter().copied().skip_while(|&v| v == 0.0).collect();
        let num: Vec<f64> = num.iter().copied().skip_while(|&v| v == 0.0).collect();
        if den.is_empty() {
            return Err(field("den", "is zero"));
        }
        if num.len() > den.len() {
            return Err(field("num", "improper transfer function: numerator degree above the denominator's"));
        }
        let n = den.len() - 1;
        let lead = den[0];
        let a_coef: Vec<f64> = den[1..].iter().map(|v| v / lead).collect();
        let mut b_full = vec![0.0; n + 1];
        for (i, v) in num.iter().enumerate() {
            b_full[n + 1 - num.len() + i] = v / lead;
        }
        let d0 = b_full[0];
        let mut a = DMatrix::zeros(n, n);
        for j in 0..n {
            a[(0, j)] = -a_coef[j];
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        let mut b = DMatrix::zeros(n, 1);
        if n > 0 {
            b[(0, 0)] = 1.0;
        }
        let c = DMatrix::from_fn(1, n, |_, j| b_full[j + 1] - d0 * a_coef[j]);
        Ok(Self {
            a,
            b,
            c,
            d: DMatrix::from_element(1, 1, d0),
            dt,
            states: (1..=n).map(|i| format!("x{i}")).collect(),
            inputs: vec!["u1".into()],
            outputs: vec!["y1".into()],
        })
    }

    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Whether the model is single-input single-output.
    pub fn is_siso(&self) -> bool {
        self.b.ncols() == 1 && self.c.nrows() == 1
    }

    /// The JSON form.
    pub fn to_json(&self) -> LtiJson<'_> {
        LtiJson {
            a: rows(&self.a),
            b: rows(&self.b),
            c: rows(&self.c),
            d: rows(&self.d),
            dt: self.dt,
            states: &self.states,
            inputs: &self.inputs,
            outputs: &self.outputs,
        }
    }

    /// Eigenvalues of A (the poles), sorted by real part then imaginary part.
    pub fn poles(&self) -> Vec<nalgebra::Complex<f64>> {
        sorted_eigenvalues(&self.a)
    }

    /// Whether every pole is strictly stable (left half-plane, or inside the unit circle).
    pub fn is_stable(poles: &[nalgebra::Complex<f64>], dt: Option<f64>) -> bool {
        match dt {
            None => poles.iter().all(|p| p.re < 0.0),
            Some(_) => poles.iter().all(|p| p.norm() < 1.0),
        }
    }
}

pub use crate::linalg::sorted_eigenvalues;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_function_realization_has_the_same_response() {
        // (s + 2) / (s^2 + 3 s + 2) at s = 0: 1.
        let sys = Lti::from_tf(&[1.0, 2.0], &[1.0, 3.0, 2.0], None).unwrap();
        let g0 = -(&sys.c * sys.a.clone().try_inverse().unwrap() * &sys.b)[(0, 0)] + sys.d[(0, 0)];
        assert!((g0 - 1.0).abs() < 1e-12);
        let p = sys.poles();
        assert!((p[0].re + 2.0).abs() < 1e-12 && (p[1].re + 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_models_name_the_field() {
        let e = Lti::from_json(r#"{"A":[[1,2]],"B":[[1]],"C":[[1]]}"#).unwrap_err();
        assert!(e.to_string().contains("`A`"), "{e}");
        let e = Lti::from_json(r#"{"A":[[1]],"B":[[1],[2]],"C":[[1]]}"#).unwrap_err();
        assert!(e.to_string().contains("`B`: has 2 rows, expected 1"), "{e}");
        let e = Lti::from_json(r#"{"A":[[1]],"B":[[1]],"C":[[1]],"D":[[1,2]]}"#).unwrap_err();
        assert!(e.to_string().contains("`D`"), "{e}");
        let e = Lti::from_json(r#"{"num":[1,2,3],"den":[1,2]}"#).unwrap_err();
        assert!(e.to_string().contains("improper"), "{e}");
        let e = Lti::from_json(r#"{"A":[[1]],"B":[[1]],"C":[[1]],"dt":-1}"#).unwrap_err();
        assert!(e.to_string().contains("`dt`"), "{e}");
    }
}
