//! The perspective camera: its automatic 3/4 framing of the scene and the
//! projection of world points to pixels.

use super::raster::ScreenVertex;
use crate::dim::Vector;

/// A pinhole camera; +y is up in the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: Vector<3>,
    pub target: Vector<3>,
    /// Vertical field of view in degrees.
    pub fov_degrees: f64,
}

/// Vertical field of view of the automatic camera.
const AUTO_FOV_DEGREES: f64 = 35.0;
/// The automatic camera sits this far round from +z towards +x ...
const AUTO_AZIMUTH_DEGREES: f64 = 35.0;
/// ... and this far above the horizontal plane through the target.
const AUTO_ELEVATION_DEGREES: f64 = 25.0;
/// The framed points fill at most this fraction of the view in each direction.
const AUTO_FILL: f64 = 0.9;

impl Camera {
    /// A camera at a 3/4 view (from the front-right, above) looking at the
    /// centre of the points' bounding box, just far enough away that every
    /// point falls inside the central `AUTO_FILL` of a view whose
    /// width / height is `aspect`.
    pub fn framing(points: &[Vector<3>], aspect: f64) -> Camera {
        let (low, high) = bounding_box(points);
        let target = (low + high) * 0.5;
        let (azimuth, elevation) = (
            AUTO_AZIMUTH_DEGREES.to_radians(),
            AUTO_ELEVATION_DEGREES.to_radians(),
        );
        let to_eye = Vector::<3>::new(
            azimuth.sin() * elevation.cos(),
            elevation.sin(),
            azimuth.cos() * elevation.cos(),
        );
        let basis = ViewBasis::looking_along(-to_eye);
        let tan_vertical = (AUTO_FOV_DEGREES.to_radians() / 2.0).tan() * AUTO_FILL;
        let tan_horizontal = tan_vertical * aspect;
        // Point p is inside the view when |lateral| <= tan * (distance + depth).
        let radius = (high - low).norm() / 2.0;
        let mut distance = radius.max(f64::MIN_POSITIVE) * 0.5;
        for p in points {
            let offset = p - target;
            let depth = offset.dot(&basis.forward);
            distance = distance
                .max(offset.dot(&basis.right).abs() / tan_horizontal - depth)
                .max(offset.dot(&basis.up).abs() / tan_vertical - depth);
        }
        if radius == 0.0 {
            distance = 1.0;
        }
        Camera {
            eye: target + to_eye * distance,
            target,
            fov_degrees: AUTO_FOV_DEGREES,
        }
    }
}

/// Corners of the axis-aligned box around the points (the unit cube at the
/// origin when there are none).
pub fn bounding_box(points: &[Vector<3>]) -> (Vector<3>, Vector<3>) {
    if points.is_empty() {
        return (Vector::<3>::zeros(), Vector::<3>::repeat(1.0));
    }
    points.iter().fold(
        (
            Vector::<3>::repeat(f64::INFINITY),
            Vector::<3>::repeat(f64::NEG_INFINITY),
        ),
        |(low, high), p| (low.inf(p), high.sup(p)),
    )
}

/// Right, up and forward unit vectors of a view.
#[derive(Debug, Clone, Copy)]
struct ViewBasis {
    right: Vector<3>,
    up: Vector<3>,
    forward: Vector<3>,
}

impl ViewBasis {
    fn looking_along(direction: Vector<3>) -> Self {
        let forward = direction.normalize();
        let mut right = forward.cross(&Vector::<3>::y());
        if right.norm() < 1e-9 {
            // Looking straight up or down: let -z be "up" in the picture.
            right = forward.cross(&-Vector::<3>::z());
        }
        let right = right.normalize();
        Self {
            right,
            up: right.cross(&forward),
            forward,
        }
    }
}

/// A camera applied to a pixel grid.
#[derive(Debug, Clone, Copy)]
pub struct PerspectiveView {
    eye: Vector<3>,
    basis: ViewBasis,
    /// Pixels per unit of `lateral / depth`.
    focal: f64,
    centre_x: f64,
    centre_y: f64,
    /// Geometry nearer than this (along the view direction) is clipped.
    near: f64,
}

impl PerspectiveView {
    /// The view of `camera` in an image `height` pixels high whose optical
    /// axis passes through column `centre_x`.
    pub fn new(camera: &Camera, height: f64, centre_x: f64) -> Self {
        let half_fov = camera.fov_degrees.clamp(1.0, 170.0).to_radians() / 2.0;
        let distance = (camera.target - camera.eye).norm();
        let direction = if distance > 0.0 {
            camera.target - camera.eye
        } else {
            -Vector::<3>::z()
        };
        Self {
            eye: camera.eye,
            basis: ViewBasis::looking_along(direction),
            focal: height / 2.0 / half_fov.tan(),
            centre_x,
            centre_y: height / 2.0,
            near: distance.max(1.0) * 1e-4,
        }
    }

