//! Rigid-body collision and contact: bouncing, friction on an incline,
//! stacking, conservation in free collisions, in 3D and 2D.

use piola::contact::{ContactCarry, ContactMaterial};
use piola::geometry::Shape;
use piola::rigid::{RigidBodyState, RigidSpace};
use piola::world::Model;
use piola::{Dim, Simulation, Spatial, Vector};

use crate::common;
use common::{ground, up};

const G: f64 = 9.81;

/// Heights of the ball's lowest point at the apexes after each bounce.
fn bounce_apexes<const D: usize>(restitution: f64, drop: f64, dt: f64, bounces: usize) -> Vec<f64>
where
    Dim<D>: Spatial<D>,
{
    let radius = 0.1;
    let material = ContactMaterial::new(restitution, 0.0).unwrap();
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, material);
    let start = up::<D>() * (drop + radius);
    model
        .add_dynamic_shape(
            "ball",
            Shape::Ball { radius },
            1000.0,
            material,
            RigidBodyState::at_rest(start, Dim::<D>::identity_orientation()),
        )
        .unwrap();
    let mut state = model.initial_state();
    let mut sim = Simulation::explicit(&model);
    let mut apexes = Vec::new();
    let mut previous_v = 0.0;
    let mut highest = f64::NEG_INFINITY;
    while apexes.len() < bounces && state.time < 20.0 {
        sim.step(&model, &mut state, dt).unwrap();
        let ball = &state.rigid[1];
        let v = ball.velocity[D - 1];
        if v > 0.0 && previous_v <= 0.0 {
            highest = f64::NEG_INFINITY;
        }
        highest = highest.max(ball.position[D - 1] - radius);
        if previous_v > 0.0 && v <= 0.0 {
            apexes.push(highest);
        }
        previous_v = v;
    }
    apexes
}

/// A ball dropped from 1 m with restitution 0.5 rebounds to e^2, e^4, e^6
/// of the drop height. Tolerance 2% (the issue's); measured at dt = 1/240:
/// -0.03%, -0.17%, -1.4%, the last from the contact steps' first-order
/// error of about g dt^2 against an apex of 15.6 mm; at dt = 1/1000 the
/// errors are 4x to 20x smaller, which the test also asserts (the error
/// falls with the step).
fn check_bounce<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let e: f64 = 0.5;
    let expected = [e.powi(2), e.powi(4), e.powi(6)];
    let mut worst = Vec::new();
    for dt in [1.0 / 240.0, 1.0 / 1000.0] {
        let apexes = bounce_apexes::<D>(e, 1.0, dt, 3);
        assert_eq!(apexes.len(), 3, "dt {dt}: {apexes:?}");
        let mut largest: f64 = 0.0;
        for (h, want) in apexes.iter().zip(expected) {
            let error = (h - want).abs() / want;
            assert!(
                error < 0.02,
                "D={D} dt={dt}: apex {h} vs {want} ({error:.2e})"
            );
            largest = largest.max(error);
        }
        worst.push(largest);
    }
    assert!(
        worst[1] < 0.5 * worst[0],
        "errors {worst:?} must fall with dt"
    );
}

#[test]
fn ball_bounce_3d() {
    check_bounce::<3>();
}

#[test]
fn ball_bounce_2d() {
    check_bounce::<2>();
}

/// A box resting on a static incline of angle theta: returns its
/// displacement along the slope (downhill positive) after a tenth of
/// `duration` and after `duration`.
fn slide_on_incline<const D: usize>(
    theta: f64,
    friction: f64,
    orientation: <Dim<D> as RigidSpace<D>>::Orientation,
    downhill: Vector<D>,
    duration: f64,
) -> (f64, f64)
where
    Dim<D>: Spatial<D>,
{
    let material = ContactMaterial::new(0.0, friction).unwrap();
    let mut model = Model::<D>::new(up::<D>() * -G);
    // Plane through the origin with normal n = R e_up.
    let normal = Dim::<D>::rotation_matrix(&orientation) * up::<D>();
    assert!((normal.dot(&downhill)).abs() < 1e-15);
    assert!((normal.dot(&up::<D>()) - theta.cos()).abs() < 1e-15);
    model
        .add_static_shape(
            "incline",
            Shape::HalfSpace {
                normal,
                offset: 0.0,
            },
            material,
            Vector::<D>::zeros(),
            Dim::<D>::identity_orientation(),
        )
        .unwrap();
    let half = 0.25;
    let start = normal * half;
    model
        .add_dynamic_shape(
            "box",
            Shape::Box {
                half_extents: Vector::<D>::repeat(half),
            },
            500.0,
            material,
            RigidBodyState::at_rest(start, orientation),
        )
        .unwrap();
    let mut state = model.initial_state();
    let mut sim = Simulation::explicit(&model);
    let dt = 1.0 / 240.0;
    let steps = (duration / dt).round() as usize;
    let mut early = 0.0;
    for k in 0..steps {
        sim.step(&model, &mut state, dt).unwrap();
        if k + 1 == steps / 10 {
            early = (state.rigid[1].position - start).dot(&downhill);
        }
    }
    let moved = state.rigid[1].position - start;
    // It stays on the plane: no lift-off, and no sinking beyond twice the
    // penetration the recovery leaves alone (its slop, 10 micrometres).
    let sink = moved.dot(&normal);
    assert!(
        sink.abs() < 2.0 * model.solver.recovery_slop,
        "normal motion {sink}"
    );
    (early, moved.dot(&downhill))
}

