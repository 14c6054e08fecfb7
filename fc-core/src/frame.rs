//! Framing of messages on a byte stream (UART, pipe): postcard payload, CRC, COBS, zero
//! delimiter.
//!
//! A frame is `COBS(payload || crc32_le(payload)) || 0x00`. Every message carries its own
//! sequence number where it needs one (`SensorFrame::sequence`, `ActuatorCommand::sequence`),
//! so the frame has none of its own (an earlier version had one that no receiver read). COBS (Cheshire &
//! Baker, IEEE/ACM Trans. Networking 7, 1999) removes every zero byte from the body, so the zero
//! delimiter marks frame ends unambiguously and a receiver that starts mid-stream, or after
//! garbage, resynchronises at the next zero. The CRC is CRC-32/ISO-HDLC (the IEEE 802.3
//! polynomial 0x04C11DB7, reflected, check value 0xCBF43926 for "123456789"). Nothing here
//! allocates or panics: buffers are caller-provided or fixed arrays, every index is checked.
//!
//! The CRC is the `crc` crate's and the COBS encoder the `cobs` crate's (the one postcard's COBS
//! flavor uses). The decoder is written here: `cobs` 0.3.0's `decode_in_place` leaves a panic
//! path in the firmware image, which its link-time proof refuses, and postcard's
//! `CobsAccumulator` decodes through it. Measured on the emulated M4F (docs/firmware.md): the
//! crates cost 95 instructions more per received frame and 55 per framed command than the
//! hand-written code did, and 196 B of flash.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Why a frame could not be produced or accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The output buffer is too small for the encoded frame.
    BufferTooSmall,
    /// The frame exceeded the decoder's capacity before its delimiter.
    Overflow,
    /// The COBS code bytes are inconsistent.
    BadCobs,
    /// Too short to hold a payload byte and a CRC.
    TooShort,
    /// The CRC does not match.
    BadCrc,
    /// The payload does not decode as the expected message.
    BadPayload,
}

/// CRC-32/ISO-HDLC from the `crc` crate (table-driven, built at compile time).
const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// CRC-32/ISO-HDLC of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    CRC32.checksum(data)
}

/// Largest message payload a frame carries.
pub const MAX_PAYLOAD: usize = 192;
/// Largest body before COBS: payload, CRC.
const MAX_BODY: usize = MAX_PAYLOAD + 4;
/// Largest encoded frame: COBS adds one byte per 254, plus the first code and the delimiter.
pub const MAX_FRAME: usize = MAX_BODY + MAX_BODY / 254 + 2;

/// COBS-encodes `input` into `out` (the `cobs` crate, postcard's); returns the encoded length
/// (no delimiter).
fn cobs_encode(input: &[u8], out: &mut [u8]) -> Result<usize, FrameError> {
    cobs::try_encode(input, out).map_err(|_| FrameError::BufferTooSmall)
}

/// COBS-decodes `buf[..len]` in place; returns the decoded length.
fn cobs_decode_in_place(buf: &mut [u8], len: usize) -> Result<usize, FrameError> {
    let (mut read, mut write) = (0, 0);
    while read < len {
        let code = *buf.get(read).ok_or(FrameError::BadCobs)?;
        if code == 0 {
            return Err(FrameError::BadCobs);
        }
        read = read.saturating_add(1);
        for _ in 1..code {
            let b = *buf.get(read).ok_or(FrameError::BadCobs)?;
            if read >= len || b == 0 {
                return Err(FrameError::BadCobs);
            }
            *buf.get_mut(write).ok_or(FrameError::BadCobs)? = b;
            read = read.saturating_add(1);
            write = write.saturating_add(1);
        }
        if code != 0xFF && read < len {
            *buf.get_mut(write).ok_or(FrameError::BadCobs)? = 0;
            write = write.saturating_add(1);
        }
    }
    Ok(write)
}

