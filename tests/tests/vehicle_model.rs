//! The model of the shipped example vehicles at any flight time, checked through plant-sim's
//! public interface: mode tracking, mass bookkeeping, aerodynamic integrals, corrections.

use plant_sim::mass::MassKind;
use plant_sim::provenance::Origin;
use plant_sim::{Model, Vehicle, aero};
use tests::example;

fn launcher() -> Vehicle {
    Vehicle::load(&example("launcher/kestrel2.toml")).expect("the example loads")
}

#[test]
fn modes_track_over_the_whole_first_stage_burn() {
    let v = launcher();
    let model = Model::new(&v);
    let times: Vec<f64> = (0..=150).map(f64::from).collect();
    let history = model.modes(&times, 4).unwrap();
    for (t, macs) in history.times_s.iter().zip(&history.tracking_mac) {
        for (k, mac) in macs.iter().enumerate() {
            assert!(*mac >= 0.9, "mode {} at {t} s: MAC {mac} with the previous second", k + 1);
        }
    }
    // Sign continuity: the shapes of neighbouring seconds point the same way.
    for w in history.sets.windows(2) {
        for (a, b) in w[0].modes.iter().zip(&w[1].modes) {
            let dot: f64 = a.dofs.iter().step_by(2).zip(b.dofs.iter().step_by(2)).map(|(p, q)| p * q).sum();
            assert!(dot > 0.0);
        }
    }
    // The first bending frequency is a few Hz and rises as propellant burns.
    let f1: Vec<f64> = history.sets.iter().map(|s| s.modes[0].freq_hz()).collect();
    assert!((1.5..4.0).contains(&f1[0]), "{}", f1[0]);
    assert!(f1[150] > 1.5 * f1[0]);
    assert!(f1.windows(2).all(|w| w[1] >= w[0] - 1e-9), "f1 rises monotonically");
}

#[test]
fn mass_bookkeeping_is_consistent() {
    let v = launcher();
    let model = Model::new(&v);
    let dry_at = |t: f64| model.mass(t).dry_mass_kg;
    let initial: f64 = v.spec.tanks.iter().map(|t| t.initial_mass_kg).sum();
    let liftoff = model.mass(0.0);
    assert!((liftoff.propellant_kg - initial).abs() < 1e-6);
    for i in 0..=600 {
        let t = f64::from(i) * 0.74;
        if t > v.end_time_s() {
            break;
        }
        let m = model.mass(t);
        // Total = dry + propellant, with propellant never negative.
        let propellant: Vec<f64> =
            m.items.iter().filter(|i| i.kind == MassKind::Propellant).map(|i| i.mass_kg).collect();
        assert!(propellant.iter().all(|&p| p >= 0.0));
        assert!((m.mass_kg - m.dry_mass_kg - propellant.iter().sum::<f64>()).abs() < 1e-6 * m.mass_kg);
        // CG and inertia from the same items, recomputed here about the nose.
        let s1: f64 = m.items.iter().map(|i| i.mass_kg * i.cg_station_m).sum();
        let s2: f64 = m.items.iter().map(|i| i.inertia_kg_m2 + i.mass_kg * i.cg_station_m * i.cg_station_m).sum();
        assert!((m.cg_station_m - s1 / m.mass_kg).abs() < 1e-9 * m.cg_station_m);
        let about_cg = s2 - m.mass_kg * m.cg_station_m * m.cg_station_m;
        assert!((m.pitch_inertia_kg_m2 - about_cg).abs() < 1e-6 * about_cg);
        // Dry mass changes only at staging.
        let stage_dry = if t < 151.0 { dry_at(0.0) } else { dry_at(151.0) };
        assert!((m.dry_mass_kg - stage_dry).abs() < 1e-6, "dry mass at {t} s");
    }
    // Mass drops by the integrated mass flow: 1344 kg/s at full throttle (0-45 s).
    let used = liftoff.mass_kg - model.mass(40.0).mass_kg;
    assert!((used - 1344.0 * 40.0).abs() < 1e-6, "{used}");
}

