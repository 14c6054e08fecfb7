//! The nonlinear flexible plant against analytic results: conservation laws and RK4 order in
//! free flight, a released bending mode and slosh pendulum, rigid pitch divergence, sensors at
//! their stations; then the example launcher's closed-loop first-stage flight and determinism.

use fc_core::msg::{ActuatorCommand, SensorFrame};
use fc_core::port::ControllerPort;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use plant_sim::baseline::Baseline;
use plant_sim::coefficients::Coefficients;
use plant_sim::dynamics::{Environment, Gravity, Layout};
use plant_sim::log::LogFile;
use plant_sim::scenario::Scenario;
use plant_sim::sim::Simulation;
use plant_sim::wind::Wind;
use plant_sim::{Model, Vehicle};
use std::path::Path;

/// Commands nothing and records the frames it receives.
#[derive(Default)]
struct Recorder {
    frames: Vec<SensorFrame>,
}

impl ControllerPort for Recorder {
    fn tick(&mut self, frame: &SensorFrame) -> ActuatorCommand {
        self.frames.push(*frame);
        ActuatorCommand::default()
    }
}

/// A 40 m cylinder (uniform 500 kg/m, EI 1e10), optional extra TOML; files in `dir`.
fn cylinder(dir: &Path, extra: &str) -> Vehicle {
    std::fs::write(dir.join("s.csv"), "x_m,mass_per_length_kg_m,ei_n_m2\n0,500,1e10\n40,500,1e10\n").unwrap();
    std::fs::write(dir.join("cd0.csv"), "mach,cd\n0,0\n10,0\n").unwrap();
    let text = format!(
        "[[sections]]\nkind = \"cylinder\"\nlength_m = 40.0\ndiameter_m = 3.0\n\n[structure]\ntable = \"s.csv\"\nelements = 40\nmodal_damping = 0.01\n{extra}"
    );
    Vehicle::from_text(&text, "test.toml", dir).unwrap()
}

fn vacuum() -> Environment {
    Environment { gravity: Gravity::Off, rotating_earth: false, aerodynamics: false }
}

fn scenario(model: &Model, duration_s: f64, step_us: u64) -> Scenario {
    let mut s = Scenario::nominal(model, duration_s);
    s.environment = vacuum();
    s.sensor_noise = false;
    s.plant_step_us = step_us;
    s.controller_period_us = step_us.max(1000) * (10_000 / step_us.max(1000)).max(1);
    s
}

/// Rigid kinetic energy and inertial angular momentum of the body.
fn energy_and_momentum(sim: &Simulation) -> (f64, Vector3<f64>) {
    let c = sim.coefficients();
    let s = &sim.state;
    let inertia =
        Matrix3::from_diagonal(&Vector3::new(c.roll_inertia_kg_m2, c.pitch_inertia_kg_m2, c.pitch_inertia_kg_m2));
    let w = Vector3::new(s[10], s[11], s[12]);
    let v = Vector3::new(s[3], s[4], s[5]);
    let q = UnitQuaternion::from_quaternion(Quaternion::new(s[6], s[7], s[8], s[9]));
    (0.5 * c.body_mass_kg * v.norm_squared() + 0.5 * w.dot(&(inertia * w)), q * (inertia * w))
}

fn tumbling(dir: &Path, step_us: u64, duration_s: f64) -> Vec<f64> {
    let v = cylinder(dir, "");
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, duration_s, step_us));
    sim.state[3..6].copy_from_slice(&[10.0, -3.0, 2.0]);
    sim.state[10..13].copy_from_slice(&[0.8, 0.3, -0.2]);
    sim.run(&mut Recorder::default(), None);
    sim.state.clone()
}

#[test]
fn free_flight_conserves_energy_and_angular_momentum() {
    let dir = tempfile::tempdir().unwrap();
    let v = cylinder(dir.path(), "");
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, 100.0, 1000));
    sim.state[3..6].copy_from_slice(&[10.0, -3.0, 2.0]);
    // Spin about the axis with a nutating transverse rate (roll and pitch inertia differ).
    sim.state[10..13].copy_from_slice(&[0.8, 0.3, -0.2]);
    sim.step();
    let (e0, h0) = energy_and_momentum(&sim);
    while sim.t_us < 100_000_000 {
        sim.step();
    }
    let (e1, h1) = energy_and_momentum(&sim);
    assert!(((e1 - e0) / e0).abs() < 1e-9, "energy drift {:e}", (e1 - e0) / e0);
    assert!((h1 - h0).norm() / h0.norm() < 1e-9, "momentum drift {:e}", (h1 - h0).norm() / h0.norm());
}

#[test]
fn rk4_error_falls_sixteen_times_per_halving() {
    let dir = tempfile::tempdir().unwrap();
    // Large steps so that truncation, not round-off, dominates.
    let reference = tumbling(dir.path(), 6_250, 20.0);
    let err = |step_us: u64| {
        let s = tumbling(dir.path(), step_us, 20.0);
        (10..13).map(|i| (s[i] - reference[i]).powi(2)).sum::<f64>().sqrt()
    };
    let (e1, e2, e3) = (err(100_000), err(50_000), err(25_000));
    for (a, b) in [(e1, e2), (e2, e3)] {
        let ratio = a / b;
        assert!((12.0..20.0).contains(&ratio), "ratio {ratio} ({e1:e}, {e2:e}, {e3:e})");
    }
}

