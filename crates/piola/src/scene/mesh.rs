//! Where a body's mesh comes from: a generator, inline arrays, a volume
//! mesh file, or a closed surface filled with tetrahedra by the BCC mesher.

use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::Deserialize;

use super::error::{at, engine_at, Located, LocatedResult};
use super::same_type;
use crate::deformable::SimplexMesh;
use crate::dim::{Dim, Spatial, Vector};
use crate::geometry::SurfaceMesh;
use crate::io::mesh_file::{read_surface_mesh, read_volume_mesh, MeshFormat};
use crate::mesh_gen::{
    bcc_mesh, cylinder_surface, icosphere, structured_grid, BccOptions, GridSpec,
};

/// Longest edge of the icosphere of unit radius, times 2^subdivisions:
/// the icosahedron's edge 1.0515, and up to 1.258 times that once
/// subdivided (pushing the midpoints onto the sphere lengthens the edges
/// between them).
const ICOSPHERE_EDGE: f64 = 1.323;

/// Finest sphere surface generated: 81,920 faces enclosing a volume
/// 1.4e-4 smaller than the sphere's (the BCC mesh of the unit sphere is
/// 0.84% off at spacing 0.1). Its edges stay below spacing / 2 down to
/// spacing = radius / 24.
const MAX_SPHERE_SUBDIVISIONS: u32 = 6;

/// Finest cylinder cross-section generated: the inscribed 256-gon's area
/// is within (2 pi / 256)^2 / 6 = 1.0e-4 of the circle's, as fine as the
/// finest sphere.
const MAX_CYLINDER_SEGMENTS: usize = 256;

/// A mesh: generated, inline, or read from a file (relative paths resolve
/// against the scene file's directory).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MeshSpec {
    /// 3D: the box `[0, size]` cut into `cells` cubes of 6 Kuhn tetrahedra each.
    Box(GridMeshSpec),
    /// 2D: the rectangle `[0, size]` cut into `cells` squares of 2 triangles each.
    Rectangle(GridMeshSpec),
    /// 3D: the ball of `radius` centred at the origin, filled by the BCC mesher.
    Sphere(SphereSpec),
    /// 3D: the solid cylinder of `radius` about the y axis, its base disc
    /// centred at the origin and its top at y = `height`, filled by the BCC
    /// mesher.
    Cylinder(CylinderSpec),
    /// Node positions and element node lists given in the scene.
    Inline(InlineMesh),
    /// A volume mesh file, format by extension: `.json` in the inline
    /// format (`{"nodes": [...], "elements": [...]}`), Gmsh `.msh`, TetGen
    /// `.node`/`.ele`, VTK `.vtu` or legacy `.vtk`, MEDIT `.mesh`.
    File(PathBuf),
    /// 3D: a closed surface file (`.obj`, `.stl`) filled by the BCC mesher,
    /// in the file's coordinates.
    Surface(SurfaceSpec),
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GridMeshSpec {
    /// Edge lengths (m).
    #[schemars(extend("items" = {"type": "number", "format": "double", "exclusiveMinimum": 0.0}))]
    pub size: Vec<f64>,
    /// Cells along each axis (at least 1).
    #[schemars(inner(range(min = 1)))]
    pub cells: Vec<usize>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// Radius (m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub radius: f64,
    /// Lattice spacing (m) of the BCC mesher, about the elements' edge length.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub spacing: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    /// Radius (m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub radius: f64,
    /// Length along y (m).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub height: f64,
    /// Lattice spacing (m) of the BCC mesher, about the elements' edge length.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub spacing: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    /// A closed surface, `.obj` or `.stl`.
    pub file: PathBuf,
    /// Lattice spacing (m) of the BCC mesher, about the elements' edge length.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub spacing: f64,
}

/// Piola's own mesh format, inline or as a `.json` file.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InlineMesh {
    /// One position per node.
    pub nodes: Vec<Vec<f64>>,
    /// Per element its D + 1 node indices (0-based), positively oriented.
    pub elements: Vec<Vec<u32>>,
}

