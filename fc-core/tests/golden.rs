//! The table format held by a committed file: `golden/tables-v3.bin` was written by this build's
//! `table::write` from the contents below. The loader must read it back to exactly these values
//! and the writer must produce exactly its bytes: a change of the layout that forgets to change
//! `TABLE_FORMAT_VERSION` or `SCHEMA` fails here, not in flight. Regenerate only with a version
//! change: `FC_WRITE_GOLDEN=1 cargo test -p fc-core --test golden`.

use fc_core::filter::Coefficients;
use fc_core::table::{Contents, Limits, PlaneGains, Point, ProgramPoint, Table, write};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/tables-v3.bin");

/// Two states, one section, two points (the first blending two gyros), three program entries;
/// every value distinct.
fn points() -> Vec<Point> {
    let plane = |s: f32| PlaneGains {
        a: [0.9, 0.01, -0.02, 0.95].map(|v| v * s).into_iter().collect(),
        b: [0.001, 0.002].map(|v| v * s).into_iter().collect(),
        c: [1.0, 0.0, 0.0, 1.0].map(|v| v * s).into_iter().collect(),
        d: [0.0, 1e-5 * s],
        k: [2.5, 0.8].map(|v| v * s).into_iter().collect(),
        l: [0.3, 0.01, 0.02, 0.4].map(|v| v * s).into_iter().collect(),
        filters: [
            [Coefficients { b: [0.5, 0.2, 0.1], a: [-0.3, 0.1] }].into_iter().collect(),
            [Coefficients { b: [0.9, -0.4, 0.3], a: [-0.5, 0.2] }].into_iter().collect(),
        ],
        y_ref: [0.01 * s, -0.002 * s],
        u_ref: 0.003 * s,
    };
    vec![
        Point { time_s: 1.0, gyro_weights: [0.25, 0.0, 0.75, 0.0], planes: [plane(1.0), plane(-1.5)] },
        Point { time_s: 2.0, gyro_weights: [1.0, 0.0, 0.0, 0.0], planes: [plane(2.0), plane(0.5)] },
    ]
}

const PROGRAM: [ProgramPoint; 3] = [
    ProgramPoint { time_s: 0.0, elevation_rad: 1.5707964 },
    ProgramPoint { time_s: 1.5, elevation_rad: 1.5 },
    ProgramPoint { time_s: 3.0, elevation_rad: 1.25 },
];

fn written() -> Vec<u8> {
    let points = points();
    let contents = Contents {
        vehicle: "golden",
        rate_hz: 50.0,
        valid_s: [0.0, 3.0],
        gyros: 0b101,
        limits: Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.35, engines: 0b10 },
        program: &PROGRAM,
        points: &points,
    };
    let mut out = vec![0u8; 4096];
    let n = write(&contents, &mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn the_golden_tables_decode_to_their_values_and_the_writer_reproduces_them() {
    if std::env::var_os("FC_WRITE_GOLDEN").is_some() {
        std::fs::write(GOLDEN, written()).unwrap();
    }
    let golden = std::fs::read(GOLDEN).unwrap();
    let t = Table::load(&golden).unwrap();
    assert_eq!(t.header.version, fc_core::TABLE_FORMAT_VERSION);
    assert_eq!(
        (t.header.vehicle.as_str(), t.header.rate_hz, t.header.valid_s, t.header.gyros),
        ("golden", 50.0, [0.0, 3.0], 0b101)
    );
    assert_eq!(t.limits, Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.35, engines: 0b10 });
    assert_eq!((0..3).map(|i| t.program(i).unwrap()).collect::<Vec<_>>(), PROGRAM.to_vec());
    assert_eq!((0..2).map(|i| t.point(i).unwrap()).collect::<Vec<_>>(), points());
    assert_eq!(t.crc, u32::from_le_bytes(golden[golden.len() - 4..].try_into().unwrap()));
    assert_eq!(written(), golden, "the writer no longer produces the golden bytes");
}
