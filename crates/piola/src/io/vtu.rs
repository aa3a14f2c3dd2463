//! VTK XML unstructured grids (`.vtu`) as volume meshes: a reader for
//! ASCII data arrays, and the writer of [`super::vtk::write_vtu`] without
//! fields. Also the VTK cell-type table shared with the legacy `.vtk`
//! reader.

use std::io::{self, Write};

use super::text::{clip, error_at, parse_finite, parse_usize, utf8};
use super::volume_mesh::{Orientation, ParsedMesh, VolumeMesh};
use super::vtk::write_vtu;
use crate::dim::Vector;
use crate::error::{PiolaError, Result};

/// VTK cell types: (type, nodes (0 = any), dimension, name).
const CELL_TYPES: &[(usize, usize, usize, &str)] = &[
    (1, 1, 0, "vertex"),
    (2, 0, 0, "poly-vertex"),
    (3, 2, 1, "line"),
    (4, 0, 1, "poly-line"),
    (5, 3, 2, "triangle"),
    (6, 0, 2, "triangle strip"),
    (7, 0, 2, "polygon"),
    (8, 4, 2, "pixel"),
    (9, 4, 2, "quad"),
    (10, 4, 3, "tetra"),
    (11, 8, 3, "voxel"),
    (12, 8, 3, "hexahedron"),
    (13, 6, 3, "wedge"),
    (14, 5, 3, "pyramid"),
    (21, 3, 1, "quadratic edge"),
    (22, 6, 2, "quadratic triangle"),
    (23, 8, 2, "quadratic quad"),
    (24, 10, 3, "quadratic tetra"),
    (25, 20, 3, "quadratic hexahedron"),
];

/// Adds one VTK cell to `mesh`: tetrahedra (10) and triangles (5) are kept,
/// points and lines ignored, other 2D cells remembered in `unsupported_2d`
/// (an error only for a mesh without tetrahedra), other 3D cells an error.
pub(crate) fn add_vtk_cell(
    mesh: &mut ParsedMesh,
    unsupported_2d: &mut Option<(usize, String)>,
    cell_type: usize,
    nodes: &[u32],
    file: &str,
    line: usize,
) -> Result<()> {
    let Some(&(_, count, dim, name)) = CELL_TYPES.iter().find(|t| t.0 == cell_type) else {
        return Err(error_at(
            file,
            line,
            format!("cell type {cell_type} is not supported: only tetra (10) and triangle (5)"),
        ));
    };
    if count != 0 && nodes.len() != count {
        return Err(error_at(
            file,
            line,
            format!("a {name} cell has {count} points, found {}", nodes.len()),
        ));
    }
    match (cell_type, dim) {
        (10, _) => mesh
            .tetrahedra
            .push(([nodes[0], nodes[1], nodes[2], nodes[3]], line)),
        (5, _) => mesh.triangles.push(([nodes[0], nodes[1], nodes[2]], line)),
        (_, 3) => {
            return Err(error_at(
                file,
                line,
                format!("{name} cells are not supported: only linear tetra (10)"),
            ))
        }
        (_, 2) => {
            unsupported_2d.get_or_insert((line, name.to_string()));
        }
        _ => {}
    }
    Ok(())
}

/// The error for 2D cells other than triangles in a mesh without tetrahedra.
pub(crate) fn check_unsupported_2d(
    mesh: &ParsedMesh,
    unsupported_2d: Option<(usize, String)>,
    file: &str,
) -> Result<()> {
    match unsupported_2d {
        Some((line, name)) if mesh.tetrahedra.is_empty() => Err(error_at(
            file,
            line,
            format!("{name} cells are not supported: only triangle (5) and tetra (10)"),
        )),
        _ => Ok(()),
    }
}

/// One XML start tag with its attributes and the text that follows it.
struct Tag<'a> {
    name: &'a str,
    attributes: Vec<(&'a str, &'a str)>,
    line: usize,
    /// Text up to the next tag, and the line it starts on.
    body: &'a str,
    body_line: usize,
    closing: bool,
}

impl Tag<'_> {
    fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
    }
}

