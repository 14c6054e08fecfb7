//! Bending modes of uniform beams against the published closed-form solutions.
//!
//! Free-free Euler-Bernoulli beam: `omega_n = (beta_n L)^2 sqrt(EI / (m' L^4))` with
//! beta_n L = 4.730041, 7.853205, 10.995608, 14.137165 (Blevins, *Formulas for Natural
//! Frequency and Mode Shape*, table 8-1). Mode shape `phi = cosh bx + cos bx - sigma (sinh bx +
//! sin bx)` normalized to `int phi^2 = L` has |phi| = 2 at both ends and `L phi'(0)` = -9.2946,
//! -15.7186, -21.9905, -28.2744 (derived from the closed form). A free-free beam with a tip mass
//! tends to the free-pinned beam as the mass grows: beta_n L = 3.92660231, 7.06858275, 10.21017612.

use plant_sim::beam::{AxialLoad, Beam, BeamSpec, JointSpring, PointMass, ZoneFactor};
use plant_sim::modes;
use plant_sim::vehicle::spec::MassMatrix;

const FREE_FREE_BETA_L: [f64; 4] = [4.730041, 7.853205, 10.995608, 14.137165];
const FREE_PINNED_BETA_L: [f64; 3] = [3.926_602_31, 7.068_582_75, 10.210_176_12];
const L_SLOPE_AT_X0: [f64; 4] = [-9.2946, -15.7186, -21.9905, -28.2744];

const L: f64 = 10.0;
const EI: f64 = 2.0e7;
const M_PER_L: f64 = 150.0;

fn beam(elements: usize, mass_matrix: MassMatrix, tip_mass_kg: f64) -> Beam {
    let xs = [0.0, L];
    let points =
        if tip_mass_kg > 0.0 { vec![PointMass { x_m: L, mass_kg: tip_mass_kg, inertia_kg_m2: 0.0 }] } else { vec![] };
    Beam::assemble(&BeamSpec {
        x_fore_m: 0.0,
        x_aft_m: L,
        elements,
        stations_m: &xs,
        mass_per_length_kg_m: &[M_PER_L; 2],
        ei_n_m2: &[EI; 2],
        ga_n: None,
        point_masses: points,
        line_masses: vec![],
        mass_matrix,
        zones: vec![],
        joints: vec![],
        axial_load: None,
    })
}

fn analytic_omega(beta_l: f64) -> f64 {
    beta_l * beta_l * (EI / (M_PER_L * L.powi(4))).sqrt()
}

#[test]
fn free_free_frequencies_within_a_tenth_of_a_percent() {
    let set = modes::solve(beam(40, MassMatrix::Consistent, 0.0), 4, 0.0).unwrap();
    for (mode, beta_l) in set.modes.iter().zip(FREE_FREE_BETA_L) {
        let err = mode.omega_rad_s / analytic_omega(beta_l) - 1.0;
        assert!(err.abs() < 1e-3, "beta L {beta_l}: error {err:.2e}");
    }
}

#[test]
fn mesh_convergence_is_fourth_order_for_consistent_mass() {
    // Hermite cubics with consistent mass converge as h^4 in frequency: halving h divides the
    // error by about 16. The error also falls monotonically from above (Rayleigh-Ritz bound).
    let errors: Vec<f64> = [10, 20, 40]
        .iter()
        .map(|&n| {
            let set = modes::solve(beam(n, MassMatrix::Consistent, 0.0), 4, 0.0).unwrap();
            set.modes[3].omega_rad_s / analytic_omega(FREE_FREE_BETA_L[3]) - 1.0
        })
        .collect();
    assert!(errors.iter().all(|&e| e > 0.0), "upper bound: {errors:?}");
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((12.0..20.0).contains(&ratio), "ratio {ratio} of {errors:?}");
    }
}

#[test]
fn lumped_mass_converges_at_second_order() {
    // A diagonal mass matrix loses the Rayleigh-Ritz bound and converges as h^2.
    let e = |n: usize| {
        let s = modes::solve(beam(n, MassMatrix::Lumped, 0.0), 4, 0.0).unwrap();
        (s.modes[3].omega_rad_s / analytic_omega(FREE_FREE_BETA_L[3]) - 1.0).abs()
    };
    let (coarse, fine) = (e(80), e(160));
    assert!(fine < 1e-3, "{fine}");
    assert!((3.0..5.0).contains(&(coarse / fine)), "{coarse} / {fine}");
}

