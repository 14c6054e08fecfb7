//! Dispersions: the vehicle's uncertain parameters, defined once with their distributions.
//!
//! `gen design` verifies the controller at each parameter's extremes one at a time and on
//! combined draws of all of them (a frequency-domain Monte Carlo); a campaign of dispersed flights
//! is to draw from the same table. Each parameter is a factor on its nominal value (1), but for
//! the centre of pressure, a shift in metres aft (nominal 0). Defaults, from launch-vehicle
//! practice before flight (the anchors; Frosch & Vallely, *Saturn AS-501/S-IC flight
//! control system design*, J. Spacecraft 4, 1967, carried similar bands): bending frequencies
//! +-20 %, modal and slosh damping down to half, slosh frequencies and masses +-10 %, actuator
//! bandwidth down to 70 %, thrust +-5 % (a truncated normal of sigma 1/60), pitch and yaw inertia
//! +-10 %, normal-force slope +-20 % and centre of pressure +-0.5 m. A distribution whose bounds
//! are both nominal switches its parameter off.
//! A flight campaign (`gen montecarlo`) also draws what only a flight has ([`FlightParameter`]),
//! and flies each draw on [`dispersed_coefficients`] with a `scenario::Perturbation`.

use crate::coefficients::{Coefficients, ModeGrid};
use crate::model::{AeroError, Model};
use crate::vehicle::spec::SensorKind;
use rand::Rng;
use rand_distr::{Distribution as _, StandardNormal, StandardUniform};
use serde::{Deserialize, Serialize};

/// How one parameter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "distribution", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    Uniform {
        low: f64,
        high: f64,
    },
    Normal {
        mean: f64,
        sigma: f64,
    },
    /// A normal distribution restricted to `[low, high]` (drawn by rejection).
    TruncatedNormal {
        mean: f64,
        sigma: f64,
        low: f64,
        high: f64,
    },
}

/// Standard deviations a normal distribution's extremes lie from its mean.
pub const NORMAL_EXTREME_SIGMAS: f64 = 3.0;

impl Distribution {
    /// The values a one-at-a-time study takes: the bounds, or the mean +- 3 sigma.
    pub fn extremes(&self) -> [f64; 2] {
        match *self {
            Self::Uniform { low, high } | Self::TruncatedNormal { low, high, .. } => [low, high],
            Self::Normal { mean, sigma } => {
                [mean - NORMAL_EXTREME_SIGMAS * sigma, mean + NORMAL_EXTREME_SIGMAS * sigma]
            }
        }
    }

    /// One draw.
    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        match *self {
            Self::Uniform { low, high } => {
                let u: f64 = StandardUniform.sample(rng);
                low + (high - low) * u
            }
            Self::Normal { mean, sigma } => {
                let z: f64 = StandardNormal.sample(rng);
                mean + sigma * z
            }
            Self::TruncatedNormal { mean, sigma, low, high } => loop {
                let z: f64 = StandardNormal.sample(rng);
                let v = mean + sigma * z;
                if (low..=high).contains(&v) {
                    break v;
                }
            },
        }
    }

    /// Why the distribution is unusable, if it is.
    fn problem(&self) -> Option<String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Self::Uniform { low, high } if !finite(&[low, high]) || low > high => {
                Some(format!("low {low} and high {high} must be finite with low <= high"))
            }
            Self::Normal { mean, sigma } if !finite(&[mean, sigma]) || sigma < 0.0 => {
                Some(format!("sigma {sigma} must be finite and not negative"))
            }
            Self::TruncatedNormal { mean, sigma, low, high } => {
                if !finite(&[mean, sigma, low, high]) || sigma <= 0.0 || low > high {
                    Some(format!("sigma {sigma} must be positive and low {low} <= high {high}"))
                } else if !(low..=high).contains(&mean) {
                    Some(format!("the mean {mean} must lie within [{low}, {high}]"))
                } else {
                    None
                }
            }
            _ => None,
        }
    }
}

/// A dispersed parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    BendingFrequency,
    ModalDamping,
    SloshFrequency,
    SloshDamping,
    /// Every pendulum's mass (the part of the liquid that sloshes; the rest of the vehicle is
    /// unchanged).
    SloshMass,
    ActuatorBandwidth,
    Thrust,
    /// The pitch and yaw moment of inertia.
    Inertia,
    /// Normal-force slope of every strip.
    CnAlpha,
    /// Centre of pressure moved aft, metres.
    CenterOfPressure,
}

/// A value for every design parameter, in the order of [`Parameter::ALL`].
pub type Values = [f64; Parameter::COUNT];

