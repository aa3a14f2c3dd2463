//! Soft-to-rigid attachments: a rigid bone hanging from a soft bar held at
//! the bar's lower face settles at the static extension, in 3D and 2D, and
//! a free bar and bone exchange momentum without creating any.

use crate::common;
use common::up;

use piola::contact::ContactMaterial;
use piola::deformable::{Constraint, Damping, DeformableDesc, Region};
use piola::geometry::Shape;
use piola::integrator::NewtonSettings;
use piola::material::{Lame, MaterialModel, NeoHookean};
use piola::mesh_gen::{structured_grid, GridSpec};
use piola::rigid::{RigidBodyState, RigidSpace};
use piola::world::Model;
use piola::{Dim, Simulation, Spatial, Vector};

const G: f64 = 9.81;
/// The bar: length along the up axis, square (3D) or strip (2D) section.
const LENGTH: f64 = 0.2;
const WIDTH: f64 = 0.04;
const YOUNG: f64 = 5e6;
const DENSITY: f64 = 1000.0;
/// The bone under the bar, a plate 7.5 bar widths wide: 5 kg in 3D (the
/// bar weighs 0.32 kg), 200 kg per unit thickness in 2D (the bar 8 kg).
/// The partitioned coupling needs a bone whose mass and inertia dominate
/// the soft mass it holds (see attachment.rs).
fn bone_mass<const D: usize>() -> f64 {
    if D == 3 {
        5.0
    } else {
        200.0
    }
}
const BONE_WIDTH: f64 = 7.5 * WIDTH;
const BONE_HEIGHT: f64 = 0.04;
/// Newton to 1e-8 of the reference force: tighter stalls at the rounding of
/// the stiff bar's forces.
const NEWTON: NewtonSettings = NewtonSettings {
    tolerance: 1e-8,
    max_iterations: 50,
    linear_solver: piola::integrator::LinearSolver::Auto,
};

/// A Neo-Hookean bar `[0, WIDTH]^(D-1) x [0, LENGTH]` (up the last axis),
/// with no lateral contraction (Poisson ratio 0, so the held and pinned end
/// faces do not stiffen it), its lower face held to a box bone below it;
/// `pinned` fixes its upper face. Returns the model and the bone's index.
fn bar_and_bone<const D: usize>(gravity: f64, pinned: bool) -> (Model<D>, usize)
where
    Dim<D>: Spatial<D>,
{
    let mut size = Vector::<D>::repeat(WIDTH);
    size[D - 1] = LENGTH;
    let mut cells = [2; D];
    cells[D - 1] = 10;
    let mesh = structured_grid(&GridSpec {
        origin: Vector::<D>::zeros(),
        size,
        cells,
    })
    .unwrap();
    let lame = Lame::from_young_poisson(YOUNG, 0.0).unwrap();
    let mut desc = DeformableDesc::new(
        "bar",
        mesh,
        MaterialModel::NeoHookean(NeoHookean::new(lame)),
        DENSITY,
    );
    // Strain-rate damping with a time constant of 10 ms: the bone's
    // oscillation on the bar (about 14 Hz) is overdamped and dies in 2 s.
    desc.damping = Damping::stiffness_proportional(0.01, lame);
    if pinned {
        let top = Region::HalfSpace {
            point: up::<D>() * LENGTH,
            normal: up::<D>(),
        }
        .select_nodes(&desc.mesh);
        desc.constraints.push(Constraint::pin(top));
    }
    let bottom = Region::HalfSpace {
        point: Vector::<D>::zeros(),
        normal: -up::<D>(),
    }
    .select_nodes(&desc.mesh);
    let mut model = Model::<D>::new(up::<D>() * -gravity);
    let bar = model.add_deformable(desc).unwrap();
    let mut half = Vector::<D>::repeat(0.5 * BONE_WIDTH);
    half[D - 1] = 0.5 * BONE_HEIGHT;
    let volume: f64 = half.iter().map(|h| 2.0 * h).product();
    let mut centre = Vector::<D>::repeat(0.5 * WIDTH);
    centre[D - 1] = -0.5 * BONE_HEIGHT;
    let bone = model
        .add_dynamic_shape(
            "bone",
            Shape::Box { half_extents: half },
            bone_mass::<D>() / volume,
            ContactMaterial::default(),
            RigidBodyState::at_rest(centre, Dim::<D>::identity_orientation()),
        )
        .unwrap();
    model.attach(bar, bottom, bone).unwrap();
    (model, bone)
}

