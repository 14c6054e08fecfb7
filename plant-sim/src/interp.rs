//! Piecewise-linear interpolation on increasing breakpoints, clamped at the ends.
//!
//! Every tabulated quantity in the model (structure, thrust, drag, pitch program) is linear
//! between its rows and held constant beyond the first and last row, which is what engineers
//! expect from a test table and keeps every lookup continuous.

/// Index `i` of the interval `[xs[i], xs[i+1]]` holding `x` and the fraction within it.
/// `xs` must be increasing and hold at least one value. A NaN `x` (a state that has turned
/// non-finite, which the run then reports) takes the first row rather than panicking.
pub fn locate(xs: &[f64], x: f64) -> (usize, f64) {
    let n = xs.len();
    if n < 2 || x.is_nan() || x <= xs[0] {
        return (0, 0.0);
    }
    if x >= xs[n - 1] {
        return (n - 2, 1.0);
    }
    let i = xs.partition_point(|&v| v <= x) - 1;
    let frac = (x - xs[i]) / (xs[i + 1] - xs[i]);
    (i, frac)
}

/// Linear interpolation of `ys(xs)` at `x`, clamped to the end values.
pub fn linear(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    at(ys, locate(xs, x))
}

/// `ys` at a place found by [`locate`] (one search serves every column of a table); a
/// single-row table is constant.
pub fn at(ys: &[f64], (i, f): (usize, f64)) -> f64 {
    if ys.len() == 1 {
        return ys[0];
    }
    ys[i] + f * (ys[i + 1] - ys[i])
}

/// Integral of the piecewise-linear `ys(xs)` over `[a, b]` (`a <= b`), using the clamped
/// extension outside the table.
pub fn integral(xs: &[f64], ys: &[f64], a: f64, b: f64) -> f64 {
    moment_integral(xs, ys, a, b, 0)
}

/// Integral of `ys(x) * x^power` (power 0, 1 or 2) over `[a, b]` of the piecewise-linear
/// function, exact (Simpson on each linear piece is exact up to cubics).
pub fn moment_integral(xs: &[f64], ys: &[f64], a: f64, b: f64, power: i32) -> f64 {
    if b <= a {
        return 0.0;
    }
    // Walk the pieces between a and b; the function's value at a table station is its row, and
    // at a piece's middle the mean of its ends (it is linear there).
    let piece = |(l, yl): (f64, f64), (r, yr): (f64, f64)| {
        let m = 0.5 * (l + r);
        (r - l) / 6.0 * (yl * l.powi(power) + 2.0 * (yl + yr) * m.powi(power) + yr * r.powi(power))
    };
    let mut total = 0.0;
    let mut left = (a, linear(xs, ys, a));
    for (&x, &y) in xs.iter().zip(ys).filter(|(x, _)| **x > a && **x < b) {
        total += piece(left, (x, y));
        left = (x, y);
    }
    total + piece(left, (b, linear(xs, ys, b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_clamps() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [0.0, 2.0, 6.0];
        assert_eq!(linear(&xs, &ys, -1.0), 0.0);
        assert_eq!(linear(&xs, &ys, 0.5), 1.0);
        assert_eq!(linear(&xs, &ys, 2.0), 4.0);
        assert_eq!(linear(&xs, &ys, 9.0), 6.0);
        // Non-finite inputs: clamped, never out of bounds.
        assert_eq!(locate(&xs, f64::NAN), (0, 0.0));
        assert_eq!(locate(&xs, f64::INFINITY), (1, 1.0));
        assert_eq!(locate(&xs, f64::NEG_INFINITY), (0, 0.0));
    }

    #[test]
    fn integrals_are_exact_for_linear_pieces() {
        // y = 2x on [0, 3]: integral 9, first moment 18, second moment 40.5.
        let xs = [0.0, 1.0, 3.0];
        let ys = [0.0, 2.0, 6.0];
        assert!((integral(&xs, &ys, 0.0, 3.0) - 9.0).abs() < 1e-12);
        assert!((moment_integral(&xs, &ys, 0.0, 3.0, 1) - 18.0).abs() < 1e-12);
        assert!((moment_integral(&xs, &ys, 0.0, 3.0, 2) - 40.5).abs() < 1e-12);
        // Clamped beyond the table: y = 6 on [3, 4].
        assert!((integral(&xs, &ys, 3.0, 4.0) - 6.0).abs() < 1e-12);
    }
}