impl Parameter {
    pub const COUNT: usize = 10;
    pub const ALL: [Self; Self::COUNT] = [
        Self::BendingFrequency,
        Self::ModalDamping,
        Self::SloshFrequency,
        Self::SloshDamping,
        Self::SloshMass,
        Self::ActuatorBandwidth,
        Self::Thrust,
        Self::Inertia,
        Self::CnAlpha,
        Self::CenterOfPressure,
    ];

    /// Its place in [`Parameter::ALL`] (and in a draw's values): the declaration order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The undispersed value.
    pub fn nominal(self) -> f64 {
        if self == Self::CenterOfPressure { 0.0 } else { 1.0 }
    }

    /// Whether it acts on the vehicle's coefficients through many terms of a linear model
    /// (the distributed normal force, the pendulums' masses, the inertia): `gen design` flies
    /// and linearizes the vehicle again on [`dispersed_coefficients`] for it, where the others
    /// change a few known terms of the linear model.
    pub fn is_flown_again(self) -> bool {
        matches!(self, Self::SloshMass | Self::Inertia | Self::CnAlpha | Self::CenterOfPressure)
    }

    /// Its field in `[dispersions]`.
    pub fn field(self) -> &'static str {
        match self {
            Self::BendingFrequency => "bending_frequency",
            Self::ModalDamping => "modal_damping",
            Self::SloshFrequency => "slosh_frequency",
            Self::SloshDamping => "slosh_damping",
            Self::SloshMass => "slosh_mass",
            Self::ActuatorBandwidth => "actuator_bandwidth",
            Self::Thrust => "thrust",
            Self::Inertia => "inertia",
            Self::CnAlpha => "cn_alpha",
            Self::CenterOfPressure => "center_of_pressure_m",
        }
    }

    fn default_distribution(self) -> Distribution {
        let uniform = |low, high| Distribution::Uniform { low, high };
        match self {
            Self::BendingFrequency | Self::CnAlpha => uniform(0.8, 1.2),
            Self::ModalDamping | Self::SloshDamping => uniform(0.5, 1.0),
            Self::SloshFrequency | Self::SloshMass | Self::Inertia => uniform(0.9, 1.1),
            Self::ActuatorBandwidth => uniform(0.7, 1.0),
            Self::Thrust => Distribution::TruncatedNormal { mean: 1.0, sigma: 1.0 / 60.0, low: 0.95, high: 1.05 },
            Self::CenterOfPressure => uniform(-0.5, 0.5),
        }
    }
}

/// A dispersed parameter that only a flight has (the linear models of `gen design` do not see
/// it): a factor on the drag coefficient, the gimbal rate limit and the campaign wind's speeds
/// (steady profile and gusts), a shift in metres of every gust's altitude, a factor on every
/// sensor's noise, a thrust misalignment in degrees added per engine and plane, and a bias added
/// per sensor of each kind (degrees for an INS, deg/s for a rate gyro, m/s^2 for an
/// accelerometer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightParameter {
    DragCoefficient,
    GimbalRateLimit,
    WindSpeed,
    GustAltitude,
    SensorNoise,
    ThrustMisalignment,
    InsBias,
    RateGyroBias,
    AccelerometerBias,
    MassFlow,
}

impl FlightParameter {
    pub const ALL: [Self; 10] = [
        Self::DragCoefficient,
        Self::GimbalRateLimit,
        Self::WindSpeed,
        Self::GustAltitude,
        Self::SensorNoise,
        Self::ThrustMisalignment,
        Self::InsBias,
        Self::RateGyroBias,
        Self::AccelerometerBias,
        Self::MassFlow,
    ];

    /// The bias of a sensor kind, and the factor from the bias's unit to the sensor's (rad,
    /// rad/s, m/s^2).
    pub fn bias_of(kind: SensorKind) -> (Self, f64) {
        match kind {
            SensorKind::Ins => (Self::InsBias, 1f64.to_radians()),
            SensorKind::RateGyro => (Self::RateGyroBias, 1f64.to_radians()),
            SensorKind::Accelerometer => (Self::AccelerometerBias, 1.0),
        }
    }

    /// Whether it is a factor (must stay positive, or at least 0 where `may_reach_zero`), not an
    /// added amount.
    fn is_factor(self) -> bool {
        matches!(
            self,
            Self::DragCoefficient | Self::GimbalRateLimit | Self::WindSpeed | Self::SensorNoise | Self::MassFlow
        )
    }

    /// Whether a factor may reach 0 (calm air, perfect sensors).
    fn may_reach_zero(self) -> bool {
        matches!(self, Self::WindSpeed | Self::SensorNoise)
    }

