//! Dense linear algebra that nalgebra does not provide: Lyapunov equations (and, with the
//! synthesis issue, Riccati equations and ordered Schur forms).

pub mod lyapunov;
pub mod riccati;
pub mod sign;
