//! Impulses on rigid bodies (notes 2.2): applying a linear and an angular
//! impulse at a point, the K matrix, the (K_a + K_b) solve for a requested
//! change of relative velocity, and the collision impulse with restitution.
//!
//! A twist is the pair (linear velocity of a point, angular velocity), and
//! an impulse pair is (j, j_tau); both are stored as `DVector` of length
//! `D + ANGULAR_DIM` (3 in 2D, 6 in 3D), linear part first. Orientations do
//! not change while impulses are applied, so the world inertia is fixed.

use nalgebra::{DMatrix, DVector};

use crate::dim::{Dim, Matrix, Vector};
use crate::error::{PiolaError, Result};

use super::body::{RigidBodyModel, RigidBodyState};
use super::space::RigidSpace;

type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;

/// A body as seen by impulse code: its model and its current state.
pub type BodyRef<'a, const D: usize> = (&'a RigidBodyModel<D>, &'a RigidBodyState<D>);

/// Number of components of a twist or impulse pair: 3 in 2D, 6 in 3D.
pub fn twist_len<const D: usize>() -> usize
where
    Dim<D>: RigidSpace<D>,
{
    D + <Dim<D> as RigidSpace<D>>::ANGULAR_DIM
}

/// Stack a linear and an angular part into one twist / impulse vector.
pub fn pack_twist<const D: usize>(linear: &Vector<D>, angular: &Angular<D>) -> DVector<f64>
where
    Dim<D>: RigidSpace<D>,
{
    DVector::from_fn(twist_len::<D>(), |i, _| {
        if i < D {
            linear[i]
        } else {
            Dim::<D>::angular_component(angular, i - D)
        }
    })
}

/// Split a twist / impulse vector into its linear and angular parts.
pub fn unpack_twist<const D: usize>(t: &DVector<f64>) -> (Vector<D>, Angular<D>)
where
    Dim<D>: RigidSpace<D>,
{
    (
        Vector::<D>::from_fn(|i, _| t[i]),
        Dim::<D>::angular_from_fn(|i| t[D + i]),
    )
}

/// Apply the impulse `j` and angular impulse `j_tau` at `world_point`:
/// `Delta p = j`, `Delta L = r x j + j_tau` with `r = x_r - x` (notes 2.2.1).
/// Static and kinematic bodies (infinite mass) are unaffected.
pub fn apply_impulse<const D: usize>(
    model: &RigidBodyModel<D>,
    state: &mut RigidBodyState<D>,
    world_point: &Vector<D>,
    j: &Vector<D>,
    j_tau: &Angular<D>,
) where
    Dim<D>: RigidSpace<D>,
{
    if !model.is_dynamic() {
        return;
    }
    let r = world_point - state.position;
    state.velocity += j * model.inverse_mass;
    state.angular_momentum += Dim::<D>::cross(&r, j) + *j_tau;
}

/// Change of (velocity of the point at offset `r_response`, angular
/// velocity) caused by the impulse pair `(j, j_tau)` applied at offset
/// `r_impulse` (offsets from the centre of mass, world axes).
fn velocity_response<const D: usize>(
    model: &RigidBodyModel<D>,
    state: &RigidBodyState<D>,
    r_response: &Vector<D>,
    r_impulse: &Vector<D>,
    j: &Vector<D>,
    j_tau: &Angular<D>,
) -> (Vector<D>, Angular<D>)
where
    Dim<D>: RigidSpace<D>,
{
    let dw = state.inverse_inertia_world(model) * (Dim::<D>::cross(r_impulse, j) + *j_tau);
    (
        j * model.inverse_mass + Dim::<D>::angular_cross(&dw, r_response),
        dw,
    )
}

/// The K matrix of the notes at `world_point`,
/// `K = [[m^-1 delta + r*^T I^-1 r*, r*^T I^-1], [I^-1 r*, I^-1]]`,
/// symmetric positive definite for a dynamic body and zero for static and
/// kinematic ones. Built column by column as the velocity response to unit
/// impulses, which is its definition.
pub fn k_matrix<const D: usize>(
    model: &RigidBodyModel<D>,
    state: &RigidBodyState<D>,
    world_point: &Vector<D>,
) -> DMatrix<f64>
where
    Dim<D>: RigidSpace<D>,
{
    let k = k_matrix_between(model, state, world_point, world_point);
    // Mathematically symmetric; remove the rounding asymmetry so Cholesky
    // sees exactly the matrix it factors.
    (&k + k.transpose()) * 0.5
}

/// The generalisation of K to two points: the change of twist at
/// `response_point` per unit impulse pair at `impulse_point`,
/// `[[m^-1 delta + r_1*^T I^-1 r_2*, r_1*^T I^-1], [I^-1 r_2*, I^-1]]`.
/// `K(x_1, x_2)^T = K(x_2, x_1)`, and `K(x, x)` is [`k_matrix`]. Couples
/// joints that share a body.
pub fn k_matrix_between<const D: usize>(
    model: &RigidBodyModel<D>,
    state: &RigidBodyState<D>,
    response_point: &Vector<D>,
    impulse_point: &Vector<D>,
) -> DMatrix<f64>
where
    Dim<D>: RigidSpace<D>,
{
    let n = twist_len::<D>();
    let r1 = response_point - state.position;
    let r2 = impulse_point - state.position;
    let mut k = DMatrix::zeros(n, n);
    for col in 0..n {
        let mut unit = DVector::zeros(n);
        unit[col] = 1.0;
        let (j, j_tau) = unpack_twist::<D>(&unit);
        let (dv, dw) = velocity_response(model, state, &r1, &r2, &j, &j_tau);
        k.set_column(col, &pack_twist::<D>(&dv, &dw));
    }
    k
}

