//! The dimension-specific part of rigid-body mechanics.
//!
//! Everything else in `rigid/` is one generic code path over `const D: usize`
//! bounded by `Dim<D>: RigidSpace<D>`. The lecture notes (section 2.1.3-2.1.5)
//! treat 2D as the xy plane of 3D: angular velocity, angular momentum and
//! torque are `(0, 0, w)`, so they become scalars, the inertia becomes the
//! scalar `I_33 = sum m r.r`, and the cross product `r x f` of two in-plane
//! vectors is the scalar `r_x f_y - r_y f_x`. With those conventions the 3D
//! formulas hold verbatim in 2D; this trait supplies exactly the operations
//! whose closed form differs.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Quaternion, SymmetricEigen, UnitQuaternion, Vector3};

use crate::dim::{Dim, Matrix, Vector};
use crate::error::{PiolaError, Result};
use crate::geometry::Shape;

use super::mass_properties::MassProperties;

/// Dimension-specific rigid-body operations (orientation, angular vectors,
/// inertia). Implemented for `Dim<2>` and `Dim<3>`.
pub trait RigidSpace<const D: usize>: Send + Sync + 'static {
    /// Orientation: an angle in radians (2D) or a unit quaternion (3D).
    type Orientation: Copy + Debug + PartialEq + Send + Sync;
    /// Angular vectors (angular velocity, angular momentum, torque, angular
    /// impulse, rotation vectors): a scalar in 2D, a 3-vector in 3D.
    type Angular: Copy
        + Debug
        + PartialEq
        + Send
        + Sync
        + Add<Output = Self::Angular>
        + Sub<Output = Self::Angular>
        + Neg<Output = Self::Angular>
        + Mul<f64, Output = Self::Angular>
        + AddAssign
        + SubAssign;
    /// Inertia: a scalar in 2D, a symmetric 3x3 matrix in 3D.
    type Inertia: Copy
        + Debug
        + PartialEq
        + Send
        + Sync
        + Add<Output = Self::Inertia>
        + Sub<Output = Self::Inertia>
        + Mul<f64, Output = Self::Inertia>
        + Mul<Self::Angular, Output = Self::Angular>;

    /// Number of angular degrees of freedom (1 in 2D, 3 in 3D); a twist
    /// (linear, angular) has `D + ANGULAR_DIM` components.
    const ANGULAR_DIM: usize;
    /// Number of stored orientation components (the angle; w, x, y, z).
    const ORIENTATION_DIM: usize;

    fn identity_orientation() -> Self::Orientation;
    /// Stored component `i` of an orientation (below `ORIENTATION_DIM`):
    /// checkpoints write these bits and read them back unchanged.
    fn orientation_component(q: &Self::Orientation, i: usize) -> f64;
    /// The orientation with the given stored components, taken as they are
    /// (no renormalisation, so a saved state restores bit for bit).
    fn orientation_from_fn(f: impl FnMut(usize) -> f64) -> Self::Orientation;
    /// The orientation as a unit quaternion `[w, x, y, z]`; in 2D the
    /// rotation by the angle about z.
    fn quaternion_wxyz(q: &Self::Orientation) -> [f64; 4];
    /// Rotation matrix `R` of an orientation (object space -> world space).
    fn rotation_matrix(q: &Self::Orientation) -> Matrix<D>;
    /// Remove accumulated rounding from an orientation (3D: renormalise the
    /// quaternion; 2D: nothing, the angle is kept unwrapped so it stays
    /// continuous in time).
    fn renormalize(q: &Self::Orientation) -> Self::Orientation;
    /// Rotate an orientation by the world-space rotation vector `theta`:
    /// `R <- exp(theta*) R` (exact exponential).
    fn rotate_world(q: &Self::Orientation, theta: &Self::Angular) -> Self::Orientation;
    /// Relative orientation `q_a^-1 q_b` (b expressed in a's frame).
    fn relative_orientation(qa: &Self::Orientation, qb: &Self::Orientation) -> Self::Orientation;
    /// World-space rotation vector `e` of `q_a rest q_b^-1`, the rotation
    /// that would carry b onto the pose `q_a rest`. To first order
    /// `de/dt = omega_a - omega_b`, so it is the position-level error whose
    /// velocity-level counterpart is the relative angular velocity.
    fn orientation_error(
        qa: &Self::Orientation,
        qb: &Self::Orientation,
        rest: &Self::Orientation,
    ) -> Self::Angular;

    /// Cross product `r x f` of two D-vectors (a scalar in 2D).
    fn cross(r: &Vector<D>, f: &Vector<D>) -> Self::Angular;
    /// `omega x r` for an angular vector and a D-vector.
    fn angular_cross(w: &Self::Angular, r: &Vector<D>) -> Vector<D>;
    fn angular_zero() -> Self::Angular;
    fn angular_dot(a: &Self::Angular, b: &Self::Angular) -> f64;
    /// Components of an angular vector (`ANGULAR_DIM` of them).
    fn angular_component(a: &Self::Angular, i: usize) -> f64;
    fn angular_from_fn(f: impl FnMut(usize) -> f64) -> Self::Angular;
    /// Object-space angular vector to world space (`R a`; identity in 2D).
    fn angular_to_world(q: &Self::Orientation, a: &Self::Angular) -> Self::Angular;
    /// World-space angular vector to object space (`R^T a`; identity in 2D).
    fn angular_to_object(q: &Self::Orientation, a: &Self::Angular) -> Self::Angular;

    fn inertia_zero() -> Self::Inertia;
    /// World-space inertia `I = R I^ R^T` (notes 2.1.4; orientation-free in 2D).
    fn inertia_to_world(q: &Self::Orientation, inertia_object: &Self::Inertia) -> Self::Inertia;
    /// Inverse of a symmetric positive definite inertia; `None` otherwise.
    fn inertia_inverse(inertia: &Self::Inertia) -> Option<Self::Inertia>;
    /// `m r* r*^T`, the inertia of a point mass at offset r (notes 2.1.4);
    /// also the parallel-axis term.
    fn point_inertia(mass: f64, r: &Vector<D>) -> Self::Inertia;
    /// The second moment `S = sum m_i r_i r_i^T` whose rigid rotations have
    /// the inertia's kinetic energy: `tr(I)/2 1 - I` in 3D (exact), `I/2 1`
    /// in 2D (the scalar inertia is `tr S`; its split between the axes,
    /// which no rotation sees, is taken even).
    fn second_moment(inertia: &Self::Inertia) -> Matrix<D>;
    /// The orientation of the rotation nearest to `m` (Frobenius norm).
    fn orientation_from_matrix(m: &Matrix<D>) -> Self::Orientation;
    /// The angular vector `w` of the skew part of `m`: `(m - m^T)/2 = w*`.
    fn angular_of_skew(m: &Matrix<D>) -> Self::Angular;
    /// Principal moments (ascending) and the rotation from the principal
    /// frame to the frame the inertia is written in: `I = Q diag(moments) Q^T`.
    fn principal_frame(inertia: &Self::Inertia) -> (Vector<D>, Self::Orientation)
    where
        Self: Sized;

    /// Torque-free rotation over `dt` with world angular momentum `l` held
    /// fixed (see `docs/rigid-bodies.md`, "Integrator"). 2D: `theta += dt L/I`,
    /// exact. 3D: the implicit midpoint rule on Euler's equations in the body
    /// frame composed with the Cayley rotation it implies, which conserves
    /// both quadratic invariants (energy and |L|) exactly and keeps world L
    /// unchanged by construction.
    fn advance_free_rotation(
        q: &Self::Orientation,
        l: &Self::Angular,
        inertia_object: &Self::Inertia,
        inverse_inertia_object: &Self::Inertia,
        dt: f64,
    ) -> Result<Self::Orientation>;

    /// Unit world-space angular directions that a hinge with world axis
    /// `axis` locks (two vectors perpendicular to the axis in 3D; none in 2D,
    /// where a hinge is a point joint). Returns the directions and how many
    /// of the two slots are used.
    fn hinge_locked_directions(axis: &Self::Angular) -> ([Self::Angular; 2], usize);
    /// Hinge alignment error `a_b x a_a` of the two bodies' world axes: to
    /// first order it is the part of the relative rotation of a with respect
    /// to b perpendicular to the axis, so its rate is the perpendicular part
    /// of `omega_a - omega_b`. Zero in 2D.
    fn hinge_error(axis_a: &Self::Angular, axis_b: &Self::Angular) -> Self::Angular;

    /// Mass properties of a solid primitive of uniform `density` in its
    /// object space (a half-space has none: it can only be static).
    fn shape_mass_properties(shape: &Shape<D>, density: f64) -> Result<MassProperties<D>>
    where
        Self: Sized,
        Dim<D>: RigidSpace<D>;
}

