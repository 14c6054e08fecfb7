//! Frozen-time linearization of the flexible plant about its state at a flight time.
//!
//! The operating point is the simulation's state at time T on the reference flight, with the
//! coefficients, thrust and atmosphere frozen at T. Perturbation coordinates per lateral plane
//! (pitch: rotation about body Y, translation along body Z; yaw: about Z, along Y):
//! `theta` (a small rotation of the body from its attitude at T), `q` (body rate), `w` (inertial
//! velocity along the body axis Z of the operating point, so `w / V` is the angle-of-attack
//! perturbation), `z` (drift along the same direction), every bending mode `eta_k, eta_k'`,
//! every slosh pendulum `y_j, y_j'`, and each engine's actuator `delta, delta'` (and a compliant
//! actuator's nozzle, `nozzle, nozzle'`). Inputs: the
//! gimbal command of each engine in that plane, the wind angle of attack (a wind along the
//! body axis of magnitude `-V alpha_w`) and each vortex load's lateral force. Outputs: every sensor in that plane (INS angle, gyro
//! rate, accelerometer), the rigid angle of attack and each gimbal angle.
//!
//! The matrices are central differences of the plant's own derivative (`dynamics`) with steps
//! scaled to each coordinate (`1e-6` of its typical size), so the linear model is the model the
//! simulation flies; the rows of `theta` and `z` are the exact kinematics `theta' = q - q_0`,
//! `z' = w`. Terms from the rate of the reference itself (products with `q_0` ~ 0.01 rad/s) are
//! dropped, as frozen-time design models do.

use crate::coefficients::Point;
use crate::dynamics::Layout;
use crate::sim::Simulation;
use crate::state_space::{Lti, Part, Signal};
use crate::vehicle::spec::SensorKind;
use nalgebra::{DMatrix, Quaternion, UnitQuaternion, Vector3};

/// A lateral plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    Pitch,
    Yaw,
}

/// What a perturbation coordinate moves in the full state.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Coordinate {
    Rotation(Vector3<f64>),
    Rate(usize),
    Velocity(Vector3<f64>),
    Position(Vector3<f64>),
    State(usize),
}

/// What an input moves.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Input {
    Gimbal(usize, usize),
    WindAlpha(Vector3<f64>),
    /// A vortex load's lateral force in a plane (body Z in pitch, Y in yaw), N.
    Vortex(usize, usize),
}

/// Difference step of a vortex force: it enters linearly, and a newton-sized step would be lost
/// in the rounding of accelerations of a 200-tonne body.
const VORTEX_STEP_N: f64 = 1e3;

