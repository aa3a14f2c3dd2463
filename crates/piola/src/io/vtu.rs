//! VTK XML unstructured grids (`.vtu`) as volume meshes: a reader for
//! ASCII data arrays, and the writer of [`super::vtk::write_vtu`] without
//! fields. Integer point and cell data arrays of one component become
//! named sets, one per array and nonzero value: `NAME V` of the points,
//! `NAME KIND V` of the cells (KIND: vertices, lines, triangles or
//! tetrahedra). Also the VTK cell-type table shared with the legacy `.vtk`
//! reader.

use std::io::{self, Write};

use super::text::{clip, error_at, parse_finite, parse_usize, Source};
use super::volume_mesh::{Orientation, ParsedMesh, VolumeMesh};
use super::vtk::write_vtu;
use super::xml::{Item, Scanner};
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

/// The data array being read.
#[derive(Clone, Copy, PartialEq)]
enum Array {
    None,
    Points,
    Connectivity,
    Offsets,
    Types,
    /// An integer point or cell array: its index in `labels`.
    Labels(usize),
}

/// VTK's integer types: their arrays of one component label points or
/// cells, and become named sets.
const INTEGER_TYPES: [&str; 8] = [
    "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64",
];

/// An integer data array: point (false) or cell (true) data, its name, the
/// line of its tag and its values.
struct Labels {
    cells: bool,
    name: String,
    line: usize,
    values: Vec<i64>,
}

/// Reads a `.vtu` file with ASCII data arrays.
pub fn read_vtu(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_vtu_from(Source::bytes(bytes), file)
}

