//! The controller tables: the gain schedule `gen design` writes and the tick runs, and their
//! loader.
//!
//! A table file is `[header length: u16 LE][header][payload][CRC-32 LE]`, header and payload
//! postcard. The CRC covers every byte before it, header included (the controller rate in the
//! header sets the tick's period and rate limits), and is the tables' identity: what a controller
//! reports in its hello and its telemetry. The header carries the magic, the format version, a
//! hash of the schema below, the vehicle name, the dimensions, the flight times the tables are
//! valid for, the rate gyros the controller uses and the payload's length. The payload holds, in
//! order, the limits, the attitude program and the schedule points, each a fixed-size record.
//! The loader checks everything before anything is used: length, CRC, magic, version, schema
//! hash, dimensions against this build's capacities, ranges, then decodes every record once and
//! checks that every number is finite, the times increase and the program covers the valid
//! times. It keeps only the header, the limits and where the records start; program entries and
//! points are read in place from the bytes (which stay in flash on the target), so no
//! table-sized structure is ever built in RAM.

use crate::filter::Coefficients;
use crate::frame::crc32;
use crate::msg::{MAX_ENGINES, MAX_GYROS};
use crate::view::{Layout, PointView, floats};
use serde::{Deserialize, Serialize};

/// The first four bytes of the header.
pub const MAGIC: [u8; 4] = *b"LVCT";
/// Largest design model (states per plane).
pub const MAX_STATES: usize = 16;
/// Measurements per plane: attitude and rate.
pub const MEASUREMENTS: usize = 2;
/// Lateral planes: pitch and yaw.
pub const PLANES: usize = 2;
/// Largest biquad cascade per channel.
pub const MAX_SECTIONS: usize = 4;
/// Largest number of schedule points.
pub const MAX_POINTS: usize = 64;
/// Largest number of attitude program entries.
pub const MAX_PROGRAM: usize = 600;
/// Longest vehicle name.
pub const MAX_NAME: usize = 32;

/// The layout every field of this module follows; its hash is in the header, so that a table
/// written for another layout is refused even when its version number was not bumped.
pub const SCHEMA: &str = "header{magic[4],version:u16,schema_hash:u32,vehicle:str32,points:u16,states:u8,\
sections:u8,program:u16,rate_hz:f32,valid_s[2]:f32,gyros:u8,payload_len:u32};limits{gimbal_rad:f32,\
gimbal_rate_rad_s:f32,engines:u8};program[]{time_s:f32,elevation_rad:f32};point[]{time_s:f32,gyro_weights[4]:f32,plane[2]{a[n*n],\
b[n],c[2n],d[2],k[n],l[2n],filters[2][]{b[3],a[2]},y_ref[2],u_ref}};crc32";

/// FNV-1a, 32 bit. Evaluated at compile time only: an index out of range is a build error.
#[allow(clippy::indexing_slicing)]
const fn fnv1a(s: &str) -> u32 {
    let bytes = s.as_bytes();
    let mut h: u32 = 0x811c_9dc5;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u32;
        h = h.wrapping_mul(0x0100_0193);
        i = i.saturating_add(1);
    }
    h
}

/// Hash of `SCHEMA`.
pub const SCHEMA_HASH: u32 = fnv1a(SCHEMA);

/// Why a table is refused; `code()` is the number the firmware reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableError {
    /// Shorter than its header or its declared payload.
    Truncated,
    BadMagic,
    /// Written for another format version.
    BadVersion,
    /// Written for another layout.
    BadSchema,
    /// A dimension exceeds this build's capacity, or is zero.
    OverCapacity,
    BadCrc,
    /// The bytes do not decode as the schema says.
    Malformed,
    /// A gain, coefficient or time is NaN or infinite.
    NotFinite,
    /// Schedule or program times do not increase.
    NotIncreasing,
    /// The output buffer is too small (writing).
    BufferTooSmall,
    /// A gimbal or gimbal-rate limit is not positive, or beyond any gimballed engine's
    /// (`MAX_GIMBAL_RAD`, `MAX_GIMBAL_RATE_RAD_S`).
    BadLimits,
    /// The engine mask commands no engine, or one beyond `MAX_ENGINES`.
    BadEngines,
    /// The controller rate lies outside 1 Hz to 10 kHz.
    BadRate,
    /// A filter section has a pole on or outside the unit circle.
    UnstableFilter,
    /// The valid flight times are not an increasing pair.
    BadRange,
    /// The attitude program does not cover the valid flight times.
    ProgramShort,
    /// The gyro mask names no gyro, or one beyond `msg::MAX_GYROS`.
    BadGyros,
    /// A point's gyro blend weighs a gyro outside the mask, a weight lies outside [0, 1], or
    /// the weights do not add up to 1 (within `BLEND_SUM_TOLERANCE`).
    BadBlend,
}