/// Zero-crossing frequency (Hz) and log-decrement damping of a decaying oscillation.
fn frequency_and_damping(t: &[f64], y: &[f64]) -> (f64, f64) {
    let mut ups = Vec::new();
    for i in 1..y.len() {
        if y[i - 1] < 0.0 && y[i] >= 0.0 {
            ups.push(t[i - 1] + (t[i] - t[i - 1]) * (-y[i - 1]) / (y[i] - y[i - 1]));
        }
    }
    let periods = (ups.len() - 1) as f64;
    let f = periods / (ups[ups.len() - 1] - ups[0]);
    // Peak amplitudes in the first and last full period.
    let peak = |t0: f64, t1: f64| {
        t.iter().zip(y).filter(|(tt, _)| **tt >= t0 && **tt < t1).map(|(_, v)| v.abs()).fold(0.0, f64::max)
    };
    let (a0, a1) = (peak(ups[0], ups[1]), peak(ups[ups.len() - 2], ups[ups.len() - 1]));
    let delta = (a0 / a1).ln() / (periods - 1.0);
    (f, delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt())
}

#[test]
fn released_bending_mode_rings_at_its_eigenfrequency_and_damping() {
    let dir = tempfile::tempdir().unwrap();
    let v = cylinder(dir.path(), "");
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, 5.0, 1000));
    let l: Layout = sim.layout();
    sim.state[l.eta(0)] = 0.01;
    let (mut t, mut y) = (Vec::new(), Vec::new());
    while sim.t_us < 5_000_000 {
        sim.step();
        t.push(sim.t_us as f64 * 1e-6);
        y.push(sim.state[l.eta(0)]);
    }
    let omega = sim.coefficients().omega_rad_s[0];
    let zeta = sim.coefficients().damping[0];
    let (f, z) = frequency_and_damping(&t, &y);
    let f_damped = omega * (1.0 - zeta * zeta).sqrt() / std::f64::consts::TAU;
    assert!((f / f_damped - 1.0).abs() < 1e-3, "{f} Hz vs {f_damped} Hz");
    assert!((z / zeta - 1.0).abs() < 0.02, "damping {z} vs {zeta}");
    // The modal amplitude is the released coordinate's (less its first step's motion, 0.2 %), not
    // its rate's (omega times it).
    let peak = sim.summary.max_bending_eta;
    assert!(omega > 10.0 && (peak / 0.01 - 1.0).abs() < 0.01, "modal amplitude {peak}");
    // Mean axes: the mode moves no rigid coordinate.
    assert!(sim.state[11].abs() < 1e-12 && sim.state[12].abs() < 1e-12);
}

#[test]
fn gyro_sees_slope_times_mode_rate_and_nothing_at_zero_slope() {
    let dir = tempfile::tempdir().unwrap();
    let gyros = "[[sensors]]\nname = \"mid\"\nkind = \"rate_gyro\"\nstation_m = 20.0\nbandwidth_hz = 1e9\nsample_rate_hz = 1000.0\n\n\
                 [[sensors]]\nname = \"end\"\nkind = \"rate_gyro\"\nstation_m = 4.0\nbandwidth_hz = 1e9\nsample_rate_hz = 1000.0\n";
    let v = cylinder(dir.path(), gyros);
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sc = scenario(&model, 1.0, 1000);
    sc.controller_period_us = 1000;
    let mut sim = Simulation::new(&model, &co, sc);
    let l = sim.layout();
    // The first (symmetric) mode of a uniform beam has zero slope at mid-length.
    sim.state[l.eta(0)] = 0.01;
    let mut checked = 0;
    for _ in 0..500 {
        sim.step();
        let frame = sim.frame();
        let eta_dot = sim.state[l.eta_dot(0)];
        let n = l.modes;
        let slope_end = sim.coefficients().slope[co.point(plant_sim::coefficients::Point::Sensor(1)) * n];
        if eta_dot.abs() > 1e-3 {
            let mid = f64::from(frame.gyro_rad_s[0][1]);
            let end = f64::from(frame.gyro_rad_s[1][1]);
            assert!(mid.abs() < 1e-6 * end.abs().max(1e-9) + 1e-12, "mid-length gyro sees {mid}");
            assert!((end - slope_end * eta_dot).abs() <= 1e-6 * end.abs(), "{end} vs {}", slope_end * eta_dot);
            checked += 1;
        }
    }
    assert!(checked > 100);
}

#[test]
fn released_slosh_pendulum_swings_at_its_frequency() {
    let dir = tempfile::tempdir().unwrap();
    // A small tank in a heavy vehicle: the bob hardly moves the body, so the swing is the
    // pendulum's own. Thrust 2 MN on about 700 t.
    let extra = "[[point_masses]]\nname = \"ballast\"\nstation_m = 20.0\nmass_kg = 680000.0\ninertia_kg_m2 = 9.0e7\n\n\
                 [[tanks]]\nname = \"t\"\npropellant = \"water\"\nradius_m = 0.5\nbottom_station_m = 21.0\ncylinder_length_m = 2.0\ninitial_mass_kg = 785.0\nengines = [\"e\"]\nslosh_damping = 0.0\n\n\
                 [[engines]]\nname = \"e\"\ngimbal_station_m = 39.0\nthrust_vac_n = 2.0e6\nmass_flow_kg_s = 1.0e-3\nburn_time_s = 100.0\nmass_kg = 100.0\n\
                 gimbal_limit_deg = 5.0\ngimbal_rate_limit_deg_s = 10.0\nactuator_bandwidth_hz = 10.0\nactuator_damping = 0.7\n";
    let v = cylinder(dir.path(), extra);
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, 10.0, 1000));
    let l = sim.layout();
    sim.state[l.slosh(0)] = 0.01;
    let (mut t, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
    while sim.t_us < 10_000_000 {
        sim.step();
        t.push(sim.t_us as f64 * 1e-6);
        y.push(sim.state[l.slosh(0)]);
        g.push(sim.last_outputs.specific_force.x);
    }
    let g_star = g.iter().sum::<f64>() / g.len() as f64;
    let p = sim.coefficients().pendulums[0];
    let expected = (g_star * p.omega2_per_g).sqrt() / std::f64::consts::TAU;
    let (f, _) = frequency_and_damping(&t, &y);
    // The bob is 1e-4 of the vehicle: the coupled frequency is within 0.1 % of the pendulum's.
    assert!((f / expected - 1.0).abs() < 1e-3, "{f} Hz vs {expected} Hz (g* = {g_star})");
}

