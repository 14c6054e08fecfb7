//! Human-readable tables of the toolbox results (the JSON carries the same numbers).

use super::ctrb::Report;
use super::margins::Margins;
use nalgebra::Complex;
use serde::Serialize;
use std::fmt::Write;

/// A root (pole or zero) with its frequency and damping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Root {
    pub re: f64,
    pub im: f64,
    pub freq_hz: f64,
    pub damping: f64,
}

/// Roots with frequency and damping (of the equivalent continuous root for a discrete model).
pub fn roots(values: &[Complex<f64>], dt: Option<f64>) -> Vec<Root> {
    values
        .iter()
        .map(|&z| {
            let s = match dt {
                None => z,
                Some(dt) => z.ln() / dt,
            };
            let wn = s.norm();
            Root {
                re: z.re,
                im: z.im,
                freq_hz: s.im.abs() / std::f64::consts::TAU,
                damping: if wn > 0.0 { -s.re / wn } else { 0.0 },
            }
        })
        .collect()
}

pub fn roots_table(title: &str, roots: &[Root]) -> String {
    let mut o = format!("{title} ({})\n", roots.len());
    let _ = writeln!(o, "  {:>16} {:>16} {:>12} {:>10}", "real", "imag", "freq_Hz", "damping");
    for r in roots {
        let _ = writeln!(o, "  {:>16.8e} {:>16.8e} {:>12.6} {:>10.6}", r.re, r.im, r.freq_hz, r.damping);
    }
    o
}

pub fn margins_table(m: &Margins) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "closed loop: {}", if m.closed_loop_stable { "STABLE" } else { "UNSTABLE" });
    let unstable: Vec<String> = m
        .closed_loop_poles
        .iter()
        .filter(|p| if m.closed_loop_stable { false } else { p[0] >= 0.0 || (p[0] * p[0] + p[1] * p[1]) >= 1.0 })
        .map(|p| format!("{:.6} {:+.6}j", p[0], p[1]))
        .collect();
    if !unstable.is_empty() {
        let _ = writeln!(o, "  poles that fail: {}", unstable.join(", "));
    }
    let _ = writeln!(o, "phase crossings (gain margins), {}", m.phase_crossings.len());
    for p in &m.phase_crossings {
        let _ = writeln!(
            o,
            "  omega {:>14.8} rad/s   GM {:>12.6} ({:>9.3} dB)",
            p.omega_rad_s, p.gain_margin, p.gain_margin_db
        );
    }
    let _ = writeln!(o, "gain crossings (phase margins), {}", m.gain_crossings.len());
    for g in &m.gain_crossings {
        let _ = writeln!(
            o,
            "  omega {:>14.8} rad/s   PM {:>10.4} deg   delay margin {:>10.6} s",
            g.omega_rad_s, g.phase_margin_deg, g.delay_margin_s
        );
    }
    let gm = m.gm.map_or("none".into(), |g| format!("{:.3} dB at {:.6} rad/s", g.gain_margin_db, g.omega_rad_s));
    let pm = m.pm.map_or("none".into(), |p| format!("{:.3} deg at {:.6} rad/s", p.phase_margin_deg, p.omega_rad_s));
    let _ = writeln!(o, "smallest: GM {gm}, PM {pm}");
    o
}

pub fn ctrb_table(r: &Report) -> String {
    let mut o = format!("{}: {} (channels {})\n", r.kind, r.verdict.to_uppercase(), r.channels.join(", "));
    let _ = writeln!(
        o,
        "  tolerances: PBH < {:e} -> none, modal < {:e} -> weak; Kalman matrix rank {} of {}",
        r.tolerances.uncontrollable, r.tolerances.weak, r.kalman_rank, r.order
    );
    let _ = writeln!(
        o,
        "  {:>14} {:>14} {:>10} {:>9} {:>11} {:>11} {:>11}  verdict",
        "real", "imag", "freq_Hz", "damping", "PBH", "modal", "gramian"
    );
    for m in &r.modes {
        let g = m.gramian.map_or("-".to_string(), |g| format!("{g:.3e}"));
        let _ = writeln!(
            o,
            "  {:>14.6e} {:>14.6e} {:>10.5} {:>9.5} {:>11.3e} {:>11.3e} {:>11}  {}",
            m.eigenvalue[0], m.eigenvalue[1], m.freq_hz, m.damping, m.pbh, m.modal, g, m.verdict
        );
    }
    o
}
