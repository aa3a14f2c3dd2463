//! The work a scene asks for, estimated before any of it is done: element
//! and node counts (overflow-checked), steps, frames, bytes of memory and
//! of output. A scene build refuses what exceeds its [`Limits`] (the
//! machine's by default; `--no-limits` lifts them), and generated meshes
//! are counted before they are generated, so a scene that would not fit
//! fails at once instead of in an allocation abort.
//!
//! The costs are measured peak resident memory of `piola run`: per element
//! on box meshes, per barrier vertex on the contact scenes
//! (docs/benchmarks.md, "Work estimate").

use std::path::Path;

use super::build::IntegratorChoice;
use super::error::{at, LocatedResult};
use super::mesh::MeshSpec;
use super::run::{whole_count, FrameSchedule};
use super::Scene;
use crate::dim::{Dim, Spatial};
use crate::integrator::stable_time_step;
use crate::io::vtk::VtuEncoding;
use crate::rigid::tessellate;
use crate::world::Model;

/// Most steps a run may take unless the limits are lifted (about a day of
/// a small scene's steps on one core).
pub const MAX_STEPS: f64 = 1e8;
/// Most output frames a run may write unless the limits are lifted.
pub const MAX_FRAMES: f64 = 1e5;

/// Explicit integration: peak memory per element, the model, state, force
/// scratch and output of one frame together (602 B measured, 3k to 24k tets).
const EXPLICIT_BYTES_PER_ELEMENT: f64 = 650.0;
/// Implicit: `a + b n^(1/3)` bytes per element for n elements, the sparse
/// Cholesky factor's fill growing as n^(4/3) (fit to 9.1 KB at 24k tets and
/// 13.5 KB at 192k).
const IMPLICIT_BYTES_PER_ELEMENT: (f64, f64) = (4_700.0, 152.0);
/// Implicit with the iterative solver (multigrid-preconditioned CG):
/// bytes per element plus the assembly's element blocks (19 + 9 MiB), from
/// the peak of the stiff beam's implicit run: 3.6, 2.1 and 2.5 KB per
/// tetrahedron at 24k, 192k and 1.5M (docs/benchmarks.md, "Implicit at
/// scale").
const ITERATIVE_BYTES: (f64, f64) = (2_400.0, 28.0 * 1024.0 * 1024.0);
/// A rigid body with its collider, its contact scratch included.
const BYTES_PER_RIGID_BODY: f64 = 16_384.0;
/// The process itself: the binary, its libraries, the threads' stacks
/// (the intercept of the box-mesh fits: 6.2 to 8.5 MB).
const PROCESS_BYTES: f64 = 8.0 * 1024.0 * 1024.0;
/// Barrier contact, per vertex of the collision mesh: its candidate
/// pairs, distances and per-pair derivatives (measured 0 to 27 KB over the
/// contact scenes, from a cube resting on the ground to a stack of four;
/// 12 KB puts every one within 22% of its peak).
const BARRIER_BYTES_PER_VERTEX: f64 = 12_288.0;
/// The bytes of a `.vtu` frame per deformable element, rigid surface
/// triangle and point (in 2D and 3D), and per component of an extra cell
/// or point array (`Model::cell_fields`, `Model::point_fields`) of each
/// kind of cell or point.
struct VtuBytes {
    cell: f64,
    rigid_cell: f64,
    point: [f64; 2],
    component: f64,
    rigid_component: f64,
}

