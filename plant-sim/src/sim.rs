//! The closed loop: the flexible plant and its sensors, flown with a controller behind
//! `fc_core::port::ControllerPort` (the run's conditions are a `Scenario`, its peaks a `Summary`).
//!
//! Time is an integer count of microseconds. The plant advances by fixed RK4 steps of
//! `plant_step_us` (1000 by default); the controller runs every `controller_period_us` (a
//! multiple of the plant step), receives one `SensorFrame` and returns one `ActuatorCommand`,
//! held constant until its next tick (zero-order hold). The coefficients of the time-varying
//! vehicle, the atmosphere, thrust and wind are evaluated once per step, at mid-step for the
//! coefficients; random numbers (turbulence, sensor noise) are drawn only at step boundaries from
//! streams seeded per run, so a run is a pure function of (vehicle, scenario, controller).
//! At a stage separation the new stage's bending modes start at rest; the rigid state and the
//! remaining pendulums carry over.

use crate::aero;
use crate::atmosphere;
use crate::coefficients::{AeroSums, Coefficients, Point, Sample};
use crate::dynamics::{
    Compliance, DEFAULT_LOAD_DAMPING, Dynamics, EngineData, Layout, OMEGA_EARTH_RAD_S, Outputs, StepInputs,
};
use crate::engine;
use crate::envelope::Envelope;
use crate::gravity::R_EARTH_M;
use crate::integrate::Rk4;
use crate::log::LogFile;
use crate::model::Model;
use crate::program::AttitudeProgram;
use crate::ringing::Monitor;
use crate::scenario::Scenario;
use crate::sensor::{Sensors, Truth};
use crate::summary::{MomentPeak, Summary};
use crate::turbulence::TurbulenceState;
use crate::vehicle::spec::{Sensor, SensorKind};
use fc_core::msg::{ActuatorCommand, MAX_ACCELEROMETERS, MAX_ENGINES, MAX_GYROS, SensorFrame, valid};
use fc_core::port::ControllerPort;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// One run in progress.
pub struct Simulation<'a> {
    pub(crate) model: &'a Model<'a>,
    pub(crate) dynamics: Dynamics<'a>,
    pub scenario: Scenario,
    pub state: Vec<f64>,
    pub t_us: u64,
    rk: Rk4,
    pub(crate) sample: Sample,
    pub(crate) inputs: StepInputs,
    sensors: Sensors,
    turbulence: TurbulenceState,
    /// Launch frame (body axes at lift-off) to inertial.
    pub(crate) q_ir: UnitQuaternion<f64>,
    stage: usize,
    on_pad: bool,
    /// The attitude program the flight's attitude error is measured against.
    program: AttitudeProgram,
    sequence: u32,
    /// The last frame and the command that answered it (held until the next tick).
    exchange: (SensorFrame, ActuatorCommand),
    pub last_outputs: Outputs,
    pub summary: Summary,
    /// Squared peaks of gimbal angle, gimbal rate, body rate and slosh displacement.
    peaks2: [f64; 4],
    /// A derivative buffer for the sensors' accelerations.
    scratch: Vec<f64>,
    /// The sensors' true signals, reused every step (no allocation in the loop).
    truth: Vec<Truth>,
    /// The watch for ringing modes, fed the modal rates every `RINGING_DECIMATION` steps.
    ringing: Monitor,
    /// Each vortex load's shedding phase, rad (its frequency follows the airspeed).
    vortex_phase_rad: Vec<f64>,
    /// The bending moment at each of the vehicle's stations at the start of the last step,
    /// [pitch, yaw] N m (`loads`).
    moments: Vec<[f64; 2]>,
}

/// Plant steps between the ringing watch's samples (500 Hz at 1 ms: mode 4's 54 Hz well inside).
const RINGING_DECIMATION: u64 = 2;

/// Strouhal number of the shedding unless the vehicle file gives one (bluff-body value).
pub const DEFAULT_STROUHAL: f64 = 0.2;

/// Inertial position and attitude at lift-off: body X up, Z downrange along the azimuth.
fn launch_state(model: &Model) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let fp = model.vehicle.spec.flight_program.as_ref();
    let lat = fp.map_or(0.0, |p| p.launch_latitude_deg).to_radians();
    let lon = fp.map_or(0.0, |p| p.launch_longitude_deg).to_radians();
    let az = fp.map_or(90.0, |p| p.launch_azimuth_deg).to_radians();
    let alt = fp.map_or(0.0, |p| p.launch_altitude_m);
    let up = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
    let east = Vector3::new(-lon.sin(), lon.cos(), 0.0);
    let north = up.cross(&east);
    let downrange = north * az.cos() + east * az.sin();
    let y = downrange.cross(&up);
    let rot = nalgebra::Rotation3::from_basis_unchecked(&[up, y, downrange]);
    ((R_EARTH_M + alt) * up, UnitQuaternion::from_rotation_matrix(&rot))
}

