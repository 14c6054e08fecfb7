//! The state-space model every linear model of the tool is: `gen linearize`'s models of this
//! plant and everything the LTI toolbox in `gen` builds from them (loops, design models,
//! controllers) or reads from a user's JSON file.
//!
//! Each state, input and output carries its role (`Signal`): the attitude and rate of a plane, a
//! bending mode, a slosh pendulum, an engine's gimbal, a sensor's reading and its filters, a
//! command, the wind. Code that needs "the attitude state" or "every bending mode" matches on the
//! role, so adding a kind of signal is a change the compiler walks through; the names in the JSON
//! form are the roles' spelling (`Display`), and a model read from JSON has named signals only.
//!
//! The JSON form is `{"A":[[..]],"B":[[..]],"C":[[..]],"D":[[..]],"dt":null,"states":[..],
//! "inputs":[..],"outputs":[..]}` (row-major; `dt` null or absent for continuous time) or a SISO
//! transfer function `{"num":[..],"den":[..],"dt":..}` (descending powers), which becomes the
//! controllable canonical realization. Loading checks every dimension and value and names the
//! field that is wrong; names default to `x1`, `u1`, `y1`.

use crate::linearize::Plane;
use crate::vehicle::spec::SensorKind;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::fmt;

/// An engine, sensor or vortex load of the vehicle file: its index there and its name with
/// spaces as underscores (the spelling in signal names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Part {
    pub index: usize,
    pub label: String,
}

impl Part {
    pub fn new(index: usize, name: &str) -> Self {
        Self { index, label: name.replace(' ', "_") }
    }
}

/// A stage of a sensor's filtering before the controller samples it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterStage {
    /// The analog anti-alias filter (second order): its output and its rate.
    AntiAlias,
    AntiAliasRate,
    /// The sensor's own first-order low-pass.
    Bandwidth,
}

/// What a state, input or output of a linear model is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Signal {
    /// A small rotation of the body from its attitude at the operating point, rad.
    Attitude(Plane),
    /// The body rate, rad/s.
    Rate(Plane),
    /// The inertial velocity along the plane's lateral body axis, m/s.
    Velocity(Plane),
    /// The lateral drift along the same axis, m.
    Drift(Plane),
    /// Bending mode `mode` (from 1): the modal coordinate, or its rate.
    Bending { plane: Plane, mode: usize, rate: bool },
    /// A slosh pendulum (tank label, harmonic from 1): its lateral displacement, m, or its rate.
    Slosh { plane: Plane, tank: String, harmonic: usize, rate: bool },
    /// An engine's gimbal angle (rad), or its rate.
    Gimbal { plane: Plane, engine: Part, rate: bool },
    /// A compliant actuator's nozzle angle (rad), or its rate.
    Nozzle { plane: Plane, engine: Part, rate: bool },
    /// A state of a sensor's filters.
    SensorFilter { plane: Plane, sensor: Part, stage: FilterStage },
    /// The gimbal command of one engine, or (`None`) the one command a plane loop sends every
    /// burning engine, rad.
    GimbalCommand { plane: Plane, engine: Option<Part> },
    /// The wind angle of attack, rad.
    WindAlpha(Plane),
    /// A vortex load's lateral force, N.
    Vortex { plane: Plane, load: Part },
    /// A sensor's reading.
    Measurement { plane: Plane, sensor: Part, kind: SensorKind },
    /// The rigid angle of attack (sideslip in yaw), rad.
    AngleOfAttack(Plane),
    /// Anything else: a user's model, a controller's or filter's own signals.
    Named(String),
}

/// A plane's spelling in signal names.
pub fn plane_name(plane: Plane) -> &'static str {
    match plane {
        Plane::Pitch => "pitch",
        Plane::Yaw => "yaw",
    }
}

impl Signal {
    /// The plane of a physical signal (`None` for a named one).
    pub fn plane(&self) -> Option<Plane> {
        use Signal::*;
        match self {
            Attitude(p) | Rate(p) | Velocity(p) | Drift(p) | WindAlpha(p) | AngleOfAttack(p) => Some(*p),
            Bending { plane, .. }
            | Slosh { plane, .. }
            | Gimbal { plane, .. }
            | Nozzle { plane, .. }
            | SensorFilter { plane, .. }
            | GimbalCommand { plane, .. }
            | Vortex { plane, .. }
            | Measurement { plane, .. } => Some(*plane),
            Named(_) => None,
        }
    }
}