/// ASCII: 100 B per cell and 83 per point measured; a component mostly
/// `1.2345678901234567e3 ` (up to 23 B, some short zeros), of a rigid
/// triangle `0e0 `.
const ASCII_VTU: VtuBytes = VtuBytes {
    cell: 110.0,
    rigid_cell: 110.0,
    point: [90.0, 90.0],
    component: 20.0,
    rigid_component: 4.0,
};
/// zlib and base64: a Float64 takes about 10 B, small integers, zero z
/// coordinates and constant arrays almost nothing (measured on
/// cantilever-3d: 28 B per element, 88 per point, 7.8 to 10.1 per
/// component).
const COMPRESSED_VTU: VtuBytes = VtuBytes {
    cell: 30.0,
    rigid_cell: 10.0,
    point: [60.0, 90.0],
    component: 10.0,
    rigid_component: 0.5,
};
/// `stats.csv` and `rigid.csv` rows per frame (about 250 and 200 B).
const ROW_BYTES: (f64, f64) = (260.0, 210.0);
/// Elements per BCC lattice cube (each of its 6 faces between two cube
/// centres carries 4 tetrahedra shared by 2 cubes): an upper bound of a
/// BCC mesh's count over its bounding box.
const BCC_ELEMENTS_PER_CUBE: f64 = 12.0;

/// What a run may use. `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Bytes of memory (the machine's available memory).
    pub memory_bytes: Option<f64>,
    pub steps: Option<f64>,
    pub frames: Option<f64>,
}

impl Limits {
    /// This machine's: its available memory, [`MAX_STEPS`], [`MAX_FRAMES`].
    pub fn of_machine() -> Self {
        Self {
            memory_bytes: available_memory(),
            steps: Some(MAX_STEPS),
            frames: Some(MAX_FRAMES),
        }
    }

    /// No limit (`--no-limits`).
    pub fn none() -> Self {
        Self {
            memory_bytes: None,
            steps: None,
            frames: None,
        }
    }
}

/// `MemAvailable` of `/proc/meminfo` (Linux), else unknown.
fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Free bytes of the file system that will hold `dir` (measured at its
/// nearest existing ancestor), if the system tells.
pub fn free_disk(dir: &Path) -> Option<f64> {
    let existing = dir.ancestors().find(|d| d.exists())?;
    fs4::available_space(existing).ok().map(|b| b as f64)
}

/// The work of a built scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Work {
    pub nodes: u64,
    pub elements: u64,
    pub rigid_bodies: u64,
    /// Time steps of the whole run.
    pub steps: f64,
    /// Output frames after frame 0.
    pub frames: f64,
    /// Peak memory of the run (bytes).
    pub memory_bytes: f64,
    /// Bytes one output frame adds (`.vtu`, `frames.bin`, CSV rows).
    pub frame_bytes: f64,
}

/// `n` as bytes in the nearest binary unit, `1.5 GiB`.
pub fn bytes(n: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut value = n;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < units.len() {
        value /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{value:.0} B")
    } else {
        format!("{value:.1} {}", units[unit])
    }
}

