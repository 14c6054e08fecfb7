//! The transcendental functions the controller uses, in one place so that the host and the
//! flight processor run the same code.
//!
//! `libm` (a port of musl's libm) gives the same correctly rounded-or-close results on every
//! target, in software, without the platform's own math library. micromath, which the design
//! card names, documents a maximum error of 0.002 rad for `atan2`, `sin` and `cos` and an average
//! deviation of about 5 % for `sqrt`: as large as the attitude errors of a few milliradians the
//! controller acts on, so it is not used here. Only `sqrt`, `sin`, `cos` and `atan2` are needed.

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