impl Signal {
    /// The rate of an oscillator's coordinate (bending mode, slosh pendulum, gimbal, nozzle): in
    /// a linearization the state right after it.
    pub fn rate(&self) -> Option<Signal> {
        use Signal::*;
        let mut of = self.clone();
        match &mut of {
            Bending { rate, .. } | Slosh { rate, .. } | Gimbal { rate, .. } | Nozzle { rate, .. } if !*rate => {
                *rate = true;
            }
            _ => return None,
        }
        Some(of)
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Signal::*;
        let p = self.plane().map_or("", plane_name);
        let dot = |rate: bool| if rate { "_dot" } else { "" };
        match self {
            Attitude(_) => write!(f, "theta_{p}_rad"),
            Rate(_) => write!(f, "rate_{p}_rad_s"),
            Velocity(_) => write!(f, "v_{p}_m_s"),
            Drift(_) => write!(f, "drift_{p}_m"),
            Bending { mode, rate, .. } => write!(f, "eta{}_{p}_{mode}", dot(*rate)),
            Slosh { tank, harmonic, rate: false, .. } => write!(f, "slosh_{p}_m_{tank}_{harmonic}"),
            Slosh { tank, harmonic, rate: true, .. } => write!(f, "slosh_dot_{p}_m_s_{tank}_{harmonic}"),
            Gimbal { engine, rate: false, .. } => write!(f, "gimbal_{p}_rad_{}", engine.label),
            Gimbal { engine, rate: true, .. } => write!(f, "gimbal_rate_{p}_rad_s_{}", engine.label),
            Nozzle { engine, rate: false, .. } => write!(f, "nozzle_{p}_rad_{}", engine.label),
            Nozzle { engine, rate: true, .. } => write!(f, "nozzle_rate_{p}_rad_s_{}", engine.label),
            SensorFilter { sensor, stage, .. } => {
                let stage = match stage {
                    FilterStage::AntiAlias => "anti_alias",
                    FilterStage::AntiAliasRate => "anti_alias_rate",
                    FilterStage::Bandwidth => "bandwidth",
                };
                write!(f, "sensor_{p}_{}_{stage}", sensor.label)
            }
            GimbalCommand { engine: None, .. } => write!(f, "gimbal_cmd_{p}_rad"),
            GimbalCommand { engine: Some(e), .. } => write!(f, "gimbal_cmd_{p}_rad_{}", e.label),
            WindAlpha(_) => write!(f, "wind_alpha_{p}_rad"),
            Vortex { load, .. } => write!(f, "vortex_{p}_n_{}", load.label),
            Measurement { sensor, kind, .. } => {
                let unit = match kind {
                    SensorKind::Ins => "rad",
                    SensorKind::RateGyro => "rate_rad_s",
                    SensorKind::Accelerometer => "accel_m_s2",
                };
                write!(f, "{}_{p}_{unit}", sensor.label)
            }
            AngleOfAttack(_) => write!(f, "alpha_{p}_rad"),
            Named(name) => f.write_str(name),
        }
    }
}

