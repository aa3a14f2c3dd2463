//! The ground grid: a horizontal plane just below the scene with grid lines
//! at a round spacing, drawn per pixel by intersecting the pixel's ray with
//! the plane, and fading out with distance from the scene. Shadows cast by
//! the light darken it.

use super::camera::PerspectiveView;
use super::raster::{Colour, Framebuffer};
use crate::dim::Vector;

const GROUND: Colour = [0.87, 0.875, 0.885];
const LINE: Colour = [0.68, 0.70, 0.74];
/// Grid lines are this fraction of the spacing wide, and never thinner
/// than `MIN_LINE_PIXELS` (so distant lines do not break up).
const LINE_FRACTION: f64 = 0.03;
const MIN_LINE_PIXELS: f64 = 1.5;
/// Fraction of the ground's brightness that a shadow takes away.
const SHADOW_DARKNESS: f32 = 0.3;

/// The plane y = `height` around (`centre_x`, `centre_z`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    pub height: f64,
    pub centre_x: f64,
    pub centre_z: f64,
    /// The grid fades out between half this radius and this radius.
    pub radius: f64,
    pub spacing: f64,
}

impl Ground {
    /// The ground under a bounding box: 5% of its largest side below it,
    /// with about eight grid cells across that side.
    pub fn below(low: &Vector<3>, high: &Vector<3>) -> Self {
        let size = (high - low).max().max(f64::MIN_POSITIVE);
        Self {
            height: low.y - 0.05 * size,
            centre_x: 0.5 * (low.x + high.x),
            centre_z: 0.5 * (low.z + high.z),
            radius: 2.5 * size,
            spacing: round_spacing(size / 8.0),
        }
    }

    /// Where a point lands on the ground along a light that shines in
    /// direction `-towards_light` (`towards_light.y > 0`).
    pub fn shadow_of(&self, p: &Vector<3>, towards_light: &Vector<3>) -> Vector<3> {
        p - towards_light * ((p.y - self.height) / towards_light.y)
    }

    /// Draws the ground into every pixel whose ray hits it in front of the
    /// eye, depth-tested, blended into the background as it fades out.
    /// Pixels drawn in `shadow` (any non-black colour) are in shadow.
    pub fn draw(&self, frame: &mut Framebuffer, view: &PerspectiveView, shadow: &Framebuffer) {
        let eye = view.eye();
        for y in 0..frame.height() {
            for x in 0..frame.width() {
                let ray = view.ray(x as f64 + 0.5, y as f64 + 0.5);
                let depth = (self.height - eye.y) / ray.y;
                if !(depth > 0.0 && depth.is_finite()) {
                    continue;
                }
                let hit = eye + ray * depth;
                let (dx, dz) = (hit.x - self.centre_x, hit.z - self.centre_z);
                let opacity = 1.0 - smoothstep(0.5 * self.radius, self.radius, dx.hypot(dz));
                if opacity <= 0.0 {
                    continue;
                }
                let half_width = 0.5
                    * (LINE_FRACTION * self.spacing)
                        .max(MIN_LINE_PIXELS * depth * ray.norm() / view.focal());
                let on_line = distance_to_multiple(hit.x, self.spacing) < half_width
                    || distance_to_multiple(hit.z, self.spacing) < half_width;
                let lit = if shadow.colour(x, y)[0] > 0.0 {
                    1.0 - SHADOW_DARKNESS
                } else {
                    1.0
                };
                let surface = if on_line { LINE } else { GROUND }.map(|c| c * lit);
                let behind = frame.colour(x, y);
                let colour = [0, 1, 2]
                    .map(|k| (opacity as f32) * surface[k] + (1.0 - opacity as f32) * behind[k]);
                frame.plot(x, y, 1.0 / depth, colour);
            }
        }
    }
}

/// 1, 2 or 5 times a power of ten, the nearest at or above `raw`.
fn round_spacing(raw: f64) -> f64 {
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&s| s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * power)
}

fn distance_to_multiple(value: f64, spacing: f64) -> f64 {
    (value - (value / spacing).round() * spacing).abs()
}

fn smoothstep(start: f64, end: f64, value: f64) -> f64 {
    let t = ((value - start) / (end - start)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_spacing_is_round() {
        assert!((round_spacing(0.1) - 0.1).abs() < 1e-15);
        assert!((round_spacing(0.13) - 0.2).abs() < 1e-15);
        assert!((round_spacing(0.3) - 0.5).abs() < 1e-15);
        assert!((round_spacing(6.0) - 10.0).abs() < 1e-12);
        assert!((round_spacing(0.0071) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn ground_lies_below_the_box() {
        let ground = Ground::below(&Vector::<3>::new(0.0, -1.0, 0.0), &Vector::<3>::repeat(1.0));
        assert!((ground.height - (-1.1)).abs() < 1e-12);
        assert_eq!((ground.centre_x, ground.centre_z), (0.5, 0.5));
        let light = Vector::<3>::new(1.0, 2.0, 0.0);
        let shadow = ground.shadow_of(&Vector::<3>::new(0.0, 0.9, 0.0), &light);
        assert!((shadow - Vector::<3>::new(-1.0, -1.1, 0.0)).norm() < 1e-12);
    }
}
