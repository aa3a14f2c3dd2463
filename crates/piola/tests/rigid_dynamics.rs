//! Rigid-body state, derived quantities, forces and integration, in 2D and 3D.

use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use piola::rigid::{
    tumbling, MassProperties, RigidBodyModel, RigidBodyState, RigidSpace, TUMBLING_INERTIA,
    TUMBLING_OMEGA,
};
use piola::{Dim, Vector};

use crate::common;
use common::rig;

/// A lopsided cloud of particles (deterministic pseudo-random numbers).
fn particle_cloud<const D: usize>(count: usize) -> (Vec<f64>, Vec<Vector<D>>) {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let masses = (0..count).map(|_| 0.5 + next()).collect();
    let positions = (0..count)
        .map(|_| Vector::<D>::from_fn(|i, _| (1.0 + i as f64) * (next() - 0.3)))
        .collect();
    (masses, positions)
}

/// Momentum, angular momentum about a world point and kinetic energy of a
/// moving rigid body equal the particle sums of the notes (2.1.4) over the
/// particles it was built from.
fn check_state_against_particles<const D: usize>(
    orientation: <Dim<D> as RigidSpace<D>>::Orientation,
    omega: <Dim<D> as RigidSpace<D>>::Angular,
) where
    Dim<D>: RigidSpace<D>,
{
    let (masses, points) = particle_cloud::<D>(40);
    let props = MassProperties::<D>::from_particles(&masses, &points).unwrap();
    let model = RigidBodyModel::<D>::from_mass_properties(&props).unwrap();
    let position = Vector::<D>::from_fn(|i, _| 0.7 - 0.4 * i as f64);
    let mut state = RigidBodyState::<D>::at_rest(position, orientation);
    state.velocity = Vector::<D>::from_fn(|i, _| 1.5 - i as f64);
    state.set_angular_velocity(&model, &omega);
    // omega = I^-1 L recovers the angular velocity that set L = I omega.
    let w = state.angular_velocity(&model);
    let dw = w - omega;
    assert!(
        <Dim<D> as RigidSpace<D>>::angular_dot(&dw, &dw).sqrt() < 1e-12,
        "omega round trip"
    );
    let origin = Vector::<D>::from_fn(|i, _| -0.3 + 0.2 * i as f64);
    let mut p = Vector::<D>::zeros();
    let mut l = <Dim<D> as RigidSpace<D>>::angular_zero();
    let mut e = 0.0;
    for (m, x_obj) in masses.iter().zip(&points) {
        let r_hat = x_obj - props.center_of_mass;
        let x = state.world_point(&r_hat);
        // object <-> world conversions are inverse to each other.
        assert!((state.object_point(&x) - r_hat).norm() < 1e-13);
        let v = state.point_velocity(&model, &x);
        p += v * *m;
        l += <Dim<D> as RigidSpace<D>>::cross(&(x - origin), &(v * *m));
        e += 0.5 * m * v.norm_squared();
    }
    // Sums of 40 terms of size ~1: rounding is ~1e-14; 1e-11 leaves margin.
    assert!((state.momentum(&model) - p).norm() < 1e-11 * p.norm());
    let dl = state.angular_momentum_about(&model, &origin) - l;
    let l_norm = <Dim<D> as RigidSpace<D>>::angular_dot(&l, &l).sqrt();
    assert!(<Dim<D> as RigidSpace<D>>::angular_dot(&dl, &dl).sqrt() < 1e-11 * l_norm);
    assert!((state.kinetic_energy(&model) - e).abs() < 1e-11 * e);
}

#[test]
fn state_quantities_match_particle_sums_3d() {
    let q = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0);
    check_state_against_particles::<3>(q, Vector3::new(0.4, -2.0, 1.3));
}

#[test]
fn state_quantities_match_particle_sums_2d() {
    check_state_against_particles::<2>(0.9, -1.7);
}

#[test]
fn world_inertia_is_rotated_object_inertia() {
    let model = RigidBodyModel::<3>::dynamic(
        2.0,
        Matrix3::new(3.0, 0.2, 0.1, 0.2, 2.0, -0.3, 0.1, -0.3, 1.5),
    )
    .unwrap();
    let q = UnitQuaternion::from_euler_angles(0.5, 0.2, -0.8);
    let s = RigidBodyState::<3>::at_rest(Vector3::zeros(), q);
    let r = q.to_rotation_matrix().into_inner();
    // One product of 3x3 matrices of size ~3: rounding ~1e-15.
    assert!(
        (s.inertia_world(&model) - r * model.inertia_object_space * r.transpose()).norm() < 1e-13
    );
    assert!(
        (s.inertia_world(&model) * s.inverse_inertia_world(&model) - Matrix3::identity()).norm()
            < 1e-13
    );
}

