//! A flight's envelope: the peak of each judged quantity in every second of flight time (attitude
//! error, angle of attack where q > 1 kPa, q-alpha, gimbal angle, the bending moment at each of
//! the vehicle file's stations), sampled at every controller tick after lift-off.
//!
//! A campaign's envelope plots are the percentiles of these peaks across its runs against flight
//! time. The run's own peaks (`Summary`) stay the exact ones: some are taken every plant step,
//! finer than a tick.

/// The width of a bin, s.
pub const BIN_S: f64 = 1.0;

/// The quantities of every envelope, before the bending moments.
pub const FIXED: [&str; 4] = ["attitude_error_deg", "alpha_deg", "q_alpha_pa_rad", "gimbal_deg"];

/// Per-second peaks of one flight.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Envelope {
    /// `FIXED`, then `bending_moment_n_m_at_<station>m` per station.
    pub names: Vec<String>,
    /// `peaks[bin][quantity]`: the largest value in `[bin, bin + 1) * BIN_S` (0 before lift-off).
    pub peaks: Vec<Vec<f64>>,
}

impl Envelope {
    /// An empty envelope with the bending moments at `stations_m`.
    pub fn new(stations_m: &[f64]) -> Self {
        let names = FIXED
            .iter()
            .map(|n| (*n).to_owned())
            .chain(stations_m.iter().map(|s| format!("bending_moment_n_m_at_{s}m")))
            .collect();
        Self { names, peaks: Vec::new() }
    }

    /// Takes the values of one tick at flight time `t_s`, in the order of `names`.
    pub fn record(&mut self, t_s: f64, values: impl Iterator<Item = f64>) {
        let bin = (t_s / BIN_S).floor().max(0.0) as usize;
        while self.peaks.len() <= bin {
            self.peaks.push(vec![0.0; self.names.len()]);
        }
        for (peak, v) in self.peaks[bin].iter_mut().zip(values) {
            *peak = peak.max(v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_bin_keeps_its_largest_value() {
        let mut e = Envelope::new(&[17.0]);
        assert_eq!(e.names.last().map(String::as_str), Some("bending_moment_n_m_at_17m"));
        e.record(0.2, [1.0, 2.0, 3.0, 4.0, 5.0].into_iter());
        e.record(0.9, [0.5, 2.5, 3.0, 1.0, 6.0].into_iter());
        e.record(2.0, [7.0, 0.0, 0.0, 0.0, 0.0].into_iter());
        assert_eq!(e.peaks, vec![vec![1.0, 2.5, 3.0, 4.0, 6.0], vec![0.0; 5], vec![7.0, 0.0, 0.0, 0.0, 0.0]]);
    }
}
