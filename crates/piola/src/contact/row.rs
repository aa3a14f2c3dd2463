//! A contact prepared for the iterative solvers: an orthonormal basis
//! (normal first, then the tangents) and, per basis direction `d` and per
//! side, the precomputed `r x d`, `I^-1 (r x d)` and `d^T K d`
//! (notes 2.2.2: `K = m^-1 delta + r*^T I^-1 r*`). The relative velocity
//! along `d` is then `d.(v_a - v_b) + (r_a x d).w_a - (r_b x d).w_b`, and an
//! impulse `lambda d` changes it with no matrix product, which is what
//! makes a sweep over thousands of contacts cheap.

use crate::dim::{Dim, Spatial, Vector};
use crate::rigid::RigidSpace;

use super::body::{Angular, SolverBody};
use super::material::ContactMaterial;

/// Per basis direction and per side: `r x d`, `I^-1 (r x d)`, and the
/// side's share `m^-1 + (r x d).I^-1 (r x d)` of `d^T K d`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Row<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    arm_a: Angular<D>,
    arm_b: Angular<D>,
    turn_a: Angular<D>,
    turn_b: Angular<D>,
    k_a: f64,
    k_b: f64,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Contact<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub a: u32,
    pub b: u32,
    pub point: Vector<D>,
    /// `basis[0]` is the normal (outward of `b`); the rest span the tangent plane.
    pub basis: [Vector<D>; D],
    rows: [Row<D>; D],
    /// Signed distance at the start of the step (negative: penetrating).
    pub gap: f64,
    pub material: ContactMaterial,
    /// Accumulated contact-pass impulse along each basis direction.
    pub impulse: [f64; D],
    pub collision_impulse: Vector<D>,
    /// Accumulated penetration-recovery (pseudo) impulse along the normal.
    pub pseudo_impulse: f64,
    /// Normal impulse that stops the approach the pair had at the start of
    /// the step (`max(-v_n, 0) / (n^T K n)`): the impact part of
    /// `impulse[0]`, which the next step must not carry (see
    /// [`Self::carried_impulse`]). Set for node contacts only.
    pub impact_impulse: f64,
    /// Normal impulse carried into this step's elastic solve (node
    /// contacts with dynamic rigid bodies, see [`Self::carried_impulse`]).
    pub carried_normal: f64,
    pub coupling: Coupling,
    pub level: u32,
    /// Which sample of `a` (0 for a node): with `a` and `b` it names the
    /// contact from one step to the next, for warm starting.
    pub feature: u32,
}

/// Where a contact's normal impulse meets the velocity update (see
/// `ContactSolver::node_warm_start` and `ContactSolver::node_planes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Coupling {
    /// After it, in the contact pass (rigid-rigid contacts; node contacts
    /// with immovable bodies under the explicit integrator).
    Staggered,
    /// A node against a dynamic rigid body, or a dynamic rigid body's sample
    /// against a soft face: the warm start is applied before the velocity
    /// update, so the elastic solve carries it.
    Carried,
    /// A node against an immovable body under the implicit integrator: a
    /// penalty plane of the solve provides the normal impulse.
    Penalty,
}

/// Identity of a contact across steps: (a, b, sample of a).
pub(super) type ContactKey = (u32, u32, u32);

/// An orthonormal basis whose first vector is the unit vector `n`:
/// Gram-Schmidt on the coordinate axes, least aligned with `n` first
/// (deterministic, and well conditioned for every `n`).
pub(super) fn orthonormal_basis<const D: usize>(n: &Vector<D>) -> [Vector<D>; D] {
    let mut basis = [Vector::<D>::zeros(); D];
    basis[0] = *n;
    let mut axes: [usize; D] = std::array::from_fn(|i| i);
    axes.sort_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()).then(i.cmp(&j)));
    let mut count = 1;
    for &axis in &axes {
        if count == D {
            break;
        }
        let mut v = Vector::<D>::zeros();
        v[axis] = 1.0;
        for b in &basis[..count] {
            v -= b * b.dot(&v);
        }
        let length = v.norm();
        if length > 1e-6 {
            basis[count] = v / length;
            count += 1;
        }
    }
    basis
}

