//! Elastic and viscous node forces `G = P B`, `B = -V Dm^-T` (Teran et al.
//! 2003), accumulated deterministically.
//!
//! The elements are cut into fixed blocks of consecutive elements (see
//! [`ElementBlock`]); each block scatters its node forces, in element
//! order, into a private buffer with a row per node it touches; then every
//! node sums the buffers that hold it in block order. Blocks depend
//! on the mesh alone, so every float sum happens in the same order whatever
//! the number of threads, and the result is bitwise reproducible.

use pulp::WithSimd;
use rayon::prelude::*;

use super::body::{edge_matrix, DeformableModel, ElementBlock};
use super::rest_lanes::RestGroup;
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::linalg::lanes::{MatrixLanes, LANES};
use crate::material::{Material, MaterialPoint, MaterialVisitor};

/// Nodes per parallel work item of the node pass: small enough that the
/// standard beam (4,961 nodes) splits into ~20 items and balances over threads.
pub const NODE_CHUNK: usize = 256;

/// A node force in a block buffer, padded to four components (32 bytes,
/// one AVX vector): the scatter updates a node with one vector load, add
/// and store instead of two of each (x, y, then z), and halves the stores
/// that bound it. The padding components stay zero.
type PaddedForce = [f64; 4];

/// Per-block force buffers, allocated once per body.
#[derive(Debug, Clone)]
pub struct ForceScratch<const D: usize> {
    buffers: Vec<Vec<PaddedForce>>,
    /// Per chunk of [`NODE_CHUNK`] nodes, the buffer rows of its nodes, in
    /// block order: (block, first row, end row).
    chunk_rows: Vec<Vec<(u32, u32, u32)>>,
}

impl<const D: usize> ForceScratch<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(model: &DeformableModel<D>) -> Self {
        let mut chunk_rows = vec![Vec::new(); model.mesh.positions.len().div_ceil(NODE_CHUNK)];
        for (b, block) in model.blocks.iter().enumerate() {
            let touched = &block.touched;
            let mut lo = 0;
            while lo < touched.len() {
                let chunk = touched[lo] as usize / NODE_CHUNK;
                let end = ((chunk + 1) * NODE_CHUNK) as u32;
                let hi = lo + touched[lo..].partition_point(|&n| n < end);
                chunk_rows[chunk].push((b as u32, lo as u32, hi as u32));
                lo = hi;
            }
        }
        Self {
            buffers: model
                .blocks
                .iter()
                .map(|b| vec![[0.0; 4]; b.touched.len()])
                .collect(),
            chunk_rows,
        }
    }
}

/// Sums `G_e = P_e B_e` over all elements into `out` (overwritten).
///
/// The elements of a block are taken [`LANES`] at a time: `forces(e0, n,
/// Ds, rest)` gives the node forces `G = P B` (columns: nodes 1..D) of
/// elements `e0 .. e0 + n` from their edge matrices and rest data (`n <=
/// LANES`; the remaining lanes of a short last group hold `Ds = I` and zero
/// rest volume, and their forces are ignored). Lane-wise arithmetic
/// vectorises, and every lane is computed exactly as a lone element would
/// be, so the grouping does not change a bit of the result.
pub fn accumulate_forces<const D: usize, S>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    scratch: &mut ForceScratch<D>,
    out: &mut [Vector<D>],
    forces: S,
) where
    Dim<D>: Spatial<D>,
    S: Fn(usize, usize, &MatrixLanes<D>, RestGroup<'_, D>) -> MatrixLanes<D> + Sync,
{
    accumulate_forces_on(InstructionSet::Best, model, x, scratch, out, forces);
}

/// Which instructions the element loop of [`accumulate_forces`] runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InstructionSet {
    /// The build's baseline (SSE2 on x86-64).
    Baseline,
    /// The widest this CPU offers that `pulp` (the SIMD dispatch faer
    /// uses) knows: AVX2 on x86-64 machines that have it.
    Best,
}