    /// Its field in `[dispersions]`.
    pub fn field(self) -> &'static str {
        match self {
            Self::DragCoefficient => "drag_coefficient",
            Self::GimbalRateLimit => "gimbal_rate_limit",
            Self::WindSpeed => "wind_speed",
            Self::GustAltitude => "gust_altitude_m",
            Self::SensorNoise => "sensor_noise",
            Self::ThrustMisalignment => "thrust_misalignment_deg",
            Self::InsBias => "ins_bias_deg",
            Self::RateGyroBias => "rate_gyro_bias_deg_s",
            Self::AccelerometerBias => "accelerometer_bias_m_s2",
            Self::MassFlow => "mass_flow",
        }
    }

    /// Defaults: drag +-10 %, the rate limit down to 90 %, the wind anywhere from calm to the
    /// campaign profile (a design profile is an envelope), each gust anywhere within 2 km of its
    /// file's altitude (a design gust sits where the vehicle is most sensitive; which altitude
    /// that is, is what the campaign asks), the sensors' noise +-20 % of their data sheets',
    /// misalignment 0.25 deg at 3 sigma (a common TVC alignment requirement), and biases at 3
    /// sigma of 0.15 deg (an INS's alignment and drift over an ascent), 0.03 deg/s (a
    /// launch-vehicle rate gyro assembly) and 0.03 m/s^2 (an accelerometer of about 1 mg
    /// sigma), and every engine's mass flow +-3 % at 3 sigma, truncated there (a liquid engine's
    /// flow over its inlet-pressure and mixture-ratio tolerances).
    fn default_distribution(self) -> Distribution {
        let uniform = |low, high| Distribution::Uniform { low, high };
        match self {
            Self::DragCoefficient => uniform(0.9, 1.1),
            Self::GimbalRateLimit => uniform(0.9, 1.0),
            Self::WindSpeed => uniform(0.0, 1.0),
            Self::GustAltitude => uniform(-2000.0, 2000.0),
            Self::SensorNoise => uniform(0.8, 1.2),
            Self::ThrustMisalignment => at_three_sigma(0.25),
            Self::InsBias => at_three_sigma(0.15),
            Self::RateGyroBias | Self::AccelerometerBias => at_three_sigma(0.03),
            Self::MassFlow => {
                let sigma = 0.01;
                let extreme = NORMAL_EXTREME_SIGMAS * sigma;
                Distribution::TruncatedNormal { mean: 1.0, sigma, low: 1.0 - extreme, high: 1.0 + extreme }
            }
        }
    }
}

/// A zero-mean normal distribution with `extreme` at 3 sigma.
fn at_three_sigma(extreme: f64) -> Distribution {
    Distribution::Normal { mean: 0.0, sigma: extreme / NORMAL_EXTREME_SIGMAS }
}

/// The `[dispersions]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dispersions {
    /// Seed of the combined draws (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Combined draws per schedule point and plane in `gen design` (default 40; 0 turns them off).
    #[serde(default = "default_draws")]
    pub draws: usize,
    bending_frequency: Option<Distribution>,
    modal_damping: Option<Distribution>,
    slosh_frequency: Option<Distribution>,
    slosh_damping: Option<Distribution>,
    slosh_mass: Option<Distribution>,
    actuator_bandwidth: Option<Distribution>,
    thrust: Option<Distribution>,
    inertia: Option<Distribution>,
    cn_alpha: Option<Distribution>,
    center_of_pressure_m: Option<Distribution>,
    drag_coefficient: Option<Distribution>,
    gimbal_rate_limit: Option<Distribution>,
    wind_speed: Option<Distribution>,
    gust_altitude_m: Option<Distribution>,
    sensor_noise: Option<Distribution>,
    thrust_misalignment_deg: Option<Distribution>,
    ins_bias_deg: Option<Distribution>,
    rate_gyro_bias_deg_s: Option<Distribution>,
    accelerometer_bias_m_s2: Option<Distribution>,
    mass_flow: Option<Distribution>,
}

fn default_seed() -> u64 {
    1
}

fn default_draws() -> usize {
    40
}

impl Default for Dispersions {
    fn default() -> Self {
        Self {
            seed: default_seed(),
            draws: default_draws(),
            bending_frequency: None,
            modal_damping: None,
            slosh_frequency: None,
            slosh_damping: None,
            slosh_mass: None,
            actuator_bandwidth: None,
            thrust: None,
            inertia: None,
            cn_alpha: None,
            center_of_pressure_m: None,
            drag_coefficient: None,
            gimbal_rate_limit: None,
            wind_speed: None,
            gust_altitude_m: None,
            sensor_noise: None,
            thrust_misalignment_deg: None,
            ins_bias_deg: None,
            rate_gyro_bias_deg_s: None,
            accelerometer_bias_m_s2: None,
            mass_flow: None,
        }
    }
}

