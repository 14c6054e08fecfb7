//! Wind: a steady profile against altitude, discrete 1-cosine gusts, and Dryden turbulence.
//!
//! The wind file (TOML, see docs/vehicle-format.md) names a CSV profile `altitude_m, speed_m_s,
//! direction_deg` (meteorological: the direction the wind blows from, clockwise from north),
//! linear in altitude. A gust of amplitude A, centred at altitude h_c over a length L adds
//! `A/2 (1 + cos(2 pi (h - h_c)/L))` for |h - h_c| <= L/2 (the 1-cosine shape of MIL-F-8785C,
//! sec. 3.7.4, laid along altitude). Turbulence: each horizontal component is a first-order
//! Gauss-Markov process with the Dryden longitudinal spectrum of intensity sigma and scale
//! length L (MIL-F-8785C, sec. 3.7.2), advanced exactly over each step at the current airspeed:
//! `x' = a x + sigma sqrt(1 - a^2) n`, `a = exp(-V dt / L)`, n standard normal drawn from the
//! run's seeded stream at the step boundary.

use crate::error::InputError;
use crate::interp;
use crate::table::Table;
use crate::vehicle::locate::line_of;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindSpec {
    profile: Option<String>,
    #[serde(default)]
    gusts: Vec<Gust>,
    turbulence: Option<Turbulence>,
}

/// A discrete 1-cosine gust.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    pub altitude_m: f64,
    pub length_m: f64,
    pub amplitude_m_s: f64,
    /// Direction the gust blows from (deg clockwise from north).
    pub direction_deg: f64,
}

/// Dryden turbulence parameters.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Turbulence {
    pub sigma_m_s: f64,
    #[serde(default = "dryden_length")]
    pub length_m: f64,
}

fn dryden_length() -> f64 {
    533.0
}

/// The wind environment of a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Wind {
    altitude_m: Vec<f64>,
    east_m_s: Vec<f64>,
    north_m_s: Vec<f64>,
    pub gusts: Vec<Gust>,
    pub turbulence: Option<Turbulence>,
}

/// East and north components of a wind of `speed` blowing from `from_deg`.
fn components(speed_m_s: f64, from_deg: f64) -> (f64, f64) {
    let d = from_deg.to_radians();
    (-speed_m_s * d.sin(), -speed_m_s * d.cos())
}

impl Wind {
    /// Reads a wind file; errors name the file, field or CSV line.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| InputError::new(&file, "", format!("cannot read: {e}")))?;
        let spec: WindSpec = toml::from_str(&text).map_err(|e: toml::de::Error| {
            let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            InputError::new(&file, line.map_or(String::new(), |l| format!("line {l}")), e.message())
        })?;
        let at = |path: &str| {
            line_of(&text, path).map_or(format!("field `{path}`"), |l| format!("line {l}, field `{path}`"))
        };
        for (i, g) in spec.gusts.iter().enumerate() {
            for (name, v) in [
                ("altitude_m", g.altitude_m),
                ("length_m", g.length_m),
                ("amplitude_m_s", g.amplitude_m_s),
                ("direction_deg", g.direction_deg),
            ] {
                if !v.is_finite() {
                    return Err(InputError::new(&file, at(&format!("gusts[{i}].{name}")), "value is not finite"));
                }
            }
            if g.length_m <= 0.0 {
                return Err(InputError::new(
                    &file,
                    at(&format!("gusts[{i}].length_m")),
                    format!("{} must be positive", g.length_m),
                ));
            }
        }
        if let Some(t) = &spec.turbulence {
            if !(t.sigma_m_s.is_finite() && t.sigma_m_s >= 0.0) {
                return Err(InputError::new(
                    &file,
                    at("turbulence.sigma_m_s"),
                    format!("{} must be a non-negative number", t.sigma_m_s),
                ));
            }
            if !(t.length_m.is_finite() && t.length_m > 0.0) {
                return Err(InputError::new(
                    &file,
                    at("turbulence.length_m"),
                    format!("{} must be positive", t.length_m),
                ));
            }
        }
        let mut wind = Self { gusts: spec.gusts, turbulence: spec.turbulence, ..Self::default() };
        if let Some(name) = &spec.profile {
            let dir = path.parent().unwrap_or(Path::new("."));
            let table = Table::read(&dir.join(name), name, &["altitude_m", "speed_m_s", "direction_deg"], &[])?;
            table.require_increasing("altitude_m")?;
            table.require_positive("speed_m_s", true)?;
            wind.altitude_m = table.column("altitude_m").to_vec();
            for (&s, &d) in table.column("speed_m_s").iter().zip(table.column("direction_deg")) {
                let (e, n) = components(s, d);
                wind.east_m_s.push(e);
                wind.north_m_s.push(n);
            }
        }
        Ok(wind)
    }

    /// No steady wind and no gust (turbulence may still be on).
    pub fn is_calm(&self) -> bool {
        self.altitude_m.is_empty() && self.gusts.is_empty()
    }

    /// Steady wind plus gusts at altitude h: (east, north) in m/s.
    pub fn steady_en_m_s(&self, altitude_m: f64) -> (f64, f64) {
        let (mut e, mut n) = if self.altitude_m.is_empty() {
            (0.0, 0.0)
        } else {
            (
                interp::linear(&self.altitude_m, &self.east_m_s, altitude_m),
                interp::linear(&self.altitude_m, &self.north_m_s, altitude_m),
            )
        };
        for g in &self.gusts {
            let d = altitude_m - g.altitude_m;
            if d.abs() <= 0.5 * g.length_m {
                let s = 0.5 * g.amplitude_m_s * (1.0 + (std::f64::consts::TAU * d / g.length_m).cos());
                let (ge, gn) = components(s, g.direction_deg);
                e += ge;
                n += gn;
            }
        }
        (e, n)
    }
}

