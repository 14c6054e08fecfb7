//! Schedule points read in place from the validated table bytes (flash), without decoding.
//!
//! A point's record is postcard: an `f32` is its 4 little-endian bytes, a variable-length vector
//! is its length as a varint followed by its elements, fixed arrays and structs are their fields
//! in order. Every record of a loaded table has the same dimensions (the loader decodes and
//! checks each one, and its size against this layout), so every field lies at the same offset in
//! every record: `Layout` computes those offsets once from the number of states and sections, and
//! the tick reads the numbers where they lie. Without it the tick would hold decoded copies of the
//! two bracketing points (6 KB of RAM, most of a tick's stack while a copy is being made) and
//! decode a point at each segment change (about 80,000 instructions on a Cortex-M4F, 7 times a
//! whole tick). The loader checks each record the same way (`PointView::check`: its length
//! prefixes, that every number is finite, that every filter section is stable): decoding a
//! point into a `Point` put 6.5 KiB on the stack, nested, and made the boot's stack bound 17 KiB.

use crate::filter::Coefficients;
use crate::msg::MAX_GYROS;
use crate::table::{BLEND_SUM_TOLERANCE, MEASUREMENTS, PLANES, TableError};

/// Bytes of the varint that postcard writes for a length.
const fn varint_len(mut v: usize) -> usize {
    let mut n: usize = 1;
    while v >= 0x80 {
        v >>= 7;
        n = n.saturating_add(1);
    }
    n
}

/// Bytes of an `f32` and of a biquad section (`b0 b1 b2 a1 a2`).
const F32: usize = 4;
const SECTION: usize = 5 * F32;
/// Bytes of a point's record before its planes: its time and its gyro weights.
const POINT_HEAD: usize = F32 * (1 + MAX_GYROS);

/// Where one plane's fields lie in its record (`table::PlaneGains`, in field order), and the
/// record's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Layout {
    n: usize,
    a: usize,
    b: usize,
    c: usize,
    d: usize,
    k: usize,
    l: usize,
    filters: [usize; MEASUREMENTS],
    y_ref: usize,
    u_ref: usize,
    plane_bytes: usize,
}

impl Layout {
    /// The layout of records with `n` states and `s` sections per channel.
    // The loader calls this only with n <= MAX_STATES and s <= MAX_SECTIONS: every offset is
    // below 2 KiB, far from overflow.
    #[allow(clippy::arithmetic_side_effects)]
    pub const fn new(n: usize, s: usize) -> Self {
        let a = varint_len(n * n);
        let b = a + F32 * n * n + varint_len(n);
        let c = b + F32 * n + varint_len(MEASUREMENTS * n);
        let d = c + F32 * MEASUREMENTS * n;
        let k = d + F32 * MEASUREMENTS + varint_len(n);
        let l = k + F32 * n + varint_len(MEASUREMENTS * n);
        let f0 = l + F32 * MEASUREMENTS * n + varint_len(s);
        let f1 = f0 + SECTION * s + varint_len(s);
        let y_ref = f1 + SECTION * s;
        let u_ref = y_ref + F32 * MEASUREMENTS;
        Self { n, a, b, c, d, k, l, filters: [f0, f1], y_ref, u_ref, plane_bytes: u_ref + F32 }
    }

    /// Bytes of a point's record: its time and gyro weights, then the planes.
    pub const fn point_bytes(&self) -> usize {
        self.plane_bytes.saturating_mul(PLANES).saturating_add(POINT_HEAD)
    }

    /// Each variable-length field of a plane's record: where its elements start, and how many.
    const fn vectors(&self) -> [(usize, usize); 7] {
        let (n, s) = (self.n, self.sections());
        let two_n = n.saturating_mul(MEASUREMENTS);
        [
            (self.a, n.saturating_mul(n)),
            (self.b, n),
            (self.c, two_n),
            (self.k, n),
            (self.l, two_n),
            (self.filters[0], s),
            (self.filters[1], s),
        ]
    }

    /// Biquads per channel (from the two cascades' offsets).
    const fn sections(&self) -> usize {
        (self.y_ref.saturating_sub(self.filters[1])) / SECTION
    }

