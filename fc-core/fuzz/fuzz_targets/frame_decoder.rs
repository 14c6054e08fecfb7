//! Arbitrary bytes into the stream decoder: no panic, and every sensor frame it accepts
//! re-encodes to a frame that decodes to the same frame, field for field (NaN payloads compared
//! by their bits).
#![no_main]

use fc_core::frame::{Decoder, MAX_FRAME, encode};
use fc_core::msg::{ActuatorCommand, SensorFrame};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut decoder = Decoder::new();
    for &b in data {
        let Some(Ok(frame)) = decoder.push(b) else { continue };
        let _ = frame.message::<ActuatorCommand>();
        let Ok(sensor) = frame.message::<SensorFrame>() else { continue };
        let mut out = [0u8; MAX_FRAME];
        let n = encode(&sensor, &mut out).expect("a decoded frame re-encodes");
        let mut again = Decoder::new();
        let (&last, body) = out[..n].split_last().expect("a frame is not empty");
        assert!(body.iter().all(|&b| again.push(b).is_none()), "a frame ends only at its delimiter");
        let round = again.push(last).expect("one frame").expect("valid");
        let back: SensorFrame = round.message().expect("decodes");
        let bits = |f: &SensorFrame| postcard::to_allocvec(f).expect("encodes");
        assert_eq!(bits(&back), bits(&sensor), "the frame survives a round trip");
    }
});
