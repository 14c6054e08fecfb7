//! The offline generator: from the vehicle description to verified controller tables.
//!
//! `gen` drives `plant-sim`'s model of the vehicle: it shows the model at any flight time
//! (`inspect`: mass properties, aerodynamics, bending modes, slosh), linearizes along the
//! reference flight (`linearize`), analyses and reduces linear models (`lti`, with the Riccati
//! and Lyapunov solvers in `linalg`), synthesizes and verifies the gain-scheduled LQR/Kalman
//! controller with its filters (`synth`), runs the whole design that writes the tables
//! `fc-core` flies (`design`, closed by the verification flights of `flight`; a flight that rings
//! is diagnosed by `diagnosis`), and flies them
//! in Monte Carlo campaigns of dispersed vehicles (`campaign`, its statistics in `stats`), and
//! designs again for changed sensor stations, actuators and flight programs (`trade`); the
//! engineer's HTML report of a design and a campaign is `report` (the vehicle it draws gathered
//! by `vehicle_view`), its plots as SVG files `figures`, the line charts `plot`.
//! `cli` is the command line; each command's logic lives in its own module so that tests and
//! other tools can call it without a process.

pub mod campaign;
pub mod cli;
pub mod design;
pub mod diagnosis;
pub mod figures;
pub mod flight;
pub mod inspect;
pub mod linalg;
pub mod linearize;
pub mod lti;
pub mod plot;
pub mod report;
pub mod stats;
pub mod synth;
pub mod times;
pub mod trade;
pub mod vehicle_view;
