//! `piola._piola`: the native half of the `piola` Python package (the
//! Python half, `python/piola`, adds the model builder, materials and
//! `ensemble`). See `docs/python.md`.

mod arrays;
mod body_names;
mod dims;
mod engine;
mod views;
mod world;

use pyo3::prelude::*;

#[pymodule]
fn _piola(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<world::World>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