#[test]
fn rigid_pitch_divergence_matches_the_static_stability_derivative() {
    let dir = tempfile::tempdir().unwrap();
    // Cone-cylinder, no engines, no drag: a frozen flight condition at 30 km and 1500 m/s, where
    // pitch damping and path turning shift the root by about 0.5 %.
    std::fs::write(dir.path().join("s.csv"), "x_m,mass_per_length_kg_m,ei_n_m2\n0,2000,1e11\n46,2000,1e11\n").unwrap();
    std::fs::write(dir.path().join("cd0.csv"), "mach,cd\n0,0\n10,0\n").unwrap();
    let text = "[[sections]]\nkind = \"cone\"\nlength_m = 6.0\ndiameter_m = 3.0\n[[sections]]\nkind = \"cylinder\"\nlength_m = 40.0\ndiameter_m = 3.0\n\
                [structure]\ntable = \"s.csv\"\nelements = 30\n[aero]\ncd_table = \"cd0.csv\"\nstations = 200\n";
    let v = Vehicle::from_text(text, "test.toml", dir.path()).unwrap();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 1).unwrap();
    let mut sc = scenario(&model, 8.0, 1000);
    sc.environment.aerodynamics = true;
    let mut sim = Simulation::new(&model, &co, sc);
    // Put the vehicle at 30 km flying level along its axis (so that the density stays put), with a
    // 0.01 deg pitch offset.
    let r = sim.state[0..3].to_vec();
    let up = Vector3::new(r[0], r[1], r[2]).normalize();
    sim.state[0..3].copy_from_slice((up * (6_378_137.0 + 30_000.0)).as_slice());
    let vertical =
        UnitQuaternion::from_quaternion(Quaternion::new(sim.state[6], sim.state[7], sim.state[8], sim.state[9]));
    let q = vertical * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, -std::f64::consts::FRAC_PI_2, 0.0));
    let axis = q * Vector3::x();
    sim.state[3..6].copy_from_slice((axis * 1500.0).as_slice());
    let tilted = q * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 1e-4_f64.to_radians() * 100.0, 0.0));
    let tq = tilted.quaternion();
    sim.state[6..10].copy_from_slice(&[tq.w, tq.i, tq.j, tq.k]);
    let mut alpha = Vec::new();
    while sim.t_us < 8_000_000 {
        sim.step();
        alpha.push((sim.t_us as f64 * 1e-6, sim.last_outputs.alpha_rad()));
    }
    // Growth rate between 5 s and 8 s, when the divergent root dominates (the decaying root's
    // share has fallen below 1e-3) and alpha is still small (a few degrees).
    let at = |t: f64| alpha.iter().find(|(tt, _)| *tt >= t).map(|p| p.1).unwrap();
    let growth = (at(7.999) / at(5.0)).ln() / 2.999;
    let c = sim.coefficients();
    let a = model.aero(0.0).unwrap();
    let air = plant_sim::atmosphere::at_altitude(30_000.0);
    let qbar = 0.5 * air.density_kg_m3 * 1500.0 * 1500.0;
    let s = a.reference_area_m2;
    let strips = model.strips(0.0, 0.0);
    let cn: f64 = strips.iter().map(|s| s.cn_alpha_dx).sum();
    let x_cp = strips.iter().map(|s| s.cn_alpha_dx * s.x_center_m).sum::<f64>() / cn;
    let m_alpha = cn * qbar * s * (c.cg_station_m - x_cp);
    let simple = (m_alpha / c.pitch_inertia_kg_m2).sqrt();
    assert!((growth / simple - 1.0).abs() < 0.01, "growth {growth} vs sqrt(M_alpha/I) {simple}");
    // With pitch damping and path turning: s^2 + (a - Mq/I) s - (M_alpha + a Mq)/I = 0.
    let m_q =
        -qbar * s * strips.iter().map(|st| st.cn_alpha_dx * (c.cg_station_m - st.x_center_m).powi(2)).sum::<f64>()
            / 1500.0;
    let turn = cn * qbar * s / (c.body_mass_kg * 1500.0);
    let (b, k) = (turn - m_q / c.pitch_inertia_kg_m2, -(m_alpha + turn * m_q) / c.pitch_inertia_kg_m2);
    let root = (-b + (b * b - 4.0 * k).sqrt()) / 2.0;
    assert!((growth / root - 1.0).abs() < 2e-3, "growth {growth} vs root {root}");
}

fn launcher() -> Vehicle {
    Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap()
}

/// `sc` flown by the baseline controller: the simulation at its end and the run's summary.
fn flown_by_baseline<'a>(
    model: &'a Model,
    co: &'a Coefficients,
    sc: Scenario,
) -> (Simulation<'a>, plant_sim::summary::Summary) {
    let mut controller = Baseline::new(model, co, sc.controller_period_us as f64 * 1e-6);
    let mut sim = Simulation::new(model, co, sc);
    let summary = sim.run(&mut controller, None);
    (sim, summary)
}

