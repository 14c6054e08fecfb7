//! Sensors at their stations: INS attitude, rate gyros, lateral accelerometers.
//!
//! Each sensor sees the rigid motion plus the bending at its station: the INS the rigid attitude
//! rotated by the local slope (pitch `sum phi'_k eta_z,k`, yaw `-sum phi'_k eta_y,k`), a rate gyro
//! the body rate plus the slope rate, an accelerometer the lateral specific force of its body
//! point (rigid, rotational and elastic). Where the sensor has one, the true signal first passes
//! its analog anti-alias filter (a second-order Butterworth low-pass at `anti_alias_hz`, advanced
//! every plant step, exact for the input held over the step), so that a mode above the sampler's
//! Nyquist frequency does not fold into the loop's band. The sampled signal passes a first-order
//! low-pass of the sensor's bandwidth (INS excepted), advanced at the sensor's sample rate (the
//! sensor's own digital filter), is scaled, biased, given white noise drawn from the run's seeded
//! stream at that step boundary, quantized, and reported `delay_s` later (sample-and-hold).
//!
//! A run can fail a sensor from a flight time on (`SensorFault`), to test the controller's
//! redundancy management: invalid (no reading, its valid bit clear), stuck (its last reading
//! before the time, held), or noisy (white noise of a given standard deviation added, from its
//! own seeded stream so the other sensors' noise is unchanged).

use crate::vehicle::spec::{Sensor, SensorKind};
use nalgebra::{Matrix2, Matrix3, UnitQuaternion, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::collections::VecDeque;

/// What a sensor reads: up to three components in its unit.
pub type Reading = [f64; 3];

/// The true signal of every sensor kind at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    /// INS: attitude of the body in the launch frame, with the local slope rotation applied.
    pub attitude: UnitQuaternion<f64>,
    pub signal: Reading,
}

/// A sensor's analog anti-alias filter, one second-order Butterworth low-pass per component:
/// `x' = A x + B u` discretized exactly (`exp` of the augmented matrix) over the plant step.
#[derive(Debug, Clone)]
struct AntiAlias {
    transition: Matrix2<f64>,
    input: Vector2<f64>,
    /// Output and its rate per component.
    state: [Vector2<f64>; 3],
    started: bool,
}

impl AntiAlias {
    fn new(cutoff_hz: f64, step_s: f64) -> Self {
        let w = std::f64::consts::TAU * cutoff_hz;
        let augmented = Matrix3::new(0.0, 1.0, 0.0, -w * w, -std::f64::consts::SQRT_2 * w, w * w, 0.0, 0.0, 0.0);
        let e = (augmented * step_s).exp();
        Self {
            transition: e.fixed_view::<2, 2>(0, 0).into_owned(),
            input: e.fixed_view::<2, 1>(0, 2).into_owned(),
            state: [Vector2::zeros(); 3],
            started: false,
        }
    }

    /// Advances one plant step with `signal` held over it; the first call starts at rest on it.
    fn advance(&mut self, signal: &Reading) {
        for (x, &u) in self.state.iter_mut().zip(signal) {
            *x = if self.started { self.transition * *x + self.input * u } else { Vector2::new(u, 0.0) };
        }
        self.started = true;
    }

    fn output(&self) -> Reading {
        self.state.map(|x| x[0])
    }
}

/// One sensor's state: filters, latest samples waiting for their delay.
#[derive(Debug, Clone)]
struct Channel {
    /// Sample period, us (kept: the plant asks every step whether a sensor samples).
    period_us: u64,
    anti_alias: Option<AntiAlias>,
    filtered: Reading,
    started: bool,
    pending: VecDeque<(u64, Reading, UnitQuaternion<f64>)>,
    latest: Option<(Reading, UnitQuaternion<f64>)>,
}

/// How a failed sensor reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// No reading.
    Invalid,
    /// Its last reading before the fault, forever.
    Stuck,
    /// White noise of this standard deviation added (the sensor's unit).
    Noise { std: f64 },
}

/// Sensor `sensor` (index in the vehicle's `[[sensors]]`) fails at `from_us`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFault {
    pub sensor: usize,
    pub kind: FaultKind,
    pub from_us: u64,
}

