//! Joints built on the impulse machinery: weld, ball (point) and hinge.
//!
//! A joint constrains some rows `P` of the relative twist `u = (v_rel,
//! omega_rel)` of body a with respect to body b at the joint point: all rows
//! for a weld, the linear rows for a ball, the linear rows plus the two
//! angular directions perpendicular to the axis for a 3D hinge (a 2D hinge
//! is a ball). With the impulse restricted to `P^T lambda`, the response of
//! the constrained rows is `P (K_a + K_b) P^T lambda` (the K matrix of the
//! notes, 2.2.1), so the velocity-level solve is
//!   `lambda = -(P K P^T)^-1 P u`,
//! the full 6x6 (3x3 in 2D) system for a weld and its linear 3x3 (2x2)
//! block for a ball. Joints are solved one after the other, a few
//! Gauss-Seidel sweeps in a fixed order.
//!
//! Drift correction targets the position-level errors `C` of the same rows
//! at the END of the step, in the manner of SHAKE (Ryckaert, Ciccotti &
//! Berendsen 1977): before the positions are advanced, further impulses are
//! added until drifting the bodies over dt lands them on the constraints
//! (a Baumgarte bias with factor 1 evaluated at the predicted poses and
//! iterated, all joints at once). Because the correction is made of impulses
//! exchanged at a common point, it conserves total linear and angular
//! momentum exactly; a position projection after the drift (post-
//! stabilisation) would move bodies without changing their velocities and
//! change the angular momentum by `j x (v_a - v_b)` per step, a first-order
//! drift we measured on a spinning welded pair before switching.

use nalgebra::{DMatrix, DVector};

use crate::dim::{Dim, Vector};
use crate::error::{PiolaError, Result};

use super::body::{RigidBodyModel, RigidBodyState};
use super::impulse::{
    exchange_impulse, k_matrix, k_matrix_between, relative_twist, twist_len, unpack_twist,
};
use super::space::RigidSpace;

type Orientation<const D: usize> = <Dim<D> as RigidSpace<D>>::Orientation;
type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;

/// What a joint locks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind<const D: usize>
where
    Dim<D>: RigidSpace<D>,
{
    /// All relative motion; `rest` is b's orientation in a's frame.
    Weld { rest: Orientation<D> },
    /// Relative translation of the anchor points (a ball / point joint).
    Ball,
    /// Relative translation and rotation about any axis but the hinge axis,
    /// stored in each body's object space.
    Hinge {
        axis_a: Angular<D>,
        axis_b: Angular<D>,
    },
}

/// A joint between bodies `body_a` and `body_b` (indices into the world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint<const D: usize>
where
    Dim<D>: RigidSpace<D>,
{
    pub body_a: usize,
    pub body_b: usize,
    /// The joint point in a's object space.
    pub anchor_a: Vector<D>,
    /// The joint point in b's object space.
    pub anchor_b: Vector<D>,
    pub kind: JointKind<D>,
}