/// Largest gimbal limit a table may carry, rad (28.6 deg: beyond any gimballed engine).
pub const MAX_GIMBAL_RAD: f32 = 0.5;
/// Largest gimbal-rate limit, rad/s (172 deg/s).
pub const MAX_GIMBAL_RATE_RAD_S: f32 = 3.0;
/// The engine bits a table may set: one per engine a command carries (evaluated at compile time,
/// where an overflow is a build error).
#[allow(clippy::arithmetic_side_effects)]
const ENGINE_BITS: u8 = ((1u16 << MAX_ENGINES) - 1) as u8;

/// How far a point's gyro weights may add up away from 1: a blend passes the rigid body rate
/// with unit gain (f32 rounding of weights that add up to 1 in f64 stays far below this).
pub const BLEND_SUM_TOLERANCE: f32 = 1e-4;

/// The blend of a table whose design measures with the preferred gyro alone.
pub const FIRST_GYRO: [f32; MAX_GYROS] = [1.0, 0.0, 0.0, 0.0];

/// The controller rates a table may run at, Hz.
pub const RATE_RANGE_HZ: (f32, f32) = (1.0, 10_000.0);

impl TableError {
    /// Every error, in the order of their codes.
    pub const ALL: [Self; 18] = [
        Self::Truncated,
        Self::BadMagic,
        Self::BadVersion,
        Self::BadSchema,
        Self::OverCapacity,
        Self::BadCrc,
        Self::Malformed,
        Self::NotFinite,
        Self::NotIncreasing,
        Self::BufferTooSmall,
        Self::BadLimits,
        Self::BadEngines,
        Self::BadRate,
        Self::UnstableFilter,
        Self::BadRange,
        Self::ProgramShort,
        Self::BadGyros,
        Self::BadBlend,
    ];

    /// The error with this code (what a flight processor reports over its link).
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.iter().copied().find(|e| e.code() == code)
    }

    pub const fn code(self) -> u8 {
        match self {
            Self::Truncated => 1,
            Self::BadMagic => 2,
            Self::BadVersion => 3,
            Self::BadSchema => 4,
            Self::OverCapacity => 5,
            Self::BadCrc => 6,
            Self::Malformed => 7,
            Self::NotFinite => 8,
            Self::NotIncreasing => 9,
            Self::BufferTooSmall => 10,
            Self::BadLimits => 11,
            Self::BadEngines => 12,
            Self::BadRate => 13,
            Self::UnstableFilter => 14,
            Self::BadRange => 15,
            Self::ProgramShort => 16,
            Self::BadGyros => 17,
            Self::BadBlend => 18,
        }
    }
}

/// The header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub magic: [u8; 4],
    pub version: u16,
    pub schema_hash: u32,
    pub vehicle: heapless::String<MAX_NAME>,
    pub points: u16,
    /// Design-model states per plane.
    pub states: u8,
    /// Biquads per channel.
    pub sections: u8,
    pub program: u16,
    pub rate_hz: f32,
    /// The flight times the tables are valid for, s (what their designer verified): outside,
    /// the controller reports `OUT_OF_SCHEDULE` and flies its safe command.
    pub valid_s: [f32; 2],
    /// The rate gyros of the sensor frame the controller uses: bit i is the frame's gyro i, in
    /// order of preference (the lowest is the one the design model measures with).
    pub gyros: u8,
    pub payload_len: u32,
}

/// Actuator limits, the same for every engine commanded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub gimbal_rad: f32,
    pub gimbal_rate_rad_s: f32,
    /// Bit e set: engine e is commanded (the engines that burn over the schedule).
    pub engines: u8,
}

/// One entry of the attitude program: the body axis's elevation above the launch horizontal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProgramPoint {
    pub time_s: f32,
    pub elevation_rad: f32,
}

/// One plane's controller at one point (row-major matrices of the actual dimension n).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PlaneGains {
    /// Discrete design model, n x n.
    pub a: heapless::Vec<f32, { MAX_STATES * MAX_STATES }>,
    /// n x 1.
    pub b: heapless::Vec<f32, MAX_STATES>,
    /// 2 x n.
    pub c: heapless::Vec<f32, { MEASUREMENTS * MAX_STATES }>,
    /// 2 x 1.
    pub d: [f32; MEASUREMENTS],
    /// LQR gain, 1 x n.
    pub k: heapless::Vec<f32, MAX_STATES>,
    /// Kalman predictor gain, n x 2.
    pub l: heapless::Vec<f32, { MEASUREMENTS * MAX_STATES }>,
    /// Biquads of the attitude and the rate channel.
    pub filters: [heapless::Vec<Coefficients, MAX_SECTIONS>; MEASUREMENTS],
    /// Measurements (attitude error, rate) and command on the reference flight.
    pub y_ref: [f32; MEASUREMENTS],
    pub u_ref: f32,
}

