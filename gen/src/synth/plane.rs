//! One lateral plane at one flight time, as the controller sees it: the full-order loop plant,
//! the design model, and the plant's lightly damped modes by name.
//!
//! The loop input is one gimbal command per plane, sent to every engine that burns at that time
//! (idle engines get no command); the measurements are the vehicle's first attitude sensor (INS)
//! and first rate gyro, through their anti-alias filters and low-passes (`sensor_channel`), as the
//! plant flies them. The design model keeps, in the linearization's own physical coordinates,
//! the rigid attitude, rate and lateral velocity, the first slosh harmonic of every tank and the
//! actuators of the burning engines. The lateral drift (which does not feed back) and the higher
//! slosh harmonics are truncated; the bending modes and the sensors' filters are residualized
//! (the filters have unit gain at rest); the bending modes' dynamics are the
//! filters' business, but their static deflection under the aerodynamic and thrust loads changes
//! the rigid response at low frequency (the design model's D carries what the sensors see of it).
//! Because the coordinates are physical, design models at neighbouring schedule points share
//! their states and the gains interpolate meaningfully.

use crate::lti::connect::{diag, series};
use crate::lti::partition::{Drop, keep_states};
use crate::lti::{FilterStage, Lti, Part, Signal, poles};
use crate::synth::blend::{GyroBlend, gyro_sensors};
use crate::synth::lqg::Noise;
use nalgebra::DMatrix;
use plant_sim::linearize::Plane;
pub use plant_sim::state_space::plane_name;
use plant_sim::vehicle::Vehicle;
use plant_sim::vehicle::spec::{Sensor, SensorKind};

/// A lightly damped mode of the loop plant.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantMode {
    /// `bending 1`, `slosh S1_LOX 1`.
    pub name: String,
    pub omega_rad_s: f64,
    pub zeta: f64,
    pub kind: ModeKind,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    Bending,
    Slosh,
}

/// The plane's loop at one flight time.
#[derive(Debug, Clone)]
pub struct PlaneLoop {
    /// Full order but for the lateral drift (a guidance quantity: the attitude loop does not
    /// stabilize it, and it feeds back into the other states by about 1e-6 per metre), continuous:
    /// every state of the plane; inputs the plane's gimbal command and
    /// the wind angle of attack; outputs the attitude and the rate measurement.
    pub plant: Lti,
    /// The design model (continuous), same inputs and outputs.
    pub design: Lti,
    pub modes: Vec<PlantMode>,
    /// The gyros the rate measurement blends (`synth::blend`).
    pub blend: GyroBlend,
    /// The measurements' noise: the INS's, and the blend's of its gyros'.
    pub noise: Noise,
}

/// Sensor `i` of `[[sensors]]` as a linearization names its reading in `plane`.
pub fn reading(v: &Vehicle, i: usize, plane: Plane) -> Signal {
    let sensor = &v.spec.sensors[i];
    Signal::Measurement { plane, sensor: Part::new(i, &sensor.name), kind: sensor.kind }
}

/// The controller's sensors: the first INS (attitude) and the first rate gyro.
pub fn controller_sensors(v: &Vehicle) -> Result<[&Sensor; 2], String> {
    Ok(controller_sensor_indices(v)?.map(|i| &v.spec.sensors[i]))
}

/// Where the controller's sensors are in `[[sensors]]`.
fn controller_sensor_indices(v: &Vehicle) -> Result<[usize; 2], String> {
    let find = |kind: SensorKind, what: &str| {
        v.spec
            .sensors
            .iter()
            .position(|s| s.kind == kind)
            .ok_or_else(|| format!("{}: the controller needs an {what} in [[sensors]]", v.file))
    };
    Ok([find(SensorKind::Ins, "attitude sensor (kind = \"ins\")")?, find(SensorKind::RateGyro, "rate gyro")?])
}

