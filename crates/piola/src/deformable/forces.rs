//! Elastic and viscous node forces, `G = P B` (Teran et al. 2003), and their
//! differentials.
//!
//! The element pass writes the D + 1 node forces of element e to slots
//! `e * (D + 1) ..`; the node pass sums each node's slots in the fixed order
//! of its incidence list. No float sum depends on the thread schedule, so the
//! result is bitwise identical for any number of threads.

use rayon::prelude::*;

use super::body::{edge_matrix, DeformableModel};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::material::{Material, MaterialPoint, MaterialVisitor};

/// Elements per parallel work item: large enough to amortise scheduling,
/// small enough to balance two to eight threads on the standard beam.
pub const ELEMENT_CHUNK: usize = 512;
/// Nodes per parallel work item of the node pass.
pub const NODE_CHUNK: usize = 1024;

/// Writes the node forces `G = (P(F) + P_d(F, F_dot)) B` of every element to
/// `slots` (length `elements * (D + 1)`); slot `e * (D + 1) + a` holds the
/// force on local node a.
pub fn element_forces<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    v: &[Vector<D>],
    activations: &[f64],
    slots: &mut [Vector<D>],
) where
    Dim<D>: Spatial<D>,
{
    model.material.visit(ElementForcePass {
        model,
        x,
        v,
        activations,
        slots,
    });
}

struct ElementForcePass<'a, const D: usize> {
    model: &'a DeformableModel<D>,
    x: &'a [Vector<D>],
    v: &'a [Vector<D>],
    activations: &'a [f64],
    slots: &'a mut [Vector<D>],
}

impl<const D: usize> MaterialVisitor<D> for ElementForcePass<'_, D>
where
    Dim<D>: Spatial<D>,
{
    type Output = ();

    fn visit<M: Material<D>>(self, material: &M) {
        let Self {
            model,
            x,
            v,
            activations,
            slots,
        } = self;
        let k = D + 1;
        let viscous = model.damping.is_viscous();
        slots
            .par_chunks_mut(ELEMENT_CHUNK * k)
            .enumerate()
            .for_each(|(chunk, out)| {
                let first = chunk * ELEMENT_CHUNK;
                for (i, g) in out.chunks_exact_mut(k).enumerate() {
                    let e = first + i;
                    let nodes = model.mesh.element(e);
                    let f = edge_matrix::<D>(nodes, x) * model.dm_inv[e];
                    let point = MaterialPoint {
                        fiber: model.fibers[e],
                        activation: activations[e],
                    };
                    let mut p = material.first_piola(&f, &point);
                    if viscous {
                        let f_dot = edge_matrix::<D>(nodes, v) * model.dm_inv[e];
                        p += model.damping.first_piola(&f, &f_dot);
                    }
                    write_node_forces(&(p * model.b[e]), g);
                }
            });
    }
}

/// Columns of `G` are the forces on nodes 1..D; node 0 gets minus their sum.
#[inline(always)]
pub fn write_node_forces<const D: usize>(g: &Matrix<D>, out: &mut [Vector<D>]) {
    let mut sum = Vector::<D>::zeros();
    for a in 0..D {
        let col = g.column(a).into_owned();
        sum += col;
        out[a + 1] = col;
    }
    out[0] = -sum;
}

/// Sum of node n's element slots, in incidence order.
#[inline(always)]
pub fn gather_node<const D: usize>(
    model: &DeformableModel<D>,
    slots: &[Vector<D>],
    n: usize,
) -> Vector<D> {
    let range = model.incidence_start[n] as usize..model.incidence_start[n + 1] as usize;
    let mut f = Vector::<D>::zeros();
    for &s in &model.incidence[range] {
        f += slots[s as usize];
    }
    f
}

/// Internal (elastic + viscous) node forces into `forces` (overwritten).
pub fn internal_forces<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    v: &[Vector<D>],
    activations: &[f64],
    slots: &mut [Vector<D>],
    forces: &mut [Vector<D>],
) where
    Dim<D>: Spatial<D>,
{
    element_forces(model, x, v, activations, slots);
    forces
        .par_chunks_mut(NODE_CHUNK)
        .enumerate()
        .for_each(|(chunk, out)| {
            for (i, f) in out.iter_mut().enumerate() {
                *f = gather_node(model, slots, chunk * NODE_CHUNK + i);
            }
        });
}

/// The force differential `df = -K dx` of the elastic forces at x
/// (no damping), evaluated matrix-free: `dF = dDs Dm^-1`, `dG = dP(F; dF) B`.
pub fn elastic_force_differential<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    dx: &[Vector<D>],
    activations: &[f64],
) -> Vec<Vector<D>>
where
    Dim<D>: Spatial<D>,
{
    let k = D + 1;
    let mut slots = vec![Vector::<D>::zeros(); model.element_count() * k];
    for e in 0..model.element_count() {
        let nodes = model.mesh.element(e);
        let f = model.deformation_gradient(e, x);
        let df = edge_matrix::<D>(nodes, dx) * model.dm_inv[e];
        let point = MaterialPoint {
            fiber: model.fibers[e],
            activation: activations[e],
        };
        let dp = model.material.first_piola_differential(&f, &df, &point);
        write_node_forces(&(dp * model.b[e]), &mut slots[e * k..(e + 1) * k]);
    }
    (0..model.node_count())
        .map(|n| gather_node(model, &slots, n))
        .collect()
}