fn unbounded_mass() -> PiolaError {
    PiolaError::InvalidInput("a half-space has infinite mass: make it a static body".into())
}

impl RigidSpace<2> for Dim<2> {
    type Orientation = f64;
    type Angular = f64;
    type Inertia = f64;
    const ANGULAR_DIM: usize = 1;
    const ORIENTATION_DIM: usize = 1;

    fn identity_orientation() -> f64 {
        0.0
    }

    fn orientation_component(theta: &f64, _i: usize) -> f64 {
        *theta
    }

    fn orientation_from_fn(mut f: impl FnMut(usize) -> f64) -> f64 {
        f(0)
    }

    fn quaternion_wxyz(theta: &f64) -> [f64; 4] {
        let (s, c) = (0.5 * theta).sin_cos();
        [c, 0.0, 0.0, s]
    }

    fn rotation_matrix(theta: &f64) -> Matrix<2> {
        let (s, c) = theta.sin_cos();
        Matrix::<2>::new(c, -s, s, c)
    }

    fn renormalize(theta: &f64) -> f64 {
        *theta
    }

    fn rotate_world(theta: &f64, dtheta: &f64) -> f64 {
        theta + dtheta
    }

    fn relative_orientation(qa: &f64, qb: &f64) -> f64 {
        qb - qa
    }

