//! Sharp features of a closed triangle surface: creases (edges whose two
//! faces' normals differ by more than an angle) and corners (vertices where
//! one crease ends or three or more meet). The BCC mesher moves nodes onto
//! them, so that a box keeps its edges and corners.

use crate::dim::Vector;
use crate::geometry::{Aabb, Bvh, SurfaceMesh};

#[derive(Debug, Clone)]
pub struct SharpFeatures {
    creases: Vec<[Vector<3>; 2]>,
    corners: Vec<Vector<3>>,
    bvh: Bvh<3>,
}

impl SharpFeatures {
    /// The creases sharper than `angle` radians and their corners.
    pub fn of(surface: &SurfaceMesh<3>, angle: f64) -> Self {
        let edges = surface.creases(angle);
        let mut degree = vec![0usize; surface.vertices().len()];
        for e in &edges {
            degree[e[0] as usize] += 1;
            degree[e[1] as usize] += 1;
        }
        let v = surface.vertices();
        let creases: Vec<[Vector<3>; 2]> = edges
            .iter()
            .map(|e| [v[e[0] as usize], v[e[1] as usize]])
            .collect();
        let corners = degree
            .iter()
            .zip(v)
            .filter(|(&d, _)| d == 1 || d >= 3)
            .map(|(_, p)| *p)
            .collect();
        let boxes: Vec<Aabb<3>> = creases.iter().map(|c| Aabb::around(c.iter())).collect();
        Self {
            bvh: Bvh::new(&boxes),
            creases,
            corners,
        }
    }

    pub fn crease_count(&self) -> usize {
        self.creases.len()
    }

    pub fn corners(&self) -> &[Vector<3>] {
        &self.corners
    }

    /// The nearest point to `x` on any crease and its distance.
    pub fn nearest_crease_point(&self, x: &Vector<3>) -> Option<(Vector<3>, f64)> {
        self.bvh
            .nearest(x, |c| {
                (x - nearest_on_segment(x, &self.creases[c])).norm_squared()
            })
            .map(|(c, d2)| (nearest_on_segment(x, &self.creases[c]), d2.sqrt()))
    }
}

/// The point of segment `s` nearest to `x`.
fn nearest_on_segment(x: &Vector<3>, s: &[Vector<3>; 2]) -> Vector<3> {
    let d = s[1] - s[0];
    let t = ((x - s[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    s[0] + t * d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh_gen::{box_surface, cylinder_surface, icosphere};

    const THIRTY_DEGREES: f64 = std::f64::consts::PI / 6.0;

    #[test]
    fn a_box_has_twelve_creases_and_eight_corners_and_a_sphere_none() {
        let b = SharpFeatures::of(
            &box_surface(Vector::<3>::new(1.0, 2.0, 3.0)).unwrap(),
            THIRTY_DEGREES,
        );
        // The face diagonals are flat (angle 0); the box edges are 90 deg.
        assert_eq!((b.crease_count(), b.corners().len()), (12, 8));
        let (p, d) = b
            .nearest_crease_point(&Vector::<3>::new(0.9, 1.5, 0.0))
            .unwrap();
        // Nearest edge of [-1,1]x[-2,2]x[-3,3] to (0.9, 1.5, 0): x = 1, y = 2.
        assert!((p - Vector::<3>::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        assert!((d - (0.01f64 + 0.25).sqrt()).abs() < 1e-15);
        // Neighbouring icosphere faces are about 12 deg apart at 3 subdivisions.
        let s = SharpFeatures::of(&icosphere(1.0, 3).unwrap(), THIRTY_DEGREES);
        assert_eq!((s.crease_count(), s.corners().len()), (0, 0));
        assert!(s.nearest_crease_point(&Vector::<3>::zeros()).is_none());
    }

    #[test]
    fn a_cylinder_has_its_two_rims_as_creases_without_corners() {
        // 16 sides are 22.5 deg apart (not creases); the rims are 90 deg.
        let c = SharpFeatures::of(&cylinder_surface(0.5, 2.0, 16).unwrap(), THIRTY_DEGREES);
        assert_eq!((c.crease_count(), c.corners().len()), (32, 0));
    }
}