/// One schedule point: both planes.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub time_s: f32,
    /// The rate measurement of both planes is `sum_i w_i * gyro_i` over the frame's gyros: a
    /// blend of gyros at stations where a bending mode's slopes cancel, or `FIRST_GYRO`. Each
    /// weight in [0, 1], the weights adding up to 1, none outside the header's `gyros`.
    pub gyro_weights: [f32; MAX_GYROS],
    pub planes: [PlaneGains; PLANES],
}

/// A loaded, fully validated table over its bytes.
#[derive(Debug, Clone)]
pub struct Table<'a> {
    pub header: Header,
    pub limits: Limits,
    /// The CRC-32 of the whole file: the tables' identity.
    pub crc: u32,
    payload: &'a [u8],
    layout: Layout,
    /// Where the program's records and the points' records start in the payload.
    program_at: usize,
    points_at: usize,
}

/// Bytes of a program record (two `f32`).
const PROGRAM_BYTES: usize = 8;

/// What a table file holds, for `write`.
#[derive(Debug, Clone, Copy)]
pub struct Contents<'r> {
    pub vehicle: &'r str,
    pub rate_hz: f32,
    pub valid_s: [f32; 2],
    pub gyros: u8,
    pub limits: Limits,
    pub program: &'r [ProgramPoint],
    pub points: &'r [Point],
}

/// Decodes one record at `offset`; returns it and the next offset.
fn take<'de, T: Deserialize<'de>>(payload: &'de [u8], offset: usize) -> Result<(T, usize), TableError> {
    let bytes = payload.get(offset..).ok_or(TableError::Truncated)?;
    let (value, rest) = postcard::take_from_bytes::<T>(bytes).map_err(|_| TableError::Malformed)?;
    Ok((value, payload.len().saturating_sub(rest.len())))
}

fn offset(o: usize) -> Result<u32, TableError> {
    u32::try_from(o).map_err(|_| TableError::OverCapacity)
}

/// The CRC stored in the last four bytes of `bytes`, and the bytes it covers.
fn split_crc(bytes: &[u8]) -> Result<(&[u8], u32), TableError> {
    let body = bytes.len().checked_sub(4).ok_or(TableError::Truncated)?;
    let (covered, stored) = bytes.split_at_checked(body).ok_or(TableError::Truncated)?;
    let stored: [u8; 4] = stored.try_into().map_err(|_| TableError::Truncated)?;
    Ok((covered, u32::from_le_bytes(stored)))
}