    fn orientation_error(qa: &f64, qb: &f64, rest: &f64) -> f64 {
        qa + rest - qb
    }

    fn cross(r: &Vector<2>, f: &Vector<2>) -> f64 {
        r.x * f.y - r.y * f.x
    }

    fn angular_cross(w: &f64, r: &Vector<2>) -> Vector<2> {
        // (0, 0, w) x (r_x, r_y, 0) = (-w r_y, w r_x, 0).
        Vector::<2>::new(-w * r.y, w * r.x)
    }

    fn angular_zero() -> f64 {
        0.0
    }

    fn angular_dot(a: &f64, b: &f64) -> f64 {
        a * b
    }

    fn angular_component(a: &f64, _i: usize) -> f64 {
        *a
    }

    fn angular_from_fn(mut f: impl FnMut(usize) -> f64) -> f64 {
        f(0)
    }

    fn angular_to_world(_q: &f64, a: &f64) -> f64 {
        *a
    }

    fn angular_to_object(_q: &f64, a: &f64) -> f64 {
        *a
    }

    fn inertia_zero() -> f64 {
        0.0
    }

    fn inertia_to_world(_q: &f64, inertia_object: &f64) -> f64 {
        *inertia_object
    }

    fn inertia_inverse(inertia: &f64) -> Option<f64> {
        (*inertia > 0.0 && inertia.is_finite()).then(|| 1.0 / inertia)
    }

    fn point_inertia(mass: f64, r: &Vector<2>) -> f64 {
        mass * r.norm_squared()
    }

    fn second_moment(inertia: &f64) -> Matrix<2> {
        Matrix::<2>::identity() * (0.5 * inertia)
    }

