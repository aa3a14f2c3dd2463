//! Geometry for collision: signed distance fields of shapes in object space.
//!
//! First piece of the contact pipeline of DESIGN.md section 4 (Guendelman,
//! Bridson & Fedkiw 2003): every body will carry a signed distance field
//! `phi` (negative inside) whose gradient is the outward normal, queried at
//! the sample points of the other body.

mod sdf;

pub use sdf::{Shape, SignedDistance};
