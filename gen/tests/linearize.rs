//! The numeric linearization of the plant against an independently written analytic
//! pitch-plane model with the same coefficients, entry by entry, at several flight times of the
//! example launcher.
//!
//! Analytic model (small perturbations about the operating point, body axes; l_g the gimbal
//! arm aft of the centre of mass, s_e = m_e l_e, I_g the engine inertia about the gimbal, wa the
//! actuator bandwidth; sums over the aerodynamic strips about xi = x_cg - x):
//! - pitch: `I q' = qS sum(c xi) (theta + v/V) - qS sum(c xi^2) q/V + [T l_g - (s_e l_g + I_g) wa^2] delta
//!   + (s_e l_g + I_g) wa^2 delta_cmd`;
//! - normal velocity: `m_b v' = -qS sum(c) (theta + v/V) + qS sum(c xi) q/V - m_b (T - D)/m theta
//!   + (T - s_e wa^2) delta + s_e wa^2 delta_cmd`;
//! - bending: `eta_k'' = -K_k eta_k - C_k eta_k' + ...` with
//!   `K_k = omega_k^2 + qS sum(c phi_k phi'_k) + T phi_k(x_g) phi'_k(x_g)` and
//!   `C_k = 2 zeta_k omega_k + qS sum(c phi_k^2)/V` (aerodynamic stiffness and damping, and the
//!   thrust following the bent axis at the gimbal);
//! - slosh, per pendulum: `y'' = -[omega^2 + k (1/m_b + xi_h xi_b / I + sum phi_k(x_h) phi_k(x_b))] y + ...`
//!   with `k = m_j omega^2` and `omega^2 = g*/L`: the bob's own stiffness and the body's
//!   translation, rotation and bending under the hinge force, felt at the bob.
//!
//! The tolerance, 5e-4 relative, covers the operating point's own angle of attack (the analytic
//! model takes it as zero; the plant's `sin alpha = u_z/|u|` differs by `alpha_0^2`, about 1e-4
//! late in the burn), the central-difference error and the coefficients being taken at mid-step
//! (0.5 ms later) in the simulation.

use lvgen::linearize::{along_reference, along_reference_on};
use lvgen::lti::{Signal, poles, position_of};
use plant_sim::coefficients::{AeroSums, Coefficients, Sample};
use plant_sim::linearize::Plane;
use plant_sim::{Model, Vehicle, aero, atmosphere, engine};
use std::path::Path;

fn entry(sys: &lvgen::lti::Lti, row: &str, col: &str) -> f64 {
    let r = position_of(&sys.states, row).unwrap_or_else(|| panic!("no state {row}"));
    let c = position_of(&sys.states, col).unwrap_or_else(|| panic!("no state {col}"));
    sys.a[(r, c)]
}

fn input(sys: &lvgen::lti::Lti, row: &str, col: &str) -> f64 {
    let r = position_of(&sys.states, row).unwrap();
    let c = position_of(&sys.inputs, col).unwrap_or_else(|| panic!("no input {col}"));
    sys.b[(r, c)]
}

fn close(got: f64, want: f64, what: &str, t: f64) {
    let tol = 5e-4 * want.abs().max(1e-9);
    assert!((got - want).abs() <= tol, "t = {t} s, {what}: numeric {got} vs analytic {want}");
}

#[test]
fn numeric_linearization_matches_the_analytic_pitch_plane_model() {
    let v = Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap();
    let model = Model::new(&v);
    let times = [30.0, 60.0, 100.0];
    let lins = along_reference(&model, &times, &[Plane::Pitch], 4).unwrap().models;
    matches_the_analytic_model(&model, &Coefficients::new(&model, 4).unwrap(), &lins);
}

