//! Analytic signed distance fields of primitives, in object space (centre of
//! the shape at the origin). One code path for 2D and 3D where the formula
//! is the same: a half-space, a ball (disk / sphere), a box (rectangle /
//! cuboid) and a capsule are defined in any dimension; the cylinder is the
//! 3D shape whose axis is z.

use crate::dim::Vector;
use crate::error::{PiolaError, Result};

/// A primitive shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape<const D: usize> {
    /// `{x : x . normal <= offset}`; `normal` is a unit vector.
    HalfSpace { normal: Vector<D>, offset: f64 },
    /// Disk (2D) or sphere (3D) of the given radius.
    Ball { radius: f64 },
    /// Axis-aligned box `[-half, half]`.
    Box { half_extents: Vector<D> },
    /// Points within `radius` of the segment from `-half_length` to
    /// `half_length` along the last axis (y in 2D, z in 3D).
    Capsule { radius: f64, half_length: f64 },
    /// 3D only: circular cross-section of `radius` in x-y, `|z| <= half_length`.
    Cylinder { radius: f64, half_length: f64 },
}

/// Signed distance (negative inside) and its gradient, the outward unit
/// normal of the nearest surface point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedDistance<const D: usize> {
    pub distance: f64,
    pub normal: Vector<D>,
}

impl<const D: usize> Shape<D> {
    /// Checks the parameters: positive finite sizes, a unit normal, and
    /// the cylinder only in 3D.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PiolaError::InvalidInput(format!(
                    "{name} {v} must be a positive finite number"
                )))
            }
        };
        match *self {
            Shape::HalfSpace { normal, offset } => {
                if !((normal.norm() - 1.0).abs() < 1e-9 && offset.is_finite()) {
                    return Err(PiolaError::InvalidInput(format!(
                        "half-space normal {:?} must have unit length and offset {offset} be finite",
                        normal.as_slice()
                    )));
                }
                Ok(())
            }
            Shape::Ball { radius } => positive("ball radius", radius),
            Shape::Box { half_extents } => half_extents
                .iter()
                .try_for_each(|&h| positive("box half extent", h)),
            Shape::Capsule {
                radius,
                half_length,
            } => {
                positive("capsule radius", radius)?;
                positive("capsule half_length", half_length)
            }
            Shape::Cylinder {
                radius,
                half_length,
            } => {
                if D != 3 {
                    return Err(PiolaError::InvalidInput(
                        "a cylinder is a 3D shape (use a box in 2D)".into(),
                    ));
                }
                positive("cylinder radius", radius)?;
                positive("cylinder half_length", half_length)
            }
        }
    }

    /// Signed distance and outward normal at object-space point `x`. Where
    /// the gradient is not unique (the centre of a ball, the medial axis of
    /// a box) a valid choice is returned.
    pub fn signed_distance(&self, x: &Vector<D>) -> SignedDistance<D> {
        match *self {
            Shape::HalfSpace { normal, offset } => SignedDistance {
                distance: x.dot(&normal) - offset,
                normal,
            },
            Shape::Ball { radius } => radial(x, radius),
            Shape::Box { half_extents } => box_distance(x, &half_extents),
            Shape::Capsule {
                radius,
                half_length,
            } => {
                let axis = D - 1;
                let mut nearest = Vector::<D>::zeros();
                nearest[axis] = x[axis].clamp(-half_length, half_length);
                radial(&(x - nearest), radius)
            }
            Shape::Cylinder {
                radius,
                half_length,
            } => cylinder_distance(x, radius, half_length),
        }
    }
}

/// Distance to a ball of `radius` at the origin; normal along `x`.
fn radial<const D: usize>(x: &Vector<D>, radius: f64) -> SignedDistance<D> {
    let r = x.norm();
    let normal = if r > 0.0 {
        x / r
    } else {
        let mut up = Vector::<D>::zeros();
        up[D - 1] = 1.0;
        up
    };
    SignedDistance {
        distance: r - radius,
        normal,
    }
}

/// Box `[-h, h]`: outside, the distance to the nearest point of the box;
/// inside, minus the distance to the nearest face.
fn box_distance<const D: usize>(x: &Vector<D>, h: &Vector<D>) -> SignedDistance<D> {
    let q = Vector::<D>::from_fn(|k, _| x[k].abs() - h[k]);
    let outside = q.map(|c| c.max(0.0));
    let outside_norm = outside.norm();
    if outside_norm > 0.0 {
        let normal = Vector::<D>::from_fn(|k, _| outside[k] * x[k].signum()) / outside_norm;
        return SignedDistance {
            distance: outside_norm,
            normal,
        };
    }
    // Inside (or on the surface): the face with the largest q is the nearest.
    let axis = q.imax();
    let mut normal = Vector::<D>::zeros();
    normal[axis] = if x[axis] < 0.0 { -1.0 } else { 1.0 };
    SignedDistance {
        distance: q[axis],
        normal,
    }
}