impl<'a> Simulation<'a> {
    pub fn new(model: &'a Model<'a>, coefficients: &'a Coefficients, scenario: Scenario) -> Self {
        let v = model.vehicle;
        let layout = Layout {
            modes: coefficients.modes,
            pendulums: coefficients.pendulum_labels.len(),
            engines: v.spec.engines.len(),
            compliant: v
                .spec
                .engines
                .iter()
                .enumerate()
                .filter(|(_, e)| e.actuator_stiffness_n_m_per_rad.is_some())
                .fold(0, |mask, (i, _)| mask | 1 << i),
        };
        let perturbation = &scenario.perturbation;
        let engines = v
            .spec
            .engines
            .iter()
            .enumerate()
            .map(|(i, e)| EngineData {
                gimbal_station_m: e.gimbal_station_m,
                mass_kg: e.mass_kg,
                cg_aft_of_gimbal_m: e.cg_aft_of_gimbal_m,
                inertia_about_gimbal_kg_m2: e.inertia_about_gimbal_kg_m2,
                limit_rad: e.gimbal_limit_deg.to_radians(),
                rate_limit_rad_s: perturbation.gimbal_rate_limit_factor * e.gimbal_rate_limit_deg_s.to_radians(),
                bandwidth_rad_s: perturbation.actuator_bandwidth_factor
                    * std::f64::consts::TAU
                    * e.actuator_bandwidth_hz,
                damping: e.actuator_damping,
                misalignment_rad: {
                    let [p, y] = perturbation.misalignment_deg.get(i).copied().unwrap_or([0.0; 2]);
                    [(e.misalignment_deg + p).to_radians(), y.to_radians()]
                },
                compliance: e.actuator_stiffness_n_m_per_rad.map(|k| {
                    let c = Compliance {
                        stiffness_n_m_per_rad: k,
                        damping_n_m_s_per_rad: 2.0
                            * e.actuator_load_damping.unwrap_or(DEFAULT_LOAD_DAMPING)
                            * (k * e.inertia_about_gimbal_kg_m2).sqrt(),
                        backlash_rad: e.backlash_deg.to_radians(),
                        friction_n_m: e.friction_n_m,
                    };
                    if perturbation.smooth_actuators { c.smooth() } else { c }
                }),
            })
            .collect();
        let (r0, q_ir) = launch_state(model);
        let mut state = vec![0.0; layout.size()];
        state[0..3].copy_from_slice(r0.as_slice());
        let earth = Vector3::new(0.0, 0.0, OMEGA_EARTH_RAD_S);
        if scenario.environment.rotating_earth {
            state[3..6].copy_from_slice(earth.cross(&r0).as_slice());
            let w_b = q_ir.inverse() * earth;
            state[10..13].copy_from_slice(w_b.as_slice());
        }
        let qq = q_ir.quaternion();
        state[6] = qq.w;
        state[7] = qq.i;
        state[8] = qq.j;
        state[9] = qq.k;
        let mut sample = Sample::default();
        let mut aero = AeroSums::default();
        coefficients.at(0.0, 0.0, &mut sample, &mut aero);
        let inputs = StepInputs {
            thrust_n: vec![0.0; layout.engines],
            gimbal_cmd_rad: vec![[0.0; 2]; layout.engines],
            density_kg_m3: 0.0,
            drag_coefficient: 0.0,
            wind_m_s: Vector3::zeros(),
            wind_gradient_per_m: Vector3::zeros(),
            reference_area_m2: v.reference_area_m2(),
            aero,
            on_pad: true,
            vortex_force_n: vec![[0.0; 2]; v.spec.aero.vortex_loads.len()],
        };
        let ringing = Monitor::new(
            layout.modes,
            (RINGING_DECIMATION * scenario.plant_step_us) as f64 * 1e-6,
            v.spec.limits.bending_moment.iter().map(|b| b.limit_n_m).collect(),
        );
        let dispersed_sensors: Vec<Sensor> = v
            .spec
            .sensors
            .iter()
            .enumerate()
            .map(|(i, s)| Sensor {
                noise_std: perturbation.sensor_noise_factor * s.noise_std,
                bias: s.bias + perturbation.sensor_bias.get(i).copied().unwrap_or(0.0),
                ..s.clone()
            })
            .collect();
        let sensors = Sensors::new(
            &dispersed_sensors,
            scenario.plant_step_us as f64 * 1e-6,
            scenario.seed,
            scenario.sensor_noise,
            &scenario.sensor_faults,
        );
        let turbulence = TurbulenceState::new(scenario.seed, scenario.wind.turbulence.as_ref());
        let rk = Rk4::new(layout.size());
        Self {
            model,
            dynamics: Dynamics { coefficients, layout, engines, environment: scenario.environment },
            scenario,
            state,
            t_us: 0,
            rk,
            sample,
            inputs,
            sensors,
            turbulence,
            q_ir,
            stage: 0,
            on_pad: true,
            program: AttitudeProgram::new(model),
            sequence: 0,
            exchange: (SensorFrame::default(), ActuatorCommand::default()),
            last_outputs: Outputs::default(),
            summary: Summary {
                finite: true,
                bending_moments: v
                    .spec
                    .limits
                    .bending_moment
                    .iter()
                    .map(|b| MomentPeak { station_m: b.station_m, ..MomentPeak::default() })
                    .collect(),
                envelope: Envelope::new(&v.spec.limits.bending_moment.iter().map(|b| b.station_m).collect::<Vec<_>>()),
                ..Summary::default()
            },
            peaks2: [0.0; 4],
            scratch: vec![0.0; layout.size()],
            truth: Vec::with_capacity(v.spec.sensors.len()),
            ringing,
            vortex_phase_rad: vec![0.0; v.spec.aero.vortex_loads.len()],
            moments: vec![[0.0; 2]; v.spec.limits.bending_moment.len()],
        }
    }

    pub fn layout(&self) -> Layout {
        self.dynamics.layout
    }