impl Simulation<'_> {
    /// The first burning engine whose actuator is at its rate limit or against a stop in either
    /// plane: there the linear model is of the saturated actuator (a limiter's difference
    /// quotient), not of the free vehicle.
    pub fn saturated_actuator(&self) -> Option<usize> {
        let t_s = self.t_us as f64 * 1e-6;
        let l = self.dynamics.layout;
        self.dynamics.engines.iter().enumerate().position(|(e, data)| {
            let x = &self.state[l.actuator(e)..l.actuator(e) + 4];
            self.model.burn.burning(e, t_s)
                && [0, 2].iter().any(|&k| x[k].abs() >= data.limit_rad || x[k + 1].abs() >= data.rate_limit_rad_s)
        })
    }

    /// The linear model of the given planes at the current time. A compliant actuator's free
    /// play and bearing friction are not linearizable (a dead zone has no slope at rest, a
    /// Coulomb torque no small-signal value): the model keeps its spring and damping only.
    pub fn linearize(&mut self, planes: &[Plane]) -> Lti {
        let nonlinear = self.dynamics.engines.clone();
        for c in self.dynamics.engines.iter_mut().filter_map(|e| e.compliance.as_mut()) {
            *c = c.smooth();
        }
        let model = self.linearize_smooth(planes);
        self.dynamics.engines = nonlinear;
        model
    }

    fn linearize_smooth(&mut self, planes: &[Plane]) -> Lti {
        self.prepare();
        let l: Layout = self.dynamics.layout;
        let x0 = self.state.clone();
        let q0 = UnitQuaternion::from_quaternion(Quaternion::new(x0[6], x0[7], x0[8], x0[9]));
        let speed = self.last_outputs.airspeed_m_s.max(1.0);
        let spec = &self.model.vehicle.spec;
        let engines: Vec<Part> = spec.engines.iter().enumerate().map(|(e, en)| Part::new(e, &en.name)).collect();
        let labels = self.dynamics.coefficients.pendulum_labels.clone();
        let mut coords: Vec<(Signal, Coordinate, f64)> = Vec::new();
        let mut inputs: Vec<(Signal, Input)> = Vec::new();
        for &plane in planes {
            let (axis, rate, lateral, p, slosh, act) = match plane {
                Plane::Pitch => (Vector3::y(), 11, Vector3::z(), 0, 0, 0),
                Plane::Yaw => (Vector3::z(), 12, Vector3::y(), 1, 2, 2),
            };
            let dir = q0 * lateral;
            coords.push((Signal::Attitude(plane), Coordinate::Rotation(axis), 1e-3));
            coords.push((Signal::Rate(plane), Coordinate::Rate(rate), 1e-3));
            coords.push((Signal::Velocity(plane), Coordinate::Velocity(dir), 1e-3 * speed));
            coords.push((Signal::Drift(plane), Coordinate::Position(dir), 1.0));
            for k in 0..l.modes {
                let mode = |rate| Signal::Bending { plane, mode: k + 1, rate };
                coords.push((mode(false), Coordinate::State(l.eta(p) + k), 1e-2));
                coords.push((mode(true), Coordinate::State(l.eta_dot(p) + k), 1e-1));
            }
            for (j, (tank, h)) in labels.iter().enumerate() {
                let pendulum = |rate| Signal::Slosh { plane, tank: tank.replace(' ', "_"), harmonic: *h, rate };
                coords.push((pendulum(false), Coordinate::State(l.slosh(j) + slosh), 1e-2));
                coords.push((pendulum(true), Coordinate::State(l.slosh(j) + slosh + 1), 1e-2));
            }
            for (e, engine) in engines.iter().enumerate() {
                let gimbal = |rate| Signal::Gimbal { plane, engine: engine.clone(), rate };
                coords.push((gimbal(false), Coordinate::State(l.actuator(e) + act), 1e-3));
                coords.push((gimbal(true), Coordinate::State(l.actuator(e) + act + 1), 1e-2));
                if let Some(nz) = l.nozzle(e) {
                    let nozzle = |rate| Signal::Nozzle { plane, engine: engine.clone(), rate };
                    coords.push((nozzle(false), Coordinate::State(nz + act), 1e-3));
                    coords.push((nozzle(true), Coordinate::State(nz + act + 1), 1e-2));
                }
                inputs.push((Signal::GimbalCommand { plane, engine: Some(engine.clone()) }, Input::Gimbal(e, p)));
            }
            inputs.push((Signal::WindAlpha(plane), Input::WindAlpha(dir * -speed)));
            for (i, load) in spec.aero.vortex_loads.iter().enumerate() {
                inputs.push((Signal::Vortex { plane, load: Part::new(i, &load.name) }, Input::Vortex(i, p)));
            }
        }
        let sensors = spec.sensors.clone();
        let mut output_names: Vec<Signal> = Vec::new();
        for &plane in planes {
            for (i, s) in sensors.iter().enumerate() {
                output_names.push(Signal::Measurement { plane, sensor: Part::new(i, &s.name), kind: s.kind });
            }
            output_names.push(Signal::AngleOfAttack(plane));
        }
        let n = coords.len();
        let mut dx = vec![0.0; x0.len()];
        // Local derivative and outputs at a perturbation (coordinate index or input index, size).
        let mut eval = |sim: &mut Simulation, which: Option<(bool, usize, f64)>| -> (Vec<f64>, Vec<f64>) {
            let mut x = x0.clone();
            let saved_inputs = sim.inputs.clone();
            if let Some((is_input, k, h)) = which {
                if is_input {
                    match inputs[k].1 {
                        Input::Gimbal(e, axis) => sim.inputs.gimbal_cmd_rad[e][axis] += h,
                        Input::WindAlpha(dir) => sim.inputs.wind_m_s += dir * h,
                        Input::Vortex(i, p) => sim.inputs.vortex_force_n[i][p] += h,
                    }
                } else {
                    match coords[k].1 {
                        Coordinate::Rotation(axis) => {
                            let q = q0 * UnitQuaternion::from_scaled_axis(axis * h);
                            let qq = q.quaternion();
                            x[6..10].copy_from_slice(&[qq.w, qq.i, qq.j, qq.k]);
                        }
                        Coordinate::Rate(i) | Coordinate::State(i) => x[i] += h,
                        Coordinate::Velocity(d) => x[3..6].iter_mut().zip(d.iter()).for_each(|(a, b)| *a += h * b),
                        Coordinate::Position(d) => x[0..3].iter_mut().zip(d.iter()).for_each(|(a, b)| *a += h * b),
                    }
                }
            }
            let out = sim.dynamics.derivative(&sim.sample, &sim.inputs, &x, &mut dx);
            sim.inputs = saved_inputs;
            let accel = Vector3::new(dx[3], dx[4], dx[5]);
            let local: Vec<f64> = coords
                .iter()
                .map(|(_, c, _)| match *c {
                    // Exact kinematics rows are filled below.
                    Coordinate::Rotation(_) | Coordinate::Position(_) => 0.0,
                    Coordinate::Rate(i) | Coordinate::State(i) => dx[i],
                    Coordinate::Velocity(d) => accel.dot(&d),
                })
                .collect();
            // Sensor outputs in the perturbed state.
            let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9]));
            let rot = (q0.inverse() * q).scaled_axis();
            let w = Vector3::new(x[10], x[11], x[12]);
            let nm = l.modes;
            let co = sim.dynamics.coefficients;
            let mut y = Vec::new();
            for &plane in planes {
                let (p, sign, axis) = if plane == Plane::Pitch { (0, 1.0, 1) } else { (1, -1.0, 2) };
                let eta = &x[l.eta(p)..l.eta(p) + nm];
                let eta_dot = &x[l.eta_dot(p)..l.eta_dot(p) + nm];
                let eta_ddot = &dx[l.eta_dot(p)..l.eta_dot(p) + nm];
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
                for (i, s) in sensors.iter().enumerate() {
                    let k = co.point(Point::Sensor(i)) * nm;
                    let (phi, slope) = (&sim.sample.phi[k..k + nm], &sim.sample.slope[k..k + nm]);
                    y.push(match s.kind {
                        SensorKind::Ins => rot[axis] + sign * dot(slope, eta),
                        SensorKind::RateGyro => w[axis] + sign * dot(slope, eta_dot),
                        SensorKind::Accelerometer => {
                            let xi = sim.sample.cg_station_m - s.station_m;
                            let f = out.specific_force;
                            let wd = out.angular_accel;
                            // Read along the bent axis: the axial specific force times the slope.
                            let bent = f.x * dot(slope, eta);
                            if plane == Plane::Pitch {
                                f.z - wd.y * xi + dot(phi, eta_ddot) + bent
                            } else {
                                f.y + wd.z * xi + dot(phi, eta_ddot) + bent
                            }
                        }
                    });
                }
                y.push(if plane == Plane::Pitch { out.alpha_rad() } else { out.beta_rad() });
            }
            (local, y)
        };
        let (mut a, mut c) = (DMatrix::zeros(n, n), DMatrix::zeros(output_names.len(), n));
        let (mut b, mut d) = (DMatrix::zeros(n, inputs.len()), DMatrix::zeros(output_names.len(), inputs.len()));
        for j in 0..n {
            let h = coords[j].2 * 1e-3;
            let (fp, yp) = eval(self, Some((false, j, h)));
            let (fm, ym) = eval(self, Some((false, j, -h)));
            for i in 0..n {
                a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
            for i in 0..output_names.len() {
                c[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
            }
        }
        for j in 0..inputs.len() {
            let h = if matches!(inputs[j].1, Input::Vortex(..)) { VORTEX_STEP_N } else { 1e-6 };
            let (fp, yp) = eval(self, Some((true, j, h)));
            let (fm, ym) = eval(self, Some((true, j, -h)));
            for i in 0..n {
                b[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
            for i in 0..output_names.len() {
                d[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
            }
        }
        // Exact kinematics: theta' = rate, drift' = v.
        for (i, (_, c_i, _)) in coords.iter().enumerate() {
            match c_i {
                Coordinate::Rotation(_) => {
                    a.row_mut(i).fill(0.0);
                    a[(i, i + 1)] = 1.0;
                    b.row_mut(i).fill(0.0);
                }
                Coordinate::Position(_) => {
                    a.row_mut(i).fill(0.0);
                    a[(i, i - 1)] = 1.0;
                    b.row_mut(i).fill(0.0);
                }
                _ => {}
            }
        }
        Lti {
            a,
            b,
            c,
            d,
            dt: None,
            states: coords.into_iter().map(|c| c.0).collect(),
            inputs: inputs.into_iter().map(|i| i.0).collect(),
            outputs: output_names,
        }
    }
}
