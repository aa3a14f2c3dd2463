//! Joints: a hinge pendulum swings with the small-angle period, a chain of
//! ball-jointed links stays together, a weld holds two bodies as one.

use std::f64::consts::PI;

use nalgebra::{UnitQuaternion, Vector2, Vector3};
use piola::rigid::{Joint, MassProperties, RigidBodyModel, RigidBodyState, RigidSpace};
use piola::world::{Model, State};
use piola::{Dim, Simulation};

use crate::common;
use common::rig;

const G: f64 = 9.81;

/// Angular momentum of all bodies about the world point `o`.
fn angular_momentum_about(model: &Model<3>, state: &State<3>, o: &Vector3<f64>) -> Vector3<f64> {
    model
        .rigid_bodies
        .iter()
        .zip(&state.rigid)
        .fold(Dim::<3>::angular_zero(), |l, (b, s)| {
            l + s.angular_momentum_about(&b.model, o)
        })
}

/// Times of the upward zero crossings of `signal` sampled every `dt`.
fn upward_crossings(samples: &[f64], dt: f64) -> Vec<f64> {
    samples
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0] < 0.0 && w[1] >= 0.0)
        .map(|(n, w)| (n as f64 + w[0] / (w[0] - w[1])) * dt)
        .collect()
}

fn mean_period(crossings: &[f64]) -> f64 {
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

/// A box pendulum on a z hinge at the origin, COM a distance d below it.
#[test]
fn hinge_pendulum_3d_small_angle_period() {
    let (d, theta0, dt) = (0.4, 0.05, 1e-3);
    let props = MassProperties::cuboid(500.0, Vector3::new(0.1, 0.3, 0.05)).unwrap();
    let bob = RigidBodyModel::<3>::from_mass_properties(&props).unwrap();
    let ground = RigidBodyModel::<3>::fixed();
    // Start displaced by theta0 about the pivot.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta0);
    let s_ground = RigidBodyState::<3>::at_rest(Vector3::zeros(), UnitQuaternion::identity());
    let mut s_bob = RigidBodyState::<3>::at_rest(rot * Vector3::new(0.0, -d, 0.0), rot);
    // An off-axis spin that the hinge must remove.
    s_bob.set_angular_velocity(&bob, &Vector3::new(0.3, -0.2, 0.0));
    let joint = Joint::hinge(
        (0, &s_ground),
        (1, &s_bob),
        &Vector3::zeros(),
        &Vector3::z(),
    );
    let (world, mut state, mut sim) = rig(
        vec![ground, bob],
        vec![s_ground, s_bob],
        vec![joint],
        Vector3::new(0.0, -G, 0.0),
    )
    .unwrap();
    let mut angle = Vec::new();
    let (mut max_gap, mut max_tilt): (f64, f64) = (0.0, 0.0);
    for _ in 0..10_000 {
        sim.step(&world, &mut state, dt).unwrap();
        let b = &state.rigid[1];
        angle.push(b.position.x.atan2(-b.position.y));
        let (pa, pb) = joint.world_anchors(&state.rigid[0], b);
        max_gap = max_gap.max((pa - pb).norm());
        max_tilt = max_tilt.max((b.orientation * Vector3::z()).xy().norm());
    }
    let i_pivot = props.inertia[(2, 2)] + props.mass * d * d;
    let t0 = 2.0 * PI * (i_pivot / (props.mass * G * d)).sqrt();
    let period = mean_period(&upward_crossings(&angle, dt));
    println!("3D hinge pendulum: period {period:.6} s, small-angle {t0:.6} s, rel {:.3e}, max gap {max_gap:.2e} m, max tilt {max_tilt:.2e}", period / t0 - 1.0);
    // Issue tolerance 0.5%; the finite-amplitude correction theta0^2/16 is 1.6e-4.
    assert!((period / t0 - 1.0).abs() < 5e-3);
    // Post-stabilisation keeps the hinge closed and aligned far below 1e-6.
    assert!(max_gap < 1e-6 * d && max_tilt < 1e-6);
}

#[test]
fn hinge_pendulum_2d_small_angle_period() {
    let (d, theta0, dt): (f64, f64, f64) = (0.5, 0.05, 1e-3);
    let props = MassProperties::<2>::disk(100.0, 0.1).unwrap();
    let bob = RigidBodyModel::<2>::from_mass_properties(&props).unwrap();
    let ground = RigidBodyModel::<2>::fixed();
    let s_ground = RigidBodyState::<2>::at_rest(Vector2::zeros(), 0.0);
    let s_bob =
        RigidBodyState::<2>::at_rest(Vector2::new(d * theta0.sin(), -d * theta0.cos()), theta0);
    let joint = Joint::hinge((0, &s_ground), (1, &s_bob), &Vector2::zeros(), &1.0);
    let (world, mut state, mut sim) = rig(
        vec![ground, bob],
        vec![s_ground, s_bob],
        vec![joint],
        Vector2::new(0.0, -G),
    )
    .unwrap();
    let mut angle = Vec::new();
    let mut max_gap: f64 = 0.0;
    for _ in 0..10_000 {
        sim.step(&world, &mut state, dt).unwrap();
        let b = &state.rigid[1];
        angle.push(b.position.x.atan2(-b.position.y));
        let (pa, pb) = joint.world_anchors(&state.rigid[0], b);
        max_gap = max_gap.max((pa - pb).norm());
    }
    let i_pivot = props.inertia + props.mass * d * d;
    let t0 = 2.0 * PI * (i_pivot / (props.mass * G * d)).sqrt();
    let period = mean_period(&upward_crossings(&angle, dt));
    println!("2D hinge pendulum: period {period:.6} s, small-angle {t0:.6} s, rel {:.3e}, max gap {max_gap:.2e} m", period / t0 - 1.0);
    // Issue tolerance 0.5% (finite-amplitude correction 1.6e-4).
    assert!((period / t0 - 1.0).abs() < 5e-3);
    assert!(max_gap < 1e-6 * d);
}

/// Ten capsule links joined end to end by ball joints, the first hung from a
/// fixed point, released horizontally and left to swing for 10 s.
#[test]
fn ball_chain_holds_together() {
    let (links, len, radius, dt) = (10usize, 0.2, 0.02, 1e-3);
    let props = MassProperties::capsule(1000.0, radius, len - 2.0 * radius).unwrap();
    let link = RigidBodyModel::<3>::from_mass_properties(&props).unwrap();
    let mut models = vec![RigidBodyModel::<3>::fixed()];
    let mut states = vec![RigidBodyState::<3>::at_rest(
        Vector3::zeros(),
        UnitQuaternion::identity(),
    )];
    // Capsule axis is z; lay the links along +x.
    let lay = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI / 2.0);
    let mut joints = Vec::new();
    for k in 0..links {
        models.push(link);
        states.push(RigidBodyState::at_rest(
            Vector3::new((k as f64 + 0.5) * len, 0.0, 0.0),
            lay,
        ));
        let anchor = Vector3::new(k as f64 * len, 0.0, 0.0);
        joints.push(Joint::ball(
            (k, &states[k]),
            (k + 1, &states[k + 1]),
            &anchor,
        ));
    }
    let (world, mut state, mut sim) =
        rig(models, states, joints.clone(), Vector3::new(0.0, -G, 0.0)).unwrap();
    let mut max_gap: f64 = 0.0;
    let mut lowest: f64 = 0.0;
    let energy = |s: &State<3>| {
        world.kinetic_energy(s)
            + s.rigid[1..]
                .iter()
                .map(|b| props.mass * G * b.position.y)
                .sum::<f64>()
    };
    let e0 = energy(&state);
    for _ in 0..10_000 {
        sim.step(&world, &mut state, dt).unwrap();
        for j in &joints {
            let (pa, pb) = j.world_anchors(&state.rigid[j.body_a], &state.rigid[j.body_b]);
            max_gap = max_gap.max((pa - pb).norm());
        }
        lowest = lowest.min(state.rigid[links].position.y);
    }
    // Scale: the potential energy the chain releases hanging straight down.
    let drop = links as f64 * props.mass * G * links as f64 * len / 2.0;
    let de = (energy(&state) - e0) / drop;
    println!(
        "chain: max joint gap {max_gap:.3e} m = {:.3e} link lengths, lowest tip COM {lowest:.3} m, energy change {de:.3e} of the released potential",
        max_gap / len
    );
    // Not an exact invariant of the scheme (first-order kicks, iterated
    // impulses); a 1% bound catches any real instability or damping.
    assert!(de.abs() < 1e-2);
    // The chain really fell and swung (the tip gets close to the full length below).
    assert!(lowest < -0.8 * links as f64 * len * 0.9);
    // Issue requirement: every gap below 1e-3 of the link length at all times.
    assert!(max_gap < 1e-3 * len);
}