    /// Attitude of the body in the launch frame.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        let s = &self.state;
        self.q_ir.inverse() * UnitQuaternion::from_quaternion(Quaternion::new(s[6], s[7], s[8], s[9]))
    }

    /// The coefficients used in the current step.
    pub fn coefficients(&self) -> &Sample {
        &self.sample
    }

    /// Runs to the scenario's end with `controller`, logging every tick into `log` if given; a
    /// controller port that reports a failure (a lost remote link) ends the run there.
    pub fn run(&mut self, controller: &mut dyn ControllerPort, log: Option<&mut LogFile>) -> Summary {
        self.run_observed(controller, log, &mut |_| {})
    }

    /// `run`, telling `flown` the flight time reached after every second of it (a progress
    /// display); the flight is the same step for step.
    pub fn run_observed(
        &mut self,
        controller: &mut dyn ControllerPort,
        mut log: Option<&mut LogFile>,
        flown: &mut dyn FnMut(f64),
    ) -> Summary {
        let end_us = (self.scenario.duration_s * 1e6).round() as u64;
        while self.t_us < end_us && self.summary.finite && controller.failure().is_none() {
            let next_us = (self.t_us / 1_000_000 + 1).saturating_mul(1_000_000).min(end_us);
            self.advance_to(next_us, controller, log.as_deref_mut());
            flown(self.t_us as f64 * 1e-6);
        }
        self.finish()
    }

    /// Flies on to `end_us` (or until the state turns non-finite or the port fails): every
    /// controller tick gets a frame and its command is held to the next tick. Returns the last
    /// frame and the command that answered it. The one loop every flight goes through.
    pub fn advance_to(
        &mut self,
        end_us: u64,
        controller: &mut dyn ControllerPort,
        mut log: Option<&mut LogFile>,
    ) -> (SensorFrame, ActuatorCommand) {
        while self.t_us < end_us && self.summary.finite && controller.failure().is_none() {
            if self.t_us.is_multiple_of(self.scenario.controller_period_us) {
                let frame = self.frame();
                let command = controller.tick(&frame);
                let error_deg = self.program.reference(self.t_us as f64 * 1e-6).angle_to(&self.attitude()).to_degrees();
                if !self.on_pad {
                    if command.faults != 0 || command.mode != fc_core::msg::Mode::Nominal {
                        self.summary.fault_ticks += 1;
                    }
                    self.summary.max_attitude_error_deg = self.summary.max_attitude_error_deg.max(error_deg);
                    self.record_envelope(error_deg);
                }
                let log_period = self.scenario.log_period_us.max(self.scenario.controller_period_us);
                if let Some(log) = log.as_deref_mut().filter(|_| self.t_us.is_multiple_of(log_period)) {
                    let row = self.record(&frame, &command, error_deg);
                    log.rows.push(row);
                    log.exchanges.push((frame, command));
                }
                self.exchange = (frame, command);
                self.set_command(&command);
            }
            self.step();
        }
        self.exchange
    }

    /// Applies a command to every engine it names (ZOH until the next call).
    pub fn set_command(&mut self, command: &ActuatorCommand) {
        for (e, cmd) in self.inputs.gimbal_cmd_rad.iter_mut().enumerate() {
            *cmd = if e < MAX_ENGINES {
                [f64::from(command.gimbal_rad[e][0]), f64::from(command.gimbal_rad[e][1])]
            } else {
                [0.0; 2]
            };
        }
    }

    /// Final values of the summary.
    pub fn finish(&mut self) -> Summary {
        let r = Vector3::new(self.state[0], self.state[1], self.state[2]);
        let v = Vector3::new(self.state[3], self.state[4], self.state[5]);
        self.summary.duration_s = self.t_us as f64 * 1e-6;
        self.summary.final_altitude_m = r.norm() - R_EARTH_M;
        self.summary.final_speed_m_s = v.norm();
        self.summary.final_mass_kg = self.sample.total_mass_kg;
        let [gimbal, gimbal_rate, rate, slosh] = self.peaks2.map(f64::sqrt);
        self.summary.max_gimbal_deg = gimbal.to_degrees();
        self.summary.max_gimbal_rate_deg_s = gimbal_rate.to_degrees();
        self.summary.max_rate_deg_s = rate.to_degrees();
        self.summary.max_slosh_m = slosh;
        self.summary.ringing = self.ringing.finish();
        self.summary.clone()
    }

    /// The nominal vehicle's flight time at which it has burned what this one has at `t_s`: the
    /// time into the current stage scaled by the mass flow (`Perturbation::mass_flow_factor`),
    /// `t_s` itself at the nominal flow.
    fn burned_time_s(&self, t_s: f64) -> f64 {
        let f = self.scenario.perturbation.mass_flow_factor;
        if f == 1.0 {
            return t_s;
        }
        let start = self.dynamics.coefficients.stage_starts_s.iter().copied().filter(|&s| s <= t_s).fold(0.0, f64::max);
        start + f * (t_s - start)
    }

    /// Sets the per-step inputs for the step starting now.
    pub(crate) fn prepare(&mut self) {
        let v = self.model.vehicle;
        let co = self.dynamics.coefficients;
        let h_us = self.scenario.plant_step_us;
        let t = self.t_us as f64 * 1e-6;
        let t_mid = (self.t_us as f64 + 0.5 * h_us as f64) * 1e-6;
        let stage = co.stage_at(t);
        if stage != self.stage {
            self.stage = stage;
            self.summary.staging_times_s.push(t);
            let l = self.dynamics.layout;
            self.state[l.eta(0)..l.slosh(0)].fill(0.0);
        }
        let r = Vector3::new(self.state[0], self.state[1], self.state[2]);
        let altitude = r.norm() - R_EARTH_M;
        let air = atmosphere::at_altitude(altitude);
        let mach = self.last_outputs.airspeed_m_s / air.speed_of_sound_m_s;
        let burned_s = self.burned_time_s(t_mid);
        // The stage of the step's start, whose separation may fall within the step; a faster
        // flow empties the stage sooner, it does not stage it either.
        co.in_stage(stage, burned_s, mach, &mut self.sample, &mut self.inputs.aero);
        let burn = &self.model.burn;
        let p = &self.scenario.perturbation;
        for (e, eng) in v.spec.engines.iter().enumerate() {
            let vacuum_n = p.thrust_factor * p.mass_flow_factor * burn.thrust_vac_n(v, e, burned_s);
            self.inputs.thrust_n[e] = engine::thrust_at_pressure_n(vacuum_n, eng.exit_area_m2, air.pressure_pa);
        }
        self.inputs.density_kg_m3 = if self.scenario.environment.aerodynamics { air.density_kg_m3 } else { 0.0 };
        self.inputs.drag_coefficient =
            self.scenario.perturbation.drag_factor * aero::drag_coefficient(v.cd_table.as_ref(), mach);
        // Wind at the centre of mass and its altitude gradient, in the inertial frame.
        let up = r / r.norm();
        let east = Vector3::new(0.0, 0.0, 1.0).cross(&up).normalize();
        let north = up.cross(&east);
        let wind = &self.scenario.wind;
        let at = |h: f64| {
            let (e, n) = wind.steady_en_m_s(h);
            east * e + north * n
        };
        let steady = if wind.is_calm() { Vector3::zeros() } else { at(altitude) };
        // Turbulence along and across the path through the steady air (vertical on the pad),
        // its transverse axes kept on the launch's cross-track direction.
        let earth = self.scenario.environment.air_velocity_m_s(&r);
        let v = Vector3::new(self.state[3], self.state[4], self.state[5]);
        let along = (v - steady - earth).try_normalize(1.0).unwrap_or(up);
        let cross_track = self.q_ir * Vector3::y();
        self.inputs.wind_m_s = steady + self.turbulence.velocity_m_s(&along, &cross_track);
        if !wind.is_calm() {
            self.inputs.wind_gradient_per_m = (at(altitude + 5.0) - at(altitude - 5.0)) / 10.0;
        }
        if self.on_pad {
            let weight = self.sample.total_mass_kg * crate::gravity::acceleration_m_s2(altitude);
            let thrust: f64 = self.inputs.thrust_n.iter().sum();
            if thrust > weight || self.scenario.environment.gravity == crate::dynamics::Gravity::Off {
                self.on_pad = false;
                self.summary.liftoff_s = t;
            }
        }
        self.inputs.on_pad = self.on_pad;
        self.vortex_forces(mach, h_us as f64 * 1e-6);
    }

    /// The vortex loads over the coming step: amplitude `coefficient q S_ref`, frequency
    /// `strouhal V / D`, its phase advanced at mid-step; the yaw plane a quarter period behind.
    fn vortex_forces(&mut self, mach: f64, h_s: f64) {
        let v = self.model.vehicle;
        let (Some(body), speed) = (v.body.as_ref(), self.last_outputs.airspeed_m_s) else {
            return;
        };
        let qs = 0.5 * self.inputs.density_kg_m3 * speed * speed * v.reference_area_m2();
        for (i, l) in v.spec.aero.vortex_loads.iter().enumerate() {
            let diameter = 2.0 * body.radius_m(l.station_m);
            let omega = std::f64::consts::TAU * l.strouhal.unwrap_or(DEFAULT_STROUHAL) * speed / diameter;
            let mid = self.vortex_phase_rad[i] + 0.5 * omega * h_s;
            self.vortex_phase_rad[i] += omega * h_s;
            let shedding = mach >= l.mach_from && l.mach_to.is_none_or(|to| mach <= to);
            let amplitude = if shedding { l.coefficient * qs } else { 0.0 };
            self.inputs.vortex_force_n[i] = [amplitude * mid.sin(), -amplitude * mid.cos()];
        }
    }

    /// Advances the plant by one step.
    pub fn step(&mut self) {
        self.prepare();
        let h = self.scenario.plant_step_us as f64 * 1e-6;
        let mut first: Option<Outputs> = None;
        let (dynamics, sample, inputs) = (&self.dynamics, &self.sample, &self.inputs);
        // The loads at the step's start state come with the integrator's first derivative.
        let mut moments = std::mem::take(&mut self.moments);
        let loads = !moments.is_empty() && !inputs.on_pad;
        self.rk.step(&mut self.state, h, |x, dx| {
            let out = dynamics.derivative(sample, inputs, x, dx);
            if first.is_none() && loads {
                crate::loads::bending_moments(dynamics, sample, inputs, x, dx, &out, &mut moments);
            }
            first.get_or_insert(out);
        });
        if loads {
            let t_s = self.t_us as f64 * 1e-6;
            for (peak, m) in self.summary.bending_moments.iter_mut().zip(&moments) {
                let squared = m[0] * m[0] + m[1] * m[1];
                // NaN wins, so a diverged flight's peak is NaN, at its first time.
                if !peak.max_n_m.is_nan() && (squared.is_nan() || squared > peak.max_n_m * peak.max_n_m) {
                    *peak = MomentPeak { max_n_m: squared.sqrt(), time_s: t_s, ..*peak };
                }
            }
        }
        self.moments = moments;
        // Keep the quaternion unit and the gimbals inside their stops.
        let norm = self.state[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
        self.state[6..10].iter_mut().for_each(|v| *v /= norm);
        let l = self.dynamics.layout;
        for (e, eng) in self.dynamics.engines.iter().enumerate() {
            for axis in [0, 2] {
                let a = l.actuator(e) + axis;
                self.state[a] = self.state[a].clamp(-eng.limit_rad, eng.limit_rad);
                self.state[a + 1] = self.state[a + 1].clamp(-eng.rate_limit_rad_s, eng.rate_limit_rad_s);
            }
        }
        let out = first.unwrap_or_default();
        self.last_outputs = out;
        self.t_us += self.scenario.plant_step_us;
        self.turbulence.step(out.airspeed_m_s, h);
        let (analog, sampling) = (self.sensors.has_anti_alias(), self.sensors.samples_at(self.t_us));
        if analog || sampling {
            let truth = self.truth(sampling);
            if analog {
                self.sensors.advance_anti_alias(&truth);
            }
            if sampling {
                self.sensors.sample(self.t_us, &truth);
            }
            self.truth = truth;
        }
        self.track_peaks(&out);
        if self.summary.steps.is_multiple_of(RINGING_DECIMATION) {
            let l = self.dynamics.layout;
            let n = l.modes;
            let eta_dot = [&self.state[l.eta_dot(0)..l.eta_dot(0) + n], &self.state[l.eta_dot(1)..l.eta_dot(1) + n]];
            let s = &self.sample;
            self.ringing.record(self.t_us as f64 * 1e-6, eta_dot, &s.omega_rad_s, &s.damping, &s.cuts);
        }
    }

    /// This tick's values into the envelope (`envelope::Envelope`'s quantities).
    fn record_envelope(&mut self, attitude_error_deg: f64) {
        let o = &self.last_outputs;
        let q = o.dynamic_pressure_pa;
        let alpha = o.total_alpha_rad();
        let l = self.dynamics.layout;
        let x = &self.state;
        let gimbal = (0..l.engines).map(|e| l.actuator(e)).map(|a| x[a].hypot(x[a + 2])).fold(0.0, f64::max);
        let fixed = [
            attitude_error_deg,
            if q > 1000.0 { alpha.to_degrees() } else { 0.0 },
            if q > 1.0 { q * alpha } else { 0.0 },
            gimbal.to_degrees(),
        ];
        let moments = self.moments.iter().map(|m| m[0].hypot(m[1]));
        self.summary.envelope.record(self.t_us as f64 * 1e-6, fixed.into_iter().chain(moments));
    }

    fn track_peaks(&mut self, out: &Outputs) {
        let s = &mut self.summary;
        s.steps += 1;
        // A non-finite state never recovers: checking at each controller tick is enough.
        if self.t_us.is_multiple_of(self.scenario.controller_period_us) && !self.state.iter().all(|v| v.is_finite()) {
            s.finite = false;
        }
        let t = self.t_us as f64 * 1e-6;
        if out.dynamic_pressure_pa > s.max_dynamic_pressure_pa {
            s.max_dynamic_pressure_pa = out.dynamic_pressure_pa;
            s.max_q_time_s = t;
            s.max_q_mach = out.airspeed_m_s / atmosphere::at_altitude(out.altitude_m).speed_of_sound_m_s;
        }
        if out.dynamic_pressure_pa > 1.0 {
            let alpha = out.total_alpha_rad();
            if out.dynamic_pressure_pa > 1000.0 {
                s.max_alpha_deg = s.max_alpha_deg.max(alpha.to_degrees());
            }
            s.max_q_alpha_pa_rad = s.max_q_alpha_pa_rad.max(out.dynamic_pressure_pa * alpha);
        }
        let l = self.dynamics.layout;
        let x = &self.state;
        let norm2 = |a: usize, b: usize| x[a] * x[a] + x[b] * x[b];
        let peaks = &mut self.peaks2;
        for e in 0..l.engines {
            let a = l.actuator(e);
            peaks[0] = peaks[0].max(norm2(a, a + 2));
            peaks[1] = peaks[1].max(norm2(a + 1, a + 3));
        }
        peaks[2] = peaks[2].max(norm2(11, 12));
        for j in 0..l.pendulums {
            let k = l.slosh(j);
            peaks[3] = peaks[3].max(norm2(k, k + 2));
        }
        // The coordinates of both planes, not their rates (which sit between them).
        for plane in 0..2 {
            for v in &x[l.eta(plane)..l.eta_dot(plane)] {
                s.max_bending_eta = s.max_bending_eta.max(v.abs());
            }
        }
    }

    /// The bending moment at each of the vehicle file's stations at the start of the last step,
    /// [pitch, yaw] N m (`loads`; zero on the pad).
    pub fn bending_moments_n_m(&self) -> &[[f64; 2]] {
        &self.moments
    }

    /// Mode values of the current coefficients at a point.
    fn modal(&self, p: Point) -> (&[f64], &[f64]) {
        let n = self.dynamics.layout.modes;
        let k = self.dynamics.coefficients.point(p) * n;
        (&self.sample.phi[k..k + n], &self.sample.slope[k..k + n])
    }

    /// The true signal of every sensor at the current state, in the reused buffer; the attitudes
    /// only when a sensor samples now (between samples the analog filters need the signals alone).
    fn truth(&mut self, sampling: bool) -> Vec<Truth> {
        let mut out = std::mem::take(&mut self.truth);
        let l = self.dynamics.layout;
        let n = l.modes;
        let t_us = self.t_us;
        // An accelerometer needs the accelerations: one more derivative, where it samples now or
        // has an analog filter to advance every step.
        let needs_accel = self
            .sensors
            .specs
            .iter()
            .enumerate()
            .any(|(i, s)| s.kind == SensorKind::Accelerometer && self.sensors.reads_signal(i, t_us));
        let outputs = if needs_accel {
            self.dynamics.derivative(&self.sample, &self.inputs, &self.state, &mut self.scratch)
        } else {
            self.scratch.fill(0.0);
            self.last_outputs
        };
        let dx = &self.scratch;
        let eta_ddot = [&dx[l.eta_dot(0)..l.eta_dot(0) + n], &dx[l.eta_dot(1)..l.eta_dot(1) + n]];
        let s = &self.state;
        let eta = [&s[l.eta(0)..l.eta(0) + n], &s[l.eta(1)..l.eta(1) + n]];
        let eta_dot = [&s[l.eta_dot(0)..l.eta_dot(0) + n], &s[l.eta_dot(1)..l.eta_dot(1) + n]];
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let attitude = if sampling { self.attitude() } else { UnitQuaternion::identity() };
        let w = Vector3::new(s[10], s[11], s[12]);
        let x_cg = self.sample.cg_station_m;
        out.clear();
        out.extend((0..self.sensors.specs.len()).map(|i| {
            let spec = &self.sensors.specs[i];
            let (phi, slope) = self.modal(Point::Sensor(i));
            // The sensor's axes: the body's, turned by the local slope of the bent structure.
            let turned =
                || UnitQuaternion::from_scaled_axis(Vector3::new(0.0, dot(slope, eta[0]), -dot(slope, eta[1])));
            let signal = match spec.kind {
                _ if !self.sensors.reads_signal(i, t_us) => [0.0; 3],
                SensorKind::Ins => [0.0; 3],
                SensorKind::RateGyro => [w.x, w.y + dot(slope, eta_dot[0]), w.z - dot(slope, eta_dot[1])],
                SensorKind::Accelerometer => {
                    let xi = x_cg - spec.station_m;
                    let wd = outputs.angular_accel;
                    let f = outputs.specific_force;
                    // The point's specific force in body axes (rigid, rotational, elastic),
                    // read along the turned axes: the lateral axes pick up the axial
                    // specific force times the local slope.
                    let point = Vector3::new(
                        f.x,
                        f.y + wd.z * xi + w.x * w.y * xi + dot(phi, eta_ddot[1]),
                        f.z - wd.y * xi + w.x * w.z * xi + dot(phi, eta_ddot[0]),
                    );
                    let read = turned().inverse() * point;
                    [0.0, read.y, read.z]
                }
            };
            Truth { attitude: if sampling { attitude * turned() } else { attitude }, signal }
        }));
        out
    }

    /// The sensor frame for the tick at the current time.
    pub fn frame(&mut self) -> SensorFrame {
        self.sensors.deliver(self.t_us);
        let mut f = SensorFrame { sequence: self.sequence, time_us: self.t_us, ..SensorFrame::default() };
        self.sequence = self.sequence.wrapping_add(1);
        let (mut gyros, mut accels) = (0, 0);
        for (i, spec) in self.sensors.specs.iter().enumerate() {
            let Some((reading, attitude)) = self.sensors.latest(i) else {
                if spec.kind == SensorKind::RateGyro {
                    gyros += 1;
                } else if spec.kind == SensorKind::Accelerometer {
                    accels += 1;
                }
                continue;
            };
            match spec.kind {
                SensorKind::Ins if f.valid & valid::INS == 0 => {
                    let q = attitude.quaternion();
                    f.attitude = [q.w as f32, q.i as f32, q.j as f32, q.k as f32];
                    f.valid |= valid::INS;
                }
                SensorKind::RateGyro if gyros < MAX_GYROS => {
                    f.gyro_rad_s[gyros] = [reading[0] as f32, reading[1] as f32, reading[2] as f32];
                    f.valid |= valid::GYRO0 << gyros;
                    gyros += 1;
                }
                SensorKind::Accelerometer if accels < MAX_ACCELEROMETERS => {
                    f.accel_m_s2[accels] = [reading[1] as f32, reading[2] as f32];
                    f.valid |= valid::ACCEL0 << accels;
                    accels += 1;
                }
                _ => {}
            }
        }
        f
    }

    /// Names of the logged channels, in the order of `record`.
    pub fn channel_names(&self) -> Vec<String> {
        let l = self.dynamics.layout;
        let mut names: Vec<String> = [
            "t_s",
            "altitude_m",
            "airspeed_m_s",
            "dynamic_pressure_pa",
            "alpha_deg",
            "beta_deg",
            "pitch_deg",
            "yaw_deg",
            "roll_deg",
            "rate_x_rad_s",
            "rate_y_rad_s",
            "rate_z_rad_s",
            "pos_x_m",
            "pos_y_m",
            "pos_z_m",
            "vel_x_m_s",
            "vel_y_m_s",
            "vel_z_m_s",
            "mass_kg",
            "cg_station_m",
            "axial_accel_m_s2",
            "attitude_error_deg",
            "q_alpha_pa_rad",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
        for plane in ["pitch", "yaw"] {
            for k in 1..=l.modes {
                names.push(format!("eta_{plane}_{k}"));
            }
        }
        for (tank, h) in &self.dynamics.coefficients.pendulum_labels {
            let label = tank.replace(' ', "_");
            names.push(format!("slosh_z_m_{label}_{h}"));
            names.push(format!("slosh_y_m_{label}_{h}"));
        }
        for e in &self.model.vehicle.spec.engines {
            let label = e.name.replace(' ', "_");
            names.extend([
                format!("gimbal_pitch_rad_{label}"),
                format!("gimbal_yaw_rad_{label}"),
                format!("cmd_pitch_rad_{label}"),
                format!("cmd_yaw_rad_{label}"),
                format!("thrust_n_{label}"),
            ]);
        }
        for g in 0..MAX_GYROS {
            names.extend([format!("gyro{g}_y_rad_s"), format!("gyro{g}_z_rad_s")]);
        }
        for a in 0..MAX_ACCELEROMETERS {
            names.extend([format!("accel{a}_y_m_s2"), format!("accel{a}_z_m_s2")]);
        }
        names.extend(["ins_q_w", "ins_q_x", "ins_q_y", "ins_q_z"].map(String::from));
        for b in &self.model.vehicle.spec.limits.bending_moment {
            names.extend(["pitch", "yaw"].map(|plane| format!("bending_moment_{plane}_n_m_at_{}m", b.station_m)));
        }
        names
    }

    /// One log row at the current tick, with the attitude's error from the flight program.
    fn record(&self, frame: &SensorFrame, command: &ActuatorCommand, attitude_error_deg: f64) -> Vec<f64> {
        let s = &self.state;
        let l = self.dynamics.layout;
        let o = &self.last_outputs;
        let q = self.attitude();
        let x_b = q * Vector3::x();
        let (roll, _, _) = q.euler_angles();
        let mut row = vec![
            self.t_us as f64 * 1e-6,
            o.altitude_m,
            o.airspeed_m_s,
            o.dynamic_pressure_pa,
            o.alpha_rad().to_degrees(),
            o.beta_rad().to_degrees(),
            x_b.x.atan2(x_b.z).to_degrees(),
            x_b.y.asin().to_degrees(),
            roll.to_degrees(),
            s[10],
            s[11],
            s[12],
            s[0],
            s[1],
            s[2],
            s[3],
            s[4],
            s[5],
            self.sample.total_mass_kg,
            self.sample.cg_station_m,
            o.specific_force.x,
            attitude_error_deg,
            o.dynamic_pressure_pa * o.total_alpha_rad(),
        ];
        row.extend_from_slice(
            &s[l.eta(0)..l.slosh(0)]
                .chunks(l.modes)
                .enumerate()
                .filter(|(i, _)| i % 2 == 0)
                .flat_map(|(_, c)| c.to_vec())
                .collect::<Vec<_>>(),
        );
        for j in 0..l.pendulums {
            row.push(s[l.slosh(j)]);
            row.push(s[l.slosh(j) + 2]);
        }
        for e in 0..l.engines {
            let a = l.actuator(e);
            let cmd = if e < MAX_ENGINES { command.gimbal_rad[e] } else { [0.0; 2] };
            row.extend([s[a], s[a + 2], f64::from(cmd[0]), f64::from(cmd[1]), self.inputs.thrust_n[e]]);
        }
        for g in 0..MAX_GYROS {
            row.extend([f64::from(frame.gyro_rad_s[g][1]), f64::from(frame.gyro_rad_s[g][2])]);
        }
        for a in 0..MAX_ACCELEROMETERS {
            row.extend([f64::from(frame.accel_m_s2[a][0]), f64::from(frame.accel_m_s2[a][1])]);
        }
        row.extend(frame.attitude.map(f64::from));
        row.extend(self.moments.iter().flatten());
        row
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::Baseline;
    use crate::linearize::Plane;
    use crate::state_space::Signal;
    use crate::{Model, Vehicle};

    /// The example, its first stage flown to `t_s` by the baseline controller without noise.
    fn example_at(v: &Vehicle, t_s: f64, test: impl FnOnce(&mut Simulation)) {
        let model = Model::new(v);
        let co = Coefficients::new(&model, 2).unwrap();
        let mut scenario = Scenario::nominal(&model, t_s + 1.0);
        scenario.sensor_noise = false;
        let period = scenario.controller_period_us;
        let mut controller = Baseline::new(&model, &co, period as f64 * 1e-6);
        let mut sim = Simulation::new(&model, &co, scenario);
        sim.advance_to((t_s * 1e6) as u64, &mut controller, None);
        test(&mut sim);
    }

    #[test]
    fn the_linear_accelerometer_is_the_sensor_truth_differentiated() {
        // The sensor's true reading (read along its bent axes) and the linear model's output
        // row are two codes for one quantity: a small bending deflection must move both alike,
        // the axial specific force times the local slope included.
        let v = crate::example_vehicle();
        let accel = v.spec.sensors.iter().position(|s| s.kind == SensorKind::Accelerometer).unwrap();
        example_at(&v, 60.0, |sim| {
            let lin = sim.linearize(&[Plane::Pitch]);
            sim.prepare();
            let l = sim.layout();
            let state = sim.state.clone();
            let read = |sim: &mut Simulation, d: f64| {
                sim.state = state.clone();
                sim.state[l.eta(0)] += d;
                sim.truth(true)[accel].signal[2]
            };
            let h = 1e-4;
            let truth = (read(sim, h) - read(sim, -h)) / (2.0 * h);
            let row = (lin.outputs.iter())
                .position(|o| matches!(o, Signal::Measurement { kind: SensorKind::Accelerometer, .. }))
                .unwrap();
            let col = lin
                .states
                .iter()
                .position(|s| *s == Signal::Bending { plane: Plane::Pitch, mode: 1, rate: false })
                .unwrap();
            let linear = lin.c[(row, col)];
            // Measured 1.5e-9 relative (the two difference steps; without the slope term 1.4 %).
            assert!((linear / truth - 1.0).abs() < 1e-7, "linear {linear} vs truth {truth}");
        });
    }

    /// A campaign's sensor dispersion reaches the frames: in the first frame with readings
    /// (before the readings could steer the vehicle apart) each reading is the nominal one plus the added bias
    /// (an INS's as a rotation of that angle about each axis), and the noise scales with its
    /// factor (the same stream, so twice the deviation from the noise-free reading).
    #[test]
    fn a_dispersed_sensor_reads_its_added_bias_and_its_scaled_noise() {
        use crate::scenario::Perturbation;
        let v = crate::example_vehicle();
        let model = Model::new(&v);
        let co = Coefficients::new(&model, 2).unwrap();
        let frame = |noise: bool, perturbation: Perturbation| {
            let mut scenario = Scenario::nominal(&model, 1.0);
            (scenario.sensor_noise, scenario.perturbation) = (noise, perturbation);
            let mut controller = Baseline::new(&model, &co, scenario.controller_period_us as f64 * 1e-6);
            // The second tick's frame: the first frame is empty and its command (the same in
            // every run) is the only one that has acted.
            let second_tick_us = scenario.controller_period_us + 1;
            Simulation::new(&model, &co, scenario).advance_to(second_tick_us, &mut controller, None).0
        };
        let kinds: Vec<SensorKind> = v.spec.sensors.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [SensorKind::Ins, SensorKind::RateGyro, SensorKind::RateGyro, SensorKind::Accelerometer]);
        let bias = vec![2e-3, 1e-3, -3e-3, 0.05];
        let (clean, biased) = (
            frame(false, Perturbation::default()),
            frame(false, Perturbation { sensor_bias: bias.clone(), ..Default::default() }),
        );
        let close = |a: f32, b: f32, want: f64| ((f64::from(a) - f64::from(b)) - want).abs() < 1e-6;
        for (g, b) in [(0, bias[1]), (1, bias[2])] {
            assert!((0..3).all(|k| close(biased.gyro_rad_s[g][k], clean.gyro_rad_s[g][k], b)), "gyro {g}");
        }
        assert!((0..2).all(|k| close(biased.accel_m_s2[0][k], clean.accel_m_s2[0][k], bias[3])));
        let q = |f: &SensorFrame| {
            let [w, x, y, z] = f.attitude.map(f64::from);
            UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
        };
        let error = (q(&clean).inverse() * q(&biased)).scaled_axis();
        assert!((error - Vector3::repeat(bias[0])).norm() < 1e-6, "INS {error}");
        // Noise x2: twice the noisy frame's deviation from the clean one (f32 rounding aside).
        let noisy = |factor: f64| frame(true, Perturbation { sensor_noise_factor: factor, ..Default::default() });
        let (once, twice) = (noisy(1.0), noisy(2.0));
        for k in 0..3 {
            let d1 = f64::from(once.gyro_rad_s[0][k]) - f64::from(clean.gyro_rad_s[0][k]);
            assert!(
                d1.abs() > 1e-5 && close(twice.gyro_rad_s[0][k], clean.gyro_rad_s[0][k], 2.0 * d1),
                "axis {k}: {d1}"
            );
        }
        assert_eq!(noisy(0.0), clean);
    }

    #[test]
    fn a_vortex_load_sheds_at_its_strouhal_frequency_with_its_amplitude() {
        // At 6 m (the cone-cylinder shoulder, D = 3.7 m) with St = 0.25 between Mach 0.8 and 1.5:
        // f = St V / D and amplitude C q S_ref, the yaw force a quarter period behind.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
        let load = "vortex_loads = [{ name = \"shoulder\", station_m = 6.0, coefficient = 0.01, strouhal = 0.25, mach_from = 0.8, mach_to = 1.5 }]\n";
        let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap().replacen(
            "[aero]\n",
            &format!("[aero]\n{load}"),
            1,
        );
        let v = Vehicle::from_text(&text, "kestrel2.toml", &dir).unwrap();
        let model = Model::new(&v);
        let co = Coefficients::new(&model, 2).unwrap();
        let mut scenario = Scenario::nominal(&model, 60.0);
        scenario.sensor_noise = false;
        let period = scenario.controller_period_us;
        let mut controller = Baseline::new(&model, &co, period as f64 * 1e-6);
        let mut sim = Simulation::new(&model, &co, scenario);
        // Subsonic at 20 s: no shedding.
        sim.advance_to(20_000_000, &mut controller, None);
        sim.step();
        assert_eq!(sim.inputs.vortex_force_n[0], [0.0, 0.0]);
        sim.advance_to(50_000_000, &mut controller, None);
        let (mut t, mut pitch, mut yaw, mut expected_hz, mut amplitude) = (vec![], vec![], vec![], 0.0, 0.0_f64);
        for _ in 0..500 {
            sim.step();
            let out = sim.last_outputs;
            t.push(sim.t_us as f64 * 1e-6);
            pitch.push(sim.inputs.vortex_force_n[0][0]);
            yaw.push(sim.inputs.vortex_force_n[0][1]);
            expected_hz += 0.25 * out.airspeed_m_s / 3.7 / 500.0;
            amplitude = amplitude.max(0.01 * out.dynamic_pressure_pa * v.reference_area_m2());
        }
        let crossings: Vec<f64> =
            (1..t.len()).filter(|&i| pitch[i - 1] < 0.0 && pitch[i] >= 0.0).map(|i| t[i]).collect();
        let f = (crossings.len() - 1) as f64 / (crossings[crossings.len() - 1] - crossings[0]);
        // Measured within 0.11 % (the speed moves over the half second), the peak 0.04 % below
        // the largest amplitude of the window.
        assert!((f / expected_hz - 1.0).abs() < 5e-3, "{f} Hz vs {expected_hz} Hz");
        let peak = pitch.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        assert!((peak / amplitude - 1.0).abs() < 1e-2, "{peak} N vs {amplitude} N");
        // The two planes together trace a circle: pitch^2 + yaw^2 is the amplitude squared.
        let radius = pitch.iter().zip(&yaw).map(|(p, y)| (p * p + y * y).sqrt()).fold(0.0_f64, f64::max);
        assert!((radius / amplitude - 1.0).abs() < 1e-2, "{radius} N vs {amplitude} N");
    }
}
