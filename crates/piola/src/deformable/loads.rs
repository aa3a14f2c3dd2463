//! External loads on a deformable body: surface traction and pressure on
//! boundary facets, body forces per unit mass, and forces on nodes.

use super::mesh::{facet_area_normal_at, BoundaryFacet};
use crate::dim::{Dim, Spatial, Vector};

/// A load applied every step.
#[derive(Debug, Clone, PartialEq)]
pub enum Load<const D: usize> {
    /// Nominal (first Piola) traction: force per unit rest area, fixed in
    /// direction (a dead load). Each facet's force `t A_rest` is shared
    /// equally by its D nodes.
    Traction {
        facets: Vec<BoundaryFacet>,
        traction: Vector<D>,
    },
    /// Pressure on the deformed surface, acting against the outward normal
    /// (a follower load): force `-p a n` on each facet, shared equally.
    Pressure {
        facets: Vec<BoundaryFacet>,
        pressure: f64,
    },
    /// Acceleration applied to every node (force `m a`), besides gravity.
    BodyAcceleration { acceleration: Vector<D> },
    /// A force of fixed direction on each of these nodes (a dead point load).
    NodalForce { nodes: Vec<u32>, force: Vector<D> },
}

impl<const D: usize> Load<D>
where
    Dim<D>: Spatial<D>,
{
    /// Checks that every facet has D nodes in range and the load values are finite.
    pub fn validate(&self, node_count: usize) -> crate::Result<()> {
        let bad = |why: String| Err(crate::PiolaError::InvalidInput(why));
        let check_facets = |facets: &[BoundaryFacet]| -> crate::Result<()> {
            for (i, f) in facets.iter().enumerate() {
                if f.nodes.len() != D {
                    return bad(format!(
                        "facet {i} has {} nodes, a facet in {D}D has {D}",
                        f.nodes.len()
                    ));
                }
                if let Some(n) = f.nodes.iter().find(|&&n| n as usize >= node_count) {
                    return bad(format!(
                        "facet {i}: node {n} out of range ({node_count} nodes)"
                    ));
                }
            }
            Ok(())
        };
        match self {
            Load::Traction { facets, traction } => {
                check_facets(facets)?;
                if !traction.iter().all(|c| c.is_finite()) {
                    return bad(format!("traction {:?} is not finite", traction.as_slice()));
                }
            }
            Load::Pressure { facets, pressure } => {
                check_facets(facets)?;
                if !pressure.is_finite() {
                    return bad(format!("pressure {pressure} is not finite"));
                }
            }
            Load::NodalForce { nodes, force } => {
                if let Some(n) = nodes.iter().find(|&&n| n as usize >= node_count) {
                    return bad(format!("node {n} out of range ({node_count} nodes)"));
                }
                if !force.iter().all(|c| c.is_finite()) {
                    return bad(format!("nodal force {:?} is not finite", force.as_slice()));
                }
            }
            Load::BodyAcceleration { acceleration } => {
                if !acceleration.iter().all(|c| c.is_finite()) {
                    return bad(format!(
                        "body acceleration {:?} is not finite",
                        acceleration.as_slice()
                    ));
                }
            }
        }
        Ok(())
    }

    /// Adds this load's nodal forces (for the given current and rest positions) to `forces`.
    pub fn accumulate(
        &self,
        rest: &[Vector<D>],
        current: &[Vector<D>],
        masses: &[f64],
        forces: &mut [Vector<D>],
    ) {
        let share = 1.0 / D as f64;
        match self {
            Load::Traction { facets, traction } => {
                for f in facets {
                    let area = facet_area_normal_at::<D>(rest, &f.nodes).norm();
                    let force = traction * (area * share);
                    for &n in &f.nodes {
                        forces[n as usize] += force;
                    }
                }
            }
            Load::Pressure { facets, pressure } => {
                for f in facets {
                    let force = facet_area_normal_at::<D>(current, &f.nodes) * (-pressure * share);
                    for &n in &f.nodes {
                        forces[n as usize] += force;
                    }
                }
            }
            Load::BodyAcceleration { acceleration } => {
                for (f, &m) in forces.iter_mut().zip(masses) {
                    *f += acceleration * m;
                }
            }
            Load::NodalForce { nodes, force } => {
                for &n in nodes {
                    forces[n as usize] += force;
                }
            }
        }
    }
}