/// Reads a `.vtu` file as it streams, each number parsed and checked when
/// it is read.
pub(crate) fn read_vtu_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut xml = Scanner::new(source.into_parts().0, file);
    let err = |line: usize, m: String| PiolaError::InvalidInput(format!("{file}:{line}: {m}"));
    let mut root = false;
    // Whether the last tag read closes the root: a truncated file loses it first.
    let mut closed = false;
    let mut section = String::new();
    let mut array = Array::None;
    let mut pieces = 0;
    let (mut n_points, mut n_cells) = (0, 0);
    let mut points = Vec::new();
    let mut points_line = None;
    let mut coords = Vec::with_capacity(3);
    let (mut connectivity, mut connectivity_seen): (Vec<u32>, _) = (Vec::new(), false);
    let (mut offsets, mut offsets_line) = (Vec::new(), None);
    let (mut types, mut types_line) = (Vec::new(), None);
    let mut labels: Vec<Labels> = Vec::new();
    let mut last_line = 1;
    while let Some(item) = xml.next()? {
        let t = match item {
            Item::Token(line) => {
                last_line = line;
                let tok = xml.token();
                match array {
                    Array::None => {}
                    Array::Labels(k) => {
                        let v = tok.parse::<i64>().map_err(|_| {
                            err(
                                line,
                                format!(
                                    "expected an integer in {}, found '{}'",
                                    labels[k].name,
                                    clip(tok)
                                ),
                            )
                        })?;
                        labels[k].values.push(v);
                    }
                    Array::Points => {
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
                            points.push([coords[0], coords[1], coords[2]]);
                            coords.clear();
                        }
                    }
                    _ => {
                        let name = match array {
                            Array::Connectivity => "connectivity",
                            Array::Offsets => "offsets",
                            _ => "types",
                        };
                        let v = parse_usize(tok).ok_or_else(|| {
                            err(
                                line,
                                format!(
                                    "expected a non-negative integer in {name}, found '{}'",
                                    clip(tok)
                                ),
                            )
                        })?;
                        match array {
                            Array::Connectivity if v >= n_points => {
                                return Err(err(line, format!(
                                    "cell connectivity: point index {v} out of range (the grid has {n_points} points, numbered from 0)"
                                )))
                            }
                            Array::Connectivity => connectivity.push(v as u32),
                            Array::Offsets => offsets.push((v, line)),
                            _ => types.push(v),
                        }
                    }
                }
                continue;
            }
            Item::Tag(t) => t,
        };
        last_line = t.line;
        closed = t.closing && t.name == "VTKFile";
        if !root {
            if t.closing {
                continue;
            }
            if t.name != "VTKFile" || t.attribute("type") != Some("UnstructuredGrid") {
                return Err(err(
                    t.line,
                    format!(
                        "expected <VTKFile type=\"UnstructuredGrid\">, found <{}>",
                        clip(&t.name)
                    ),
                ));
            }
            root = true;
            continue;
        }
        if t.closing {
            if t.name == "DataArray" {
                array = Array::None;
            }
            if t.name == section {
                section.clear();
            }
            continue;
        }
        match t.name.as_str() {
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
            "Points" | "Cells" | "PointData" | "CellData" | "FieldData" => section = t.name.clone(),
            "AppendedData" => return Err(err(
                t.line,
                "appended (binary) data is not supported: write the file with ASCII data arrays"
                    .into(),
            )),
            "DataArray"
                if (section == "PointData" || section == "CellData")
                    && t.attribute("type")
                        .is_some_and(|ty| INTEGER_TYPES.contains(&ty))
                    && t.attribute("NumberOfComponents").is_none_or(|c| c == "1")
                    && t.attribute("format") == Some("ascii") =>
            {
                labels.push(Labels {
                    cells: section == "CellData",
                    name: t.attribute("Name").unwrap_or("").to_string(),
                    line: t.line,
                    values: Vec::new(),
                });
                array = Array::Labels(labels.len() - 1);
            }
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
                    array = Array::Points;
                    points_line = Some(t.line);
                } else {
                    array = match t.attribute("Name").unwrap_or("") {
                        "connectivity" => {
                            connectivity_seen = true;
                            Array::Connectivity
                        }
                        "offsets" => {
                            offsets_line = Some(t.line);
                            Array::Offsets
                        }
                        "types" => {
                            types_line = Some(t.line);
                            Array::Types
                        }
                        _ => Array::None,
                    };
                }
            }
            _ => {}
        }
    }
    if !root {
        return Err(err(1, "expected a <VTKFile> element, found no XML".into()));
    }
    if !closed {
        return Err(err(
            xml.line(),
            "unexpected end of file, expected </VTKFile>".into(),
        ));
    }
    let points_line = points_line.ok_or_else(|| err(last_line, "no <Points> data array".into()))?;
    if !coords.is_empty() {
        return Err(err(
            points_line,
            format!(
                "{} point coordinates: not a multiple of 3",
                3 * points.len() + coords.len()
            ),
        ));
    }
    if points.len() != n_points {
        return Err(err(
            points_line,
            format!(
                "expected {n_points} points (NumberOfPoints), found {}",
                points.len()
            ),
        ));
    }
    let missing = |what: &str| err(last_line, format!("no <Cells> data array named {what}"));
    if !connectivity_seen {
        return Err(missing("connectivity"));
    }
    let offsets_line = offsets_line.ok_or_else(|| missing("offsets"))?;
    let types_line = types_line.ok_or_else(|| missing("types"))?;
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
    for l in &labels {
        let expected = if l.cells { n_cells } else { n_points };
        if l.values.len() != expected {
            return Err(err(
                l.line,
                format!(
                    "{} data '{}': expected {expected} values, found {}",
                    if l.cells { "cell" } else { "point" },
                    l.name,
                    l.values.len()
                ),
            ));
        }
    }
    // A set per array and nonzero value, numbered in order of appearance.
    let mut numbers: std::collections::BTreeMap<(usize, usize, i64), i64> = Default::default();
    let mut number = |mesh: &mut ParsedMesh, k: usize, dim: usize, v: i64, line: usize| {
        let next = numbers.len() as i64;
        let n = *numbers.entry((k, dim, v)).or_insert(next);
        // Cell sets say which cells they hold: Gmsh reuses a group number
        // across dimensions.
        let kind = if labels[k].cells {
            [" vertices", " lines", " triangles", " tetrahedra"][dim]
        } else {
            ""
        };
        let name = format!("{}{kind} {v}", labels[k].name)
            .trim_start()
            .to_string();
        mesh.group(dim, n, name, line);
        (dim, n)
    };
    for (k, l) in labels.iter().enumerate().filter(|(_, l)| !l.cells) {
        for (p, &v) in l.values.iter().enumerate().filter(|(_, &v)| v != 0) {
            let key = number(&mut mesh, k, 0, v, l.line);
            mesh.groups
                .get_mut(&key)
                .expect("made")
                .cells
                .push(vec![p as u32]);
        }
    }
    let mut unsupported_2d = None;
    let mut start = 0;
    for (c, (&(offset, line), &cell_type)) in offsets.iter().zip(&types).enumerate() {
        if offset < start || offset > connectivity.len() {
            return Err(err(
                line,
                format!(
                    "cell {c}: offset {offset} out of order or past the {} connectivity entries",
                    connectivity.len()
                ),
            ));
        }
        let (tetrahedra, triangles) = (mesh.tetrahedra.len(), mesh.triangles.len());
        let nodes = &connectivity[start..offset];
        add_vtk_cell(&mut mesh, &mut unsupported_2d, cell_type, nodes, file, line)?;
        let dim = match cell_type {
            10 => 3,
            5 => 2,
            3 => 1,
            1 => 0,
            _ => usize::MAX,
        };
        for (k, l) in labels.iter().enumerate().filter(|(_, l)| l.cells) {
            let v = l.values[c];
            if v == 0 || dim == usize::MAX {
                continue;
            }
            let key = number(&mut mesh, k, dim, v, l.line);
            let group = mesh.groups.get_mut(&key).expect("made");
            match dim {
                3 => group.tetrahedra.push(tetrahedra as u32),
                2 => {
                    group.triangles.push(triangles as u32);
                    group.cells.push(nodes.to_vec());
                }
                _ => group.cells.push(nodes.to_vec()),
            }
        }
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

#[cfg(test)]
mod tests {
    use super::read_vtu_from;
    use crate::io::text::stream::{gigabyte_source, NEAR_THE_START};

    #[test]
    fn an_error_near_the_start_of_a_gigabyte_vtu_is_found_after_reading_its_start() {
        let head = b"<VTKFile type=\"UnstructuredGrid\">\n<UnstructuredGrid>\n\
            <Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">\n<Points>\n\
            <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n0 0 zero ";
        let (source, taken) = gigabyte_source(head, b' ');
        let e = read_vtu_from(source, "big.vtu").unwrap_err().to_string();
        assert!(
            e.contains("big.vtu:6: expected a finite point coordinate, found 'zero'"),
            "{e}"
        );
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
    }
}