    fn orientation_from_matrix(m: &Matrix<2>) -> f64 {
        (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)])
    }

    fn angular_of_skew(m: &Matrix<2>) -> f64 {
        0.5 * (m[(1, 0)] - m[(0, 1)])
    }

    fn principal_frame(inertia: &f64) -> (Vector<2>, f64) {
        // The scalar 2D inertia has no axes; report it as the one moment
        // about the out-of-plane axis in both slots.
        (Vector::<2>::new(*inertia, *inertia), 0.0)
    }

    fn advance_free_rotation(
        theta: &f64,
        l: &f64,
        _inertia_object: &f64,
        inverse_inertia_object: &f64,
        dt: f64,
    ) -> Result<f64> {
        // In 2D I does not depend on the orientation, so omega = L / I is
        // constant between kicks and the rotation is exact.
        Ok(theta + dt * inverse_inertia_object * l)
    }

    fn hinge_locked_directions(_axis: &f64) -> ([f64; 2], usize) {
        ([0.0, 0.0], 0)
    }

    fn hinge_error(_axis_a: &f64, _axis_b: &f64) -> f64 {
        0.0
    }

    fn shape_mass_properties(shape: &Shape<2>, density: f64) -> Result<MassProperties<2>> {
        match *shape {
            Shape::HalfSpace { .. } => Err(unbounded_mass()),
            Shape::Ball { radius } => MassProperties::disk(density, radius),
            Shape::Box { half_extents } => MassProperties::rectangle(density, half_extents * 2.0),
            Shape::Capsule {
                radius,
                half_length,
            } => MassProperties::stadium(density, radius, 2.0 * half_length),
            Shape::Cylinder { .. } => Err(PiolaError::InvalidInput(
                "a cylinder is a 3D shape (use a box in 2D)".into(),
            )),
        }
    }
}

impl RigidSpace<3> for Dim<3> {
    type Orientation = UnitQuaternion<f64>;
    type Angular = Vector3<f64>;
    type Inertia = Matrix3<f64>;
    const ANGULAR_DIM: usize = 3;
    const ORIENTATION_DIM: usize = 4;

    fn identity_orientation() -> UnitQuaternion<f64> {
        UnitQuaternion::identity()
    }

    fn orientation_component(q: &UnitQuaternion<f64>, i: usize) -> f64 {
        Self::quaternion_wxyz(q)[i]
    }

    fn orientation_from_fn(mut f: impl FnMut(usize) -> f64) -> UnitQuaternion<f64> {
        let (w, x, y, z) = (f(0), f(1), f(2), f(3));
        UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
    }