impl<const D: usize> Contact<D>
where
    Dim<D>: Spatial<D>,
{
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        bodies: &[SolverBody<D>],
        a: u32,
        b: u32,
        point: Vector<D>,
        normal: Vector<D>,
        gap: f64,
        material: ContactMaterial,
        feature: u32,
    ) -> Self {
        let (body_a, body_b) = (&bodies[a as usize], &bodies[b as usize]);
        let (r_a, r_b) = (point - body_a.position, point - body_b.position);
        let basis = orthonormal_basis(&normal);
        let rows = std::array::from_fn(|k| {
            let d = &basis[k];
            let arm_a = Dim::<D>::cross(&r_a, d);
            let arm_b = Dim::<D>::cross(&r_b, d);
            let turn_a = body_a.inv_inertia * arm_a;
            let turn_b = body_b.inv_inertia * arm_b;
            Row {
                arm_a,
                arm_b,
                turn_a,
                turn_b,
                k_a: body_a.inv_mass + Dim::<D>::angular_dot(&arm_a, &turn_a),
                k_b: body_b.inv_mass + Dim::<D>::angular_dot(&arm_b, &turn_b),
            }
        });
        Self {
            a,
            b,
            point,
            basis,
            rows,
            gap,
            material,
            impulse: [0.0; D],
            collision_impulse: Vector::<D>::zeros(),
            pseudo_impulse: 0.0,
            impact_impulse: 0.0,
            carried_normal: 0.0,
            coupling: Coupling::Staggered,
            level: u32::MAX,
            feature,
        }
    }

    #[inline]
    pub fn normal(&self) -> Vector<D> {
        self.basis[0]
    }

    pub fn key(&self) -> ContactKey {
        (self.a, self.b, self.feature)
    }

    /// The accumulated contact-pass impulse as a world vector.
    pub fn contact_impulse(&self) -> Vector<D> {
        (0..D).fold(Vector::<D>::zeros(), |j, k| {
            j + self.basis[k] * self.impulse[k]
        })
    }

    /// What the next step's warm start starts from: the accumulated impulse,
    /// less its impact part (scaled along, so it stays in the friction
    /// cone). The warm start of a node contact acts inside the elastic
    /// solve, where an impulse the contact pass takes back again has
    /// already moved the rest of the body; carrying the impulse that
    /// stopped an impact would kick the body up a second time. A resting
    /// contact (no approach at the start of the step) carries all of it.
    ///
    /// Nor does it carry an overshoot: when the contact pass ended below
    /// what this step carried (the contact unloads), the next step carries
    /// the final impulse less twice the excess. Once would be the linear
    /// extrapolation of the unloading (this step's carry standing in for
    /// the last step's impulse); twice errs below, where a carry only lags,
    /// like the staggered coupling. Measured on a 41 kg block on a soft
    /// block at dt = 1/500 s (2D): carrying the overshoot, it kept rocking
    /// at 5 cm/s; taking it off once, it moved at 5 mm/s after 4 s;
    /// twice, at 0.45 mm/s, 0.53% off the static compression.
    pub fn carried_impulse(&self) -> Vector<D> {
        let normal = self.impulse[0];
        let withheld = self.impact_impulse + 2.0 * (self.carried_normal - normal).max(0.0);
        if withheld == 0.0 || normal <= 0.0 {
            return self.contact_impulse();
        }
        self.contact_impulse() * ((normal - withheld).max(0.0) / normal)
    }

    /// Relative velocity of `a` with respect to `b` along basis direction `k`.
    #[inline]
    pub fn relative_velocity(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        let (a, b) = (&bodies[self.a as usize], &bodies[self.b as usize]);
        let row = &self.rows[k];
        self.basis[k].dot(&(a.velocity - b.velocity)) + Dim::<D>::angular_dot(&row.arm_a, &a.omega)
            - Dim::<D>::angular_dot(&row.arm_b, &b.omega)
    }

    /// The rigid body of a contact between a rigid body and a deformable
    /// node (`a` for a rigid sample against a soft face, else `b`).
    #[inline]
    pub fn rigid_side(&self, rigid_count: usize) -> usize {
        if (self.a as usize) < rigid_count {
            self.a as usize
        } else {
            self.b as usize
        }
    }

    /// Velocity along basis direction `k` of the point of `b`'s surface
    /// at the contact.
    #[inline]
    pub fn surface_velocity(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        let b = &bodies[self.b as usize];
        self.basis[k].dot(&b.velocity) + Dim::<D>::angular_dot(&self.rows[k].arm_b, &b.omega)
    }

    /// The same for the pseudo-velocities of the penetration recovery.
    #[inline]
    pub fn relative_pseudo_velocity(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        let (a, b) = (&bodies[self.a as usize], &bodies[self.b as usize]);
        let row = &self.rows[k];
        self.basis[k].dot(&(a.pseudo_velocity - b.pseudo_velocity))
            + Dim::<D>::angular_dot(&row.arm_a, &a.pseudo_omega)
            - Dim::<D>::angular_dot(&row.arm_b, &b.pseudo_omega)
    }

    /// `d^T (K_a + K_b) d` along direction `k`, counting only the sides
    /// that respond in the current phase (frozen sides are infinitely massive).
    #[inline]
    pub fn inverse_mass(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        let row = &self.rows[k];
        let ka = if bodies[self.a as usize].active() {
            row.k_a
        } else {
            0.0
        };
        let kb = if bodies[self.b as usize].active() {
            row.k_b
        } else {
            0.0
        };
        ka + kb
    }

    /// Applies `lambda d_k` to `a` and `-lambda d_k` to `b` (momentum-conserving pair).
    #[inline]
    pub fn apply(&self, bodies: &mut [SolverBody<D>], k: usize, lambda: f64) {
        let row = &self.rows[k];
        let d = self.basis[k];
        let a = &mut bodies[self.a as usize];
        if a.active() {
            a.velocity += d * (lambda * a.inv_mass);
            a.omega += row.turn_a * lambda;
            a.angular_impulse += row.arm_a * lambda;
        }
        let b = &mut bodies[self.b as usize];
        if b.active() {
            b.velocity -= d * (lambda * b.inv_mass);
            b.omega -= row.turn_b * lambda;
            b.angular_impulse -= row.arm_b * lambda;
        }
    }

    /// Pseudo-impulse `lambda n` for the penetration recovery.
    #[inline]
    pub fn apply_pseudo(&self, bodies: &mut [SolverBody<D>], lambda: f64) {
        let row = &self.rows[0];
        let n = self.basis[0];
        let a = &mut bodies[self.a as usize];
        if a.active() {
            a.pseudo_velocity += n * (lambda * a.inv_mass);
            a.pseudo_omega += row.turn_a * lambda;
        }
        let b = &mut bodies[self.b as usize];
        if b.active() {
            b.pseudo_velocity -= n * (lambda * b.inv_mass);
            b.pseudo_omega -= row.turn_b * lambda;
        }
    }

    /// Friction: the impulses along the tangents that would stop the slip,
    /// added to `accumulated` (scaled by `relaxation`), the sum clamped to
    /// the disk of radius `limit` (the Coulomb cone at the current normal
    /// impulse), the difference applied. Each tangent is solved with its own
    /// effective mass; the sweeps resolve their coupling. Returns the applied
    /// tangent impulse components.
    pub fn friction(
        &self,
        bodies: &mut [SolverBody<D>],
        accumulated: &[f64; D],
        relaxation: f64,
        limit: f64,
    ) -> [f64; D] {
        let mut total = *accumulated;
        let mut norm2 = 0.0;
        for (k, t) in total.iter_mut().enumerate().skip(1) {
            let kt = self.inverse_mass(bodies, k);
            if kt > 0.0 {
                *t -= relaxation * self.relative_velocity(bodies, k) / kt;
            }
            norm2 += *t * *t;
        }
        let limit = limit.max(0.0);
        if norm2 > limit * limit {
            let scale = limit / norm2.sqrt();
            for t in total.iter_mut().skip(1) {
                *t *= scale;
            }
        }
        let mut applied = [0.0; D];
        for k in 1..D {
            applied[k] = total[k] - accumulated[k];
            if applied[k] != 0.0 {
                self.apply(bodies, k, applied[k]);
            }
        }
        applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_starts_with_the_normal() {
        for n in [
            Vector::<3>::new(0.0, 0.0, 1.0),
            Vector::<3>::new(0.6, 0.0, 0.8),
            Vector::<3>::new(1.0, 1.0, 1.0).normalize(),
            Vector::<3>::new(-0.2, 0.9, 0.1).normalize(),
        ] {
            let b = orthonormal_basis(&n);
            assert_eq!(b[0], n);
            for i in 0..3 {
                for j in 0..3 {
                    let expected = if i == j { 1.0 } else { 0.0 };
                    assert!((b[i].dot(&b[j]) - expected).abs() < 1e-14);
                }
            }
        }
        let b = orthonormal_basis(&Vector::<2>::new(0.6, 0.8));
        assert!(b[0].dot(&b[1]).abs() < 1e-15 && (b[1].norm() - 1.0).abs() < 1e-15);
    }
}
