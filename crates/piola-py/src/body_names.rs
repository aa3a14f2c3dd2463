//! Bodies named from Python by index or by name.

use pyo3::prelude::*;

use piola::dim::Dim;

use crate::arrays::value_error;
use crate::dims::PyDim;
use crate::engine::Engine;

impl<const D: usize> Engine<D>
where
    Dim<D>: PyDim<D>,
{
    /// The index of deformable body `body` (an index or a name).
    pub fn body(&self, body: &Bound<'_, PyAny>) -> PyResult<usize> {
        let names: Vec<&str> = self
            .run
            .model
            .deformables
            .iter()
            .map(|b| b.name.as_str())
            .collect();
        lookup(body, &names, "deformable body")
    }

    pub fn rigid(&self, body: &Bound<'_, PyAny>) -> PyResult<usize> {
        let names: Vec<&str> = self
            .run
            .model
            .rigid_bodies
            .iter()
            .map(|b| b.name.as_str())
            .collect();
        lookup(body, &names, "rigid body")
    }
}

/// Index `body` (int or name) among `names`.
fn lookup(body: &Bound<'_, PyAny>, names: &[&str], kind: &str) -> PyResult<usize> {
    if let Ok(i) = body.extract::<usize>() {
        if i < names.len() {
            return Ok(i);
        }
        return Err(value_error(format!(
            "no {kind} {i}: the world has {} ({})",
            names.len(),
            names.join(", ")
        )));
    }
    let name: String = body
        .extract()
        .map_err(|_| value_error(format!("a {kind} is named by its index or its name")))?;
    names.iter().position(|n| *n == name).ok_or_else(|| {
        value_error(format!(
            "no {kind} named '{name}' (the world has: {})",
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        ))
    })
}
