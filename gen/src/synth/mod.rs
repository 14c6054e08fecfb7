//! Controller synthesis and its verification, one concept per module: `lqr` (LQR and Kalman gains
//! in python-control's conventions), `notch` (prewarped Tustin filter sections), `blend` (the rate
//! measurement as a blend of gyros that cancels bending mode 1), `plane` (one
//! plane's loop and design model at one flight time), `lqg` (the controller fc-core runs),
//! `classical` (the PD baseline and the classical design), `verify` (margins on the full-order loop against the targets),
//! `schedule` (tuning scan, tuning path, midpoints), `sensitivity` (parameter errors one at a
//! time), `beyond` (what no linear design of a loop can give, against the targets), `dispersed` (the frequency-domain Monte Carlo of combined dispersions), `free_play` (the
//! actuators' free play by its describing function) and
//! `loop_view` (what the report shows of each loop: plant against design model, filters over the modes'
//! bands, modal controllability and observability).

pub mod beyond;
pub mod blend;
pub mod classical;
pub mod dispersed;
pub mod free_play;
pub mod loop_view;
pub mod lqg;
pub mod lqr;
pub mod notch;
pub mod plane;
pub mod schedule;
pub mod sensitivity;
pub mod verify;