impl SensorFault {
    /// Parses `NAME:invalid|stuck|noise=STD@T_S` against the vehicle's sensors.
    pub fn parse(text: &str, sensors: &[Sensor]) -> Result<Self, String> {
        let bad = |why: &str| format!("--sensor-fault {text:?}: {why} (NAME:invalid|stuck|noise=STD@SECONDS)");
        let (name, rest) = text.rsplit_once(':').ok_or_else(|| bad("no ':' after the sensor's name"))?;
        let (kind, time) = rest.split_once('@').ok_or_else(|| bad("no '@' before the time"))?;
        let sensor = sensors.iter().position(|s| s.name == name).ok_or_else(|| bad("no sensor of that name"))?;
        let kind = match kind.split_once('=') {
            None if kind == "invalid" => FaultKind::Invalid,
            None if kind == "stuck" => FaultKind::Stuck,
            Some(("noise", std)) => match std.parse::<f64>() {
                Ok(std) if std.is_finite() && std > 0.0 => FaultKind::Noise { std },
                _ => return Err(bad("the noise's standard deviation is not a positive number")),
            },
            _ => return Err(bad("unknown kind")),
        };
        let from_s: f64 = time.parse().map_err(|_| bad("the time is not a number"))?;
        if !(from_s.is_finite() && from_s >= 0.0) {
            return Err(bad("the time is not a flight time (s, >= 0)"));
        }
        Ok(Self { sensor, kind, from_us: (from_s * 1e6).round() as u64 })
    }
}

/// All sensors of a run.
#[derive(Debug, Clone)]
pub struct Sensors {
    pub specs: Vec<Sensor>,
    channels: Vec<Channel>,
    rng: ChaCha8Rng,
    noise: bool,
    faults: Vec<SensorFault>,
    /// The failed sensors' own noise stream.
    fault_rng: ChaCha8Rng,
}

/// Sample period in microseconds.
fn period_us(s: &Sensor) -> u64 {
    ((1e6 / s.sample_rate_hz).round() as u64).max(1)
}