/// [`accumulate_forces`] with the element loop on the given instructions.
///
/// The loop is compiled once per instruction set and chosen at run time,
/// so one portable binary uses AVX2 where the CPU has it (four lanes per
/// instruction instead of two). The lanes do the same IEEE operations on
/// every set and Rust never fuses `a * b + c` into an FMA on its own, so
/// the forces are bitwise the same whichever runs (a test checks it).
pub fn accumulate_forces_on<const D: usize, S>(
    instructions: InstructionSet,
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    scratch: &mut ForceScratch<D>,
    out: &mut [Vector<D>],
    forces: S,
) where
    Dim<D>: Spatial<D>,
    S: Fn(usize, usize, &MatrixLanes<D>, RestGroup<'_, D>) -> MatrixLanes<D> + Sync,
{
    let blocks = &model.blocks;
    scratch
        .buffers
        .par_iter_mut()
        .zip(blocks.par_iter())
        .for_each(|(buffer, block)| {
            let block_loop = BlockForces {
                model,
                x,
                block,
                buffer,
                forces: &forces,
            };
            match instructions {
                InstructionSet::Baseline => block_loop.with_simd(pulp::Scalar),
                InstructionSet::Best => pulp::Arch::new().dispatch(block_loop),
            }
        });
    let buffers = &scratch.buffers;
    out.par_chunks_mut(NODE_CHUNK)
        .zip(scratch.chunk_rows.par_iter())
        .enumerate()
        .for_each(|(chunk, (forces, rows))| {
            let first = (chunk * NODE_CHUNK) as u32;
            forces.fill(Vector::<D>::zeros());
            for &(b, lo, hi) in rows {
                let (lo, hi) = (lo as usize, hi as usize);
                let (touched, buffer) = (&blocks[b as usize].touched, &buffers[b as usize]);
                for (&n, s) in touched[lo..hi].iter().zip(&buffer[lo..hi]) {
                    forces[(n - first) as usize] += Vector::<D>::from_fn(|i, _| s[i]);
                }
            }
        });
}

/// A force closure for [`accumulate_forces`] from a stress closure that
/// takes a single element, `stress(e, F_e)`, evaluated lane by lane.
pub fn per_element<const D: usize>(
    stress: impl Fn(usize, &Matrix<D>) -> Matrix<D> + Sync,
) -> impl Fn(usize, usize, &MatrixLanes<D>, RestGroup<'_, D>) -> MatrixLanes<D> + Sync {
    #[inline(always)]
    move |e0, count, ds, rest| {
        let f = rest.edges.deformation_gradient(ds);
        let mut p = MatrixLanes::ZERO;
        for l in 0..count {
            p.set_lane(l, &stress(e0 + l, &f.lane(l)));
        }
        rest.edges.node_forces(&p)
    }
}

/// The element loop of one block, as a `pulp` operation: `dispatch` runs
/// it compiled with the widest instructions the CPU has (the `simd` token
/// itself is not used: the lane loops vectorise on their own once those
/// instructions are enabled, provided everything is inlined into it).
struct BlockForces<'a, const D: usize, S> {
    model: &'a DeformableModel<D>,
    x: &'a [Vector<D>],
    block: &'a ElementBlock,
    buffer: &'a mut [PaddedForce],
    forces: &'a S,
}

