//! Faults on the link, for tests: drop, duplicate, reorder or corrupt a message with given
//! probabilities, from a seeded stream, so a faulty run repeats exactly.
//!
//! The bridge passes every message it forwards (frames in, commands out) through `Injector::pass`,
//! which returns what the link delivers now: nothing (dropped, or held back to be reordered),
//! the message, the message twice, a corrupted copy (one bit flipped: its CRC fails), or the
//! message followed by the one held back before it.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Probability of each fault per message.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    pub drop: f64,
    pub duplicate: f64,
    pub reorder: f64,
    pub corrupt: f64,
}

impl std::str::FromStr for Faults {
    type Err = String;

    /// `drop:P,duplicate:P,reorder:P,corrupt:P`, any subset, each P in [0, 1].
    fn from_str(s: &str) -> Result<Self, String> {
        let mut faults = Faults::default();
        for item in s.split(',').filter(|i| !i.is_empty()) {
            let (name, p) = item.split_once(':').ok_or_else(|| format!("{item:?}: expected NAME:PROBABILITY"))?;
            let p: f64 = p.parse().map_err(|_| format!("{item:?}: {p:?} is not a number"))?;
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{item:?}: the probability must lie in [0, 1]"));
            }
            let slot = match name {
                "drop" => &mut faults.drop,
                "duplicate" => &mut faults.duplicate,
                "reorder" => &mut faults.reorder,
                "corrupt" => &mut faults.corrupt,
                _ => return Err(format!("{item:?}: the faults are drop, duplicate, reorder, corrupt")),
            };
            *slot = p;
        }
        if faults.drop + faults.duplicate + faults.reorder + faults.corrupt > 1.0 {
            return Err(format!("{s:?}: the probabilities add up to more than 1"));
        }
        Ok(faults)
    }
}

/// How many faults of each kind were injected.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Injected {
    pub dropped: u64,
    pub duplicated: u64,
    pub reordered: u64,
    pub corrupted: u64,
}

/// A seeded fault injector on one direction of the link.
pub struct Injector {
    faults: Faults,
    rng: ChaCha8Rng,
    held: Option<Vec<u8>>,
    pub injected: Injected,
}

impl Injector {
    pub fn new(faults: Faults, seed: u64) -> Self {
        Self { faults, rng: ChaCha8Rng::seed_from_u64(seed), held: None, injected: Injected::default() }
    }

    /// What the link delivers now when `message` enters it.
    pub fn pass(&mut self, message: Vec<u8>) -> Vec<Vec<u8>> {
        if self.faults == Faults::default() {
            return vec![message];
        }
        let f = self.faults;
        let x: f64 = self.rng.random();
        let mut out = Vec::with_capacity(2);
        if x < f.drop {
            self.injected.dropped += 1;
        } else if x < f.drop + f.duplicate {
            self.injected.duplicated += 1;
            out.push(message.clone());
            out.push(message);
        } else if x < f.drop + f.duplicate + f.reorder && self.held.is_none() {
            self.injected.reordered += 1;
            self.held = Some(message);
            return out;
        } else if x < f.drop + f.duplicate + f.reorder + f.corrupt {
            self.injected.corrupted += 1;
            let mut m = message;
            // Flip one bit of the body (not the delimiter): the CRC or the COBS code fails.
            let at = self.rng.random_range(0..m.len().saturating_sub(1).max(1));
            if let Some(b) = m.get_mut(at) {
                *b ^= 1 << self.rng.random_range(0..8);
                if *b == 0 {
                    *b = 0x55;
                }
            }
            out.push(m);
        } else {
            out.push(message);
        }
        // A message held back is delivered after the next one that passes.
        if !out.is_empty()
            && let Some(h) = self.held.take()
        {
            out.push(h);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fault_list_parses_and_refuses_nonsense() {
        let f: Faults = "drop:0.1,corrupt:0.05".parse().unwrap();
        assert_eq!(f, Faults { drop: 0.1, corrupt: 0.05, ..Faults::default() });
        assert!("drop:2".parse::<Faults>().is_err());
        assert!("lose:0.1".parse::<Faults>().is_err());
        assert!("drop:0.6,duplicate:0.6".parse::<Faults>().is_err());
    }

    /// Over many messages each fault occurs at its rate, and what is delivered matches what was
    /// injected: one fewer per drop, one more per duplicate, a reordered one late.
    #[test]
    fn faults_occur_at_their_rates_and_are_accounted() {
        let faults = Faults { drop: 0.05, duplicate: 0.05, reorder: 0.05, corrupt: 0.05 };
        let mut inj = Injector::new(faults, 7);
        let n = 20_000u64;
        let mut delivered = 0u64;
        let mut corrupted = 0u64;
        let m = vec![1, 2, 3, 4, 0];
        for _ in 0..n {
            for d in inj.pass(m.clone()) {
                delivered += 1;
                corrupted += u64::from(d != m);
            }
        }
        let k = inj.injected;
        // Binomial(20000, 0.05): sd 31; 5 sd either side.
        for count in [k.dropped, k.duplicated, k.corrupted] {
            assert!((845..=1155).contains(&count), "{k:?}");
        }
        // A reorder is only possible with nothing held back, so its rate is a little lower.
        assert!((750..=1155).contains(&k.reordered), "{k:?}");
        assert_eq!(delivered, n - k.dropped + k.duplicated - u64::from(inj.held.is_some()));
        assert_eq!(corrupted, k.corrupted);
    }
}
