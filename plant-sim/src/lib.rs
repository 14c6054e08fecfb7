//! The physical model of a flexible launch vehicle and its environment.
//!
//! `plant-sim` reads the vehicle description (`vehicle`: TOML plus CSV tables, checked on
//! load) and gives its mathematical model at any flight time (`model`): mass properties from
//! structure, point masses and draining propellant (`mass`, `burn`, `tank`); free-free bending
//! modes of a beam finite-element model, tracked over flight time (`beam`, `band`, `eigen`,
//! `modes`), updated to ground vibration tests (`updating`); slosh pendulums (`slosh`, in domed
//! tanks from the modes of the real meridian, `slosh_fem`); distributed and integral aerodynamics (`aero`,
//! Mach-dependent from linearized supersonic theory in `aero_supersonic`) in the
//! US 1976 atmosphere (`atmosphere`) and inverse-square gravity (`gravity`); the flight
//! condition along the flight program (`ascent`); wind, gusts (`wind`) and Dryden or von Kármán
//! turbulence (`turbulence`). `gen` linearizes this very model (`linearize`, into the
//! state-space type with typed signals of `state_space`, which `gen`'s LTI toolbox shares) and the
//! closed-loop simulation flies it, so there is one source of truth for the physics.
//! Units are SI, angles radians; stations x are measured from the nose tip, positive aft.

pub mod aero;
pub mod aero_supersonic;
pub mod ascent;
pub mod atmosphere;
pub mod band;
pub mod baseline;
pub mod beam;
pub mod burn;
pub mod coefficients;
pub mod dispersion;
pub mod dynamics;
pub mod eigen;
pub mod engine;
pub mod envelope;
pub mod error;
pub mod exit;
pub mod geometry;
pub mod gravity;
pub mod integrate;
pub mod interp;
pub mod linearize;
pub mod loads;
pub mod log;
pub mod mass;
pub mod model;
pub mod modes;
pub mod program;
pub mod provenance;
pub mod recording;
pub mod ringing;
pub mod scenario;
pub mod sensor;
pub mod sim;
pub mod slosh;
pub mod slosh_fem;
pub mod state_space;
pub mod summary;
pub mod table;
pub mod tank;
pub mod trajectory;
pub mod turbulence;
pub mod updating;
pub mod vehicle;
pub mod wind;

pub use error::{InputError, ModelError};
pub use model::Model;
pub use vehicle::Vehicle;

/// The shipped example launcher, for the unit tests that fly it.
#[cfg(test)]
pub(crate) fn example_vehicle() -> Vehicle {
    Vehicle::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/launcher/kestrel2.toml")).unwrap()
}