impl PlaneLoop {
    /// Extracts the plane's loop from a linearization (of one or both planes) at flight time t,
    /// its rate measurement the gyros' `blend`.
    pub fn new(
        v: &Vehicle,
        sys: &Lti,
        plane: Plane,
        burning: &[bool],
        t_s: f64,
        blend: GyroBlend,
    ) -> Result<Self, String> {
        let p = plane_name(plane);
        let active: Vec<Part> = (v.spec.engines.iter().enumerate().zip(burning))
            .filter(|(_, b)| **b)
            .map(|((e, engine), _)| Part::new(e, &engine.name))
            .collect();
        if active.is_empty() {
            return Err(format!("{}: no engine burns at t = {t_s} s: nothing to steer with", v.file));
        }
        let [ins_sensor, _] = controller_sensor_indices(v)?;
        let index = |signals: &[Signal], want: Signal| {
            signals.iter().position(|s| *s == want).ok_or_else(|| format!("linear model has no `{want}`"))
        };
        let rows: Vec<usize> = (0..sys.order()).filter(|&i| sys.states[i].plane() == Some(plane)).collect();
        let cols: Vec<usize> = (active.iter())
            .map(|e| index(&sys.inputs, Signal::GimbalCommand { plane, engine: Some(e.clone()) }))
            .collect::<Result<_, _>>()?;
        // The INS, then the gyros the blend weighs, in groups of equal filters: a group's
        // readings are blended before its filters (the same linear filter of the blend, so the
        // model carries one filter chain per group, not per gyro, and no repeated poles), the
        // groups' filtered outputs added.
        let gyros: Vec<usize> = gyro_sensors(v).map(|(i, _)| i).collect();
        let weighed: Vec<(usize, f64)> = (blend.weighed())
            .map(|(g, w)| {
                gyros
                    .get(g)
                    .map(|&i| (i, w))
                    .ok_or_else(|| format!("the gyro blend weighs gyro {g} of {}", gyros.len()))
            })
            .collect::<Result<_, _>>()?;
        let filters_of = |i: usize| {
            let s = &v.spec.sensors[i];
            (s.anti_alias_hz, s.bandwidth_hz)
        };
        let mut groups: Vec<Vec<(usize, f64)>> = Vec::new();
        for &(i, w) in &weighed {
            match groups.iter_mut().find(|g| filters_of(g[0].0) == filters_of(i)) {
                Some(g) => g.push((i, w)),
                None => groups.push(vec![(i, w)]),
            }
        }
        let reading = |i: usize| reading(v, i, plane);
        // Each output of the raw plant: (linearization output row, weight) terms.
        let raw: Vec<Vec<(usize, f64)>> = std::iter::once(Ok(vec![(index(&sys.outputs, reading(ins_sensor))?, 1.0)]))
            .chain(groups.iter().map(|g| {
                g.iter().map(|&(i, w)| Ok((index(&sys.outputs, reading(i))?, w))).collect::<Result<Vec<_>, String>>()
            }))
            .collect::<Result<_, String>>()?;
        let wind = index(&sys.inputs, Signal::WindAlpha(plane))?;
        // Column 0: the command to every burning engine; column 1: the wind.
        let input = |m: &DMatrix<f64>, r: usize, k: usize| {
            if k == 0 { cols.iter().map(|&c| m[(r, c)]).sum::<f64>() } else { m[(r, wind)] }
        };
        let weigh =
            |terms: &[(usize, f64)], at: &dyn Fn(usize) -> f64| terms.iter().map(|&(r, w)| w * at(r)).sum::<f64>();
        let rate = match weighed.as_slice() {
            [(i, _)] => reading(*i),
            _ => Signal::Named(format!(
                "rate gyro blend, {}",
                weighed
                    .iter()
                    .map(|(i, w)| format!("{w:.3} {}", v.spec.sensors[*i].name))
                    .collect::<Vec<_>>()
                    .join(" + ")
            )),
        };
        let plant = Lti {
            a: DMatrix::from_fn(rows.len(), rows.len(), |i, j| sys.a[(rows[i], rows[j])]),
            b: DMatrix::from_fn(rows.len(), 2, |i, k| input(&sys.b, rows[i], k)),
            c: DMatrix::from_fn(raw.len(), rows.len(), |i, j| weigh(&raw[i], &|r| sys.c[(r, rows[j])])),
            d: DMatrix::from_fn(raw.len(), 2, |i, k| weigh(&raw[i], &|r| input(&sys.d, r, k))),
            dt: None,
            states: rows.iter().map(|&i| sys.states[i].clone()).collect(),
            inputs: vec![Signal::GimbalCommand { plane, engine: None }, Signal::WindAlpha(plane)],
            outputs: raw.iter().map(|terms| sys.outputs[terms[0].0].clone()).collect(),
        };
        let err = |e: crate::lti::LtiError| format!("t = {t_s} s, {p}: design model: {e}");
        let channels: Vec<Lti> = std::iter::once(ins_sensor)
            .chain(groups.iter().map(|g| g[0].0))
            .map(|i| sensor_channel(Part::new(i, &v.spec.sensors[i].name), &v.spec.sensors[i], plane))
            .collect();
        let sensed = series(&plant, &diag(&channels)).map_err(err)?;
        // The attitude, and the rate as the sum of the groups' filtered blends (fc-core blends
        // the filtered samples: the same, the filters being linear).
        let rows_of = DMatrix::from_fn(2, raw.len(), |r, k| if (r == 0) == (k == 0) { 1.0 } else { 0.0 });
        let plant = Lti {
            c: &rows_of * &sensed.c,
            d: &rows_of * &sensed.d,
            outputs: vec![sensed.outputs[0].clone(), rate],
            ..sensed
        };
        let named =
            |keep: &dyn Fn(&Signal) -> bool| plant.states.iter().filter(|s| keep(s)).cloned().collect::<Vec<_>>();
        let controlled = |s: &Signal| match s {
            Signal::Attitude(_) | Signal::Rate(_) | Signal::Velocity(_) => true,
            Signal::Slosh { harmonic, .. } => *harmonic == 1,
            Signal::Gimbal { engine, .. } | Signal::Nozzle { engine, .. } => active.contains(engine),
            _ => false,
        };
        let flexible = |s: &Signal| matches!(s, Signal::Bending { .. } | Signal::SensorFilter { .. });
        let without_drift =
            keep_states(&plant, &named(&|s| controlled(s) || flexible(s)), Drop::Truncate).map_err(err)?;
        let design = keep_states(&without_drift, &named(&controlled), Drop::Residualize).map_err(err)?;
        let modes = plant_modes(&without_drift);
        let plant = without_drift;
        let noise = Noise { attitude_rad: v.spec.sensors[ins_sensor].noise_std, rate_rad_s: blend.noise_rad_s(v) };
        Ok(Self { plant, design, modes, blend, noise })
    }

