//! Boundary conditions: regions that select nodes and facets, and
//! constraints that pin or script the motion of nodes (per axis).

use super::mesh::{BoundaryFacet, SimplexMesh};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// A region of space, evaluated on rest positions.
#[derive(Debug, Clone, PartialEq)]
pub enum Region<const D: usize> {
    /// Axis-aligned box `[min, max]` (inclusive, with a tolerance of 1e-9 of its diagonal).
    Box { min: Vector<D>, max: Vector<D> },
    /// The closed half-space `(x - point) . normal >= 0` (tolerance 1e-9 |normal|
    /// scaled by the distance of `point` from the origin plus one).
    HalfSpace { point: Vector<D>, normal: Vector<D> },
    /// Every node.
    All,
    /// The nodes with these indices (ascending, no repeats).
    Nodes(Vec<u32>),
    /// A set of boundary facets: their nodes (ascending) and the facets,
    /// D nodes each, each facet's nodes ascending.
    Facets { nodes: Vec<u32>, facets: Vec<u32> },
}

impl<const D: usize> Region<D> {
    /// Whether node `n`, at rest position `x`, is in the region.
    pub fn contains(&self, n: u32, x: &Vector<D>) -> bool {
        match self {
            Region::Box { min, max } => {
                let tol = 1e-9 * (max - min).norm().max(1e-300);
                (0..D).all(|k| x[k] >= min[k] - tol && x[k] <= max[k] + tol)
            }
            Region::HalfSpace { point, normal } => {
                let tol = 1e-9 * normal.norm() * (1.0 + point.norm());
                (x - point).dot(normal) >= -tol
            }
            Region::All => true,
            Region::Nodes(nodes) | Region::Facets { nodes, .. } => nodes.binary_search(&n).is_ok(),
        }
    }

    /// Rest-position node indices inside the region, ascending.
    pub fn select_nodes(&self, mesh: &SimplexMesh<D>) -> Vec<u32>
    where
        Dim<D>: Spatial<D>,
    {
        (0..mesh.node_count() as u32)
            .filter(|&n| self.contains(n, &mesh.positions[n as usize]))
            .collect()
    }

    /// Boundary facets whose nodes all lie in the region; of a facet set,
    /// the boundary facets it lists.
    pub fn select_facets(&self, mesh: &SimplexMesh<D>) -> Vec<BoundaryFacet>
    where
        Dim<D>: Spatial<D>,
    {
        let listed: std::collections::HashSet<&[u32]> = match self {
            Region::Facets { facets, .. } => facets.chunks_exact(D).collect(),
            _ => Default::default(),
        };
        mesh.boundary_facets()
            .into_iter()
            .filter(|f| match self {
                Region::Facets { .. } => {
                    let mut sorted = f.nodes.clone();
                    sorted.sort_unstable();
                    listed.contains(sorted.as_slice())
                }
                _ => f
                    .nodes
                    .iter()
                    .all(|&n| self.contains(n, &mesh.positions[n as usize])),
            })
            .collect()
    }
}

/// Prescribed displacement of constrained nodes from their anchor positions.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion<const D: usize> {
    /// Stay at the anchor.
    Fixed,
    /// Move with constant velocity from t = 0.
    Linear { velocity: Vector<D> },
    /// Oscillate: `amplitude * sin(2 pi frequency t)`.
    Sinusoid {
        amplitude: Vector<D>,
        frequency: f64,
    },
    /// Piecewise-linear offsets through `(time, offset)` keys (held constant
    /// outside the keyed interval); times strictly increasing.
    Keyframes { keys: Vec<(f64, Vector<D>)> },
}

impl<const D: usize> Motion<D> {
    pub fn validate(&self) -> Result<()> {
        match self {
            Motion::Keyframes { keys } => {
                if keys.is_empty() {
                    return Err(PiolaError::InvalidInput(
                        "keyframe motion needs at least one key".into(),
                    ));
                }
                check_keys("keyframe", keys, |v| v.iter().all(|c| c.is_finite()))
            }
            Motion::Sinusoid {
                amplitude,
                frequency,
            } => {
                if frequency.is_finite() && amplitude.iter().all(|c| c.is_finite()) {
                    Ok(())
                } else {
                    Err(PiolaError::InvalidInput(format!(
                        "sinusoid amplitude {:?} and frequency {frequency} must be finite",
                        amplitude.as_slice()
                    )))
                }
            }
            Motion::Linear { velocity } if !velocity.iter().all(|c| c.is_finite()) => {
                Err(PiolaError::InvalidInput(format!(
                    "velocity {:?} is not finite",
                    velocity.as_slice()
                )))
            }
            _ => Ok(()),
        }
    }

    /// Offset from the anchor at time t.
    pub fn offset(&self, t: f64) -> Vector<D> {
        match self {
            Motion::Fixed => Vector::<D>::zeros(),
            Motion::Linear { velocity } => velocity * t,
            Motion::Sinusoid {
                amplitude,
                frequency,
            } => amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin(),
            Motion::Keyframes { keys } => {
                let first = keys[0];
                let last = keys[keys.len() - 1];
                if t <= first.0 {
                    return first.1;
                }
                if t >= last.0 {
                    return last.1;
                }
                let i = keys.partition_point(|k| k.0 <= t) - 1;
                let (t0, a) = keys[i];
                let (t1, b) = keys[i + 1];
                a + (b - a) * ((t - t0) / (t1 - t0))
            }
        }
    }
}

/// Nodes whose listed axes follow a motion; the other axes stay free.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint<const D: usize> {
    pub nodes: Vec<u32>,
    pub axes: [bool; D],
    pub motion: Motion<D>,
}

impl<const D: usize> Constraint<D> {
    /// All axes of the nodes fixed in place.
    pub fn pin(nodes: Vec<u32>) -> Self {
        Self {
            nodes,
            axes: [true; D],
            motion: Motion::Fixed,
        }
    }
}

/// Checks `(time, value)` keys: finite, strictly increasing times and
/// finite values (`what` names them in the error).
pub(crate) fn check_keys<T>(
    what: &str,
    keys: &[(f64, T)],
    finite: impl Fn(&T) -> bool,
) -> Result<()> {
    if let Some((i, _)) = keys
        .iter()
        .enumerate()
        .find(|(_, (t, v))| !t.is_finite() || !finite(v))
    {
        return Err(PiolaError::InvalidInput(format!(
            "{what} key {i} is not finite"
        )));
    }
    for (i, w) in keys.windows(2).enumerate() {
        if w[1].0 <= w[0].0 {
            return Err(PiolaError::InvalidInput(format!(
                "{what} key times must increase strictly (key {i} at {} then key {} at {})",
                w[0].0,
                i + 1,
                w[1].0
            )));
        }
    }
    Ok(())
}
