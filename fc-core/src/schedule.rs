//! Where a flight time lies in the tables: the bracketing schedule points, the interpolation
//! fraction, the attitude program's elevation, and whether the time is one the tables are valid
//! for.
//!
//! Both the schedule and the program are searched by bisection when the time leaves the segment
//! held (either way in time), so a jump costs log2(n) reads, never a walk. The points are kept as
//! in-place views of the table bytes.

use crate::table::{ProgramPoint, Table, TableError};
use crate::view::{PointView, mix};

/// Where one flight time lies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// Fraction of the way from the segment's first point to its second, in [0, 1].
    pub fraction: f32,
    /// The program's elevation of the body axis above the launch horizontal, rad.
    pub elevation_rad: f32,
    /// Whether the time lies inside the tables' valid times (`Header::valid_s`).
    pub valid: bool,
}

/// The segments held for the last time asked.
#[derive(Debug, Clone)]
pub struct Schedule<'a> {
    /// Index i of the bracketing points [i, i + 1] held in `lo`, `hi`.
    segment: usize,
    pub(crate) lo: PointView<'a>,
    pub(crate) hi: PointView<'a>,
    program_segment: usize,
    program: [ProgramPoint; 2],
}

/// Whether segment `i` of `n` points, from `t_lo` to `t_hi`, holds `t` (the first and last
/// segments reach out to hold the times before and after the schedule).
fn holds(i: usize, n: usize, t_lo: f32, t_hi: f32, t: f32) -> bool {
    (i == 0 || t > t_lo) && (i.saturating_add(2) >= n || t <= t_hi)
}

/// The segment [i, i + 1] of a schedule of `n` ascending times that holds `t`: the first whose
/// end is not before `t`, clamped to the first and last segments.
fn bracket(n: usize, t: f32, time_of: impl Fn(usize) -> Result<f32, TableError>) -> Result<usize, TableError> {
    let (mut lo, mut hi) = (0usize, n.saturating_sub(2));
    while lo < hi {
        let mid = lo.saturating_add(hi.saturating_sub(lo) / 2);
        if t <= time_of(mid.saturating_add(1))? {
            hi = mid;
        } else {
            lo = mid.saturating_add(1);
        }
    }
    Ok(lo)
}

/// The fraction of the way from `a` to `b` at `t`, in [0, 1] (0 for an empty span).
fn fraction(a: f32, b: f32, t: f32) -> f32 {
    let span = b - a;
    if span > 0.0 { ((t - a) / span).clamp(0.0, 1.0) } else { 0.0 }
}

impl<'a> Schedule<'a> {
    /// At the first segments of `table`.
    pub fn new(table: &Table<'a>) -> Result<Self, TableError> {
        let last = |n: usize| 1usize.min(n.saturating_sub(1));
        Ok(Self {
            segment: 0,
            lo: table.point_view(0)?,
            hi: table.point_view(last(table.points()))?,
            program_segment: 0,
            program: [table.program(0)?, table.program(last(table.program_len()))?],
        })
    }

    /// The segment index held (for telemetry).
    pub fn segment(&self) -> usize {
        self.segment
    }

    /// Moves to the segments that hold `t` and says where `t` lies.
    pub fn at(&mut self, table: &Table<'a>, t: f32) -> Result<Place, TableError> {
        let n = table.points();
        if !holds(self.segment, n, self.lo.time_s(), self.hi.time_s(), t) {
            self.segment = bracket(n, t, |i| Ok(table.point_view(i)?.time_s()))?;
            self.lo = table.point_view(self.segment)?;
            self.hi = table.point_view(self.segment.saturating_add(1).min(n.saturating_sub(1)))?;
        }
        let m = table.program_len();
        if !holds(self.program_segment, m, self.program[0].time_s, self.program[1].time_s, t) {
            let segment = bracket(m, t, |i| Ok(table.program(i)?.time_s))?;
            self.program_segment = segment;
            self.program =
                [table.program(segment)?, table.program(segment.saturating_add(1).min(m.saturating_sub(1)))?];
        }
        let [a, b] = self.program;
        let [from, to] = table.header.valid_s;
        Ok(Place {
            fraction: fraction(self.lo.time_s(), self.hi.time_s(), t),
            elevation_rad: mix(a.elevation_rad, b.elevation_rad, fraction(a.time_s, b.time_s, t)),
            valid: (from..=to).contains(&t),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bracketing segment of a schedule for times before, inside and after it.
    #[test]
    fn bracket_finds_the_segment_that_holds_a_time() {
        let times = [1.0f32, 2.0, 4.0, 8.0, 16.0];
        let at = |i: usize| Ok(times[i]);
        for (t, segment) in [(0.5, 0), (1.0, 0), (2.0, 0), (2.5, 1), (8.0, 2), (9.0, 3), (1e9, 3)] {
            assert_eq!(bracket(5, t, at).unwrap(), segment, "t = {t}");
            assert!(holds(segment, 5, times[segment], times[segment + 1], t), "t = {t}");
            assert!(!holds((segment + 1) % 4, 5, times[(segment + 1) % 4], times[(segment + 1) % 4 + 1], t));
        }
        assert_eq!(bracket(1, 3.0, |_| Ok(1.0)).unwrap(), 0);
    }

    #[test]
    fn fraction_is_clamped_and_empty_spans_give_zero() {
        assert_eq!(fraction(1.0, 3.0, 2.5), 0.75);
        assert_eq!((fraction(1.0, 3.0, -4.0), fraction(1.0, 3.0, 9.0)), (0.0, 1.0));
        assert_eq!(fraction(2.0, 2.0, 2.0), 0.0);
    }
}