/// The vehicle flown again with dispersed slosh masses, inertia and normal force (what `gen
/// design` does for the parameters that act through many terms) is linearized to the analytic
/// model of its own coefficients: the dispersion means exactly the pendulum masses, the inertia
/// and the strips the analytic model reads.
#[test]
fn a_vehicle_flown_again_with_dispersed_coefficients_matches_the_analytic_model() {
    use plant_sim::coefficients::ModeGrid;
    use plant_sim::dispersion::{Parameter, dispersed_coefficients, dispersed_model};
    let v = Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap();
    let model = Model::new(&v);
    let mut values = Parameter::ALL.map(Parameter::nominal);
    for (p, x) in [(Parameter::SloshMass, 1.2), (Parameter::Inertia, 0.85), (Parameter::CnAlpha, 1.1)] {
        values[p.index()] = x;
    }
    values[Parameter::CenterOfPressure.index()] = 0.3;
    let grid = ModeGrid::new(&model, 4).unwrap();
    let co = dispersed_coefficients(&model, &grid, &Coefficients::from_modes(&model, &grid), &values);
    let dispersed = dispersed_model(&model, &values);
    let lins = along_reference_on(&dispersed, &co, &[30.0, 60.0, 100.0], &[Plane::Pitch]).unwrap().models;
    // A linearization on the nominal coefficients would miss the inertia's 15 % by far more
    // than the 5e-4 tolerance.
    matches_the_analytic_model(&dispersed, &co, &lins);
}

