//! Controller synthesis: LQR state feedback and steady-state Kalman filters (and, with the
//! synthesis issue, notch filters, the classical baseline, schedules and their verification).

pub mod classical;
pub mod lqg;
pub mod lqr;
pub mod notch;
pub mod plane;
pub mod schedule;
pub mod sensitivity;
pub mod verify;