fn fly(
    model: &Model,
    co: &Coefficients,
    seed: u64,
    noise: bool,
    wind: Wind,
    duration_s: f64,
) -> (plant_sim::summary::Summary, LogFile) {
    let mut sc = Scenario::nominal(model, duration_s);
    sc.seed = seed;
    sc.sensor_noise = noise;
    sc.wind = wind;
    let mut controller = Baseline::new(model, co, sc.controller_period_us as f64 * 1e-6);
    let mut sim = Simulation::new(model, co, sc);
    let mut log = LogFile::new(sim.channel_names());
    let summary = sim.run(&mut controller, Some(&mut log));
    (summary, log)
}

#[test]
fn example_launcher_flies_its_first_stage_burn() {
    let v = launcher();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 4).unwrap();
    let wind = Wind::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/wind/design-wind.toml")).unwrap();
    let (summary, log) = fly(&model, &co, 1, true, wind.clone(), v.first_stage_end_s());
    assert!(summary.finite);
    assert!(log.rows.iter().all(|r| r.iter().all(|x| x.is_finite())));
    assert!((20e3..50e3).contains(&summary.max_dynamic_pressure_pa), "{}", summary.max_dynamic_pressure_pa);
    assert!((0.9..2.0).contains(&summary.max_q_mach), "{}", summary.max_q_mach);
    // The design wind works the gimbal, inside its 6 deg stop.
    assert!((0.1..6.0).contains(&summary.max_gimbal_deg), "{}", summary.max_gimbal_deg);
    assert!(summary.max_q_alpha_pa_rad > 1000.0);
    assert!(summary.final_altitude_m > 50e3);
    // Same seed: the same log, bit for bit.
    let (_, again) = fly(&model, &co, 1, true, wind.clone(), v.first_stage_end_s());
    assert_eq!(log.to_bytes().unwrap(), again.to_bytes().unwrap());
    // Another seed changes the random streams (turbulence, noise) and so the flight.
    let (_, other) = fly(&model, &co, 2, true, wind, v.first_stage_end_s());
    assert_ne!(log.to_bytes().unwrap(), other.to_bytes().unwrap());
}

#[test]
fn seed_touches_only_the_random_streams() {
    let v = launcher();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 4).unwrap();
    // Without turbulence and noise the seed has nothing to act on.
    let (_, a) = fly(&model, &co, 1, false, Wind::default(), 20.0);
    let (_, b) = fly(&model, &co, 99, false, Wind::default(), 20.0);
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
    // With noise the sensor channels differ from the first readings on (t = 0.01 s), while the
    // plant's state there is still the same: the loop has not yet acted on a noisy reading.
    let (_, c) = fly(&model, &co, 1, true, Wind::default(), 0.05);
    let (_, d) = fly(&model, &co, 2, true, Wind::default(), 0.05);
    let gyro = c.names.iter().position(|n| n == "gyro0_y_rad_s").unwrap();
    let altitude = c.names.iter().position(|n| n == "altitude_m").unwrap();
    assert_ne!(c.rows[1][gyro], d.rows[1][gyro]);
    assert_eq!(c.rows[1][altitude], d.rows[1][altitude]);
}

#[test]
fn a_static_vehicle_has_finite_coefficients_at_every_time() {
    // No engines: a single grid time; interpolation must not divide by a zero span.
    let dir = tempfile::tempdir().unwrap();
    let v = cylinder(dir.path(), "");
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut c = plant_sim::coefficients::Sample::default();
    let mut aero = plant_sim::coefficients::AeroSums::default();
    for t in [0.0, 0.5, 10.0] {
        co.at(t, 0.8, &mut c, &mut aero);
        assert!(c.body_mass_kg.is_finite() && c.phi.iter().all(|v| v.is_finite()), "t = {t}");
        assert!(aero.s0.is_finite() && aero.w.iter().all(|v| v.is_finite()), "t = {t}");
    }
}

/// The flight's aerodynamic sums are the Mach table's, blended linearly between breakpoints:
/// at a grid time, C_N_alpha at a breakpoint is the strips' sum there, and halfway between two
/// it is their mean (Kestrel-2's table from linear theory).
#[test]
fn the_flight_reads_the_mach_table_between_its_breakpoints() {
    let v = launcher();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    assert!(co.machs.len() > 5, "{:?}", co.machs);
    let (mut c, mut aero) = (plant_sim::coefficients::Sample::default(), plant_sim::coefficients::AeroSums::default());
    let t = 60.0;
    let cn = |mach: f64| model.strips(t, mach).iter().map(|s| s.cn_alpha_dx).sum::<f64>();
    for w in co.machs.windows(2) {
        co.at(t, w[0], &mut c, &mut aero);
        assert!((aero.s0 - cn(w[0])).abs() < 1e-12, "Mach {}: {} vs {}", w[0], aero.s0, cn(w[0]));
        co.at(t, 0.5 * (w[0] + w[1]), &mut c, &mut aero);
        let mean = 0.5 * (cn(w[0]) + cn(w[1]));
        assert!((aero.s0 - mean).abs() < 1e-12, "between {w:?}: {} vs {mean}", aero.s0);
    }
}

