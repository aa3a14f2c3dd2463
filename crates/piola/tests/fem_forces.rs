//! Mesh-level force checks for every constitutive model: node forces are
//! minus the gradient of the mesh energy, the force differential is the
//! derivative of the forces, and every element exerts zero net force and
//! (for rotation-invariant models) zero net torque. 2D and 3D.

use crate::common;

use common::Rng;
use piola::deformable::forces::{
    elastic_force_differential, element_node_forces, internal_forces, internal_forces_on,
    ForceScratch, InstructionSet,
};
use piola::deformable::{Damping, DeformableDesc, DeformableModel, SimplexMesh};
use piola::material::{
    Corotated, Lame, LinearIsotropic, MaterialModel, Muscle, NeoHookean, StVenantKirchhoff,
    StableNeoHookean,
};
use piola::{Dim, Spatial, Vector};

fn models() -> Vec<(&'static str, MaterialModel, bool)> {
    let lame = Lame::from_young_poisson(1e4, 0.35).unwrap();
    vec![
        (
            "linear",
            MaterialModel::LinearIsotropic(LinearIsotropic::new(lame)),
            false,
        ),
        (
            "stvk",
            MaterialModel::StVenantKirchhoff(StVenantKirchhoff::new(lame)),
            true,
        ),
        (
            "corotated",
            MaterialModel::Corotated(Corotated::new(lame)),
            true,
        ),
        (
            "neo-hookean",
            MaterialModel::NeoHookean(NeoHookean::new(lame)),
            true,
        ),
        (
            "stable-neo-hookean",
            MaterialModel::StableNeoHookean(StableNeoHookean::new(lame).unwrap()),
            true,
        ),
        (
            "muscle",
            MaterialModel::Muscle(Muscle::new(lame, 0.3, 2e3).unwrap()),
            true,
        ),
    ]
}

fn perturbed<const D: usize>(
    body: &DeformableModel<D>,
    rng: &mut Rng,
    amount: f64,
) -> Vec<Vector<D>> {
    body.mesh
        .positions
        .iter()
        .map(|p| p + rng.vector::<D>() * amount)
        .collect()
}

/// A body of `mesh` with a random fiber direction per element (used by the
/// muscle model, ignored by the others).
fn desc_with_fibers<const D: usize>(
    name: &str,
    mesh: &SimplexMesh<D>,
    material: MaterialModel,
    rng: &mut Rng,
) -> DeformableDesc<D>
where
    Dim<D>: Spatial<D>,
{
    let mut desc = DeformableDesc::new(name, mesh.clone(), material, 1.0);
    desc.fibers = Some(
        (0..mesh.element_count())
            .map(|_| rng.vector::<D>())
            .collect(),
    );
    desc
}