/// Two bodies welded together move as one: relative pose preserved, total
/// momentum conserved (no gravity), the initial relative velocity removed.
#[test]
fn weld_holds_relative_pose() {
    let pa = MassProperties::cuboid(300.0, Vector3::new(0.3, 0.1, 0.2)).unwrap();
    let pb = MassProperties::sphere(800.0, 0.08).unwrap();
    let ma = RigidBodyModel::<3>::from_mass_properties(&pa).unwrap();
    let mb = RigidBodyModel::<3>::from_mass_properties(&pb).unwrap();
    let mut sa = RigidBodyState::<3>::at_rest(
        Vector3::zeros(),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let mut sb =
        RigidBodyState::<3>::at_rest(Vector3::new(0.25, 0.05, 0.0), UnitQuaternion::identity());
    sa.velocity = Vector3::new(0.5, 0.0, 0.2);
    sa.set_angular_velocity(&ma, &Vector3::new(1.0, 2.0, -0.5));
    sb.velocity = Vector3::new(-0.3, 0.4, 0.0);
    let joint = Joint::weld((0, &sa), (1, &sb), &Vector3::new(0.18, 0.02, 0.0));
    let (world, mut state, mut sim) =
        rig(vec![ma, mb], vec![sa, sb], vec![joint], Vector3::zeros()).unwrap();
    let p0 = world.linear_momentum(&state);
    let o = Vector3::new(0.3, -0.2, 0.1);
    let l0 = angular_momentum_about(&world, &state, &o);
    let rel0 = sa.orientation.inverse() * sb.orientation;
    for _ in 0..3000 {
        sim.step(&world, &mut state, 1e-3).unwrap();
    }
    let (a, b) = (&state.rigid[0], &state.rigid[1]);
    let (qa, qb) = joint.world_anchors(a, b);
    let rel = a.orientation.inverse() * b.orientation;
    // Post-stabilisation leaves gaps at rounding level; 1e-9 m / rad is ample.
    assert!((qa - qb).norm() < 1e-9, "gap {}", (qa - qb).norm());
    assert!(
        rel0.angle_to(&rel) < 1e-9,
        "relative rotation {}",
        rel0.angle_to(&rel)
    );
    // Equal and opposite impulses: momentum conserved to rounding.
    assert!((world.linear_momentum(&state) - p0).norm() < 1e-12 * p0.norm());
    // Angular momentum: joint and drift-correction impulses are equal and
    // opposite at one point, and the drift keeps sum x x m v and each L_i, so
    // L about o is conserved to rounding (measured 6e-15; a position
    // projection instead gave 2.5e-3 here, first order in dt).
    let dl = (angular_momentum_about(&world, &state, &o) - l0).norm() / l0.norm();
    println!("weld: |L - L0| / |L0| = {dl:.3e}");
    assert!(dl < 1e-9);
}

/// Two ball joints at the same point are redundant (the stacked matrix is
/// singular); the drift correction damps it and the pendulum still holds.
#[test]
fn redundant_joints_are_tolerated() {
    let props = MassProperties::sphere(1000.0, 0.05).unwrap();
    let bob = RigidBodyModel::<3>::from_mass_properties(&props).unwrap();
    let s_ground = RigidBodyState::<3>::at_rest(Vector3::zeros(), UnitQuaternion::identity());
    let s_bob =
        RigidBodyState::<3>::at_rest(Vector3::new(0.3, -0.1, 0.0), UnitQuaternion::identity());
    let joint = Joint::ball((0, &s_ground), (1, &s_bob), &Vector3::zeros());
    let (world, mut state, mut sim) = rig(
        vec![RigidBodyModel::fixed(), bob],
        vec![s_ground, s_bob],
        vec![joint, joint],
        Vector3::new(0.0, -G, 0.0),
    )
    .unwrap();
    for _ in 0..2000 {
        sim.step(&world, &mut state, 1e-3).unwrap();
    }
    let (pa, pb) = joint.world_anchors(&state.rigid[0], &state.rigid[1]);
    // Damping 1e-9 of the diagonal biases each round by ~1e-9 relative;
    // 1e-6 of the 0.3 m arm is ample.
    assert!((pa - pb).norm() < 3e-7, "gap {}", (pa - pb).norm());
    assert!(state.rigid[1].position.y < -0.1, "the bob swung down");
}

/// A pendulum hung from a kinematic support moving at constant velocity
/// swings as in the support's frame (Galilean invariance): same period, and
/// the support follows its script untouched by the joint.
#[test]
fn pendulum_on_moving_kinematic_support() {
    let (d, theta0, dt): (f64, f64, f64) = (0.5, 0.05, 1e-3);
    let props = MassProperties::<2>::disk(100.0, 0.1).unwrap();
    let bob = RigidBodyModel::<2>::from_mass_properties(&props).unwrap();
    let v_support = Vector2::new(0.7, 0.2);
    let support = RigidBodyModel::<2>::kinematic(v_support, 0.0);
    let s_support = RigidBodyState::<2>::at_rest(Vector2::zeros(), 0.0);
    let mut s_bob =
        RigidBodyState::<2>::at_rest(Vector2::new(d * theta0.sin(), -d * theta0.cos()), theta0);
    s_bob.velocity = v_support;
    let joint = Joint::ball((0, &s_support), (1, &s_bob), &Vector2::zeros());
    let (world, mut state, mut sim) = rig(
        vec![support, bob],
        vec![s_support, s_bob],
        vec![joint],
        Vector2::new(0.0, -G),
    )
    .unwrap();
    let mut angle = Vec::new();
    for _ in 0..10_000 {
        sim.step(&world, &mut state, dt).unwrap();
        let rel = state.rigid[1].position - state.rigid[0].position;
        angle.push(rel.x.atan2(-rel.y));
    }
    // The script: x = v t (10^4 additions, rounding ~1e-12).
    assert!((state.rigid[0].position - v_support * state.time).norm() < 1e-10);
    let (pa, pb) = joint.world_anchors(&state.rigid[0], &state.rigid[1]);
    assert!((pa - pb).norm() < 1e-6 * d);
    let t0 = 2.0 * PI * ((props.inertia + props.mass * d * d) / (props.mass * G * d)).sqrt();
    let period = mean_period(&upward_crossings(&angle, dt));
    // Same 0.5% tolerance as the fixed pendulum.
    assert!((period / t0 - 1.0).abs() < 5e-3, "period {period} vs {t0}");
}

#[test]
fn joints_with_bad_indices_are_rejected() {
    let s = RigidBodyState::<2>::at_rest(Vector2::zeros(), 0.0);
    let joint = Joint::ball((0, &s), (3, &s), &Vector2::zeros());
    let bodies = vec![RigidBodyModel::<2>::fixed(), RigidBodyModel::<2>::fixed()];
    let states = vec![s, s];
    assert!(rig(
        bodies.clone(),
        states.clone(),
        vec![joint],
        Vector2::zeros()
    )
    .is_err());
    let self_joint = Joint::ball((1, &s), (1, &s), &Vector2::zeros());
    assert!(rig(bodies, states, vec![self_joint], Vector2::zeros()).is_err());
}

/// `step` is a deterministic function of (world, state, loads, dt): a
/// checkpointed copy of the state continues bit for bit identically.
#[test]
fn step_is_deterministic_and_checkpointable() {
    let props = MassProperties::cuboid(700.0, Vector3::new(0.05, 0.2, 0.05)).unwrap();
    let link = RigidBodyModel::<3>::from_mass_properties(&props).unwrap();
    let mut models = vec![RigidBodyModel::<3>::fixed()];
    let tilt = UnitQuaternion::from_euler_angles(0.3, 0.2, 1.2);
    let mut states = vec![RigidBodyState::<3>::at_rest(
        Vector3::zeros(),
        UnitQuaternion::identity(),
    )];
    let mut joints = Vec::new();
    for k in 0..3 {
        let top = tilt * Vector3::new(0.0, -0.2 * k as f64, 0.0);
        models.push(link);
        states.push(RigidBodyState::at_rest(
            top + tilt * Vector3::new(0.0, -0.1, 0.0),
            tilt,
        ));
        joints.push(if k == 1 {
            Joint::hinge(
                (k, &states[k]),
                (k + 1, &states[k + 1]),
                &top,
                &Vector3::x(),
            )
        } else {
            Joint::ball((k, &states[k]), (k + 1, &states[k + 1]), &top)
        });
    }
    let (world, mut a, mut sim) = rig(models, states, joints, Vector3::new(0.0, -G, 0.0)).unwrap();
    for _ in 0..300 {
        sim.step(&world, &mut a, 1e-3).unwrap();
    }
    let mut b = a.clone();
    let mut sim_b = Simulation::explicit(&world);
    for _ in 0..300 {
        sim.loads.apply_torque(2, &Vector3::new(0.0, 0.01, 0.0));
        sim_b.loads.apply_torque(2, &Vector3::new(0.0, 0.01, 0.0));
        sim.step(&world, &mut a, 1e-3).unwrap();
        sim_b.step(&world, &mut b, 1e-3).unwrap();
    }
    assert_eq!(a, b);
}