/// Asserts `lins` (pitch-plane models of `model` flown on `co`) against the analytic model.
fn matches_the_analytic_model(model: &Model, co: &Coefficients, lins: &[lvgen::linearize::Linearization]) {
    let v = model.vehicle;
    let engine_index = 1; // the first-stage cluster
    let eng = &v.spec.engines[engine_index];
    let en = eng.name.replace(' ', "_");
    for lin in lins {
        let t = lin.time_s;
        let sys = &lin.system;
        let cond = lin.condition;
        let (speed, qbar) = (cond.airspeed_m_s, cond.dynamic_pressure_pa);
        let qs = qbar * v.reference_area_m2();
        let air = atmosphere::at_altitude(cond.altitude_m);
        // The strip sums at the flight's Mach number (about the nose), moved to the centre of mass.
        let (mut c, mut sums) = (Sample::default(), AeroSums::default());
        co.at(t + 0.0005, speed / air.speed_of_sound_m_s, &mut c, &mut sums);
        let x_cg = c.cg_station_m;
        let s0 = sums.s0;
        let s1 = x_cg * sums.s0 - sums.s1;
        let s2 = x_cg * x_cg * sums.s0 - 2.0 * x_cg * sums.s1 + sums.s2;
        let thrust = engine::thrust_at_pressure_n(
            model.burn.thrust_vac_n(v, engine_index, t + 0.0005),
            eng.exit_area_m2,
            air.pressure_pa,
        );
        let drag = qs * aero::drag_coefficient(v.cd_table.as_ref(), speed / air.speed_of_sound_m_s);
        let (i, mb, m) = (c.pitch_inertia_kg_m2, c.body_mass_kg, c.total_mass_kg);
        let lg = eng.gimbal_station_m - x_cg;
        let se = eng.mass_kg * eng.cg_aft_of_gimbal_m;
        let ig = eng.inertia_about_gimbal_kg_m2;
        // The nozzle hangs on the actuator's spring: it accelerates by k/I_g per unit of rod
        // angle (delta_a) less nozzle angle (delta_n); the thrust points along the nozzle and
        // the engine's reaction follows the nozzle's acceleration.
        let pull = eng.actuator_stiffness_n_m_per_rad.expect("the example's S1 actuator is compliant") / ig;
        let (th, q, w) = ("theta_pitch_rad", "rate_pitch_rad_s", "v_pitch_m_s");
        let (rod, nozzle) = (format!("gimbal_pitch_rad_{en}"), format!("nozzle_pitch_rad_{en}"));
        let cmd = format!("gimbal_cmd_pitch_rad_{en}");
        close(entry(sys, q, th), qs * s1 / i, "q'/theta (M_alpha/I)", t);
        close(entry(sys, q, w), qs * s1 / (i * speed), "q'/v", t);
        close(entry(sys, q, q), -qs * s2 / (i * speed), "q'/q (pitch damping)", t);
        close(
            entry(sys, q, &nozzle),
            (thrust * lg - (se * lg + ig) * pull) / i,
            "q'/delta_n (thrust and tail-wags-dog)",
            t,
        );
        close(entry(sys, q, &rod), (se * lg + ig) * pull / i, "q'/delta_a (the nozzle's reaction)", t);
        assert_eq!(input(sys, q, &cmd), 0.0, "the command reaches the vehicle through the rod only");
        close(entry(sys, w, th), -qs * s0 / mb - (thrust - drag) / m, "v'/theta", t);
        close(entry(sys, w, w), -qs * s0 / (mb * speed), "v'/v", t);
        close(entry(sys, w, q), qs * s1 / (mb * speed), "v'/q", t);
        close(entry(sys, w, &nozzle), (thrust - se * pull) / mb, "v'/delta_n", t);
        close(entry(sys, w, &rod), se * pull / mb, "v'/delta_a", t);
        // Bending: stiffness and damping with the aerodynamic terms, mode by mode.
        for k in 0..4 {
            let (om, z) = (c.omega_rad_s[k], c.damping[k]);
            let a = &sums;
            let (eta, eta_dot) = (format!("eta_pitch_{}", k + 1), format!("eta_dot_pitch_{}", k + 1));
            let g = co.point(plant_sim::coefficients::Point::Gimbal(engine_index)) * 4 + k;
            let follower = thrust * c.phi[g] * c.slope[g];
            close(entry(sys, &eta_dot, &eta), -om * om - qs * a.wd[k * 4 + k] - follower, "bending stiffness", t);
            close(entry(sys, &eta_dot, &eta_dot), -2.0 * z * om - qs * a.w[k * 4 + k] / speed, "bending damping", t);
            close(entry(sys, &eta, &eta_dot), 1.0, "bending kinematics", t);
        }
        // Slosh: each pendulum's stiffness with the body's reaction to its hinge force
        // (translation, rotation and bending): k/m_j (m_j omega_j^2 per unit mass) plus
        // k (1/m_b + xi_h xi_b / I + sum phi_k(x_h) phi_k(x_b)).
        let g_star = (thrust - drag) / m;
        for (j, (tank, h)) in co.pendulum_labels.iter().enumerate() {
            let p = c.pendulums[j];
            if p.mass_kg <= 0.0 {
                continue;
            }
            let omega2 = g_star * p.omega2_per_g;
            let k_s = p.mass_kg * omega2;
            let (xi_h, xi_b) = (x_cg - p.hinge_station_m, x_cg - p.bob_station_m);
            let hinge = co.point(plant_sim::coefficients::Point::Hinge(j)) * 4;
            let bob = co.point(plant_sim::coefficients::Point::Bob(j)) * 4;
            let modal: f64 = (0..4).map(|k| c.phi[hinge + k] * c.phi[bob + k]).sum();
            let label = tank.replace(' ', "_");
            let (y, y_dot) = (format!("slosh_pitch_m_{label}_{h}"), format!("slosh_dot_pitch_m_s_{label}_{h}"));
            let want = -omega2 - k_s * (1.0 / mb + xi_h * xi_b / i + modal);
            close(entry(sys, &y_dot, &y), want, "slosh stiffness with body reaction", t);
        }
        // Kinematics rows are exact.
        assert_eq!(entry(sys, th, q), 1.0);
        assert_eq!(entry(sys, "drift_pitch_m", w), 1.0);
    }
}