impl Sensors {
    /// The sensors of a run whose plant advances by `plant_step_s`.
    pub fn new(specs: &[Sensor], plant_step_s: f64, seed: u64, noise: bool, faults: &[SensorFault]) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(2);
        let mut fault_rng = ChaCha8Rng::seed_from_u64(seed);
        fault_rng.set_stream(3);
        let channels = specs
            .iter()
            .map(|s| Channel {
                period_us: period_us(s),
                anti_alias: s.anti_alias_hz.map(|f| AntiAlias::new(f, plant_step_s)),
                filtered: [0.0; 3],
                started: false,
                pending: VecDeque::new(),
                latest: None,
            })
            .collect();
        Self { specs: specs.to_vec(), channels, rng, noise, faults: faults.to_vec(), fault_rng }
    }

    /// Whether any sensor has an analog filter (the caller then computes the truth every step).
    pub fn has_anti_alias(&self) -> bool {
        self.channels.iter().any(|c| c.anti_alias.is_some())
    }

    /// Advances the analog filters over the plant step that ends now, on the true signals.
    pub fn advance_anti_alias(&mut self, truth: &[Truth]) {
        for (ch, tr) in self.channels.iter_mut().zip(truth) {
            if let Some(f) = &mut ch.anti_alias {
                f.advance(&tr.signal);
            }
        }
    }

    /// Whether any sensor samples at `t_us` (the caller then computes the truth).
    pub fn samples_at(&self, t_us: u64) -> bool {
        self.channels.iter().any(|c| t_us.is_multiple_of(c.period_us))
    }

    /// Whether sensor i samples at `t_us`.
    pub fn sampling(&self, i: usize, t_us: u64) -> bool {
        t_us.is_multiple_of(self.channels[i].period_us)
    }

    /// Whether sensor i's true signal is read at `t_us`: it samples, or its analog filter advances.
    pub fn reads_signal(&self, i: usize, t_us: u64) -> bool {
        self.channels[i].anti_alias.is_some() || self.sampling(i, t_us)
    }

    /// Samples every sensor whose instant `t_us` is, from its true signal: the low-pass is
    /// advanced over one sample period, then scale, bias, noise and quantization are applied and
    /// the reading is queued for delivery `delay_s` later.
    pub fn sample(&mut self, t_us: u64, truth: &[Truth]) {
        for ((spec, ch), tr) in self.specs.iter().zip(self.channels.iter_mut()).zip(truth) {
            let period = ch.period_us;
            if !t_us.is_multiple_of(period) {
                continue;
            }
            let signal = ch.anti_alias.as_ref().map_or(tr.signal, AntiAlias::output);
            if spec.kind == SensorKind::Ins || !ch.started {
                ch.filtered = signal;
            } else {
                let a = 1.0 - (-std::f64::consts::TAU * spec.bandwidth_hz * period as f64 * 1e-6).exp();
                for (f, u) in ch.filtered.iter_mut().zip(signal) {
                    *f += a * (u - *f);
                }
            }
            ch.started = true;
            let mut reading = [0.0; 3];
            let mut noise = [0.0; 3];
            if self.noise {
                for n in &mut noise {
                    let z: f64 = StandardNormal.sample(&mut self.rng);
                    *n = spec.noise_std * z;
                }
            }
            for k in 0..3 {
                let mut v = spec.scale_factor * ch.filtered[k] + spec.bias + noise[k];
                if spec.quantization > 0.0 {
                    v = (v / spec.quantization).round() * spec.quantization;
                }
                reading[k] = v;
            }
            // An INS's bias and noise are a small rotation (the bias the same angle about each
            // body axis, as a gyro's is the same rate on each).
            let error = Vector3::new(noise[0], noise[1], noise[2]).add_scalar(spec.bias);
            let attitude = tr.attitude * UnitQuaternion::from_scaled_axis(error);
            let due = t_us + (spec.delay_s * 1e6).round() as u64;
            ch.pending.push_back((due, reading, attitude));
        }
    }

    /// Delivers every queued reading whose delay has elapsed at `t_us`, as a failed sensor
    /// reads from its fault's time on.
    pub fn deliver(&mut self, t_us: u64) {
        for (i, ch) in self.channels.iter_mut().enumerate() {
            let fault = self.faults.iter().find(|f| f.sensor == i && f.from_us <= t_us).map(|f| f.kind);
            while ch.pending.front().is_some_and(|p| p.0 <= t_us) {
                let Some((_, mut r, mut q)) = ch.pending.pop_front() else { break };
                match fault {
                    None => {}
                    Some(FaultKind::Stuck) => continue,
                    Some(FaultKind::Invalid) => {
                        ch.latest = None;
                        continue;
                    }
                    Some(FaultKind::Noise { std }) => {
                        let mut n = [0.0; 3];
                        for (v, n) in r.iter_mut().zip(&mut n) {
                            let z: f64 = StandardNormal.sample(&mut self.fault_rng);
                            *n = std * z;
                            *v += *n;
                        }
                        q *= UnitQuaternion::from_scaled_axis(Vector3::new(n[0], n[1], n[2]));
                    }
                }
                ch.latest = Some((r, q));
            }
        }
    }

    /// The latest delivered reading of sensor i, if any.
    pub fn latest(&self, i: usize) -> Option<(Reading, UnitQuaternion<f64>)> {
        self.channels[i].latest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rate gyro sampled at 100 Hz with a 5 Hz bandwidth, scale 1.02, bias 0.01, a 0.001
    /// quantum and a 25 ms delay, no noise.
    fn gyro() -> Sensor {
        Sensor {
            name: "g".into(),
            kind: SensorKind::RateGyro,
            station_m: 0.0,
            noise_std: 0.0,
            bias: 0.01,
            scale_factor: 1.02,
            quantization: 0.001,
            bandwidth_hz: 5.0,
            anti_alias_hz: None,
            sample_rate_hz: 100.0,
            delay_s: 0.025,
        }
    }

    fn truth(signal: f64) -> Truth {
        Truth { attitude: UnitQuaternion::identity(), signal: [signal, 0.0, -signal] }
    }

    /// Runs a unit step (from zero after the first sample) through the sensor every 1 ms for
    /// 0.2 s; returns the first component of the latest delivered reading at each ms.
    fn step_response(spec: &Sensor) -> Vec<Option<f64>> {
        let mut s = Sensors::new(std::slice::from_ref(spec), 1e-3, 1, false, &[]);
        (0..200u64)
            .map(|ms| {
                let t_us = ms * 1000;
                if s.sampling(0, t_us) {
                    s.sample(t_us, &[truth(if ms == 0 { 0.0 } else { 1.0 })]);
                }
                s.deliver(t_us);
                s.latest(0).map(|(r, _)| r[0])
            })
            .collect()
    }

    /// The anti-alias filter against the second-order Butterworth's response
    /// `|H| = 1 / sqrt(1 + (f/fc)^4)`, phase -90 deg at the cutoff: a sensor sampling every
    /// 1 ms plant step, its own low-pass out of the way, fed sines of unit amplitude.
    #[test]
    fn the_anti_alias_filter_is_a_butterworth_low_pass() {
        let cutoff_hz = 10.0;
        let spec = Sensor { anti_alias_hz: Some(cutoff_hz), bandwidth_hz: 1e9, sample_rate_hz: 1000.0, ..gyro() };
        let spec = Sensor { bias: 0.0, scale_factor: 1.0, quantization: 0.0, delay_s: 0.0, ..spec };
        for ratio in [0.5, 1.0, 3.0] {
            let f = ratio * cutoff_hz;
            let mut s = Sensors::new(std::slice::from_ref(&spec), 1e-3, 1, false, &[]);
            // Two seconds; the last one (an integer number of periods) is projected on sin and cos.
            let (mut sin_part, mut cos_part) = (0.0, 0.0);
            for ms in 0..2000u64 {
                let t_us = ms * 1000;
                let t = ms as f64 * 1e-3;
                let tr = [truth((std::f64::consts::TAU * f * t).sin())];
                s.advance_anti_alias(&tr);
                s.sample(t_us, &tr);
                s.deliver(t_us);
                if ms >= 1000 {
                    let y = s.latest(0).unwrap().0[0];
                    sin_part += 2e-3 * y * (std::f64::consts::TAU * f * t).sin();
                    cos_part += 2e-3 * y * (std::f64::consts::TAU * f * t).cos();
                }
            }
            let gain = sin_part.hypot(cos_part);
            let want = 1.0 / (1.0 + ratio.powi(4)).sqrt();
            assert!((gain / want - 1.0).abs() < 5e-3, "{f} Hz: gain {gain} vs {want}");
            // The input held at the step's end leads by half a step.
            let phase = cos_part.atan2(sin_part).to_degrees();
            let want = -(std::f64::consts::SQRT_2 * ratio).atan2(1.0 - ratio * ratio).to_degrees() + 180.0 * f * 1e-3;
            assert!((phase - want).abs() < 0.3, "{f} Hz: phase {phase} vs {want}");
        }
    }

    /// The documented chain against its closed form: the first-order low-pass discretized
    /// exactly at the sample period, y_k = 1 - exp(-2 pi B k T) for a unit step, then scale,
    /// bias and quantization, reported one delay later and held between samples.
    #[test]
    fn a_step_through_filter_scale_bias_quantization_and_delay() {
        let spec = gyro();
        let got = step_response(&spec);
        // Nothing before the first sample's delay has passed.
        assert!(got[..25].iter().all(Option::is_none), "{:?}", &got[..26]);
        let period_s = 0.01;
        for (ms, reading) in got.iter().enumerate().skip(25) {
            // The sample taken at ms - 25, the last one on the 10 ms grid.
            let k = (ms - 25) / 10;
            let filtered = 1.0 - (-std::f64::consts::TAU * spec.bandwidth_hz * period_s * k as f64).exp();
            let want = ((spec.scale_factor * filtered + spec.bias) / spec.quantization).round() * spec.quantization;
            assert_eq!(reading.unwrap(), want, "at {ms} ms (sample {k})");
        }
        // And the quantum is what it says: every reading a multiple of it.
        assert!(got.iter().flatten().all(|r| ((r / 0.001) - (r / 0.001).round()).abs() < 1e-9));
    }

    /// The INS is not filtered: its reading follows the step at the next sample.
    #[test]
    fn the_ins_is_not_filtered() {
        let spec =
            Sensor { kind: SensorKind::Ins, quantization: 0.0, bias: 0.0, scale_factor: 1.0, delay_s: 0.0, ..gyro() };
        let got = step_response(&spec);
        assert_eq!(got[0], Some(0.0));
        assert!(got[10..].iter().all(|r| *r == Some(1.0)), "{:?}", &got[..12]);
    }
}
