//! The barrier's contacts at a state, for looking at them: every primitive
//! pair closer than `dhat` (the pairs whose barrier acts), with where and
//! along which direction it pushes.

use super::candidates::{find_candidates, ObstacleTrees};
use super::collision_mesh::CollisionMesh;
use super::distance::{closest_vector_weights, distance_squared};
use crate::dim::{Dim, Spatial, Vector};

/// One active pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierContact<const D: usize> {
    /// The point of the pair's first primitive (the point of a point–face
    /// pair, the nearest point of the first edge) nearest the second.
    pub point: Vector<D>,
    /// Unit vector from the second primitive's nearest point to `point`:
    /// the direction the barrier pushes the first primitive.
    pub normal: Vector<D>,
    pub distance: f64,
}

/// The pairs of `mesh` at positions `x` closer than `dhat`, in the order of
/// [`find_candidates`] (the same for any thread count).
pub fn barrier_contacts<const D: usize>(
    mesh: &CollisionMesh<D>,
    x: &[Vector<D>],
    dhat: f64,
) -> Vec<BarrierContact<D>>
where
    Dim<D>: Spatial<D>,
{
    let obstacles = ObstacleTrees::new(mesh, x, dhat);
    find_candidates(mesh, x, None, &obstacles)
        .into_iter()
        .filter_map(|c| {
            let p = c.points(x);
            let form = c.kind.form(&p);
            let d2 = distance_squared(&form, &p);
            if !(d2 < dhat * dhat && d2 > 0.0) {
                return None;
            }
            // r = sum w_a x_a = S (a - b) with a, b the nearest points of the
            // two primitives and S = +-1 the sum of the first one's weights.
            let w = closest_vector_weights(&form, &p);
            let r: Vector<D> = (0..4).map(|a| p[a] * w[a]).sum();
            let first = c.kind.first_side();
            let side: f64 = w[..first].iter().sum();
            let point = (0..first).map(|a| p[a] * w[a]).sum::<Vector<D>>() / side;
            Some(BarrierContact {
                point,
                normal: r * side.signum() / r.norm(),
                distance: d2.sqrt(),
            })
        })
        .collect()
}
