//! A baseline rigid-body attitude controller: PD on attitude error and body rate per plane,
//! through a second-order low-pass, gains scheduled on flight time.
//!
//! This is clearly a baseline, not the product's controller: it flies the reference trajectory
//! and gives the plant a closed loop until fc-core's gain-scheduled LQG runs. Per plane the rigid
//! pitch dynamics `I theta'' = T l_g delta + M_alpha theta` with `delta = -(Kp e + Kd w)` give the
//! characteristic `I s^2 + T l_g Kd s + (T l_g Kp - M_alpha)`; the gains place it at natural
//! frequency `WN_RAD_S` and damping `ZETA` at each second of the nominal ascent:
//! `Kp = (I wn^2 + M_alpha) / (T l_g)`, `Kd = 2 zeta wn I / (T l_g)`. The low-pass (Tustin,
//! prewarped) attenuates the bending modes seen by the sensors. The attitude reference is the
//! flight program's pitch attitude (vertical rise, kick, then the point-mass gravity turn),
//! expressed in the launch frame; yaw reference zero; roll is not controlled.

use crate::coefficients::{AeroSums, Coefficients, Sample};
use crate::interp;
use crate::model::Model;
use crate::program::AttitudeProgram;
use fc_core::msg::{ActuatorCommand, MAX_ENGINES, SensorFrame, valid};
use fc_core::port::ControllerPort;
use nalgebra::{Quaternion, UnitQuaternion};

/// Closed-loop natural frequency of the rigid attitude loop.
pub const WN_RAD_S: f64 = 2.0;
pub const ZETA: f64 = 0.7;
/// Corner of the command low-pass.
pub const LOWPASS_HZ: f64 = 1.5;

/// Second-order low-pass biquad.
#[derive(Debug, Clone, Copy, Default)]
struct LowPass {
    b: [f64; 3],
    a: [f64; 2],
    x: [f64; 2],
    y: [f64; 2],
}

impl LowPass {
    fn new(corner_hz: f64, zeta: f64, period_s: f64) -> Self {
        let w = std::f64::consts::TAU * corner_hz;
        let k = w / (w * period_s / 2.0).tan();
        let a0 = k * k + 2.0 * zeta * w * k + w * w;
        let b0 = w * w / a0;
        Self {
            b: [b0, 2.0 * b0, b0],
            a: [(2.0 * w * w - 2.0 * k * k) / a0, (k * k - 2.0 * zeta * w * k + w * w) / a0],
            ..Self::default()
        }
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.b[1] * self.x[0] + self.b[2] * self.x[1]
            - self.a[0] * self.y[0]
            - self.a[1] * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// The baseline PD controller.
#[derive(Debug, Clone)]
pub struct Baseline {
    /// The gains at the program's times.
    kp: Vec<f64>,
    kd: Vec<f64>,
    program: AttitudeProgram,
    filters: [LowPass; 2],
}

impl Baseline {
    /// Schedules the gains over the vehicle's flight at 1 s steps.
    pub fn new(model: &Model, coefficients: &Coefficients, period_s: f64) -> Self {
        let v = model.vehicle;
        let program = AttitudeProgram::new(model);
        let (mut kp, mut kd) = (Vec::new(), Vec::new());
        let (mut sample, mut aero) = (Sample::default(), AeroSums::default());
        for &t in &program.times_s {
            coefficients.at(t, 0.0, &mut sample, &mut aero);
            // Thrust-weighted gimbal arm of the burning engines.
            let (mut t_arm, mut thrust) = (0.0, 0.0);
            for (e, eng) in v.spec.engines.iter().enumerate() {
                let f = model.burn.thrust_vac_n(v, e, t);
                t_arm += f * (eng.gimbal_station_m - sample.cg_station_m);
                thrust += f;
            }
            let m_alpha = model.aero(t).map_or(0.0, |a| {
                a.coefficients.cn_alpha_per_rad
                    * a.dynamic_pressure_pa
                    * a.reference_area_m2
                    * (sample.cg_station_m - a.coefficients.x_cp_m)
            });
            let i = sample.pitch_inertia_kg_m2;
            if thrust > 0.0 && t_arm > 0.0 {
                kp.push((i * WN_RAD_S * WN_RAD_S + m_alpha) / t_arm);
                kd.push(2.0 * ZETA * WN_RAD_S * i / t_arm);
            } else {
                kp.push(0.0);
                kd.push(0.0);
            }
        }
        let filter = LowPass::new(LOWPASS_HZ, ZETA, period_s);
        Self { kp, kd, program, filters: [filter; 2] }
    }

    /// The attitude program it flies (the gain-scheduled controller flies it too).
    pub fn program(&self) -> &AttitudeProgram {
        &self.program
    }
}

impl ControllerPort for Baseline {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        let t = frame.time_us as f64 * 1e-6;
        let mut command =
            ActuatorCommand { sequence: frame.sequence, time_us: frame.time_us, ..ActuatorCommand::default() };
        let has_ins = frame.valid & valid::INS != 0;
        let has_gyro = frame.valid & valid::GYRO0 != 0;
        if !(has_ins && has_gyro) {
            return command;
        }
        let [w, x, y, z] = frame.attitude.map(f64::from);
        let measured = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let error = self.program.reference(t).inverse() * measured;
        let e = error.scaled_axis();
        let rate = frame.gyro_rad_s[0].map(f64::from);
        let kp = interp::linear(&self.program.times_s, &self.kp, t);
        let kd = interp::linear(&self.program.times_s, &self.kd, t);
        let pitch = self.filters[0].step(-(kp * e.y + kd * rate[1]));
        let yaw = self.filters[1].step(-(kp * e.z + kd * rate[2]));
        for g in command.gimbal_rad.iter_mut().take(MAX_ENGINES) {
            *g = [pitch as f32, yaw as f32];
        }
        command
    }
}
