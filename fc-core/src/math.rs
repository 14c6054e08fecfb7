//! The transcendental functions the controller uses, in one place so that the host and the
//! flight processor run the same code.
//!
//! `libm` (a port of musl's libm) gives the same correctly rounded-or-close results on every
//! target, in software, without the platform's own math library. micromath, which the design
//! card names, trades accuracy for size: measured on the ranges the tick uses (the test below),
//! its `sin`/`cos` are off by 1.1e-3 rad and its `atan2` by 2.8e-3 rad on attitude errors up to
//! 0.2 rad, against 3e-8 and 7e-9 for libm; the controller acts on errors of a few milliradians,
//! so micromath is used nowhere. The tick calls `sin`, `cos`, `sqrt` and `atan2` here, never
//! nalgebra's own: which implementation those are follows nalgebra's features, and Cargo
//! unifies features across a workspace, so in the host build (where the plant asks for std) they
//! were the platform's and on the flight processor libm's, and a full flight's commands differed
//! in the last bit (found by `tests/cross.sh`; `clippy.toml` now refuses them).

pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

pub fn atan2(y: f32, x: f32) -> f32 {
    libm::atan2f(y, x)
}

pub fn sin(x: f32) -> f32 {
    libm::sinf(x)
}

pub fn cos(x: f32) -> f32 {
    libm::cosf(x)
}

#[cfg(test)]
mod tests {
    use micromath::F32Ext;

    /// Largest |f - reference| over `n` points of [lo, hi], the reference in f64.
    fn worst(lo: f32, hi: f32, f: impl Fn(f32) -> f32, reference: impl Fn(f64) -> f64) -> f64 {
        (0..=1000)
            .map(|i| lo + (hi - lo) * i as f32 / 1000.0)
            .map(|x| (f64::from(f(x)) - reference(f64::from(x))).abs())
            .fold(0.0, f64::max)
    }

    /// On the ranges the tick uses (half-angles of the program's elevation, attitude errors up
    /// to 0.2 rad), libm stays at f32 rounding while micromath's errors are milliradians: as
    /// large as the errors the controller acts on, which is why this module uses libm.
    #[test]
    fn libm_is_at_f32_rounding_and_micromath_is_not_on_the_ranges_used() {
        let half = (-0.8, 0.8);
        let lib = worst(half.0, half.1, super::sin, f64::sin).max(worst(half.0, half.1, super::cos, f64::cos));
        // Called through the trait: with std linked into the tests, `x.sin()` is std's own.
        let micro = worst(half.0, half.1, <f32 as F32Ext>::sin, f64::sin).max(worst(
            half.0,
            half.1,
            <f32 as F32Ext>::cos,
            f64::cos,
        ));
        assert!(lib < 1e-7, "libm sin/cos {lib:e}");
        // Measured 3.0e-8 and 1.1e-3.
        assert!(micro > 5e-4, "micromath sin/cos {micro:e}");
        // atan2(|v|, w) of an attitude error up to 0.2 rad: |v| = sin(e/2), w = cos(e/2).
        let angle = |e: f32| (libm::sinf(e / 2.0), libm::cosf(e / 2.0));
        let exact = |e: f64| (e / 2.0).sin().atan2((e / 2.0).cos());
        let lib = worst(0.0, 0.2, |e| libm::atan2f(angle(e).0, angle(e).1), exact);
        let micro = worst(0.0, 0.2, |e| F32Ext::atan2(angle(e).0, angle(e).1), exact);
        assert!(lib < 1e-7, "libm atan2 {lib:e}");
        // Measured 7.5e-9 and 2.8e-3.
        assert!(micro > 5e-4, "micromath atan2 {micro:e}");
    }
}