#[test]
fn unit_generalized_mass_end_values_and_slopes() {
    let set = modes::solve(beam(60, MassMatrix::Consistent, 0.0), 4, 0.0).unwrap();
    // The reference shape has int phi^2 = L; ours has int m' phi^2 = 1, so phi_ref = phi sqrt(m' L).
    let scale = (M_PER_L * L).sqrt();
    for (k, mode) in set.modes.iter().enumerate() {
        let (w0, s0) = set.beam.interpolate(&mode.dofs, 0.0);
        let (w1, _) = set.beam.interpolate(&mode.dofs, L);
        let mut mx = vec![0.0; mode.dofs.len()];
        set.beam.m.mul(&mode.dofs, &mut mx);
        let gm: f64 = mx.iter().zip(&mode.dofs).map(|(a, b)| a * b).sum();
        assert!((gm - 1.0).abs() < 1e-10, "generalized mass {gm}");
        // Convention: aft-end translation positive.
        assert!(w1 > 0.0);
        assert!((w0.abs() * scale - 2.0).abs() < 2e-3, "mode {k}: |phi(0)| = {}", w0.abs() * scale);
        assert!((w1.abs() * scale - 2.0).abs() < 2e-3);
        // phi_ref(0) = +2, so compare the slope with the sign that makes phi(0) = +2.
        let slope = L * s0 * scale * w0.signum();
        assert!((slope - L_SLOPE_AT_X0[k]).abs() < 1e-3 * L_SLOPE_AT_X0[k].abs(), "mode {k}: {slope}");
    }
}

#[test]
fn tip_mass_tends_to_free_pinned() {
    let beam_mass = M_PER_L * L;
    let mut previous_error = f64::INFINITY;
    for ratio in [1.0, 10.0, 1000.0] {
        let set = modes::solve(beam(60, MassMatrix::Consistent, ratio * beam_mass), 3, 0.0).unwrap();
        let err = (set.modes[0].omega_rad_s / analytic_omega(FREE_PINNED_BETA_L[0]) - 1.0).abs();
        assert!(err < previous_error, "error must fall as the tip mass grows");
        previous_error = err;
    }
    // At 1000x the beam mass all three modes are within 0.1 % of free-pinned.
    let set = modes::solve(beam(60, MassMatrix::Consistent, 1000.0 * beam_mass), 3, 0.0).unwrap();
    for (mode, beta_l) in set.modes.iter().zip(FREE_PINNED_BETA_L) {
        let err = mode.omega_rad_s / analytic_omega(beta_l) - 1.0;
        assert!(err.abs() < 1e-3, "beta L {beta_l}: {err:.2e}");
    }
}

#[test]
fn banded_solver_agrees_with_dense_reference() {
    let b = beam(50, MassMatrix::Consistent, 300.0);
    let dense = modes::dense_frequencies(&b, 8).unwrap();
    let set = modes::solve(b, 8, 0.0).unwrap();
    for (m, d) in set.modes.iter().zip(&dense) {
        assert!((m.omega_rad_s - d).abs() < 1e-8 * d, "{} vs {d}", m.omega_rad_s);
    }
}

#[test]
fn shear_flexibility_lowers_frequencies_and_vanishes_for_stiff_shear() {
    let xs = [0.0, L];
    let with_ga = |ga: f64| {
        let b = Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: L,
            elements: 40,
            stations_m: &xs,
            mass_per_length_kg_m: &[M_PER_L; 2],
            ei_n_m2: &[EI; 2],
            ga_n: Some(&[ga, ga]),
            point_masses: vec![],
            line_masses: vec![],
            mass_matrix: MassMatrix::Consistent,
            zones: vec![],
            joints: vec![],
            axial_load: None,
        });
        modes::solve(b, 4, 0.0).unwrap()
    };
    let stiff = with_ga(1e15);
    for (m, beta_l) in stiff.modes.iter().zip(FREE_FREE_BETA_L) {
        assert!((m.omega_rad_s / analytic_omega(beta_l) - 1.0).abs() < 1e-3);
    }
    // Shear stiffness comparable to EI/L^2 * 100: mode 4 drops noticeably more than mode 1.
    let soft = with_ga(100.0 * EI / (L * L));
    let drop = |k: usize| 1.0 - soft.modes[k].omega_rad_s / stiff.modes[k].omega_rad_s;
    assert!(drop(0) > 0.0 && drop(3) > 3.0 * drop(0), "{} {}", drop(0), drop(3));
}

#[test]
fn a_zone_over_the_whole_beam_scales_every_frequency_by_the_root_of_its_factor() {
    let plain = modes::solve(beam(40, MassMatrix::Consistent, 0.0), 4, 0.0).unwrap();
    let spec_beam = |zones| {
        let xs = [0.0, L];
        Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: L,
            elements: 40,
            stations_m: &xs,
            mass_per_length_kg_m: &[M_PER_L; 2],
            ei_n_m2: &[EI; 2],
            ga_n: None,
            point_masses: vec![],
            line_masses: vec![],
            mass_matrix: MassMatrix::Consistent,
            zones,
            joints: vec![],
            axial_load: None,
        })
    };
    let soft = modes::solve(spec_beam(vec![ZoneFactor { x0_m: 0.0, x1_m: L, factor: 0.64 }]), 4, 0.0).unwrap();
    for (a, b) in plain.modes.iter().zip(&soft.modes) {
        assert!((b.omega_rad_s / a.omega_rad_s - 0.8).abs() < 1e-10, "{} {}", a.omega_rad_s, b.omega_rad_s);
    }
}

