//! Synthesis on the example launcher and on small models with known answers: the separation
//! principle of the LQG realization, the PD placement, filters, interpolation, the parameter
//! changes of the sensitivity study and the mode classification of the verification.

use lvgen::lti::freqresp::Evaluator;
use lvgen::lti::{Lti, Part, Signal, margins, sorted_eigenvalues};
use lvgen::synth::blend::GyroBlend;
use lvgen::synth::classical::{self, Pd};
use lvgen::synth::lqg::{self, Noise, Tuning};
use lvgen::synth::notch::{Biquad, cascade_at};
use lvgen::synth::plane::{ModeKind, PlaneLoop};
use lvgen::synth::schedule;
use lvgen::synth::sensitivity::{Parameter, perturb};
use lvgen::synth::verify::{Stabilization, Targets, open_loop, verify};
use nalgebra::{Complex, DMatrix};
use plant_sim::linearize::Plane;
use plant_sim::{Model, Vehicle};

const DT: f64 = 0.01;
const NOISE: Noise = Noise { attitude_rad: 1e-4, rate_rad_s: 2e-4 };
/// The estimator on the plant's own pendulums (`slosh_estimate_damping` 0), so that the
/// separation principle holds on the design model.
const TUNING: Tuning = Tuning {
    rho: 100.0,
    measurement_scale: 10.0,
    velocity_weight: 10.0,
    slosh_rate_noise_m_s: 0.03,
    slosh_estimate_damping: 0.0,
};

/// The example's pitch loop at `t`, measuring as `gen design` does (the gyro blend).
fn pitch_loop_at(t: f64) -> (Vehicle, PlaneLoop) {
    pitch_loop_measuring(t, GyroBlend::cancelling_first_mode)
}

/// The example's pitch loop at `t`, its rate measurement the gyros' `blend`.
fn pitch_loop_measuring(t: f64, blend: fn(&Vehicle, &Lti) -> GyroBlend) -> (Vehicle, PlaneLoop) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let v = Vehicle::load(&path).unwrap();
    let pl = pitch_loop_of(&v, t, blend);
    (v, pl)
}

/// `v`'s pitch loop at `t`, its rate measurement the gyros' `blend`.
fn pitch_loop_of(v: &Vehicle, t: f64, blend: fn(&Vehicle, &Lti) -> GyroBlend) -> PlaneLoop {
    let model = Model::new(v);
    let lin = lvgen::linearize::along_reference(&model, &[t], &[Plane::Pitch], 4).unwrap();
    let system = &lin.models[0].system;
    PlaneLoop::new(v, system, Plane::Pitch, &model.burn.burning_at(t), t, blend(v, system)).unwrap()
}

/// Roles, not names: an idle engine whose name ends with the burning engine's name (which the
/// suffix matching of state names this replaced took for the burning one) stays out of the
/// design model, and the loop is the nominal one.
#[test]
fn an_idle_engine_named_like_the_burning_one_stays_out_of_the_design_model() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
    let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap();
    assert!(text.contains("\"S2 vacuum engine\"") && text.contains("\"S1 engine cluster\""));
    let v = Vehicle::from_text(&text.replace("S2 vacuum engine", "upper S1 engine cluster"), "kestrel2.toml", &dir)
        .unwrap();
    let idle = v.spec.engines.iter().position(|e| e.name == "upper S1 engine cluster").unwrap();
    assert!(!Model::new(&v).burn.burning_at(60.0)[idle]);
    let pl = pitch_loop_of(&v, 60.0, GyroBlend::cancelling_first_mode);
    let (_, nominal) = pitch_loop_at(60.0);
    assert_eq!(pl.design.order(), nominal.design.order(), "{:?}", pl.design.states);
    assert!(pl.design.states.iter().all(|s| !matches!(
        s,
        Signal::Gimbal { engine, .. } | Signal::Nozzle { engine, .. } if engine.index == idle
    )));
    assert_eq!(pl.design.a, nominal.design.a);
}

/// Matches two eigenvalue lists one to one within `tol` (relative to 1).
fn same_spectrum(mut a: Vec<Complex<f64>>, mut b: Vec<Complex<f64>>, tol: f64) {
    assert_eq!(a.len(), b.len());
    while let Some(x) = a.pop() {
        let (k, d) = b.iter().enumerate().map(|(k, y)| (k, (x - y).norm())).min_by(|p, q| p.1.total_cmp(&q.1)).unwrap();
        assert!(d < tol, "eigenvalue {x} has no partner (nearest {d:e})");
        b.swap_remove(k);
    }
}