#[test]
fn aerodynamic_integrals_equal_the_distribution_for_any_cg() {
    let v = launcher();
    let model = Model::new(&v);
    let a = model.aero(60.0).unwrap();
    let d = a.reference_diameter_m;
    let cn: f64 = a.strips.iter().map(|s| s.cn_alpha_dx).sum();
    assert!((a.coefficients.cn_alpha_per_rad - cn).abs() < 1e-12);
    // Subsonic (Mach 0.5 at 30 s) the example's table is slender-body theory on its single 6 m
    // cone: C_N_alpha = 2, x_cp = 4 m, but for the table's 2-um step at the shoulder (7e-7).
    let sub = model.aero(30.0).unwrap().coefficients;
    assert!((sub.cn_alpha_per_rad - 2.0).abs() < 1e-6, "{}", sub.cn_alpha_per_rad);
    assert!((sub.x_cp_m - 4.0).abs() < 1e-5, "{}", sub.x_cp_m);
    // Supersonic at 60 s (Mach 1.31) the cylinder carries lift too.
    assert!(cn > 2.2, "{cn}");
    let x_cp = a.coefficients.x_cp_m;
    let at_cp = aero::coefficients(&a.strips, x_cp, d);
    for x_cg in [0.0, 4.0, 17.3, 28.0, 49.9] {
        let c = aero::coefficients(&a.strips, x_cg, d);
        // Moment = normal force times arm; pitch damping by the parallel-axis rule.
        assert!((c.cm_alpha_per_rad - cn * (x_cg - x_cp) / d).abs() < 1e-9);
        let parallel = at_cp.cmq - 2.0 * cn * (x_cg - x_cp).powi(2) / (d * d);
        assert!((c.cmq - parallel).abs() < 1e-9 * parallel.abs().max(1.0), "{} vs {parallel}", c.cmq);
    }
    // Aerodynamically unstable through max-q.
    for t in [40.0, 55.0, 70.0] {
        assert!(model.aero(t).unwrap().static_margin_cal < 0.0);
    }
}

/// The ascent's dynamic pressure and Mach number are those of the standard atmosphere (checked
/// against the published US76 tables in plant-sim) at its altitude and speed, every 0.1 s, and
/// max q is where this ascent has always put it (30.6 kPa at 54 s, Mach 1.13; the closed-loop
/// flights, which steer by the tables, pass it at 29 kPa and Mach 1.05), to 1 %.
#[test]
fn flight_condition_is_the_atmosphere_at_the_ascent() {
    let v = launcher();
    let model = Model::new(&v);
    let mut max = (0.0, 0.0);
    for t in (0..1500).map(|i| f64::from(i) * 0.1) {
        let f = model.flight(t);
        let air = plant_sim::atmosphere::at_altitude(f.altitude_m);
        let q = 0.5 * air.density_kg_m3 * f.speed_m_s.powi(2);
        assert!(
            (f.dynamic_pressure_pa - q).abs() <= 1e-9 * q.max(1.0),
            "t = {t} s: q {} vs {q}",
            f.dynamic_pressure_pa
        );
        let mach = f.speed_m_s / air.speed_of_sound_m_s;
        assert!((f.mach - mach).abs() <= 1e-9 * mach.max(1.0), "t = {t} s: Mach {} vs {mach}", f.mach);
        if f.dynamic_pressure_pa > max.1 {
            max = (t, f.dynamic_pressure_pa);
        }
    }
    let mach = model.flight(max.0).mach;
    assert!(
        (mach / 1.1306 - 1.0).abs() < 0.01 && (max.1 / 30_592.0 - 1.0).abs() < 0.01,
        "max q {} Pa at {} s, Mach {mach}",
        max.1,
        max.0
    );
}

#[test]
fn beam_mass_is_the_vehicle_mass_less_the_slosh_pendulums() {
    let v = launcher();
    let model = Model::new(&v);
    for t in [0.0, 75.0, 149.0, 200.0] {
        let beam = model.beam(t);
        let [translation, _] = beam.rigid_modes(0.0);
        let mut mt = vec![0.0; translation.len()];
        beam.m.mul(&translation, &mut mt);
        let beam_mass: f64 = mt.iter().zip(&translation).map(|(a, b)| a * b).sum();
        let pendulums: f64 = model.slosh(t).iter().flat_map(|s| s.pendulums.iter().map(|p| p.mass_kg)).sum();
        let mass = model.mass(t).mass_kg;
        assert!((beam_mass - (mass - pendulums)).abs() < 1e-6 * mass, "t = {t}: {beam_mass} vs {}", mass - pendulums);
    }
}

