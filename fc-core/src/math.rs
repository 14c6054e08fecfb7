//! The transcendental functions the controller uses, in one place so that the host and the
//! flight processor run the same code.
//!
//! `libm` (a port of musl's libm) gives the same correctly rounded-or-close results on every
//! target, in software, without the platform's own math library; micromath's approximations
//! (about 1e-3 relative for atan2) are not accurate enough for attitude errors of a few
//! milliradians. Only `sqrt`, `sin`, `cos` and `atan2` are needed.

pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

pub fn sin(x: f32) -> f32 {
    libm::sinf(x)
}

pub fn cos(x: f32) -> f32 {
    libm::cosf(x)
}

pub fn atan2(y: f32, x: f32) -> f32 {
    libm::atan2f(y, x)
}
