//! The conditions of one closed-loop run: duration, seed, wind, environment switches, the plant
//! step and the controller period.

use crate::dynamics::Environment;
use crate::model::Model;
use crate::sensor::SensorFault;
use crate::wind::Wind;

/// The conditions of one run.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub duration_s: f64,
    pub seed: u64,
    pub wind: Wind,
    pub environment: Environment,
    pub sensor_noise: bool,
    /// Sensors that fail during the run.
    pub sensor_faults: Vec<SensorFault>,
    pub plant_step_us: u64,
    pub controller_period_us: u64,
    /// Log every this many microseconds (a multiple of the controller period); 0 logs every tick.
    pub log_period_us: u64,
    /// What a dispersed flight changes of the engines, actuators and drag (none by default).
    pub perturbation: Perturbation,
}

/// The changes of a dispersed flight that act on the engines, actuators and drag (the
/// structure, slosh and distributed aerodynamics are dispersed in the coefficients:
/// `dispersion::dispersed_coefficients`).
#[derive(Debug, Clone, PartialEq)]
pub struct Perturbation {
    /// Every engine's thrust (at its nominal mass flow: a specific-impulse change).
    pub thrust_factor: f64,
    /// Every engine's mass flow, and with it its thrust (at its nominal specific impulse): the
    /// vehicle at flight time t carries the propellant the nominal one carries at
    /// `stage start + mass_flow_factor (t - stage start)` (`Simulation::burned_time_s`).
    pub mass_flow_factor: f64,
    pub actuator_bandwidth_factor: f64,
    pub gimbal_rate_limit_factor: f64,
    pub drag_factor: f64,
    /// Added to each engine's thrust misalignment, (pitch, yaw) deg; empty: none.
    pub misalignment_deg: Vec<[f64; 2]>,
    /// Every sensor's noise standard deviation.
    pub sensor_noise_factor: f64,
    /// Added to each sensor's bias, in its unit (rad, rad/s, m/s^2); empty: none.
    pub sensor_bias: Vec<f64>,
    /// Fly the compliant actuators without their free play and bearing friction: the actuator
    /// the linear models keep (`Compliance::smooth`), to tell what the free play drives.
    pub smooth_actuators: bool,
}

impl Default for Perturbation {
    fn default() -> Self {
        Self {
            thrust_factor: 1.0,
            mass_flow_factor: 1.0,
            actuator_bandwidth_factor: 1.0,
            gimbal_rate_limit_factor: 1.0,
            drag_factor: 1.0,
            misalignment_deg: Vec::new(),
            sensor_noise_factor: 1.0,
            sensor_bias: Vec::new(),
            smooth_actuators: false,
        }
    }
}

impl Scenario {
    /// Nominal run of a vehicle: its controller rate, 1 ms plant step, calm air, noisy sensors.
    pub fn nominal(model: &Model, duration_s: f64) -> Self {
        let rate = model.vehicle.spec.design.controller_rate_hz;
        Self {
            duration_s,
            seed: 1,
            wind: Wind::default(),
            environment: Environment::default(),
            sensor_noise: true,
            sensor_faults: Vec::new(),
            plant_step_us: 1000,
            controller_period_us: ((1e6 / rate).round() as u64).max(1000),
            log_period_us: 0,
            perturbation: Perturbation::default(),
        }
    }
}
