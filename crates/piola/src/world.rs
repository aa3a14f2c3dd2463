//! The split of MuJoCo and Newton: an immutable [`Model`] and a mutable,
//! copyable [`State`]. Time advances only through the integrators, as a
//! function of (Model, State, dt).

use crate::deformable::{DeformableDesc, DeformableModel, DeformableState};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// Everything that does not change during a run.
#[derive(Debug, Clone)]
pub struct Model<const D: usize> {
    pub deformables: Vec<DeformableModel<D>>,
    pub gravity: Vector<D>,
}

/// Everything that evolves.
#[derive(Debug, Clone, PartialEq)]
pub struct State<const D: usize> {
    pub time: f64,
    pub deformables: Vec<DeformableState<D>>,
}

impl<const D: usize> Model<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(gravity: Vector<D>) -> Self {
        Self {
            deformables: Vec::new(),
            gravity,
        }
    }

    /// Precomputes and adds a deformable body; returns its index.
    pub fn add_deformable(&mut self, desc: DeformableDesc<D>) -> Result<usize> {
        self.deformables.push(DeformableModel::new(desc)?);
        Ok(self.deformables.len() - 1)
    }

    /// All bodies at rest at t = 0.
    pub fn initial_state(&self) -> State<D> {
        State {
            time: 0.0,
            deformables: self
                .deformables
                .iter()
                .map(DeformableState::at_rest)
                .collect(),
        }
    }

    /// Kinetic energy `sum m v^2 / 2`.
    pub fn kinetic_energy(&self, state: &State<D>) -> f64 {
        self.sum_over_nodes(state, |m, _, v| 0.5 * m * v.norm_squared())
    }

    /// Elastic (strain) energy of all bodies.
    pub fn elastic_energy(&self, state: &State<D>) -> f64 {
        self.deformables
            .iter()
            .zip(&state.deformables)
            .map(|(b, s)| b.elastic_energy(&s.positions, &s.activations))
            .sum()
    }

    /// Gravitational potential energy `-sum m g . x`.
    pub fn gravitational_energy(&self, state: &State<D>) -> f64 {
        self.sum_over_nodes(state, |m, x, _| -m * self.gravity.dot(x))
    }

    /// `sum f(m, x, v)` over every node of every deformable body, in order.
    fn sum_over_nodes(
        &self,
        state: &State<D>,
        f: impl Fn(f64, &Vector<D>, &Vector<D>) -> f64,
    ) -> f64 {
        self.deformables
            .iter()
            .zip(&state.deformables)
            .flat_map(|(b, s)| b.mass.iter().zip(&s.positions).zip(&s.velocities))
            .map(|((m, x), v)| f(*m, x, v))
            .sum()
    }

    /// Total linear momentum.
    pub fn linear_momentum(&self, state: &State<D>) -> Vector<D> {
        let mut p = Vector::<D>::zeros();
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            for (m, v) in b.mass.iter().zip(&s.velocities) {
                p += v * *m;
            }
        }
        p
    }

    /// Total angular momentum about the origin, as the D(D-1)/2 independent
    /// components of `sum m (x ⊗ v - v ⊗ x)`: (L_z) in 2D, (L_x, L_y, L_z) in 3D.
    pub fn angular_momentum(&self, state: &State<D>) -> Vec<f64> {
        let mut l = crate::dim::Matrix::<D>::zeros();
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            for ((m, x), v) in b.mass.iter().zip(&s.positions).zip(&s.velocities) {
                l += (x * v.transpose() - v * x.transpose()) * *m;
            }
        }
        // Component (i, j) of x v^T - v x^T is (x × v) along the axis normal to i, j.
        if D == 2 {
            vec![l[(0, 1)]]
        } else {
            vec![l[(1, 2)], l[(2, 0)], l[(0, 1)]]
        }
    }

    /// Checks that every state quantity is finite, naming the first that is not.
    pub fn check_finite(&self, state: &State<D>) -> Result<()> {
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            for (n, (x, v)) in s.positions.iter().zip(&s.velocities).enumerate() {
                let (quantity, bad) = if !x.iter().all(|c| c.is_finite()) {
                    ("position", true)
                } else if !v.iter().all(|c| c.is_finite()) {
                    ("velocity", true)
                } else {
                    ("", false)
                };
                if bad {
                    return Err(PiolaError::NonFinite {
                        quantity,
                        location: format!("body '{}' node {n}", b.name),
                        time: state.time,
                    });
                }
            }
        }
        Ok(())
    }
}
