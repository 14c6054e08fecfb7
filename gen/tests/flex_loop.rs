//! A flexible pitch loop of 36 states: unstable rigid pitch, second-order actuator, PD with a
//! low-pass and a notch on the first bending mode, twelve lightly damped bending modes seen by
//! the attitude and rate sensors. Every crossing is found and checked against a second method,
//! the Hamiltonian eigenvalues on the imaginary axis (|L(j w)| = 1 exactly when j w is an
//! eigenvalue of `[[A, B B^T], [-C^T C, -A^T]]` for D = 0). Without its notch the same loop is
//! closed-loop unstable although its rigid margins alone look acceptable.

use lvgen::lti::{Lti, margins::margins};
use nalgebra::DMatrix;

const MODES: [(f64, f64, f64, f64); 12] = [
    // (omega rad/s, modal gain at the gimbal, slope at the attitude sensor, slope at the gyro)
    (15.0, 40.0, 0.05, 0.0),
    (40.0, -60.0, 0.05, 0.05),
    (70.0, 8.0, -0.03, -0.03),
    (100.0, -7.0, 0.02, 0.02),
    (140.0, 6.0, 0.02, 0.02),
    (190.0, -5.0, -0.015, -0.015),
    (250.0, 5.0, 0.01, 0.01),
    (320.0, -4.0, 0.01, 0.01),
    (400.0, 4.0, -0.01, -0.01),
    (500.0, -3.0, 0.008, 0.008),
    (620.0, 3.0, 0.006, 0.006),
    (750.0, -2.0, 0.005, 0.005),
];

/// The open loop broken at the actuator command, negative feedback.
fn flexible_loop(with_notch: bool) -> Lti {
    let (mu_alpha, mu_c) = (1.0, 4.0);
    let (wa, za) = (50.0, 0.7);
    let (kp, kd) = (1.5, 0.5);
    let zeta_mode = 0.005;
    // States: theta, q, delta, delta', eta_k, eta_k' (24), low-pass (2), notch (2).
    let n_plant = 4 + 2 * MODES.len();
    let n = n_plant + 2 + if with_notch { 2 } else { 0 };
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, 1);
    // Rigid pitch: theta'' = mu_alpha theta + mu_c delta.
    a[(0, 1)] = 1.0;
    a[(1, 0)] = mu_alpha;
    a[(1, 2)] = mu_c;
    // Actuator: delta'' = wa^2 (u - delta) - 2 za wa delta'.
    a[(2, 3)] = 1.0;
    a[(3, 2)] = -wa * wa;
    a[(3, 3)] = -2.0 * za * wa;
    b[(3, 0)] = wa * wa;
    for (k, &(w, g, _, _)) in MODES.iter().enumerate() {
        let i = 4 + 2 * k;
        a[(i, i + 1)] = 1.0;
        a[(i + 1, i)] = -w * w;
        a[(i + 1, i + 1)] = -2.0 * zeta_mode * w;
        a[(i + 1, 2)] = g;
    }
    // PD on the sensed attitude and rate, each sensor seeing its own slope:
    // y = kp (theta + sum s_ins eta) + kd (q + sum s_gyro eta').
    let mut pd = DMatrix::zeros(1, n);
    pd[(0, 0)] = kp;
    pd[(0, 1)] = kd;
    for (k, &(_, _, s_ins, s_gyro)) in MODES.iter().enumerate() {
        pd[(0, 4 + 2 * k)] = kp * s_ins;
        pd[(0, 5 + 2 * k)] = kd * s_gyro;
    }
    // Low-pass w_f^2/(s^2 + 2 z w_f s + w_f^2) on the PD output, then the notch.
    let (wf, zf) = (25.0, 0.7);
    let lp = n_plant;
    a[(lp, lp + 1)] = 1.0;
    a[(lp + 1, lp)] = -wf * wf;
    a[(lp + 1, lp + 1)] = -2.0 * zf * wf;
    for j in 0..n {
        a[(lp + 1, j)] += wf * wf * pd[(0, j)];
    }
    let mut c = DMatrix::zeros(1, n);
    if with_notch {
        // (s^2 + 2 zz w s + w^2)/(s^2 + 2 zp w s + w^2) = 1 + 2 (zz - zp) w s / (s^2 + 2 zp w s + w^2).
        let (w0, zz, zp) = (15.0, 0.02, 0.5);
        let nt = lp + 2;
        a[(nt, nt + 1)] = 1.0;
        a[(nt + 1, nt)] = -w0 * w0;
        a[(nt + 1, nt + 1)] = -2.0 * zp * w0;
        a[(nt + 1, lp)] = 1.0;
        c[(0, lp)] = 1.0;
        c[(0, nt + 1)] = 2.0 * (zz - zp) * w0;
    } else {
        c[(0, lp)] = 1.0;
    }
    Lti {
        a,
        b,
        c,
        d: DMatrix::zeros(1, 1),
        dt: None,
        states: (1..=n).map(|i| format!("x{i}").into()).collect(),
        inputs: vec!["delta_cmd".into()],
        outputs: vec!["delta_fb".into()],
    }
}