/// Torque-free tumbling about the intermediate axis (the Dzhanibekov
/// effect), compared with an independent RK4 integration of Euler's
/// equations in the body frame at a 100x smaller step.
#[test]
fn torque_free_tumbling_conserves_and_flips_on_time() {
    let report = tumbling(60.0, 1e-3).unwrap();
    // World L is the state variable and a torque-free step never writes it:
    // exact to rounding.
    assert!(
        report.momentum_drift_rel < 1e-12,
        "|L| drift {}",
        report.momentum_drift_rel
    );
    // The midpoint rotation conserves energy up to the Newton tolerance and
    // rounding (~1e-13 over 60000 steps); the requirement is 1e-6.
    assert!(
        report.energy_drift_rel < 1e-6,
        "energy drift {}",
        report.energy_drift_rel
    );

    // Reference: RK4 on I w' = (I w) x w, dt = 1e-5 (error ~ (dt |w|)^4 per
    // unit time, far below the 1e-4 tolerance).
    let i = Vector3::from(TUMBLING_INERTIA);
    let rhs = |w: &Vector3<f64>| (i.component_mul(w)).cross(w).component_div(&i);
    let mut w = Vector3::from(TUMBLING_OMEGA);
    let h = 1e-5;
    let mut reference = Vec::new();
    let steps = (60.0 / h) as usize;
    for n in 0..steps {
        let k1 = rhs(&w);
        let k2 = rhs(&(w + k1 * (h / 2.0)));
        let k3 = rhs(&(w + k2 * (h / 2.0)));
        let k4 = rhs(&(w + k3 * h));
        let next = w + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        if (w.y > 0.0) != (next.y > 0.0) {
            reference.push(n as f64 * h + h * w.y / (w.y - next.y));
        }
        w = next;
    }
    println!(
        "tumbling: {} flips, mean interval {:.6} s, energy drift {:.3e}, |L| drift {:.3e}",
        report.flip_count,
        report.flip_interval_mean,
        report.energy_drift_rel,
        report.momentum_drift_rel
    );
    println!("engine flips    {:?}", report.flip_times);
    println!("reference flips {:?}", reference);
    assert_eq!(report.flip_count, reference.len(), "flip count");
    assert!(report.flip_count >= 10, "expected about 11 flips in 60 s");
    for k in 1..reference.len() {
        let ours = report.flip_times[k] - report.flip_times[k - 1];
        let theirs = reference[k] - reference[k - 1];
        // Requirement of the issue: intervals agree to 1e-4 relative.
        assert!(
            (ours - theirs).abs() < 1e-4 * theirs,
            "interval {k}: {ours} vs reference {theirs}"
        );
    }
}

/// Gravity and a force at a point: symplectic Euler kicks give
/// `v_n = v_0 + n dt a`, `x_n = x_0 + dt^2 a n (n+1)/2`, and the torque
/// `r x f` changes L by `dt r x f`.
fn check_forces<const D: usize>(torque_arm: Vector<D>)
where
    Dim<D>: piola::Spatial<D>,
{
    let props = MassProperties::<D>::from_particles(
        &[1.0, 2.0, 1.5],
        &[
            Vector::<D>::from_fn(|i, _| i as f64),
            Vector::<D>::from_fn(|i, _| 1.0 - i as f64),
            Vector::<D>::from_fn(|i, _| 0.5 * (i as f64 + 1.0)),
        ],
    )
    .unwrap();
    let dynamic = RigidBodyModel::<D>::from_mass_properties(&props).unwrap();
    let gravity = Vector::<D>::from_fn(|i, _| if i == 1 { -9.81 } else { 0.0 });
    let script_v = Vector::<D>::from_fn(|i, _| 0.25 * (i as f64 + 1.0));
    let bodies = vec![
        dynamic,
        RigidBodyModel::<D>::fixed(),
        RigidBodyModel::<D>::kinematic(script_v, <Dim<D> as RigidSpace<D>>::angular_zero()),
    ];
    let start = RigidBodyState::<D>::at_rest(
        Vector::<D>::zeros(),
        <Dim<D> as RigidSpace<D>>::identity_orientation(),
    );
    let (world, mut state, mut sim) = rig(bodies, vec![start; 3], Vec::new(), gravity).unwrap();
    let dt = 1e-2;
    let n = 100;
    for _ in 0..n {
        sim.step(&world, &mut state, dt).unwrap();
    }
    let nf = n as f64;
    // Free flight under gravity is integrated exactly (x = g t^2 / 2; the
    // world step's free-flight drift), not by symplectic Euler's
    // g dt^2 n (n + 1) / 2. 100 steps of O(1) additions: rounding ~1e-14.
    let t = nf * dt;
    let expect_x = gravity * (0.5 * t * t);
    assert!((state.rigid[0].position - expect_x).norm() < 1e-12);
    assert!((state.rigid[0].velocity - gravity * (nf * dt)).norm() < 1e-12);
    assert_eq!(
        state.rigid[1].position,
        Vector::<D>::zeros(),
        "static body moved"
    );
    assert!(
        (state.rigid[2].position - script_v * (nf * dt)).norm() < 1e-12,
        "kinematic script"
    );

    // One step with a force at a point and no gravity effect on L.
    let before = state.rigid[0];
    let f = Vector::<D>::from_fn(|i, _| 2.0 - 3.0 * i as f64);
    let at = before.position + torque_arm;
    sim.loads.apply_force_at_point(0, &before, &f, &at);
    let tau = <Dim<D> as RigidSpace<D>>::cross(&torque_arm, &f);
    // r x f evaluated from world points vs from the arm: rounding only.
    let dtau = sim.loads.torque(0) - tau;
    assert!(<Dim<D> as RigidSpace<D>>::angular_dot(&dtau, &dtau).sqrt() < 1e-13);
    sim.step(&world, &mut state, dt).unwrap();
    let dl = state.rigid[0].angular_momentum - before.angular_momentum - tau * dt;
    assert!(<Dim<D> as RigidSpace<D>>::angular_dot(&dl, &dl).sqrt() < 1e-14);
    let dv = state.rigid[0].velocity - before.velocity - (gravity + f / dynamic.mass) * dt;
    assert!(dv.norm() < 1e-13);
    // Accumulators are consumed by the step.
    assert_eq!(sim.loads.force(0), Vector::<D>::zeros());
}