#[test]
fn the_design_model_keeps_the_named_physical_states() {
    let (_, pl) = pitch_loop_at(60.0);
    let s = &pl.design.states;
    // Attitude, rate, velocity, four pendulums (each with its rate), the S1 actuator's rod and
    // its compliant nozzle (each with its rate).
    assert_eq!(s.len(), 15, "{s:?}");
    assert_eq!(s.iter().filter(|x| matches!(x, Signal::Nozzle { .. })).count(), 2, "{s:?}");
    assert_eq!(&s[..3], [Signal::Attitude(Plane::Pitch), Signal::Rate(Plane::Pitch), Signal::Velocity(Plane::Pitch)]);
    assert_eq!(s.iter().filter(|x| matches!(x, Signal::Slosh { plane: Plane::Pitch, rate: false, .. })).count(), 4);
    assert!(s.iter().all(|x| !x.to_string().contains("S2_vacuum_engine") && !matches!(x, Signal::Bending { .. })));
    assert!(!pl.plant.states.iter().any(|x| matches!(x, Signal::Drift(_))));
    let bending: Vec<&str> = pl.modes.iter().filter(|m| m.kind == ModeKind::Bending).map(|m| m.name.as_str()).collect();
    assert_eq!(bending, ["bending 1", "bending 2", "bending 3", "bending 4"]);
    // Residualized bending keeps the low-frequency response: at 0.05 rad/s the attitude
    // channel, which sees the static deflection's slope, matches the full plant to 2.8e-5
    // (measured 2.75e-5, bound 4e-5; 2.28e-5 before issue 14's softer, updated structure), and
    // residualization is exact at zero frequency: ten times closer to it the mismatch is more
    // than ten times smaller (measured 1.1e-6 at 0.005 rad/s). The rate channel loses the rate
    // of that deflection (the residualized modes have no velocity): 2.56 % of the forward gyro's
    // reading here, 0.12 % of the gyro blend's, which cancels mode 1's share.
    let (mut full, mut red) = (Evaluator::new(&pl.plant), Evaluator::new(&pl.design));
    let mut relative = |out: usize, w_rad_s: f64| {
        let s = full.point(w_rad_s);
        let (f, r) = (full.at(s).unwrap()[(out, 0)], red.at(s).unwrap()[(out, 0)]);
        (f - r).norm() / f.norm()
    };
    let attitude = relative(0, 0.05);
    let closer = relative(0, 0.005);
    let rate = relative(1, 0.05);
    assert!(attitude < 4e-5, "attitude channel {attitude:e}");
    assert!(closer < attitude / 10.0, "attitude channel at 0.005 rad/s {closer:e}");
    assert!(rate > 5e-4 && rate < 2.5e-3, "rate channel {rate:e}");
    let (_, alone) = pitch_loop_measuring(60.0, |_, _| GyroBlend::FIRST);
    let (mut full, mut red) = (Evaluator::new(&alone.plant), Evaluator::new(&alone.design));
    let s = full.point(0.05);
    let (f, r) = (full.at(s).unwrap()[(1, 0)], red.at(s).unwrap()[(1, 0)]);
    let rate = (f - r).norm() / f.norm();
    assert!(rate > 0.015 && rate < 0.03, "the forward gyro's rate channel {rate:e}");
}

#[test]
fn the_lqg_loop_on_its_own_model_has_the_separated_spectrum() {
    let (_, pl) = pitch_loop_at(60.0);
    let c = lqg::design(&pl, DT, TUNING, NOISE, [Vec::new(), Vec::new()]).unwrap();
    let own = PlaneLoop { plant: pl.design.clone(), modes: Vec::new(), ..pl };
    let l = open_loop(&own, &c.lti(DT).unwrap(), DT).unwrap();
    let m = margins::margins(&l).unwrap();
    assert!(m.closed_loop_stable);
    let got: Vec<Complex<f64>> = m.closed_loop_poles.iter().map(|p| Complex::new(p[0], p[1])).collect();
    let mut want = sorted_eigenvalues(&(&c.a - &c.b * &c.k));
    want.extend(sorted_eigenvalues(&(&c.a - &c.l * &c.c)));
    same_spectrum(got, want, 1e-7);
}