impl MeshSpec {
    /// The mesh in rest coordinates (before the body's transform).
    pub(crate) fn build<const D: usize>(
        &self,
        scene_dir: &Path,
        path: &str,
    ) -> LocatedResult<SimplexMesh<D>>
    where
        Dim<D>: Spatial<D>,
    {
        match self {
            MeshSpec::Box(grid) | MeshSpec::Rectangle(grid) => {
                let (kind, wanted) = match self {
                    MeshSpec::Box(_) => ("box", 3),
                    _ => ("rectangle", 2),
                };
                let path = format!("{path}.{kind}");
                if D != wanted {
                    let other = if D == 2 { "rectangle" } else { "box" };
                    return Err(at(
                        path,
                        format!("a {kind} mesh needs a {wanted}D scene; use {other} in {D}D"),
                    ));
                }
                grid.build::<D>(&path)
            }
            MeshSpec::Sphere(sphere) => {
                let path = format!("{path}.sphere");
                only_3d(&path, "sphere", || sphere.build(&path))
            }
            MeshSpec::Cylinder(cylinder) => {
                let path = format!("{path}.cylinder");
                only_3d(&path, "cylinder", || cylinder.build(&path))
            }
            MeshSpec::Inline(mesh) => mesh.build::<D>(&format!("{path}.inline")),
            MeshSpec::File(file) => read_volume_file(scene_dir, file, &format!("{path}.file")),
            MeshSpec::Surface(surface) => {
                let path = format!("{path}.surface");
                only_3d(&path, "surface", || surface.build(scene_dir, &path))
            }
        }
    }
}

/// The mesh `build` makes in a 3D scene; the BCC mesher has no 2D
/// counterpart, so in 2D an error at `path`.
fn only_3d<const D: usize>(
    path: &str,
    kind: &str,
    build: impl FnOnce() -> LocatedResult<SimplexMesh<3>>,
) -> LocatedResult<SimplexMesh<D>>
where
    Dim<D>: Spatial<D>,
{
    if D != 3 {
        return Err(at(
            path,
            format!("a {kind} mesh needs a 3D scene; in {D}D use rectangle, inline or file"),
        ));
    }
    build().map(same_type)
}

/// `value` of `key` (at `{path}.{key}`) if it is a finite positive length.
fn positive_length(path: &str, key: &str, value: f64) -> LocatedResult<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(at(
            format!("{path}.{key}"),
            format!("{key} {value} must be a positive length"),
        ))
    }
}

/// The BCC mesh of `surface`. The mesher's errors (too many lattice nodes,
/// a solid thinner than the lattice) are about the spacing, so they are
/// reported there.
fn fill(surface: &SurfaceMesh<3>, spacing: f64, path: &str) -> LocatedResult<SimplexMesh<3>> {
    bcc_mesh(surface, &BccOptions::new(spacing))
        .map_err(|e| engine_at(format!("{path}.spacing"), e))
}

impl SphereSpec {
    fn build(&self, path: &str) -> LocatedResult<SimplexMesh<3>> {
        let radius = positive_length(path, "radius", self.radius)?;
        let spacing = positive_length(path, "spacing", self.spacing)?;
        let surface = icosphere(radius, sphere_subdivisions(radius, spacing))
            .map_err(|e| engine_at(path, e))?;
        fill(&surface, spacing, path)
    }
}

/// Subdivisions of the icosphere that make its edges at most `spacing / 2`
/// (up to the cap): the mesher's boundary nodes, projected onto the
/// surface, then sample it more coarsely than it is faceted, so the facets
/// add little to the mesh's own error.
fn sphere_subdivisions(radius: f64, spacing: f64) -> u32 {
    let halvings = (ICOSPHERE_EDGE * radius / (0.5 * spacing)).log2().ceil();
    halvings.clamp(0.0, MAX_SPHERE_SUBDIVISIONS as f64) as u32
}

impl CylinderSpec {
    fn build(&self, path: &str) -> LocatedResult<SimplexMesh<3>> {
        let radius = positive_length(path, "radius", self.radius)?;
        let height = positive_length(path, "height", self.height)?;
        let spacing = positive_length(path, "spacing", self.spacing)?;
        // Sides of about spacing / 2 around the circle, as for the sphere.
        let segments = (std::f64::consts::TAU * radius / (0.5 * spacing)).ceil();
        let segments = segments.clamp(3.0, MAX_CYLINDER_SEGMENTS as f64) as usize;
        let surface = cylinder_surface(radius, height, segments).map_err(|e| engine_at(path, e))?;
        fill(&surface, spacing, path)
    }
}

impl SurfaceSpec {
    fn build(&self, scene_dir: &Path, path: &str) -> LocatedResult<SimplexMesh<3>> {
        let spacing = positive_length(path, "spacing", self.spacing)?;
        let surface = read_surface_mesh(&scene_dir.join(&self.file))
            .map_err(|e| engine_at(format!("{path}.file"), e))?;
        fill(&surface, spacing, path)
    }
}

