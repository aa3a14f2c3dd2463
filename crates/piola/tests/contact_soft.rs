//! Soft bodies built with the library API in barrier contact with rigid
//! and static bodies under the implicit integrator: a soft cube dropped on
//! the ground comes to rest on it, and a rigid box smaller than the soft
//! mesh's spacing rests on a face of it. (The rigid box resting on a soft
//! block at the static sink: `contact_ipc.rs`.)

use crate::common;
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
    model.soft_contact = model.default_soft_contact();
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

/// A rigid box smaller than the soft mesh's spacing, dropped corner first
/// onto the middle of a surface face of a coarse soft block: no soft node
/// is under it, so only the barrier between its corner and the face can
/// hold it. It topples off its corner (that pose is unstable) and after 2 s
/// it must rest on the face, not in the block: its
/// lowest corner no deeper than 1% of its edge below the lowest node of the
/// block's top (the tolerance for a soft body on the ground,
/// applied to the rigid one), no surface intersection after any step, and
/// at rest.
fn check_corner_on_soft_face<const D: usize>(orientation: <Dim<D> as RigidSpace<D>>::Orientation)
where
    Dim<D>: Spatial<D>,
{
    let (size, edge) = (0.4, 0.08);
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    // Just above the ground: the barrier needs surfaces apart at the start.
    let lift = 1e-4;
    let soft = soft_block(&mut model, size, 2, lift, 2e5, 0.3);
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
    start[D - 1] = lift + size + below + 0.02;
    let block = model
        .add_dynamic_shape(
            "small box",
            Shape::Box { half_extents: half },
            500.0,
            ContactMaterial::new(0.0, 0.8).unwrap(),
            RigidBodyState::at_rest(start, orientation),
        )
        .unwrap();
    model.soft_contact = model.default_soft_contact();
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    // Barrier contact needs no small step (the node contacts it replaced
    // ran this at 1/500 s).
    let dt = 1.0 / 100.0;
    let mut touched = false;
    for _ in 0..200 {
        sim.step(&model, &mut state, dt).unwrap();
        assert_eq!(
            model.surface_intersections(&state),
            0,
            "D={D}, t = {}",
            state.time
        );
        touched |= sim.newton_reports()[0].contact_pairs > 0;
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
        .filter(|(_, rest)| rest[D - 1] > lift + size - 1e-9)
        .map(|(x, _)| x[D - 1])
        .fold(f64::INFINITY, f64::min);
    assert!(
        lowest_corner > top_nodes_lowest - 0.01 * edge,
        "D={D}: the box's lowest corner is at {lowest_corner}, the block's top at {top_nodes_lowest}"
    );
    assert!(
        touched,
        "D={D}: the box never came within dhat of the block"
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

#[test]
fn a_library_model_whose_block_starts_on_the_ground_is_refused_at_its_first_step() {
    // The barrier needs surfaces apart: a block whose bottom lies on the
    // ground (distance 0, an infinite barrier) is refused by name, not
    // solved into NaN.
    let mut model = Model::<3>::new(up::<3>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    soft_block(&mut model, 0.2, 2, 0.0, 2e5, 0.3);
    model.soft_contact = model.default_soft_contact();
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    let error = sim.step(&model, &mut state, 0.01).unwrap_err().to_string();
    assert!(
        error.contains("at t = 0: node")
            && error.contains("of body 'soft' starts inside a static half-space"),
        "{error}"
    );
    assert_eq!(state.time, 0.0);
}

#[test]
fn positions_set_between_steps_are_checked_before_the_next_step() {
    // A start the integrator did not produce (here: set by the caller) is
    // checked again: lifted, it steps; pushed through the ground, the step
    // is refused by name and leaves the state as it was.
    let mut model = Model::<3>::new(up::<3>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    soft_block(&mut model, 0.2, 2, 0.1, 2e5, 0.3);
    model.soft_contact = model.default_soft_contact();
    let mut state = model.initial_state();
    let mut sim = Simulation::implicit(&model, NewtonSettings::default()).unwrap();
    sim.step(&model, &mut state, 0.01).unwrap();
    let shift = |state: &mut piola::world::State<3>, dz: f64| {
        for p in &mut state.deformables[0].positions {
            p.z += dz;
        }
    };
    shift(&mut state, 0.05);
    sim.step(&model, &mut state, 0.01).unwrap();
    shift(&mut state, -0.3);
    let before = state.clone();
    let error = sim.step(&model, &mut state, 0.01).unwrap_err().to_string();
    assert!(
        error.contains("at t = 0.02: node")
            && error.contains("of body 'soft' starts inside a static half-space"),
        "{error}"
    );
    assert_eq!(state.time, before.time);
    assert_eq!(
        state.deformables[0].positions,
        before.deformables[0].positions
    );
}

#[test]
fn an_implicit_library_model_with_contact_and_no_barrier_settings_is_refused() {
    let mut model = Model::<2>::new(up::<2>() * -G);
    ground(&mut model, ContactMaterial::new(0.0, 0.8).unwrap());
    soft_block(&mut model, 0.2, 2, 0.1, 2e5, 0.3);
    let Err(error) = Simulation::implicit(&model, NewtonSettings::default()) else {
        panic!("contact without barrier settings is refused");
    };
    let error = error.to_string();
    assert!(
        error.contains("'soft' has a contact material") && error.contains("default_soft_contact"),
        "{error}"
    );
}
