//! A contact prepared for the iterative solvers: an orthonormal basis
//! (normal first, then the tangents), the lever arms `r` of both sides and,
//! per basis direction `d`, the effective masses `1 / (d^T K d)` built from
//! each side's share `m^-1 + (r x d).I^-1 (r x d)` (notes 2.2.2: `K = m^-1
//! delta + r*^T I^-1 r*`). The relative velocity of the contact point is
//! `v_a + w_a x r_a - v_b - w_b x r_b`, read once per update; an update
//! solves the normal and the friction directions together and applies
//! their impulse to each side once.

use crate::dim::{Dim, Spatial, Vector};
use crate::rigid::RigidSpace;

use super::body::SolverBody;
use super::material::ContactMaterial;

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
    /// Lever arms `point - x` of `a` and `b`.
    arm_a: Vector<D>,
    arm_b: Vector<D>,
    /// Per basis direction `d`, the effective mass `1 / (d^T K d)` with
    /// both sides responding, with only `a`, and with only `b` (frozen sides
    /// are infinitely massive; 0 where nothing responds), from each side's
    /// `m^-1 + (r x d).I^-1 (r x d)`: the reciprocals are taken once here,
    /// so a sweep divides nothing.
    mass: [[f64; D]; 3],
    /// Per tangent `t` (index 0 unused), each side's `(r x t).I^-1 (r x
    /// n)`: the change of the tangent relative velocity per unit normal
    /// impulse, so the friction of an update sees its normal impulse
    /// without reading the bodies again.
    couple_a: [f64; D],
    couple_b: [f64; D],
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
/// `ContactSolver::node_warm_start`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Coupling {
    /// After it, in the contact pass (rigid-rigid contacts; node contacts
    /// with immovable bodies).
    Staggered,
    /// A node against a dynamic rigid body, or a dynamic rigid body's sample
    /// against a soft face: the warm start is applied before the velocity
    /// update, so the elastic solve carries it.
    Carried,
}

/// Identity of a contact across steps: (a, b, sample of a).
pub(super) type ContactKey = (u32, u32, u32);