/// Splits an XML document into its tags; comments, processing
/// instructions and declarations are skipped.
fn tags<'a>(text: &'a str, file: &str) -> Result<Vec<Tag<'a>>> {
    let line_at = |pos: usize| 1 + text[..pos].bytes().filter(|&b| b == b'\n').count();
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(start) = text[pos..].find('<').map(|i| i + pos) {
        let rest = &text[start..];
        let skip_to = |end: &str| {
            rest.find(end)
                .map(|i| start + i + end.len())
                .ok_or_else(|| {
                    error_at(
                        file,
                        line_at(start),
                        format!("unterminated markup, expected '{end}'"),
                    )
                })
        };
        if rest.starts_with("<!--") {
            pos = skip_to("-->")?;
            continue;
        }
        if rest.starts_with("<?") {
            pos = skip_to("?>")?;
            continue;
        }
        if rest.starts_with("<!") {
            pos = skip_to(">")?;
            continue;
        }
        let end = skip_to(">")?;
        let inner = text[start + 1..end - 1].trim_end_matches('/');
        let closing = inner.starts_with('/');
        let inner = inner.trim_start_matches('/');
        let name_end = inner
            .find(|c: char| c.is_whitespace())
            .unwrap_or(inner.len());
        let name = &inner[..name_end];
        if name.is_empty() {
            return Err(error_at(
                file,
                line_at(start),
                "expected a tag name after '<'",
            ));
        }
        let mut attributes = Vec::new();
        let mut a = inner[name_end..].trim_start();
        while !a.is_empty() {
            let bad = || {
                error_at(
                    file,
                    line_at(start),
                    format!(
                        "malformed attribute in <{}>: expected name=\"value\"",
                        clip(name)
                    ),
                )
            };
            let eq = a.find('=').ok_or_else(bad)?;
            let key = a[..eq].trim();
            let after = a[eq + 1..].trim_start();
            let quote = after
                .chars()
                .next()
                .filter(|c| *c == '"' || *c == '\'')
                .ok_or_else(bad)?;
            let close = after[1..].find(quote).ok_or_else(bad)? + 1;
            attributes.push((key, &after[1..close]));
            a = after[close + 1..].trim_start();
        }
        let body_end = text[end..].find('<').map_or(text.len(), |i| i + end);
        out.push(Tag {
            name,
            attributes,
            line: line_at(start),
            body: &text[end..body_end],
            body_line: line_at(end),
            closing,
        });
        pos = end;
    }
    Ok(out)
}

/// The whitespace-separated tokens of a data array, with their lines.
fn tokens(body: &str, first_line: usize) -> impl Iterator<Item = (&str, usize)> {
    body.lines()
        .enumerate()
        .flat_map(move |(i, l)| l.split_whitespace().map(move |t| (t, first_line + i)))
}

