//! `abscomp demo`: the whole cell on one machine, with built-in defaults.
//!
//! - [`program`]: the built-in sample OLP program (Table VII configurations and a path).
//! - [`table`]: before/after statistics in the form of the paper's Table VIII.

pub mod program;
pub mod table;