impl<const D: usize> Joint<D>
where
    Dim<D>: RigidSpace<D>,
{
    fn at_anchor(
        body_a: (usize, &RigidBodyState<D>),
        body_b: (usize, &RigidBodyState<D>),
        anchor_world: &Vector<D>,
        kind: JointKind<D>,
    ) -> Self {
        Self {
            body_a: body_a.0,
            body_b: body_b.0,
            anchor_a: body_a.1.object_point(anchor_world),
            anchor_b: body_b.1.object_point(anchor_world),
            kind,
        }
    }

    /// Ball joint at a world point, from the bodies' current states.
    pub fn ball(
        body_a: (usize, &RigidBodyState<D>),
        body_b: (usize, &RigidBodyState<D>),
        anchor_world: &Vector<D>,
    ) -> Self {
        Self::at_anchor(body_a, body_b, anchor_world, JointKind::Ball)
    }

    /// Weld at a world point, freezing the current relative orientation.
    pub fn weld(
        body_a: (usize, &RigidBodyState<D>),
        body_b: (usize, &RigidBodyState<D>),
        anchor_world: &Vector<D>,
    ) -> Self {
        let rest = Dim::<D>::relative_orientation(&body_a.1.orientation, &body_b.1.orientation);
        Self::at_anchor(body_a, body_b, anchor_world, JointKind::Weld { rest })
    }

    /// Hinge at a world point about a world axis (in 2D the axis is the
    /// out-of-plane one and the hinge is a ball joint).
    pub fn hinge(
        body_a: (usize, &RigidBodyState<D>),
        body_b: (usize, &RigidBodyState<D>),
        anchor_world: &Vector<D>,
        axis_world: &Angular<D>,
    ) -> Self {
        let kind = JointKind::Hinge {
            axis_a: Dim::<D>::angular_to_object(&body_a.1.orientation, axis_world),
            axis_b: Dim::<D>::angular_to_object(&body_b.1.orientation, axis_world),
        };
        Self::at_anchor(body_a, body_b, anchor_world, kind)
    }

    /// World anchor points of a and b; they coincide when the joint holds.
    pub fn world_anchors(
        &self,
        sa: &RigidBodyState<D>,
        sb: &RigidBodyState<D>,
    ) -> (Vector<D>, Vector<D>) {
        (
            sa.world_point(&self.anchor_a),
            sb.world_point(&self.anchor_b),
        )
    }

    /// Constrained rows `P` (one per row, over the twist), their
    /// position-level errors `C` (whose rates are `P u`), and the point at
    /// which the impulse acts (the midpoint of the two anchors).
    fn rows(
        &self,
        sa: &RigidBodyState<D>,
        sb: &RigidBodyState<D>,
    ) -> (DMatrix<f64>, DVector<f64>, Vector<D>) {
        let n = twist_len::<D>();
        let angular_dim = <Dim<D> as RigidSpace<D>>::ANGULAR_DIM;
        let (pa, pb) = self.world_anchors(sa, sb);
        let gap = pa - pb;
        let mut rows: Vec<(DVector<f64>, f64)> = (0..D)
            .map(|i| {
                let mut row = DVector::zeros(n);
                row[i] = 1.0;
                (row, gap[i])
            })
            .collect();
        match &self.kind {
            JointKind::Ball => {}
            JointKind::Weld { rest } => {
                let e = Dim::<D>::orientation_error(&sa.orientation, &sb.orientation, rest);
                for k in 0..angular_dim {
                    let mut row = DVector::zeros(n);
                    row[D + k] = 1.0;
                    rows.push((row, Dim::<D>::angular_component(&e, k)));
                }
            }
            JointKind::Hinge { axis_a, axis_b } => {
                let wa = Dim::<D>::angular_to_world(&sa.orientation, axis_a);
                let wb = Dim::<D>::angular_to_world(&sb.orientation, axis_b);
                let e = Dim::<D>::hinge_error(&wa, &wb);
                let (dirs, count) = Dim::<D>::hinge_locked_directions(&wa);
                for t in dirs.iter().take(count) {
                    let mut row = DVector::zeros(n);
                    for k in 0..angular_dim {
                        row[D + k] = Dim::<D>::angular_component(t, k);
                    }
                    rows.push((row, Dim::<D>::angular_dot(t, &e)));
                }
            }
        }
        let p = DMatrix::from_fn(rows.len(), n, |r, c| rows[r].0[c]);
        let c = DVector::from_fn(rows.len(), |r, _| rows[r].1);
        (p, c, (pa + pb) * 0.5)
    }
}

/// Mutable references to two distinct bodies of a slice.
fn pair_mut<T>(items: &mut [T], a: usize, b: usize) -> (&mut T, &mut T) {
    if a < b {
        let (lo, hi) = items.split_at_mut(b);
        (&mut lo[a], &mut hi[0])
    } else {
        let (lo, hi) = items.split_at_mut(a);
        (&mut hi[0], &mut lo[b])
    }
}

/// Solve `(P K P^T) lambda = rhs` and return the impulse pair `P^T lambda`.
fn constrained_impulse<const D: usize>(
    models: &[RigidBodyModel<D>],
    states: &[RigidBodyState<D>],
    joint: &Joint<D>,
    p: &DMatrix<f64>,
    point: &Vector<D>,
    rhs: &DVector<f64>,
) -> Result<DVector<f64>>
where
    Dim<D>: RigidSpace<D>,
{
    let (a, b) = (joint.body_a, joint.body_b);
    let k = k_matrix(&models[a], &states[a], point) + k_matrix(&models[b], &states[b], point);
    let reduced = p * k * p.transpose();
    let chol = reduced.cholesky().ok_or_else(|| {
        PiolaError::InvalidInput(format!(
            "joint between bodies {a} and {b}: P K P^T is not positive definite (are both bodies static or kinematic?)"
        ))
    })?;
    Ok(p.transpose() * chol.solve(rhs))
}

/// Velocity-level Gauss-Seidel: `iterations` sweeps over the joints in
/// order, each joint removing its constrained relative velocity.
pub fn solve_velocities<const D: usize>(
    models: &[RigidBodyModel<D>],
    states: &mut [RigidBodyState<D>],
    joints: &[Joint<D>],
    iterations: usize,
) -> Result<()>
where
    Dim<D>: RigidSpace<D>,
{
    for _ in 0..iterations {
        for joint in joints {
            let (a, b) = (joint.body_a, joint.body_b);
            let (p, _, point) = joint.rows(&states[a], &states[b]);
            let u = relative_twist((&models[a], &states[a]), (&models[b], &states[b]), &point);
            let impulse = constrained_impulse(models, states, joint, &p, &point, &-(&p * u))?;
            let (j, j_tau) = unpack_twist::<D>(&impulse);
            let (sa, sb) = pair_mut(states, a, b);
            exchange_impulse((&models[a], sa), (&models[b], sb), &point, &j, &j_tau);
        }
    }
    Ok(())
}