#[test]
fn gravity_forces_torques_static_and_kinematic_3d() {
    check_forces::<3>(Vector3::new(0.3, -0.2, 0.5));
}

#[test]
fn gravity_forces_torques_static_and_kinematic_2d() {
    check_forces::<2>(Vector2::new(0.3, -0.2));
}

/// 2D torque-free rotation is exact: theta = omega t and L, E constant.
#[test]
fn free_rotation_2d_is_exact() {
    let props = MassProperties::<2>::rectangle(3.0, Vector2::new(0.4, 1.2)).unwrap();
    let model = RigidBodyModel::<2>::from_mass_properties(&props).unwrap();
    let mut body = RigidBodyState::<2>::at_rest(Vector2::zeros(), 0.0);
    body.set_angular_velocity(&model, &2.5);
    let (world, mut state, mut sim) =
        rig(vec![model], vec![body], Vec::new(), Vector2::zeros()).unwrap();
    let e0 = world.kinetic_energy(&state);
    for _ in 0..10_000 {
        sim.step(&world, &mut state, 1e-3).unwrap();
    }
    // 10^4 additions of 2.5e-3: rounding ~1e-12 in an angle of 25 rad.
    assert!((state.rigid[0].orientation - 25.0).abs() < 1e-10);
    assert!((world.kinetic_energy(&state) - e0).abs() < 1e-14 * e0);
}

/// A torque-free body with a non-diagonal object-space inertia keeps world
/// L and its energy too (the integrator does not need principal axes).
#[test]
fn free_rotation_non_principal_inertia_conserves() {
    let inertia = Matrix3::new(2.0, 0.3, -0.2, 0.3, 1.5, 0.1, -0.2, 0.1, 3.0);
    let model = RigidBodyModel::<3>::dynamic(1.0, inertia).unwrap();
    let mut body = RigidBodyState::<3>::at_rest(
        Vector3::zeros(),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    body.set_angular_velocity(&model, &Vector3::new(1.0, 4.0, -2.0));
    let (world, mut state, mut sim) =
        rig(vec![model], vec![body], Vec::new(), Vector3::zeros()).unwrap();
    let e0 = world.kinetic_energy(&state);
    let l0 = state.rigid[0].angular_momentum;
    for _ in 0..20_000 {
        sim.step(&world, &mut state, 1e-3).unwrap();
    }
    assert_eq!(
        state.rigid[0].angular_momentum, l0,
        "torque-free L is never written"
    );
    // Rounding random walk over 2e4 steps: ~1e-14; 1e-10 leaves margin.
    assert!((world.kinetic_energy(&state) - e0).abs() < 1e-10 * e0);
    // Orientation stays a unit quaternion.
    assert!((state.rigid[0].orientation.into_inner().norm() - 1.0).abs() < 1e-15);
}