impl<'a> Table<'a> {
    /// Validates `bytes` completely; a table that fails any check is not returned.
    pub fn load(bytes: &'a [u8]) -> Result<Self, TableError> {
        let len_bytes: [u8; 2] = bytes.get(..2).and_then(|b| b.try_into().ok()).ok_or(TableError::Truncated)?;
        let header_len = usize::from(u16::from_le_bytes(len_bytes));
        let header_bytes = bytes.get(2..2 + header_len).ok_or(TableError::Truncated)?;
        let header: Header = postcard::from_bytes(header_bytes).map_err(|_| TableError::Malformed)?;
        let payload_len = usize::try_from(header.payload_len).map_err(|_| TableError::OverCapacity)?;
        let payload_at = header_len.saturating_add(2);
        let file_len = payload_at.saturating_add(payload_len).saturating_add(4);
        let (covered, crc) = split_crc(bytes.get(..file_len).ok_or(TableError::Truncated)?)?;
        if crc32(covered) != crc {
            return Err(TableError::BadCrc);
        }
        if header.magic != MAGIC {
            return Err(TableError::BadMagic);
        }
        if header.version != crate::TABLE_FORMAT_VERSION {
            return Err(TableError::BadVersion);
        }
        if header.schema_hash != SCHEMA_HASH {
            return Err(TableError::BadSchema);
        }
        let (n, s, p, m) = (
            usize::from(header.states),
            usize::from(header.sections),
            usize::from(header.points),
            usize::from(header.program),
        );
        if n == 0 || n > MAX_STATES || s > MAX_SECTIONS || p == 0 || p > MAX_POINTS || m == 0 || m > MAX_PROGRAM {
            return Err(TableError::OverCapacity);
        }
        if !header.rate_hz.is_finite() {
            return Err(TableError::NotFinite);
        }
        if !(RATE_RANGE_HZ.0..=RATE_RANGE_HZ.1).contains(&header.rate_hz) {
            return Err(TableError::BadRate);
        }
        if !header.valid_s.iter().all(|t| t.is_finite()) {
            return Err(TableError::NotFinite);
        }
        let [valid_from, valid_to] = header.valid_s;
        if valid_from >= valid_to {
            return Err(TableError::BadRange);
        }
        if header.gyros == 0 || u32::from(header.gyros) >> crate::msg::MAX_GYROS != 0 {
            return Err(TableError::BadGyros);
        }
        let payload = covered.get(payload_at..).ok_or(TableError::Truncated)?;
        let (limits, mut at): (Limits, usize) = take(payload, 0)?;
        if !(limits.gimbal_rad.is_finite() && limits.gimbal_rate_rad_s.is_finite()) {
            return Err(TableError::NotFinite);
        }
        let in_range = |x: f32, max: f32| x > 0.0 && x <= max;
        if !(in_range(limits.gimbal_rad, MAX_GIMBAL_RAD) && in_range(limits.gimbal_rate_rad_s, MAX_GIMBAL_RATE_RAD_S)) {
            return Err(TableError::BadLimits);
        }
        if limits.engines == 0 || limits.engines & !ENGINE_BITS != 0 {
            return Err(TableError::BadEngines);
        }
        let program_at = at;
        let mut last = f32::NEG_INFINITY;
        for _ in 0..m {
            let (q, next): (ProgramPoint, usize) = take(payload, at)?;
            if next.saturating_sub(at) != PROGRAM_BYTES {
                return Err(TableError::Malformed);
            }
            if !(q.time_s.is_finite() && q.elevation_rad.is_finite()) {
                return Err(TableError::NotFinite);
            }
            if q.time_s <= last {
                return Err(TableError::NotIncreasing);
            }
            if last == f32::NEG_INFINITY && q.time_s > valid_from {
                return Err(TableError::ProgramShort);
            }
            last = q.time_s;
            at = next;
        }
        if last < valid_to {
            return Err(TableError::ProgramShort);
        }
        let header_gyros = header.gyros;
        let table = Self { header, limits, crc, payload, layout: Layout::new(n, s), program_at, points_at: at };
        last = f32::NEG_INFINITY;
        // The points are checked in place, as the tick reads them (`view::PointView::check`).
        let end = at.saturating_add(p.saturating_mul(table.layout.point_bytes()));
        if end != payload.len() {
            return Err(if end > payload.len() { TableError::Truncated } else { TableError::Malformed });
        }
        for i in 0..p {
            let point = table.point_view(i)?;
            point.check()?;
            point.check_blend(header_gyros)?;
            if point.time_s() <= last {
                return Err(TableError::NotIncreasing);
            }
            last = point.time_s();
        }
        Ok(table)
    }

    /// The record of `size` bytes at index i of `count` records starting at `start`.
    fn record(&self, start: usize, size: usize, i: usize, count: u16) -> Result<&'a [u8], TableError> {
        if i >= usize::from(count) {
            return Err(TableError::OverCapacity);
        }
        let at = start.saturating_add(i.saturating_mul(size));
        self.payload.get(at..at.saturating_add(size)).ok_or(TableError::Truncated)
    }

    /// Schedule point i (decoded from the validated bytes).
    pub fn point(&self, i: usize) -> Result<Point, TableError> {
        let bytes = self.record(self.points_at, self.layout.point_bytes(), i, self.header.points)?;
        postcard::from_bytes(bytes).map_err(|_| TableError::Malformed)
    }

    /// Schedule point i, read in place.
    pub(crate) fn point_view(&self, i: usize) -> Result<PointView<'a>, TableError> {
        let bytes = self.record(self.points_at, self.layout.point_bytes(), i, self.header.points)?;
        Ok(PointView::new(bytes, self.layout))
    }

    /// Attitude program entry i, read in place.
    pub fn program(&self, i: usize) -> Result<ProgramPoint, TableError> {
        let bytes = self.record(self.program_at, PROGRAM_BYTES, i, self.header.program)?;
        let mut values = floats(bytes);
        let (Some(time_s), Some(elevation_rad)) = (values.next(), values.next()) else {
            return Err(TableError::Truncated);
        };
        Ok(ProgramPoint { time_s, elevation_rad })
    }

    pub fn points(&self) -> usize {
        usize::from(self.header.points)
    }

    pub fn program_len(&self) -> usize {
        usize::from(self.header.program)
    }

    /// The hello of a controller flying these tables (`msg::Control::Hello`): their identity
    /// (the file's CRC) and format version, and the process that says it (0 on a flight
    /// processor).
    pub fn hello(&self, process_id: u32) -> crate::msg::Control {
        crate::msg::Control::Hello { tables_crc: self.crc, format_version: self.header.version, process_id }
    }
}