/// The turbulence state of one run: two horizontal components and the seeded stream.
#[derive(Debug, Clone)]
pub struct TurbulenceState {
    pub east_m_s: f64,
    pub north_m_s: f64,
    rng: ChaCha8Rng,
}

impl TurbulenceState {
    /// Starts from a draw of the stationary distribution.
    pub fn new(seed: u64, turbulence: Option<&Turbulence>) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        let sigma = turbulence.map_or(0.0, |t| t.sigma_m_s);
        let e: f64 = StandardNormal.sample(&mut rng);
        let n: f64 = StandardNormal.sample(&mut rng);
        Self { east_m_s: sigma * e, north_m_s: sigma * n, rng }
    }

    /// Advances over one step of `dt_s` at airspeed `speed_m_s`.
    pub fn step(&mut self, turbulence: Option<&Turbulence>, speed_m_s: f64, dt_s: f64) {
        let Some(t) = turbulence else { return };
        let a = (-speed_m_s.abs() * dt_s / t.length_m).exp();
        let b = t.sigma_m_s * (1.0 - a * a).max(0.0).sqrt();
        let e: f64 = StandardNormal.sample(&mut self.rng);
        let n: f64 = StandardNormal.sample(&mut self.rng);
        self.east_m_s = a * self.east_m_s + b * e;
        self.north_m_s = a * self.north_m_s + b * n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gust_peaks_at_its_centre_and_vanishes_outside() {
        let wind = Wind {
            gusts: vec![Gust { altitude_m: 1000.0, length_m: 200.0, amplitude_m_s: 10.0, direction_deg: 270.0 }],
            ..Wind::default()
        };
        // From the west: blows towards the east.
        let (e, n) = wind.steady_en_m_s(1000.0);
        assert!((e - 10.0).abs() < 1e-12 && n.abs() < 1e-12);
        assert!((wind.steady_en_m_s(1050.0).0 - 5.0).abs() < 1e-12);
        assert_eq!(wind.steady_en_m_s(1101.0), (0.0, 0.0));
    }

    /// The turbulence is the first-order Gauss-Markov process of its definition: variance
    /// sigma^2 on each component, autocorrelation exp(-V tau / L), the components uncorrelated.
    /// 2,000,000 steps of 3 m against L = 500 m are some 6000 independent correlation lengths,
    /// so a variance estimate has a standard error of about 2 % and a correlation about 0.013;
    /// the bounds are three of those.
    #[test]
    fn turbulence_has_the_stated_variance_and_correlation() {
        let t = Turbulence { sigma_m_s: 2.0, length_m: 500.0 };
        let (speed_m_s, dt_s, count) = (300.0, 0.01, 2_000_000);
        let lag = (t.length_m / (speed_m_s * dt_s)).round() as usize; // one correlation length
        let mut s = TurbulenceState::new(7, Some(&t));
        let mut east = Vec::with_capacity(count);
        let mut north = Vec::with_capacity(count);
        for _ in 0..count {
            s.step(Some(&t), speed_m_s, dt_s);
            east.push(s.east_m_s);
            north.push(s.north_m_s);
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64;
        let variance = t.sigma_m_s.powi(2);
        for (name, v) in [("east", &east), ("north", &north)] {
            let var = dot(v, v);
            assert!((var / variance - 1.0).abs() < 0.06, "{name} variance {var}");
            let at_lag = dot(&v[lag..], &v[..count - lag]) / var;
            assert!((at_lag - (-1.0f64).exp()).abs() < 0.04, "{name} autocorrelation at L/V {at_lag}");
            let one_step = dot(&v[1..], &v[..count - 1]) / var;
            let want = (-speed_m_s * dt_s / t.length_m).exp();
            assert!((one_step - want).abs() < 1e-3, "{name} one-step correlation {one_step} vs {want}");
        }
        let cross = dot(&east, &north) / variance;
        assert!(cross.abs() < 0.04, "east-north correlation {cross}");
    }
}
