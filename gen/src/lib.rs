//! The offline generator: from the vehicle description to verified controller tables.
//!
//! `gen` drives `plant-sim`'s model of the vehicle: it shows the model at any flight time
//! (`inspect`: mass properties, aerodynamics, bending modes, slosh) and, as the pipeline grows,
//! flies the reference trajectory, linearizes along it, reduces the models, synthesizes the
//! gain-scheduled LQR/Kalman controller with its notch filters, verifies the margins and writes
//! the tables that `fc-core` runs. `cli` is the command line; each command's logic lives in its
//! own module so that tests and other tools can call it without a process.

pub mod cli;
pub mod design;
pub mod inspect;
pub mod linalg;
pub mod linearize;
pub mod lti;
pub mod plot;
pub mod synth;
pub mod times;