/// Cholesky factor of the stacked constraint matrix `J K J^T`. Redundant
/// constraints make it singular; rounding then leaves either a failed
/// factorisation or one with a pivot near zero (which would produce huge,
/// nearly cancelling impulses). Both cases are damped by a small multiple
/// of the mean diagonal (damped least squares); the remaining drift
/// correction rounds absorb the bias.
fn factor_constraint_matrix(
    system: DMatrix<f64>,
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    let m = system.nrows();
    let well_conditioned = |chol: &nalgebra::Cholesky<f64, nalgebra::Dyn>| {
        let l = chol.l_dirty();
        // Pivot l_ii^2 relative to the diagonal entry it came from: near 0
        // means row i is (numerically) a combination of the rows before it.
        (0..m).all(|i| l[(i, i)] * l[(i, i)] > 1e-10 * system[(i, i)])
    };
    if let Some(chol) = system.clone().cholesky() {
        if well_conditioned(&chol) {
            return Ok(chol);
        }
    }
    let damping = 1e-9 * system.trace() / m as f64;
    (&system + DMatrix::identity(m, m) * damping).cholesky().ok_or_else(|| {
        PiolaError::InvalidInput(
            "joints: the stacked constraint matrix is not positive semi-definite (a joint between two static or kinematic bodies?)"
                .into(),
        )
    })
}

/// Drift correction (see the module documentation): `iterations` rounds of
///  1. predict the end-of-step poses by drifting copies of all bodies over
///     `dt` with their current velocities (`drift` is the world's own drift),
///  2. evaluate the stacked joint errors `C` there,
///  3. solve `(J K J^T) lambda = -C / dt` for all joints at once and apply
///     `P^T lambda` as equal and opposite impulses at the joint points of the
///     start-of-step poses.
///
/// The stacked matrix has the block `(i, k) = sum_c s_ic s_kc P_i K_c(x_i,
/// x_k) P_k^T` over the bodies c shared by joints i and k (`s = +1` for body
/// a, `-1` for body b, `K_c(x_i, x_k)` from [`k_matrix_between`]). The rows
/// are taken at the predicted poses, K at the start poses, which makes this
/// a quasi-Newton iteration whose contraction factor is of order
/// `dt |omega|`. If the constraints are redundant the matrix is singular and
/// it is regularised (damped least squares).
pub fn correct_drift<const D: usize>(
    models: &[RigidBodyModel<D>],
    states: &mut [RigidBodyState<D>],
    joints: &[Joint<D>],
    dt: f64,
    iterations: usize,
) -> Result<()>
where
    Dim<D>: RigidSpace<D>,
{
    if joints.is_empty() {
        return Ok(());
    }
    // Joints incident to each body, in joint order.
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); models.len()];
    for (i, joint) in joints.iter().enumerate() {
        incident[joint.body_a].push(i);
        incident[joint.body_b].push(i);
    }
    let sign = |joint: &Joint<D>, body: usize| if joint.body_a == body { 1.0 } else { -1.0 };
    // Impulse points: midpoints of the anchors at the start of the step.
    let points: Vec<Vector<D>> = joints
        .iter()
        .map(|j| {
            let (pa, pb) = j.world_anchors(&states[j.body_a], &states[j.body_b]);
            (pa + pb) * 0.5
        })
        .collect();
    let mut predicted = states.to_vec();
    for _ in 0..iterations {
        for ((model, start), pred) in models.iter().zip(states.iter()).zip(predicted.iter_mut()) {
            *pred = *start;
            pred.drift(model, dt)?;
        }
        let rows: Vec<_> = joints
            .iter()
            .map(|j| j.rows(&predicted[j.body_a], &predicted[j.body_b]))
            .collect();
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        for (p, _, _) in &rows {
            offsets.push(offsets[offsets.len() - 1] + p.nrows());
        }
        let m = offsets[rows.len()];
        let mut rhs = DVector::zeros(m);
        for (i, (_, c, _)) in rows.iter().enumerate() {
            rhs.rows_mut(offsets[i], c.len())
                .copy_from(&(c * (-1.0 / dt)));
        }
        let mut system = DMatrix::zeros(m, m);
        for (body, list) in incident.iter().enumerate() {
            if !models[body].is_dynamic() {
                continue;
            }
            for &i in list {
                for &k in list {
                    let (pi, pk) = (&rows[i].0, &rows[k].0);
                    let block = pi
                        * k_matrix_between(&models[body], &states[body], &points[i], &points[k])
                        * pk.transpose()
                        * (sign(&joints[i], body) * sign(&joints[k], body));
                    let mut view =
                        system.view_mut((offsets[i], offsets[k]), (pi.nrows(), pk.nrows()));
                    view += block;
                }
            }
        }
        let system = (&system + system.transpose()) * 0.5;
        let chol = factor_constraint_matrix(system)?;
        let lambda = chol.solve(&rhs);
        for (i, joint) in joints.iter().enumerate() {
            let p = &rows[i].0;
            let impulse = p.transpose() * lambda.rows(offsets[i], p.nrows());
            let (j, j_tau) = unpack_twist::<D>(&impulse);
            let (a, b) = (joint.body_a, joint.body_b);
            let (sa, sb) = pair_mut(states, a, b);
            exchange_impulse((&models[a], sa), (&models[b], sb), &points[i], &j, &j_tau);
        }
    }
    Ok(())
}