/// Every limit is reported when reached and only then; unset limits are not checked.
#[test]
fn exceeded_names_each_limit_reached() {
    use plant_sim::summary::MomentPeak;
    use plant_sim::vehicle::spec::{BendingMomentLimit, FlightLimits};
    let peak = |station_m, max_n_m| MomentPeak { station_m, max_n_m, time_s: 50.0 };
    let summary = plant_sim::summary::Summary {
        finite: true,
        max_attitude_error_deg: 2.0,
        max_alpha_deg: 8.0,
        max_q_alpha_pa_rad: 3000.0,
        max_gimbal_deg: 1.0,
        bending_moments: vec![peak(17.0, 2e6), peak(30.0, 3e6), peak(40.0, 1e6)],
        ..Default::default()
    };
    let moments = |limits: [Option<f64>; 3]| {
        [17.0, 30.0, 40.0]
            .iter()
            .zip(limits)
            .map(|(&station_m, limit_n_m)| BendingMomentLimit { station_m, limit_n_m })
            .collect()
    };
    let within = FlightLimits {
        attitude_error_deg: Some(2.01),
        alpha_deg: Some(8.01),
        q_alpha_pa_rad: Some(3001.0),
        modal_amplitude: None,
        bending_moment: moments([Some(2.01e6), Some(3.01e6), None]),
        ringing_moment_fraction: None,
    };
    assert!(summary.exceeded(&within, 6.0).is_empty());
    assert!(summary.exceeded(&FlightLimits::default(), 6.0).is_empty());
    let tight = FlightLimits {
        attitude_error_deg: Some(2.0),
        alpha_deg: Some(7.0),
        q_alpha_pa_rad: Some(2999.0),
        modal_amplitude: None,
        bending_moment: moments([Some(2e6), None, Some(0.9e6)]),
        ringing_moment_fraction: None,
    };
    let got = summary.exceeded(&tight, 1.0);
    assert_eq!(got.len(), 6, "{got:?}");
    let names =
        ["attitude error", "angle of attack", "q-alpha", "gimbal", "bending moment at 17 m", "bending moment at 40 m"];
    for (line, what) in got.iter().zip(names) {
        assert!(line.starts_with(what), "{line}");
    }
    let faulted = plant_sim::summary::Summary { fault_ticks: 3, finite: false, ..summary };
    let got = faulted.exceeded(&within, 6.0);
    assert!(got[0].contains("non-finite") && got[1].starts_with("3 commands"), "{got:?}");
}

/// The gimbal limit a flight is checked against is the smallest of the engines that burn during
/// it: Kestrel-2's first stage gimbals 6 deg, its second-stage engine 5 deg.
#[test]
fn the_gimbal_limit_is_that_of_the_engines_burning() {
    let v = plant_sim::Vehicle::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml"),
    )
    .unwrap();
    let model = plant_sim::Model::new(&v);
    let s1_end = v.first_stage_end_s();
    assert_eq!(model.gimbal_limit_deg(0.0, s1_end - 1.0), 6.0);
    assert_eq!(model.gimbal_limit_deg(0.0, v.end_time_s()), 5.0);
}

/// J2 gravity is the gradient of the oblate Earth's potential
/// U = -mu/r (1 - J2 (R/r)^2 (3 sin^2(lat) - 1) / 2), differentiated here numerically (central
/// differences of 1 m: truncation about 1e-12 of g), at the equator, the pole and between; at
/// the equator and pole it is the textbook mu/r^2 (1 + 3/2 J2 (R/r)^2) and mu/r^2 (1 - 3 J2 (R/r)^2).
#[test]
fn j2_gravity_is_the_gradient_of_the_oblate_potential() {
    use plant_sim::dynamics::{J2, gravity};
    use plant_sim::gravity::{MU_EARTH_M3_S2 as MU, R_EARTH_M as RE};
    let potential = |r: &Vector3<f64>| {
        let n = r.norm();
        let s2 = (r.z / n).powi(2);
        -MU / n * (1.0 - J2 * (RE / n).powi(2) * (3.0 * s2 - 1.0) / 2.0)
    };
    for (lat_deg, lon_deg, alt_m) in [(0.0, 0.0, 0.0), (28.5, -80.6, 12_000.0), (-61.0, 140.0, 300e3), (90.0, 0.0, 0.0)]
    {
        let (lat, lon): (f64, f64) = (f64::to_radians(lat_deg), f64::to_radians(lon_deg));
        let r = (RE + alt_m) * Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
        let h = 1.0;
        let grad = Vector3::from_fn(|i, _| {
            let mut e = Vector3::zeros();
            e[i] = h;
            (potential(&(r + e)) - potential(&(r - e))) / (2.0 * h)
        });
        let g = gravity(Gravity::J2, &r);
        assert!((g + grad).norm() < 1e-9 * g.norm(), "lat {lat_deg}: {g} vs {}", -grad);
        // J2 moves gravity by 1e-3 to 3.2e-3 (pole) of itself: what the flag changes.
        let spherical = gravity(Gravity::InverseSquare, &r);
        let moved = (g - spherical).norm() / spherical.norm();
        assert!((1e-3..3.3e-3).contains(&moved), "lat {lat_deg}: {moved:e}");
    }
    let k = 1.5 * J2;
    assert!((gravity(Gravity::J2, &Vector3::new(RE, 0.0, 0.0)).x + MU / RE.powi(2) * (1.0 + k)).abs() < 1e-12);
    assert!((gravity(Gravity::J2, &Vector3::new(0.0, 0.0, RE)).z + MU / RE.powi(2) * (1.0 - 2.0 * k)).abs() < 1e-12);
}