/// The unstable real pole of the linearized model at max q against an independent rigid-body
/// model of the pitch plane written here from the model's aerodynamic strips: angle of attack,
/// pitch rate and flight-path angle, with the strips' normal force and pitch damping, thrust
/// and drag turning the path, and gravity's turning of a steep path. Measured: 0.7548 against
/// 0.7478 rad/s (0.9 %; the full model's slosh pendulums and bending modes are what the rigid
/// model omits), bound 2 %. The static estimate sqrt(M_alpha / I) (0.794 rad/s, what `gen
/// model` reports) must lie above both: damping and path turning only slow the divergence.
#[test]
fn linearized_rigid_root_is_the_divergence_of_the_model() {
    let v = Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap();
    let model = Model::new(&v);
    let t_s = 60.0;
    let lin = &along_reference(&model, &[t_s], &[Plane::Pitch], 4).unwrap().models[0];
    let unstable: Vec<f64> =
        poles(&lin.system).iter().filter(|p| p.re > 0.1 && p.im.abs() < 1e-9).map(|p| p.re).collect();
    assert_eq!(unstable.len(), 1, "{:?}", poles(&lin.system));
    let aero = model.aero(t_s).unwrap();
    let flight = model.flight(t_s);
    let mass = model.mass(t_s);
    let (qs, speed) = (flight.dynamic_pressure_pa * aero.reference_area_m2, flight.speed_m_s);
    // Arm of each strip forward of the centre of mass; a strip's angle of attack is
    // alpha - arm q / V.
    let arm = |s: &plant_sim::aero::Strip| mass.cg_station_m - s.x_center_m;
    let n_alpha: f64 = aero.strips.iter().map(|s| qs * s.cn_alpha_dx).sum();
    let m_alpha: f64 = aero.strips.iter().map(|s| qs * s.cn_alpha_dx * arm(s)).sum();
    let m_q: f64 = aero.strips.iter().map(|s| -qs * s.cn_alpha_dx * arm(s).powi(2) / speed).sum();
    let g = 9.80665 * (6.371e6 / (6.371e6 + flight.altitude_m)).powi(2);
    let inertia = mass.pitch_inertia_kg_m2;
    // alpha' = q - gamma', q' = (M_alpha alpha + M_q q) / I,
    // gamma' = ((N_alpha + T - D) alpha + m g sin(gamma) gamma) / (m V).
    let turn = (n_alpha + flight.thrust_n - flight.drag_n) / (flight.mass_kg * speed);
    let gravity = g * flight.flight_path_deg.to_radians().sin() / speed;
    let rigid = nalgebra::Matrix3::new(-turn, 1.0, -gravity, m_alpha / inertia, m_q / inertia, 0.0, turn, 0.0, gravity);
    let root = rigid.complex_eigenvalues().iter().map(|p| p.re).fold(f64::MIN, f64::max);
    assert!((unstable[0] / root - 1.0).abs() < 0.02, "{} vs the rigid model's {root}", unstable[0]);
    assert!(root < aero.divergence_rad_s && unstable[0] < aero.divergence_rad_s, "{root} {}", aero.divergence_rad_s);
}

#[test]
fn estimator_for_the_sampled_design_model_is_accepted() {
    // The design model at max q (drift truncated, flexible states residualized) sampled at
    // 100 Hz with one sample of delay has a slow mode at z = 1.00044. Its detectability from
    // the attitude and rate sensors is ordinary in continuous terms; the Riccati check must
    // measure it against A - I (what a fast-sampled model's dynamics are), not against A, or it
    // refuses a sound problem as "barely detectable" (it once did, with a measure of 4e-10).
    use lvgen::lti::c2d::c2d;
    use lvgen::lti::partition::{Drop, keep_states};
    let v = Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap();
    let model = Model::new(&v);
    let lin = along_reference(&model, &[60.0], &[Plane::Pitch], 4).unwrap().models.remove(0).system;
    let sensors = lvgen::linearize::select(
        &lin,
        &["gimbal_cmd_pitch_rad_S1_engine_cluster".to_string()],
        &["INS_pitch_rad".to_string(), "rate_gyro_fwd_pitch_rate_rad_s".to_string()],
    )
    .unwrap();
    let no_drift: Vec<Signal> = sensors.states.iter().filter(|s| !matches!(s, Signal::Drift(_))).cloned().collect();
    let truncated = keep_states(&sensors, &no_drift, Drop::Truncate).unwrap();
    let keep: Vec<Signal> = [
        "theta_pitch_rad",
        "rate_pitch_rad_s",
        "v_pitch_m_s",
        "gimbal_pitch_rad_S1_engine_cluster",
        "gimbal_rate_pitch_rad_s_S1_engine_cluster",
    ]
    .iter()
    .map(|s| truncated.states[position_of(&truncated.states, s).unwrap()].clone())
    .collect();
    let design = c2d(&keep_states(&truncated, &keep, Drop::Residualize).unwrap(), 0.01, 1).unwrap();
    let n = design.order();
    let rows = |m: &nalgebra::DMatrix<f64>| {
        (0..m.nrows()).map(|i| m.row(i).iter().copied().collect::<Vec<f64>>()).collect::<Vec<_>>()
    };
    let problem = serde_json::json!({
        "A": rows(&design.a),
        "C": rows(&design.c),
        "G": rows(&nalgebra::DMatrix::identity(n, n)),
        "Qn": rows(&(nalgebra::DMatrix::identity(n, n) * 1e-6)),
        "Rn": [[1e-6, 0.0], [0.0, 1e-6]],
    });
    let e = lvgen::synth::lqr::dkalman(&problem.to_string()).unwrap();
    assert!(e.residual < 1e-12, "{}", e.residual);
    assert!(e.estimator_poles.iter().all(|p| p[0].hypot(p[1]) < 1.0));
}