/// The estimator's model damps each pendulum to the least damping ratio and changes nothing
/// else: a lone oscillator gets exactly that ratio, the example's already damped first-stage
/// pendulums (0.02, with 0.01 asked) and every other term stay as they are, and 0 is the design
/// model itself.
#[test]
fn the_estimator_model_damps_the_pendulums_and_nothing_else() {
    let s = |rate| Signal::Slosh { plane: Plane::Pitch, tank: "T".into(), harmonic: 1, rate };
    let omega = 5.0_f64;
    let lone = Lti {
        a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -omega * omega, -2.0 * 3e-4 * omega]),
        b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        c: DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: vec![s(false), s(true)],
        inputs: vec!["u".into()],
        outputs: vec!["y".into()],
    };
    let damped = lqg::estimator_model(&lone, 0.03);
    for p in sorted_eigenvalues(&damped.a) {
        assert!((p.norm() - omega).abs() < 1e-12 && (-p.re / p.norm() - 0.03).abs() < 1e-12, "{p}");
    }
    let (_, pl) = pitch_loop_at(60.0);
    assert_eq!(lqg::estimator_model(&pl.design, 0.0), pl.design);
    let e = lqg::estimator_model(&pl.design, 0.01);
    let pendulums = pl.design.oscillators(|s| matches!(s, Signal::Slosh { .. }));
    assert_eq!(pendulums.len(), 4, "one pendulum per tank in the design model");
    let mut changed = 0;
    for r in 0..e.order() {
        for c in 0..e.order() {
            let (was, now) = (pl.design.a[(r, c)], e.a[(r, c)]);
            if r == c && pendulums.contains(&(r - 1)) {
                let critical = 2.0 * (-pl.design.a[(r, r - 1)]).sqrt();
                assert!((now - (was.min(-0.01 * critical))).abs() < 1e-15 * critical, "state {r}: {was} -> {now}");
                changed += usize::from(now != was);
            } else {
                assert_eq!(was, now, "({r}, {c})");
            }
        }
    }
    assert_eq!(changed, 2, "the second stage's two unbaffled pendulums, not the first stage's");
    assert_eq!((&e.b, &e.c, &e.d), (&pl.design.b, &pl.design.c, &pl.design.d));
}

/// Why the estimator's pendulums are damped: the controller carries their copy, and an
/// unbaffled tank's copy (damping 0.0003) turns its phase steeply where the pendulum may be. At
/// max q the steepest phase change of each channel over 5 % of frequency, anywhere in the second
/// stage's LOX pendulum's dispersed band (0.9 to 1.1 of its frequency), drops by more than a
/// third with the copy damped to 0.03 (79 to 28 deg in attitude, 177 to 95 deg in rate).
#[test]
fn a_damped_pendulum_copy_turns_the_controllers_phase_less_across_the_slosh_band() {
    let (_, pl) = pitch_loop_at(60.0);
    let lox = pl.modes.iter().find(|m| m.name == "slosh S2_LOX 1").unwrap().omega_rad_s;
    let steepest = |slosh_estimate_damping: f64| -> [f64; 2] {
        let tuning = Tuning { slosh_estimate_damping, ..TUNING };
        let c = lqg::design(&pl, DT, tuning, NOISE, [Vec::new(), Vec::new()]).unwrap();
        let mut eval = Evaluator::new(&c.lti(DT).unwrap());
        let omegas: Vec<f64> = (0..=80).map(|k| lox * 0.9 * (1.1f64 / 0.9).powf(f64::from(k) / 80.0)).collect();
        let step = omegas.iter().position(|&w| w >= omegas[0] * 1.05).unwrap();
        [0, 1].map(|ch| {
            let mut phase = Vec::new();
            for &w in &omegas {
                let arg = eval.at(eval.point(w)).unwrap()[(0, ch)].arg().to_degrees();
                let last: f64 = phase.last().copied().unwrap_or(arg);
                phase.push(arg + 360.0 * ((last - arg) / 360.0).round());
            }
            (0..omegas.len() - step).map(|i| (phase[i + step] - phase[i]).abs()).fold(0.0, f64::max)
        })
    };
    let (own, damped) = (steepest(0.0), steepest(0.03));
    for ch in 0..2 {
        assert!(damped[ch] < 0.65 * own[ch], "channel {ch}: {damped:?} deg against {own:?} deg");
    }
}

#[test]
fn interpolation_reproduces_its_end_points() {
    let (_, pl) = pitch_loop_at(60.0);
    let f = schedule::filters(&[vec![16.0, 17.0]], [0.8, 1.2], DT);
    let a = lqg::design(&pl, DT, TUNING, NOISE, f.clone()).unwrap();
    let b = lqg::design(&pl, DT, Tuning { rho: 10.0, ..TUNING }, NOISE, f).unwrap();
    assert_eq!(a.lerp(&b, 0.0), a);
    assert_eq!(a.lerp(&b, 1.0), b);
    let mid = a.lerp(&b, 0.5);
    assert!((mid.k[(0, 0)] - 0.5 * (a.k[(0, 0)] + b.k[(0, 0)])).abs() < 1e-15);
}