/// Reads a `.vtu` file with ASCII data arrays.
pub fn read_vtu(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    let text = utf8(bytes, file)?;
    let tags = tags(text, file)?;
    let err = |line: usize, m: String| PiolaError::InvalidInput(format!("{file}:{line}: {m}"));
    let root = tags
        .iter()
        .find(|t| !t.closing)
        .ok_or_else(|| err(1, "expected a <VTKFile> element, found no XML".into()))?;
    if root.name != "VTKFile" || root.attribute("type") != Some("UnstructuredGrid") {
        return Err(err(
            root.line,
            format!(
                "expected <VTKFile type=\"UnstructuredGrid\">, found <{}>",
                clip(root.name)
            ),
        ));
    }
    // A truncated file loses its closing tag first.
    let last = tags.last().expect("the root tag was found");
    if !(last.closing && last.name == "VTKFile") {
        return Err(err(
            text.lines().count().max(1),
            "unexpected end of file, expected </VTKFile>".into(),
        ));
    }
    let mut section = "";
    let mut pieces = 0;
    let mut points: Option<(Vec<[f64; 3]>, usize)> = None;
    let (mut connectivity, mut offsets, mut types) = (None, None, None);
    let (mut n_points, mut n_cells) = (0, 0);
    for t in &tags {
        if t.closing {
            if t.name == section {
                section = "";
            }
            continue;
        }
        match t.name {
            "Piece" => {
                pieces += 1;
                if pieces > 1 {
                    return Err(err(
                        t.line,
                        "more than one <Piece>: only single-piece grids are supported".into(),
                    ));
                }
                let count = |key: &str| {
                    t.attribute(key)
                        .and_then(parse_usize)
                        .ok_or_else(|| err(t.line, format!("expected <Piece {key}=\"N\">")))
                };
                n_points = count("NumberOfPoints")?;
                n_cells = count("NumberOfCells")?;
            }
            "Points" | "Cells" | "PointData" | "CellData" | "FieldData" => section = t.name,
            "AppendedData" => return Err(err(
                t.line,
                "appended (binary) data is not supported: write the file with ASCII data arrays"
                    .into(),
            )),
            "DataArray" if section == "Points" || section == "Cells" => {
                if t.attribute("format") != Some("ascii") {
                    return Err(err(
                        t.line,
                        format!(
                            "DataArray format=\"{}\" is not supported: expected format=\"ascii\"",
                            clip(t.attribute("format").unwrap_or(""))
                        ),
                    ));
                }
                if section == "Points" {
                    if t.attribute("NumberOfComponents") != Some("3") {
                        return Err(err(
                            t.line,
                            "expected points with NumberOfComponents=\"3\"".into(),
                        ));
                    }
                    let mut p = Vec::new();
                    let mut coords = Vec::new();
                    for (tok, line) in tokens(t.body, t.body_line) {
                        coords.push(parse_finite(tok).ok_or_else(|| {
                            err(
                                line,
                                format!(
                                    "expected a finite point coordinate, found '{}'",
                                    clip(tok)
                                ),
                            )
                        })?);
                        if coords.len() == 3 {
                            p.push([coords[0], coords[1], coords[2]]);
                            coords.clear();
                        }
                    }
                    points = Some((p, t.line));
                } else {
                    let name = t.attribute("Name").unwrap_or("");
                    let values: Vec<(usize, usize)> = tokens(t.body, t.body_line)
                        .map(|(tok, line)| {
                            parse_usize(tok).map(|v| (v, line)).ok_or_else(|| {
                                err(
                                    line,
                                    format!(
                                        "expected a non-negative integer in {name}, found '{}'",
                                        clip(tok)
                                    ),
                                )
                            })
                        })
                        .collect::<Result<_>>()?;
                    match name {
                        "connectivity" => connectivity = Some(values),
                        "offsets" => offsets = Some((values, t.line)),
                        "types" => types = Some((values, t.line)),
                        _ => {}
                    }
                }
            }
            _ => {}
        }
    }
    let end = text.lines().count().max(1);
    let (points, points_line) = points.ok_or_else(|| err(end, "no <Points> data array".into()))?;
    if points.len() != n_points {
        return Err(err(
            points_line,
            format!(
                "expected {n_points} points (NumberOfPoints), found {}",
                points.len()
            ),
        ));
    }
    let missing = |what: &str| err(end, format!("no <Cells> data array named {what}"));
    let connectivity = connectivity.ok_or_else(|| missing("connectivity"))?;
    let (offsets, offsets_line) = offsets.ok_or_else(|| missing("offsets"))?;
    let (types, types_line) = types.ok_or_else(|| missing("types"))?;
    if offsets.len() != n_cells || types.len() != n_cells {
        return Err(err(
            offsets_line.min(types_line),
            format!(
                "expected {n_cells} offsets and types (NumberOfCells), found {} and {}",
                offsets.len(),
                types.len()
            ),
        ));
    }
    let mut mesh = ParsedMesh {
        points,
        ..Default::default()
    };
    let mut unsupported_2d = None;
    let mut start = 0;
    for (c, (&(offset, line), &(cell_type, _))) in offsets.iter().zip(&types).enumerate() {
        if offset < start || offset > connectivity.len() {
            return Err(err(
                line,
                format!(
                    "cell {c}: offset {offset} out of order or past the {} connectivity entries",
                    connectivity.len()
                ),
            ));
        }
        let mut nodes = Vec::with_capacity(offset - start);
        for &(v, vline) in &connectivity[start..offset] {
            if v >= n_points {
                return Err(err(vline, format!("cell {c}: point index {v} out of range (the grid has {n_points} points, numbered from 0)")));
            }
            nodes.push(v as u32);
        }
        add_vtk_cell(
            &mut mesh,
            &mut unsupported_2d,
            cell_type,
            &nodes,
            file,
            line,
        )?;
        start = offset;
    }
    check_unsupported_2d(&mesh, unsupported_2d, file)?;
    mesh.into_volume_mesh(file, Orientation::Positive)
}

/// Writes a volume mesh as a `.vtu` file (no point or cell data).
pub fn write_vtu_mesh(w: &mut impl Write, mesh: &VolumeMesh) -> io::Result<()> {
    if mesh.dimension == 3 {
        let p: Vec<Vector<3>> = mesh.points.iter().map(|p| Vector::<3>::from(*p)).collect();
        write_vtu(w, &p, &mesh.simplices, &[], &[])
    } else {
        let p: Vec<Vector<2>> = mesh
            .points
            .iter()
            .map(|p| Vector::<2>::new(p[0], p[1]))
            .collect();
        write_vtu(w, &p, &mesh.simplices, &[], &[])
    }
}