fn check_mesh<const D: usize>(mesh: SimplexMesh<D>, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    for (name, material, rotation_invariant) in models() {
        let body = DeformableModel::new(desc_with_fibers(name, &mesh, material, &mut rng)).unwrap();
        let acts: Vec<f64> = (0..body.element_count())
            .map(|_| 0.5 + 0.5 * rng.uniform())
            .collect();
        let x = perturbed(&body, &mut rng, 0.08);
        let v = vec![Vector::<D>::zeros(); x.len()];
        let mut scratch = ForceScratch::new(&body);
        let mut f = vec![Vector::<D>::zeros(); x.len()];
        internal_forces(&body, &x, &v, &acts, &mut scratch, &mut f);
        let scale = f.iter().map(|g| g.norm()).fold(0.0, f64::max);
        // Forces are minus the energy gradient (central differences, h = 1e-6:
        // truncation ~h^2 |psi'''| and rounding ~1e-16 |E| / h, both < 1e-7 of the scale).
        let h = 1e-6;
        for n in 0..x.len() {
            for k in 0..D {
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[n][k] += h;
                xm[n][k] -= h;
                let fd = -(body.potential_energy(&xp, &acts) - body.potential_energy(&xm, &acts))
                    / (2.0 * h);
                assert!(
                    (fd - f[n][k]).abs() < 1e-6 * scale,
                    "{name} D={D} node {n} axis {k}: fd {fd} force {}",
                    f[n][k]
                );
            }
        }
        // The force differential is the directional derivative of the forces.
        let dx: Vec<Vector<D>> = (0..x.len()).map(|_| rng.vector::<D>()).collect();
        let df = elastic_force_differential(&body, &x, &dx, &acts);
        let (mut fp, mut fm) = (f.clone(), f.clone());
        let xp: Vec<Vector<D>> = x.iter().zip(&dx).map(|(a, b)| a + b * h).collect();
        let xm: Vec<Vector<D>> = x.iter().zip(&dx).map(|(a, b)| a - b * h).collect();
        internal_forces(&body, &xp, &v, &acts, &mut scratch, &mut fp);
        internal_forces(&body, &xm, &v, &acts, &mut scratch, &mut fm);
        let df_scale = df.iter().map(|g| g.norm()).fold(0.0, f64::max);
        for n in 0..x.len() {
            let fd = (fp[n] - fm[n]) / (2.0 * h);
            assert!(
                (fd - df[n]).norm() < 1e-6 * df_scale,
                "{name} D={D} differential at node {n}"
            );
        }
        // Each element: zero net force, and zero net torque when P F^T is symmetric.
        for (e, &activation) in acts.iter().enumerate() {
            let g = element_node_forces(&body, e, &x, activation);
            let nodes = body.mesh.element(e);
            let net: Vector<D> = g.iter().sum();
            let mag: f64 = g.iter().map(|gi| gi.norm()).sum::<f64>().max(1e-300);
            assert!(net.norm() < 1e-13 * mag, "{name} element {e}: net force");
            if rotation_invariant {
                // Torque as the antisymmetric part of sum x_a g_a^T.
                let mut t = piola::Matrix::<D>::zeros();
                for (a, ga) in g.iter().enumerate() {
                    t += x[nodes[a] as usize] * ga.transpose();
                }
                let torque = (t - t.transpose()).norm();
                let lever = x[nodes[0] as usize].norm() + 1.0;
                assert!(
                    torque < 1e-12 * mag * lever,
                    "{name} element {e}: net torque {torque}"
                );
            }
        }
    }
}

#[test]
fn forces_are_energy_gradients_with_zero_net_force_and_torque_3d() {
    check_mesh(common::grid3([0.3, 0.2, 0.2], [3, 2, 2]), 21);
}

#[test]
fn forces_are_energy_gradients_with_zero_net_force_and_torque_2d() {
    check_mesh(common::grid2([0.3, 0.2], [3, 2]), 22);
}

/// The force loop runs on the widest instructions the CPU has (AVX2 on
/// most x86-64 machines) and on the build's baseline otherwise: both must
/// give bitwise the same forces, for every model, with damping, and with
/// inverted elements taking the lane-by-lane path. (On a CPU without AVX2
/// both runs take the baseline and the test checks nothing more than
/// determinism.)
fn check_instruction_sets<const D: usize>(mesh: SimplexMesh<D>, seed: u64)
where
    Dim<D>: Spatial<D>,
{
    let mut rng = Rng::new(seed);
    for (name, material, _) in models() {
        let mut desc = desc_with_fibers(name, &mesh, material, &mut rng);
        desc.damping =
            Damping::stiffness_proportional(1e-3, Lame::from_young_poisson(1e4, 0.35).unwrap());
        let body = DeformableModel::new(desc).unwrap();
        let acts: Vec<f64> = (0..body.element_count()).map(|_| rng.uniform()).collect();
        let v: Vec<Vector<D>> = (0..body.node_count()).map(|_| rng.vector::<D>()).collect();
        // Mildly deformed (the vectorised fast path), then scrambled (many
        // inverted and collapsed elements).
        for amount in [0.005, 0.3] {
            let x = perturbed(&body, &mut rng, amount);
            let mut scratch = ForceScratch::new(&body);
            let mut forces = |instructions| {
                let mut f = vec![Vector::<D>::zeros(); x.len()];
                internal_forces_on(instructions, &body, &x, &v, &acts, &mut scratch, &mut f);
                f
            };
            let baseline = forces(InstructionSet::Baseline);
            assert!(baseline.iter().any(|f| f.norm() > 0.0), "{name}: no force");
            assert_eq!(
                baseline,
                forces(InstructionSet::Best),
                "{name} D={D} amount {amount}"
            );
        }
    }
}