    fn quaternion_wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
        [q.w, q.i, q.j, q.k]
    }

    fn rotation_matrix(q: &UnitQuaternion<f64>) -> Matrix<3> {
        q.to_rotation_matrix().into_inner()
    }

    fn renormalize(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        UnitQuaternion::new_normalize(q.into_inner())
    }

    fn rotate_world(q: &UnitQuaternion<f64>, theta: &Vector3<f64>) -> UnitQuaternion<f64> {
        UnitQuaternion::from_scaled_axis(*theta) * q
    }

    fn relative_orientation(
        qa: &UnitQuaternion<f64>,
        qb: &UnitQuaternion<f64>,
    ) -> UnitQuaternion<f64> {
        qa.inverse() * qb
    }

    fn orientation_error(
        qa: &UnitQuaternion<f64>,
        qb: &UnitQuaternion<f64>,
        rest: &UnitQuaternion<f64>,
    ) -> Vector3<f64> {
        (qa * rest * qb.inverse()).scaled_axis()
    }

    fn cross(r: &Vector<3>, f: &Vector<3>) -> Vector3<f64> {
        r.cross(f)
    }

    fn angular_cross(w: &Vector3<f64>, r: &Vector<3>) -> Vector<3> {
        w.cross(r)
    }

    fn angular_zero() -> Vector3<f64> {
        Vector3::zeros()
    }

    fn angular_dot(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.dot(b)
    }

    fn angular_component(a: &Vector3<f64>, i: usize) -> f64 {
        a[i]
    }

    fn angular_from_fn(mut f: impl FnMut(usize) -> f64) -> Vector3<f64> {
        Vector3::new(f(0), f(1), f(2))
    }

    fn angular_to_world(q: &UnitQuaternion<f64>, a: &Vector3<f64>) -> Vector3<f64> {
        q * a
    }

    fn angular_to_object(q: &UnitQuaternion<f64>, a: &Vector3<f64>) -> Vector3<f64> {
        q.inverse_transform_vector(a)
    }

    fn inertia_zero() -> Matrix3<f64> {
        Matrix3::zeros()
    }

    fn inertia_to_world(q: &UnitQuaternion<f64>, inertia_object: &Matrix3<f64>) -> Matrix3<f64> {
        let r = q.to_rotation_matrix().into_inner();
        r * inertia_object * r.transpose()
    }

    fn inertia_inverse(inertia: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        // Cholesky both inverts and certifies positive definiteness.
        let inv = inertia.cholesky()?.inverse();
        // Symmetrise: the inverse of a symmetric matrix is symmetric, and
        // keeping it exactly so keeps K exactly symmetric.
        Some(0.5 * (inv + inv.transpose()))
    }

    fn point_inertia(mass: f64, r: &Vector<3>) -> Matrix3<f64> {
        // r* r*^T = (r.r) delta - r r^T (notes 2.1.4).
        mass * (Matrix3::identity() * r.norm_squared() - r * r.transpose())
    }

    fn second_moment(inertia: &Matrix3<f64>) -> Matrix<3> {
        // I = tr(S) 1 - S, so tr(I) = 2 tr(S).
        Matrix3::identity() * (0.5 * inertia.trace()) - inertia
    }

    fn orientation_from_matrix(m: &Matrix<3>) -> UnitQuaternion<f64> {
        // The polar factor U V^T of the proper-rotation SVD.
        let (u, _, v) = <Dim<3> as crate::dim::Spatial<3>>::svd_rotation_variant(m);
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
            u * v.transpose(),
        ))
    }

    fn angular_of_skew(m: &Matrix<3>) -> Vector3<f64> {
        0.5 * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        )
    }

    fn principal_frame(inertia: &Matrix3<f64>) -> (Vector<3>, UnitQuaternion<f64>) {
        let eig = SymmetricEigen::new(*inertia);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let moments = Vector3::new(
            eig.eigenvalues[order[0]],
            eig.eigenvalues[order[1]],
            eig.eigenvalues[order[2]],
        );
        let mut q = Matrix3::from_columns(&[
            eig.eigenvectors.column(order[0]).into_owned(),
            eig.eigenvectors.column(order[1]).into_owned(),
            eig.eigenvectors.column(order[2]).into_owned(),
        ]);
        // Eigenvectors are defined up to sign; flip one to make Q a proper
        // rotation so it can be stored as an orientation.
        if q.determinant() < 0.0 {
            q.set_column(2, &(-q.column(2)));
        }
        let rotation = nalgebra::Rotation3::from_matrix_unchecked(q);
        (moments, UnitQuaternion::from_rotation_matrix(&rotation))
    }

    fn advance_free_rotation(
        q: &UnitQuaternion<f64>,
        l: &Vector3<f64>,
        _inertia_object: &Matrix3<f64>,
        inverse_inertia_object: &Matrix3<f64>,
        dt: f64,
    ) -> Result<UnitQuaternion<f64>> {
        // Body-frame angular momentum Pi = R^T L obeys Euler's equations
        // Pi' = Pi x omega, omega = I^-1 Pi. Implicit midpoint:
        //   y = Pi_mid = Pi_n + (dt/2) y x (W y),  W = I^-1,
        // solved by Newton's method. The midpoint rule conserves every
        // quadratic invariant of this ODE: |Pi|^2 and 2E = Pi.W Pi.
        // Its update Pi_{n+1} = 2y - Pi_n equals cay(dt omega_mid)^T Pi_n with
        // omega_mid = W y and the Cayley rotation
        //   cay(a) = (1 - a*/2)^-1 (1 + a*/2),
        // so setting R_{n+1} = R_n cay(dt omega_mid) gives
        // R_{n+1} Pi_{n+1} = R_n Pi_n: world L is untouched and
        // E(R_{n+1}^T L) = E(Pi_{n+1}) = E(Pi_n). (Austin, Krishnaprasad & Wang
        // 1993, "Almost Poisson integration of rigid body systems".)
        let w = inverse_inertia_object;
        let pi_n = q.inverse_transform_vector(l);
        let scale = pi_n.norm();
        if scale == 0.0 {
            return Ok(*q);
        }
        let h = 0.5 * dt;
        let mut y = pi_n;
        let mut converged = false;
        for _ in 0..50 {
            let wy = w * y;
            let residual = y - pi_n - h * y.cross(&wy);
            // d(y x Wy)/dy = y* W - (Wy)*.
            let jac = Matrix3::identity() - h * (y.cross_matrix() * w - wy.cross_matrix());
            let delta = jac
                .lu()
                .solve(&residual)
                .ok_or_else(|| PiolaError::NotConverged {
                    solver: "rigid midpoint rotation",
                    detail: format!("singular Newton matrix at dt {dt:.3e}"),
                })?;
            y -= delta;
            // Newton converges quadratically; stop once the correction is at
            // the rounding level of Pi.
            if delta.norm() <= 4.0 * f64::EPSILON * scale {
                converged = true;
                break;
            }
        }
        let final_residual = (y - pi_n - h * y.cross(&(w * y))).norm();
        if !converged && final_residual > 1e-12 * scale {
            return Err(PiolaError::NotConverged {
                solver: "rigid midpoint rotation",
                detail: format!(
                    "residual {:.3e} relative after 50 Newton steps (dt {dt:.3e} too large for |omega|?)",
                    final_residual / scale
                ),
            });
        }
        // Unit quaternion of cay(a), a = dt omega_mid: (1, a/2) normalised
        // (rotation by 2 atan(|a|/2) about a).
        let a = dt * (w * y);
        let cayley =
            UnitQuaternion::new_normalize(Quaternion::new(1.0, 0.5 * a.x, 0.5 * a.y, 0.5 * a.z));
        Ok(UnitQuaternion::new_normalize((q * cayley).into_inner()))
    }

    fn hinge_locked_directions(axis: &Vector3<f64>) -> ([Vector3<f64>; 2], usize) {
        let n = axis.normalize();
        // Any unit vector not parallel to n seeds an orthonormal pair.
        let seed = if n.x.abs() < 0.6 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let t1 = n.cross(&seed).normalize();
        let t2 = n.cross(&t1);
        ([t1, t2], 2)
    }

    fn hinge_error(axis_a: &Vector3<f64>, axis_b: &Vector3<f64>) -> Vector3<f64> {
        axis_b.cross(axis_a)
    }

    fn shape_mass_properties(shape: &Shape<3>, density: f64) -> Result<MassProperties<3>> {
        match *shape {
            Shape::HalfSpace { .. } => Err(unbounded_mass()),
            Shape::Ball { radius } => MassProperties::sphere(density, radius),
            Shape::Box { half_extents } => MassProperties::cuboid(density, half_extents * 2.0),
            Shape::Capsule {
                radius,
                half_length,
            } => MassProperties::capsule(density, radius, 2.0 * half_length),
            Shape::Cylinder {
                radius,
                half_length,
            } => MassProperties::cylinder(density, radius, 2.0 * half_length),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The second moment of a box (sides 2a, 2b, 2c, mass m) is
    /// `m/3 diag(a^2, b^2, c^2)`; a rigid rotation's kinetic energy
    /// `tr(W S W^T)/2`, `W = w* R`, is `w.I w/2` in both dimensions.
    #[test]
    fn second_moment_gives_the_inertia_of_rigid_rotations() {
        let (m, h) = (3.0, Vector3::new(0.5, 0.2, 0.1));
        let inertia = MassProperties::cuboid(m / (8.0 * h.x * h.y * h.z), 2.0 * h)
            .unwrap()
            .inertia;
        let s = <Dim<3> as RigidSpace<3>>::second_moment(&inertia);
        let exact = Matrix3::from_diagonal(&(h.component_mul(&h) * (m / 3.0)));
        assert!((s - exact).norm() < 1e-14 * exact.norm());
        let w = Vector3::new(0.3, -1.1, 0.7);
        let r = UnitQuaternion::from_euler_angles(0.2, 0.9, -0.4);
        let rate = w.cross_matrix() * r.to_rotation_matrix().into_inner();
        let world = r.to_rotation_matrix().into_inner()
            * inertia
            * r.to_rotation_matrix().into_inner().transpose();
        let energy = 0.5 * (rate * s * rate.transpose()).trace();
        assert!((energy - 0.5 * w.dot(&(world * w))).abs() < 1e-14 * energy);
        let s2 = <Dim<2> as RigidSpace<2>>::second_moment(&2.5);
        let rate2 = <Dim<2> as RigidSpace<2>>::rotation_matrix(&0.8)
            * Matrix::<2>::new(0.0, -1.3, 1.3, 0.0);
        let energy2 = 0.5 * (rate2 * s2 * rate2.transpose()).trace();
        assert!((energy2 - 0.5 * 2.5 * 1.3f64.powi(2)).abs() < 1e-14);
    }

    /// A rotation scaled and sheared a little comes back as that rotation
    /// to first order in the perturbation, exactly without it; the skew
    /// part of `w*` is `w`.
    #[test]
    fn nearest_rotation_and_axial_vector() {
        let q = UnitQuaternion::from_euler_angles(-0.7, 0.3, 2.1);
        let r = q.to_rotation_matrix().into_inner();
        let back = <Dim<3> as RigidSpace<3>>::orientation_from_matrix(&r);
        assert!(back.angle_to(&q) < 1e-14);
        // A symmetric stretch S: the polar factor of R S is R.
        let stretch = Matrix3::new(1.01, 0.002, 0.0, 0.002, 0.99, 0.001, 0.0, 0.001, 1.0);
        let back = <Dim<3> as RigidSpace<3>>::orientation_from_matrix(&(r * stretch));
        assert!(back.angle_to(&q) < 1e-14);
        let theta = <Dim<2> as RigidSpace<2>>::orientation_from_matrix(
            &(<Dim<2> as RigidSpace<2>>::rotation_matrix(&2.9)
                * Matrix::<2>::new(1.02, 0.01, 0.01, 0.97)),
        );
        assert!((theta - 2.9).abs() < 1e-14);
        let w = Vector3::new(0.4, -2.0, 1.5);
        assert_eq!(
            <Dim<3> as RigidSpace<3>>::angular_of_skew(&w.cross_matrix()),
            w
        );
        assert_eq!(
            <Dim<2> as RigidSpace<2>>::angular_of_skew(&Matrix::<2>::new(0.0, -0.6, 0.6, 0.0)),
            0.6
        );
    }

    /// The rate of `orientation_error` is `omega_a - omega_b` at the rest
    /// pose (central differences over exact rotations).
    #[test]
    fn orientation_error_rate_is_relative_angular_velocity() {
        let qa = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let rest = UnitQuaternion::from_euler_angles(-0.5, 0.4, 0.1);
        let qb = qa * rest;
        let (wa, wb) = (Vector3::new(0.3, -1.2, 0.5), Vector3::new(-0.7, 0.2, 0.9));
        let h = 1e-6;
        let at = |t: f64| {
            let a = <Dim<3> as RigidSpace<3>>::rotate_world(&qa, &(wa * t));
            let b = <Dim<3> as RigidSpace<3>>::rotate_world(&qb, &(wb * t));
            <Dim<3> as RigidSpace<3>>::orientation_error(&a, &b, &rest)
        };
        let rate = (at(h) - at(-h)) / (2.0 * h);
        // Central difference: O(h^2) truncation plus ~1e-10 rounding.
        assert!((rate - (wa - wb)).norm() < 1e-8);
        let rate2 = {
            let e = |t: f64| {
                <Dim<2> as RigidSpace<2>>::orientation_error(
                    &(0.4 + 1.5 * t),
                    &(1.1 - 0.5 * t),
                    &0.7,
                )
            };
            (e(h) - e(-h)) / (2.0 * h)
        };
        assert!((rate2 - 2.0).abs() < 1e-8);
    }

    /// The rate of the hinge error along the locked directions is the
    /// perpendicular part of `omega_a - omega_b`.
    #[test]
    fn hinge_error_rate_is_perpendicular_relative_angular_velocity() {
        let axis = Vector3::new(0.2, -0.5, 0.8).normalize();
        let (wa, wb) = (Vector3::new(0.3, -1.2, 0.5), Vector3::new(-0.7, 0.2, 0.9));
        let h = 1e-6;
        let err = |t: f64| {
            let a = UnitQuaternion::from_scaled_axis(wa * t) * axis;
            let b = UnitQuaternion::from_scaled_axis(wb * t) * axis;
            <Dim<3> as RigidSpace<3>>::hinge_error(&a, &b)
        };
        let rate = (err(h) - err(-h)) / (2.0 * h);
        let (dirs, count) = <Dim<3> as RigidSpace<3>>::hinge_locked_directions(&axis);
        assert_eq!(count, 2);
        for t in &dirs {
            assert!(t.dot(&axis).abs() < 1e-15 && (t.norm() - 1.0).abs() < 1e-15);
            assert!((t.dot(&rate) - t.dot(&(wa - wb))).abs() < 1e-8);
        }
    }

    /// The 3D midpoint rotation conserves energy and keeps R Pi = L; one step
    /// agrees with the exact flow to second order.
    #[test]
    fn midpoint_rotation_invariants() {
        let inertia = Matrix3::new(2.0, 0.3, -0.2, 0.3, 1.5, 0.1, -0.2, 0.1, 3.0);
        let inv = inertia.try_inverse().unwrap();
        let q = UnitQuaternion::from_euler_angles(0.4, 0.1, -0.3);
        let l = Vector3::new(1.0, -2.0, 0.5);
        let energy = |q: &UnitQuaternion<f64>| {
            let pi = q.inverse_transform_vector(&l);
            0.5 * pi.dot(&(inv * pi))
        };
        let mut q1 = q;
        for _ in 0..1000 {
            q1 = <Dim<3> as RigidSpace<3>>::advance_free_rotation(&q1, &l, &inertia, &inv, 0.05)
                .unwrap();
        }
        // A large step (dt |omega| ~ 0.1) still conserves energy to rounding.
        assert!((energy(&q1) - energy(&q)).abs() < 1e-13 * energy(&q));
        // Halving dt reduces the one-step difference to the exact rotation
        // (small-step reference) about 8x (local error O(dt^3)).
        let reference = |dt: f64| {
            let mut qr = q;
            for _ in 0..1000 {
                qr = <Dim<3> as RigidSpace<3>>::advance_free_rotation(
                    &qr,
                    &l,
                    &inertia,
                    &inv,
                    dt / 1000.0,
                )
                .unwrap();
            }
            qr
        };
        let e1 = <Dim<3> as RigidSpace<3>>::advance_free_rotation(&q, &l, &inertia, &inv, 0.1)
            .unwrap()
            .angle_to(&reference(0.1));
        let e2 = <Dim<3> as RigidSpace<3>>::advance_free_rotation(&q, &l, &inertia, &inv, 0.05)
            .unwrap()
            .angle_to(&reference(0.05));
        assert!(e1 / e2 > 7.0 && e1 / e2 < 9.0, "ratio {}", e1 / e2);
    }
}
