//! The mesh that every volume file format reads into and writes from:
//! points and simplices (tetrahedra in 3D, triangles in 2D), with the
//! dimension inferred from the elements a file holds.

use std::collections::BTreeMap;

use crate::deformable::{MeshSet, SimplexMesh};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// How a written mesh file stores its numbers: text, or the format's
/// binary layout (Gmsh `Mesh.Binary = 1`, legacy VTK `BINARY`, VTU zlib).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FileEncoding {
    #[default]
    Ascii,
    Binary,
}

/// Points (z = 0 in 2D) and `dimension + 1` point indices per simplex,
/// every simplex positively oriented and of non-zero measure.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeMesh {
    pub dimension: usize,
    pub points: Vec<[f64; 3]>,
    pub simplices: Vec<u32>,
    /// Named sets (Gmsh physical groups, MEDIT references, TetGen markers
    /// and regions), by name.
    pub sets: Vec<MeshSet>,
}

/// Simplices of measure below this fraction of the bounding-box diagonal
/// to the power D are degenerate (zero volume up to rounding).
const ZERO_MEASURE: f64 = 1e-14;

/// What a reader collected before the mesh is checked: elements with the
/// line each came from (0 where the format has no lines).
#[derive(Default)]
pub(crate) struct ParsedMesh {
    pub points: Vec<[f64; 3]>,
    pub tetrahedra: Vec<([u32; 4], usize)>,
    pub triangles: Vec<([u32; 3], usize)>,
    /// Groups by (dimension, number): their names and entities.
    pub groups: BTreeMap<(usize, i64), ParsedGroup>,
}

/// A group of a file's entities (a Gmsh physical group, a MEDIT reference,
/// a TetGen marker) before the mesh
/// is known: cells by their nodes, and the file's triangles or tetrahedra
/// in it by their index among those read.
#[derive(Default)]
pub(crate) struct ParsedGroup {
    pub name: Option<String>,
    /// The line that named it (0 if none).
    pub line: usize,
    pub cells: Vec<Vec<u32>>,
    pub triangles: Vec<u32>,
    pub tetrahedra: Vec<u32>,
}

/// How a format orders the corners of its simplices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Orientation {
    /// Positive signed volume (Gmsh, VTK, MEDIT, and Piola): a negative
    /// element is an error.
    Positive,
    /// Undocumented (TetGen): a file whose elements are all negative is
    /// mirrored consistently; mixed signs are an error.
    Consistent,
}

impl VolumeMesh {
    pub fn element_count(&self) -> usize {
        self.simplices.len() / (self.dimension + 1)
    }

    pub fn simplex(&self, e: usize) -> &[u32] {
        let k = self.dimension + 1;
        &self.simplices[e * k..(e + 1) * k]
    }

    /// Signed measure of simplex e (volume in 3D, area in 2D).
    pub fn signed_measure(&self, e: usize) -> f64 {
        signed_measure(&self.points, self.simplex(e))
    }

    pub fn from_simplex_mesh<const D: usize>(mesh: &SimplexMesh<D>) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        Self {
            dimension: D,
            points: mesh
                .positions
                .iter()
                .map(|p| [p[0], p[1], if D == 3 { p[D - 1] } else { 0.0 }])
                .collect(),
            simplices: mesh.elements.clone(),
            sets: mesh.sets.clone(),
        }
    }

    /// The mesh as the engine's simplicial mesh of dimension D.
    pub fn to_simplex_mesh<const D: usize>(&self) -> Result<SimplexMesh<D>>
    where
        Dim<D>: Spatial<D>,
    {
        if self.dimension != D {
            return Err(PiolaError::InvalidInput(format!(
                "a {}D mesh cannot be used as a {D}D mesh",
                self.dimension
            )));
        }
        let positions = self
            .points
            .iter()
            .map(|p| Vector::<D>::from_fn(|k, _| p[k]))
            .collect();
        let mut mesh = SimplexMesh::new(positions, self.simplices.clone())?;
        mesh.sets.clone_from(&self.sets);
        Ok(mesh)
    }
}

fn signed_measure(points: &[[f64; 3]], s: &[u32]) -> f64 {
    let p = |i: usize| Vector::<3>::from(points[s[i] as usize]);
    if s.len() == 4 {
        let (a, b, c, d) = (p(0), p(1), p(2), p(3));
        (b - a).cross(&(c - a)).dot(&(d - a)) / 6.0
    } else {
        let (a, b, c) = (p(0), p(1), p(2));
        0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x))
    }
}

impl ParsedMesh {
    /// The group of entities of `dimension` numbered `number`, named
    /// `name` (with the `line` that opened it) when it is new.
    pub(crate) fn group(
        &mut self,
        dimension: usize,
        number: i64,
        name: String,
        line: usize,
    ) -> &mut ParsedGroup {
        self.groups
            .entry((dimension, number))
            .or_insert_with(|| ParsedGroup {
                name: Some(name),
                line,
                ..Default::default()
            })
    }