    pub fn eye(&self) -> Vector<3> {
        self.eye
    }

    /// Pixels per unit of `lateral / depth`.
    pub fn focal(&self) -> f64 {
        self.focal
    }

    /// World point to view coordinates (right, up, depth along the view).
    pub fn view_coordinates(&self, p: &Vector<3>) -> Vector<3> {
        let offset = p - self.eye;
        Vector::<3>::new(
            offset.dot(&self.basis.right),
            offset.dot(&self.basis.up),
            offset.dot(&self.basis.forward),
        )
    }

    /// A view-space point in front of the eye to pixel coordinates.
    pub fn project(&self, v: &Vector<3>) -> ScreenVertex {
        ScreenVertex {
            x: self.centre_x + self.focal * v.x / v.z,
            y: self.centre_y - self.focal * v.y / v.z,
            nearness: 1.0 / v.z,
        }
    }

    /// The world direction through pixel position (x, y), scaled so its
    /// component along the view direction is 1 (so a ray parameter is a depth).
    pub fn ray(&self, x: f64, y: f64) -> Vector<3> {
        self.basis.forward
            + self.basis.right * ((x - self.centre_x) / self.focal)
            + self.basis.up * ((self.centre_y - y) / self.focal)
    }

    /// The part of a view-space triangle in front of the near plane, as up
    /// to two triangles.
    pub fn clip_near(&self, triangle: [Vector<3>; 3]) -> Vec<[Vector<3>; 3]> {
        let mut polygon: Vec<Vector<3>> = Vec::with_capacity(4);
        for i in 0..3 {
            let (a, b) = (triangle[i], triangle[(i + 1) % 3]);
            let (a_in, b_in) = (a.z >= self.near, b.z >= self.near);
            if a_in {
                polygon.push(a);
            }
            if a_in != b_in {
                let s = (self.near - a.z) / (b.z - a.z);
                polygon.push(a + (b - a) * s);
            }
        }
        (1..polygon.len().saturating_sub(1))
            .map(|i| [polygon[0], polygon[i], polygon[i + 1]])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_keeps_every_point_inside_the_view() {
        let points: Vec<Vector<3>> = (0..8)
            .map(|k| {
                Vector::<3>::new(
                    if k & 1 == 0 { 0.0 } else { 2.0 },
                    if k & 2 == 0 { -0.5 } else { 0.1 },
                    if k & 4 == 0 { 0.0 } else { 0.3 },
                )
            })
            .collect();
        let (width, height) = (400.0, 300.0);
        let camera = Camera::framing(&points, width / height);
        let view = PerspectiveView::new(&camera, height, width / 2.0);
        let mut touches_edge = false;
        for p in &points {
            let s = view.project(&view.view_coordinates(p));
            assert!(s.x >= 0.0 && s.x <= width && s.y >= 0.0 && s.y <= height);
            let margin = (1.0 - AUTO_FILL) / 2.0;
            touches_edge |= s.x < width * (margin + 0.01)
                || s.x > width * (1.0 - margin - 0.01)
                || s.y < height * (margin + 0.01)
                || s.y > height * (1.0 - margin - 0.01);
        }
        assert!(touches_edge, "the framing is not tight");
        assert!(camera.eye.y > camera.target.y, "the view is not from above");
    }

    #[test]
    fn near_clipping_cuts_a_triangle_through_the_eye_plane() {
        let camera = Camera {
            eye: Vector::<3>::zeros(),
            target: -Vector::<3>::z(),
            fov_degrees: 60.0,
        };
        let view = PerspectiveView::new(&camera, 100.0, 50.0);
        let inside = [
            Vector::<3>::new(0.0, 0.0, 1.0),
            Vector::<3>::new(1.0, 0.0, 1.0),
            Vector::<3>::new(0.0, 1.0, 2.0),
        ];
        assert_eq!(view.clip_near(inside), vec![inside]);
        let crossing = [
            Vector::<3>::new(0.0, 0.0, -1.0),
            Vector::<3>::new(1.0, 0.0, 1.0),
            Vector::<3>::new(0.0, 1.0, 1.0),
        ];
        let pieces = view.clip_near(crossing);
        assert_eq!(pieces.len(), 2);
        assert!(pieces.iter().flatten().all(|v| v.z >= view.near - 1e-15));
        let behind = crossing.map(|v| Vector::<3>::new(v.x, v.y, -1.0));
        assert!(view.clip_near(behind).is_empty());
    }
}
