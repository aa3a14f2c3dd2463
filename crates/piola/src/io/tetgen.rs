//! TetGen `.node` + `.ele` meshes (and the 2D `.node` + `.ele` of Shewchuk's
//! Triangle, dimension 2). `#` starts a comment. Point numbering starts at
//! the first index of the `.node` file (0 or 1), as in TetGen. Second-order
//! elements (10 or 6 nodes) are read as their linear corners, which come
//! first. TetGen does not document its corner orientation, so a file whose
//! elements are all negatively oriented is mirrored as a whole; mixed
//! orientations are an error. Markers become named sets: nonzero boundary
//! markers of the `.node` file `node marker M` (nodes), those of the
//! `.face` file (3D) or `.edge` file (2D) beside it `boundary marker M`
//! (boundary facets), and an element's first attribute, TetGen's and
//! Triangle's region number, `region R` when it is an integer.

use std::io::{self, Write};

use super::text::{Source, Text};
use super::volume_mesh::{point_index, Orientation, ParsedMesh, VolumeMesh};
use crate::error::Result;

/// Reads a `.node` and its `.ele` file.
pub fn read_tetgen(node: &[u8], node_file: &str, ele: &[u8], ele_file: &str) -> Result<VolumeMesh> {
    read_tetgen_from(
        Source::bytes(node),
        node_file,
        Source::bytes(ele),
        ele_file,
        |_| Ok(None),
    )
}

/// Reads a `.node`, its `.ele` and the `.face` (3D) or `.edge` (2D) file
/// of boundary facets and their markers that `boundary(dimension)` opens,
/// if any.
pub(crate) fn read_tetgen_from<'b>(
    node: Source<'_>,
    node_file: &str,
    ele: Source<'_>,
    ele_file: &str,
    boundary: impl FnOnce(usize) -> Result<Option<(Source<'b>, String)>>,
) -> Result<VolumeMesh> {
    let mut t = Text::new(node, node_file, Some('#'));
    let line = t.line_number();
    let count = t.count("number of points", 3)?;
    let dimension = t.usize("dimension (2 or 3)")?;
    if dimension != 2 && dimension != 3 {
        return Err(t.error(
            line,
            format!("expected dimension 2 or 3, found {dimension}"),
        ));
    }
    let attributes = t.usize("number of point attributes")?;
    let markers = t.usize("number of boundary markers (0 or 1)")?;
    if markers > 1 {
        return Err(t.error(
            line,
            format!("expected 0 or 1 boundary markers, found {markers}"),
        ));
    }
    let mut points = Vec::with_capacity(count);
    let mut mesh = ParsedMesh::default();
    let mut base = 0;
    for i in 0..count {
        let line = t.line_number();
        let index = t.usize("point index")?;
        if i == 0 {
            if index > 1 {
                return Err(t.error(
                    line,
                    format!("expected the first point index to be 0 or 1, found {index}"),
                ));
            }
            base = index;
        } else if index != base + i {
            return Err(t.error(
                line,
                format!("expected point index {}, found {index}", base + i),
            ));
        }
        let mut p = [0.0; 3];
        for c in p.iter_mut().take(dimension) {
            *c = t.f64("point coordinate")?;
        }
        for _ in 0..attributes {
            t.next("point attribute")?;
        }
        if markers == 1 {
            let marker = t.i64("point boundary marker")?;
            if marker != 0 {
                mesh.group(0, marker, format!("node marker {marker}"), line)
                    .cells
                    .push(vec![i as u32]);
            }
        }
        points.push(p);
    }
    let mut e = Text::new(ele, ele_file, Some('#'));
    let line = e.line_number();
    let elements = e.count("number of elements", 4)?;
    let per = e.usize("nodes per element")?;
    let allowed: &[usize] = if dimension == 3 { &[4, 10] } else { &[3, 6] };
    if !allowed.contains(&per) {
        return Err(e.error(
            line,
            format!(
                "expected {allowed:?} nodes per element for dimension {dimension}, found {per}"
            ),
        ));
    }
    let attributes = e.usize("number of element attributes")?;
    mesh.points = points;
    for index in 0..elements {
        let line = e.line_number();
        e.usize("element index")?;
        let mut nodes = Vec::with_capacity(per);
        for _ in 0..per {
            let raw = e.usize("element node index")?;
            nodes.push(point_index(ele_file, line, raw, base, count)?);
        }
        let mut corners = [0u32; 4];
        corners[..=dimension].copy_from_slice(&nodes[..=dimension]);
        for a in 0..attributes {
            let region = e.f64("element attribute")?;
            if a == 0 && region.fract() == 0.0 && region.abs() < 1e15 {
                let r = region as i64;
                let g = mesh.group(dimension, r, format!("region {r}"), line);
                if dimension == 3 {
                    g.tetrahedra.push(index as u32);
                } else {
                    g.triangles.push(index as u32);
                }
            }
        }
        if dimension == 3 {
            mesh.tetrahedra.push((corners, line));
        } else {
            mesh.triangles
                .push(([corners[0], corners[1], corners[2]], line));
        }
    }
    if let Some((source, file)) = boundary(dimension)? {
        read_boundary_markers(&mut mesh, source, &file, dimension, base, count)?;
    }
    mesh.into_volume_mesh(ele_file, Orientation::Consistent)
}

/// The `.face` (3D) or `.edge` (2D) file: facets with an optional marker.
fn read_boundary_markers(
    mesh: &mut ParsedMesh,
    source: Source<'_>,
    file: &str,
    dimension: usize,
    base: usize,
    points: usize,
) -> Result<()> {
    let mut t = Text::new(source, file, Some('#'));
    let line = t.line_number();
    let count = t.count("number of boundary facets", dimension + 1)?;
    let markers = t.usize("number of boundary markers (0 or 1)")?;
    if markers > 1 {
        return Err(t.error(
            line,
            format!("expected 0 or 1 boundary markers, found {markers}"),
        ));
    }
    for _ in 0..count {
        let line = t.line_number();
        t.usize("facet index")?;
        let mut nodes = Vec::with_capacity(dimension);
        for _ in 0..dimension {
            let raw = t.usize("facet node index")?;
            nodes.push(point_index(file, line, raw, base, points)?);
        }
        if markers == 1 {
            let marker = t.i64("facet boundary marker")?;
            if marker != 0 {
                mesh.group(
                    dimension - 1,
                    marker,
                    format!("boundary marker {marker}"),
                    line,
                )
                .cells
                .push(nodes);
            }
        }
    }
    Ok(())
}

/// Writes the `.node` and `.ele` files of a mesh, numbered from 1.
pub fn write_tetgen(
    node: &mut impl Write,
    ele: &mut impl Write,
    mesh: &VolumeMesh,
) -> io::Result<()> {
    let d = mesh.dimension;
    writeln!(node, "# written by piola\n{} {d} 0 0", mesh.points.len())?;
    for (i, p) in mesh.points.iter().enumerate() {
        write!(node, "{}", i + 1)?;
        for c in &p[..d] {
            write!(node, " {c:e}")?;
        }
        writeln!(node)?;
    }
    writeln!(
        ele,
        "# written by piola\n{} {} 0",
        mesh.element_count(),
        d + 1
    )?;
    for e in 0..mesh.element_count() {
        write!(ele, "{}", e + 1)?;
        for v in mesh.simplex(e) {
            write!(ele, " {}", v + 1)?;
        }
        writeln!(ele)?;
    }
    Ok(())
}
