//! Impulses, the K matrix, the (K_a + K_b) solve and the collision impulse,
//! in 2D and 3D (one generic test body per property).

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector3};
use piola::rigid::{
    apply_impulse, collision_impulse, exchange_impulse, k_matrix, pack_twist, relative_twist,
    solve_impulse, twist_len, MassProperties, RigidBodyModel, RigidBodyState, RigidSpace,
};
use piola::{Dim, PiolaError, Vector};

type Ang<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;

fn ang_norm<const D: usize>(a: &Ang<D>) -> f64
where
    Dim<D>: RigidSpace<D>,
{
    <Dim<D> as RigidSpace<D>>::angular_dot(a, a).sqrt()
}

/// Two moving bodies with unequal, non-diagonal inertia.
fn two_bodies<const D: usize>(
    qa: <Dim<D> as RigidSpace<D>>::Orientation,
    qb: <Dim<D> as RigidSpace<D>>::Orientation,
) -> [(RigidBodyModel<D>, RigidBodyState<D>); 2]
where
    Dim<D>: RigidSpace<D>,
{
    let make = |scale: f64, q, shift: f64| {
        let pts: Vec<Vector<D>> = (0..6)
            .map(|k| {
                Vector::<D>::from_fn(|i, _| {
                    scale * (((k * 7 + i * 3) % 5) as f64 - 2.0 + 0.1 * i as f64)
                })
            })
            .collect();
        let masses: Vec<f64> = (0..6).map(|k| 1.0 + 0.3 * k as f64).collect();
        let props = MassProperties::<D>::from_particles(&masses, &pts).unwrap();
        let model = RigidBodyModel::<D>::from_mass_properties(&props).unwrap();
        let mut s =
            RigidBodyState::<D>::at_rest(Vector::<D>::from_fn(|i, _| shift + i as f64 * 0.2), q);
        s.velocity = Vector::<D>::from_fn(|i, _| shift - 0.5 * i as f64);
        s.set_angular_velocity(
            &model,
            &<Dim<D> as RigidSpace<D>>::angular_from_fn(|k| 0.7 - 0.4 * k as f64 * shift),
        );
        (model, s)
    };
    [make(1.0, qa, 0.5), make(0.6, qb, -1.0)]
}

/// K is symmetric positive definite and maps an impulse pair applied at a
/// point to the change of (point velocity, angular velocity) there.
fn check_k_matrix<const D: usize>(q: <Dim<D> as RigidSpace<D>>::Orientation)
where
    Dim<D>: RigidSpace<D>,
{
    let [(m, s), _] = two_bodies::<D>(q, q);
    let x = s.position + Vector::<D>::from_fn(|i, _| 0.8 - 0.5 * i as f64);
    let k = k_matrix(&m, &s, &x);
    let n = twist_len::<D>();
    assert_eq!(k.nrows(), n);
    assert!((&k - k.transpose()).norm() == 0.0, "K symmetric");
    let eig = k.clone().symmetric_eigen();
    assert!(
        eig.eigenvalues.min() > 0.0,
        "K positive definite: {}",
        eig.eigenvalues
    );
    let j = Vector::<D>::from_fn(|i, _| 0.3 + i as f64);
    let jt = <Dim<D> as RigidSpace<D>>::angular_from_fn(|i| -0.2 + 0.1 * i as f64);
    let mut after = s;
    apply_impulse(&m, &mut after, &x, &j, &jt);
    let dv = after.point_velocity(&m, &x) - s.point_velocity(&m, &x);
    let dw = after.angular_velocity(&m) - s.angular_velocity(&m);
    let predicted = &k * pack_twist::<D>(&j, &jt);
    // Products of O(1) numbers: rounding ~1e-15; 1e-12 leaves margin.
    assert!((predicted - pack_twist::<D>(&dv, &dw)).norm() < 1e-12);
    // A static body contributes K = 0.
    let fixed = RigidBodyModel::<D>::fixed();
    assert_eq!(k_matrix(&fixed, &s, &x), DMatrix::zeros(n, n));
}