#[test]
fn a_joint_between_two_stiff_bars_is_their_spring() {
    // Two uniform bars of length l and mass m joined by a rotational spring k, free-free: the
    // V-shaped mode w = theta (|x| - l/2) has kinetic energy m l^2 theta'^2 / 12 and spring
    // energy 2 k theta^2, so omega^2 = 24 k / (m l^2). The bars are 10^5 times stiffer than
    // the joint; the joint's element carries its compliance.
    let (l, rho, k) = (1.0, 10.0, 1000.0);
    let xs = [0.0, 2.0 * l];
    let errors: Vec<f64> = [50, 100, 200]
        .iter()
        .map(|&elements| {
            let beam = Beam::assemble(&BeamSpec {
                x_fore_m: 0.0,
                x_aft_m: 2.0 * l,
                elements,
                stations_m: &xs,
                mass_per_length_kg_m: &[rho; 2],
                ei_n_m2: &[1e5 * k * l; 2],
                ga_n: None,
                point_masses: vec![],
                line_masses: vec![],
                mass_matrix: MassMatrix::Consistent,
                zones: vec![],
                joints: vec![JointSpring { x_m: l, stiffness_n_m_per_rad: k }],
                axial_load: None,
            });
            let set = modes::solve(beam, 1, 0.0).unwrap();
            let exact = (24.0 * k / (rho * l * l * l)).sqrt();
            set.modes[0].omega_rad_s / exact - 1.0
        })
        .collect();
    // Measured: 9.9e-4, 2.8e-4, 1.1e-4 (the spring is spread over the element of length h
    // that holds it; the error falls faster than h).
    assert!(errors[2].abs() < 3e-4, "{errors:?}");
    assert!(errors[0].abs() / errors[1].abs() > 2.0 && errors[1].abs() / errors[2].abs() > 2.0, "{errors:?}");
}

#[test]
fn a_small_compression_lowers_a_mode_as_perturbation_theory_says() {
    // First-order perturbation of the first free-free mode under a uniform compression P:
    // d(omega^2) = -P int phi'^2 dx / int m' phi^2 dx, with the closed-form shape
    // phi = cosh bx + cos bx - s (sinh bx + sin bx), integrated here by Simpson's rule.
    let b = FREE_FREE_BETA_L[0] / L;
    let s = ((b * L).cosh() - (b * L).cos()) / ((b * L).sinh() - (b * L).sin());
    let phi = |x: f64| (b * x).cosh() + (b * x).cos() - s * ((b * x).sinh() + (b * x).sin());
    let dphi = |x: f64| b * ((b * x).sinh() - (b * x).sin() - s * ((b * x).cosh() + (b * x).cos()));
    let simpson = |f: &dyn Fn(f64) -> f64| {
        let n = 20_000;
        let h = L / n as f64;
        (0..=n)
            .map(|i| {
                f(i as f64 * h)
                    * if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    }
            })
            .sum::<f64>()
            * h
            / 3.0
    };
    let slope_energy = simpson(&|x| dphi(x).powi(2)) / (M_PER_L * simpson(&|x| phi(x).powi(2)));
    let omega0 = analytic_omega(FREE_FREE_BETA_L[0]);
    let xs = [0.0, L];
    let solve = |p: f64| {
        let beam = Beam::assemble(&BeamSpec {
            x_fore_m: 0.0,
            x_aft_m: L,
            elements: 40,
            stations_m: &xs,
            mass_per_length_kg_m: &[M_PER_L; 2],
            ei_n_m2: &[EI; 2],
            ga_n: None,
            point_masses: vec![],
            line_masses: vec![],
            mass_matrix: MassMatrix::Consistent,
            zones: vec![],
            joints: vec![],
            // No acceleration, a force P at the nose: P all along.
            axial_load: Some(AxialLoad { accel_m_s2: 0.0, masses: vec![], drag: vec![(0.0, p)] }),
        });
        modes::solve(beam, 1, 0.0).unwrap().modes[0].omega_rad_s
    };
    let (unloaded, p) = (solve(0.0), 1e-3 * EI / (L * L));
    let shift = solve(p).powi(2) - unloaded.powi(2);
    let predicted = -p * slope_energy;
    // Measured 2.7e-6 (the perturbation's second order and the mesh).
    assert!((shift / predicted - 1.0).abs() < 5e-5, "shift {shift}, predicted {predicted}");
    assert!((unloaded / omega0 - 1.0).abs() < 1e-4);
}