impl<const D: usize, S> pulp::WithSimd for BlockForces<'_, D, S>
where
    Dim<D>: Spatial<D>,
    S: Fn(usize, usize, &MatrixLanes<D>, RestGroup<'_, D>) -> MatrixLanes<D>,
{
    type Output = ();

    #[inline(always)]
    fn with_simd<Simd: pulp::Simd>(self, _: Simd) {
        let Self {
            model,
            x,
            block,
            buffer,
            forces,
        } = self;
        buffer.fill([0.0; 4]);
        let (start, end) = (block.elements.0 as usize, block.elements.1 as usize);
        let mut stage = [MatrixLanes::<D>::identity(); STAGE_GROUPS];
        for s0 in (start..end).step_by(LANES * STAGE_GROUPS) {
            let s1 = end.min(s0 + LANES * STAGE_GROUPS);
            let connectivity = &model.mesh.elements[s0 * (D + 1)..s1 * (D + 1)];
            let rows = &block.rows[(s0 - start) * (D + 1)..(s1 - start) * (D + 1)];
            if (s1 - s0) % LANES != 0 {
                // The mesh's short last group: its padding lanes hold Ds = I.
                stage[(s1 - s0) / LANES] = MatrixLanes::identity();
            }
            // 1. Gather Ds element by element.
            for (e, nodes) in connectivity.chunks_exact(D + 1).enumerate() {
                stage[e / LANES].set_lane(e % LANES, &edge_matrix::<D>(nodes, x));
            }
            // 2. The node forces G = P B (columns: nodes 1..D) from Ds and
            // the rest data, group by group.
            for (g, e0) in (s0..s1).step_by(LANES).enumerate() {
                let rest = RestGroup {
                    edges: &model.rest_lanes[e0 / LANES],
                    metric: &model.metric_lanes[e0 / LANES],
                };
                stage[g] = forces(e0, LANES.min(end - e0), &stage[g], rest);
            }
            // 3. Scatter G element by element, in element order.
            for (e, rows) in rows.chunks_exact(D + 1).enumerate() {
                let (g, l) = (&stage[e / LANES], e % LANES);
                let mut sum = [0.0; 4];
                for a in 0..D {
                    let col: PaddedForce =
                        std::array::from_fn(|i| if i < D { g.0[a][i][l] } else { 0.0 });
                    let node = &mut buffer[rows[a + 1] as usize];
                    for i in 0..4 {
                        sum[i] += col[i];
                        node[i] += col[i];
                    }
                }
                let node = &mut buffer[rows[0] as usize];
                for i in 0..4 {
                    node[i] -= sum[i];
                }
            }
        }
    }
}

/// Lane groups per stage of the block loop. The loop runs in three passes
/// over a stage (gather Ds, stress and G, scatter) rather than one pass per
/// group: the gather writes Ds one element (one lane) at a time and the
/// stress pass reads it a whole vector at a time, and a vector load that
/// overlaps several pending scalar stores cannot be forwarded from them and
/// stalls until they reach the cache; a stage of 32 elements gives them time
/// to. Measured on the standard beam (paired runs, LANES = 8): 4.39e7
/// against 4.18e7 tet-evals/s unstaged; the 2.3 KB of stage stays in L1.
const STAGE_GROUPS: usize = 4;

/// Internal node forces (elastic plus viscous damping) into `out`.
pub fn internal_forces<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    v: &[Vector<D>],
    activations: &[f64],
    scratch: &mut ForceScratch<D>,
    out: &mut [Vector<D>],
) where
    Dim<D>: Spatial<D>,
{
    internal_forces_on(InstructionSet::Best, model, x, v, activations, scratch, out);
}

/// [`internal_forces`] with the element loop on the given instructions.
pub fn internal_forces_on<const D: usize>(
    instructions: InstructionSet,
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    v: &[Vector<D>],
    activations: &[f64],
    scratch: &mut ForceScratch<D>,
    out: &mut [Vector<D>],
) where
    Dim<D>: Spatial<D>,
{
    model.material.visit(InternalForces {
        instructions,
        model,
        x,
        v,
        activations,
        scratch,
        out,
    });
}

/// The explicit force pass, monomorphised per material model.
struct InternalForces<'a, const D: usize> {
    instructions: InstructionSet,
    model: &'a DeformableModel<D>,
    x: &'a [Vector<D>],
    v: &'a [Vector<D>],
    activations: &'a [f64],
    scratch: &'a mut ForceScratch<D>,
    out: &'a mut [Vector<D>],
}