#[test]
fn forces_are_bitwise_the_same_on_every_instruction_set_3d() {
    // 5 x 4 x 3 cells: 360 tets, several groups of four and a short last one.
    check_instruction_sets(common::grid3([0.5, 0.4, 0.3], [5, 4, 3]), 23);
}

#[test]
fn forces_are_bitwise_the_same_on_every_instruction_set_2d() {
    check_instruction_sets(common::grid2([0.5, 0.4], [5, 3]), 24);
}

#[test]
fn forces_do_not_depend_on_the_node_numbering_and_block_buffers_hold_only_touched_nodes() {
    // 24,000 tets in 12 blocks, its nodes renumbered at random: every block
    // then spans nearly all nodes, but touches a few hundred.
    let mesh = common::grid3([0.4, 0.1, 0.1], [40, 10, 10]);
    let mut rng = Rng::new(31);
    let n = mesh.positions.len();
    let mut new_index: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = ((rng.uniform() * 0.5 + 0.5) * (i + 1) as f64) as usize % (i + 1);
        new_index.swap(i, j);
    }
    let mut positions = vec![Vector::<3>::zeros(); n];
    for (old, &new) in new_index.iter().enumerate() {
        positions[new as usize] = mesh.positions[old];
    }
    let elements = mesh
        .elements
        .iter()
        .map(|&e| new_index[e as usize])
        .collect();
    let shuffled = SimplexMesh::new(positions, elements).unwrap();
    let material =
        MaterialModel::NeoHookean(NeoHookean::new(Lame::from_young_poisson(1e5, 0.3).unwrap()));
    let body = |mesh: &SimplexMesh<3>| {
        DeformableModel::new(DeformableDesc::new("beam", mesh.clone(), material, 1.0)).unwrap()
    };
    let (sorted, shuffled) = (body(&mesh), body(&shuffled));
    let x = perturbed(&sorted, &mut rng, 0.002);
    let mut x_shuffled = vec![Vector::<3>::zeros(); n];
    for (old, &new) in new_index.iter().enumerate() {
        x_shuffled[new as usize] = x[old];
    }
    let forces = |body: &DeformableModel<3>, x: &[Vector<3>]| {
        let mut f = vec![Vector::<3>::zeros(); n];
        let (v, acts) = (
            vec![Vector::<3>::zeros(); n],
            vec![0.0; body.element_count()],
        );
        internal_forces(body, x, &v, &acts, &mut ForceScratch::new(body), &mut f);
        f
    };
    let (f, f_shuffled) = (forces(&sorted, &x), forces(&shuffled, &x_shuffled));
    assert!(f.iter().any(|g| g.norm() > 0.0));
    // Each node sums its elements' forces in element order, block by
    // block, whatever its number: bitwise the same forces.
    for (old, &new) in new_index.iter().enumerate() {
        assert_eq!(f[old], f_shuffled[new as usize], "node {old}");
    }
    let rows: usize = shuffled.blocks.iter().map(|b| b.touched.len()).sum();
    let spans: usize = shuffled
        .blocks
        .iter()
        .map(|b| (b.touched[b.touched.len() - 1] - b.touched[0] + 1) as usize)
        .sum();
    assert!(rows <= 4 * shuffled.element_count(), "{rows} rows");
    // Buffers over each block's range of node numbers would hold every node 12 times
    // over (59,411 rows); the touched rows are 9,902.
    assert!(
        spans as f64 >= 0.95 * (shuffled.blocks.len() * n) as f64 && spans > 5 * rows,
        "a span buffer would hold {spans} rows, these {rows}"
    );
}