/// The first mode's notch spans its schedule range only; the second's is widened by the
/// bending-frequency dispersion; then the low-pass.
#[test]
fn filters_notch_the_band_centres_and_pass_dc() {
    let [att, rate] = schedule::filters(&[vec![16.0, 17.64], vec![40.0, 44.0]], [0.8, 1.2], DT);
    assert_eq!(att, rate);
    assert_eq!(att.len(), 3);
    let gain = |q: &[Biquad], w: f64| cascade_at(q, w, DT).norm();
    assert!((gain(&att, 0.0) - 1.0).abs() < 1e-12);
    // Centre sqrt(16 x 17.64) = 16.8; depth zz / zp with zp = 0.5 + (17.64/16 - 1) = 0.6025.
    let w0 = (16.0f64 * 17.64).sqrt();
    let notch = att[0].at(w0, DT).norm();
    assert!((notch - schedule::NOTCH_ZETA_ZERO / 0.6025).abs() < 1e-9, "{notch}");
    // Mode 2 over [0.8 x 40, 1.2 x 44] = [32, 52.8]: centre 41.105, zp = 0.5 + (52.8/32 - 1) = 1.15.
    let w2 = (32.0f64 * 52.8).sqrt();
    let second = att[1].at(w2, DT).norm();
    assert!((second - schedule::NOTCH_ZETA_ZERO / 1.15).abs() < 1e-9, "{second}");
    // The low-pass at LOW_PASS_RATIO x 17.64 rad/s: -3 dB there for damping 1/sqrt(2), here 0.7.
    let lp = schedule::LOW_PASS_RATIO * 17.64;
    let want = 1.0 / (2.0 * schedule::LOW_PASS_ZETA);
    assert!((att[2].at(lp, DT).norm() - want).abs() < 1e-9, "{}", att[2].at(lp, DT).norm());
}

/// theta' = q, q' = mu_a theta + mu_c g, first-order actuator g' = (u - g) / tau.
fn rigid(mu_a: f64, mu_c: f64, tau: f64) -> Lti {
    Lti {
        a: DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, mu_a, 0.0, mu_c, 0.0, 0.0, -1.0 / tau]),
        b: DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 0.0, 0.0, 1.0 / tau, 0.0]),
        c: DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
        d: DMatrix::zeros(2, 2),
        dt: None,
        states: vec![
            Signal::Attitude(Plane::Pitch),
            Signal::Rate(Plane::Pitch),
            Signal::Gimbal { plane: Plane::Pitch, engine: Part::new(0, "E"), rate: false },
        ],
        inputs: vec![Signal::GimbalCommand { plane: Plane::Pitch, engine: None }, Signal::WindAlpha(Plane::Pitch)],
        outputs: vec!["INS_pitch_rad".into(), "gyro_pitch_rate_rad_s".into()],
    }
}

#[test]
fn the_pd_places_the_rigid_pair() {
    let sys = rigid(0.6, 2.0, 1e-4);
    let pd = Pd::place(&sys, 2.0, classical::ZETA).unwrap();
    // u = -(kp theta + kd q): closed loop A - B [kp kd 0] C-columns.
    let k = DMatrix::from_row_slice(1, 3, &[pd.kp, pd.kd, 0.0]);
    let cl = &sys.a - sys.b.columns(0, 1) * k;
    let pair = sorted_eigenvalues(&cl).into_iter().find(|p| p.im > 0.0).unwrap();
    assert!((pair.norm() - 2.0).abs() < 2e-3, "{pair}");
    assert!((-pair.re / pair.norm() - 0.7).abs() < 2e-3, "{pair}");
}

/// The classical design flies as fc-core's predictor: its realization is the PD on the filtered
/// measurements of the tick before, `C(z) = -[kp kd] F(z) / z`, at every frequency.
#[test]
fn the_classical_controller_is_the_pd_one_tick_late() {
    let (_, pl) = pitch_loop_at(100.0);
    let knobs = classical::Knobs {
        shaping_ratio: 1.6,
        bump_depth: 2.0,
        notch_width: 0.5,
        ..classical::Knobs::starts(&pl, 25.0)[4]
    };
    let pd = Pd::place(&pl.design, knobs.wn_rad_s, knobs.zeta).unwrap();
    let filters = knobs.filters(&point(vec![vec![16.0, 17.0]]), DT);
    assert_eq!(filters[0].len(), 4);
    let c = classical::controller(&pl, &pd, filters.clone()).unwrap();
    let mut eval = Evaluator::new(&c.lti(DT).unwrap());
    for w in [0.3, 2.0, 16.5, 95.0, 300.0] {
        let got = eval.at(eval.point(w)).unwrap();
        let delay = Complex::from_polar(1.0, -w * DT);
        for (k, gain) in [pd.kp, pd.kd].into_iter().enumerate() {
            let want = -gain * cascade_at(&filters[k], w, DT) * delay;
            assert!(
                (got[(0, k)] - want).norm() < 1e-9 * want.norm().max(1e-6),
                "{w} rad/s: {} against {want}",
                got[(0, k)]
            );
        }
    }
}

/// A schedule point's notched frequencies with the default bending dispersion.
fn point(bending_rad_s: Vec<Vec<f64>>) -> schedule::PointSpec {
    schedule::PointSpec { time_s: 100.0, reference: ([0.0; 2], 0.0), bending_rad_s, bending_spread: [0.8, 1.2] }
}

