//! Configuration files: the parameter file the daemon loads and identification writes,
//! and the daemon's own configuration.

pub mod daemon;
pub mod params;
pub mod timestamp;

pub use params::{sha256_hex, Anchor, Identification, ParamFile, ParamFileError};