/// A right-handed orthonormal basis whose first vector is the unit vector
/// `n`: in 2D the perpendicular `(-n_y, n_x)`; in 3D the branch-free
/// construction of Duff et al. 2017 ("Building an Orthonormal Basis,
/// Revisited", JCGT 6(1)), one division and no square root, accurate to
/// rounding for every `n` (the sign of `n_z` picks the well-conditioned
/// half; Gram-Schmidt on sorted axes cost a sort, two square roots and six
/// divisions per contact).
pub(super) fn orthonormal_basis<const D: usize>(n: &Vector<D>) -> [Vector<D>; D] {
    let mut basis = [*n; D];
    if D == 2 {
        basis[1] = Vector::<D>::from_fn(|i, _| if i == 0 { -n[1] } else { n[0] });
    } else {
        let s = 1f64.copysign(n[2]);
        let a = -1.0 / (s + n[2]);
        let b = n[0] * n[1] * a;
        let t1 = [1.0 + s * n[0] * n[0] * a, s * b, -s * n[0]];
        let t2 = [b, s + n[1] * n[1] * a, -n[1]];
        basis[1] = Vector::<D>::from_fn(|i, _| t1[i]);
        basis[2] = Vector::<D>::from_fn(|i, _| t2[i]);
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
        let (arm_a, arm_b) = (point - body_a.position, point - body_b.position);
        let basis = orthonormal_basis(&normal);
        // Per side: the moments r x d of every direction, their effective
        // masses and the tangents' coupling to the normal.
        // An immovable side (zero inverse mass and inertia) has none.
        let side = |body: &SolverBody<D>, r: &Vector<D>| {
            if body.inv_mass == 0.0 {
                return ([0.0; D], [0.0; D]);
            }
            let moments: [_; D] = std::array::from_fn(|k| Dim::<D>::cross(r, &basis[k]));
            let turns: [_; D] = std::array::from_fn(|k| body.inv_inertia * moments[k]);
            let k = std::array::from_fn(|k| {
                body.inv_mass + Dim::<D>::angular_dot(&moments[k], &turns[k])
            });
            let couple = std::array::from_fn(|k| {
                if k == 0 {
                    0.0
                } else {
                    Dim::<D>::angular_dot(&moments[k], &turns[0])
                }
            });
            (k, couple)
        };
        let (k_a, couple_a): ([f64; D], _) = side(body_a, &arm_a);
        let (k_b, couple_b): ([f64; D], _) = side(body_b, &arm_b);
        let reciprocal = |k: f64| if k > 0.0 { 1.0 / k } else { 0.0 };
        let mass = [
            std::array::from_fn(|d| reciprocal(k_a[d] + k_b[d])),
            k_a.map(reciprocal),
            k_b.map(reciprocal),
        ];
        Self {
            a,
            b,
            point,
            basis,
            arm_a,
            arm_b,
            mass,
            couple_a,
            couple_b,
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

    /// Velocity of `a`'s point of the contact relative to `b`'s.
    #[inline]
    pub fn point_velocity(&self, bodies: &[SolverBody<D>]) -> Vector<D> {
        let (a, b) = (&bodies[self.a as usize], &bodies[self.b as usize]);
        a.velocity + Dim::<D>::angular_cross(&a.omega, &self.arm_a)
            - b.velocity
            - Dim::<D>::angular_cross(&b.omega, &self.arm_b)
    }

    /// Relative velocity of `a` with respect to `b` along basis direction `k`.
    #[inline]
    pub fn relative_velocity(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        self.basis[k].dot(&self.point_velocity(bodies))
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

    /// [`Self::relative_velocity`] along the normal for the
    /// pseudo-velocities of the penetration recovery.
    #[inline]
    pub fn relative_pseudo_velocity(&self, bodies: &[SolverBody<D>]) -> f64 {
        let (a, b) = (&bodies[self.a as usize], &bodies[self.b as usize]);
        self.basis[0].dot(
            &(a.pseudo_velocity + Dim::<D>::angular_cross(&a.pseudo_omega, &self.arm_a)
                - b.pseudo_velocity
                - Dim::<D>::angular_cross(&b.pseudo_omega, &self.arm_b)),
        )
    }

    /// Which sides respond in the current phase (frozen sides are
    /// infinitely massive).
    #[inline]
    fn active(&self, bodies: &[SolverBody<D>]) -> (bool, bool) {
        (
            bodies[self.a as usize].active(),
            bodies[self.b as usize].active(),
        )
    }

    /// `1 / (d^T (K_a + K_b) d)` along direction `k`, counting only the
    /// sides that respond in the current phase (0 when neither does).
    #[inline]
    pub fn effective_mass(&self, bodies: &[SolverBody<D>], k: usize) -> f64 {
        let (a, b) = self.active(bodies);
        self.mass_of(a, b)[k]
    }

    #[inline]
    fn mass_of(&self, active_a: bool, active_b: bool) -> [f64; D] {
        match (active_a, active_b) {
            (true, true) => self.mass[0],
            (true, false) => self.mass[1],
            (false, true) => self.mass[2],
            (false, false) => [0.0; D],
        }
    }

    /// Applies the world impulse `j` to `a` and `-j` to `b` at the contact
    /// point (momentum-conserving pair), to the sides that respond.
    #[inline]
    pub fn apply_world(&self, bodies: &mut [SolverBody<D>], j: &Vector<D>) {
        for (index, arm, sign) in [(self.a, &self.arm_a, 1.0), (self.b, &self.arm_b, -1.0)] {
            let body = &mut bodies[index as usize];
            if body.active() {
                let moment = Dim::<D>::cross(arm, j) * sign;
                body.velocity += j * (sign * body.inv_mass);
                body.omega += body.inv_inertia * moment;
                body.angular_impulse += moment;
            }
        }
    }

    /// Pseudo-impulse `lambda n` for the penetration recovery.
    #[inline]
    pub fn apply_pseudo(&self, bodies: &mut [SolverBody<D>], lambda: f64) {
        let n = self.basis[0] * lambda;
        for (index, arm, sign) in [(self.a, &self.arm_a, 1.0), (self.b, &self.arm_b, -1.0)] {
            let body = &mut bodies[index as usize];
            if body.active() {
                body.pseudo_velocity += n * (sign * body.inv_mass);
                body.pseudo_omega += body.inv_inertia * (Dim::<D>::cross(arm, &n) * sign);
            }
        }
    }

    /// One update of the contact from the accumulated impulse `accumulated`
    /// (basis components): the normal component becomes `normal(v_n, m_n)`
    /// (`v_n` the relative normal velocity, `m_n = 1 / (n^T K n) > 0` the
    /// effective mass); friction
    /// then adds to each tangent component the impulse that would stop the
    /// slip left after the normal change, scaled by `relaxation`, each with
    /// its own effective mass (the updates resolve their coupling), and
    /// scales the tangent part into the disk of radius `friction` times the
    /// normal component (the Coulomb cone). The change is applied to both
    /// sides at once; returns the new total and the effective masses it was
    /// solved with, or `None` (nothing applied) when neither side responds
    /// along the normal.
    #[inline]
    pub fn solve(
        &self,
        bodies: &mut [SolverBody<D>],
        accumulated: &[f64; D],
        relaxation: f64,
        friction: f64,
        normal: impl FnOnce(f64, f64) -> f64,
    ) -> Option<([f64; D], [f64; D])> {
        let (active_a, active_b) = self.active(bodies);
        let mass = self.mass_of(active_a, active_b);
        if mass[0] == 0.0 {
            return None;
        }
        let u = self.point_velocity(bodies);
        let mut total = *accumulated;
        total[0] = normal(self.basis[0].dot(&u), mass[0]);
        let dn = total[0] - accumulated[0];
        let mut norm2 = 0.0;
        for k in 1..D {
            // The slip along t once the normal change `dn` is applied.
            let coupling = share(active_a, self.couple_a[k]) + share(active_b, self.couple_b[k]);
            let vt = self.basis[k].dot(&u) + dn * coupling;
            total[k] -= relaxation * vt * mass[k];
            norm2 += total[k] * total[k];
        }
        let limit = (friction * total[0]).max(0.0);
        if norm2 > limit * limit {
            let scale = limit / norm2.sqrt();
            for t in total.iter_mut().skip(1) {
                *t *= scale;
            }
        }
        let mut j = self.basis[0] * dn;
        for k in 1..D {
            j += self.basis[k] * (total[k] - accumulated[k]);
        }
        self.apply_world(bodies, &j);
        Some((total, mass))
    }
}

/// A side's share of an effective mass, when the side responds.
#[inline(always)]
fn share(active: bool, k: f64) -> f64 {
    if active {
        k
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_starts_with_the_normal() {
        let mut normals = vec![
            Vector::<3>::new(0.0, 0.0, 1.0),
            Vector::<3>::new(0.0, 0.0, -1.0),
            Vector::<3>::new(1.0, 0.0, -0.0),
            Vector::<3>::new(0.6, 0.0, 0.8),
            Vector::<3>::new(1.0, 1.0, 1.0).normalize(),
            Vector::<3>::new(-0.2, 0.9, 0.1).normalize(),
            // Next to the pole the construction divides by `s + n_z`.
            Vector::<3>::new(1e-9, -2e-9, -1.0).normalize(),
        ];
        for k in 0..200 {
            let t = k as f64 * 0.7;
            normals.push(
                Vector::<3>::new(t.sin() * t.cos(), (1.3 * t).cos(), (0.9 * t).sin()).normalize(),
            );
        }
        for n in normals {
            let b = orthonormal_basis(&n);
            assert_eq!(b[0], n);
            for i in 0..3 {
                for j in 0..3 {
                    let expected = if i == j { 1.0 } else { 0.0 };
                    // A few roundings of O(1) terms.
                    assert!((b[i].dot(&b[j]) - expected).abs() < 1e-14, "{n:?}");
                }
            }
            // Right-handed: n x t1 = t2.
            assert!((n.cross(&b[1]) - b[2]).norm() < 1e-14, "{n:?}");
        }
        let b = orthonormal_basis(&Vector::<2>::new(0.6, 0.8));
        assert!(b[0].dot(&b[1]).abs() < 1e-15 && (b[1].norm() - 1.0).abs() < 1e-15);
    }
}
