//! Wind: a steady profile against altitude, discrete 1-cosine gusts, and Dryden turbulence.
//!
//! The wind file (TOML, see docs/vehicle-format.md) names a CSV profile `altitude_m, speed_m_s,
//! direction_deg` (meteorological: the direction the wind blows from, clockwise from north),
//! linear in altitude. A gust of amplitude A, centred at altitude h_c over a length L adds
//! `A/2 (1 + cos(2 pi (h - h_c)/L))` for |h - h_c| <= L/2 (the 1-cosine shape of MIL-F-8785C,
//! sec. 3.7.4, laid along altitude). Turbulence (Dryden or von Kármán, along and across the
//! flight path) lives in `turbulence`.

use crate::error::InputError;
use crate::interp;
use crate::table::Table;
pub use crate::turbulence::Turbulence;
use crate::vehicle::locate::line_of;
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
    /// The same wind with its steady profile and gust amplitudes times `factor` (a campaign's
    /// wind-speed dispersion); the turbulence is left as it is.
    pub fn scaled(&self, factor: f64) -> Self {
        let mut w = self.clone();
        w.east_m_s.iter_mut().chain(&mut w.north_m_s).for_each(|v| *v *= factor);
        w.gusts.iter_mut().for_each(|g| g.amplitude_m_s *= factor);
        w
    }

    /// The same wind with every gust's centre `shift_m` higher (a campaign's gust-altitude
    /// dispersion).
    pub fn with_gusts_raised(mut self, shift_m: f64) -> Self {
        self.gusts.iter_mut().for_each(|g| g.altitude_m += shift_m);
        self
    }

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
            if let Some(l) = t.length_m.filter(|l| !(l.is_finite() && *l > 0.0)) {
                return Err(InputError::new(&file, at("turbulence.length_m"), format!("{l} must be positive")));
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
            // One search for both components (the plant asks three times a step).
            let place = interp::locate(&self.altitude_m, altitude_m);
            (interp::at(&self.east_m_s, place), interp::at(&self.north_m_s, place))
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
        // Raised 600 m, the same gust 600 m higher, and nothing where it was.
        let raised = wind.with_gusts_raised(600.0);
        assert!((raised.steady_en_m_s(1650.0).0 - 5.0).abs() < 1e-12);
        assert_eq!(raised.steady_en_m_s(1000.0), (0.0, 0.0));
    }
}