/// The volume mesh `file` (at `path`, `bodies[i].mesh.file`), in the format
/// of its extension.
fn read_volume_file<const D: usize>(
    scene_dir: &Path,
    file: &Path,
    path: &str,
) -> LocatedResult<SimplexMesh<D>>
where
    Dim<D>: Spatial<D>,
{
    let full = scene_dir.join(file);
    if full
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        return InlineMesh::read::<D>(&full, path);
    }
    match MeshFormat::of(&full) {
        Ok(format) if format.is_surface() => Err(at(
            path,
            format!(
                "'{}' is a closed surface, not a volume mesh: use {{\"surface\": {{\"file\": \"{}\", \"spacing\": ...}}}} to fill it with tetrahedra",
                full.display(),
                file.display()
            ),
        )),
        Ok(_) => read_volume_mesh(&full)
            .map_err(|e| engine_at(path, e))?
            .to_simplex_mesh::<D>()
            .map_err(|e| in_file(&full, engine_at(path, e))),
        Err(_) => Err(at(
            path,
            format!(
                "unsupported mesh format '{}' of '{}' (volume meshes: .json, .msh, .node/.ele, .vtu, .vtk, .mesh)",
                full.extension().and_then(|e| e.to_str()).unwrap_or(""),
                full.display()
            ),
        )),
    }
}

/// `error`, found in the mesh read from `full`, with the file named.
fn in_file(full: &Path, error: Located) -> Located {
    at(
        error.path,
        format!("'{}': {}", full.display(), error.message),
    )
}

impl GridMeshSpec {
    fn build<const D: usize>(&self, path: &str) -> LocatedResult<SimplexMesh<D>>
    where
        Dim<D>: Spatial<D>,
    {
        if self.size.len() != D {
            return Err(at(
                format!("{path}.size"),
                format!("has {} components, a {D}D scene needs {D}", self.size.len()),
            ));
        }
        if self.cells.len() != D {
            return Err(at(
                format!("{path}.cells"),
                format!(
                    "has {} components, a {D}D scene needs {D}",
                    self.cells.len()
                ),
            ));
        }
        if let Some((k, s)) = self
            .size
            .iter()
            .enumerate()
            .find(|(_, s)| !(s.is_finite() && **s > 0.0))
        {
            return Err(at(
                format!("{path}.size[{k}]"),
                format!("size {s} must be positive"),
            ));
        }
        if let Some(k) = self.cells.iter().position(|&c| c == 0) {
            return Err(at(format!("{path}.cells[{k}]"), "needs at least one cell"));
        }
        structured_grid(&GridSpec {
            origin: Vector::<D>::zeros(),
            size: Vector::<D>::from_column_slice(&self.size),
            cells: std::array::from_fn(|k| self.cells[k]),
        })
        .map_err(|e| engine_at(path, e))
    }
}

impl InlineMesh {
    /// A `.json` file in the inline format.
    fn read<const D: usize>(full: &Path, path: &str) -> LocatedResult<SimplexMesh<D>>
    where
        Dim<D>: Spatial<D>,
    {
        // Parsed as it streams: a syntax error stops the reading where it is.
        let file = std::fs::File::open(full)
            .map_err(|e| at(path, format!("cannot read '{}': {e}", full.display())))?;
        let mut de = serde_json::Deserializer::from_reader(std::io::BufReader::new(file));
        let mesh: InlineMesh = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            at(
                path,
                format!("'{}': {}: {}", full.display(), e.path(), e.inner()),
            )
        })?;
        mesh.build::<D>(path).map_err(|e| in_file(full, e))
    }

    fn build<const D: usize>(&self, path: &str) -> LocatedResult<SimplexMesh<D>>
    where
        Dim<D>: Spatial<D>,
    {
        let mut positions = Vec::with_capacity(self.nodes.len());
        for (i, p) in self.nodes.iter().enumerate() {
            if p.len() != D {
                return Err(at(
                    format!("{path}.nodes[{i}]"),
                    format!("has {} components, a {D}D scene needs {D}", p.len()),
                ));
            }
            positions.push(Vector::<D>::from_column_slice(p));
        }
        let mut elements = Vec::with_capacity(self.elements.len() * (D + 1));
        for (e, nodes) in self.elements.iter().enumerate() {
            if nodes.len() != D + 1 {
                return Err(at(
                    format!("{path}.elements[{e}]"),
                    format!("has {} nodes, a {D}D element has {}", nodes.len(), D + 1),
                ));
            }
            elements.extend_from_slice(nodes);
        }
        SimplexMesh::new(positions, elements).map_err(|e| engine_at(path, e))
    }
}
