//! What differs between 2D and 3D at the Python boundary: orientations and
//! angular quantities as flat lists of f64.

use piola::dim::{Dim, Spatial};
use piola::rigid::{RigidBodyState, RigidSpace};

type Orientation<const D: usize> = <Dim<D> as RigidSpace<D>>::Orientation;
type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;
type OrientationOf<T, const D: usize> = <T as RigidSpace<D>>::Orientation;
type AngularOf<T, const D: usize> = <T as RigidSpace<D>>::Angular;

/// Flat views of the dimension-specific rigid-body types.
pub trait PyDim<const D: usize>: Spatial<D> {
    /// Components of an orientation: the angle (rad) in 2D, the unit
    /// quaternion (w, x, y, z) in 3D.
    fn orientation_to(q: &OrientationOf<Self, D>) -> Vec<f64>;
    /// Inverse of [`PyDim::orientation_to`]; `None` for a wrong length or a
    /// zero quaternion (a 3D quaternion is normalised).
    fn orientation_from(values: &[f64]) -> Option<OrientationOf<Self, D>>;
    fn angular_to(a: &AngularOf<Self, D>) -> Vec<f64> {
        (0..Self::ANGULAR_DIM)
            .map(|k| Self::angular_component(a, k))
            .collect()
    }
    fn angular_from(values: &[f64]) -> Option<AngularOf<Self, D>>;
}

impl PyDim<2> for Dim<2> {
    fn orientation_to(q: &f64) -> Vec<f64> {
        vec![*q]
    }
    fn orientation_from(values: &[f64]) -> Option<f64> {
        match values {
            [angle] => Some(*angle),
            _ => None,
        }
    }
    fn angular_from(values: &[f64]) -> Option<f64> {
        match values {
            [l] => Some(*l),
            _ => None,
        }
    }
}

impl PyDim<3> for Dim<3> {
    fn orientation_to(q: &Orientation<3>) -> Vec<f64> {
        vec![q.w, q.i, q.j, q.k]
    }
    fn orientation_from(values: &[f64]) -> Option<Orientation<3>> {
        match values {
            [w, x, y, z] => {
                let q = nalgebra::Quaternion::new(*w, *x, *y, *z);
                (q.norm() > 0.0).then(|| nalgebra::UnitQuaternion::from_quaternion(q))
            }
            _ => None,
        }
    }
    fn angular_from(values: &[f64]) -> Option<Angular<3>> {
        match values {
            [x, y, z] => Some(nalgebra::Vector3::new(*x, *y, *z)),
            _ => None,
        }
    }
}

/// Orientation components of a rigid state (see [`PyDim::orientation_to`]).
pub fn orientation_of<const D: usize>(s: &RigidBodyState<D>) -> Vec<f64>
where
    Dim<D>: PyDim<D>,
{
    Dim::<D>::orientation_to(&s.orientation)
}

/// Angular momentum components of a rigid state.
pub fn angular_of<const D: usize>(s: &RigidBodyState<D>) -> Vec<f64>
where
    Dim<D>: PyDim<D>,
{
    Dim::<D>::angular_to(&s.angular_momentum)
}

/// Sets the orientation of `s` from components; false for a wrong length
/// or a zero quaternion.
pub fn set_orientation<const D: usize>(s: &mut RigidBodyState<D>, values: &[f64]) -> bool
where
    Dim<D>: PyDim<D>,
{
    match Dim::<D>::orientation_from(values) {
        Some(q) => {
            s.orientation = q;
            true
        }
        None => false,
    }
}

/// Sets the angular momentum of `s` from components; false for a wrong length.
pub fn set_angular<const D: usize>(s: &mut RigidBodyState<D>, values: &[f64]) -> bool
where
    Dim<D>: PyDim<D>,
{
    match Dim::<D>::angular_from(values) {
        Some(l) => {
            s.angular_momentum = l;
            true
        }
        None => false,
    }
}
