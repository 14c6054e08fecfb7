//! The bridge between the plant and a controller that runs elsewhere.
//!
//! `hil-bridge` carries fc-core's frames (`fc_core::frame`: COBS, CRC-32, sequence numbers) between
//! the plant and a controller in another place. `uart` is the processor-in-the-loop link: the
//! firmware (`firmware/`, program `serve`) on QEMU's `mps2-an386`, whose UART0 QEMU exposes as a
//! Unix socket; `plant-sim run --pil SOCKET` flies the vehicle with it. The iceoryx2 shared-memory
//! transport for a controller in another host process is not built yet. Nothing here depends on
//! the plant: the plant wraps these links in its own controller trait.
#![forbid(unsafe_code)]

pub mod uart;