/// `K~ = m^-1 delta + r*^T I^-1 r*`, the linear block of K (notes 2.2.2).
pub fn k_tilde<const D: usize>(
    model: &RigidBodyModel<D>,
    state: &RigidBodyState<D>,
    world_point: &Vector<D>,
) -> Matrix<D>
where
    Dim<D>: RigidSpace<D>,
{
    let r = world_point - state.position;
    let mut k = Matrix::<D>::zeros();
    for col in 0..D {
        let mut j = Vector::<D>::zeros();
        j[col] = 1.0;
        let (dv, _) = velocity_response(model, state, &r, &r, &j, &Dim::<D>::angular_zero());
        k.set_column(col, &dv);
    }
    (k + k.transpose()) * 0.5
}

/// Relative twist of a with respect to b at `world_point`:
/// `(v_a(x) - v_b(x), omega_a - omega_b)`.
pub fn relative_twist<const D: usize>(
    a: BodyRef<D>,
    b: BodyRef<D>,
    world_point: &Vector<D>,
) -> DVector<f64>
where
    Dim<D>: RigidSpace<D>,
{
    let v = a.1.point_velocity(a.0, world_point) - b.1.point_velocity(b.0, world_point);
    let w = a.1.angular_velocity(a.0) - b.1.angular_velocity(b.0);
    pack_twist::<D>(&v, &w)
}

/// The impulse pair `(j, j_tau)` which, applied to a at `world_point` and
/// with opposite sign to b, changes their relative twist there by
/// `delta_twist`: solves `(K_a + K_b) (j, j_tau) = delta_twist` by Cholesky.
pub fn solve_impulse<const D: usize>(
    a: BodyRef<D>,
    b: BodyRef<D>,
    world_point: &Vector<D>,
    delta_twist: &DVector<f64>,
) -> Result<(Vector<D>, Angular<D>)>
where
    Dim<D>: RigidSpace<D>,
{
    if delta_twist.len() != twist_len::<D>() {
        return Err(PiolaError::InvalidInput(format!(
            "solve_impulse: twist has {} components, expected {}",
            delta_twist.len(),
            twist_len::<D>()
        )));
    }
    let k = k_matrix(a.0, a.1, world_point) + k_matrix(b.0, b.1, world_point);
    let chol = k.cholesky().ok_or_else(|| {
        PiolaError::InvalidInput(
            "solve_impulse: K_a + K_b is not positive definite (are both bodies static or kinematic?)".into(),
        )
    })?;
    Ok(unpack_twist::<D>(&chol.solve(delta_twist)))
}

/// Apply `(j, j_tau)` to a and `(-j, -j_tau)` to b at the same point, which
/// conserves total linear and angular momentum (notes 2.2.1).
pub fn exchange_impulse<const D: usize>(
    a: (&RigidBodyModel<D>, &mut RigidBodyState<D>),
    b: (&RigidBodyModel<D>, &mut RigidBodyState<D>),
    world_point: &Vector<D>,
    j: &Vector<D>,
    j_tau: &Angular<D>,
) where
    Dim<D>: RigidSpace<D>,
{
    apply_impulse(a.0, a.1, world_point, j, j_tau);
    apply_impulse(b.0, b.1, world_point, &-j, &-*j_tau);
}

/// Collision impulse `j n` with
/// `j = -(1 + eps) n.v_rel / (n^T (K~_a + K~_b) n)` (notes 2.2.2), for unit
/// normal `n` and relative velocity `v_rel = v_a - v_b` at the contact
/// point. Applied to a (and `-j n` to b) it makes the relative normal
/// velocity `-eps` times the one before.
pub fn collision_impulse<const D: usize>(
    a: BodyRef<D>,
    b: BodyRef<D>,
    world_point: &Vector<D>,
    normal: &Vector<D>,
    restitution: f64,
) -> Result<Vector<D>>
where
    Dim<D>: RigidSpace<D>,
{
    if !(0.0..=1.0).contains(&restitution) {
        return Err(PiolaError::InvalidInput(format!(
            "collision_impulse: restitution {restitution} must lie in [0, 1]"
        )));
    }
    let n_len = normal.norm();
    let is_unit = (n_len - 1.0).abs() < 1e-9;
    if !is_unit {
        return Err(PiolaError::InvalidInput(format!(
            "collision_impulse: normal has length {n_len}, expected a unit vector"
        )));
    }
    let v_rel = a.1.point_velocity(a.0, world_point) - b.1.point_velocity(b.0, world_point);
    let k = k_tilde(a.0, a.1, world_point) + k_tilde(b.0, b.1, world_point);
    let denom = normal.dot(&(k * normal));
    if denom.is_nan() || denom <= 0.0 {
        return Err(PiolaError::InvalidInput(
            "collision_impulse: n^T (K~_a + K~_b) n is zero (both bodies static or kinematic)"
                .into(),
        ));
    }
    Ok(normal * (-(1.0 + restitution) * normal.dot(&v_rel) / denom))
}
