//! Arbitrary frames into the controller running a real table (the example's, when
//! `FC_FUZZ_TABLES` names one at build time, else a small built-in one), and ticks without a
//! frame where the fuzzer says: no panic, and every command finite, inside the gimbal limit and
//! within one rate-limit step of the one before, whatever the frames hold.
#![no_main]

use fc_core::filter::Coefficients;
use fc_core::msg::SensorFrame;
use fc_core::table::{Contents, Limits, PlaneGains, Point, ProgramPoint, Table, write};
use fc_core::tick::Controller;
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

/// Bytes of a frame: every field from raw bits, so NaN, infinities and extremes all occur.
const FRAME_BYTES: usize = 4 + 8 + 4 * 4 + 4 * 12 + 4 * 4 + 4;

fn table_bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        if let Some(path) = option_env!("FC_FUZZ_TABLES") {
            return std::fs::read(path).expect("FC_FUZZ_TABLES names a readable file");
        }
        let g = PlaneGains {
            a: [0.9, 0.01, -0.1, 0.95].into_iter().collect(),
            b: [0.0, 0.1].into_iter().collect(),
            c: [1.0, 0.0, 0.0, 1.0].into_iter().collect(),
            d: [0.0, 0.0],
            k: [2.0, 0.5].into_iter().collect(),
            l: [0.5, 0.0, 0.0, 0.5].into_iter().collect(),
            filters: [
                [Coefficients { b: [0.2, 0.4, 0.2], a: [-0.5, 0.3] }].into_iter().collect(),
                [Coefficients::IDENTITY].into_iter().collect(),
            ],
            y_ref: [0.0, 0.0],
            u_ref: 0.01,
        };
        // The first and last points blend both gyros, the middle one measures with gyro 0 alone.
        let points = [1.0f32, 50.0, 100.0].map(|t| Point {
            time_s: t,
            gyro_weights: if t == 50.0 { [1.0, 0.0, 0.0, 0.0] } else { [0.5, 0.5, 0.0, 0.0] },
            planes: [g.clone(), g.clone()],
        });
        let program =
            [ProgramPoint { time_s: 0.0, elevation_rad: 1.57 }, ProgramPoint { time_s: 100.0, elevation_rad: 0.5 }];
        let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 3 };
        let mut out = vec![0u8; 16 * 1024];
        let contents = Contents {
            vehicle: "fuzz",
            rate_hz: 100.0,
            valid_s: [0.0, 100.0],
            gyros: 0b11,
            limits,
            program: &program,
            points: &points,
        };
        let n = write(&contents, &mut out).expect("the built-in table fits");
        out.truncate(n);
        out
    })
}

/// Frame k of the run from its bytes. When the lowest bit of the first byte is clear, sequence
/// and time follow on from the previous frame (10 ms), so that the fuzzer reaches the control
/// path and not only the validation. When the second-lowest bit is set the tick has no frame.
fn frame(k: u32, bytes: &[u8]) -> SensorFrame {
    let word = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
    let float = |i: usize| f32::from_bits(word(i));
    let mut f = SensorFrame {
        sequence: word(0),
        time_us: u64::from_le_bytes(bytes[4..12].try_into().unwrap()),
        ..SensorFrame::default()
    };
    let mut at = 12;
    for q in f.attitude.iter_mut() {
        *q = float(at);
        at += 4;
    }
    for w in f.gyro_rad_s.iter_mut().flatten() {
        *w = float(at);
        at += 4;
    }
    for a in f.accel_m_s2.iter_mut().flatten() {
        *a = float(at);
        at += 4;
    }
    f.valid = word(at);
    if bytes[0] & 1 == 0 {
        f.sequence = k;
        f.time_us = u64::from(k) * 10_000;
    }
    f
}

fuzz_target!(|data: &[u8]| {
    let table = Table::load(table_bytes()).expect("the fuzzed table loads");
    let limit = table.limits.gimbal_rad;
    let step = table.limits.gimbal_rate_rad_s / table.header.rate_hz * 1.0001;
    let mut controller = Controller::new(table).expect("the fuzzed table runs");
    let mut last = [[0.0f32; 2]; fc_core::msg::MAX_ENGINES];
    for (k, chunk) in (0u32..).zip(data.chunks_exact(FRAME_BYTES)) {
        let command = if chunk[0] & 2 != 0 { controller.missed() } else { controller.tick(&frame(k, chunk)) };
        for (g, before) in command.gimbal_rad.iter().flatten().zip(last.iter().flatten()) {
            assert!(g.is_finite() && g.abs() <= limit, "command {g} rad (limit {limit})");
            assert!((g - before).abs() <= step, "command {before} -> {g} rad, more than a rate-limit step");
        }
        last = command.gimbal_rad;
    }
});