#[test]
fn a_compliant_actuator_adds_its_load_resonance_to_the_linear_model() {
    // The nozzle on the actuator's spring is driven by the rod and by nothing of the vehicle,
    // so its pole pair is exactly that of `I_g delta'' + c delta' + k delta`, free play and
    // friction left out (they have no small-signal value).
    let v = Vehicle::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap();
    let model = Model::new(&v);
    let reference = along_reference(&model, &[30.0], &[Plane::Pitch], 2).unwrap();
    let sys = &reference.models[0].system;
    let e = v.spec.engines.iter().find(|e| e.name == "S1 engine cluster").unwrap();
    let omega = (e.actuator_stiffness_n_m_per_rad.unwrap() / e.inertia_about_gimbal_kg_m2).sqrt();
    let zeta = plant_sim::dynamics::DEFAULT_LOAD_DAMPING;
    let (angle, rate) = ("nozzle_pitch_rad_S1_engine_cluster", "nozzle_rate_pitch_rad_s_S1_engine_cluster");
    close(-entry(sys, rate, angle), omega * omega, "k / I_g", 30.0);
    close(-entry(sys, rate, rate), 2.0 * zeta * omega, "c / I_g", 30.0);
    close(entry(sys, rate, "gimbal_pitch_rad_S1_engine_cluster"), omega * omega, "the rod's pull", 30.0);
    let pole = poles(sys)
        .into_iter()
        .min_by(|a, b| {
            let d = |p: &nalgebra::Complex<f64>| (p.re + zeta * omega).hypot(p.im - omega * (1.0 - zeta * zeta).sqrt());
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    assert!((pole.norm() / omega - 1.0).abs() < 1e-6, "{pole} vs {omega} rad/s");
}

#[test]
fn a_vortex_load_enters_the_linear_model_as_a_lateral_force_at_its_station() {
    // A force F along the pitch plane's Z at station x: v' = F / m_b, q' = -(x_cg - x) F / I
    // (a force along Z ahead of the centre pitches the nose down), eta_k'' = phi_k(x) F. The
    // example's cone-cylinder junction at 6 m, with the coefficients frozen at the time.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
    let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap().replacen(
        "[aero]\n",
        "[aero]\nvortex_loads = [{ name = \"shoulder\", station_m = 6.0, coefficient = 0.01 }]\n",
        1,
    );
    let v = Vehicle::from_text(&text, "kestrel2.toml", &dir).unwrap();
    let model = Model::new(&v);
    let t = 60.0;
    let lin = along_reference(&model, &[t], &[Plane::Pitch], 4).unwrap();
    let sys = &lin.models[0].system;
    let co = Coefficients::new(&model, 4).unwrap();
    let (mut c, mut sums) = (Sample::default(), AeroSums::default());
    co.at(t + 0.0005, 0.0, &mut c, &mut sums);
    let force = "vortex_pitch_n_shoulder";
    close(input(sys, "v_pitch_m_s", force), 1.0 / c.body_mass_kg, "v'/F", t);
    close(input(sys, "rate_pitch_rad_s", force), -(c.cg_station_m - 6.0) / c.pitch_inertia_kg_m2, "q'/F", t);
    let point = co.point(plant_sim::coefficients::Point::Vortex(0)) * 4;
    for k in 0..4 {
        close(input(sys, &format!("eta_dot_pitch_{}", k + 1), force), c.phi[point + k], "eta''/F", t);
    }
}
