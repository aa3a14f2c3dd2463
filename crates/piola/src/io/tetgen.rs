//! TetGen `.node` + `.ele` meshes (and the 2D `.node` + `.ele` of Shewchuk's
//! Triangle, dimension 2). `#` starts a comment. Point numbering starts at
//! the first index of the `.node` file (0 or 1), as in TetGen. Second-order
//! elements (10 or 6 nodes) are read as their linear corners, which come
//! first. TetGen does not document its corner orientation, so a file whose
//! elements are all negatively oriented is mirrored as a whole; mixed
//! orientations are an error.

use std::io::{self, Write};

use super::text::{Source, Text};
use super::volume_mesh::{point_index, Orientation, ParsedMesh, VolumeMesh};
use crate::error::Result;

/// Reads a `.node` and its `.ele` file.
pub fn read_tetgen(node: &[u8], node_file: &str, ele: &[u8], ele_file: &str) -> Result<VolumeMesh> {
    read_tetgen_from(Source::bytes(node), node_file, Source::bytes(ele), ele_file)
}

pub(crate) fn read_tetgen_from(
    node: Source<'_>,
    node_file: &str,
    ele: Source<'_>,
    ele_file: &str,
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
        for _ in 0..attributes + markers {
            t.next("point attribute or boundary marker")?;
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
    let mut mesh = ParsedMesh {
        points,
        ..Default::default()
    };
    for _ in 0..elements {
        let line = e.line_number();
        e.usize("element index")?;
        let mut nodes = Vec::with_capacity(per);
        for _ in 0..per {
            let raw = e.usize("element node index")?;
            nodes.push(point_index(ele_file, line, raw, base, count)?);
        }
        let mut corners = [0u32; 4];
        corners[..=dimension].copy_from_slice(&nodes[..=dimension]);
        for _ in 0..attributes {
            e.next("element attribute")?;
        }
        if dimension == 3 {
            mesh.tetrahedra.push((corners, line));
        } else {
            mesh.triangles
                .push(([corners[0], corners[1], corners[2]], line));
        }
    }
    mesh.into_volume_mesh(ele_file, Orientation::Consistent)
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