/// Coulomb friction on a 30 degree incline: the box sticks for
/// mu = 0.6 > tan 30 = 0.577 and slides for mu = 0.5 with acceleration
/// g (sin t - mu cos t) = 0.657 m/s^2. Tolerances: sticking, the box
/// settles by a few micrometres in the first step (while the contact takes
/// up the load; under 1e-5 m) and then does not move (under 1e-9 m from
/// 0.1 s to 1 s: any creep would show as micrometres per second); sliding,
/// 1% (the issue's), from s = a t^2 / 2 at t = 1 s.
fn check_incline<const D: usize>(
    orientation: <Dim<D> as RigidSpace<D>>::Orientation,
    downhill: Vector<D>,
) where
    Dim<D>: Spatial<D>,
{
    let theta = 30f64.to_radians();
    let (early, stuck) = slide_on_incline::<D>(theta, 0.6, orientation, downhill, 1.0);
    assert!(stuck.abs() < 1e-5, "D={D}: mu 0.6 moved {stuck}");
    assert!(
        (stuck - early).abs() < 1e-9,
        "D={D}: mu 0.6 creeps {}",
        stuck - early
    );
    let (_, slid) = slide_on_incline::<D>(theta, 0.5, orientation, downhill, 1.0);
    let expected = G * (theta.sin() - 0.5 * theta.cos());
    let a = 2.0 * slid;
    let error = (a - expected).abs() / expected;
    assert!(
        error < 0.01,
        "D={D}: acceleration {a} vs {expected} ({error:.2e})"
    );
}

#[test]
fn incline_friction_3d() {
    let theta = 30f64.to_radians();
    // Rotation about y by -theta carries z to (-sin t, 0, cos t).
    let q = nalgebra::UnitQuaternion::from_axis_angle(&Vector::<3>::y_axis(), -theta);
    let downhill = Vector::<3>::new(-theta.cos(), 0.0, -theta.sin());
    check_incline::<3>(q, downhill);
}

#[test]
fn incline_friction_2d() {
    let theta = 30f64.to_radians();
    // Rotation by theta carries y to (-sin t, cos t).
    let downhill = Vector::<2>::new(-theta.cos(), -theta.sin());
    check_incline::<2>(theta, downhill);
}

/// Largest displacement of any box of a stack of cubes of edge `size`
/// resting exactly on each other on the ground, one per orientation (bottom
/// first), during `duration`, and the contact count of the last step.
fn stack_drift<const D: usize>(
    orientations: &[<Dim<D> as RigidSpace<D>>::Orientation],
    size: f64,
    dt: f64,
    duration: f64,
) -> (f64, usize)
where
    Dim<D>: Spatial<D>,
{
    let material = ContactMaterial::new(0.0, 0.6).unwrap();
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, material);
    let mut starts = Vec::new();
    for (k, &orientation) in orientations.iter().enumerate() {
        let start = up::<D>() * (size * (k as f64 + 0.5));
        starts.push(start);
        model
            .add_dynamic_shape(
                &format!("box{k}"),
                Shape::Box {
                    half_extents: Vector::<D>::repeat(0.5 * size),
                },
                1000.0,
                material,
                RigidBodyState::at_rest(start, orientation),
            )
            .unwrap();
    }
    let mut state = model.initial_state();
    let mut sim = Simulation::explicit(&model);
    let steps = (duration / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        sim.step(&model, &mut state, dt).unwrap();
        for (k, start) in starts.iter().enumerate() {
            worst = worst.max((state.rigid[k + 1].position - start).norm());
        }
    }
    (worst, sim.contact_count())
}

