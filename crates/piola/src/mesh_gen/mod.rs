//! Structured mesh generators.

mod grid;

pub use grid::{structured_grid, GridSpec};