/// Gain-crossing frequencies from the Hamiltonian's imaginary-axis eigenvalues.
fn hamiltonian_crossings(sys: &Lti) -> Vec<f64> {
    let n = sys.order();
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(&sys.a);
    h.view_mut((0, n), (n, n)).copy_from(&(&sys.b * sys.b.transpose()));
    h.view_mut((n, 0), (n, n)).copy_from(&(-(sys.c.transpose() * &sys.c)));
    h.view_mut((n, n), (n, n)).copy_from(&(-sys.a.transpose()));
    let mut w: Vec<f64> = h
        .complex_eigenvalues()
        .iter()
        .filter(|e| e.im > 0.0 && e.re.abs() < 1e-6 * e.norm().max(1.0))
        .map(|e| e.im)
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

#[test]
fn every_gain_crossing_agrees_with_the_hamiltonian() {
    let sys = flexible_loop(true);
    assert_eq!(sys.order(), 32);
    let m = margins(&sys).unwrap();
    assert!(m.closed_loop_stable, "{:?}", m.closed_loop_poles);
    let ours: Vec<f64> = m.gain_crossings.iter().map(|g| g.omega_rad_s).collect();
    let reference = hamiltonian_crossings(&sys);
    assert!(ours.len() >= 3, "a rigid crossing and bending crossings expected: {ours:?}");
    assert_eq!(ours.len(), reference.len(), "ours {ours:?} vs Hamiltonian {reference:?}");
    for (a, b) in ours.iter().zip(&reference) {
        assert!((a - b).abs() < 1e-7 * b, "{a} vs {b}");
    }
    // The rigid loop: a low-frequency gain margin (unstable vehicle) and a high one.
    assert!(m.phase_crossings.iter().any(|p| p.omega_rad_s < 2.0 && p.gain_margin < 1.0));
}

#[test]
fn without_the_notch_the_loop_is_unstable_though_rigid_margins_look_fine() {
    let sys = flexible_loop(false);
    let m = margins(&sys).unwrap();
    assert!(!m.closed_loop_stable, "the first bending mode must go unstable without its notch");
    // The rigid crossover alone looks acceptable.
    let rigid = m.gain_crossings.iter().find(|g| g.omega_rad_s < 10.0).expect("rigid crossover");
    assert!(rigid.phase_margin_deg > 25.0, "{}", rigid.phase_margin_deg);
    // And so do the bending crossings of mode 1 taken one by one: one of them has a positive
    // phase margin; only the closed-loop poles tell the truth.
    assert!(m.gain_crossings.iter().any(|g| (14.0..16.0).contains(&g.omega_rad_s) && g.phase_margin_deg > 30.0));
    let low = m.phase_crossings.iter().find(|p| p.omega_rad_s < 2.0).expect("aerodynamic margin");
    assert!(low.gain_margin_db < -6.0, "{}", low.gain_margin_db);
}
