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
use crate::vehicle::spec::SensorKind;
use nalgebra::{DMatrix, Quaternion, UnitQuaternion, Vector3};

/// A lateral plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    Pitch,
    Yaw,
}

/// A linear model with names (the LTI JSON of the toolbox).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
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
    pub fn linearize(&mut self, planes: &[Plane]) -> LinearModel {
        let nonlinear = self.dynamics.engines.clone();
        for c in self.dynamics.engines.iter_mut().filter_map(|e| e.compliance.as_mut()) {
            c.backlash_rad = 0.0;
            c.friction_n_m = 0.0;
        }
        let model = self.linearize_smooth(planes);
        self.dynamics.engines = nonlinear;
        model
    }

    fn linearize_smooth(&mut self, planes: &[Plane]) -> LinearModel {
        self.prepare();
        let l: Layout = self.dynamics.layout;
        let x0 = self.state.clone();
        let q0 = UnitQuaternion::from_quaternion(Quaternion::new(x0[6], x0[7], x0[8], x0[9]));
        let speed = self.last_outputs.airspeed_m_s.max(1.0);
        let engine_names: Vec<String> =
            self.model.vehicle.spec.engines.iter().map(|e| e.name.replace(' ', "_")).collect();
        let labels = self.dynamics.coefficients.pendulum_labels.clone();
        let mut coords: Vec<(String, Coordinate, f64)> = Vec::new();
        let mut inputs: Vec<(String, Input)> = Vec::new();
        for &plane in planes {
            let (axis, rate, lateral, p, slosh, act, name) = match plane {
                Plane::Pitch => (Vector3::y(), 11, Vector3::z(), 0, 0, 0, "pitch"),
                Plane::Yaw => (Vector3::z(), 12, Vector3::y(), 1, 2, 2, "yaw"),
            };
            let dir = q0 * lateral;
            coords.push((format!("theta_{name}_rad"), Coordinate::Rotation(axis), 1e-3));
            coords.push((format!("rate_{name}_rad_s"), Coordinate::Rate(rate), 1e-3));
            coords.push((format!("v_{name}_m_s"), Coordinate::Velocity(dir), 1e-3 * speed));
            coords.push((format!("drift_{name}_m"), Coordinate::Position(dir), 1.0));
            for k in 0..l.modes {
                coords.push((format!("eta_{name}_{}", k + 1), Coordinate::State(l.eta(p) + k), 1e-2));
                coords.push((format!("eta_dot_{name}_{}", k + 1), Coordinate::State(l.eta_dot(p) + k), 1e-1));
            }
            for (j, (tank, h)) in labels.iter().enumerate() {
                let label = tank.replace(' ', "_");
                coords.push((format!("slosh_{name}_m_{label}_{h}"), Coordinate::State(l.slosh(j) + slosh), 1e-2));
                coords.push((
                    format!("slosh_dot_{name}_m_s_{label}_{h}"),
                    Coordinate::State(l.slosh(j) + slosh + 1),
                    1e-2,
                ));
            }
            for (e, en) in engine_names.iter().enumerate() {
                coords.push((format!("gimbal_{name}_rad_{en}"), Coordinate::State(l.actuator(e) + act), 1e-3));
                coords.push((
                    format!("gimbal_rate_{name}_rad_s_{en}"),
                    Coordinate::State(l.actuator(e) + act + 1),
                    1e-2,
                ));
                if let Some(nz) = l.nozzle(e) {
                    coords.push((format!("nozzle_{name}_rad_{en}"), Coordinate::State(nz + act), 1e-3));
                    coords.push((format!("nozzle_rate_{name}_rad_s_{en}"), Coordinate::State(nz + act + 1), 1e-2));
                }
                inputs.push((format!("gimbal_cmd_{name}_rad_{en}"), Input::Gimbal(e, p)));
            }
            inputs.push((format!("wind_alpha_{name}_rad"), Input::WindAlpha(dir * -speed)));
            for (i, load) in self.model.vehicle.spec.aero.vortex_loads.iter().enumerate() {
                inputs.push((format!("vortex_{name}_n_{}", load.name.replace(' ', "_")), Input::Vortex(i, p)));
            }
        }
        let sensors = self.model.vehicle.spec.sensors.clone();
        let mut output_names: Vec<String> = Vec::new();
        for &plane in planes {
            let name = if plane == Plane::Pitch { "pitch" } else { "yaw" };
            for s in &sensors {
                let label = s.name.replace(' ', "_");
                output_names.push(match s.kind {
                    SensorKind::Ins => format!("{label}_{name}_rad"),
                    SensorKind::RateGyro => format!("{label}_{name}_rate_rad_s"),
                    SensorKind::Accelerometer => format!("{label}_{name}_accel_m_s2"),
                });
            }
            output_names.push(format!("alpha_{name}_rad"));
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
        LinearModel {
            a,
            b,
            c,
            d,
            states: coords.into_iter().map(|c| c.0).collect(),
            inputs: inputs.into_iter().map(|i| i.0).collect(),
            outputs: output_names,
        }
    }
}