#[test]
fn k_matrix_is_spd_and_predicts_velocity_change_3d() {
    check_k_matrix::<3>(UnitQuaternion::from_euler_angles(0.2, 1.0, -0.6));
}

#[test]
fn k_matrix_is_spd_and_predicts_velocity_change_2d() {
    check_k_matrix::<2>(0.8);
}

/// The impulse from the (K_a + K_b) solve produces the requested change of
/// relative twist, and exchanging it conserves momentum and angular momentum.
fn check_solve_and_conservation<const D: usize>(
    qa: <Dim<D> as RigidSpace<D>>::Orientation,
    qb: <Dim<D> as RigidSpace<D>>::Orientation,
) where
    Dim<D>: RigidSpace<D>,
{
    let [(ma, mut sa), (mb, mut sb)] = two_bodies::<D>(qa, qb);
    let x = Vector::<D>::from_fn(|i, _| 0.1 * i as f64 - 0.3);
    let wanted = DVector::from_fn(twist_len::<D>(), |i, _| 0.5 - 0.3 * i as f64);
    let before = relative_twist((&ma, &sa), (&mb, &sb), &x);
    let origin = Vector::<D>::from_fn(|i, _| 2.0 + i as f64);
    let p0 = sa.momentum(&ma) + sb.momentum(&mb);
    let l0 = sa.angular_momentum_about(&ma, &origin) + sb.angular_momentum_about(&mb, &origin);
    let (j, jt) = solve_impulse((&ma, &sa), (&mb, &sb), &x, &wanted).unwrap();
    exchange_impulse((&ma, &mut sa), (&mb, &mut sb), &x, &j, &jt);
    let after = relative_twist((&ma, &sa), (&mb, &sb), &x);
    // Cholesky of a well-conditioned 3x3 / 6x6: residual ~1e-15; the issue asks 1e-10.
    assert!(
        (after - before - &wanted).norm() < 1e-10 * wanted.norm(),
        "requested velocity change"
    );
    let p1 = sa.momentum(&ma) + sb.momentum(&mb);
    let l1 = sa.angular_momentum_about(&ma, &origin) + sb.angular_momentum_about(&mb, &origin);
    // Equal and opposite impulses at one point cancel exactly up to rounding
    // of O(10) numbers (~1e-15); the issue asks 1e-12.
    assert!((p1 - p0).norm() < 1e-12 * p0.norm().max(1.0));
    assert!(ang_norm::<D>(&(l1 - l0)) < 1e-12 * ang_norm::<D>(&l0).max(1.0));

    // Against a static body only a moves, and the solve still hits the target.
    let ground = RigidBodyModel::<D>::fixed();
    let sg = RigidBodyState::<D>::at_rest(
        Vector::<D>::zeros(),
        <Dim<D> as RigidSpace<D>>::identity_orientation(),
    );
    let before = relative_twist((&ma, &sa), (&ground, &sg), &x);
    let (j, jt) = solve_impulse((&ma, &sa), (&ground, &sg), &x, &wanted).unwrap();
    let mut sg_after = sg;
    exchange_impulse((&ma, &mut sa), (&ground, &mut sg_after), &x, &j, &jt);
    assert_eq!(sg_after, sg, "static body unaffected");
    let after = relative_twist((&ma, &sa), (&ground, &sg), &x);
    assert!((after - before - &wanted).norm() < 1e-10 * wanted.norm());
    // Two static bodies: no impulse can change anything.
    assert!(matches!(
        solve_impulse((&ground, &sg), (&ground, &sg), &x, &wanted),
        Err(PiolaError::InvalidInput(_))
    ));
}

#[test]
fn impulse_solve_hits_target_and_conserves_3d() {
    check_solve_and_conservation::<3>(
        UnitQuaternion::from_euler_angles(0.2, 1.0, -0.6),
        UnitQuaternion::from_euler_angles(-1.3, 0.4, 2.2),
    );
}

#[test]
fn impulse_solve_hits_target_and_conserves_2d() {
    check_solve_and_conservation::<2>(0.4, -2.1);
}