impl Work {
    pub fn of<const D: usize>(
        model: &Model<D>,
        integrator: &IntegratorChoice,
        schedule: &FrameSchedule,
    ) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        let nodes: u64 = model
            .deformables
            .iter()
            .map(|b| b.node_count() as u64)
            .sum();
        let elements: u64 = model
            .deformables
            .iter()
            .map(|b| b.element_count() as u64)
            .sum();
        let rigid_bodies = model.rigid_bodies.len() as u64;
        let n = elements as f64;
        let (per_element, step) = match *integrator {
            IntegratorChoice::Explicit { cfl, max_dt } => {
                let stable = if model.deformables.is_empty() {
                    max_dt
                } else {
                    stable_time_step(model, cfl).min(max_dt)
                };
                (EXPLICIT_BYTES_PER_ELEMENT, stable)
            }
            IntegratorChoice::Implicit { dt, newton }
            | IntegratorChoice::Static { dt, newton, .. } => {
                if newton.linear_solver.iterative(model.free_dofs()) {
                    (ITERATIVE_BYTES.0 + ITERATIVE_BYTES.1 / n.max(1.0), dt)
                } else {
                    let (a, b) = IMPLICIT_BYTES_PER_ELEMENT;
                    (a + b * n.cbrt(), dt)
                }
            }
        };
        let frames = whole_count(schedule.duration * schedule.frame_rate);
        // Each frame takes whole steps: at least one.
        let steps = whole_count(schedule.duration / step).max(frames);
        let rigid = rigid_bodies as f64;
        let barrier_vertices = if model.soft_contact.is_some() {
            model.collision_mesh().vertices.len() as f64
        } else {
            0.0
        };
        // Rigid bodies are drawn in the frames as their tessellated surfaces.
        let (mut rigid_cells, mut rigid_points) = (0.0, 0.0);
        for collider in model
            .rigid_bodies
            .iter()
            .filter_map(|b| b.collider.as_ref())
        {
            if let Ok(surface) = tessellate(collider) {
                rigid_cells += surface.triangles.len() as f64;
                rigid_points += surface.vertices.len() as f64;
            }
        }
        // In 2D a tensor's xz, yz, zx and zy are 0 (short in text, nothing
        // compressed): (components with digits, zero components).
        let split = |components: usize| match (components, D) {
            (9, 2) => (5.0, 4.0),
            (k, _) => (k as f64, 0.0),
        };
        let sum = |fields: &mut dyn Iterator<Item = usize>| {
            fields
                .map(split)
                .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
        };
        let cell = sum(&mut model.cell_fields.iter().map(|f| f.components()));
        let point = sum(&mut model.point_fields.iter().map(|f| f.quantity.components()));
        let vtu = match model.vtu_encoding {
            VtuEncoding::Ascii => ASCII_VTU,
            VtuEncoding::Compressed => COMPRESSED_VTU,
        };
        let zero = vtu.rigid_component;
        let frame_bytes = (vtu.cell + vtu.component * cell.0 + zero * cell.1) * n
            + (vtu.rigid_cell + zero * (cell.0 + cell.1)) * rigid_cells
            + (vtu.component * point.0 + zero * point.1) * nodes as f64
            + zero * (point.0 + point.1) * rigid_points
            + vtu.point[D - 2] * (nodes as f64 + rigid_points)
            + 8.0 * (1.0 + D as f64 * nodes as f64 + n + 13.0 * rigid)
            + ROW_BYTES.0
            + ROW_BYTES.1 * rigid;
        Self {
            nodes,
            elements,
            rigid_bodies,
            steps,
            frames,
            memory_bytes: PROCESS_BYTES
                + per_element * n
                + BYTES_PER_RIGID_BODY * rigid
                + BARRIER_BYTES_PER_VERTEX * barrier_vertices,
            frame_bytes,
        }
    }

    /// Bytes of output of the whole run, frame 0 included.
    pub fn output_bytes(&self) -> f64 {
        (self.frames + 1.0) * self.frame_bytes
    }

    /// The `piola info` lines.
    pub fn describe(&self) -> String {
        format!(
            "work: {} nodes, {} elements, {} rigid bodies; {:.0} steps, {:.0} frames\nmemory: about {} (estimate); output: about {} ({} per frame)",
            self.nodes,
            self.elements,
            self.rigid_bodies,
            self.steps,
            self.frames,
            bytes(self.memory_bytes),
            bytes(self.output_bytes()),
            bytes(self.frame_bytes),
        )
    }

    /// Where the work exceeds `limits`: per excess the scene setting to
    /// change and the message.
    pub fn excesses(&self, limits: &Limits) -> Vec<(&'static str, String)> {
        let lift = "or lift the limits (piola --no-limits, Python limits=False)";
        let mut found = Vec::new();
        if let Some(max) = limits.frames {
            if !(0.0..=max).contains(&self.frames) {
                found.push((
                    "settings.duration",
                    format!(
                        "the run writes {:.3e} frames, more than the limit of {max:.0e}: shorten the duration, lower the frame rate, {lift}",
                        self.frames
                    ),
                ));
            }
        }
        if let Some(max) = limits.steps {
            if !(0.0..=max).contains(&self.steps) {
                found.push((
                    "settings.dt",
                    format!(
                        "the run takes {:.3e} steps, more than the limit of {max:.0e}: shorten the duration, lengthen dt, {lift}",
                        self.steps
                    ),
                ));
            }
        }
        if let Some(available) = limits.memory_bytes {
            if self.memory_bytes > available {
                found.push((
                    "bodies",
                    format!(
                        "the run needs about {} of memory for {} elements, more than the {} this machine has available: use coarser meshes, {lift}",
                        bytes(self.memory_bytes),
                        self.elements,
                        bytes(available)
                    ),
                ));
            }
        }
        found
    }

    /// The first of [`Work::excesses`] as an error at its setting.
    pub(super) fn check(&self, limits: &Limits) -> LocatedResult<()> {
        match self.excesses(limits).into_iter().next() {
            None => Ok(()),
            Some((path, message)) => Err(at(path, message)),
        }
    }

    /// Fails where the outputs of `frames` frames after frame 0 would not
    /// fit the free space under `dir`.
    pub fn check_disk(&self, dir: &Path, frames: f64) -> Result<(), String> {
        let Some(free) = free_disk(dir) else {
            return Ok(());
        };
        let needed = (frames + 1.0) * self.frame_bytes;
        if needed > free {
            return Err(format!(
                "{}: the run writes about {} of output, more than the {} free there: write fewer frames (--frames), or lift the limits (piola --no-limits, Python limits=False)",
                dir.display(),
                bytes(needed),
                bytes(free)
            ));
        }
        Ok(())
    }
}