/// Writes a table into `out`; returns its length. The header's dimensions and lengths and the
/// file's CRC are filled in here from the records. `out` needs the file's length plus up to 112
/// bytes of working room (the payload is written behind the largest header, then moved).
pub fn write(contents: &Contents, out: &mut [u8]) -> Result<usize, TableError> {
    let Contents { vehicle, rate_hz, valid_s, gyros, limits, program, points } = *contents;
    let first = points.first().ok_or(TableError::OverCapacity)?;
    let mut name = heapless::String::new();
    for ch in vehicle.chars() {
        if name.push(ch).is_err() {
            break;
        }
    }
    let mut header = Header {
        magic: MAGIC,
        version: crate::TABLE_FORMAT_VERSION,
        schema_hash: SCHEMA_HASH,
        vehicle: name,
        points: u16::try_from(points.len()).map_err(|_| TableError::OverCapacity)?,
        states: u8::try_from(first.planes[0].b.len()).map_err(|_| TableError::OverCapacity)?,
        sections: u8::try_from(first.planes[0].filters[0].len()).map_err(|_| TableError::OverCapacity)?,
        program: u16::try_from(program.len()).map_err(|_| TableError::OverCapacity)?,
        rate_hz,
        valid_s,
        gyros,
        payload_len: 0,
    };
    // The payload goes after the largest possible header, then moves up behind the real one.
    const HEADER_ROOM: usize = 112;
    let body = out.get_mut(HEADER_ROOM..).ok_or(TableError::BufferTooSmall)?;
    let mut len = postcard::to_slice(&limits, body).map_err(|_| TableError::BufferTooSmall)?.len();
    for q in program {
        let rest = body.get_mut(len..).ok_or(TableError::BufferTooSmall)?;
        len = len.saturating_add(postcard::to_slice(q, rest).map_err(|_| TableError::BufferTooSmall)?.len());
    }
    for p in points {
        let rest = body.get_mut(len..).ok_or(TableError::BufferTooSmall)?;
        len = len.saturating_add(postcard::to_slice(p, rest).map_err(|_| TableError::BufferTooSmall)?.len());
    }
    header.payload_len = offset(len)?;
    let mut head = [0u8; HEADER_ROOM];
    let header_len = postcard::to_slice(&header, &mut head).map_err(|_| TableError::BufferTooSmall)?.len();
    // The payload moves down behind the header; both ranges lie inside `out` (the payload was
    // written there, and the header is shorter than its room), checked so copy_within cannot panic.
    let payload_at = header_len.saturating_add(2);
    let payload_end = HEADER_ROOM.saturating_add(len);
    let file_len = payload_at.saturating_add(len).saturating_add(4);
    if payload_at > HEADER_ROOM || payload_end > out.len() || file_len > out.len() {
        return Err(TableError::BufferTooSmall);
    }
    out.copy_within(HEADER_ROOM..payload_end, payload_at);
    let prefix = u16::try_from(header_len).map_err(|_| TableError::OverCapacity)?.to_le_bytes();
    out.get_mut(..2).ok_or(TableError::BufferTooSmall)?.copy_from_slice(&prefix);
    let head = head.get(..header_len).ok_or(TableError::BufferTooSmall)?;
    out.get_mut(2..payload_at).ok_or(TableError::BufferTooSmall)?.copy_from_slice(head);
    let crc_at = file_len.saturating_sub(4);
    let crc = crc32(out.get(..crc_at).ok_or(TableError::BufferTooSmall)?);
    out.get_mut(crc_at..file_len).ok_or(TableError::BufferTooSmall)?.copy_from_slice(&crc.to_le_bytes());
    Ok(file_len)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::view::floats;
    use std::vec;
    use std::vec::Vec;

    /// Writes a table valid over its program's times, measuring with gyro 0.
    fn put(
        rate_hz: f32,
        limits: &Limits,
        program: &[ProgramPoint],
        points: &[Point],
        out: &mut [u8],
    ) -> Result<usize, TableError> {
        let valid_s = [program[0].time_s, program[program.len() - 1].time_s];
        write(&Contents { vehicle: "test vehicle", rate_hz, valid_s, gyros: 1, limits: *limits, program, points }, out)
    }

    /// A two-entry program from 0 to 1 s.
    const PROGRAM: [ProgramPoint; 2] =
        [ProgramPoint { time_s: 0.0, elevation_rad: 1.0 }, ProgramPoint { time_s: 1.0, elevation_rad: 1.0 }];

    fn fill<const N: usize>(len: usize, seed: f32, k: f32) -> heapless::Vec<f32, N> {
        (0..len).map(|i| seed + k * i as f32).collect()
    }

    fn gains(n: usize, seed: f32) -> PlaneGains {
        PlaneGains {
            a: fill(n * n, seed, 0.01),
            b: fill(n, seed, 0.02),
            c: fill(2 * n, seed, 0.03),
            d: [0.0, 1e-5],
            k: fill(n, seed, -0.5),
            l: fill(2 * n, seed, 0.04),
            filters: [
                vec![Coefficients::IDENTITY].into_iter().collect(),
                vec![Coefficients::IDENTITY].into_iter().collect(),
            ],
            y_ref: [0.001, -0.002],
            u_ref: 0.003,
        }
    }

    /// What `sample` writes: `points` points with n = 3 states, a program and limits.
    fn sample_contents(points: usize) -> (Vec<Point>, [ProgramPoint; 2], Limits) {
        let pts: Vec<Point> = (0..points)
            .map(|i| Point {
                time_s: i as f32 * 5.0,
                gyro_weights: FIRST_GYRO,
                planes: [gains(3, i as f32), gains(3, -(i as f32))],
            })
            .collect();
        let program =
            [ProgramPoint { time_s: 0.0, elevation_rad: 1.57 }, ProgramPoint { time_s: 1.0, elevation_rad: 1.5 }];
        assert_eq!(program[1].time_s, PROGRAM[1].time_s);
        (pts, program, Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 1 })
    }

    /// A valid table of `points` points with n = 3 states.
    fn sample(points: usize) -> Vec<u8> {
        let (pts, program, limits) = sample_contents(points);
        let mut out = vec![0u8; 16 * 1024];
        let n = put(100.0, &limits, &program, &pts, &mut out).unwrap();
        out.truncate(n);
        out
    }

    /// A table that does not fit the output is refused at every shorter length.
    #[test]
    fn a_short_output_buffer_is_refused() {
        let whole = sample(4);
        let (pts, program, limits) = sample_contents(4);
        for len in [0, 1, 112, whole.len() / 2, whole.len() - 1] {
            let mut out = vec![0u8; len];
            assert_eq!(put(100.0, &limits, &program, &pts, &mut out), Err(TableError::BufferTooSmall), "{len} bytes");
        }
        // While writing, the payload sits behind the largest header's room: the file's length
        // plus 112 bytes always suffice.
        let mut out = vec![0u8; whole.len() + 112];
        assert_eq!(put(100.0, &limits, &program, &pts, &mut out), Ok(whole.len()));
        assert_eq!(out[..whole.len()], whole[..]);
    }

    #[test]
    fn round_trip() {
        let bytes = sample(4);
        let t = Table::load(&bytes).unwrap();
        assert_eq!(t.header.vehicle.as_str(), "test vehicle");
        assert_eq!((t.points(), t.program_len(), t.header.states, t.header.sections), (4, 2, 3, 1));
        let p = t.point(2).unwrap();
        assert_eq!(p.time_s, 10.0);
        assert_eq!(p.planes[0], gains(3, 2.0));
        assert_eq!(p.planes[1], gains(3, -2.0));
        assert_eq!(t.program(1).unwrap().elevation_rad, 1.5);
        assert_eq!(t.limits.gimbal_rate_rad_s, 0.3);
        assert!(t.point(4).is_err());
    }

    /// The in-place view reads every number the decoder reads, at small dimensions and at ones
    /// whose lengths need two-byte varints (n = 13: 169 entries of A).
    #[test]
    fn views_read_what_the_decoder_reads() {
        for (n, s) in [(3, 1), (13, 2), (MAX_STATES, MAX_SECTIONS)] {
            // Distinct per section, and stable (the loader refuses poles outside the unit circle).
            let section = |k: f32| Coefficients { b: [k, k + 0.1, k + 0.2], a: [0.1 * k + 0.03, 0.01 * k + 0.04] };
            let mut g = gains(n, 0.5);
            g.filters = [(0..s).map(|q| section(q as f32)).collect(), (0..s).map(|q| section(-(q as f32))).collect()];
            let pts: Vec<Point> = (0..3)
                .map(|i| {
                    let mut h = g.clone();
                    h.u_ref = i as f32;
                    Point { time_s: i as f32, gyro_weights: FIRST_GYRO, planes: [g.clone(), h] }
                })
                .collect();
            let program = PROGRAM;
            let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 1 };
            let mut out = vec![0u8; 64 * 1024];
            let len = put(100.0, &limits, &program, &pts, &mut out).unwrap();
            let t = Table::load(&out[..len]).unwrap();
            for i in 0..t.points() {
                let (p, v) = (t.point(i).unwrap(), t.point_view(i).unwrap());
                assert_eq!(v.time_s(), p.time_s);
                for (pl, g) in p.planes.iter().enumerate() {
                    let w = v.plane(pl);
                    let all = |b: &[u8]| floats(b).collect::<Vec<f32>>();
                    let a: Vec<f32> = (0..n).flat_map(|r| all(w.a_row(r))).collect();
                    assert_eq!(a, g.a.to_vec());
                    assert_eq!(all(w.b()), g.b.to_vec());
                    let c: Vec<f32> = (0..MEASUREMENTS).flat_map(|r| all(w.c_row(r))).collect();
                    assert_eq!(c, g.c.to_vec());
                    assert_eq!(all(w.d()), g.d.to_vec());
                    assert_eq!(all(w.k()), g.k.to_vec());
                    let l: Vec<f32> = (0..n).flat_map(|r| all(w.l_row(r))).collect();
                    assert_eq!(l, g.l.to_vec());
                    for ch in 0..MEASUREMENTS {
                        for q in 0..s {
                            assert_eq!(w.section(ch, q), g.filters[ch][q]);
                        }
                    }
                    assert_eq!(all(w.y_ref()), g.y_ref.to_vec());
                    assert_eq!(w.u_ref(), g.u_ref);
                }
            }
        }
    }

    /// Rewrites the header through `edit`, payload unchanged, the file's CRC made to match.
    fn with_header(bytes: &[u8], edit: impl Fn(&mut Header)) -> Vec<u8> {
        let hl = usize::from(u16::from_le_bytes([bytes[0], bytes[1]]));
        let mut h: Header = postcard::from_bytes(&bytes[2..2 + hl]).unwrap();
        edit(&mut h);
        let head = postcard::to_allocvec(&h).unwrap();
        let mut out = (head.len() as u16).to_le_bytes().to_vec();
        out.extend_from_slice(&head);
        out.extend_from_slice(&bytes[2 + hl..bytes.len() - 4]);
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    #[test]
    fn every_defect_has_its_own_error() {
        let good = sample(3);
        assert_eq!(Table::load(&good[..good.len() - 1]).unwrap_err(), TableError::Truncated);
        assert_eq!(Table::load(&good[..1]).unwrap_err(), TableError::Truncated);
        // The CRC covers the payload and the header: a flipped bit in the controller rate is
        // refused like one in a gain.
        for at in [good.len() - 7, 2 + 4 + 2 + 4 + 13 + 2 + 1 + 1 + 2] {
            let mut flipped = good.clone();
            flipped[at] ^= 0x40;
            assert_eq!(Table::load(&flipped).unwrap_err(), TableError::BadCrc, "byte {at}");
        }
        assert_eq!(Table::load(&good).unwrap().crc, crc32(&good[..good.len() - 4]));
        assert_eq!(Table::load(&with_header(&good, |h| h.magic = *b"XXXX")).unwrap_err(), TableError::BadMagic);
        assert_eq!(Table::load(&with_header(&good, |h| h.version += 1)).unwrap_err(), TableError::BadVersion);
        assert_eq!(Table::load(&with_header(&good, |h| h.schema_hash ^= 1)).unwrap_err(), TableError::BadSchema);
        assert_eq!(
            Table::load(&with_header(&good, |h| h.states = MAX_STATES as u8 + 1)).unwrap_err(),
            TableError::OverCapacity
        );
        assert_eq!(Table::load(&with_header(&good, |h| h.states = 2)).unwrap_err(), TableError::Malformed);
        // A NaN gain, with a CRC that matches it: refused by the value check, not the CRC.
        let pts: Vec<Point> = (0..2)
            .map(|i| {
                let mut g = gains(3, 1.0);
                if i == 1 {
                    g.k[1] = f32::NAN;
                }
                Point { time_s: i as f32, gyro_weights: FIRST_GYRO, planes: [g.clone(), g] }
            })
            .collect();
        let program = PROGRAM;
        let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 1 };
        let mut out = vec![0u8; 8192];
        let n = put(100.0, &limits, &program, &pts, &mut out).unwrap();
        assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::NotFinite);
        let same_time =
            [0, 1].map(|_| Point { time_s: 0.0, gyro_weights: FIRST_GYRO, planes: [gains(3, 0.0), gains(3, 0.0)] });
        let n = put(100.0, &limits, &program, &same_time, &mut out).unwrap();
        assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::NotIncreasing);
        for limits in [
            Limits { gimbal_rad: 0.0, gimbal_rate_rad_s: 0.3, engines: 1 },
            Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: -0.3, engines: 1 },
            Limits { gimbal_rad: MAX_GIMBAL_RAD * 1.01, gimbal_rate_rad_s: 0.3, engines: 1 },
            Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: MAX_GIMBAL_RATE_RAD_S * 1.01, engines: 1 },
        ] {
            let n = put(100.0, &limits, &program, &pts[..1], &mut out).unwrap();
            assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::BadLimits);
        }
        // No engine commanded, or one beyond MAX_ENGINES (2: bits 0 and 1).
        for engines in [0, 0b100] {
            let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines };
            let n = put(100.0, &limits, &program, &pts[..1], &mut out).unwrap();
            assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::BadEngines, "engines {engines:#b}");
        }
        let limits = Limits { gimbal_rad: 0.1, gimbal_rate_rad_s: 0.3, engines: 0b11 };
        for rate_hz in [0.5, 20_000.0, 0.0, -100.0] {
            let n = put(rate_hz, &limits, &program, &pts[..1], &mut out).unwrap();
            assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::BadRate, "{rate_hz} Hz");
        }
        // A pole on or outside the unit circle: a2 = 1 (on it), and a1 past the triangle's side.
        for a in [[0.0, 1.0], [1.6, 0.5], [-1.6, 0.5]] {
            let mut g = gains(3, 0.0);
            g.filters[1] = vec![Coefficients { b: [1.0, 0.0, 0.0], a }].into_iter().collect();
            let point = [Point { time_s: 0.0, gyro_weights: FIRST_GYRO, planes: [gains(3, 0.0), g] }];
            let n = put(100.0, &limits, &program, &point, &mut out).unwrap();
            assert_eq!(Table::load(&out[..n]).unwrap_err(), TableError::UnstableFilter, "a = {a:?}");
        }
        // A gyro blend (the table's mask is gyro 0 alone): a weight on another gyro, outside
        // [0, 1], or weights not adding up to 1; NaN is not finite.
        for (weights, error) in [
            ([0.5, 0.5, 0.0, 0.0], TableError::BadBlend),
            ([1.5, 0.0, 0.0, 0.0], TableError::BadBlend),
            ([0.9, 0.0, 0.0, 0.0], TableError::BadBlend),
            ([-0.0, 0.0, 0.0, 0.0], TableError::BadBlend),
            ([f32::NAN, 0.0, 0.0, 0.0], TableError::NotFinite),
        ] {
            let point = [Point { time_s: 0.0, gyro_weights: weights, planes: [gains(3, 0.0), gains(3, 0.0)] }];
            let n = put(100.0, &limits, &program, &point, &mut out).unwrap();
            assert_eq!(Table::load(&out[..n]).unwrap_err(), error, "weights {weights:?}");
        }
        // Valid times that do not increase; a program that starts after them or ends before them;
        // no gyro, or one beyond the frame's.
        let table_with = |edit: &dyn Fn(&mut Header)| Table::load(&with_header(&good, edit)).map(|_| ()).unwrap_err();
        assert_eq!(table_with(&|h| h.valid_s = [0.5, 0.5]), TableError::BadRange);
        assert_eq!(table_with(&|h| h.valid_s = [0.0, f32::NAN]), TableError::NotFinite);
        assert_eq!(table_with(&|h| h.valid_s = [-0.5, 1.0]), TableError::ProgramShort);
        assert_eq!(table_with(&|h| h.valid_s = [0.0, 1.5]), TableError::ProgramShort);
        assert_eq!(table_with(&|h| h.gyros = 0), TableError::BadGyros);
        assert_eq!(table_with(&|h| h.gyros = 1 << crate::msg::MAX_GYROS), TableError::BadGyros);
        let codes: Vec<u8> = TableError::ALL.iter().map(|e| e.code()).collect();
        // The codes are 1, 2, ... in order: distinct, and none skipped.
        assert_eq!(codes, (1..=codes.len() as u8).collect::<Vec<u8>>());
        assert!(TableError::ALL.iter().all(|&e| TableError::from_code(e.code()) == Some(e)));
        assert_eq!(TableError::from_code(0), None);
    }
}
