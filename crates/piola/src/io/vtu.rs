//! VTK XML unstructured grids (`.vtu`) as volume meshes: a reader of
//! ASCII, binary (base64) and appended (raw or base64) data arrays, zlib
//! compressed or not ([`super::vtk_data`]), and the writer of
//! [`super::vtk::write_vtu`] without fields. Integer point and cell data arrays of one component become
//! named sets, one per array and nonzero value: `NAME V` of the points,
//! `NAME KIND V` of the cells (KIND: vertices, lines, triangles or
//! tetrahedra). Also the VTK cell-type table shared with the legacy `.vtk`
//! reader.

use std::io::{self, Write};

use super::text::{clip, error_at, parse_finite, parse_usize, Source};
use super::volume_mesh::{Orientation, ParsedMesh, VolumeMesh};
use super::vtk::{write_vtu, VtuEncoding};
use super::vtk_data::{base64_pieces, Layout, Scalar};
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

/// An integer data array: point (false) or cell (true) data, its name, the
/// line of its tag and its values.
struct Labels {
    cells: bool,
    name: String,
    line: usize,
    values: Vec<i64>,
}

/// An appended array waiting for `<AppendedData>`: its target, type, offset
/// and the line of its tag.
struct Pending {
    array: Array,
    scalar: Scalar,
    offset: usize,
    line: usize,
}

/// The arrays of the grid, filled value by value from ASCII tokens or
/// decoded binary data.
#[derive(Default)]
struct Grid {
    n_points: usize,
    points: Vec<[f64; 3]>,
    coords: Vec<f64>,
    connectivity: Vec<u32>,
    offsets: Vec<(usize, usize)>,
    types: Vec<usize>,
    labels: Vec<Labels>,
}

impl Grid {
    fn name(&self, array: Array) -> &str {
        match array {
            Array::Points => "points",
            Array::Connectivity => "connectivity",
            Array::Offsets => "offsets",
            Array::Types => "types",
            Array::Labels(k) => &self.labels[k].name,
            Array::None => "",
        }
    }

    /// A point coordinate, finite.
    fn coordinate(&mut self, v: f64) -> std::result::Result<(), String> {
        if !v.is_finite() {
            return Err(format!("expected a finite point coordinate, found {v}"));
        }
        self.coords.push(v);
        if self.coords.len() == 3 {
            let c = &self.coords;
            self.points.push([c[0], c[1], c[2]]);
            self.coords.clear();
        }
        Ok(())
    }

    /// An integer of a cell or label array, checked against its array.
    fn integer(&mut self, array: Array, v: i64, line: usize) -> std::result::Result<(), String> {
        if let Array::Labels(k) = array {
            self.labels[k].values.push(v);
            return Ok(());
        }
        let Ok(u) = usize::try_from(v) else {
            return Err(format!(
                "expected a non-negative integer in {}, found {v}",
                self.name(array)
            ));
        };
        match array {
            Array::Connectivity if u >= self.n_points => {
                return Err(format!(
                    "cell connectivity: point index {u} out of range (the grid has {} points, numbered from 0)",
                    self.n_points
                ))
            }
            Array::Connectivity => self.connectivity.push(u as u32),
            Array::Offsets => self.offsets.push((u, line)),
            _ => self.types.push(u),
        }
        Ok(())
    }

    /// An ASCII token of `array`.
    fn token(&mut self, array: Array, tok: &str, line: usize) -> std::result::Result<(), String> {
        match array {
            Array::None => Ok(()),
            Array::Points => match parse_finite(tok) {
                Some(v) => self.coordinate(v),
                None => Err(format!(
                    "expected a finite point coordinate, found '{}'",
                    clip(tok)
                )),
            },
            _ => match tok.parse::<i64>() {
                Ok(v) => self.integer(array, v, line),
                Err(_) => Err(format!(
                    "expected {} in {}, found '{}'",
                    match array {
                        Array::Labels(_) => "an integer",
                        _ => "a non-negative integer",
                    },
                    self.name(array),
                    clip(tok)
                )),
            },
        }
    }

