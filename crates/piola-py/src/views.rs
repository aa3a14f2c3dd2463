//! Zero-copy NumPy views of the node and element arrays of a World's State.
//!
//! A view is a read-only NumPy array whose memory is the engine's own
//! `Vec` and whose base object is the World, so it follows the world as it
//! steps. Why this is sound (the contract of
//! [`numpy::PyArray::borrow_from_array`]):
//!
//! 1. *The memory outlives the array.* The base object keeps the World, and
//!    with it the State's vectors, alive as long as the array. Those vectors
//!    are never reallocated while the World lives: body, node and element
//!    counts are fixed when the world is built, the engine writes node and
//!    element values in place, and a step's backup and rollback and
//!    `restore_state` go through `State::clone_from`, which copies into the
//!    existing buffers of the same length. [`ViewedBuffers::check`] verifies
//!    this after every call that can replace state and aborts the process if
//!    a viewed buffer moved (an engine bug): carrying on would let NumPy read
//!    freed memory.
//! 2. *No access while Rust holds a reference.* The World is `unsendable`
//!    (only its creating thread touches it) and never releases the GIL, so
//!    NumPy, which runs under the GIL, reads the buffers only between calls
//!    into the engine, when no Rust reference into them is live. The memory
//!    was exposed to NumPy by pointer, as to any C library holding a buffer.
//! 3. *Python never writes.* The arrays are made non-writeable, and NumPy
//!    refuses to make them writeable again (their base exports no writable
//!    buffer), so state still changes only through the validating setters.
//! 4. *Layout.* `Vector<D>` is nalgebra's `SVector<f64, D>`, whose storage is
//!    a `#[repr(C)]` array of D `f64`: n vectors are n * D contiguous `f64`,
//!    the row-major (n, D) layout.

use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use piola::dim::{Dim, Spatial, Vector};
use piola::world::State;

/// Where the State's node and element buffers were when the first view was
/// made: (address, length) of each body's positions, velocities and
/// activations.
#[derive(Default)]
pub struct ViewedBuffers {
    recorded: Option<Vec<(usize, usize)>>,
}

fn buffers<const D: usize>(state: &State<D>) -> Vec<(usize, usize)>
where
    Dim<D>: Spatial<D>,
{
    state
        .deformables
        .iter()
        .flat_map(|s| {
            [
                (s.positions.as_ptr() as usize, s.positions.len()),
                (s.velocities.as_ptr() as usize, s.velocities.len()),
                (s.activations.as_ptr() as usize, s.activations.len()),
            ]
        })
        .collect()
}

impl ViewedBuffers {
    /// Remembers where the buffers are (once: they never move after).
    pub fn record<const D: usize>(&mut self, state: &State<D>)
    where
        Dim<D>: Spatial<D>,
    {
        if self.recorded.is_none() {
            self.recorded = Some(buffers(state));
        }
    }

    /// Aborts if a buffer a view may alias is no longer where it was.
    pub fn check<const D: usize>(&self, state: &State<D>)
    where
        Dim<D>: Spatial<D>,
    {
        if let Some(recorded) = &self.recorded {
            if *recorded != buffers(state) {
                eprintln!(
                    "piola: a State buffer that NumPy views alias was reallocated \
                     (an engine bug); aborting rather than let the views read freed memory"
                );
                std::process::abort();
            }
        }
    }
}

/// A read-only (n, D) view of node vectors owned by `world`.
pub fn node_view<'py, const D: usize>(
    values: &[Vector<D>],
    world: Bound<'py, PyAny>,
) -> Bound<'py, PyArray2<f64>> {
    // SAFETY: layout (point 4 of the module documentation): `values` is
    // `values.len() * D` contiguous, initialised f64, borrowed for the
    // duration of this call; the view's validity after it is points 1–3.
    let array = unsafe {
        let flat = ArrayView2::from_shape_ptr((values.len(), D), values.as_ptr().cast::<f64>());
        PyArray2::borrow_from_array(&flat, world)
    };
    read_only(array)
}

/// A read-only (m,) view of per-element values owned by `world`.
pub fn element_view<'py>(values: &[f64], world: Bound<'py, PyAny>) -> Bound<'py, PyArray1<f64>> {
    let flat = ArrayView1::from(values);
    // SAFETY: points 1–3 of the module documentation.
    let array = unsafe { PyArray1::borrow_from_array(&flat, world) };
    read_only(array)
}

fn read_only<'py, D: numpy::ndarray::Dimension>(
    array: Bound<'py, numpy::PyArray<f64, D>>,
) -> Bound<'py, numpy::PyArray<f64, D>> {
    let readonly = array.readwrite().make_nonwriteable();
    let array = (*readonly).clone();
    drop(readonly);
    array
}