impl Dispersions {
    /// The distribution of a parameter: the file's, or the documented default.
    pub fn of(&self, p: Parameter) -> Distribution {
        let given = match p {
            Parameter::BendingFrequency => self.bending_frequency,
            Parameter::ModalDamping => self.modal_damping,
            Parameter::SloshFrequency => self.slosh_frequency,
            Parameter::SloshDamping => self.slosh_damping,
            Parameter::SloshMass => self.slosh_mass,
            Parameter::ActuatorBandwidth => self.actuator_bandwidth,
            Parameter::Thrust => self.thrust,
            Parameter::Inertia => self.inertia,
            Parameter::CnAlpha => self.cn_alpha,
            Parameter::CenterOfPressure => self.center_of_pressure_m,
        };
        given.unwrap_or_else(|| p.default_distribution())
    }

    /// The distribution of a flight-only parameter: the file's, or the documented default.
    pub fn of_flight(&self, p: FlightParameter) -> Distribution {
        let given = match p {
            FlightParameter::DragCoefficient => self.drag_coefficient,
            FlightParameter::GimbalRateLimit => self.gimbal_rate_limit,
            FlightParameter::WindSpeed => self.wind_speed,
            FlightParameter::GustAltitude => self.gust_altitude_m,
            FlightParameter::SensorNoise => self.sensor_noise,
            FlightParameter::ThrustMisalignment => self.thrust_misalignment_deg,
            FlightParameter::InsBias => self.ins_bias_deg,
            FlightParameter::RateGyroBias => self.rate_gyro_bias_deg_s,
            FlightParameter::AccelerometerBias => self.accelerometer_bias_m_s2,
            FlightParameter::MassFlow => self.mass_flow,
        };
        given.unwrap_or_else(|| p.default_distribution())
    }

    /// The one-at-a-time cases: each parameter at each extreme that differs from its nominal
    /// value, the higher first.
    pub fn extremes(&self) -> Vec<(Parameter, f64)> {
        Parameter::ALL
            .iter()
            .flat_map(|&p| {
                let [low, high] = self.of(p).extremes();
                [high, low].into_iter().filter(move |&v| v != p.nominal()).map(move |v| (p, v))
            })
            .collect()
    }

    /// One combined draw of every parameter, in the order of [`Parameter::ALL`].
    pub fn draw(&self, rng: &mut impl Rng) -> Values {
        Parameter::ALL.map(|p| self.of(p).sample(rng))
    }

    /// The first unusable entry: its field and why.
    pub fn problem(&self) -> Option<(String, String)> {
        // (field, distribution, whether it is a factor, whether a factor must stay above 0).
        let design = Parameter::ALL.iter().map(|&p| (p.field(), self.of(p), p != Parameter::CenterOfPressure, true));
        let flight =
            FlightParameter::ALL.iter().map(|&p| (p.field(), self.of_flight(p), p.is_factor(), !p.may_reach_zero()));
        design.chain(flight).find_map(|(name, d, is_factor, strict)| {
            let field = format!("dispersions.{name}");
            if let Some(why) = d.problem() {
                return Some((field, why));
            }
            let [low, _] = d.extremes();
            let bad = if strict { low <= 0.0 } else { low < 0.0 };
            (is_factor && bad).then(|| {
                let bound = if strict { "positive" } else { "at least 0" };
                (field, format!("a factor must stay {bound} (the lowest extreme is {low})"))
            })
        })
    }
}

/// `model` with the dispersed distributed normal force of `values` (every strip's slope scaled,
/// every strip moved aft): what the vehicle's own aerodynamics (its strips, the baseline
/// controller's gains) see of a draw.
pub fn dispersed_model<'v>(model: &Model<'v>, values: &Values) -> Model<'v> {
    let mut dispersed = model.clone();
    dispersed.aero_error = AeroError {
        cn_alpha_factor: values[Parameter::CnAlpha.index()],
        x_shift_m: values[Parameter::CenterOfPressure.index()],
    };
    dispersed
}