/// The shaping section at its centre w: `r^2 (wz^2 - w^2 + 2j z wz w) / (wp^2 - w^2 + 2j z wp w)`
/// exactly (the Tustin transform is prewarped there), unit gain at rest, and nothing at all with
/// `r = 1`. The gain-shaping section: its depth at its centre with no phase, unit gain at rest
/// and at the Nyquist frequency (where Tustin maps infinity). The first notch's width: the same
/// depth at its centre, a narrower band beside it.
#[test]
fn the_shaping_sections_shape_as_their_formulas_say() {
    let z = classical::SHAPING_ZETA;
    let plain = classical::Knobs {
        wn_rad_s: 1.0,
        zeta: 0.7,
        low_pass_rad_s: 25.0,
        low_pass_zeta: 0.7,
        shaping_rad_s: 4.0,
        shaping_ratio: 1.0,
        bump_rad_s: 7.0,
        bump_depth: 1.0,
        notch_width: 1.0,
    };
    for (r, depth) in [(0.5, 0.25), (1.0, 1.0), (2.5, 3.0)] {
        let knobs = classical::Knobs { shaping_ratio: r, bump_depth: depth, ..plain };
        let [_, section, bump] = knobs.filters(&point(Vec::new()), DT)[0][..] else {
            panic!("low-pass and two shaping sections")
        };
        assert!((bump.at(7.0, DT) - depth).norm() < 1e-9, "{}", bump.at(7.0, DT));
        assert!((bump.at(0.0, DT) - 1.0).norm() < 1e-12);
        assert!((bump.at(std::f64::consts::PI / DT, DT) - 1.0).norm() < 1e-9);
        let w: f64 = 4.0;
        let (wz, wp) = (w / r.sqrt(), w * r.sqrt());
        let want =
            r * r * Complex::new(wz * wz - w * w, 2.0 * z * wz * w) / Complex::new(wp * wp - w * w, 2.0 * z * wp * w);
        let got = section.at(w, DT);
        assert!((got - want).norm() < 1e-9, "r {r}: {got} against {want}");
        assert!((section.at(0.0, DT) - 1.0).norm() < 1e-12);
        if r == 1.0 {
            assert!((section.at(37.0, DT) - 1.0).norm() < 1e-12);
        } else {
            // Lead (r > 1) or lag at the centre: the phase's sign follows r.
            assert_eq!(got.arg() > 0.0, r > 1.0, "r {r}: {got}");
        }
    }
    let notch =
        |width: f64| classical::Knobs { notch_width: width, ..plain }.filters(&point(vec![vec![16.0, 16.0]]), DT)[0][0];
    let (lqg, narrow) = (notch(1.0), notch(0.25));
    assert_eq!(lqg, schedule::notches(&[vec![16.0, 16.0]], [0.8, 1.2], DT)[0]);
    let depth = schedule::NOTCH_ZETA_ZERO / schedule::NOTCH_ZETA_POLE;
    for n in [lqg, narrow] {
        assert!((n.at(16.0, DT).norm() - depth).abs() < 1e-9, "{}", n.at(16.0, DT).norm());
    }
    assert!(narrow.at(13.0, DT).norm() > lqg.at(13.0, DT).norm() + 0.1);
}

