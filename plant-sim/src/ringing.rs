//! Ringing modes: a flexible mode whose oscillation the loop sustains, found in the flight's own
//! time history.
//!
//! A lightly damped mode forced by turbulence and sensor noise oscillates all the time; what
//! tells a sustained (or growing) oscillation from a forced one is its damping, not its
//! amplitude. Each bending coordinate's rate is band-passed around the mode's current frequency
//! (a second-order band-pass of damping 0.15, much faster than any mode it watches) and cut into
//! windows of `WINDOW_S`; in each the random decrement technique (Cole, *On-line failure detection
//! and damping measurement of aerospace structures by random decrement signatures*, NASA CR-2205,
//! 1973) averages the segments that start where the signal crosses half its standard deviation
//! upwards: the average is the mode's free decay, and the slope of its log peaks over
//! `SIGNATURE_HALF_CYCLES` half cycles (after the first two) is `pi zeta` (on a long record of a
//! simulated forced mode it reads 10-20 % low, far above the ringing floor). A mode rings when its
//! damping in flight stays below `RINGING_FRACTION` of its structural damping over
//! `RINGING_WINDOWS` consecutive windows: one low window is the estimator's scatter, a run of them
//! is the loop holding the mode up. What a window can tell is set by the mode's decay times in it
//! (`zeta omega T`), so each mode's windows are as long as `WINDOW_DECAY_TIMES` of them, and never
//! shorter than `WINDOW_S`. A 10 s window, the length of every mode's until 2026-12-25, holds 1.6
//! decay times of Kestrel-2's mode 1 (2.4 Hz, damping 0.0103): a forced mode's estimates scatter
//! by 1.3-1.5 times the damping there and a quarter fall below the floor, so three in a row
//! happened about once in 30-60 runs of windows (the campaign's false mode-1 calls,
//! docs/montecarlo.md). At 4.5 decay times, a 7 Hz mode's 10 s, they scatter by 0.7-0.85 times and
//! 6-8 % fall below; mode 1's windows are now 29 s, and every mode is called on the same evidence.
//! A mode that diverges within three windows fails the flight on its other limits (modal
//! amplitude, bending moments, attitude) unnamed. A call is weighed against the flight's own
//! linear loop where one is made (`gen`'s `diagnosis`).
//! Over one window a forced mode of low damping looks sustained (its envelope changes over
//! `1 / (zeta omega)`, longer than a window for mode 1), so each run of windows is also
//! weighed: the bending moment its amplitude carries, as a share of a station's allowable
//! ([`MomentShare`]), which the flight's limits compare with their ringing floor. Written by
//! hand: no crate does random decrement.

use serde::Serialize;

use crate::loads::cut_stride;

/// Shortest estimation window, s.
pub const WINDOW_S: f64 = 10.0;
/// Structural decay times (`zeta omega T`) an estimation window holds, where that is longer than
/// `WINDOW_S`: a 7 Hz mode's 10 s at damping 0.0103.
pub const WINDOW_DECAY_TIMES: f64 = 4.5;
/// Consecutive windows below the floor that make a ringing mode.
pub const RINGING_WINDOWS: usize = 3;
/// The floor, as a fraction of the mode's structural damping.
pub const RINGING_FRACTION: f64 = 0.25;
/// Damping ratio of the band-pass that isolates a mode.
pub const BAND_DAMPING: f64 = 0.15;
/// Half cycles of the signature fitted, after the first two (the band-pass's own transient).
const SIGNATURE_HALF_CYCLES: usize = 10;
/// Fewest triggered segments for an estimate.
const MIN_SEGMENTS: usize = 10;

/// One window's estimate of one mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowEstimate {
    pub from_s: f64,
    pub length_s: f64,
    pub freq_hz: f64,
    /// Damping ratio in flight (random decrement), `None` with too few segments.
    pub damping: Option<f64>,
    pub structural_damping: f64,
    /// The band-passed modal coordinate's amplitude as a sinusoid's (`sqrt 2` times its rms).
    pub amplitude: f64,
    /// The bending moment that amplitude carries, as a share of a station's allowable.
    pub moment: Option<MomentShare>,
}