impl<const D: usize> MaterialVisitor<D> for InternalForces<'_, D>
where
    Dim<D>: Spatial<D>,
{
    type Output = ();

    fn visit<M: Material<D>>(self, material: &M) {
        let Self {
            instructions,
            model,
            x,
            v,
            activations,
            scratch,
            out,
        } = self;
        let damping = model.damping;
        if damping.is_viscous() {
            // `inline(always)`: only code inlined into the loop of
            // `accumulate_forces_on` gets its wider instructions.
            accumulate_forces_on(
                instructions,
                model,
                x,
                scratch,
                out,
                #[inline(always)]
                |e0, count, ds, rest| {
                    let f = &rest.edges.deformation_gradient(ds);
                    let points = material_points(material, model, activations, e0, count);
                    let mut p = material.first_piola_lanes(f, &points);
                    for l in 0..count {
                        let e = e0 + l;
                        let f_dot = edge_matrix::<D>(model.mesh.element(e), v) * model.dm_inv[e];
                        p.set_lane(l, &(p.lane(l) + damping.first_piola(&f.lane(l), &f_dot)));
                    }
                    rest.edges.node_forces(&p)
                },
            );
        } else {
            accumulate_forces_on(
                instructions,
                model,
                x,
                scratch,
                out,
                #[inline(always)]
                |e0, count, ds, rest| {
                    let points = material_points(material, model, activations, e0, count);
                    material.node_forces_lanes(ds, rest, &points)
                },
            );
        }
    }
}

/// The material points of elements `e0 .. e0 + count` (defaults in the
/// unused lanes, and everywhere for models that ignore them).
#[inline(always)]
fn material_points<const D: usize, M: Material<D>>(
    material: &M,
    model: &DeformableModel<D>,
    activations: &[f64],
    e0: usize,
    count: usize,
) -> [MaterialPoint<D>; LANES]
where
    Dim<D>: Spatial<D>,
{
    std::array::from_fn(|l| {
        if material.uses_material_point() && l < count {
            MaterialPoint {
                fiber: model.fibers[e0 + l],
                activation: activations[e0 + l],
            }
        } else {
            MaterialPoint::default()
        }
    })
}

/// The D + 1 node forces of one element (elastic only), node order as in the mesh.
pub fn element_node_forces<const D: usize>(
    model: &DeformableModel<D>,
    e: usize,
    x: &[Vector<D>],
    activation: f64,
) -> Vec<Vector<D>>
where
    Dim<D>: Spatial<D>,
{
    let f = model.deformation_gradient(e, x);
    let p = model.material.first_piola(
        &f,
        &MaterialPoint {
            fiber: model.fibers[e],
            activation,
        },
    );
    let g = p * model.b(e);
    let mut out = vec![Vector::<D>::zeros(); D + 1];
    for a in 0..D {
        let col = g.column(a).into_owned();
        out[a + 1] = col;
        out[0] -= col;
    }
    out
}

/// The force differential `df = -K dx` of the elastic forces at x (no
/// damping), matrix-free: `dF = dDs Dm^-1`, `dG = dP(F; dF) B`.
pub fn elastic_force_differential<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    dx: &[Vector<D>],
    activations: &[f64],
) -> Vec<Vector<D>>
where
    Dim<D>: Spatial<D>,
{
    let mut scratch = ForceScratch::new(model);
    let mut out = vec![Vector::<D>::zeros(); model.node_count()];
    let differential = per_element(|e, f| {
        let df = edge_matrix::<D>(model.mesh.element(e), dx) * model.dm_inv[e];
        let point = MaterialPoint {
            fiber: model.fibers[e],
            activation: activations[e],
        };
        model.material.first_piola_differential(f, &df, &point)
    });
    accumulate_forces(model, x, &mut scratch, &mut out, differential);
    out
}
