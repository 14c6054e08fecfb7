//! The command digest: a fingerprint of every actuator command of a run, in order.
//!
//! FNV-1a (64 bit) over each command's postcard bytes. It is not a cryptographic hash; it is
//! what two runs of the same frames through the same tables (host and flight processor, two
//! transports, two seeds) compare to prove their commands bit-identical, and it costs a few
//! instructions per byte on a Cortex-M.

use crate::msg::ActuatorCommand;

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0100_0000_01b3;

/// Largest postcard encoding of an `ActuatorCommand` (varints at their widest).
const MAX_COMMAND_BYTES: usize = 64;

/// The running digest of a command sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandDigest(u64);

impl Default for CommandDigest {
    fn default() -> Self {
        Self(FNV_OFFSET)
    }
}

impl CommandDigest {
    /// Folds in one command's bytes.
    pub fn push(&mut self, command: &ActuatorCommand) {
        let mut buf = [0u8; MAX_COMMAND_BYTES];
        // A command always fits (the size is fixed by its fields); an encoding error would leave
        // the digest unchanged, which a comparison then reports.
        if let Ok(bytes) = postcard::to_slice(command, &mut buf) {
            for &b in bytes.iter() {
                self.0 = (self.0 ^ u64::from(b)).wrapping_mul(FNV_PRIME);
            }
        }
    }

    pub const fn value(self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FNV-1a's published test vector: "a" hashes to 0xaf63dc4c8601ec8c.
    #[test]
    fn fnv1a_of_one_byte_is_the_published_value() {
        let d = (FNV_OFFSET ^ u64::from(b'a')).wrapping_mul(FNV_PRIME);
        assert_eq!(d, 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn the_digest_sees_every_bit_and_the_order() {
        let a = ActuatorCommand { sequence: 1, ..ActuatorCommand::default() };
        let mut b = a;
        b.gimbal_rad[0][1] = f32::from_bits(1);
        let digest = |cmds: &[ActuatorCommand]| {
            let mut d = CommandDigest::default();
            cmds.iter().for_each(|c| d.push(c));
            d.value()
        };
        assert_ne!(digest(&[a]), digest(&[b]));
        assert_ne!(digest(&[a, b]), digest(&[b, a]));
        assert_eq!(digest(&[a, b]), digest(&[a, b]));
    }
}