/// Before building: the elements of every generated mesh, counted with
/// overflow-checked arithmetic (an overflow is always an error) and held to
/// the memory limit at the cheapest (explicit) cost per element.
pub(super) fn preflight(scene: &Scene, limits: &Limits) -> LocatedResult<()> {
    for (i, body) in scene.bodies.iter().enumerate() {
        let (path, elements) = match &body.mesh {
            MeshSpec::Box(grid) | MeshSpec::Rectangle(grid) => {
                let (kind, per_cell) = match &body.mesh {
                    MeshSpec::Box(_) => ("box", 6),
                    _ => ("rectangle", 2),
                };
                let path = format!("bodies[{i}].mesh.{kind}.cells");
                let count = grid
                    .cells
                    .iter()
                    .try_fold(per_cell as u64, |n, &c| n.checked_mul(c as u64))
                    .filter(|&n| n <= u32::MAX as u64)
                    .ok_or_else(|| {
                        at(
                            &path,
                            format!(
                                "cells {:?} give more than {} elements, the most one body can have (node indices are 32-bit)",
                                grid.cells,
                                u32::MAX
                            ),
                        )
                    })?;
                (path, count as f64)
            }
            MeshSpec::Sphere(s) => {
                let cubes = (2.0 * s.radius / s.spacing + 2.0).powi(3);
                (
                    format!("bodies[{i}].mesh.sphere.spacing"),
                    BCC_ELEMENTS_PER_CUBE * cubes,
                )
            }
            MeshSpec::Cylinder(c) => {
                let across = 2.0 * c.radius / c.spacing + 2.0;
                let cubes = across * across * (c.height / c.spacing + 2.0);
                (
                    format!("bodies[{i}].mesh.cylinder.spacing"),
                    BCC_ELEMENTS_PER_CUBE * cubes,
                )
            }
            _ => continue,
        };
        if let Some(available) = limits.memory_bytes {
            let needed = EXPLICIT_BYTES_PER_ELEMENT * elements;
            if needed > available {
                return Err(at(
                    path,
                    format!(
                        "about {elements:.3e} elements need at least {} of memory, more than the {} this machine has available: use a coarser mesh, or lift the limits (piola --no-limits, Python limits=False)",
                        bytes(needed),
                        bytes(available)
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::bytes;

    #[test]
    fn bytes_read_in_binary_units() {
        assert_eq!(bytes(512.0), "512 B");
        assert_eq!(bytes(1536.0), "1.5 KiB");
        assert_eq!(bytes(7.5 * 1024.0 * 1024.0 * 1024.0), "7.5 GiB");
    }
}
