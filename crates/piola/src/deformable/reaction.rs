//! Reactions at constraints: the force and moment each constraint exerts
//! on its body, summed over the constrained axes of its nodes.

use super::body::DeformableModel;
use crate::dim::{Dim, Spatial, Vector};

/// The resultant a constraint exerts on its body (N; N/m in 2D): force, and
/// moment about the set's reaction point at the current positions (3D
/// vectors; in 2D the force's z and the moment's x and y are 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reaction {
    pub force: [f64; 3],
    pub moment: [f64; 3],
}

/// The reaction of each constraint set of `body` (in order; see
/// [`super::DeformableDesc::constraint_sets`]) from `balance`, the per-node
/// momentum balance `m a - f_int - f_ext` of the last solve (the gradient
/// of its potential), at positions `x`: on a constrained axis it is the
/// force the constraint supplies. An axis named by two sets counts in both.
/// They are written into `out` (resized, so a reused vector does not
/// allocate).
pub fn reactions<const D: usize>(
    body: &DeformableModel<D>,
    x: &[Vector<D>],
    balance: &[Vector<D>],
    out: &mut Vec<Reaction>,
) where
    Dim<D>: Spatial<D>,
{
    let sets = body.constraint_sets.last().map_or(0, |&s| s as usize + 1);
    out.clear();
    out.resize(sets, Reaction::default());
    for (c, &set) in body.constraints.iter().zip(&body.constraint_sets) {
        let r = &mut out[set as usize];
        for &n in &c.nodes {
            let n = n as usize;
            let mut f = [0.0; 3];
            for (k, _) in c.axes.iter().enumerate().filter(|(_, &on)| on) {
                f[k] = balance[n][k];
            }
            let mut p = [0.0; 3];
            p[..D].copy_from_slice((x[n] - body.reaction_points[set as usize]).as_slice());
            let m = [
                p[1] * f[2] - p[2] * f[1],
                p[2] * f[0] - p[0] * f[2],
                p[0] * f[1] - p[1] * f[0],
            ];
            for k in 0..3 {
                r.force[k] += f[k];
                r.moment[k] += m[k];
            }
        }
    }
}
