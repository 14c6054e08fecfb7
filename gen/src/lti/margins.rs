//! Stability margins of a SISO loop, every crossing, for negative feedback around L.
//!
//! Gain crossings (|L| = 1) give phase margins `pm = 180 deg + arg L` and delay margins
//! `pm / omega`; phase crossings (L real and negative) give gain margins `1/|L|`, including the
//! crossing at omega = 0 when L(0) is real and negative (the low-frequency margin of an
//! aerodynamically unstable vehicle) and, for a discrete loop, at the Nyquist frequency. The
//! crossings are bracketed on a dense logarithmic grid refined around every lightly damped pole
//! (points at omega_d +- k zeta omega_n) and then polished by bisection on the exact L
//! (`|L| - 1` and `Im L`) to 1e-12 relative: no grid value is reported as a margin. The verdict
//! that matters comes first: closed-loop stability from the eigenvalues of
//! `A - B (1 + D)^-1 C`, because margins of an unstable loop look fine on their own.

use super::freqresp::Evaluator;
use super::{Lti, LtiError, sorted_eigenvalues};
use nalgebra::Complex;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseCrossing {
    pub omega_rad_s: f64,
    pub gain_margin: f64,
    pub gain_margin_db: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainCrossing {
    pub omega_rad_s: f64,
    pub phase_margin_deg: f64,
    pub delay_margin_s: f64,
}

/// The margins report (the JSON of `gen lti margins`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Margins {
    pub closed_loop_stable: bool,
    pub closed_loop_poles: Vec<[f64; 2]>,
    pub phase_crossings: Vec<PhaseCrossing>,
    pub gain_crossings: Vec<GainCrossing>,
    pub gm: Option<PhaseCrossing>,
    pub pm: Option<GainCrossing>,
}

/// Points of the bracketing grid.
const GRID_POINTS: usize = 4000;

