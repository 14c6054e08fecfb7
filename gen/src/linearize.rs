//! `gen linearize`: linear models of the plant along the reference trajectory.
//!
//! The reference flight (the plant with the baseline loop, calm air, perfect sensors) is flown
//! once; at each requested time the simulation's own derivative is linearized
//! (`plant_sim::linearize`), so the models describe exactly what the verification flights fly.

use crate::lti::{Lti, Signal, joined, position_of};
use fc_core::msg::{ActuatorCommand, SensorFrame};
use nalgebra::{Quaternion, UnitQuaternion};
use plant_sim::baseline::Baseline;
use plant_sim::coefficients::Coefficients;
use plant_sim::linearize::Plane;
use plant_sim::scenario::Scenario;
use plant_sim::sim::Simulation;
use plant_sim::{Model, ModelError};

/// One linear model and the flight condition it was taken at.
#[derive(Debug, Clone)]
pub struct Linearization {
    pub time_s: f64,
    pub system: Lti,
    pub condition: plant_sim::dynamics::Outputs,
    /// The reference flight's sensor frame and command at that time (the operating point), and
    /// the attitude error of that frame against the program (rotation vector, body axes).
    pub frame: SensorFrame,
    pub command: ActuatorCommand,
    pub attitude_error_rad: [f64; 3],
}

/// The linear models along the reference flight and the attitude program it flew.
#[derive(Debug, Clone)]
pub struct Reference {
    pub models: Vec<Linearization>,
    /// Program times and the body axis's elevation above the launch horizontal.
    pub program_times_s: Vec<f64>,
    pub program_elevation_rad: Vec<f64>,
}

/// Linear models at each time (ascending), for the given planes and bending modes per plane.
pub fn along_reference(
    model: &Model,
    times_s: &[f64],
    planes: &[Plane],
    modes: usize,
) -> Result<Reference, ModelError> {
    along_reference_on(model, &Coefficients::new(model, modes)?, times_s, planes)
}

/// [`along_reference`] of the vehicle with the given coefficients (a dispersed vehicle's, on
/// modes solved once).
pub fn along_reference_on(
    model: &Model,
    coefficients: &Coefficients,
    times_s: &[f64],
    planes: &[Plane],
) -> Result<Reference, ModelError> {
    let mut times = times_s.to_vec();
    times.sort_by(f64::total_cmp);
    for &t in &times {
        model.check_time(t)?;
    }
    let mut scenario = Scenario::nominal(model, times.last().copied().unwrap_or(0.0));
    scenario.sensor_noise = false;
    let period = scenario.controller_period_us;
    let mut controller = Baseline::new(model, coefficients, period as f64 * 1e-6);
    let mut sim = Simulation::new(model, coefficients, scenario);
    let mut out = Vec::with_capacity(times.len());
    for &t in &times {
        let (frame, command) = sim.advance_to((t * 1e6).round() as u64, &mut controller, None);
        if let Some(e) = sim.saturated_actuator() {
            return Err(ModelError::ReferenceSaturated {
                time_s: t,
                engine: model.vehicle.spec.engines[e].name.clone(),
            });
        }
        let system = sim.linearize(planes);
        let [w, x, y, z] = frame.attitude.map(f64::from);
        let measured = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let e = (controller.program().reference(frame.time_us as f64 * 1e-6).inverse() * measured).scaled_axis();
        let attitude_error_rad = [e.x, e.y, e.z];
        out.push(Linearization { time_s: t, system, condition: sim.last_outputs, frame, command, attitude_error_rad });
    }
    let program = controller.program();
    Ok(Reference {
        models: out,
        program_times_s: program.times_s.clone(),
        program_elevation_rad: program.elevation_rad.clone(),
    })
}

/// Keeps only the named inputs and outputs (all when a list is empty); unknown names are errors.
pub fn select(sys: &Lti, inputs: &[String], outputs: &[String]) -> Result<Lti, String> {
    let pick = |names: &[Signal], want: &[String], what: &str| -> Result<Vec<usize>, String> {
        if want.is_empty() {
            return Ok((0..names.len()).collect());
        }
        want.iter()
            .map(|w| position_of(names, w).ok_or_else(|| format!("no {what} named `{w}` (have {})", joined(names))))
            .collect()
    };
    let i = pick(&sys.inputs, inputs, "input")?;
    let o = pick(&sys.outputs, outputs, "output")?;
    Ok(Lti {
        a: sys.a.clone(),
        b: nalgebra::DMatrix::from_fn(sys.order(), i.len(), |r, c| sys.b[(r, i[c])]),
        c: nalgebra::DMatrix::from_fn(o.len(), sys.order(), |r, c| sys.c[(o[r], c)]),
        d: nalgebra::DMatrix::from_fn(o.len(), i.len(), |r, c| sys.d[(o[r], i[c])]),
        dt: sys.dt,
        states: sys.states.clone(),
        inputs: i.iter().map(|&k| sys.inputs[k].clone()).collect(),
        outputs: o.iter().map(|&k| sys.outputs[k].clone()).collect(),
    })
}