impl Serialize for Signal {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl From<String> for Signal {
    fn from(name: String) -> Self {
        Signal::Named(name)
    }
}

impl From<&str> for Signal {
    fn from(name: &str) -> Self {
        Signal::Named(name.to_owned())
    }
}

/// The signals' names, comma-separated (for messages).
pub fn joined(signals: &[Signal]) -> String {
    signals.iter().map(Signal::to_string).collect::<Vec<_>>().join(", ")
}

/// The index of the signal spelled `name` (how a user's names select signals).
pub fn position_of(signals: &[Signal], name: &str) -> Option<usize> {
    signals.iter().position(|s| s.to_string() == name)
}

/// A state-space model.
#[derive(Debug, Clone, PartialEq)]
pub struct Lti {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// Sample time in seconds; `None` for continuous time.
    pub dt: Option<f64>,
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub outputs: Vec<Signal>,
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
    pub states: &'a [Signal],
    pub inputs: &'a [Signal],
    pub outputs: &'a [Signal],
}

/// The rows of a matrix, for JSON.
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

/// Builds a matrix from JSON rows, checking shape and values; errors name the field.
pub fn matrix(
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

fn names(given: Option<Vec<String>>, prefix: &str, n: usize, field: &str) -> Result<Vec<Signal>, LtiError> {
    match given {
        Some(v) if v.len() != n => {
            Err(LtiError::Field { field: field.to_owned(), reason: format!("has {} names for {n} entries", v.len()) })
        }
        Some(v) => Ok(v.into_iter().map(Signal::Named).collect()),
        None => Ok((1..=n).map(|i| Signal::Named(format!("{prefix}{i}"))).collect()),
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
            states: (1..=n).map(|i| Signal::Named(format!("x{i}"))).collect(),
            inputs: vec!["u1".into()],
            outputs: vec!["y1".into()],
        })
    }

    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// The oscillators (coordinate and its rate in the next state) whose coordinate is of a kind:
    /// the index of each coordinate.
    pub fn oscillators(&self, kind: impl Fn(&Signal) -> bool) -> Vec<usize> {
        (0..self.order().saturating_sub(1))
            .filter(|&i| kind(&self.states[i]) && self.states[i].rate().as_ref() == Some(&self.states[i + 1]))
            .collect()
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transfer_function_realization_has_the_same_response() {
        // (s + 2) / (s^2 + 3 s + 2) at s = 0: 1.
        let sys = Lti::from_tf(&[1.0, 2.0], &[1.0, 3.0, 2.0], None).unwrap();
        let g0 = -(&sys.c * sys.a.clone().try_inverse().unwrap() * &sys.b)[(0, 0)] + sys.d[(0, 0)];
        assert!((g0 - 1.0).abs() < 1e-12);
        let mut p: Vec<f64> = sys.a.complex_eigenvalues().iter().map(|z| z.re).collect();
        p.sort_by(f64::total_cmp);
        assert!((p[0] + 2.0).abs() < 1e-12 && (p[1] + 1.0).abs() < 1e-12);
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

    #[test]
    fn signals_are_spelled_as_the_json_names() {
        let engine = Part::new(0, "S1 engine cluster");
        let sensor = Part::new(1, "aft gyro");
        let cases = [
            (Signal::Attitude(Plane::Pitch), "theta_pitch_rad"),
            (Signal::Rate(Plane::Yaw), "rate_yaw_rad_s"),
            (Signal::Bending { plane: Plane::Pitch, mode: 2, rate: true }, "eta_dot_pitch_2"),
            (
                Signal::Slosh { plane: Plane::Yaw, tank: "S2_LOX".into(), harmonic: 1, rate: true },
                "slosh_dot_yaw_m_s_S2_LOX_1",
            ),
            (
                Signal::Gimbal { plane: Plane::Pitch, engine: engine.clone(), rate: true },
                "gimbal_rate_pitch_rad_s_S1_engine_cluster",
            ),
            (
                Signal::Nozzle { plane: Plane::Yaw, engine: engine.clone(), rate: false },
                "nozzle_yaw_rad_S1_engine_cluster",
            ),
            (
                Signal::GimbalCommand { plane: Plane::Pitch, engine: Some(engine) },
                "gimbal_cmd_pitch_rad_S1_engine_cluster",
            ),
            (Signal::GimbalCommand { plane: Plane::Pitch, engine: None }, "gimbal_cmd_pitch_rad"),
            (
                Signal::SensorFilter { plane: Plane::Pitch, sensor: sensor.clone(), stage: FilterStage::AntiAliasRate },
                "sensor_pitch_aft_gyro_anti_alias_rate",
            ),
            (Signal::Measurement { plane: Plane::Yaw, sensor, kind: SensorKind::RateGyro }, "aft_gyro_yaw_rate_rad_s"),
            (Signal::AngleOfAttack(Plane::Yaw), "alpha_yaw_rad"),
        ];
        for (signal, name) in cases {
            assert_eq!(signal.to_string(), name);
        }
    }

    #[test]
    fn only_an_oscillators_coordinate_has_a_rate_and_names_select_by_spelling() {
        let gimbal = |rate| Signal::Gimbal { plane: Plane::Yaw, engine: Part::new(1, "E"), rate };
        assert_eq!(gimbal(false).rate(), Some(gimbal(true)));
        assert_eq!(gimbal(true).rate(), None);
        // The body rate is a state of its own, not an oscillator's; a named signal has no role.
        assert_eq!(Signal::Attitude(Plane::Pitch).rate(), None);
        assert_eq!(Signal::from("eta_pitch_1").rate(), None);
        let signals = [Signal::Attitude(Plane::Pitch), gimbal(false)];
        assert_eq!(position_of(&signals, "gimbal_yaw_rad_E"), Some(1));
        assert_eq!(position_of(&signals, "gimbal_yaw_rad"), None);
    }
}
