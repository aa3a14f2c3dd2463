//! Deformable nodes in contact with rigid and static bodies: a soft cube
//! dropped on the ground comes to rest on it, and a rigid block resting on
//! a soft block compresses it by the static amount.

mod common;
use common::{ground, up};

use piola::contact::ContactMaterial;
use piola::deformable::{Damping, DeformableDesc};
use piola::geometry::Shape;
use piola::integrator::NewtonSettings;
use piola::material::{Lame, MaterialModel, NeoHookean};
use piola::mesh_gen::{structured_grid, GridSpec};
use piola::rigid::{RigidBodyState, RigidSpace};
use piola::world::Model;
use piola::{Dim, Simulation, Spatial, Vector};

const G: f64 = 9.81;

fn soft_block<const D: usize>(
    model: &mut Model<D>,
    size: f64,
    cells: usize,
    lift: f64,
    young: f64,
    poisson: f64,
) -> usize
where
    Dim<D>: Spatial<D>,
{
    let mut origin = Vector::<D>::repeat(-0.5 * size);
    origin[D - 1] = lift;
    let mesh = structured_grid(&GridSpec {
        origin,
        size: Vector::<D>::repeat(size),
        cells: [cells; D],
    })
    .unwrap();
    let lame = Lame::from_young_poisson(young, poisson).unwrap();
    let mut desc = DeformableDesc::new(
        "soft",
        mesh,
        MaterialModel::NeoHookean(NeoHookean::new(lame)),
        1000.0,
    );
    // Mass damping so the bodies come to rest within the run.
    desc.damping = Damping {
        mass: 4.0,
        ..Damping::default()
    };
    let body = model.add_deformable(desc).unwrap();
    model
        .enable_contact(body, ContactMaterial::new(0.0, 0.8).unwrap())
        .unwrap();
    body
}

/// A soft cube of 0.2 m dropped from 0.1 m comes to rest on the ground
/// with no node deeper than 1% of its size (the tolerance).
fn check_soft_drop<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let size = 0.2;
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    soft_block(&mut model, size, 4, 0.1, 2e5, 0.3);
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    let dt = 1.0 / 200.0;
    let mut deepest: f64 = 0.0;
    for _ in 0..600 {
        sim.step(&model, &mut state, dt).unwrap();
        for x in &state.deformables[0].positions {
            deepest = deepest.max(-x[D - 1]);
        }
    }
    assert!(
        deepest < 0.01 * size,
        "D={D}: a node went {deepest} m below the ground"
    );
    // At rest: kinetic energy below 1e-6 of the energy of the fall (m g h).
    let mass: f64 = model.deformables[0].mass.iter().sum();
    let kinetic = model.kinetic_energy(&state);
    assert!(
        kinetic < 1e-6 * mass * G * 0.1,
        "D={D}: still moving, {kinetic} J"
    );
    // Resting on the ground, not hovering: the lowest node within 1% too.
    let lowest = state.deformables[0]
        .positions
        .iter()
        .map(|x| x[D - 1])
        .fold(f64::INFINITY, f64::min);
    assert!(lowest.abs() < 0.01 * size, "D={D}: lowest node at {lowest}");
}

#[test]
fn soft_cube_rests_on_ground_3d() {
    check_soft_drop::<3>();
}

#[test]
fn soft_cube_rests_on_ground_2d() {
    check_soft_drop::<2>();
}

/// A rigid block of mass m resting on a soft block (height L, cross
/// section A, Young's modulus E, nu = 0 so the stress is uniaxial)
/// compresses it by m g L / (E A), plus the soft block's own weight's
/// rho g L^2 / (2 E); the strain is 1%, where Neo-Hookean and the linear
/// formula differ by about 1%. Returns the relative error of the block's
/// sinking after 4 s at step `dt`, and the block's final speed.
fn rigid_on_soft<const D: usize>(dt: f64) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let (size, young) = (0.2, 1e6);
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    soft_block(&mut model, size, 4, 0.0, young, 0.0);
    // Cross-section "area" per unit depth in 2D, area in 3D.
    let area = size.powi(D as i32 - 1);
    let strain = 0.01;
    let mass = strain * young * area / G;
    // Wider than the soft block, so every top node is under its flat face.
    let mut half = Vector::<D>::repeat(0.75 * size);
    half[D - 1] = 0.05;
    let volume: f64 = half.iter().map(|h| 2.0 * h).product();
    let start = up::<D>() * (size + 0.05);
    let block = model
        .add_dynamic_shape(
            "block",
            Shape::Box { half_extents: half },
            mass / volume,
            ContactMaterial::new(0.0, 0.8).unwrap(),
            RigidBodyState::at_rest(start, Dim::<D>::identity_orientation()),
        )
        .unwrap();
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    let steps = (4.0 / dt).round() as usize;
    for _ in 0..steps {
        sim.step(&model, &mut state, dt).unwrap();
    }
    let drop = start[D - 1] - state.rigid[block].position[D - 1];
    let expected = mass * G * size / (young * area) + 1000.0 * G * size * size / (2.0 * young);
    (
        (drop - expected).abs() / expected,
        state.rigid[block].velocity.norm(),
    )
}