/// Encodes message `msg` into `out`, delimiter included; returns the number of bytes to send.
pub fn encode<T: Serialize>(msg: &T, out: &mut [u8]) -> Result<usize, FrameError> {
    let mut body = [0u8; MAX_BODY];
    let room = body.get_mut(..MAX_PAYLOAD).ok_or(FrameError::BufferTooSmall)?;
    let end = postcard::to_slice(msg, room).map_err(|_| FrameError::BufferTooSmall)?.len();
    let crc_end = end.saturating_add(4);
    let crc = crc32(body.get(..end).ok_or(FrameError::BufferTooSmall)?);
    // A fixed-size slot: no length to mismatch, so no panic path for the firmware's link to find.
    *body.get_mut(end..).and_then(<[u8]>::first_chunk_mut::<4>).ok_or(FrameError::BufferTooSmall)? = crc.to_le_bytes();
    let n = cobs_encode(body.get(..crc_end).ok_or(FrameError::BufferTooSmall)?, out)?;
    *out.get_mut(n).ok_or(FrameError::BufferTooSmall)? = 0;
    Ok(n.saturating_add(1))
}

/// A stream decoder: feed bytes, get frames. Bytes after an error are discarded up to the next
/// delimiter, which is where the stream resynchronises.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    overflowed: bool,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

/// A decoded frame: its payload bytes.
#[derive(Debug, PartialEq, Eq)]
pub struct Frame<'a> {
    pub payload: &'a [u8],
}

impl Frame<'_> {
    /// The payload as message `T`: all of it (a frame carries exactly one message, so a longer
    /// message never reads as a shorter one with bytes left over).
    pub fn message<T: DeserializeOwned>(&self) -> Result<T, FrameError> {
        match postcard::take_from_bytes(self.payload) {
            Ok((message, [])) => Ok(message),
            _ => Err(FrameError::BadPayload),
        }
    }
}

impl Decoder {
    pub const fn new() -> Self {
        Self { buf: [0; MAX_FRAME], len: 0, overflowed: false }
    }

