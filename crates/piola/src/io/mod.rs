//! Output writers.

pub mod vtk;
pub mod series;