#[test]
fn slosh_frequencies_are_near_one_hertz_in_powered_flight() {
    let v = launcher();
    let model = Model::new(&v);
    for t in [10.0, 60.0, 120.0, 145.0] {
        for tank in model.slosh(t).iter().filter(|s| s.tank.starts_with("S1")) {
            let f = tank.pendulums[0].freq_hz;
            assert!((0.5..1.6).contains(&f), "{} at {t} s: {f} Hz", tank.tank);
        }
    }
    // In the coast after staging there is no settling acceleration: no pendulum frequency.
    assert!(model.slosh(152.0).iter().all(|s| s.pendulums.iter().all(|p| p.freq_hz == 0.0)));
}

#[test]
fn corrections_override_the_model_and_say_so() {
    // The example's structure is updated to its vibration test; a measured frequency as one
    // ratio is applied on top of the updated modes when it is given.
    let text = std::fs::read_to_string(example("launcher/kestrel2.toml")).unwrap();
    let ratio_text = text.replacen(
        "[[corrections.slosh]]",
        "[[corrections.bending]]\nmode = 1\ntime_s = 0.0\nmeasured_freq_hz = 2.5\n\n[[corrections.slosh]]",
        1,
    );
    let v = Vehicle::from_text(&ratio_text, "kestrel2.toml", &example("launcher")).unwrap();
    let model = Model::new(&v);
    let corrected = model.modes(&[0.0, 60.0], 2).unwrap();
    assert!((corrected.sets[0].modes[0].freq_hz() - 2.5).abs() < 1e-12);
    // Without the ratio the model's own (updated) value differs, and the ratio carries to 60 s.
    let plain = launcher();
    let plain_model = Model::new(&plain);
    let raw = plain_model.modes(&[0.0, 60.0], 2).unwrap();
    let ratio = 2.5 / raw.sets[0].modes[0].freq_hz();
    assert!((ratio - 1.0).abs() > 1e-3);
    assert!((corrected.sets[1].modes[0].freq_hz() - ratio * raw.sets[1].modes[0].freq_hz()).abs() < 1e-9);
    // Mode 2 is untouched.
    assert!((corrected.sets[1].modes[1].freq_hz() - raw.sets[1].modes[1].freq_hz()).abs() < 1e-12);
    let sources = model.sources();
    let ratio_source = sources.iter().find(|s| s.quantity.contains("bending mode 1")).unwrap();
    assert!(ratio_source.origin == Origin::Correction && ratio_source.detail.contains("one ratio"), "{ratio_source:?}");
    assert!(sources.iter().any(|s| s.origin == Origin::Correction && s.quantity == "bending stiffness"));
    assert!(sources.iter().any(|s| s.origin == Origin::Correction && s.quantity == "S1 LOX slosh damping"));
    assert!(sources.iter().any(|s| s.origin == Origin::Default && s.quantity.contains("c_n")));
    let lox = model.slosh(30.0).into_iter().find(|s| s.tank == "S1 LOX").unwrap();
    assert_eq!(lox.pendulums[0].damping, 0.015);
}

#[test]
fn bare_structure_is_a_valid_beam() {
    // Uniform free-free beam example: omega_1 = 4.730041^2 sqrt(EI / (m' L^4)).
    let v = Vehicle::load(&example("beam/uniform-beam.toml")).unwrap();
    let model = Model::new(&v);
    let set = &model.modes(&[0.0], 4).unwrap().sets[0];
    let exact = |bl: f64| bl * bl * (2.0e7_f64 / (150.0 * 1e4)).sqrt();
    for (m, bl) in set.modes.iter().zip([4.730041, 7.853205, 10.995608, 14.137165]) {
        assert!((m.omega_rad_s / exact(bl) - 1.0).abs() < 1e-3);
    }
    assert!(model.aero(0.0).is_none());
    assert!(model.slosh(0.0).is_empty());
}

#[test]
fn default_schedule_spans_the_first_stage_burn() {
    let v = launcher();
    let times = v.schedule_times_s();
    assert_eq!(times.len(), 31);
    assert_eq!(times[0], 1.0);
    assert_eq!(times[30], 150.0);
}