/// The frequency grid: log-spaced over the poles' range, plus points around lightly damped poles.
pub fn grid(sys: &Lti) -> Vec<f64> {
    let poles = super::poles(sys);
    let to_s = |p: Complex<f64>| match sys.dt {
        None => p,
        Some(dt) => p.ln() / dt,
    };
    let mags: Vec<f64> = poles.iter().map(|&p| to_s(p).norm()).filter(|m| *m > 1e-12 && m.is_finite()).collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min).min(1.0) * 1e-3;
    let hi = match sys.dt {
        Some(dt) => std::f64::consts::PI / dt,
        None => mags.iter().copied().fold(0.0, f64::max).max(1.0) * 1e3,
    };
    let mut w: Vec<f64> = (0..GRID_POINTS).map(|i| lo * (hi / lo).powf(i as f64 / (GRID_POINTS - 1) as f64)).collect();
    for p in poles {
        let s = to_s(p);
        let wn = s.norm();
        if wn <= 0.0 || !wn.is_finite() {
            continue;
        }
        let zeta = -s.re / wn;
        if zeta.abs() < 0.2 && s.im.abs() > 0.0 {
            let wd = s.im.abs();
            for k in [-8.0, -4.0, -2.0, -1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0] {
                let x = wd + k * zeta.abs().max(1e-6) * wn;
                if x > 0.0 && x <= hi {
                    w.push(x);
                }
            }
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup();
    w
}

/// Bisection on a sign change of f over [a, b].
fn bisect(mut a: f64, mut b: f64, f: &mut dyn FnMut(f64) -> Result<f64, LtiError>) -> Result<f64, LtiError> {
    let mut fa = f(a)?;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (b - a) <= 1e-13 * m.abs().max(1e-300) {
            break;
        }
        let fm = f(m)?;
        if (fm < 0.0) == (fa < 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

fn wrap_deg(mut d: f64) -> f64 {
    while d > 180.0 {
        d -= 360.0;
    }
    while d <= -180.0 {
        d += 360.0;
    }
    d
}

/// All margins of the SISO loop `sys`.
pub fn margins(sys: &Lti) -> Result<Margins, LtiError> {
    margins_with(sys, Evaluator::new(sys))
}

/// The poles of the SISO loop `sys` closed in negative unit feedback, sorted.
pub fn closed_loop_poles(sys: &Lti) -> Result<Vec<Complex<f64>>, LtiError> {
    let d = sys.d[(0, 0)];
    if (1.0 + d).abs() < 1e-14 {
        return Err(LtiError::Unsupported("1 + D = 0: the closed loop is not proper".into()));
    }
    Ok(sorted_eigenvalues(&(&sys.a - &sys.b * (&sys.c / (1.0 + d)))))
}

/// All margins of the SISO loop `sys`, its response evaluated by `eval` (a series connection's
/// parts: `Evaluator::series`).
pub fn margins_with(sys: &Lti, mut eval: Evaluator) -> Result<Margins, LtiError> {
    if !sys.is_siso() {
        return Err(LtiError::Unsupported(format!(
            "margins need a SISO loop; this one has {} inputs and {} outputs",
            sys.b.ncols(),
            sys.c.nrows()
        )));
    }
    let cl = closed_loop_poles(sys)?;
    let stable = super::is_stable(&cl, sys.dt);
    let mut l = |w: f64| -> Result<Complex<f64>, LtiError> {
        let s = eval.point(w);
        Ok(eval.at(s)?[(0, 0)])
    };
    let grid = grid(sys);
    // Sample, skipping exact poles (an integrator at the grid's end cannot be hit, but a pole
    // on the imaginary axis can).
    let mut samples: Vec<(f64, Complex<f64>)> = Vec::with_capacity(grid.len());
    for &w in &grid {
        if let Ok(v) = l(w) {
            samples.push((w, v));
        }
    }
    let mut phase_crossings = Vec::new();
    let mut gain_crossings = Vec::new();
    let push_phase = |w: f64, v: Complex<f64>, list: &mut Vec<PhaseCrossing>| {
        let gm = 1.0 / v.norm();
        list.push(PhaseCrossing { omega_rad_s: w, gain_margin: gm, gain_margin_db: 20.0 * gm.log10() });
    };
    // omega = 0: L(0) real and negative.
    match l(0.0) {
        Ok(v) if v.re < 0.0 && v.im.abs() <= 1e-12 * v.norm() => push_phase(0.0, v, &mut phase_crossings),
        _ => {}
    }
    for pair in samples.windows(2) {
        let ((w0, v0), (w1, v1)) = (pair[0], pair[1]);
        if (v0.norm() - 1.0) * (v1.norm() - 1.0) < 0.0 {
            let w = bisect(w0, w1, &mut |w| Ok(l(w)?.norm() - 1.0))?;
            let v = l(w)?;
            let pm = wrap_deg(180.0 + v.arg().to_degrees());
            let pm_rad = if pm >= 0.0 { pm.to_radians() } else { pm.to_radians() + std::f64::consts::TAU };
            gain_crossings.push(GainCrossing { omega_rad_s: w, phase_margin_deg: pm, delay_margin_s: pm_rad / w });
        }
        if v0.im * v1.im < 0.0 && (v0.re < 0.0 || v1.re < 0.0) {
            let w = bisect(w0, w1, &mut |w| Ok(l(w)?.im))?;
            let v = l(w)?;
            // A sign change through a pole (|L| large on both sides) is not a crossing.
            let through_pole = v.norm() > 1e3 * v0.norm().max(v1.norm());
            if v.re < 0.0 && !through_pole {
                push_phase(w, v, &mut phase_crossings);
            }
        }
    }
    // Discrete loop: the Nyquist frequency.
    if let Some(dt) = sys.dt {
        let w = std::f64::consts::PI / dt;
        if let Ok(v) = l(w)
            && v.re < 0.0
            && v.im.abs() <= 1e-9 * v.norm()
            && !phase_crossings.iter().any(|p| (p.omega_rad_s - w).abs() < 1e-9 * w)
        {
            push_phase(w, v, &mut phase_crossings);
        }
    }
    let gm = phase_crossings.iter().copied().min_by(|a, b| a.gain_margin_db.abs().total_cmp(&b.gain_margin_db.abs()));
    let pm =
        gain_crossings.iter().copied().min_by(|a, b| a.phase_margin_deg.abs().total_cmp(&b.phase_margin_deg.abs()));
    Ok(Margins {
        closed_loop_stable: stable,
        closed_loop_poles: cl.iter().map(|p| [p.re, p.im]).collect(),
        phase_crossings,
        gain_crossings,
        gm,
        pm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> Lti {
        Lti::from_tf(num, den, None).unwrap()
    }

    fn close(got: f64, want: f64, tol: f64, what: &str) {
        assert!((got - want).abs() <= tol * want.abs().max(1e-12), "{what}: {got} vs {want}");
    }

    #[test]
    fn python_control_and_matlab_cases() {
        // python-control test suite: g1 = 1/(s^3 + 2 s^2 + 3 s + 4): gm 2 at sqrt(3), no gain crossing.
        let m = margins(&tf(&[1.0], &[1.0, 2.0, 3.0, 4.0])).unwrap();
        close(m.gm.unwrap().gain_margin, 2.0, 1e-9, "g1 gm");
        close(m.gm.unwrap().omega_rad_s, 1.732051, 1e-6, "g1 wpc");
        assert!(m.pm.is_none());
        // g4 = (-0.01 s + 0.1)/(s^2 + 3 s + 2): gm 300 at 5.656854.
        let m = margins(&tf(&[-0.01, 0.1], &[1.0, 3.0, 2.0])).unwrap();
        close(m.gm.unwrap().gain_margin, 300.0, 1e-9, "g4 gm");
        close(m.gm.unwrap().omega_rad_s, 5.656854, 1e-6, "g4 wpc");
        // g5 = 15/((s+1)(s+2)(s+3)): gm 4 at 3.316625, pm 60.732136 at 1.490716.
        let m = margins(&tf(&[15.0], &[1.0, 6.0, 11.0, 6.0])).unwrap();
        close(m.gm.unwrap().gain_margin, 4.0, 1e-9, "g5 gm");
        close(m.gm.unwrap().omega_rad_s, 3.316625, 1e-6, "g5 wpc");
        close(m.pm.unwrap().phase_margin_deg, 60.732136, 1e-7, "g5 pm");
        close(m.pm.unwrap().omega_rad_s, 1.490716, 1e-6, "g5 wgc");
        // MATLAB allmargin documentation: 25/(s^3 + 10 s^2 + 10 s + 10).
        let m = margins(&tf(&[25.0], &[1.0, 10.0, 10.0, 10.0])).unwrap();
        close(m.gm.unwrap().gain_margin, 3.6, 1e-9, "g6 gm");
        close(m.gm.unwrap().omega_rad_s, 3.16227766, 1e-8, "g6 wpc");
        close(m.pm.unwrap().phase_margin_deg, 29.11036913, 1e-8, "g6 pm");
        close(m.pm.unwrap().omega_rad_s, 1.784435621, 1e-8, "g6 wgc");
        close(m.pm.unwrap().delay_margin_s, 0.2847240785, 1e-8, "g6 dm");
        assert!(m.closed_loop_stable);
        // ControlSystems.jl: 1/(s^2 + s), exact pm 51.827292373 at 0.786151377757.
        let m = margins(&tf(&[1.0], &[1.0, 1.0, 0.0])).unwrap();
        close(m.pm.unwrap().phase_margin_deg, 51.827292373, 1e-9, "g7 pm");
        close(m.pm.unwrap().omega_rad_s, 0.786151377757, 1e-10, "g7 wgc");
        assert!(m.gm.is_none());
        // ControlSystems.jl issue 961: 50/(5 s^3 + 10.25 s^2 + 6.25 s + 1): unstable closed loop.
        let m = margins(&tf(&[50.0], &[5.0, 10.25, 6.25, 1.0])).unwrap();
        close(m.gm.unwrap().gain_margin, 0.23625, 1e-9, "g8 gm");
        close(m.gm.unwrap().omega_rad_s, 1.11803398875, 1e-9, "g8 wpc");
        close(m.pm.unwrap().phase_margin_deg, -35.06198054, 1e-8, "g8 pm");
        close(m.pm.unwrap().omega_rad_s, 2.022472636, 1e-8, "g8 wgc");
        assert!(!m.closed_loop_stable);
    }

    #[test]
    fn unstable_open_loop_state_space_case() {
        // python-control g2: A = [[1, 4], [3, 2]], B = [1, -4]^T, C = [1, 0]: pm 147.074245 at 2.548313.
        let sys = Lti {
            a: nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 4.0, 3.0, 2.0]),
            b: nalgebra::DMatrix::from_row_slice(2, 1, &[1.0, -4.0]),
            c: nalgebra::DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            d: nalgebra::DMatrix::zeros(1, 1),
            dt: None,
            states: vec!["x1".into(), "x2".into()],
            inputs: vec!["u1".into()],
            outputs: vec!["y1".into()],
        };
        let m = margins(&sys).unwrap();
        close(m.pm.unwrap().phase_margin_deg, 147.074245, 1e-7, "g2 pm");
        close(m.pm.unwrap().omega_rad_s, 2.548313, 1e-6, "g2 wgc");
        assert!(m.gm.is_none());
    }

    #[test]
    fn low_frequency_crossing_of_an_unstable_vehicle() {
        // L = K (s + 1) / (s^2 - 1) with K = 2: L(0) = -2 (real, negative): a crossing at omega = 0
        // with gain margin 0.5 (gain may fall by half before the unstable pole wins).
        let m = margins(&tf(&[2.0, 2.0], &[1.0, 0.0, -1.0])).unwrap();
        let zero = m.phase_crossings.iter().find(|p| p.omega_rad_s == 0.0).expect("omega = 0 crossing");
        close(zero.gain_margin, 0.5, 1e-12, "low-frequency gm");
        assert!(m.closed_loop_stable);
    }
}