    /// Picks the highest-dimensional simplices (tetrahedra if there are
    /// any, lower-dimensional elements are boundary markup and ignored),
    /// and checks every element's orientation and measure.
    pub(crate) fn into_volume_mesh(
        mut self,
        file: &str,
        orientation: Orientation,
    ) -> Result<VolumeMesh> {
        let invalid = |line: usize, m: String| {
            Err(PiolaError::InvalidInput(if line > 0 {
                format!("{file}:{line}: {m}")
            } else {
                format!("{file}: {m}")
            }))
        };
        let groups = std::mem::take(&mut self.groups);
        let (dimension, simplices, lines): (usize, Vec<u32>, Vec<usize>) = if !self
            .tetrahedra
            .is_empty()
        {
            (
                3,
                self.tetrahedra.iter().flat_map(|(t, _)| *t).collect(),
                self.tetrahedra.iter().map(|(_, l)| *l).collect(),
            )
        } else if !self.triangles.is_empty() {
            if let Some(p) = self.points.iter().position(|p| p[2] != 0.0) {
                return invalid(
                    0,
                    format!(
                        "triangles only, but point {p} has z = {}: a surface in 3D, not a 2D mesh (the mesher takes surfaces as .obj or .stl)",
                        self.points[p][2]
                    ),
                );
            }
            (
                2,
                self.triangles.iter().flat_map(|(t, _)| *t).collect(),
                self.triangles.iter().map(|(_, l)| *l).collect(),
            )
        } else {
            return invalid(0, "no tetrahedra or triangles: the mesh is empty".into());
        };
        let mut mesh = VolumeMesh {
            dimension,
            points: self.points,
            simplices,
            sets: Vec::new(),
        };
        mesh.sets = mesh_sets(groups, dimension, &mesh.simplices, file)?;
        let k = dimension + 1;
        for (e, &line) in lines.iter().enumerate() {
            let s = mesh.simplex(e);
            for (a, &n) in s.iter().enumerate() {
                if s[..a].contains(&n) {
                    return invalid(line, format!("element {e}: point {n} appears twice"));
                }
            }
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &mesh.points {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let diagonal = (0..3).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt();
        let threshold = ZERO_MEASURE * diagonal.powi(dimension as i32);
        let name = if dimension == 3 { "volume" } else { "area" };
        let measures: Vec<f64> = (0..lines.len()).map(|e| mesh.signed_measure(e)).collect();
        for (e, &m) in measures.iter().enumerate() {
            if m.abs() <= threshold {
                return invalid(
                    lines[e],
                    format!(
                        "element {e}: zero {name} ({m:.3e}): its corners are coplanar or coincide"
                    ),
                );
            }
        }
        let mirrored = orientation == Orientation::Consistent && measures.iter().all(|&m| m < 0.0);
        if mirrored {
            for s in mesh.simplices.chunks_exact_mut(k) {
                s.swap(1, 2);
            }
        } else if let Some(e) = measures.iter().position(|&m| m < 0.0) {
            return invalid(
                lines[e],
                format!(
                    "element {e}: inverted (signed {name} {:.3e}); corners must be ordered so the {name} is positive",
                    measures[e]
                ),
            );
        }
        Ok(mesh)
    }
}

/// The named sets of `groups` in a mesh of `dimension`: every group's
/// nodes; the facets of a group of dimension - 1; the elements of a group of
/// the mesh's dimension. A name given to two groups is an error.
fn mesh_sets(
    groups: BTreeMap<(usize, i64), ParsedGroup>,
    dimension: usize,
    simplices: &[u32],
    file: &str,
) -> Result<Vec<MeshSet>> {
    let mut sets: Vec<MeshSet> = Vec::new();
    let mut first_line: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for ((dim, number), group) in groups {
        let name = group.name.unwrap_or_else(|| number.to_string());
        if let Some((other, line)) = first_line.insert(name.clone(), (dim, group.line)) {
            let at = if line > 0 {
                format!(" (line {line})")
            } else {
                String::new()
            };
            return Err(PiolaError::InvalidInput(format!(
                "{file}: the name '{name}' is given to a group of dimension {other}{at} and one of dimension {dim}; names must be unique"
            )));
        }
        let elements = match dimension {
            3 if dim == 3 => group.tetrahedra,
            2 if dim == 2 => group.triangles,
            _ => Vec::new(),
        };
        let k = dimension + 1;
        let mut nodes: Vec<u32> = group.cells.iter().flatten().copied().collect();
        for &e in &elements {
            let e = e as usize;
            nodes.extend_from_slice(&simplices[e * k..(e + 1) * k]);
        }
        nodes.sort_unstable();
        nodes.dedup();
        let mut facets = Vec::new();
        if dim + 1 == dimension {
            for cell in &group.cells {
                let mut facet = cell.clone();
                facet.sort_unstable();
                facets.extend(facet);
            }
        }
        sets.push(MeshSet {
            name,
            dimension: dim,
            nodes,
            facets,
            elements,
        });
    }
    Ok(sets)
}

/// Looks up a point index read from a file, 0- or 1-based.
pub(crate) fn point_index(
    file: &str,
    line: usize,
    raw: usize,
    base: usize,
    count: usize,
) -> Result<u32> {
    if raw < base || raw - base >= count {
        return Err(super::text::error_at(
            file,
            line,
            format!(
                "point index {raw} out of range (the file has {count} points, numbered from {base})"
            ),
        ));
    }
    Ok((raw - base) as u32)
}