/// A stack of 10 boxes rests for 10 s with every box within 1% of its size
/// of where it started (the tolerance), at dt = 1/60 s. Measured:
/// 1.8 mm in 3D (0.36% of the size), 1.4 mm in 2D, most of it a sway while
/// the stack settles (after 10 s every box is within 0.45 mm of its
/// start); keeping the coincident contacts (8 per interface) it was 0.40
/// and 0.26 mm, the doubled rows acting as over-relaxation. With corner-only box
/// samples and 2 shock-propagation sweeps per level instead of the default
/// 4 the 3D stack toppled: the test guards that default.
///
/// Each box rests on its corners only, one contact per corner (4 on the
/// ground, 4 per box on the box below: 40): the corners of two equal boxes
/// stacked face to face coincide, and the coincident contact of the lower
/// box's sample is dropped (with it, 76).
#[test]
fn stack_of_ten_rests_3d() {
    let (drift, contacts) = stack_drift::<3>(
        &[Dim::<3>::identity_orientation(); 10],
        0.5,
        1.0 / 60.0,
        10.0,
    );
    eprintln!("max drift {drift:.3e} m, {contacts} contacts");
    assert!(drift < 0.01 * 0.5, "drift {drift}");
    assert_eq!(contacts, 40);
}

/// The 2D stack: 2 corner contacts per box (20; 38 without dropping the
/// coincident ones).
#[test]
fn stack_of_ten_rests_2d() {
    let (drift, contacts) = stack_drift::<2>(
        &[Dim::<2>::identity_orientation(); 10],
        0.5,
        1.0 / 60.0,
        10.0,
    );
    eprintln!("max drift {drift:.3e} m, {contacts} contacts");
    assert!(drift < 0.01 * 0.5, "drift {drift}");
    assert_eq!(contacts, 20);
}

/// Equal cubes stacked with each turned about the vertical by a different
/// angle (0, 45, 20, 70, 10 degrees): a turned cube has none of its corners
/// over the face below (at 45 degrees the corners of both overhang), so it
/// is carried only where its edges cross the other's; the stack must rest
/// for 5 s within 1% of the box size, as the straight stack does.
#[test]
fn turned_cubes_stack_3d() {
    let turns: Vec<_> = [0.0f64, 45.0, 20.0, 70.0, 10.0]
        .iter()
        .map(|deg| {
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                deg.to_radians(),
            )
        })
        .collect();
    let (drift, _) = stack_drift::<3>(&turns, 0.5, 1.0 / 60.0, 5.0);
    eprintln!("max drift {drift:.3e} m");
    assert!(drift < 0.01 * 0.5, "drift {drift}");
}

/// Bodies thrown at each other with no gravity and no ground: returns the
/// relative changes of linear momentum, angular momentum about the origin
/// and kinetic energy over the run, and the number of contacts seen.
fn free_collisions<const D: usize>(restitution: f64, friction: f64) -> (f64, f64, f64, usize)
where
    Dim<D>: Spatial<D>,
{
    let material = ContactMaterial::new(restitution, friction).unwrap();
    let mut model = Model::<D>::new(Vector::<D>::zeros());
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..12 {
        // A 3 x 4 lattice of bodies 1 m apart, each aimed at the centre.
        let mut position = Vector::<D>::zeros();
        position[0] = (k % 3) as f64 - 1.0 + 0.2 * next();
        position[1] = (k / 3) as f64 - 1.5 + 0.2 * next();
        let mut initial = RigidBodyState::at_rest(position, Dim::<D>::identity_orientation());
        initial.velocity = -position * 1.5 + Vector::<D>::from_fn(|_, _| 0.5 * next());
        let shape = if k % 2 == 0 {
            Shape::Ball { radius: 0.2 }
        } else {
            Shape::Box {
                half_extents: Vector::<D>::from_fn(|i, _| 0.15 + 0.05 * i as f64),
            }
        };
        let i = model
            .add_dynamic_shape(&format!("b{k}"), shape, 800.0, material, initial)
            .unwrap();
        let m = model.rigid_bodies[i].model;
        let spin = <Dim<D> as RigidSpace<D>>::angular_from_fn(|_| 2.0 * next());
        model.rigid_bodies[i]
            .initial
            .set_angular_velocity(&m, &spin);
    }
    let mut state = model.initial_state();
    let mut sim = Simulation::explicit(&model);
    let (p0, l0, e0) = (
        model.linear_momentum(&state),
        model.angular_momentum(&state),
        model.kinetic_energy(&state),
    );
    // Momentum scale: sum of |m v| (the total itself may be near zero).
    let scale: f64 = model
        .rigid_bodies
        .iter()
        .zip(&state.rigid)
        .map(|(b, s)| b.model.mass * s.velocity.norm())
        .sum();
    let mut contacts = 0;
    for _ in 0..600 {
        sim.step(&model, &mut state, 1.0 / 240.0).unwrap();
        contacts += sim.contact_count();
    }
    let dp = (model.linear_momentum(&state) - p0).norm() / scale;
    let l = model.angular_momentum(&state);
    let dl = l
        .iter()
        .zip(&l0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / scale;
    let de = (model.kinetic_energy(&state) - e0).abs() / e0;
    (dp, dl, de, contacts)
}

/// Free collisions conserve linear and angular momentum to 1e-9 (relative
/// to the sum of |m v|: impulses are exchanged in equal and opposite pairs
/// at one point, so only rounding remains); with restitution 1 and no
/// friction, kinetic energy to 1e-6 (each elastic impulse conserves it
/// exactly; what remains is rounding and the contact pass, which only acts
/// on contacts still approaching after the collision pass).
fn check_free_collisions<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let (dp, dl, de, contacts) = free_collisions::<D>(1.0, 0.0);
    assert!(
        contacts > 10,
        "only {contacts} contacts: the bodies must collide"
    );
    assert!(dp < 1e-9 && dl < 1e-9, "D={D} elastic: dp {dp:e} dl {dl:e}");
    assert!(de < 1e-6, "D={D} elastic: kinetic energy changed by {de:e}");
    let (dp, dl, de, _) = free_collisions::<D>(0.3, 0.5);
    assert!(
        dp < 1e-9 && dl < 1e-9,
        "D={D} inelastic: dp {dp:e} dl {dl:e}"
    );
    // Inelastic collisions with friction dissipate.
    assert!(de > 1e-3, "D={D}: inelastic energy change {de:e}");
}

