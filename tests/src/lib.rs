//! Behaviour tests of the whole product through its public interfaces.
//!
//! The tests live in `tests/tests/`: the shipped examples loaded through the public model API
//! with the physical checks of the model issue, and (with later issues) determinism and timing
//! of the closed loop. Command-line tests sit next to their binaries (`gen/tests/`), where
//! Cargo builds them. This library holds only what the tests share: where the examples are.

use std::path::PathBuf;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), PathBuf::from)
}

/// Path of a file under `examples/`.
pub fn example(rel: &str) -> PathBuf {
    root().join("examples").join(rel)
}
