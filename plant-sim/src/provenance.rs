//! Where a model value came from: the user's data, a correction, or a default theory.
//!
//! A GNC engineer signs off a model only when they know which numbers are measured and which
//! are textbook estimates, so every model output carries this list.

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// Given in the vehicle file or its tables.
    Data,
    /// Overridden by the `[corrections]` layer.
    Correction,
    /// Computed from a default theory or a nominal value because no data was given.
    Default,
}

/// One quantity and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Source {
    pub quantity: String,
    pub origin: Origin,
    pub detail: String,
}

impl Source {
    pub fn new(quantity: impl Into<String>, origin: Origin, detail: impl Into<String>) -> Self {
        Self { quantity: quantity.into(), origin, detail: detail.into() }
    }
}
