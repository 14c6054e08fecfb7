//! The gyro blend (`synth::blend`) on the example: it cancels bending mode 1 in the rate the
//! controller measures, passes the rigid rate with unit gain, and falls back to the first gyro
//! where no blend can cancel the mode or the vehicle file turns it off.

use lvgen::lti::freqresp::Evaluator;
use lvgen::lti::{Lti, Signal};
use lvgen::synth::blend::{GyroBlend, gyro_sensors};
use lvgen::synth::plane::{PlaneLoop, reading};
use nalgebra::Complex;
use plant_sim::linearize::Plane;
use plant_sim::{Model, Vehicle};

/// The example (edited by `edit` on its text) linearized at `t_s`.
fn linearized(edit: &dyn Fn(String) -> String, t_s: f64) -> (Vehicle, Lti, Vec<bool>) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher");
    let text = std::fs::read_to_string(dir.join("kestrel2.toml")).unwrap();
    let v = Vehicle::from_text(&edit(text), "kestrel2.toml", &dir).unwrap();
    let model = Model::new(&v);
    let lin = lvgen::linearize::along_reference(&model, &[t_s], &[Plane::Pitch, Plane::Yaw], 4).unwrap();
    let burning = model.burn.burning_at(t_s);
    (v, lin.models[0].system.clone(), burning)
}

/// The rate channel's gain from the gimbal command at `w` (rad/s).
fn rate_gain(l: &PlaneLoop, w: f64) -> f64 {
    let g = Evaluator::new(&l.plant).at(Complex::new(0.0, w)).unwrap();
    g[(1, 0)].norm()
}

/// At max q the blend of the forward and aft gyros (opposite slopes of mode 1) weighs both in
/// (0, 1), adds up to 1, reads the rigid rate with unit gain and no bending mode 1 in pitch and
/// yaw: the rate channel's resonance at mode 1 falls by more than 20 times against the forward
/// gyro alone, while mode 2 stays seen.
#[test]
fn the_blend_cancels_bending_mode_1_and_keeps_the_rigid_rate() {
    let t = 60.6;
    let (v, sys, burning) = linearized(&|s| s, t);
    let blend = GyroBlend::cancelling_first_mode(&v, &sys);
    let [fwd, aft, ..] = blend.weights;
    assert!(fwd > 0.3 && fwd < 0.7 && (fwd + aft - 1.0).abs() < 1e-12, "{:?}", blend.weights);
    assert_eq!(blend.weighed().count(), 2);
    let mixed = PlaneLoop::new(&v, &sys, Plane::Pitch, &burning, t, blend).unwrap();
    let alone = PlaneLoop::new(&v, &sys, Plane::Pitch, &burning, t, GyroBlend::FIRST).unwrap();
    // The readings before the filters: the blend of each gyro's row of the linearization.
    let gyros: Vec<usize> = gyro_sensors(&v).map(|(i, _)| i).collect();
    let blended = |b: &GyroBlend, plane: Plane, state: Signal| {
        let j = sys.states.iter().position(|s| *s == state).unwrap();
        let row = |i: usize| sys.outputs.iter().position(|o| *o == reading(&v, i, plane)).unwrap();
        b.weighed().map(|(g, w)| w * sys.c[(row(gyros[g]), j)]).sum::<f64>()
    };
    // The weights come from the pitch plane and hold in yaw too (the structure is axisymmetric;
    // the two planes' linearizations agree to about 1e-11 of the slope, hence the bound).
    for plane in [Plane::Pitch, Plane::Yaw] {
        let mode_1 = Signal::Bending { plane, mode: 1, rate: true };
        assert!((blended(&blend, plane, Signal::Rate(plane)) - 1.0).abs() < 1e-12);
        let alone_slope = blended(&GyroBlend::FIRST, plane, mode_1.clone());
        assert!(alone_slope.abs() > 1e-5, "{alone_slope}");
        let slope = blended(&blend, plane, mode_1);
        assert!(slope.abs() < 1e-9 * alone_slope.abs(), "{plane:?}: {slope}");
    }
    let omega = |l: &PlaneLoop, name: &str| l.modes.iter().find(|m| m.name == name).unwrap().omega_rad_s;
    let w1 = omega(&alone, "bending 1");
    let peak = |l: &PlaneLoop, w: f64| rate_gain(l, w) / rate_gain(l, 0.7 * w);
    assert!(
        peak(&alone, w1) > 20.0 * peak(&mixed, w1),
        "mode 1: {} alone, {} blended",
        peak(&alone, w1),
        peak(&mixed, w1)
    );
    let w2 = omega(&alone, "bending 2");
    assert!(peak(&mixed, w2) > 2.0, "mode 2 is still seen: {}", peak(&mixed, w2));
    // The estimator's rate noise: the larger of the blend's and each gyro's (fc-core may fall
    // back to one gyro with the same tables).
    assert_eq!(mixed.noise.rate_rad_s, 2.0e-4);
}

/// Without a pair of opposite slopes (the aft gyro moved beside the forward one), or with
/// `design.blend_gyros = false`, the first gyro measures alone; a midpoint's blend is the
/// average of its points'.
#[test]
fn without_opposite_slopes_or_when_turned_off_the_first_gyro_measures_alone() {
    let (v, sys, _) = linearized(&|s| s.replace("station_m = 42.0", "station_m = 12.0"), 60.6);
    assert_eq!(GyroBlend::cancelling_first_mode(&v, &sys), GyroBlend::FIRST);
    let off = |s: String| s.replace("notched_bending_modes = 2", "notched_bending_modes = 2\nblend_gyros = false");
    let (v, sys, _) = linearized(&off, 60.6);
    assert_eq!(GyroBlend::cancelling_first_mode(&v, &sys), GyroBlend::FIRST);
    let a = GyroBlend { weights: [0.4, 0.6, 0.0, 0.0] };
    let b = GyroBlend { weights: [0.5, 0.5, 0.0, 0.0] };
    let mid = a.mix(&b, 0.5).weights;
    assert!((mid[0] - 0.45).abs() < 1e-15 && (mid[1] - 0.55).abs() < 1e-15, "{mid:?}");
}

/// At max q the forward gyro and the INS share a station, so bending mode 1's slope there puts a
/// right-half-plane zero near 12 rad/s into both outputs, which, with the divergence pole, limits
/// any linear controller to about 21 dB of gain margin (`lti::limits`). The blended rate does
/// not see the mode, the zero is no longer common to the outputs, and the limit lifts.
#[test]
fn the_blend_lifts_the_limit_the_forward_stations_zero_sets() {
    let t = 60.0;
    let (v, sys, burning) = linearized(&|s| s, t);
    let limits = |blend: GyroBlend| {
        let l = PlaneLoop::new(&v, &sys, Plane::Pitch, &burning, t, blend).unwrap();
        lvgen::lti::limits::limits(&l.plant).unwrap()
    };
    let (alone, blended) = (limits(GyroBlend::FIRST), limits(GyroBlend::cancelling_first_mode(&v, &sys)));
    let gm = alone.gain_margin_db.unwrap();
    assert!((20.0..21.5).contains(&gm), "{gm}");
    assert!(alone.zeros.iter().any(|z| (z.norm() - 12.0).abs() < 1.0), "{:?}", alone.zeros);
    assert!(blended.gain_margin_db.is_none_or(|g| g > 30.0), "{:?} {:?}", blended.gain_margin_db, blended.zeros);
    assert!(!blended.zeros.iter().any(|z| (z.norm() - 12.0).abs() < 1.0), "{:?}", blended.zeros);
}
