//! Errors of the engine library. Every message says what was wrong and where.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PiolaError {
    /// A rest element with non-positive or tiny measure (volume in 3D, area in 2D).
    #[error("body '{body}': element {index}: rest {measure_name} {measure:.3e} is {reason}")]
    DegenerateElement {
        body: String,
        index: usize,
        measure_name: &'static str,
        measure: f64,
        reason: &'static str,
    },
    /// A material parameter out of its admissible range.
    #[error("material: {0}")]
    InvalidMaterial(String),
    /// Structurally wrong input (indices out of range, wrong lengths, ...).
    #[error("{0}")]
    InvalidInput(String),
    /// A state quantity that is not a finite number.
    #[error("non-finite {quantity} of {location} (time {time})")]
    NonFinite {
        quantity: &'static str,
        location: String,
        time: f64,
    },
    /// An iterative solver that did not reach its tolerance.
    #[error("{solver} did not converge: {detail}")]
    NotConverged {
        solver: &'static str,
        detail: String,
    },
}

pub type Result<T> = std::result::Result<T, PiolaError>;