    /// Every run of floats of a plane's record: where it starts, and how many.
    fn floats(&self) -> [(usize, usize); 10] {
        let [a, b, c, k, l, f0, f1] = self.vectors();
        let section_floats = |(at, count): (usize, usize)| (at, count.saturating_mul(5));
        [
            a,
            b,
            c,
            (self.d, MEASUREMENTS),
            k,
            l,
            section_floats(f0),
            section_floats(f1),
            (self.y_ref, MEASUREMENTS),
            (self.u_ref, 1),
        ]
    }
}

/// Whether `bytes` begin with the varint postcard writes for `value`.
fn varint_is(bytes: &[u8], mut value: usize) -> bool {
    let mut i = 0usize;
    loop {
        let low = (value & 0x7F) as u8;
        value >>= 7;
        let byte = if value == 0 { low } else { low | 0x80 };
        if bytes.get(i) != Some(&byte) {
            return false;
        }
        if value == 0 {
            return true;
        }
        i = i.saturating_add(1);
    }
}

/// The little-endian `f32`s of `bytes`, in order.
pub fn floats(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes.chunks_exact(F32).map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; F32])))
}

/// `a + f (b - a)`: the value a fraction `f` of the way from `a` to `b`.
pub(crate) fn mix(a: f32, b: f32, f: f32) -> f32 {
    a + f * (b - a)
}

/// The values a fraction `f` of the way between two rows read in place.
pub(crate) fn mixed<'r>(lo: &'r [u8], hi: &'r [u8], f: f32) -> impl Iterator<Item = f32> + 'r {
    floats(lo).zip(floats(hi)).map(move |(a, b)| mix(a, b, f))
}

/// One schedule point of a loaded table, in place.
///
/// The accessors compute offsets with wrapping arithmetic (plain adds and multiplies on the
/// processor: saturating ones cost a third of a tick): their callers in this crate pass rows and
/// channels below the dimensions, so no offset comes near overflow, and every read goes through a
/// checked `get` that yields nothing outside the record.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointView<'a> {
    bytes: &'a [u8],
    layout: Layout,
}

/// One plane of a point, in place.
#[derive(Debug, Clone, Copy)]
pub struct PlaneView<'a> {
    bytes: &'a [u8],
    layout: Layout,
}

impl<'a> PointView<'a> {
    /// The point whose record is `bytes` (the loader checked its length against `layout`).
    pub(crate) fn new(bytes: &'a [u8], layout: Layout) -> Self {
        Self { bytes, layout }
    }

    /// Checks the record in place: its length, every vector's length prefix, every number finite,
    /// every filter section stable.
    pub(crate) fn check(&self) -> Result<(), TableError> {
        if self.bytes.len() != self.layout.point_bytes() {
            return Err(TableError::Truncated);
        }
        if !(self.time_s().is_finite() && floats(self.gyro_weights()).all(f32::is_finite)) {
            return Err(TableError::NotFinite);
        }
        for p in 0..PLANES {
            let plane = self.plane(p);
            for (at, count) in self.layout.vectors() {
                let prefix = at.saturating_sub(varint_len(count));
                if !varint_is(plane.bytes.get(prefix..).unwrap_or_default(), count) {
                    return Err(TableError::Malformed);
                }
            }
            for (at, count) in self.layout.floats() {
                if !floats(plane.slice(at, count)).all(f32::is_finite) {
                    return Err(TableError::NotFinite);
                }
            }
            // Inside the stability triangle of 1 + a1 z^-1 + a2 z^-2: |a2| < 1, |a1| < 1 + a2.
            // The triangle is convex, so the tick's interpolation between two stable points is
            // stable.
            let stable = |c: Coefficients| c.a[1].abs() < 1.0 && c.a[0].abs() < 1.0 + c.a[1];
            let sections = self.layout.sections();
            if !(0..MEASUREMENTS).all(|c| (0..sections).all(|q| stable(plane.section(c, q)))) {
                return Err(TableError::UnstableFilter);
            }
        }
        Ok(())
    }