/// With `rotating_earth` the vehicle starts with the launch site's velocity (omega (R + h)
/// cos(lat) eastward, 408 m/s at Kestrel-2's 28.5 deg) and the air moves with the Earth: over
/// 20 s of flight its motion relative to the rotating Earth is the non-rotating flight's, up to
/// the Coriolis and centrifugal accelerations (2 omega v and omega^2 R: under 0.05 m/s^2 here,
/// so within 1 m/s and 10 m), while a plant that left the air at rest in inertial space would
/// fly through a 408 m/s crosswind.
#[test]
fn the_rotating_earth_carries_the_vehicle_and_its_air() {
    use plant_sim::dynamics::OMEGA_EARTH_RAD_S as OMEGA;
    let v = launcher();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let fly = |rotating: bool, seconds: f64| {
        let mut sc = Scenario::nominal(&model, seconds);
        sc.sensor_noise = false;
        sc.environment.rotating_earth = rotating;
        let (sim, _) = flown_by_baseline(&model, &co, sc);
        let s = &sim.state;
        (Vector3::new(s[0], s[1], s[2]), Vector3::new(s[3], s[4], s[5]))
    };
    let fp = v.spec.flight_program.as_ref().unwrap();
    let site_speed =
        OMEGA * (plant_sim::gravity::R_EARTH_M + fp.launch_altitude_m) * fp.launch_latitude_deg.to_radians().cos();
    let (_, v0) = fly(true, 0.0);
    assert!((v0.norm() - site_speed).abs() < 1e-9 * site_speed && v0.z == 0.0, "{v0} vs {site_speed}");
    let omega = Vector3::new(0.0, 0.0, OMEGA);
    let (r_rot, v_rot) = fly(true, 20.0);
    let (r_fix, v_fix) = fly(false, 20.0);
    // The rotating run's position and velocity relative to the Earth, brought back to the
    // launch frame by undoing 20 s of the Earth's turn.
    let undo = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -OMEGA * 20.0);
    let r_rel = undo * r_rot;
    let v_rel = undo * (v_rot - omega.cross(&r_rot));
    assert!((r_rel - r_fix).norm() < 10.0, "position {} m apart", (r_rel - r_fix).norm());
    assert!((v_rel - v_fix).norm() < 1.0, "velocity {} m/s apart", (v_rel - v_fix).norm());
    assert!(v_fix.norm() > 100.0);
}

/// The example with the first occurrence of `old` in its file replaced by `new`.
fn launcher_edited(old: &str, new: &str) -> Vehicle {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
    let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap();
    assert!(text.contains(old), "the example no longer has {old:?}");
    Vehicle::from_text(&text.replacen(old, new, 1), "kestrel2.toml", &dir).unwrap()
}

/// The example with its first-stage actuator's free play and friction set as given.
fn compliant_launcher(backlash_deg: f64, friction_n_m: f64) -> Vehicle {
    let new = format!("backlash_deg = {backlash_deg}\nfriction_n_m = {friction_n_m}\n");
    launcher_edited("backlash_deg = 0.02\nfriction_n_m = 300.0\n", &new)
}

/// The first-stage nozzle's pitch angle over `duration_s` in vacuum, the rod held at zero and
/// the nozzle released from `angle_rad` at `rate_rad_s`.
fn released_nozzle(v: &Vehicle, angle_rad: f64, rate_rad_s: f64, duration_s: f64) -> (Vec<f64>, Vec<f64>) {
    let model = Model::new(v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, duration_s, 1000));
    let l = sim.layout();
    let engine = v.spec.engines.iter().position(|e| e.name == "S1 engine cluster").unwrap();
    let nz = l.nozzle(engine).expect("the example's S1 actuator is compliant");
    sim.state[nz] = angle_rad;
    sim.state[nz + 1] = rate_rad_s;
    let (mut t, mut y) = (Vec::new(), Vec::new());
    while sim.t_us < (duration_s * 1e6) as u64 {
        sim.step();
        t.push(sim.t_us as f64 * 1e-6);
        y.push(sim.state[nz]);
    }
    (t, y)
}

#[test]
fn a_compliant_nozzle_rings_at_its_load_resonance() {
    // On its spring alone: omega_L = sqrt(k / I_g), damping zeta_L (the rod is held).
    let v = compliant_launcher(0.0, 0.0);
    let e = v.spec.engines.iter().find(|e| e.name == "S1 engine cluster").unwrap();
    let omega = (e.actuator_stiffness_n_m_per_rad.unwrap() / e.inertia_about_gimbal_kg_m2).sqrt();
    let zeta = plant_sim::dynamics::DEFAULT_LOAD_DAMPING;
    let (t, y) = released_nozzle(&v, 1e-3, 0.0, 1.0);
    let (f, z) = frequency_and_damping(&t, &y);
    let f_damped = omega * (1.0 - zeta * zeta).sqrt() / std::f64::consts::TAU;
    assert!((f / f_damped - 1.0).abs() < 1e-3, "{f} Hz vs {f_damped} Hz");
    assert!((z / zeta - 1.0).abs() < 0.02, "damping {z} vs {zeta}");
}

#[test]
fn free_play_holds_no_torque_and_friction_stops_the_nozzle() {
    // Inside the free play (0.1 deg wide) the nozzle feels no spring: released at rest it stays.
    let half = 0.05_f64.to_radians();
    let (_, y) = released_nozzle(&compliant_launcher(0.1, 0.0), 0.4 * half, 0.0, 0.2);
    assert!(y.iter().all(|&a| a == 0.4 * half), "{:?}", &y[..5]);
    // Released moving in a wider free play (0.5 deg), it coasts against the bearing's friction
    // F and stops after v^2 I_g / (2 F) (measured 0.4 % further: the smoothing of the
    // friction's sign over 1e-3 rad/s lets it creep at the end).
    let (v0, friction, inertia) = (0.02, 300.0, 3800.0);
    let (_, y) = released_nozzle(&compliant_launcher(0.5, friction), 0.0, v0, 0.5);
    let travel = v0 * v0 * inertia / (2.0 * friction);
    let end = y[y.len() - 1];
    assert!(end < 0.25_f64.to_radians() && (end / travel - 1.0).abs() < 0.02, "{end} vs {travel}");
    assert!((y[y.len() - 1] - y[y.len() - 50]).abs() < 1e-3 * travel, "still moving");
}

