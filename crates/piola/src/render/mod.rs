//! A software renderer: pictures of a world without a GPU or a display.
//!
//! Every deformable body is drawn as triangles coloured by the von Mises
//! stress of the element each belongs to, through the viridis colour map
//! over a caller-chosen [`StressRange`] (fixed for a run, so frames are
//! comparable). In 3D the triangles are the outward boundary facets, flat
//! shaded (Lambert, one directional light plus ambient) under a perspective
//! [`Camera`] chosen from the scene bounds unless given, above a ground grid
//! on which they cast shadows;
//! in 2D the elements themselves are drawn in an orthographic view.
//! Rigid bodies are drawn as their tessellated surfaces
//! ([`crate::rigid::tessellate`]) in one neutral grey, shaded like the
//! deformables in 3D; half-spaces are left to the ground grid in 3D and
//! drawn as a band in 2D, and never count for the automatic framing.
//! Rasterisation is z-buffered and supersampled. See `docs/rendering.md`.

mod camera;
mod colour_bar;
mod colour_map;
mod ground;
mod image;
mod raster;

pub use camera::Camera;
pub use colour_map::{viridis, VIRIDIS};
pub use image::{write_png, Image};

use camera::{bounding_box, PerspectiveView};
use colour_bar::ColourBar;
use ground::Ground;
use raster::{Colour, Framebuffer, ScreenVertex};

use crate::deformable::element_outputs;
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::rigid::tessellate;
use crate::world::{Model, State};

/// The von Mises stresses (Pa) mapped to the two ends of the colour map;
/// stresses outside are clamped to the ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressRange {
    pub min: f64,
    pub max: f64,
}