    /// The same loop with another full-order plant (same states), its modes found again.
    pub fn with_plant(&self, plant: Lti) -> Self {
        Self { modes: plant_modes(&plant), plant, design: self.design.clone(), blend: self.blend, noise: self.noise }
    }
}

/// What a measurement passes through before the controller samples it, as the plant flies it
/// (`plant_sim::sensor`): the analog anti-alias filter (second-order Butterworth) when the sensor
/// has one, then the sensor's own first-order low-pass (not on an INS, whose reading is a
/// navigation solution). The plant runs that low-pass at the sensor's sample rate, many times the
/// loop's frequencies; here it is the continuous lag it discretizes. Unit gain at rest: the
/// design model residualizes these states.
fn sensor_channel(part: Part, sensor: &Sensor, plane: Plane) -> Lti {
    let state = |stage| Signal::SensorFilter { plane, sensor: part.clone(), stage };
    let raw = || vec![Signal::from(sensor.name.as_str())];
    let mut stages = Vec::new();
    if let Some(f_hz) = sensor.anti_alias_hz {
        let w = std::f64::consts::TAU * f_hz;
        stages.push(Lti {
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -std::f64::consts::SQRT_2 * w]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, w * w]),
            c: DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: vec![state(FilterStage::AntiAlias), state(FilterStage::AntiAliasRate)],
            inputs: raw(),
            outputs: raw(),
        });
    }
    if sensor.kind != SensorKind::Ins {
        let w = std::f64::consts::TAU * sensor.bandwidth_hz;
        stages.push(Lti {
            a: DMatrix::from_element(1, 1, -w),
            b: DMatrix::from_element(1, 1, w),
            c: DMatrix::from_element(1, 1, 1.0),
            d: DMatrix::zeros(1, 1),
            dt: None,
            states: vec![state(FilterStage::Bandwidth)],
            inputs: raw(),
            outputs: raw(),
        });
    }
    let through = Lti {
        a: DMatrix::zeros(0, 0),
        b: DMatrix::zeros(0, 1),
        c: DMatrix::zeros(1, 0),
        d: DMatrix::from_element(1, 1, 1.0),
        dt: None,
        states: Vec::new(),
        inputs: raw(),
        outputs: raw(),
    };
    stages.iter().fold(through, |chain, stage| series(&chain, stage).expect("one input, one output"))
}

/// The lightly damped modes: each oscillator of the model (a bending or slosh coordinate and its
/// rate) gives its uncoupled frequency, and the coupled eigenvalue nearest to it carries its name.
fn plant_modes(plant: &Lti) -> Vec<PlantMode> {
    let poles: Vec<_> = poles(plant).into_iter().filter(|p| p.im > 0.0).collect();
    let mut taken = vec![false; poles.len()];
    let mut modes = Vec::new();
    for (i, s) in plant.states.iter().enumerate() {
        let (kind, name) = match s {
            Signal::Bending { mode, rate: false, .. } => (ModeKind::Bending, format!("bending {mode}")),
            Signal::Slosh { tank, harmonic, rate: false, .. } => (ModeKind::Slosh, format!("slosh {tank} {harmonic}")),
            _ => continue,
        };
        let rate_follows = plant.states.get(i + 1) == s.rate().as_ref();
        if !rate_follows {
            continue;
        }
        let stiffness = -plant.a[(i + 1, i)];
        if stiffness <= 0.0 {
            continue;
        }
        let w_unc = stiffness.sqrt();
        let best = (0..poles.len())
            .filter(|&k| !taken[k])
            .min_by(|&a, &b| (poles[a].norm() - w_unc).abs().total_cmp(&(poles[b].norm() - w_unc).abs()));
        if let Some(k) = best {
            taken[k] = true;
            let wn = poles[k].norm();
            modes.push(PlantMode { name, omega_rad_s: wn, zeta: -poles[k].re / wn, kind });
        }
    }
    modes
}