    /// The values of a binary array, `bytes` being its header and data.
    fn binary(
        &mut self,
        array: Array,
        scalar: Scalar,
        layout: Layout,
        bytes: &[u8],
        line: usize,
    ) -> std::result::Result<(), String> {
        let name = self.name(array).to_string();
        let (data, _) = layout.unpack(bytes).map_err(|e| format!("{name}: {e}"))?;
        if data.len() % scalar.bytes() != 0 {
            return Err(format!(
                "{name}: {} bytes of data, not a whole number of {scalar:?} values",
                data.len()
            ));
        }
        if array == Array::Points {
            return layout
                .floats(scalar, &data)
                .into_iter()
                .try_for_each(|v| self.coordinate(v));
        }
        if !scalar.is_integer() {
            return Err(format!(
                "{name}: expected an integer type, found {scalar:?}"
            ));
        }
        layout
            .integers(scalar, &data)
            .ok_or_else(|| format!("{name}: a value does not fit a 64-bit integer"))?
            .into_iter()
            .try_for_each(|v| self.integer(array, v, line))
    }
}

/// Reads a `.vtu` file.
pub fn read_vtu(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_vtu_from(Source::bytes(bytes), file)
}

/// Reads a `.vtu` file as it streams: ASCII numbers parsed and checked when
/// they are read, each binary array decoded whole, appended data at the end.
pub(crate) fn read_vtu_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut xml = Scanner::new(source.into_parts().0, file);
    let err = |line: usize, m: String| PiolaError::InvalidInput(format!("{file}:{line}: {m}"));
    let mut root = false;
    // Whether the last tag read closes the root: a truncated file loses it first.
    let mut closed = false;
    let mut layout: std::result::Result<Layout, String> = Err(String::new());
    let mut section = String::new();
    let mut array = Array::None;
    let mut pieces = 0;
    let mut n_cells = 0;
    let mut grid = Grid::default();
    let mut points_line = None;
    let mut connectivity_seen = false;
    let (mut offsets_line, mut types_line) = (None, None);
    let mut pending: Vec<Pending> = Vec::new();
    let mut last_line = 1;
    while let Some(item) = xml.next()? {
        let t = match item {
            Item::Token(line) => {
                last_line = line;
                let tok = xml.token().to_string();
                grid.token(array, &tok, line).map_err(|m| err(line, m))?;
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
            layout = Layout::of(|k| t.attribute(k).map(str::to_string));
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
        let target = match t.name.as_str() {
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
                grid.n_points = count("NumberOfPoints")?;
                n_cells = count("NumberOfCells")?;
                continue;
            }
            "Points" | "Cells" | "PointData" | "CellData" | "FieldData" => {
                section = t.name.clone();
                continue;
            }
            "AppendedData" => {
                let data = xml.rest()?;
                closed = data.trim_ascii_end().ends_with(b"</VTKFile>");
                let layout = layout.clone().map_err(|m| err(t.line, m))?;
                let base64 = match t.attribute("encoding") {
                    Some("raw") => false,
                    Some("base64") => true,
                    other => {
                        return Err(err(
                            t.line,
                            format!(
                                "<AppendedData encoding=\"{}\">: expected raw or base64",
                                clip(other.unwrap_or(""))
                            ),
                        ))
                    }
                };
                appended(&mut grid, &pending, layout, base64, &data, t.line)
                    .map_err(|(line, m)| err(line, m))?;
                pending.clear();
                break;
            }
            "DataArray" => match section.as_str() {
                "PointData" | "CellData" => {
                    let integer = t
                        .attribute("type")
                        .and_then(Scalar::parse)
                        .is_some_and(Scalar::is_integer);
                    if !integer || t.attribute("NumberOfComponents").is_some_and(|c| c != "1") {
                        continue;
                    }
                    grid.labels.push(Labels {
                        cells: section == "CellData",
                        name: t.attribute("Name").unwrap_or("").to_string(),
                        line: t.line,
                        values: Vec::new(),
                    });
                    Array::Labels(grid.labels.len() - 1)
                }
                "Points" => {
                    if t.attribute("NumberOfComponents") != Some("3") {
                        return Err(err(
                            t.line,
                            "expected points with NumberOfComponents=\"3\"".into(),
                        ));
                    }
                    points_line = Some(t.line);
                    Array::Points
                }
                "Cells" => match t.attribute("Name").unwrap_or("") {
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
                    _ => continue,
                },
                _ => continue,
            },
            _ => continue,
        };
        let ty = t.attribute("type").unwrap_or("");
        let scalar = Scalar::parse(ty).ok_or_else(|| {
            err(
                t.line,
                format!("DataArray type=\"{}\" is not a VTK scalar type", clip(ty)),
            )
        })?;
        match t.attribute("format") {
            Some("ascii") => array = target,
            Some("binary") => {
                let layout = layout.clone().map_err(|m| err(t.line, m))?;
                let text = xml.text_block()?;
                let bytes = base64_pieces(&text).map_err(|m| err(t.line, m))?;
                grid.binary(target, scalar, layout, &bytes, t.line)
                    .map_err(|m| err(t.line, m))?;
            }
            Some("appended") => {
                let offset = t.attribute("offset").and_then(parse_usize).ok_or_else(|| {
                    err(t.line, "an appended DataArray needs offset=\"N\"".into())
                })?;
                pending.push(Pending {
                    array: target,
                    scalar,
                    offset,
                    line: t.line,
                });
            }
            other => {
                return Err(err(
                    t.line,
                    format!(
                    "DataArray format=\"{}\" is not supported: expected ascii, binary or appended",
                    clip(other.unwrap_or(""))
                ),
                ))
            }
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
    if let Some(p) = pending.first() {
        return Err(err(
            p.line,
            "an appended DataArray, but no <AppendedData> in the file".into(),
        ));
    }
    let Grid {
        n_points,
        points,
        coords,
        connectivity,
        offsets,
        types,
        labels,
    } = grid;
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

/// Decodes the pending arrays from the bytes after `<AppendedData>` (on
/// `line`): raw bytes or base64 text after the `_` that starts them, each
/// array at its offset (base64: up to the next array's offset).
fn appended(
    grid: &mut Grid,
    pending: &[Pending],
    layout: Layout,
    base64: bool,
    data: &[u8],
    line: usize,
) -> std::result::Result<(), (usize, String)> {
    let start = data.iter().position(|&b| b == b'_').ok_or((
        line,
        "<AppendedData> without the '_' that starts its data".to_string(),
    ))?;
    let body = &data[start + 1..];
    let end = match base64 {
        true => body
            .windows(15)
            .position(|w| w == b"</AppendedData>")
            .unwrap_or(body.len()),
        false => body.len(),
    };
    for p in pending {
        let past = || {
            (
                p.line,
                format!("offset {} is past the appended data", p.offset),
            )
        };
        if p.offset > end {
            return Err(past());
        }
        let decoded;
        let bytes = if base64 {
            let next = pending
                .iter()
                .map(|q| q.offset)
                .filter(|&o| o > p.offset && o <= end)
                .min()
                .unwrap_or(end);
            let text: Vec<u8> = body[p.offset..next]
                .iter()
                .copied()
                .filter(|b| !b.is_ascii_whitespace())
                .collect();
            decoded = base64_pieces(&text).map_err(|m| (p.line, m))?;
            &decoded[..]
        } else {
            &body[p.offset..]
        };
        grid.binary(p.array, p.scalar, layout, bytes, p.line)
            .map_err(|m| (p.line, m))?;
    }
    Ok(())
}

/// Writes a volume mesh as a `.vtu` file (no point or cell data).
pub fn write_vtu_mesh(
    w: &mut impl Write,
    mesh: &VolumeMesh,
    encoding: VtuEncoding,
) -> io::Result<()> {
    if mesh.dimension == 3 {
        let p: Vec<Vector<3>> = mesh.points.iter().map(|p| Vector::<3>::from(*p)).collect();
        write_vtu(w, encoding, &p, &mesh.simplices, &[], &[])
    } else {
        let p: Vec<Vector<2>> = mesh
            .points
            .iter()
            .map(|p| Vector::<2>::new(p[0], p[1]))
            .collect();
        write_vtu(w, encoding, &p, &mesh.simplices, &[], &[])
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