/// The bone's drop after 2 s, against the static extension of the bar
/// under the bone and its own weight, `M g L / (E A) + rho g L^2 / (2 E)`.
fn check_hanging_bone<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let (model, bone) = bar_and_bone::<D>(G, true);
    let mut state = model.initial_state();
    let start = state.rigid[bone].position;
    let mut sim = Simulation::implicit(&model, NEWTON).unwrap();
    let dt = 5e-4;
    let drop =
        |state: &piola::world::State<D>| (start - state.rigid[bone].position).dot(&up::<D>());
    let mut settled = 0.0;
    for k in 0..4000 {
        sim.step(&model, &mut state, dt).unwrap();
        if k == 3599 {
            settled = drop(&state);
        }
    }
    let area = WIDTH.powi(D as i32 - 1);
    let expected = bone_mass::<D>() * G * LENGTH / (YOUNG * area)
        + DENSITY * G * LENGTH * LENGTH / (2.0 * YOUNG);
    let drop = drop(&state);
    let speed = state.rigid[bone].velocity.norm();
    eprintln!(
        "D={D}: bone drop {drop:.6e} m, static {expected:.6e} m, over the last 0.2 s {:.1e} m, speed {speed:.1e} m/s",
        drop - settled
    );
    // 1%: Neo-Hookean's uniaxial stress at strain eps is E eps (1 - eps/2),
    // +0.35% extension at the 0.7% strain here; the held nodes sit g dt^2
    // (0.17% of the extension) below their bone points; the self-weight's
    // linear stress on constant-stress elements is exact at the end face.
    assert!(
        (drop - expected).abs() < 0.01 * expected,
        "D={D}: drop {drop}, static {expected}"
    );
    // At rest: the drop changed by less than 0.1% of itself over the last
    // 0.2 s (ten periods of the bone on the bar).
    assert!(
        (drop - settled).abs() < 1e-3 * expected,
        "D={D}: the bone still moves ({} m in 0.2 s)",
        drop - settled
    );
}

#[test]
fn bone_hangs_at_the_static_extension_3d() {
    check_hanging_bone::<3>();
}

#[test]
fn bone_hangs_at_the_static_extension_2d() {
    check_hanging_bone::<2>();
}

/// No gravity, no pins: the bone thrown sideways and spinning drags the
/// bar; total linear momentum stays at its initial value.
fn check_free_momentum<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let (model, bone) = bar_and_bone::<D>(0.0, false);
    let mut state = model.initial_state();
    state.rigid[bone].velocity[0] = 0.5;
    let omega = Dim::<D>::angular_from_fn(|k| 2.0 + k as f64);
    let rigid = &model.rigid_bodies[bone].model;
    state.rigid[bone].set_angular_velocity(rigid, &omega);
    let initial = model.linear_momentum(&state);
    let mut sim = Simulation::implicit(&model, NEWTON).unwrap();
    for _ in 0..400 {
        sim.step(&model, &mut state, 1e-3).unwrap();
    }
    let drift = (model.linear_momentum(&state) - initial).norm() / initial.norm();
    eprintln!("D={D}: relative momentum change {drift:.1e}");
    // Equal and opposite impulses: only the Newton residual (1e-8 of the
    // reference force per step, 400 steps) remains; measured 1e-10.
    assert!(
        drift < 1e-8,
        "D={D}: momentum changed by {drift} (relative)"
    );
    // The bone kept its hold on the bar: the held nodes are on their points.
    let a = &model.attachments[0];
    let worst = a
        .nodes
        .iter()
        .zip(&a.anchors)
        .map(|(&n, p)| {
            (state.deformables[0].positions[n as usize] - state.rigid[bone].world_point(p)).norm()
        })
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-3 * WIDTH,
        "D={D}: a held node is {worst} m off its point"
    );
}

#[test]
fn free_bar_and_bone_conserve_momentum_3d() {
    check_free_momentum::<3>();
}

#[test]
fn free_bar_and_bone_conserve_momentum_2d() {
    check_free_momentum::<2>();
}

/// Attaching a node that a boundary condition already prescribes, or a
/// node twice, is an error naming the node.
#[test]
fn attaching_a_pinned_node_is_an_error() {
    let (mut model, bone) = bar_and_bone::<3>(G, true);
    let pinned = model.deformables[0].constraints[0].nodes[0];
    let err = model.attach(0, vec![pinned], bone).unwrap_err().to_string();
    assert!(err.contains(&format!("node {pinned}")), "{err}");
    let held = model.attachments[0].nodes[0];
    let err = model.attach(0, vec![held], bone).unwrap_err().to_string();
    assert!(err.contains("already prescribed"), "{err}");
    let free = (0..model.deformables[0].mesh.node_count())
        .find(|&n| model.deformables[0].constrained_axes[n] == 0)
        .unwrap() as u32;
    let err = model
        .attach(0, vec![free, free], bone)
        .unwrap_err()
        .to_string();
    assert!(err.contains("appears twice"), "{err}");
}
