//! Output writers.

pub mod series;
pub mod vtk;
