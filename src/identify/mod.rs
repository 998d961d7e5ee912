//! Identification: from measurements to a trustworthy parameter file.
//!
//! # Layout
//!
//! - [`measurements`]: the measurement CSV (points or distances, kind from the header),
//!   bad rows with their line numbers.
//! - [`model`]: the unknowns (29 errors, tool, anchor, length offset), predictions,
//!   residuals, the Jacobian and the column scales.

pub mod measurements;
pub mod model;

pub use measurements::{Kind, Measurement, MeasurementError, MeasurementSet, Observed};
