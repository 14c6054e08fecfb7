//! The bridge between the plant and a controller that runs elsewhere.
//!
//! `hil-bridge` carries fc-core's frames between `plant-sim` and a controller in another
//! process (iceoryx2 shared memory, lockstep) or on an emulated flight processor (COBS frames
//! over the UART of QEMU's `mps2-an386`). It also holds the Cortex-M firmware, built outside
//! the host workspace with its own target settings. The services arrive with the closed-loop
//! issues; this crate currently only fixes its place in the dependency graph.
#![forbid(unsafe_code)]

pub use fc_core::TABLE_FORMAT_VERSION;