/// The bending moment a mode's oscillation carries at the station where it weighs most against
/// the allowable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MomentShare {
    /// The oscillation's moment amplitude over the allowable.
    pub fraction: f64,
    pub station_m: f64,
}

/// A mode that rang: where, at what frequency, how little damped.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ringing {
    pub plane: &'static str,
    /// 1-based bending mode.
    pub mode: usize,
    pub from_s: f64,
    pub to_s: f64,
    pub freq_hz: f64,
    /// The largest damping estimated over the run of windows, and the structural damping.
    pub damping: f64,
    pub structural_damping: f64,
    /// The largest window amplitude of the run (modal coordinate).
    pub amplitude: f64,
    /// The largest share of an allowable bending moment over the run, `None` without allowables.
    pub moment: Option<MomentShare>,
}

impl std::fmt::Display for Ringing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "bending mode {} ({}) rings at {:.1} Hz from {:.0} to {:.0} s (damping in flight at most {:.4}, structural {:.4}; amplitude {:.3}",
            self.mode,
            self.plane,
            self.freq_hz,
            self.from_s,
            self.to_s,
            self.damping,
            self.structural_damping,
            self.amplitude
        )?;
        match self.moment {
            Some(m) => write!(f, ", {:.1} % of the allowable moment at {} m)", 100.0 * m.fraction, m.station_m),
            None => write!(f, ")"),
        }
    }
}

impl Ringing {
    /// Whether the oscillation weighs enough to fail a flight: at least `floor` of a station's
    /// allowable, or any amplitude when no station has one.
    pub fn fails(&self, floor: f64) -> bool {
        self.moment.is_none_or(|m| m.fraction >= floor)
    }
}

/// A second-order band-pass (bilinear, unit gain at its centre), retuned per window.
#[derive(Debug, Clone, Copy, Default)]
struct BandPass {
    b0: f64,
    a1: f64,
    a2: f64,
    x: [f64; 2],
    y: [f64; 2],
}

impl BandPass {
    fn tune(&mut self, omega_rad_s: f64, dt_s: f64) {
        let w = omega_rad_s * dt_s;
        let alpha = w.sin() * BAND_DAMPING;
        self.b0 = alpha / (1.0 + alpha);
        self.a1 = -2.0 * w.cos() / (1.0 + alpha);
        self.a2 = (1.0 - alpha) / (1.0 + alpha);
    }

    fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * (x - self.x[1]) - self.a1 * self.y[0] - self.a2 * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// The damping ratio from the random decrement signature of `y` (a band-passed mode at
/// `freq_hz`, sampled every `dt_s`), or `None` with too few segments.
pub fn random_decrement_damping(y: &[f64], dt_s: f64, freq_hz: f64) -> Option<f64> {
    let half = 0.5 / (freq_hz * dt_s);
    let len = ((SIGNATURE_HALF_CYCLES + 3) as f64 * half).ceil() as usize;
    if y.len() <= len + 1 || !half.is_finite() {
        return None;
    }
    let sigma = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
    let level = 0.5 * sigma;
    let mut signature = vec![0.0; len];
    let mut segments = 0;
    for i in 1..y.len() - len {
        if y[i - 1] < level && y[i] >= level {
            signature.iter_mut().zip(&y[i..i + len]).for_each(|(s, v)| *s += v);
            segments += 1;
        }
    }
    if segments < MIN_SEGMENTS || sigma == 0.0 {
        return None;
    }
    // Peak of each half cycle, then a least-squares line through their logarithms.
    let peaks: Vec<(f64, f64)> = (2..2 + SIGNATURE_HALF_CYCLES)
        .map(|c| {
            let (a, b) = ((c as f64 * half) as usize, (((c + 1) as f64 * half) as usize + 1).min(len));
            let peak = signature[a..b].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            (c as f64, peak.max(f64::MIN_POSITIVE).ln())
        })
        .collect();
    let n = peaks.len() as f64;
    let (mx, my) = (peaks.iter().map(|p| p.0).sum::<f64>() / n, peaks.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = peaks.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / peaks.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    Some(-slope / std::f64::consts::PI)
}

/// The runs of low-damped windows of one mode that make it a ringing mode.
pub fn ringing_runs(plane: &'static str, mode: usize, windows: &[WindowEstimate]) -> Vec<Ringing> {
    let low = |w: &WindowEstimate| w.damping.is_some_and(|z| z < RINGING_FRACTION * w.structural_damping);
    let mut out = Vec::new();
    let mut i = 0;
    while i < windows.len() {
        let run = windows[i..].iter().take_while(|w| low(w)).count();
        if run >= RINGING_WINDOWS {
            let ws = &windows[i..i + run];
            out.push(Ringing {
                plane,
                mode,
                from_s: ws[0].from_s,
                to_s: ws[run - 1].from_s + ws[run - 1].length_s,
                freq_hz: ws.iter().map(|w| w.freq_hz).sum::<f64>() / run as f64,
                damping: ws.iter().filter_map(|w| w.damping).fold(f64::NEG_INFINITY, f64::max),
                structural_damping: ws.iter().map(|w| w.structural_damping).sum::<f64>() / run as f64,
                amplitude: ws.iter().map(|w| w.amplitude).fold(0.0, f64::max),
                moment: ws.iter().filter_map(|w| w.moment).max_by(|a, b| a.fraction.total_cmp(&b.fraction)),
            });
        }
        i += run.max(1);
    }
    out
}

/// The estimation window of a mode at `omega_rad_s` with structural damping `zeta`, s: long enough
/// to hold `WINDOW_DECAY_TIMES` of its decay times, at least `WINDOW_S`.
pub fn window_s(omega_rad_s: f64, zeta: f64) -> f64 {
    let decaying = WINDOW_DECAY_TIMES / (zeta * omega_rad_s);
    if decaying.is_finite() { decaying.max(WINDOW_S) } else { WINDOW_S }
}

/// Mode `m`'s bending moment per unit modal amplitude over the allowable, at the station where
/// it is largest (`cuts` as `Sample::cuts`, one allowable per cut): in free vibration a cut's
/// moment is the forward part's modal inertia times the modal acceleration, `omega^2 eta`
/// (`loads`).
fn moment_per_amplitude(
    allowables_n_m: &[Option<f64>],
    modes: usize,
    m: usize,
    omega_rad_s: f64,
    cuts: &[f64],
) -> Option<MomentShare> {
    cuts.chunks_exact(cut_stride(modes))
        .zip(allowables_n_m)
        .filter_map(|(cut, allowable)| {
            allowable.map(|a| MomentShare { fraction: omega_rad_s.powi(2) * cut[3 + m].abs() / a, station_m: cut[0] })
        })
        .max_by(|a, b| a.fraction.total_cmp(&b.fraction))
}

/// One mode's open estimation window: what was fixed at its start, and its band-passed samples.
#[derive(Debug, Clone)]
struct Window {
    from_s: f64,
    length_s: f64,
    freq_hz: f64,
    structural_damping: f64,
    /// The bending moment per unit modal amplitude over the allowable, at the station where that
    /// is largest (`None` without allowables).
    moment_per_amplitude: Option<MomentShare>,
    samples: Vec<f64>,
}

/// The flight's watch over its bending coordinates: fed the modal rates every sample, it keeps
/// one window per mode and its estimates.
#[derive(Debug, Clone)]
pub struct Monitor {
    dt_s: f64,
    /// Per plane and mode: the band-pass, the open window, the closed windows' estimates.
    filters: Vec<BandPass>,
    windows: Vec<Option<Window>>,
    pub estimates: Vec<Vec<WindowEstimate>>,
    /// Per bending-moment cut (`Sample::cuts`), its allowable, N m.
    allowables_n_m: Vec<Option<f64>>,
    modes: usize,
}

impl Monitor {
    /// A monitor of `modes` bending modes per plane, fed every `dt_s`, weighing an oscillation's
    /// moment against `allowables_n_m` (one per bending-moment cut).
    pub fn new(modes: usize, dt_s: f64, allowables_n_m: Vec<Option<f64>>) -> Self {
        let n = 2 * modes;
        Self {
            dt_s,
            filters: vec![BandPass::default(); n],
            windows: vec![None; n],
            estimates: vec![Vec::new(); n],
            allowables_n_m,
            modes,
        }
    }

    /// One sample at `t_s`: each plane's modal rates, the modes' frequencies and damping now, and
    /// the bending-moment cuts' inertia sums (`Sample::cuts`).
    pub fn record(&mut self, t_s: f64, eta_dot: [&[f64]; 2], omega_rad_s: &[f64], damping: &[f64], cuts: &[f64]) {
        for k in 0..self.windows.len() {
            let m = k % self.modes;
            if self.windows[k].as_ref().is_some_and(|w| t_s >= w.from_s + w.length_s) {
                self.close_window(k);
            }
            // The first sample, and the first after a window closed, opens one.
            let (filter, allowables) = (&mut self.filters[k], &self.allowables_n_m);
            let window = self.windows[k].get_or_insert_with(|| {
                filter.tune(omega_rad_s[m], self.dt_s);
                Window {
                    from_s: t_s,
                    length_s: window_s(omega_rad_s[m], damping[m]),
                    freq_hz: omega_rad_s[m] / std::f64::consts::TAU,
                    structural_damping: damping[m],
                    moment_per_amplitude: moment_per_amplitude(allowables, self.modes, m, omega_rad_s[m], cuts),
                    samples: Vec::new(),
                }
            });
            window.samples.push(filter.step(eta_dot[k / self.modes][m]));
        }
    }

    /// Closes mode `k`'s window into its estimate.
    fn close_window(&mut self, k: usize) {
        let Some(w) = self.windows[k].take() else { return };
        // A window shorter than half its length (the flight's last) says too little.
        if (w.samples.len() as f64) * self.dt_s < 0.5 * w.length_s {
            return;
        }
        // The band-pass has unit gain at the mode: its rate over omega is the coordinate.
        let rms = (w.samples.iter().map(|v| v * v).sum::<f64>() / w.samples.len() as f64).sqrt();
        let amplitude = std::f64::consts::SQRT_2 * rms / (std::f64::consts::TAU * w.freq_hz);
        self.estimates[k].push(WindowEstimate {
            from_s: w.from_s,
            length_s: w.length_s,
            freq_hz: w.freq_hz,
            damping: random_decrement_damping(&w.samples, self.dt_s, w.freq_hz),
            structural_damping: w.structural_damping,
            amplitude,
            moment: w.moment_per_amplitude.map(|m| MomentShare { fraction: amplitude * m.fraction, ..m }),
        });
    }

    /// Closes the last windows and returns every ringing mode.
    pub fn finish(&mut self) -> Vec<Ringing> {
        (0..self.windows.len()).for_each(|k| self.close_window(k));
        (0..self.estimates.len())
            .flat_map(|k| {
                let plane = if k < self.modes { "pitch" } else { "yaw" };
                ringing_runs(plane, k % self.modes + 1, &self.estimates[k])
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// A single-degree-of-freedom oscillator at `f` Hz with damping `zeta`, driven by white
    /// noise, integrated exactly per step (velocity samples).
    fn forced_oscillator(f: f64, zeta: f64, seconds: f64, dt: f64, seed: u64) -> Vec<f64> {
        let w = std::f64::consts::TAU * f;
        let (mut x, mut v) = (0.0, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..(seconds / dt) as usize)
            .map(|_| {
                let force: f64 = StandardNormal.sample(&mut rng);
                // Semi-implicit Euler: its per-step decay is the continuous one to first order.
                v += (force - 2.0 * zeta * w * v - w * w * x) * dt;
                x += v * dt;
                v
            })
            .collect()
    }

    fn band_passed(y: &[f64], f: f64, dt: f64) -> Vec<f64> {
        let mut bp = BandPass::default();
        bp.tune(std::f64::consts::TAU * f, dt);
        y.iter().map(|&v| bp.step(v)).collect()
    }

    #[test]
    fn random_decrement_recovers_the_damping_of_a_forced_mode() {
        // 400 s of a 7 Hz mode at damping 0.01 and 0.005: the estimate reads 10-20 % low (measured
        // 0.81-0.90 of the true damping over seeds), far above the ringing floor of a quarter.
        let dt = 1e-3;
        for (zeta, seed) in [(0.01, 1), (0.005, 2)] {
            let y = band_passed(&forced_oscillator(7.0, zeta, 400.0, dt, seed), 7.0, dt);
            let z = random_decrement_damping(&y[2000..], dt, 7.0).unwrap();
            assert!((0.7..1.1).contains(&(z / zeta)), "zeta {zeta}: estimated {z}");
        }
    }

    #[test]
    fn a_window_scatters_by_its_decay_times() {
        // The estimator's scatter over one window, 300 windows of one forced record per case:
        // Kestrel-2's mode 1 (2.4 Hz, structural damping 0.0103) and a mode 2 (7 Hz, the same
        // damping). A 10 s window holds zeta omega T decay times: 1.6 at mode 1, 4.5 at 7 Hz, and
        // a damping is not told within a factor of two from fewer than several. Measured over
        // three seeds: mode 1's estimates scatter by 1.3-1.5 times the damping and 25-31 % fall
        // below the ringing floor; at 7 Hz by 0.7-0.85 times, and 6-8 % below the floor. Mode 1's
        // own window (`window_s`, 29 s: 4.5 decay times) scatters as the 7 Hz mode's 10 s does:
        // 0.63-0.79 times, 6-8 % below.
        let (dt, zeta) = (2e-3, 0.0103);
        let own = window_s(std::f64::consts::TAU * 2.4, zeta);
        for (f, window, scatter, below) in [
            (2.4, WINDOW_S, 1.1..1.8, 0.18..0.4),
            (7.0, WINDOW_S, 0.5..1.0, 0.03..0.12),
            (2.4, own, 0.5..1.0, 0.03..0.12),
        ] {
            let y = band_passed(&forced_oscillator(f, zeta, 300.0 * window + 20.0, dt, 7), f, dt);
            let per_window = (window / dt) as usize;
            let z: Vec<f64> = (0..300)
                .filter_map(|k| {
                    let from = (20.0 / dt) as usize + k * per_window;
                    random_decrement_damping(&y[from..from + per_window], dt, f)
                })
                .collect();
            let n = z.len() as f64;
            let mean = z.iter().sum::<f64>() / n;
            let sd = (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
            let low = z.iter().filter(|&&v| v < RINGING_FRACTION * zeta).count() as f64 / n;
            assert!(
                scatter.contains(&(sd / zeta)) && below.contains(&low),
                "{f} Hz, {window} s: sd {sd}, {low} below the floor"
            );
        }
    }

    /// `y` (one mode's rate at `f` Hz, structural damping `zeta`) watched by a monitor.
    fn watch(y: &[f64], f: f64, zeta: f64, dt: f64) -> Monitor {
        let omega = [std::f64::consts::TAU * f];
        let mut m = Monitor::new(1, dt, Vec::new());
        for (i, v) in y.iter().enumerate() {
            m.record(i as f64 * dt, [&[*v], &[0.0]], &omega, &[zeta], &[]);
        }
        m
    }

    /// A limit cycle: a sine of the forced response's largest rate over it.
    fn with_limit_cycle(forced: &[f64], f: f64, dt: f64) -> Vec<f64> {
        let scale = forced.iter().map(|v| v.abs()).fold(0.0, f64::max);
        forced.iter().enumerate().map(|(i, v)| v + scale * (std::f64::consts::TAU * f * i as f64 * dt).sin()).collect()
    }

    #[test]
    fn a_sustained_oscillation_rings_and_a_damped_one_does_not() {
        // A limit cycle (a sine of constant amplitude plus the forced response) against the
        // forced mode alone, watched window by window with the structural damping 0.01: at 6 Hz
        // (12 s windows) over 60 s, and at Kestrel-2's mode 1 (2.4 Hz, 30 s windows) over 150 s.
        let dt = 2e-3;
        for (f, seconds) in [(6.0, 60.0), (2.4, 150.0)] {
            let forced = forced_oscillator(f, 0.01, seconds, dt, 3);
            assert!(watch(&forced, f, 0.01, dt).finish().is_empty(), "{f} Hz");
            let rang = watch(&with_limit_cycle(&forced, f, dt), f, 0.01, dt).finish();
            assert_eq!(rang.len(), 1, "{rang:?}");
            assert_eq!((rang[0].plane, rang[0].mode), ("pitch", 1));
            assert!((rang[0].freq_hz - f).abs() < 1e-9 && rang[0].damping < 0.0025, "{rang:?}");
            let window = window_s(std::f64::consts::TAU * f, 0.01);
            assert!(rang[0].to_s - rang[0].from_s >= RINGING_WINDOWS as f64 * window, "{rang:?}");
        }
    }

    #[test]
    fn a_forced_mode_one_is_not_called_on_few_decay_times() {
        // Forty 150 s flights of a forced mode 1 (2.4 Hz, damping 0.0103): three low 10 s windows
        // in a row, the rule before mode 1's windows held its decay times, happen several times
        // over the 600 windows (measured 7; the campaign's false mode-1 calls); the monitor, on
        // 29 s windows, calls none.
        let (dt, f, zeta) = (2e-3, 2.4, 0.0103);
        let mut three_in_a_row = 0;
        for seed in 0..40 {
            let forced = forced_oscillator(f, zeta, 150.0, dt, 100 + seed);
            let y = band_passed(&forced, f, dt);
            let low: Vec<bool> = y
                .chunks_exact((WINDOW_S / dt) as usize)
                .map(|w| random_decrement_damping(w, dt, f).is_some_and(|z| z < RINGING_FRACTION * zeta))
                .collect();
            three_in_a_row += low.windows(RINGING_WINDOWS).filter(|w| w.iter().all(|&l| l)).count();
            assert!(watch(&forced, f, zeta, dt).finish().is_empty(), "seed {seed}");
        }
        assert!(three_in_a_row >= 2, "{three_in_a_row} runs of three low windows");
    }

    #[test]
    fn a_ringing_mode_is_weighed_by_the_bending_moment_it_carries() {
        // A pure 4 Hz cycle of modal amplitude 0.2 (its rate sampled), one mode, two cuts: the
        // first with modal inertia 1000 kg m per unit coordinate and allowable 1e6 N m, the
        // second without an allowable. In free vibration the cut carries omega^2 * 1000 * 0.2.
        let (dt, f, amplitude) = (2e-3, 4.0, 0.2);
        let omega = std::f64::consts::TAU * f;
        let cuts = [17.0, 0.0, 0.0, 1000.0, 26.0, 0.0, 0.0, 5000.0];
        let mut m = Monitor::new(1, dt, vec![Some(1e6), None]);
        for i in 0..(60.0 / dt) as usize {
            let t = i as f64 * dt;
            let rate = amplitude * omega * (omega * t).cos();
            m.record(t, [&[rate], &[0.0]], &[omega], &[0.01], &cuts);
        }
        let rang = m.finish();
        assert_eq!(rang.len(), 1, "{rang:?}");
        let expected = omega * omega * 1000.0 * amplitude / 1e6;
        let share = rang[0].moment.unwrap();
        // The band-pass's start-up transient in the first window is the only departure.
        assert!((rang[0].amplitude / amplitude - 1.0).abs() < 0.01, "{rang:?}");
        assert!((share.fraction / expected - 1.0).abs() < 0.01 && share.station_m == 17.0, "{share:?} vs {expected}");
        assert!(rang[0].fails(0.5 * expected) && !rang[0].fails(2.0 * expected));
        // Without an allowable anywhere every ringing mode fails.
        assert!(Ringing { moment: None, ..rang[0].clone() }.fails(1.0));
    }
}