    /// Takes one byte; at a delimiter returns the frame that ended (or why it was rejected).
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame<'_>, FrameError>> {
        if byte != 0 {
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len = self.len.saturating_add(1);
                }
                None => self.overflowed = true,
            }
            return None;
        }
        let (len, overflowed) = (self.len, self.overflowed);
        self.len = 0;
        self.overflowed = false;
        if len == 0 {
            // Back-to-back delimiters: an empty gap, not a frame.
            return None;
        }
        if overflowed {
            return Some(Err(FrameError::Overflow));
        }
        Some(self.finish(len))
    }

    fn finish(&mut self, len: usize) -> Result<Frame<'_>, FrameError> {
        let n = cobs_decode_in_place(&mut self.buf, len)?;
        if n < 5 {
            return Err(FrameError::TooShort);
        }
        let body = self.buf.get(..n).ok_or(FrameError::TooShort)?;
        let (data, crc_bytes) = body.split_at(n.saturating_sub(4));
        let crc = u32::from_le_bytes(crc_bytes.try_into().map_err(|_| FrameError::TooShort)?);
        if crc32(data) != crc {
            return Err(FrameError::BadCrc);
        }
        Ok(Frame { payload: data })
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::msg::{ActuatorCommand, SensorFrame};
    use std::vec::Vec;

    #[test]
    fn crc_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn cobs_round_trips_zeros_and_long_runs() {
        let mut input = [0u8; 600];
        for (i, b) in input.iter_mut().enumerate() {
            *b = if i % 7 == 0 { 0 } else { (i % 251) as u8 };
        }
        // A long run without zeros crosses the 254-byte block limit.
        for b in input[100..400].iter_mut() {
            *b = 9;
        }
        let mut enc = [0u8; 700];
        let n = cobs_encode(&input, &mut enc).unwrap();
        assert!(!enc[..n].contains(&0));
        let m = cobs_decode_in_place(&mut enc, n).unwrap();
        assert_eq!(&enc[..m], &input[..]);
    }

    fn frame_bytes(msg: &SensorFrame) -> ([u8; MAX_FRAME], usize) {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(msg, &mut out).unwrap();
        (out, n)
    }

    /// The sensor frame's own sequence number, of a decoded frame.
    fn sequence(f: Frame) -> u32 {
        f.message::<SensorFrame>().unwrap().sequence
    }

    fn sample() -> SensorFrame {
        SensorFrame {
            sequence: 7,
            time_us: 123_456,
            attitude: [1.0, 0.0, 0.01, -0.02],
            gyro_rad_s: [[0.1, -0.2, 0.3]; 4],
            accel_m_s2: [[0.5, -1.5]; 2],
            valid: 0b111,
        }
    }

    /// Every buffer shorter than the frame is refused, none written past; the exact length works.
    #[test]
    fn a_short_output_buffer_is_refused() {
        let (whole, n) = frame_bytes(&sample());
        for len in 0..n {
            let mut out = [0u8; MAX_FRAME];
            assert_eq!(encode(&sample(), &mut out[..len]), Err(FrameError::BufferTooSmall), "{len} bytes");
            assert!(out[len..].iter().all(|b| *b == 0), "{len} bytes: written past the buffer");
        }
        let mut out = [0u8; MAX_FRAME];
        assert_eq!(encode(&sample(), &mut out[..n]), Ok(n));
        assert_eq!(out[..n], whole[..n]);
    }

    #[test]
    fn messages_survive_the_stream() {
        let (bytes, n) = frame_bytes(&sample());
        let mut d = Decoder::new();
        let mut got = None;
        for &b in &bytes[..n] {
            if let Some(r) = d.push(b) {
                got = Some(r.unwrap().message::<SensorFrame>().unwrap());
            }
        }
        assert_eq!(got, Some(sample()));
        // Exactly one message: a command's bytes do not read as a shorter message.
        let (cmd_bytes, m) = {
            let mut out = [0u8; MAX_FRAME];
            let m = encode(&ActuatorCommand { sequence: 5, ..ActuatorCommand::default() }, &mut out).unwrap();
            (out, m)
        };
        let mut d = Decoder::new();
        let as_control =
            cmd_bytes[..m].iter().find_map(|&b| d.push(b).map(|r| r.unwrap().message::<crate::msg::Control>()));
        assert_eq!(as_control, Some(Err(FrameError::BadPayload)));
        // A command too.
        let cmd = ActuatorCommand {
            sequence: 9,
            time_us: 10_000,
            gimbal_rad: [[0.01, -0.02], [0.0, 0.0]],
            ..ActuatorCommand::default()
        };
        let mut out = [0u8; MAX_FRAME];
        let n = encode(&cmd, &mut out).unwrap();
        let mut d = Decoder::new();
        let decoded = out[..n].iter().find_map(|&b| d.push(b).map(|r| r.map(|f| f.message::<ActuatorCommand>())));
        assert_eq!(decoded, Some(Ok(Ok(cmd))));
    }

    #[test]
    fn corruption_is_caught_and_the_stream_resynchronises() {
        let (bytes, n) = frame_bytes(&sample());
        let mut d = Decoder::new();
        // Garbage without a delimiter, then a corrupted frame, then a good one.
        let mut results: Vec<Result<u32, FrameError>> = Vec::new();
        for b in [0x13u8, 0x55, 0xFF, 0x01] {
            assert!(d.push(b).is_none());
        }
        let mut corrupted = bytes;
        corrupted[10] ^= 0x40;
        for &b in corrupted[..n].iter().chain(&bytes[..n]) {
            if let Some(r) = d.push(b) {
                results.push(r.map(sequence));
            }
        }
        // The garbage merged with the corrupted frame (no delimiter between): one rejection,
        // then the good frame.
        assert_eq!(results.len(), 2);
        assert!(results[0].is_err());
        assert_eq!(results[1], Ok(7));
    }

    #[test]
    fn overlong_and_short_frames_are_rejected() {
        let mut d = Decoder::new();
        for _ in 0..MAX_FRAME + 10 {
            assert!(d.push(0x11).is_none());
        }
        assert_eq!(d.push(0).map(|r| r.map(sequence)), Some(Err(FrameError::Overflow)));
        // Recovered: a tiny frame is too short, an empty gap is nothing.
        for b in [0x03u8, 0x01, 0x02] {
            assert!(d.push(b).is_none());
        }
        assert_eq!(d.push(0).map(|r| r.map(sequence)), Some(Err(FrameError::TooShort)));
        assert!(d.push(0).is_none());
        let (bytes, n) = frame_bytes(&sample());
        let seq = bytes[..n].iter().find_map(|&b| d.push(b).map(|r| r.map(sequence)));
        assert_eq!(seq, Some(Ok(7)));
    }
}
