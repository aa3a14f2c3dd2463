//! One rigid body: immutable per-body data ([`RigidBodyModel`]) and the
//! mutable, copyable state ([`RigidBodyState`]), with the derived kinematic
//! quantities of the notes, section 2.1.

use crate::dim::{Dim, Matrix, Vector};
use crate::error::{PiolaError, Result};

use super::mass_properties::MassProperties;
use super::space::RigidSpace;

type Orientation<const D: usize> = <Dim<D> as RigidSpace<D>>::Orientation;
type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;
type Inertia<const D: usize> = <Dim<D> as RigidSpace<D>>::Inertia;

/// How a body takes part in the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyKind<const D: usize>
where
    Dim<D>: RigidSpace<D>,
{
    /// Moves under forces, torques and impulses.
    Dynamic,
    /// Never moves; infinite mass and inertia (inverse mass and inverse
    /// inertia are zero, so it contributes K = 0 to impulse solves).
    Static,
    /// Follows a scripted world-space velocity and angular velocity; like a
    /// static body it has infinite mass for forces and impulses.
    Kinematic {
        velocity: Vector<D>,
        angular_velocity: Angular<D>,
    },
}

/// Per-body data that does not change during a run.
///
/// Object space has the centre of mass at the origin; `inertia_object_space`
/// is `I^ = sum m_i r^_i* r^_i*^T` about it (notes 2.1.4), written in the
/// object axes (it need not be diagonal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyModel<const D: usize>
where
    Dim<D>: RigidSpace<D>,
{
    pub mass: f64,
    pub inertia_object_space: Inertia<D>,
    /// `I^^-1`, precomputed once (zero for static and kinematic bodies).
    pub inverse_inertia_object_space: Inertia<D>,
    /// `1/m` (zero for static and kinematic bodies).
    pub inverse_mass: f64,
    pub kind: BodyKind<D>,
}

impl<const D: usize> RigidBodyModel<D>
where
    Dim<D>: RigidSpace<D>,
{
    /// A dynamic body with mass `mass` and object-space inertia about its
    /// centre of mass. Rejects non-positive mass and inertia that is not
    /// symmetric positive definite.
    pub fn dynamic(mass: f64, inertia_object_space: Inertia<D>) -> Result<Self> {
        if !(mass > 0.0 && mass.is_finite()) {
            return Err(PiolaError::InvalidInput(format!(
                "rigid body: mass {mass:e} must be positive and finite"
            )));
        }
        let inverse = Dim::<D>::inertia_inverse(&inertia_object_space).ok_or_else(|| {
            PiolaError::InvalidInput(format!(
                "rigid body: inertia {inertia_object_space:?} is not symmetric positive definite"
            ))
        })?;
        Ok(Self {
            mass,
            inertia_object_space,
            inverse_inertia_object_space: inverse,
            inverse_mass: 1.0 / mass,
            kind: BodyKind::Dynamic,
        })
    }

    /// A dynamic body from mass properties whose centre of mass becomes the
    /// object-space origin (object axes = the axes the properties were
    /// computed in).
    pub fn from_mass_properties(props: &MassProperties<D>) -> Result<Self> {
        Self::dynamic(props.mass, props.inertia)
    }

    /// A body that never moves.
    pub fn fixed() -> Self {
        Self {
            mass: f64::INFINITY,
            inertia_object_space: Dim::<D>::inertia_zero(),
            inverse_inertia_object_space: Dim::<D>::inertia_zero(),
            inverse_mass: 0.0,
            kind: BodyKind::Static,
        }
    }

    /// A body moving with a scripted constant world velocity and angular
    /// velocity, unaffected by forces and impulses.
    pub fn kinematic(velocity: Vector<D>, angular_velocity: Angular<D>) -> Self {
        Self {
            kind: BodyKind::Kinematic {
                velocity,
                angular_velocity,
            },
            ..Self::fixed()
        }
    }

    pub fn is_static(&self) -> bool {
        matches!(self.kind, BodyKind::Static)
    }

    pub fn is_dynamic(&self) -> bool {
        matches!(self.kind, BodyKind::Dynamic)
    }
}

/// Mutable state of one body. Copyable, so checkpoints are plain copies.
///
/// The angular state is the world angular momentum `L` in both dimensions:
/// in 3D it is the conserved quantity the integrator keeps exactly; in 2D the
/// inertia is orientation-independent, so `L = I omega` carries the same
/// information as the notes' `omega` and keeps one code path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyState<const D: usize>
where
    Dim<D>: RigidSpace<D>,
{
    /// World position of the centre of mass.
    pub position: Vector<D>,
    /// Object-to-world rotation (2D angle; 3D unit quaternion w, x, y, z).
    pub orientation: Orientation<D>,
    /// Velocity of the centre of mass.
    pub velocity: Vector<D>,
    /// World angular momentum about the centre of mass.
    pub angular_momentum: Angular<D>,
}