#[test]
fn a_dispersed_vehicle_changes_its_coefficients_as_drawn() {
    use plant_sim::coefficients::ModeGrid;
    use plant_sim::dispersion::{Parameter, dispersed_coefficients};
    let v = launcher();
    let model = Model::new(&v);
    let grid = ModeGrid::new(&model, 2).unwrap();
    let nominal = Coefficients::from_modes(&model, &grid);
    assert_eq!(
        dispersed_coefficients(&model, &grid, &nominal, &Parameter::ALL.map(Parameter::nominal)).stages,
        nominal.stages
    );
    // Bending x1.1, modal damping x0.5, slosh x0.9, slosh damping x0.7, slosh mass x1.1, inertia
    // x0.9, C_N_alpha x1.2, centre of pressure 0.5 m aft; thrust and the actuator act in the
    // flight, not here.
    let values = [1.1, 0.5, 0.9, 0.7, 1.1, 0.8, 1.05, 0.9, 1.2, 0.5];
    let d = dispersed_coefficients(&model, &grid, &nominal, &values);
    for (a, b) in nominal.stages.iter().flatten().zip(d.stages.iter().flatten()) {
        for (w0, w) in a.omega_rad_s.iter().zip(&b.omega_rad_s) {
            assert!((w / w0 - 1.1).abs() < 1e-12);
        }
        assert!((b.damping[0] / a.damping[0] - 0.5).abs() < 1e-12);
        for (p0, p) in a.pendulums.iter().zip(&b.pendulums).filter(|(p0, _)| p0.mass_kg > 0.0) {
            assert!(
                (p.omega2_per_g / p0.omega2_per_g - 0.81).abs() < 1e-12 && (p.damping - 0.7 * p0.damping).abs() < 1e-15
            );
            assert!((p.mass_kg / p0.mass_kg - 1.1).abs() < 1e-12 && p.hinge_station_m == p0.hinge_station_m);
        }
        assert!((b.pitch_inertia_kg_m2 / a.pitch_inertia_kg_m2 - 0.9).abs() < 1e-12);
        assert_eq!((a.phi.clone(), a.body_mass_kg), (b.phi.clone(), b.body_mass_kg));
        assert_eq!((a.cg_station_m, a.roll_inertia_kg_m2), (b.cg_station_m, b.roll_inertia_kg_m2));
        // Every strip's slope x1.2 and moved 0.5 m aft: sum c_n x gains 0.5 sum c_n, exactly.
        for (s0, s) in a.aero.iter().zip(&b.aero) {
            assert!((s.s0 - 1.2 * s0.s0).abs() <= 1e-12 * s0.s0.abs());
            assert!((s.s1 - 1.2 * (s0.s1 + 0.5 * s0.s0)).abs() <= 1e-12 * s0.s1.abs());
        }
    }
    // The nominal coefficients with the strip sums again are the dispersed vehicle's own, bit for bit.
    let dispersed = plant_sim::dispersion::dispersed_model(&model, &values);
    assert_eq!(
        nominal.with_aerodynamics_of(&dispersed, &grid).stages,
        Coefficients::from_modes(&dispersed, &grid).stages
    );
}

/// A campaign's grid, until the first stage's end, is the whole grid's first stage bit for bit and
/// holds no later stage.
#[test]
fn a_grid_until_the_first_stage_end_is_the_whole_grids_first_stage() {
    use plant_sim::coefficients::ModeGrid;
    let v = launcher();
    let model = Model::new(&v);
    let whole = ModeGrid::new(&model, 2).unwrap();
    let first = ModeGrid::until(&model, 2, v.first_stage_end_s()).unwrap();
    assert_eq!((whole.stages.len(), first.stages.len()), (2, 1));
    assert_eq!((whole.stage_starts_s.len(), first.stage_starts_s.len()), (1, 0));
    let (a, b) = (Coefficients::from_modes(&model, &whole), Coefficients::from_modes(&model, &first));
    assert_eq!(a.stages[0], b.stages[0]);
}

/// A separation inside a plant step: that step flies the attached vehicle to its end (the stage
/// of the step's start), the next one the separated vehicle. (The step took the next stage's mass
/// properties at its mid-point once.)
#[test]
fn a_step_across_a_separation_flies_the_attached_vehicle() {
    let v = launcher_edited("separation_time_s = 151.0", "separation_time_s = 151.0003");
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let mut sim = Simulation::new(&model, &co, scenario(&model, 151.002, 1000));
    let mut mass_kg = Vec::new();
    while sim.t_us < 151_002_000 {
        sim.step();
        mass_kg.push(sim.coefficients().total_mass_kg);
    }
    // The steps from 150.999 s, from 151.000 s (across the separation) and from 151.001 s.
    let [before, across, after] = [mass_kg[mass_kg.len() - 3], mass_kg[mass_kg.len() - 2], mass_kg[mass_kg.len() - 1]];
    assert!((across / before - 1.0).abs() < 1e-3, "{before} kg then {across} kg across the separation");
    // The burnt-out first stage, about 20 t of 69 t, leaves.
    assert!(after < 0.8 * across, "{after} kg after the separation, {across} kg before");
    assert_eq!(sim.summary.staging_times_s, [151.001]);
}

/// The example with a bending-moment station at its aft end besides its own (interstage, LOX
/// tank, intertank).
fn launcher_with_aft_moment_station() -> Vehicle {
    let old = "    { station_m = 34.5, limit_n_m = 1.5e6 },\n";
    launcher_edited(old, &format!("{old}    {{ station_m = 50.0 }},\n"))
}