/// The coefficients of `model`'s vehicle with the dispersed design parameters `values`, from its
/// `nominal` coefficients on the modes of `grid`: the distributed normal force of
/// [`dispersed_model`], then every sample's bending frequencies and damping, its pendulums'
/// frequencies, damping and masses and its pitch and yaw inertia scaled. The distributed mass
/// (the bending-moment cuts' inertia sums, the mode shapes) stays the nominal vehicle's. Thrust
/// and the actuator act in the flight (`scenario::Perturbation`).
pub fn dispersed_coefficients(model: &Model, grid: &ModeGrid, nominal: &Coefficients, values: &Values) -> Coefficients {
    let value = |p: Parameter| values[p.index()];
    let dispersed = dispersed_model(model, values);
    let mut c = if dispersed.aero_error == model.aero_error {
        nominal.clone()
    } else {
        nominal.with_aerodynamics_of(&dispersed, grid)
    };
    let (bending, modal_damping) = (value(Parameter::BendingFrequency), value(Parameter::ModalDamping));
    let (slosh, slosh_damping) = (value(Parameter::SloshFrequency), value(Parameter::SloshDamping));
    let (slosh_mass, inertia) = (value(Parameter::SloshMass), value(Parameter::Inertia));
    for sample in c.stages.iter_mut().flatten() {
        sample.omega_rad_s.iter_mut().for_each(|w| *w *= bending);
        sample.damping.iter_mut().for_each(|z| *z *= modal_damping);
        sample.pitch_inertia_kg_m2 *= inertia;
        for p in &mut sample.pendulums {
            p.omega2_per_g *= slosh * slosh;
            p.damping *= slosh_damping;
            p.mass_kg *= slosh_mass;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_defaults_are_the_documented_bands() {
        let d = Dispersions::default();
        let cases = d.extremes();
        assert_eq!(cases.len(), 17, "{cases:?}");
        assert_eq!(cases[0], (Parameter::BendingFrequency, 1.2));
        assert!(cases.contains(&(Parameter::ModalDamping, 0.5)) && !cases.contains(&(Parameter::ModalDamping, 1.0)));
        assert!(cases.contains(&(Parameter::Thrust, 0.95)) && cases.contains(&(Parameter::CenterOfPressure, -0.5)));
        assert_eq!(d.of_flight(FlightParameter::GustAltitude).extremes(), [-2000.0, 2000.0]);
        assert_eq!(d.problem(), None);
    }

    #[test]
    fn a_parameter_indexes_its_place_in_all() {
        assert!(Parameter::ALL.iter().enumerate().all(|(i, p)| p.index() == i));
    }

    #[test]
    fn draws_follow_their_distributions() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20000;
        let uniform = Distribution::Uniform { low: 0.8, high: 1.2 };
        let normal = Distribution::Normal { mean: 1.0, sigma: 0.1 };
        let truncated = Distribution::TruncatedNormal { mean: 1.0, sigma: 0.1, low: 0.9, high: 1.2 };
        let stats = |d: Distribution, rng: &mut ChaCha8Rng| {
            let v: Vec<f64> = (0..n).map(|_| d.sample(rng)).collect();
            let mean = v.iter().sum::<f64>() / n as f64;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
            (mean, var.sqrt(), v.iter().copied().fold(f64::INFINITY, f64::min))
        };
        // Uniform: mean 1, sigma 0.4 / sqrt(12); normal: 1 and 0.1 (3 standard errors).
        let (m, s, lo) = stats(uniform, &mut rng);
        assert!((m - 1.0).abs() < 3.0 * 0.1155 / (n as f64).sqrt() && (s - 0.11547).abs() < 2e-3 && lo >= 0.8);
        let (m, s, _) = stats(normal, &mut rng);
        assert!((m - 1.0).abs() < 3.0 * 0.1 / (n as f64).sqrt() && (s - 0.1).abs() < 2e-3, "{m} {s}");
        // Truncated to [-1, 2] sigma: mean 1 + 0.1 (phi(-1) - phi(2)) / (Phi(2) - Phi(-1)) = 1.02296.
        let (m, _, lo) = stats(truncated, &mut rng);
        assert!((m - 1.02296).abs() < 2e-3 && lo >= 0.9, "{m}");
    }

    #[test]
    fn bad_distributions_name_their_field() {
        let d: Dispersions = toml::from_str(
            "thrust = { distribution = \"truncated_normal\", mean = 1.2, sigma = 0.01, low = 0.9, high = 1.1 }",
        )
        .unwrap();
        let (field, why) = d.problem().unwrap();
        assert_eq!(field, "dispersions.thrust");
        assert!(why.contains("mean 1.2"), "{why}");
        let d: Dispersions =
            toml::from_str("modal_damping = { distribution = \"normal\", mean = 1.0, sigma = 0.5 }").unwrap();
        assert!(d.problem().unwrap().1.contains("positive"), "{:?}", d.problem());
    }
}