impl<const D: usize> RigidBodyState<D>
where
    Dim<D>: RigidSpace<D>,
{
    /// At rest at `position` with orientation `orientation`.
    pub fn at_rest(position: Vector<D>, orientation: Orientation<D>) -> Self {
        Self {
            position,
            orientation,
            velocity: Vector::<D>::zeros(),
            angular_momentum: Dim::<D>::angular_zero(),
        }
    }

    pub fn rotation_matrix(&self) -> Matrix<D> {
        Dim::<D>::rotation_matrix(&self.orientation)
    }

    /// World inertia `I = R I^ R^T`.
    pub fn inertia_world(&self, model: &RigidBodyModel<D>) -> Inertia<D> {
        Dim::<D>::inertia_to_world(&self.orientation, &model.inertia_object_space)
    }

    /// World inverse inertia `R I^^-1 R^T` (zero for static and kinematic bodies).
    pub fn inverse_inertia_world(&self, model: &RigidBodyModel<D>) -> Inertia<D> {
        Dim::<D>::inertia_to_world(&self.orientation, &model.inverse_inertia_object_space)
    }

    /// World angular velocity: `omega = I^-1 L` for a dynamic body, the
    /// script for a kinematic one, zero for a static one.
    pub fn angular_velocity(&self, model: &RigidBodyModel<D>) -> Angular<D> {
        match model.kind {
            BodyKind::Dynamic => self.inverse_inertia_world(model) * self.angular_momentum,
            BodyKind::Static => Dim::<D>::angular_zero(),
            BodyKind::Kinematic {
                angular_velocity, ..
            } => angular_velocity,
        }
    }

    /// Angular velocity in object (body) axes, `R^T omega`.
    pub fn angular_velocity_object(&self, model: &RigidBodyModel<D>) -> Angular<D> {
        Dim::<D>::angular_to_object(&self.orientation, &self.angular_velocity(model))
    }

    /// Set `L = I omega` from a world angular velocity (dynamic bodies).
    pub fn set_angular_velocity(&mut self, model: &RigidBodyModel<D>, omega: &Angular<D>) {
        self.angular_momentum = self.inertia_world(model) * *omega;
    }

    /// The "kick" of a step: a dynamic body's `v += dt (g + F/m)`,
    /// `L += dt tau`; a static body is held at rest; a kinematic body takes
    /// its scripted velocity.
    pub fn kick(
        &mut self,
        model: &RigidBodyModel<D>,
        gravity: &Vector<D>,
        force: &Vector<D>,
        torque: &Angular<D>,
        dt: f64,
    ) {
        match model.kind {
            BodyKind::Dynamic => {
                self.velocity += (gravity + force * model.inverse_mass) * dt;
                self.angular_momentum += *torque * dt;
            }
            BodyKind::Static => {
                self.velocity = Vector::<D>::zeros();
                self.angular_momentum = Dim::<D>::angular_zero();
            }
            BodyKind::Kinematic { velocity, .. } => self.velocity = velocity,
        }
    }

    /// Advance the pose over `dt` with the current velocities (the "drift"
    /// of a step): `x += dt v`; a dynamic body's orientation follows the
    /// torque-free rotation with L fixed ([`RigidSpace::advance_free_rotation`]);
    /// a kinematic body moves with its script, whose constant angular
    /// velocity rotates it exactly by `exp(dt omega*)`; a static body stays.
    pub fn drift(&mut self, model: &RigidBodyModel<D>, dt: f64) -> Result<()> {
        match model.kind {
            BodyKind::Dynamic => {
                self.position += self.velocity * dt;
                self.orientation = Dim::<D>::advance_free_rotation(
                    &self.orientation,
                    &self.angular_momentum,
                    &model.inertia_object_space,
                    &model.inverse_inertia_object_space,
                    dt,
                )?;
            }
            BodyKind::Static => {}
            BodyKind::Kinematic {
                velocity,
                angular_velocity,
            } => {
                self.position += velocity * dt;
                self.orientation =
                    Dim::<D>::rotate_world(&self.orientation, &(angular_velocity * dt));
            }
        }
        Ok(())
    }

    /// World position of the object-space point `r^`: `x + R r^`.
    pub fn world_point(&self, object_point: &Vector<D>) -> Vector<D> {
        self.position + self.rotation_matrix() * object_point
    }

    /// Object-space position of a world point: `R^T (x_r - x)`.
    pub fn object_point(&self, world_point: &Vector<D>) -> Vector<D> {
        self.rotation_matrix().transpose() * (world_point - self.position)
    }

    /// Velocity of the material point currently at `world_point`:
    /// `v + omega x r`, `r = x_r - x`.
    pub fn point_velocity(&self, model: &RigidBodyModel<D>, world_point: &Vector<D>) -> Vector<D> {
        let r = world_point - self.position;
        self.velocity + Dim::<D>::angular_cross(&self.angular_velocity(model), &r)
    }

    /// Linear momentum `p = m v` (notes 2.1.4). Static and kinematic bodies
    /// are infinite-mass reservoirs and report zero, so momentum and energy
    /// sums over a world count only the bodies that respond to impulses.
    pub fn momentum(&self, model: &RigidBodyModel<D>) -> Vector<D> {
        if model.is_dynamic() {
            self.velocity * model.mass
        } else {
            Vector::<D>::zeros()
        }
    }

    /// Angular momentum about a world point `o`: `L + (x - o) x m v`.
    pub fn angular_momentum_about(
        &self,
        model: &RigidBodyModel<D>,
        point: &Vector<D>,
    ) -> Angular<D> {
        self.angular_momentum + Dim::<D>::cross(&(self.position - point), &self.momentum(model))
    }

    /// Kinetic energy `m v.v / 2 + omega.L / 2` (zero for static and
    /// kinematic bodies, see [`Self::momentum`]).
    pub fn kinetic_energy(&self, model: &RigidBodyModel<D>) -> f64 {
        if !model.is_dynamic() {
            return 0.0;
        }
        let omega = self.angular_velocity(model);
        0.5 * model.mass * self.velocity.norm_squared()
            + 0.5 * Dim::<D>::angular_dot(&omega, &self.angular_momentum)
    }
}