impl StressRange {
    pub fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// The smallest and largest element von Mises stress over the given
    /// states (for a run: its first and last frames, or any sample of them).
    /// `[0, 0]` when there are no elements.
    pub fn spanning<const D: usize>(model: &Model<D>, states: &[&State<D>]) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        let mut range = Self::new(f64::INFINITY, f64::NEG_INFINITY);
        for state in states {
            for (body, s) in model.deformables.iter().zip(&state.deformables) {
                for out in element_outputs(body, &s.positions, &s.activations) {
                    if out.von_mises.is_finite() {
                        range.min = range.min.min(out.von_mises);
                        range.max = range.max.max(out.von_mises);
                    }
                }
            }
        }
        if range.min > range.max {
            Self::new(0.0, 0.0)
        } else {
            range
        }
    }

    /// Position of a stress along the colour map, in [0, 1]; 0 for every
    /// stress when the range is empty.
    pub fn fraction(&self, stress: f64) -> f64 {
        if self.max > self.min {
            ((stress - self.min) / (self.max - self.min)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// What to draw and how large.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Image size in pixels.
    pub width: u32,
    pub height: u32,
    /// Each output pixel averages `supersampling x supersampling` samples.
    pub supersampling: u32,
    pub stress_range: StressRange,
    /// The span of the stresses the pictures show, where known: an end of
    /// `stress_range` that it passes is marked clipped on the colour bar.
    pub data_range: Option<StressRange>,
    /// 3D only: `None` frames the scene automatically ([`Camera::framing`]).
    pub camera: Option<Camera>,
    /// Draw the colour bar with the range's labels at the right edge (never
    /// for a world without deformable bodies: nothing is coloured by stress).
    pub colour_bar: bool,
    /// 2D only: the box `(low, high)` (z ignored) the view frames; `None`
    /// frames the state's own bounds. A fixed box keeps the frames of an
    /// animation in one view.
    pub view_bounds: Option<(Vector<3>, Vector<3>)>,
}

impl RenderSettings {
    /// 2x supersampling, the automatic camera and a colour bar.
    pub fn new(width: u32, height: u32, stress_range: StressRange) -> Self {
        Self {
            width,
            height,
            supersampling: 2,
            stress_range,
            data_range: None,
            camera: None,
            colour_bar: true,
            view_bounds: None,
        }
    }
}

/// One triangle to draw, in 3D coordinates (z = 0 for 2D scenes).
#[derive(Debug, Clone, Copy, PartialEq)]
struct SceneTriangle {
    corners: [Vector<3>; 3],
    von_mises: f64,
    /// Part of a rigid body: drawn in [`RIGID_COLOUR`].
    rigid: bool,
    /// Part of a half-space's stand-in patch: not framed.
    unbounded: bool,
}

/// The box (in 3D coordinates, z = 0 in 2D) around every deformable node
/// and every bounded rigid body's surface at `state`: what the automatic
/// views frame.
pub fn scene_bounds<const D: usize>(model: &Model<D>, state: &State<D>) -> (Vector<3>, Vector<3>)
where
    Dim<D>: Spatial<D>,
{
    let lift = |p: &Vector<D>| Vector::<3>::from_fn(|i, _| if i < D { p[i] } else { 0.0 });
    let mut points: Vec<Vector<3>> = state
        .deformables
        .iter()
        .flat_map(|s| s.positions.iter().map(lift))
        .collect();
    points.extend(
        scene_triangles(model, state)
            .iter()
            .filter(|t| t.rigid && !t.unbounded)
            .flat_map(|t| t.corners),
    );
    bounding_box(&points)
}

/// The boundary facets (3D) or elements (2D) of every deformable body at
/// the state's positions, with the von Mises stress of their element.
fn scene_triangles<const D: usize>(model: &Model<D>, state: &State<D>) -> Vec<SceneTriangle>
where
    Dim<D>: Spatial<D>,
{
    let lift = |p: &Vector<D>| Vector::<3>::from_fn(|i, _| if i < D { p[i] } else { 0.0 });
    let mut triangles = Vec::new();
    for (body, s) in model.deformables.iter().zip(&state.deformables) {
        let stress: Vec<f64> = element_outputs(body, &s.positions, &s.activations)
            .iter()
            .map(|o| o.von_mises)
            .collect();
        let corners = |nodes: &[u32]| [0, 1, 2].map(|k| lift(&s.positions[nodes[k] as usize]));
        if D == 3 {
            for facet in body.mesh.boundary_facets() {
                triangles.push(SceneTriangle {
                    corners: corners(&facet.nodes),
                    von_mises: stress[facet.element as usize],
                    rigid: false,
                    unbounded: false,
                });
            }
        } else {
            for (e, &von_mises) in stress.iter().enumerate() {
                triangles.push(SceneTriangle {
                    corners: corners(body.mesh.element(e)),
                    von_mises,
                    rigid: false,
                    unbounded: false,
                });
            }
        }
    }
    for (body, s) in model.rigid_bodies.iter().zip(&state.rigid) {
        // A collider that cannot be tessellated is not drawn (its shape
        // was validated when the body was built, so this does not happen).
        let Some(surface) = body.collider.as_ref().and_then(|c| tessellate(c).ok()) else {
            continue;
        };
        if surface.unbounded && D == 3 {
            continue;
        }
        let world: Vec<Vector<3>> = surface
            .vertices
            .iter()
            .map(|v| lift(&s.world_point(v)))
            .collect();
        for t in &surface.triangles {
            triangles.push(SceneTriangle {
                corners: t.map(|n| world[n as usize]),
                von_mises: 0.0,
                rigid: true,
                unbounded: surface.unbounded,
            });
        }
    }
    triangles
}

/// Rigid bodies: a neutral light grey, apart from every colour of viridis.
const RIGID_COLOUR: Colour = [0.72, 0.72, 0.74];
/// Half-spaces in 2D: darker, so the bodies on them stand out.
const FLOOR_COLOUR: Colour = [0.55, 0.56, 0.58];
const BACKGROUND_TOP: Colour = [0.96, 0.965, 0.975];
const BACKGROUND_BOTTOM: Colour = [0.80, 0.815, 0.84];
/// Unit vector towards the light (from above, in front, slightly right).
const LIGHT: [f64; 3] = [0.3, 1.0, 0.6];
const AMBIENT: f32 = 0.4;
/// A little white added in proportion to the diffuse term, so faces of the
/// dark end of the colour map still show their orientation.
const SHEEN: f32 = 0.12;
/// The 2D view leaves this fraction of the drawing area as margin.
const ORTHOGRAPHIC_FILL: f64 = 0.85;

/// Renders the world at `state`: perspective with lighting and a ground
/// grid for `D = 3`, orthographic and unlit for `D = 2`.
pub fn render<const D: usize>(
    model: &Model<D>,
    state: &State<D>,
    settings: &RenderSettings,
) -> Result<Image>
where
    Dim<D>: Spatial<D>,
{
    if settings.width == 0 || settings.height == 0 || settings.supersampling == 0 {
        return Err(PiolaError::InvalidInput(format!(
            "render size {}x{} with supersampling {} has no pixels",
            settings.width, settings.height, settings.supersampling
        )));
    }
    if state.deformables.len() != model.deformables.len() {
        return Err(PiolaError::InvalidInput(format!(
            "state has {} deformable bodies, the model {}",
            state.deformables.len(),
            model.deformables.len()
        )));
    }
    let colour_bar = (settings.colour_bar && !model.deformables.is_empty()).then(|| {
        ColourBar::layout(
            &settings.stress_range,
            settings.data_range.as_ref(),
            settings.width,
            settings.height,
        )
    });
    let reserved = colour_bar.as_ref().map_or(0, ColourBar::reserved_width);
    let factor = settings.supersampling as usize;
    let (width, height) = (
        settings.width as usize * factor,
        settings.height as usize * factor,
    );
    let drawing_width = (settings.width - reserved) as f64 * factor as f64;
    let mut frame = Framebuffer::new(width, height, |y| {
        let t = y as f32 / (height.max(2) - 1) as f32;
        [0, 1, 2].map(|k| (1.0 - t) * BACKGROUND_TOP[k] + t * BACKGROUND_BOTTOM[k])
    });
    let triangles = scene_triangles(model, state);
    let points: Vec<Vector<3>> = triangles
        .iter()
        .filter(|t| !t.unbounded)
        .flat_map(|t| t.corners)
        .collect();
    let stress_colour = |t: &SceneTriangle| {
        if t.unbounded {
            FLOOR_COLOUR
        } else if t.rigid {
            RIGID_COLOUR
        } else {
            viridis(settings.stress_range.fraction(t.von_mises))
        }
    };
    if D == 3 {
        let camera = settings
            .camera
            .unwrap_or_else(|| Camera::framing(&points, drawing_width / height as f64));
        let view = PerspectiveView::new(&camera, height as f64, drawing_width / 2.0);
        let (low, high) = bounding_box(&points);
        let ground = Ground::below(&low, &high);
        let light = Vector::<3>::from(LIGHT).normalize();
        let mut shadow = Framebuffer::new(width, height, |_| [0.0; 3]);
        for triangle in &triangles {
            let on_ground = triangle
                .corners
                .map(|p| view.view_coordinates(&ground.shadow_of(&p, &light)));
            for piece in view.clip_near(on_ground) {
                shadow.fill_triangle(piece.map(|v| view.project(&v)), [1.0; 3]);
            }
        }
        ground.draw(&mut frame, &view, &shadow);
        for triangle in &triangles {
            let [a, b, c] = triangle.corners;
            let mut normal = (b - a).cross(&(c - a));
            if normal.norm() == 0.0 || !normal.norm().is_finite() {
                continue;
            }
            normal.normalize_mut();
            // Two-sided: a facet seen from behind (only possible through an
            // inverted element) is lit as if it faced the eye.
            if normal.dot(&(view.eye() - a)) < 0.0 {
                normal = -normal;
            }
            let diffuse = normal.dot(&light).max(0.0) as f32;
            let intensity = AMBIENT + (1.0 - AMBIENT) * diffuse;
            let colour = stress_colour(triangle).map(|c| c * intensity + SHEEN * diffuse);
            for piece in view.clip_near(triangle.corners.map(|p| view.view_coordinates(&p))) {
                frame.fill_triangle(piece.map(|v| view.project(&v)), colour);
            }
        }
    } else {
        let (low, high) = settings
            .view_bounds
            .unwrap_or_else(|| bounding_box(&points));
        let (centre, size) = ((low + high) * 0.5, high - low);
        let scale = ORTHOGRAPHIC_FILL
            * (drawing_width / size.x.max(f64::MIN_POSITIVE))
                .min(height as f64 / size.y.max(f64::MIN_POSITIVE));
        let to_screen = |p: &Vector<3>| ScreenVertex {
            x: drawing_width / 2.0 + (p.x - centre.x) * scale,
            y: height as f64 / 2.0 - (p.y - centre.y) * scale,
            nearness: 1.0,
        };
        // Half-spaces first: everything else is drawn over them.
        let (floors, bodies): (Vec<&SceneTriangle>, Vec<&SceneTriangle>) =
            triangles.iter().partition(|t| t.unbounded);
        for triangle in floors.into_iter().chain(bodies) {
            frame.fill_triangle(
                triangle.corners.map(|p| to_screen(&p)),
                stress_colour(triangle),
            );
        }
    }
    let mut image = frame.downsample(factor);
    if let Some(bar) = colour_bar {
        bar.draw(&mut image);
    }
    Ok(image)
}