/// The issue asks for the static compression within 10%. The block's
/// weight reaches the soft body's implicit solve through the warm start
/// of the node contacts, and the ground's support through penalty planes
/// in the same solve (docs/contact.md, "Soft-rigid coupling"). Measured
/// at dt = 1/1000 s: 0.52% in 2D and 3D (with the weight applied after
/// the solve it was 41%). 2% leaves room for the ~1% by which Neo-Hookean
/// departs from the linear formula at 1% strain, and nothing for a
/// coupling error of the staggered kind. At rest: the block's speed after
/// 4 s below 1 mm/s (a rocking block moves at ~1 cm/s).
fn check_rigid_on_soft<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let (error, speed) = rigid_on_soft::<D>(1.0 / 1000.0);
    assert!(error < 0.02, "D={D}: compression off by {error:.4}");
    assert!(speed < 1e-3, "D={D}: block still moving at {speed:.3e} m/s");
}

#[test]
fn rigid_block_compresses_soft_block_statically_2d() {
    check_rigid_on_soft::<2>();
}

#[test]
fn rigid_block_compresses_soft_block_statically_3d() {
    check_rigid_on_soft::<3>();
}

/// A rigid box smaller than the soft mesh's spacing, dropped corner first
/// onto the middle of a surface face of a coarse soft block: no soft node
/// is inside it, so only the rigid samples against the deformed faces can
/// hold it. After 2 s it must rest on the face, not in the block: its
/// lowest corner no deeper than 1% of its edge below the lowest node of the
/// block's top, the contacts' penetration under 1% of its edge (the issue's
/// tolerance for a soft body on the ground, applied to the rigid one), and
/// at rest.
fn check_corner_on_soft_face<const D: usize>(orientation: <Dim<D> as RigidSpace<D>>::Orientation)
where
    Dim<D>: Spatial<D>,
{
    let (size, edge) = (0.4, 0.08);
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    let soft = soft_block(&mut model, size, 2, 0.0, 2e5, 0.3);
    // Above the interior of a top face (nodes every 0.2 m), corner down.
    let mut start = Vector::<D>::repeat(0.07);
    start[0] = 0.1;
    let rotation = Dim::<D>::rotation_matrix(&orientation);
    let half = Vector::<D>::repeat(0.5 * edge);
    let corners: Vec<Vector<D>> = (0..1 << D)
        .map(|k| {
            rotation * Vector::<D>::from_fn(|d, _| if k >> d & 1 == 1 { half[d] } else { -half[d] })
        })
        .collect();
    let below = corners.iter().map(|c| -c[D - 1]).fold(0.0, f64::max);
    start[D - 1] = size + below + 0.02;
    let block = model
        .add_dynamic_shape(
            "small box",
            Shape::Box { half_extents: half },
            500.0,
            ContactMaterial::new(0.0, 0.8).unwrap(),
            RigidBodyState::at_rest(start, orientation),
        )
        .unwrap();
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    let dt = 1.0 / 500.0;
    for _ in 0..1000 {
        sim.step(&model, &mut state, dt).unwrap();
    }
    let body = &state.rigid[block];
    let rotation = Dim::<D>::rotation_matrix(&body.orientation);
    let lowest_corner = corners
        .iter()
        .map(|c| {
            (body.position + rotation * (Dim::<D>::rotation_matrix(&orientation).transpose() * c))
                [D - 1]
        })
        .fold(f64::INFINITY, f64::min);
    let top_nodes_lowest = state.deformables[soft]
        .positions
        .iter()
        .zip(&model.deformables[soft].mesh.positions)
        .filter(|(_, rest)| rest[D - 1] > size - 1e-9)
        .map(|(x, _)| x[D - 1])
        .fold(f64::INFINITY, f64::min);
    assert!(
        lowest_corner > top_nodes_lowest - 0.01 * edge,
        "D={D}: the box's lowest corner is at {lowest_corner}, the block's top at {top_nodes_lowest}"
    );
    let touching = sim.contacts().filter(|c| c.b == block).count();
    assert!(touching > 0, "D={D}: the box touches nothing");
    assert!(
        sim.max_penetration() < 0.01 * edge,
        "D={D}: penetration {}",
        sim.max_penetration()
    );
    let speed = body.velocity.norm();
    assert!(speed < 1e-3, "D={D}: the box still moves at {speed} m/s");
}

#[test]
fn small_rigid_box_rests_on_a_soft_face_3d() {
    // The body diagonal (1, 1, 1) turned to point straight down.
    let q = nalgebra::UnitQuaternion::rotation_between(
        &nalgebra::Vector3::new(1.0, 1.0, 1.0),
        &nalgebra::Vector3::new(0.0, -1.0, 0.0),
    )
    .unwrap();
    check_corner_on_soft_face::<3>(q);
}

#[test]
fn small_rigid_box_rests_on_a_soft_face_2d() {
    check_corner_on_soft_face::<2>(std::f64::consts::FRAC_PI_4);
}
