//! Output writers.

pub mod vtk;
