//! Legacy VTK `.vtk` files, ASCII, `DATASET UNSTRUCTURED_GRID`: both the
//! classic cell list (`CELLS n size` of `count i0 i1 ...`, versions up to
//! 4.2) and the `OFFSETS` / `CONNECTIVITY` arrays of version 5.1. Cells are
//! kept as in `.vtu` (tetra, or triangles without tetra). Reading stops
//! after `CELL_TYPES`: point and cell data are not needed for a mesh.

use std::io::{self, Write};

use super::text::{clip, error_at, Source, Text};
use super::volume_mesh::{Orientation, ParsedMesh, VolumeMesh};
use super::vtu::{add_vtk_cell, check_unsupported_2d};
use crate::error::Result;

/// Reads a legacy ASCII `.vtk` unstructured grid.
pub fn read_vtk(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_vtk_from(Source::bytes(bytes), file)
}

pub(crate) fn read_vtk_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut t = Text::new(source, file, None);
    // The first three lines are fixed: version, title (free text), format.
    let version = t.raw_line()?.map_or("", |(l, _)| l).trim();
    if !version.starts_with("# vtk DataFile Version") {
        return Err(error_at(
            file,
            1,
            format!(
                "expected '# vtk DataFile Version x.y', found '{}'",
                clip(version)
            ),
        ));
    }
    t.raw_line()?
        .ok_or_else(|| error_at(file, 2, "unexpected end of file, expected the title line"))?;
    let format = t
        .raw_line()?
        .ok_or_else(|| error_at(file, 3, "unexpected end of file, expected ASCII"))?
        .0
        .trim();
    if format != "ASCII" {
        return Err(error_at(
            file,
            3,
            format!(
                "expected ASCII, found '{}': binary .vtk is not supported",
                clip(format)
            ),
        ));
    }
    t.keyword("DATASET")?;
    let (kind, line) = t.next("a dataset type")?;
    if kind != "UNSTRUCTURED_GRID" {
        return Err(error_at(
            file,
            line,
            format!("expected UNSTRUCTURED_GRID, found '{}'", clip(kind)),
        ));
    }
    t.keyword("POINTS")?;
    let n = t.count("number of points", 3)?;
    t.next("the point data type")?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        points.push([t.f64("point x")?, t.f64("point y")?, t.f64("point z")?]);
    }
    let line = t.keyword("CELLS")?;
    let first = t.usize("number of cells (or offsets)")?;
    let second = t.count("cell list size (or connectivity size)", 1)?;
    let cells: Vec<(Vec<u32>, usize)> = if t.peek() == Some("OFFSETS") {
        // Version 5.1: `first` offsets (cells + 1) and `second` indices.
        t.keyword("OFFSETS")?;
        t.next("the offsets data type")?;
        if first == 0 || first > second + 1 {
            return Err(t.error(
                line,
                format!("expected cells + 1 offsets, found {first} for {second} indices"),
            ));
        }
        let mut offsets = Vec::with_capacity(first);
        for _ in 0..first {
            let line = t.line_number();
            offsets.push((t.usize("cell offset")?, line));
        }
        t.keyword("CONNECTIVITY")?;
        t.next("the connectivity data type")?;
        let mut connectivity = Vec::with_capacity(second);
        for _ in 0..second {
            let line = t.line_number();
            connectivity.push((index(&mut t, n)?, line));
        }
        let mut cells = Vec::with_capacity(first - 1);
        for w in offsets.windows(2) {
            let ((a, _), (b, line)) = (w[0], w[1]);
            if a > b || b > second {
                return Err(t.error(
                    line,
                    format!("offset {b} out of order or past the {second} connectivity entries"),
                ));
            }
            cells.push((connectivity[a..b].iter().map(|c| c.0).collect(), line));
        }
        cells
    } else {
        if first > second {
            return Err(t.error(
                line,
                format!(
                    "a list of {first} cells needs at least {first} entries, found size {second}"
                ),
            ));
        }
        let mut cells = Vec::with_capacity(first);
        let mut used = 0;
        for _ in 0..first {
            let line = t.line_number();
            let k = t.usize("number of points in the cell")?;
            used += k + 1;
            if used > second {
                return Err(t.error(
                    line,
                    format!("cells use more than the declared list size {second}"),
                ));
            }
            let nodes = (0..k)
                .map(|_| index(&mut t, n))
                .collect::<Result<Vec<_>>>()?;
            cells.push((nodes, line));
        }
        cells
    };
    t.keyword("CELL_TYPES")?;
    let line = t.line_number();
    let count = t.usize("number of cell types")?;
    if count != cells.len() {
        return Err(t.error(
            line,
            format!(
                "expected {} cell types (one per cell), found {count}",
                cells.len()
            ),
        ));
    }
    let mut mesh = ParsedMesh {
        points,
        ..Default::default()
    };
    let mut unsupported_2d = None;
    for (nodes, line) in &cells {
        let cell_type = t.usize("cell type")?;
        add_vtk_cell(
            &mut mesh,
            &mut unsupported_2d,
            cell_type,
            nodes,
            file,
            *line,
        )?;
    }
    check_unsupported_2d(&mesh, unsupported_2d, file)?;
    mesh.into_volume_mesh(file, Orientation::Positive)
}

fn index(t: &mut Text, points: usize) -> Result<u32> {
    let line = t.line_number();
    let v = t.usize("point index")?;
    if v >= points {
        return Err(t.error(
            line,
            format!("point index {v} out of range (the file has {points} points, numbered from 0)"),
        ));
    }
    Ok(v as u32)
}

/// Writes a legacy ASCII `.vtk` unstructured grid (version 3.0 cell list,
/// readable by every VTK since 3).
pub fn write_vtk(w: &mut impl Write, mesh: &VolumeMesh) -> io::Result<()> {
    let k = mesh.dimension + 1;
    let e = mesh.element_count();
    writeln!(
        w,
        "# vtk DataFile Version 3.0\nwritten by piola\nASCII\nDATASET UNSTRUCTURED_GRID"
    )?;
    writeln!(w, "POINTS {} double", mesh.points.len())?;
    for p in &mesh.points {
        writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "CELLS {e} {}", e * (k + 1))?;
    for c in 0..e {
        write!(w, "{k}")?;
        for v in mesh.simplex(c) {
            write!(w, " {v}")?;
        }
        writeln!(w)?;
    }
    writeln!(w, "CELL_TYPES {e}")?;
    let cell_type = if mesh.dimension == 3 { 10 } else { 5 };
    for _ in 0..e {
        writeln!(w, "{cell_type}")?;
    }
    Ok(())
}