/// Force summation at a cut aft of the whole body takes in every load and all the inertia:
/// it is the rigid-body moment equation, zero, whatever the aerodynamic, slosh, engine and
/// modal terms are (a sign wrong in any one of them leaves its load standing: measured, 140 % of
/// the peak for the slosh hinge forces, 15 % for the elastic air loads, 0.6 % for the engine's
/// reaction). What
/// remains is the roll inertia's gyroscopic moment `w_x w_z I_roll`, from mass off the axis the
/// beam does not carry: a few N m at the flight's small roll rate, some 1e-5 of the peak.
#[test]
fn the_bending_moment_vanishes_aft_of_the_body_and_peaks_in_the_wind() {
    let v = launcher_with_aft_moment_station();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 4).unwrap();
    let wind = Wind::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/wind/design-wind.toml")).unwrap();
    let (summary, _) = fly(&model, &co, 1, true, wind, 80.0);
    let [interstage, middle, aft] = [0, 1, 3].map(|i| summary.bending_moments[i]);
    assert_eq!((interstage.station_m, aft.station_m), (17.0, 50.0));
    assert!(interstage.max_n_m > 1e5 && middle.max_n_m > interstage.max_n_m, "{interstage:?} {middle:?}");
    assert!(aft.max_n_m < 2e-5 * middle.max_n_m, "{aft:?} against {middle:?}");
    // The wind's load peaks in the high-q part of the flight, not at lift-off.
    assert!((30.0..80.0).contains(&middle.time_s), "{middle:?}");
}

/// A freely vibrating mode carries its bending moment in its curvature: force summation (here
/// the mode's inertia alone, `-eta''` times the forward part's modal mass moment) equals the
/// moment `EI phi''(s) (eta + 2 zeta eta' / omega)` of the analytic free-free mode of a uniform
/// beam at every instant, in sign and size (the damping's share is the structure's internal
/// damping stress): `phi = A (cosh bx + cos bx - sigma (sinh bx + sin bx))`, `bL = 4.73004`,
/// `A = 1 / sqrt(m L)` for unit generalized mass (Blevins, *Formulas for Natural Frequency and
/// Mode Shape*, table 8-1).
#[test]
fn a_vibrating_mode_bends_the_beam_as_its_curvature_says() {
    let dir = tempfile::tempdir().unwrap();
    let stations = [10.0, 20.0, 30.0];
    let v = cylinder(
        dir.path(),
        "\n[limits]\nbending_moment = [{ station_m = 10.0 }, { station_m = 20.0 }, { station_m = 30.0 }]\n",
    );
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    // The cylinder: 40 m, 500 kg/m, EI 1e10 N m^2.
    let (length_m, mass_per_m, ei) = (40.0_f64, 500.0_f64, 1e10);
    let beta = 4.730_040_745 / length_m;
    let bl = beta * length_m;
    let sigma = (bl.cosh() - bl.cos()) / (bl.sinh() - bl.sin());
    let amplitude = 1.0 / (mass_per_m * length_m).sqrt();
    let curvature = |x: f64| {
        let b = beta * x;
        amplitude * beta * beta * (b.cosh() - b.cos() - sigma * (b.sinh() - b.sin()))
    };
    // The finite-element mode's sign (the analytic one is positive at the nose).
    let set = &model.modes(&[0.0], 1).unwrap().sets[0];
    let sign = set.beam.interpolate(&set.modes[0].dofs, 0.0).0.signum();
    let mut sim = Simulation::new(&model, &co, scenario(&model, 0.5, 1000));
    let l: Layout = sim.layout();
    sim.state[l.eta(0)] = 0.01;
    let (mut worst, mut largest) = (0.0_f64, 0.0_f64);
    let (omega, zeta) = (sim.coefficients().omega_rad_s[0], sim.coefficients().damping[0]);
    while sim.t_us < 500_000 {
        let eta = sim.state[l.eta(0)] + 2.0 * zeta / omega * sim.state[l.eta_dot(0)];
        sim.step();
        for (m, &s) in sim.bending_moments_n_m().iter().zip(&stations) {
            let expected = ei * sign * curvature(s) * eta;
            worst = worst.max((m[0] - expected).abs());
            largest = largest.max(expected.abs());
            assert!(m[1].abs() < 1e-9 * largest.max(1.0), "the yaw plane moved: {m:?}");
        }
    }
    assert!(largest > 1e4 && worst < 1e-5 * largest, "{worst} N m off, largest {largest} N m");
}

/// A mass-flow change is the nominal vehicle's propellant history on a scaled clock: at 2 %
/// more flow the vehicle at 100 s weighs what the nominal one weighs at 102 s, and at 5 % more
/// it burns out at 151 / 1.05 = 143.8 s and then keeps the burnt-out stage's mass, its thrust
/// (the same specific impulse) ending with the propellant: it coasts, slowing, from 144.5 s to
/// 151 s, where the nominal vehicle still accelerates.
#[test]
fn a_mass_flow_change_runs_the_propellant_on_a_scaled_clock() {
    let v = launcher();
    let model = Model::new(&v);
    let co = Coefficients::new(&model, 2).unwrap();
    let flown = |factor: f64, duration_s: f64| {
        let mut sc = Scenario::nominal(&model, duration_s);
        sc.sensor_noise = false;
        sc.perturbation.mass_flow_factor = factor;
        flown_by_baseline(&model, &co, sc).1
    };
    let (faster, nominal) = (flown(1.02, 100.0), flown(1.0, 102.0));
    // The last steps' mid-times differ by 1e-5 s of flow, some 0.01 kg.
    assert!(
        (faster.final_mass_kg - nominal.final_mass_kg).abs() < 0.1,
        "{} {}",
        faster.final_mass_kg,
        nominal.final_mass_kg
    );
    let (empty, full) = (flown(1.05, 151.0), flown(1.0, 151.0));
    assert!((empty.final_mass_kg - full.final_mass_kg).abs() < 1e-3 * full.final_mass_kg);
    let (burnt_out, burning) = (flown(1.05, 144.5), flown(1.0, 144.5));
    assert!(empty.final_speed_m_s < burnt_out.final_speed_m_s && full.final_speed_m_s > burning.final_speed_m_s);
}