/// After the collision impulse the relative normal velocity is -eps times
/// the one before (notes 2.2.2).
fn check_collision<const D: usize>(
    qa: <Dim<D> as RigidSpace<D>>::Orientation,
    qb: <Dim<D> as RigidSpace<D>>::Orientation,
) where
    Dim<D>: RigidSpace<D>,
{
    let [(ma, mut sa), (mb, mut sb)] = two_bodies::<D>(qa, qb);
    let x = Vector::<D>::from_fn(|i, _| 0.2 - 0.1 * i as f64);
    let normal = Vector::<D>::from_fn(|i, _| 1.0 + i as f64).normalize();
    let vn = |sa: &RigidBodyState<D>, sb: &RigidBodyState<D>| {
        normal.dot(&(sa.point_velocity(&ma, &x) - sb.point_velocity(&mb, &x)))
    };
    for eps in [0.0, 0.35, 1.0] {
        let (mut a, mut b) = (sa, sb);
        let before = vn(&a, &b);
        assert!(before.abs() > 0.1, "test needs a nonzero approach speed");
        let j = collision_impulse((&ma, &a), (&mb, &b), &x, &normal, eps).unwrap();
        exchange_impulse(
            (&ma, &mut a),
            (&mb, &mut b),
            &x,
            &j,
            &<Dim<D> as RigidSpace<D>>::angular_zero(),
        );
        // A scalar formula on O(1) numbers: rounding ~1e-15.
        assert!(
            (vn(&a, &b) + eps * before).abs() < 1e-12 * before.abs(),
            "eps {eps}"
        );
        // Energy never increases for eps <= 1 (equal for eps = 1).
        let e = |a: &RigidBodyState<D>, b: &RigidBodyState<D>| {
            a.kinetic_energy(&ma) + b.kinetic_energy(&mb)
        };
        assert!(e(&a, &b) <= e(&sa, &sb) * (1.0 + 1e-12));
        if eps == 1.0 {
            assert!((e(&a, &b) - e(&sa, &sb)).abs() < 1e-12 * e(&sa, &sb));
        }
    }
    let j = collision_impulse((&ma, &sa), (&mb, &sb), &x, &normal, 0.5).unwrap();
    exchange_impulse(
        (&ma, &mut sa),
        (&mb, &mut sb),
        &x,
        &j,
        &<Dim<D> as RigidSpace<D>>::angular_zero(),
    );
    assert!(collision_impulse((&ma, &sa), (&mb, &sb), &x, &(normal * 2.0), 0.5).is_err());
    assert!(collision_impulse((&ma, &sa), (&mb, &sb), &x, &normal, 1.5).is_err());
}

#[test]
fn collision_impulse_restitution_3d() {
    check_collision::<3>(
        UnitQuaternion::from_euler_angles(0.2, 1.0, -0.6),
        UnitQuaternion::from_euler_angles(-1.3, 0.4, 2.2),
    );
}

#[test]
fn collision_impulse_restitution_2d() {
    check_collision::<2>(0.4, -2.1);
}

#[test]
fn k_matrix_at_com_is_block_diagonal() {
    // r = 0: K reduces to diag(m^-1 delta, I^-1) (notes 2.2.1).
    let props = MassProperties::cuboid(2.0, Vector3::new(1.0, 2.0, 3.0)).unwrap();
    let m = RigidBodyModel::<3>::from_mass_properties(&props).unwrap();
    let s = RigidBodyState::<3>::at_rest(Vector3::new(1.0, 2.0, 3.0), UnitQuaternion::identity());
    let k = k_matrix(&m, &s, &s.position);
    let inv_i = s.inverse_inertia_world(&m);
    for r in 0..6 {
        for c in 0..6 {
            let expect = match (r < 3, c < 3) {
                (true, true) if r == c => 1.0 / props.mass,
                (false, false) => inv_i[(r - 3, c - 3)],
                _ => 0.0,
            };
            assert!((k[(r, c)] - expect).abs() < 1e-15, "K[{r},{c}]");
        }
    }
}