/// Cylinder about z: a 2D box in (radial distance, z) coordinates.
fn cylinder_distance<const D: usize>(
    x: &Vector<D>,
    radius: f64,
    half_length: f64,
) -> SignedDistance<D> {
    let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
    let planar = crate::dim::Vector::<2>::new(rho, x[D - 1]);
    let d2 = box_distance(&planar, &crate::dim::Vector::<2>::new(radius, half_length));
    // Map the (rho, z) normal back: the rho direction is the radial unit vector.
    let (ex, ey) = if rho > 0.0 {
        (x[0] / rho, x[1] / rho)
    } else {
        (1.0, 0.0)
    };
    let mut normal = Vector::<D>::zeros();
    normal[0] = d2.normal[0] * ex;
    normal[1] = d2.normal[0] * ey;
    normal[D - 1] = d2.normal[1];
    SignedDistance {
        distance: d2.distance,
        normal,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shapes3() -> Vec<Shape<3>> {
        vec![
            Shape::HalfSpace {
                normal: Vector::<3>::new(0.0, 0.6, 0.8),
                offset: 0.3,
            },
            Shape::Ball { radius: 0.7 },
            Shape::Box {
                half_extents: Vector::<3>::new(0.5, 0.3, 0.8),
            },
            Shape::Capsule {
                radius: 0.25,
                half_length: 0.6,
            },
            Shape::Cylinder {
                radius: 0.4,
                half_length: 0.5,
            },
        ]
    }

    /// A deterministic cloud of points around the shapes.
    fn points<const D: usize>() -> Vec<Vector<D>> {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        (0..400)
            .map(|_| {
                Vector::<D>::from_fn(|_, _| {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    2.4 * ((s >> 11) as f64 / (1u64 << 53) as f64) - 1.2
                })
            })
            .collect()
    }

    fn check_gradient<const D: usize>(shape: &Shape<D>) {
        shape.validate().unwrap();
        let h = 1e-6;
        let mut checked = 0;
        for x in points::<D>() {
            let sd = shape.signed_distance(&x);
            // The normal is a unit vector everywhere.
            assert!((sd.normal.norm() - 1.0).abs() < 1e-12, "{shape:?} at {x:?}");
            let fd = Vector::<D>::from_fn(|k, _| {
                let mut e = Vector::<D>::zeros();
                e[k] = h;
                (shape.signed_distance(&(x + e)).distance
                    - shape.signed_distance(&(x - e)).distance)
                    / (2.0 * h)
            });
            // Away from the medial axis (where phi has a kink) the gradient is
            // the normal: central differences of a piecewise smooth phi, error ~h.
            if (fd.norm() - 1.0).abs() < 1e-6 {
                assert!(
                    (fd - sd.normal).norm() < 1e-5,
                    "{shape:?} at {x:?}: fd {fd:?} normal {:?}",
                    sd.normal
                );
                checked += 1;
            }
        }
        assert!(checked > 300, "{shape:?}: only {checked} smooth samples");
    }

    #[test]
    fn gradients_are_unit_normals_3d() {
        for shape in shapes3() {
            check_gradient(&shape);
        }
    }

    #[test]
    fn gradients_are_unit_normals_2d() {
        for shape in [
            Shape::<2>::HalfSpace {
                normal: Vector::<2>::new(0.6, 0.8),
                offset: -0.2,
            },
            Shape::Ball { radius: 0.5 },
            Shape::Box {
                half_extents: Vector::<2>::new(0.4, 0.7),
            },
            Shape::Capsule {
                radius: 0.3,
                half_length: 0.4,
            },
        ] {
            check_gradient(&shape);
        }
    }

    #[test]
    fn known_distances() {
        let b = Shape::<3>::Box {
            half_extents: Vector::<3>::new(1.0, 2.0, 3.0),
        };
        // Corner region: distance to the corner (1, 2, 3) from (2, 3, 4) is sqrt(3).
        assert!(
            (b.signed_distance(&Vector::<3>::new(2.0, 3.0, 4.0)).distance - 3f64.sqrt()).abs()
                < 1e-15
        );
        // Inside: nearest face x = 1 from (0.5, 0, 0) is 0.5 away.
        assert_eq!(
            b.signed_distance(&Vector::<3>::new(0.5, 0.0, 0.0)).distance,
            -0.5
        );
        let c = Shape::<3>::Cylinder {
            radius: 1.0,
            half_length: 2.0,
        };
        assert!((c.signed_distance(&Vector::<3>::new(3.0, 4.0, 0.0)).distance - 4.0).abs() < 1e-15);
        assert!(
            (c.signed_distance(&Vector::<3>::new(0.0, 0.0, -2.5))
                .distance
                - 0.5)
                .abs()
                < 1e-15
        );
        let cap = Shape::<2>::Capsule {
            radius: 0.5,
            half_length: 1.0,
        };
        assert!((cap.signed_distance(&Vector::<2>::new(0.0, 2.0)).distance - 0.5).abs() < 1e-15);
        assert!((cap.signed_distance(&Vector::<2>::new(-1.0, 0.3)).distance - 0.5).abs() < 1e-15);
    }

    #[test]
    fn invalid_shapes_are_rejected() {
        assert!(Shape::<3>::Ball { radius: 0.0 }.validate().is_err());
        assert!(Shape::<2>::Cylinder {
            radius: 1.0,
            half_length: 1.0
        }
        .validate()
        .is_err());
        assert!(Shape::<3>::HalfSpace {
            normal: Vector::<3>::new(0.0, 2.0, 0.0),
            offset: 0.0
        }
        .validate()
        .is_err());
        assert!(Shape::<3>::Box {
            half_extents: Vector::<3>::new(1.0, f64::NAN, 1.0)
        }
        .validate()
        .is_err());
    }
}