#[test]
fn free_collisions_conserve_3d() {
    check_free_collisions::<3>();
}

#[test]
fn free_collisions_conserve_2d() {
    check_free_collisions::<2>();
}

/// Contacts of rigid pairs carried over from earlier steps (the narrow-phase
/// memory) are the contacts a fresh narrow phase finds: two identical runs
/// of a resting stack of three boxes, one then stepped with its memory and
/// the other with it emptied (a saved warm start empties it), find the same
/// contacts, with points, normals and gaps within 1e-14 m (the boxes'
/// faces are flat, where carrying a contact along is exact: what is left is
/// the rounding of two rigid transforms of O(1 m) coordinates, measured
/// 2e-16), and end the step within 1e-14 m and 1e-12 m/s (measured 5e-19
/// and 3e-17).
fn check_memory<const D: usize>()
where
    Dim<D>: Spatial<D>,
{
    let material = ContactMaterial::new(0.0, 0.6).unwrap();
    let mut model = Model::<D>::new(up::<D>() * -G);
    ground(&mut model, material);
    for k in 0..3 {
        model
            .add_dynamic_shape(
                &format!("box{k}"),
                Shape::Box {
                    half_extents: Vector::<D>::repeat(0.25),
                },
                1000.0,
                material,
                RigidBodyState::at_rest(
                    up::<D>() * (0.5 * k as f64 + 0.25),
                    Dim::<D>::identity_orientation(),
                ),
            )
            .unwrap();
    }
    let dt = 1.0 / 60.0;
    let run = || {
        let mut state = model.initial_state();
        let mut sim = Simulation::explicit(&model);
        for _ in 0..120 {
            sim.step(&model, &mut state, dt).unwrap();
        }
        (sim, state)
    };
    let ((mut remembering, mut a), (mut fresh, mut b)) = (run(), run());
    assert!(
        remembering.reused_contact_pairs() > 0,
        "the resting stack reuses its contacts"
    );
    // The same warm start without the narrow-phase memory.
    let carry = fresh.contact_carry();
    fresh.set_contact_carry(ContactCarry {
        pairs: Vec::new(),
        candidates: Vec::new(),
        ..carry
    });
    remembering.step(&model, &mut a, dt).unwrap();
    fresh.step(&model, &mut b, dt).unwrap();
    assert_eq!(
        remembering.reused_contact_pairs(),
        3,
        "box-ground and two box-box pairs"
    );
    assert_eq!(fresh.reused_contact_pairs(), 0);
    let (ca, cb): (Vec<_>, Vec<_>) = (remembering.contacts().collect(), fresh.contacts().collect());
    assert_eq!(ca.len(), cb.len());
    for (p, q) in ca.iter().zip(&cb) {
        assert_eq!((p.a, p.b), (q.a, q.b));
        assert!(
            (p.point - q.point).norm() < 1e-14,
            "{:?} {:?}",
            p.point,
            q.point
        );
        assert!((p.normal - q.normal).norm() < 1e-14);
        assert!(
            (p.gap - q.gap).abs() < 1e-14,
            "gap {} against {}",
            p.gap,
            q.gap
        );
    }
    for (x, y) in a.rigid.iter().zip(&b.rigid) {
        assert!((x.position - y.position).norm() < 1e-14);
        assert!((x.velocity - y.velocity).norm() < 1e-12);
    }
}

#[test]
fn remembered_contacts_equal_fresh_ones_3d() {
    check_memory::<3>();
}

#[test]
fn remembered_contacts_equal_fresh_ones_2d() {
    check_memory::<2>();
}
