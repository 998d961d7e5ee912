//! Configuration files: the parameter file the daemon loads and identification writes.

pub mod params;

pub use params::{sha256_hex, Anchor, Identification, ParamFile, ParamFileError};