/// At 100 s, measuring with the forward gyro alone, the baseline (the LQG's filters, a scan of
/// the rigid pair) misses the nominal targets (the second-stage LOX pendulum is phase-stabilized
/// with too little phase), and so does every start of the search; the search over the pair, the
/// low-pass and the shaping section meets them. (With the gyro blend a start meets them already.)
#[test]
fn the_classical_search_meets_the_nominal_targets_where_the_baseline_does_not() {
    let (v, pl) = pitch_loop_measuring(100.0, |_, _| GyroBlend::FIRST);
    let targets = Targets::from(&v.spec.design);
    let bending: Vec<Vec<f64>> =
        vec![pl.modes.iter().filter(|m| m.kind == ModeKind::Bending).map(|m| m.omega_rad_s).take(1).collect()];
    let lqg_filters = schedule::filters(&bending, [0.8, 1.2], DT);
    let (_, baseline) = classical::tune(&pl, &lqg_filters, DT, &targets).unwrap();
    assert!(!baseline.violations.is_empty(), "the baseline meets its targets at 100 s: nothing to show");
    let starts = classical::Knobs::starts(&pl, schedule::low_pass_rad_s(&bending, DT));
    let spec = point(bending);
    let cases = classical::Cases {
        nominal: &pl,
        point: &spec,
        targets: &targets,
        dispersed: Vec::new(),
        dispersed_targets: &targets,
    };
    let (tuned, _, margins, worst) = classical::optimize(&cases, DT, &starts).unwrap();
    assert!(margins.violations.is_empty(), "{:?} with {tuned:?}", margins.violations);
    // The search's score is the worst slack or less (a higher bending mode held by its phase).
    assert!(worst > 0.0 && worst <= margins.worst_slack(&targets), "{worst}");
    let best_start = starts
        .iter()
        .map(|k| {
            let pd = Pd::place(&pl.design, k.wn_rad_s, k.zeta).unwrap();
            let c = classical::controller(&pl, &pd, k.filters(&spec, DT)).unwrap();
            verify(&pl, &c.lti(DT).unwrap(), DT, &targets).unwrap().worst_slack(&targets)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(worst >= best_start, "{worst} against the best start's {best_start}");
    assert!(best_start < 0.0, "a start meets the targets already ({best_start}): the search shows nothing");
}

#[test]
fn parameter_changes_act_on_the_named_terms() {
    // One bending oscillator at 10 rad/s (damping 0.01) and one pendulum at 4 rad/s.
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -100.0;
    a[(1, 1)] = -0.2;
    a[(2, 3)] = 1.0;
    a[(3, 2)] = -16.0;
    let sys = Lti {
        a,
        b: DMatrix::zeros(4, 1),
        c: DMatrix::zeros(1, 4),
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: [false, true]
            .map(|rate| Signal::Bending { plane: Plane::Pitch, mode: 1, rate })
            .into_iter()
            .chain([false, true].map(|rate| Signal::Slosh { plane: Plane::Pitch, tank: "T".into(), harmonic: 1, rate }))
            .collect(),
        inputs: vec!["u".into()],
        outputs: vec!["y".into()],
    };
    let freq = |s: &Lti| -> Vec<f64> {
        let mut w: Vec<f64> = sorted_eigenvalues(&s.a).iter().filter(|p| p.im > 0.0).map(|p| p.norm()).collect();
        w.sort_by(f64::total_cmp);
        w
    };
    let w = freq(&perturb(&sys, Parameter::BendingFrequency, 1.2));
    assert!((w[0] - 4.0).abs() < 1e-12 && (w[1] - 12.0).abs() < 1e-9, "{w:?}");
    let w = freq(&perturb(&sys, Parameter::SloshFrequency, 0.9));
    assert!((w[0] - 3.6).abs() < 1e-12 && (w[1] - 10.0).abs() < 1e-9, "{w:?}");
    assert_eq!(perturb(&sys, Parameter::ModalDamping, 0.5).a[(1, 1)], -0.1);
    // A second-order actuator (wn = 50 rad/s, zeta 0.7) whose engine reacts on the rate: force
    // term 2 per rad of gimbal, inertia reaction 0.3 per rad of command.
    let mut act = DMatrix::zeros(4, 4);
    act[(0, 1)] = 1.0;
    act[(1, 2)] = 2.0 - 0.3;
    act[(2, 3)] = 1.0;
    act[(3, 2)] = -2500.0;
    act[(3, 3)] = -70.0;
    let mut b = DMatrix::zeros(4, 1);
    b[(1, 0)] = 0.3;
    b[(3, 0)] = 2500.0;
    let twd = Lti {
        a: act,
        b,
        c: DMatrix::zeros(1, 4),
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: [Signal::Attitude(Plane::Pitch), Signal::Rate(Plane::Pitch)]
            .into_iter()
            .chain([false, true].map(|rate| Signal::Gimbal { plane: Plane::Pitch, engine: Part::new(0, "E"), rate }))
            .collect(),
        inputs: vec!["u".into()],
        outputs: vec!["y".into()],
    };
    let t = perturb(&twd, Parameter::Thrust, 1.05);
    assert!((t.a[(1, 2)] - (2.1 - 0.3)).abs() < 1e-12 && t.b[(1, 0)] == 0.3);
    // Bandwidth x 0.7: the actuator's terms and the reaction (proportional to wn^2) scale; the
    // force term does not.
    let s = perturb(&twd, Parameter::ActuatorBandwidth, 0.7);
    assert!((s.a[(3, 2)] + 2500.0 * 0.49).abs() < 1e-9 && (s.a[(3, 3)] + 49.0).abs() < 1e-12);
    assert!((s.b[(3, 0)] - 2500.0 * 0.49).abs() < 1e-9 && (s.b[(1, 0)] - 0.3 * 0.49).abs() < 1e-15);
    assert!((s.a[(1, 2)] + s.b[(1, 0)] - 2.0).abs() < 1e-12);
}

/// Each mode against an independent sweep of its resonance (801 frequencies over the same band):
/// a mode whose loop stays 6 dB below 0 dB is gain-stabilized with the attenuation of its peak;
/// one that reaches higher is phase-stabilized, its margin the smallest distance of the phase from
/// the critical phase wherever the gain is above that floor (the Nichols exclusion zone).
#[test]
fn modes_are_gain_or_phase_stabilized_by_where_their_loop_reaches() {
    let (v, pl) = pitch_loop_at(60.0);
    let c = lqg::design(&pl, DT, TUNING, NOISE, schedule::filters(&[vec![16.5, 16.8]], [0.8, 1.2], DT)).unwrap();
    let k = c.lti(DT).unwrap();
    let m = verify(&pl, &k, DT, &Targets::from(&v.spec.design)).unwrap();
    let l = open_loop(&pl, &k, DT).unwrap();
    let mut e = Evaluator::new(&l);
    assert_eq!(m.modes.len(), pl.modes.len());
    let floor = 10f64.powf(-6.0 / 20.0);
    let mut kinds = [0, 0];
    for md in &m.modes {
        let wd = md.omega_rad_s * (1.0 - md.zeta * md.zeta).sqrt();
        let sweep: Vec<_> = (-400..=400)
            .map(|k| wd * (1.0 + f64::from(k) / 200.0 * md.zeta))
            .filter(|&w| w < std::f64::consts::PI / DT)
            .map(|w| e.at(e.point(w)).unwrap()[(0, 0)])
            .collect();
        let peak_db = 20.0 * sweep.iter().map(|v| v.norm()).fold(0.0, f64::max).log10();
        // The sampled peak is within the resolution of its samples of the swept one.
        assert!((md.peak_gain_db - peak_db).abs() < 0.1, "{md:?} vs {peak_db}");
        let clearance = sweep
            .iter()
            .filter(|v| v.norm() >= floor)
            .map(|v| 180.0 - v.arg().to_degrees().abs())
            .fold(f64::INFINITY, f64::min);
        match md.stabilization {
            Stabilization::Gain => {
                kinds[0] += 1;
                assert!(peak_db < -6.0 + 0.1, "{md:?}");
                assert!((md.margin + md.peak_gain_db).abs() < 1e-12);
                assert!((md.slack - (md.margin - 6.0)).abs() < 1e-12);
            }
            Stabilization::Phase => {
                kinds[1] += 1;
                assert!(peak_db >= -6.0 - 0.1, "{md:?}");
                assert!((md.margin - clearance).abs() < 2.0, "{md:?}: swept clearance {clearance}");
                assert!((md.slack - (md.margin - 30.0)).abs() < 1e-12);
            }
        }
    }
    assert!(kinds[0] > 0 && kinds[1] > 0, "both kinds occur at 60 s: {kinds:?}");
    // The violations list exactly the negative slacks and the rigid misses.
    let negative = m.modes.iter().filter(|x| x.slack < 0.0).count();
    let rigid = usize::from(m.rigid_gain_margin_db.is_some_and(|g| g.abs() < 6.0))
        + usize::from(m.rigid_phase_margin_deg.is_some_and(|p| p < 30.0))
        + usize::from(!m.closed_loop_stable);
    assert_eq!(m.violations.len(), negative + rigid, "{:?}", m.violations);
}

/// The loop plant is the linear plant seen through the sensors as they are flown: the forward
/// rate gyro's channel (measured alone) is the unfiltered one times the closed forms of its
/// second-order Butterworth anti-alias filter and its first-order low-pass, the INS channel
/// unchanged; and the design model residualizes them (its order does not change).
#[test]
fn the_loop_plant_sees_through_the_sensors_filters() {
    let t = 60.0;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let fwd = text.find("name = \"rate gyro fwd\"").unwrap();
    let (head, tail) = text.split_at(fwd);
    let plain = tail.replacen("bandwidth_hz = 40.0\nanti_alias_hz = 100.0\n", "bandwidth_hz = 1.0e7\n", 1);
    assert_ne!(plain, tail, "the example's forward gyro changed");
    let loops: Vec<PlaneLoop> = [text.clone(), format!("{head}{plain}")]
        .iter()
        .map(|t_text| {
            let v = Vehicle::from_text(t_text, "kestrel2.toml", path.parent().unwrap()).unwrap();
            pitch_loop_of(&v, t, |_, _| GyroBlend::FIRST)
        })
        .collect();
    let (flown, unfiltered) = (&loops[0], &loops[1]);
    assert_eq!(flown.design.order(), unfiltered.design.order());
    assert_eq!(
        flown
            .plant
            .states
            .iter()
            .filter(|s| matches!(s, Signal::SensorFilter { sensor, .. } if sensor.label == "rate_gyro_fwd"))
            .count(),
        3
    );
    for omega in [2.0, 15.0, 60.0, 300.0] {
        let g = |l: &PlaneLoop| Evaluator::new(&l.plant).at(Complex::new(0.0, omega)).unwrap();
        let (a, b) = (g(flown), g(unfiltered));
        let (wa, wb) = (std::f64::consts::TAU * 100.0, std::f64::consts::TAU * 40.0);
        let s = Complex::new(0.0, omega);
        let filters = wa * wa / (s * s + std::f64::consts::SQRT_2 * wa * s + wa * wa) * (wb / (s + wb));
        let rate = a[(1, 0)] / b[(1, 0)];
        assert!((rate - filters).norm() < 1e-5 * filters.norm(), "{omega} rad/s: {rate} vs {filters}");
        // The reference flight that fixes the operating point flies the gyro too: the operating
        // points differ by about 1e-6.
        let ins = a[(0, 0)] / b[(0, 0)];
        assert!((ins - 1.0).norm() < 1e-5, "{omega} rad/s: the INS channel moved by {}", (ins - 1.0).norm());
    }
}

/// The dispersed Monte Carlo at one point: reproducible draw for draw, independent of the threads
/// that run it, and a parameter dispersed beyond what the controller holds (every bending
/// frequency down to 30 %, beside a +-10 % slosh band) fails draws and heads the ranking.
#[test]
fn the_dispersed_monte_carlo_is_reproducible_and_ranks_what_breaks_it() {
    use lvgen::synth::dispersed;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let off = |p: &str| format!("{p} = {{ distribution = \"uniform\", low = 1.0, high = 1.0 }}\n");
    let table = format!(
        "[dispersions]\nseed = 7\ndraws = 24\nbending_frequency = {{ distribution = \"uniform\", low = 0.3, high = 1.0 }}\n{}center_of_pressure_m = {{ distribution = \"uniform\", low = 0.0, high = 0.0 }}\n",
        ["modal_damping", "slosh_damping", "slosh_mass", "actuator_bandwidth", "thrust", "inertia", "cn_alpha"]
            .map(off)
            .concat(),
    );
    // The example's own table out, this one in.
    let (before, after) = text.split_once("[dispersions]\n").unwrap();
    let after = &after[after.find("\n\n").unwrap()..];
    let v = Vehicle::from_text(&format!("{before}{table}{after}"), "kestrel2.toml", path.parent().unwrap()).unwrap();
    let d = &v.spec.dispersions;
    let (_, pl) = pitch_loop_at(60.0);
    let c = lqg::design(&pl, DT, TUNING, NOISE, schedule::filters(&[vec![16.5, 16.8]], [0.8, 1.2], DT)).unwrap();
    let targets = Targets::dispersed(&v.spec.design);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            use rayon::prelude::*;
            (0..2)
                .into_par_iter()
                .map(|point| dispersed::at_point(&pl, &[], &c, DT, &targets, &dispersed::values(d, point, 0)).unwrap())
                .collect::<Vec<_>>()
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two, "1 and 2 threads");
    assert_eq!(one, run(2), "the same seed twice");
    assert_ne!(one[0], one[1], "each point draws its own stream");
    let points: Vec<dispersed::PointDraws> =
        one.into_iter().map(|draws| dispersed::PointDraws { time_s: 60.0, plane: "pitch", draws }).collect();
    let (_, missed) = points[0].failures();
    assert!(missed > 0, "a 70 % lower bending frequency must cost some draw its margins");
    let drivers = dispersed::drivers(&points);
    assert_eq!(drivers[0].parameter, lvgen::synth::sensitivity::Parameter::BendingFrequency, "{drivers:?}");
}

/// The free-play check's softened linkage is the vehicle's own with its actuator stiffness times
/// rho and the load damping ratio times sqrt(rho) (the same spring and damper fraction), flown and
/// linearized again: every entry of the loop plant agrees to 1e-5 of its row's largest (the
/// softer vehicle's reference flight moves the operating point by about that much; a linkage
/// term scaled wrongly would be off by tens of percent).
#[test]
fn the_softened_linkage_is_the_vehicle_flown_with_a_softer_actuator() {
    use lvgen::synth::free_play::with_linkage;
    let rho: f64 = 0.3;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
    let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap();
    let mut softened = String::new();
    for line in text.lines() {
        match line.strip_prefix("actuator_stiffness_n_m_per_rad = ") {
            Some(k) => {
                let k: f64 = k.parse().unwrap();
                softened += &format!(
                    "actuator_stiffness_n_m_per_rad = {:e}\nactuator_load_damping = {}\n",
                    rho * k,
                    0.05 * rho.sqrt()
                );
            }
            None => softened += &format!("{line}\n"),
        }
    }
    assert!(!text.contains("actuator_load_damping") && softened.matches("actuator_load_damping").count() == 2);
    let v = Vehicle::from_text(&softened, "kestrel2.toml", &dir).unwrap();
    let flown = pitch_loop_of(&v, 60.0, GyroBlend::cancelling_first_mode);
    let (_, nominal) = pitch_loop_at(60.0);
    let scaled = with_linkage(&nominal.plant, rho);
    assert_eq!(scaled.states, flown.plant.states);
    for r in 0..scaled.order() {
        let largest = (0..scaled.order()).map(|c| flown.plant.a[(r, c)].abs()).fold(0.0, f64::max);
        for c in 0..scaled.order() {
            let (a, b) = (scaled.a[(r, c)], flown.plant.a[(r, c)]);
            assert!((a - b).abs() <= 1e-5 * largest, "{} / {}: {a} vs {b}", scaled.states[r], scaled.states[c]);
        }
    }
    assert_eq!(with_linkage(&nominal.plant, 1.0).a, nominal.plant.a);
}
