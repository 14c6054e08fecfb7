//! The bridge between the plant and a controller that runs elsewhere.
//!
//! `hil-bridge` carries fc-core's messages (`fc_core::msg`, framed by `fc_core::frame`) between
//! the plant and a controller in another place, behind the plant's one controller trait
//! (`fc_core::port::ControllerPort`). `ipc` is the iceoryx2 shared-memory transport between two
//! host processes (`ipc::plant` the plant's port, `ipc::serve` the controller's loop); `uart` the
//! flight processor's byte stream (QEMU's UART socket or a serial port); `qemu` starts the
//! emulated flight processor; `inject` the test faults on a link; `process` the child processes
//! a run starts and always ends; `remote` a controller elsewhere started for one run (the
//! `hil-bridge` process and the plant's port to it); `drill` the loss-of-input drill on a flight
//! processor. The
//! `hil-bridge` program serves fc-core's tick on the host (`controller`), forwards to the flight
//! processor (`target`), or runs the drill on it (`drill`).

pub mod drill;
pub mod inject;
pub mod ipc;
pub mod process;
pub mod qemu;
pub mod remote;
pub mod uart;