    /// Checks the gyro blend (after `check`): each weight in [0, 1], none on a gyro outside
    /// `gyros` (the header's mask), their sum 1.
    pub(crate) fn check_blend(&self, gyros: u8) -> Result<(), TableError> {
        let mut sum = 0.0f32;
        for (i, w) in floats(self.gyro_weights()).enumerate() {
            let listed = gyros.checked_shr(u32::try_from(i).unwrap_or(u32::MAX)).is_some_and(|g| g & 1 == 1);
            if !(0.0..=1.0).contains(&w) || (w != 0.0 && !listed) {
                return Err(TableError::BadBlend);
            }
            sum += w;
        }
        if (sum - 1.0).abs() > BLEND_SUM_TOLERANCE {
            return Err(TableError::BadBlend);
        }
        Ok(())
    }

    pub(crate) fn time_s(&self) -> f32 {
        floats(self.bytes.get(..F32).unwrap_or_default()).next().unwrap_or(0.0)
    }

    /// The weights of the frame's gyros in the rate measurement (`MAX_GYROS` values).
    pub(crate) fn gyro_weights(&self) -> &'a [u8] {
        self.bytes.get(F32..POINT_HEAD).unwrap_or_default()
    }

    /// Plane p (0 pitch, 1 yaw).
    pub(crate) fn plane(&self, p: usize) -> PlaneView<'a> {
        let size = self.layout.plane_bytes;
        let start = p.wrapping_mul(size).wrapping_add(POINT_HEAD);
        PlaneView { bytes: self.bytes.get(start..start.wrapping_add(size)).unwrap_or_default(), layout: self.layout }
    }
}

impl<'a> PlaneView<'a> {
    /// `count` floats from byte `at` (empty if out of the record).
    fn slice(&self, at: usize, count: usize) -> &'a [u8] {
        self.bytes.get(at..at.wrapping_add(count.wrapping_mul(F32))).unwrap_or_default()
    }

    /// The byte offset of row `row` of `width` floats in the field at `field`.
    fn row_at(field: usize, row: usize, width: usize) -> usize {
        field.wrapping_add(row.wrapping_mul(width).wrapping_mul(F32))
    }

    /// Row i of the design model's A (n values).
    pub(crate) fn a_row(&self, i: usize) -> &'a [u8] {
        self.slice(Self::row_at(self.layout.a, i, self.layout.n), self.layout.n)
    }

    /// B (n values).
    pub(crate) fn b(&self) -> &'a [u8] {
        self.slice(self.layout.b, self.layout.n)
    }

    /// Row `channel` of C (n values).
    pub(crate) fn c_row(&self, channel: usize) -> &'a [u8] {
        self.slice(Self::row_at(self.layout.c, channel, self.layout.n), self.layout.n)
    }

    /// D (one value per channel).
    pub(crate) fn d(&self) -> &'a [u8] {
        self.slice(self.layout.d, MEASUREMENTS)
    }

    /// The LQR gain K (n values).
    pub(crate) fn k(&self) -> &'a [u8] {
        self.slice(self.layout.k, self.layout.n)
    }

    /// Row i of the predictor gain L (one value per channel).
    pub(crate) fn l_row(&self, i: usize) -> &'a [u8] {
        self.slice(Self::row_at(self.layout.l, i, MEASUREMENTS), MEASUREMENTS)
    }

    /// Section q of channel `channel`'s cascade.
    pub(crate) fn section(&self, channel: usize, q: usize) -> Coefficients {
        let at = self.layout.filters.get(channel).copied().unwrap_or(0).wrapping_add(q.wrapping_mul(SECTION));
        let mut v = [0.0; 5];
        for (slot, x) in v.iter_mut().zip(floats(self.slice(at, 5))) {
            *slot = x;
        }
        let [b0, b1, b2, a1, a2] = v;
        Coefficients { b: [b0, b1, b2], a: [a1, a2] }
    }

    /// The measurements on the reference flight (one value per channel).
    pub(crate) fn y_ref(&self) -> &'a [u8] {
        self.slice(self.layout.y_ref, MEASUREMENTS)
    }

    /// The command on the reference flight.
    pub(crate) fn u_ref(&self) -> f32 {
        floats(self.slice(self.layout.u_ref, 1)).next().unwrap_or(0.0)
    }
}
