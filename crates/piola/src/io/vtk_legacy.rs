//! Legacy VTK `.vtk` files, ASCII or BINARY (big-endian arrays after
//! their header lines), `DATASET UNSTRUCTURED_GRID`: both the
//! classic cell list (`CELLS n size` of `count i0 i1 ...`, versions up to
//! 4.2) and the `OFFSETS` / `CONNECTIVITY` arrays of version 5.1. Cells are
//! kept as in `.vtu` (tetra, or triangles without tetra). Reading stops
//! after `CELL_TYPES`: point and cell data are not needed for a mesh.

use std::io::{self, Write};

use super::text::{clip, error_at, Source, Text};
use super::volume_mesh::{FileEncoding, Orientation, ParsedMesh, VolumeMesh};
use super::vtk_data::{Layout, Scalar};
use super::vtu::{add_vtk_cell, check_unsupported_2d};
use crate::error::{PiolaError, Result};

/// Reads a legacy ASCII or BINARY `.vtk` unstructured grid.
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
    let major_version: u32 = version
        .trim_start_matches("# vtk DataFile Version")
        .trim()
        .split('.')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    t.raw_line()?
        .ok_or_else(|| error_at(file, 2, "unexpected end of file, expected the title line"))?;
    let format = t
        .raw_line()?
        .ok_or_else(|| error_at(file, 3, "unexpected end of file, expected ASCII or BINARY"))?
        .0
        .trim();
    let binary = match format {
        "ASCII" => false,
        "BINARY" => true,
        other => {
            return Err(error_at(
                file,
                3,
                format!("expected ASCII or BINARY, found '{}'", clip(other)),
            ))
        }
    };
    let mut r = Numbers {
        t,
        binary,
        ints: Vec::new(),
        floats: Vec::new(),
        next: 0,
        at: 0,
        size: 0,
    };
    r.t.keyword("DATASET")?;
    let (kind, line) = r.t.next("a dataset type")?;
    if kind != "UNSTRUCTURED_GRID" {
        return Err(error_at(
            file,
            line,
            format!("expected UNSTRUCTURED_GRID, found '{}'", clip(kind)),
        ));
    }
    r.t.keyword("POINTS")?;
    let n = r.t.count("number of points", 3)?;
    r.array(3 * n, "the point data type")?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        points.push([r.f64("point x")?, r.f64("point y")?, r.f64("point z")?]);
    }
    let line = r.t.keyword("CELLS")?;
    let first = r.t.usize("number of cells (or offsets)")?;
    let second = r.t.count("cell list size (or connectivity size)", 1)?;
    // A binary cell list cannot be peeked at: version 5 has the arrays.
    let arrays = match binary {
        false => r.t.peek() == Some("OFFSETS"),
        true => major_version >= 5,
    };
    let cells: Vec<(Vec<u32>, usize)> = if arrays {
        // Version 5.1: `first` offsets (cells + 1) and `second` indices.
        r.t.keyword("OFFSETS")?;
        if first == 0 || first > second + 1 {
            return Err(r.t.error(
                line,
                format!("expected cells + 1 offsets, found {first} for {second} indices"),
            ));
        }
        r.array(first, "the offsets data type")?;
        let mut offsets = Vec::with_capacity(first);
        for _ in 0..first {
            let mark = r.mark();
            offsets.push((r.usize("cell offset")?, mark));
        }
        r.t.keyword("CONNECTIVITY")?;
        r.array(second, "the connectivity data type")?;
        let mut connectivity = Vec::with_capacity(second);
        for _ in 0..second {
            let mark = r.mark();
            connectivity.push((r.index(n)?, mark));
        }
        let mut cells = Vec::with_capacity(first - 1);
        for w in offsets.windows(2) {
            let ((a, _), (b, mark)) = (w[0], w[1]);
            if a > b || b > second {
                return Err(r.fail(
                    mark,
                    format!("offset {b} out of order or past the {second} connectivity entries"),
                ));
            }
            cells.push((connectivity[a..b].iter().map(|c| c.0).collect(), mark));
        }
        cells
    } else {
        if first > second {
            return Err(r.t.error(
                line,
                format!(
                    "a list of {first} cells needs at least {first} entries, found size {second}"
                ),
            ));
        }
        r.implicit_array(second, Scalar::Int32)?;
        let mut cells = Vec::with_capacity(first);
        let mut used = 0;
        for _ in 0..first {
            let mark = r.mark();
            let k = r.usize("number of points in the cell")?;
            used += k + 1;
            if used > second {
                return Err(r.fail(
                    mark,
                    format!("cells use more than the declared list size {second}"),
                ));
            }
            let nodes = (0..k).map(|_| r.index(n)).collect::<Result<Vec<_>>>()?;
            cells.push((nodes, mark));
        }
        if used != second {
            return Err(r.t.error(
                line,
                format!("the {first} cells use {used} list entries, not the declared {second}"),
            ));
        }
        cells
    };
    r.t.keyword("CELL_TYPES")?;
    let line = r.t.line_number();
    let count = r.t.usize("number of cell types")?;
    if count != cells.len() {
        return Err(r.t.error(
            line,
            format!(
                "expected {} cell types (one per cell), found {count}",
                cells.len()
            ),
        ));
    }
    r.implicit_array(count, Scalar::Int32)?;
    let mut mesh = ParsedMesh {
        points,
        ..Default::default()
    };
    let mut unsupported_2d = None;
    for (nodes, mark) in &cells {
        let cell_type = r.usize("cell type")?;
        // Binary cells have no line; into_volume_mesh then names the cell.
        let line = if r.binary { 0 } else { *mark };
        add_vtk_cell(&mut mesh, &mut unsupported_2d, cell_type, nodes, file, line)?;
    }
    check_unsupported_2d(&mesh, unsupported_2d, file)?;
    mesh.into_volume_mesh(file, Orientation::Positive)
}

/// The numbers of a legacy file: text tokens, or in a BINARY file each
/// array's big-endian values, read whole after the line that declares it.
struct Numbers<'a> {
    t: Text<'a>,
    binary: bool,
    /// The current binary array (integers or floats), the index of its next
    /// value, its byte offset and the bytes of one value.
    ints: Vec<i64>,
    floats: Vec<f64>,
    next: usize,
    at: u64,
    size: usize,
}

impl Numbers<'_> {
    /// The type token of an array of `n` values (the rest of its line),
    /// then in binary its data.
    fn array(&mut self, n: usize, what: &str) -> Result<()> {
        let file = self.t.file();
        let (name, line) = self.t.next(what)?;
        if !self.binary {
            // Text numbers describe themselves.
            return Ok(());
        }
        // VTK's legacy type names; 5.1 writes vtktypeint64 for offsets.
        let scalar = match name {
            "vtktypeint64" => Some(Scalar::Int64),
            "vtktypeint32" => Some(Scalar::Int32),
            "vtktypeuint64" => Some(Scalar::UInt64),
            "vtktypeuint32" => Some(Scalar::UInt32),
            other => Scalar::parse(other),
        };
        let Some(scalar) = scalar else {
            return Err(error_at(
                file,
                line,
                format!(
                    "expected {what} (float, double, int, vtktypeint64, ...), found '{}'",
                    clip(name)
                ),
            ));
        };
        self.implicit_array(n, scalar)
    }

    /// In binary, reads the `n` values of `scalar` that follow the line
    /// just read; nothing in ASCII.
    fn implicit_array(&mut self, n: usize, scalar: Scalar) -> Result<()> {
        if !self.binary {
            return Ok(());
        }
        self.at = self.t.offset();
        let bytes = n as u64 * scalar.bytes() as u64;
        if bytes > self.t.unread() {
            return Err(self.t.error_at_byte(
                self.at,
                format!("an array of {n} {scalar:?} values is more than the rest of the file holds (truncated file?)"),
            ));
        }
        let mut data = vec![0u8; bytes as usize];
        self.t
            .read_exact(&mut data, &format!("{n} binary {scalar:?} values"))?;
        let layout = Layout {
            header_u64: false,
            big_endian: true,
            zlib: false,
        };
        self.size = scalar.bytes();
        self.next = 0;
        if scalar.is_integer() {
            self.floats.clear();
            self.ints = layout.integers(scalar, &data).ok_or_else(|| {
                self.t
                    .error_at_byte(self.at, "a value does not fit a 64-bit integer")
            })?;
        } else {
            self.ints.clear();
            self.floats = layout.floats(scalar, &data);
        }
        Ok(())
    }

    /// Where the next number is: its line, or in binary its byte offset.
    fn mark(&mut self) -> usize {
        match self.binary {
            false => self.t.line_number(),
            true => (self.at + (self.next * self.size) as u64) as usize,
        }
    }

    /// An error at a [`Numbers::mark`].
    fn fail(&self, mark: usize, message: impl std::fmt::Display) -> PiolaError {
        match self.binary {
            false => self.t.error(mark, message),
            true => self.t.error_at_byte(mark as u64, message),
        }
    }

    fn f64(&mut self, what: &str) -> Result<f64> {
        if !self.binary {
            return self.t.f64(what);
        }
        let mark = self.mark();
        let v = *self.floats.get(self.next).ok_or_else(|| {
            self.fail(
                mark,
                format!("expected {what} (a float), found an integer array"),
            )
        })?;
        self.next += 1;
        if !v.is_finite() {
            return Err(self.fail(
                mark,
                format!("expected {what} (a finite number), found {v}"),
            ));
        }
        Ok(v)
    }

    fn usize(&mut self, what: &str) -> Result<usize> {
        if !self.binary {
            return self.t.usize(what);
        }
        let mark = self.mark();
        let v = *self.ints.get(self.next).ok_or_else(|| {
            self.fail(
                mark,
                format!("expected {what} (an integer), found a float array"),
            )
        })?;
        self.next += 1;
        usize::try_from(v).map_err(|_| {
            self.fail(
                mark,
                format!("expected {what} (an integer >= 0), found {v}"),
            )
        })
    }

    fn index(&mut self, points: usize) -> Result<u32> {
        let mark = self.mark();
        let v = self.usize("point index")?;
        if v >= points {
            return Err(self.fail(
                mark,
                format!(
                    "point index {v} out of range (the file has {points} points, numbered from 0)"
                ),
            ));
        }
        Ok(v as u32)
    }
}

/// Writes a legacy `.vtk` unstructured grid (version 3.0 cell list,
/// readable by every VTK since 3), in text or `BINARY` (big-endian doubles
/// and int32 cell lists, as VTK writes them).
pub fn write_vtk(w: &mut impl Write, mesh: &VolumeMesh, encoding: FileEncoding) -> io::Result<()> {
    let k = mesh.dimension + 1;
    let e = mesh.element_count();
    let binary = encoding == FileEncoding::Binary;
    let int = |w: &mut dyn Write, v: usize| w.write_all(&(v as i32).to_be_bytes());
    writeln!(
        w,
        "# vtk DataFile Version 3.0\nwritten by piola\n{}\nDATASET UNSTRUCTURED_GRID",
        if binary { "BINARY" } else { "ASCII" }
    )?;
    writeln!(w, "POINTS {} double", mesh.points.len())?;
    for p in &mesh.points {
        match binary {
            true => p.iter().try_for_each(|v| w.write_all(&v.to_be_bytes()))?,
            false => writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?,
        }
    }
    let end = if binary { "\n" } else { "" };
    writeln!(w, "{end}CELLS {e} {}", e * (k + 1))?;
    for c in 0..e {
        match binary {
            true => {
                int(w, k)?;
                mesh.simplex(c)
                    .iter()
                    .try_for_each(|&v| int(w, v as usize))?;
            }
            false => {
                write!(w, "{k}")?;
                for v in mesh.simplex(c) {
                    write!(w, " {v}")?;
                }
                writeln!(w)?;
            }
        }
    }
    writeln!(w, "{end}CELL_TYPES {e}")?;
    let cell_type = if mesh.dimension == 3 { 10 } else { 5 };
    for _ in 0..e {
        match binary {
            true => int(w, cell_type)?,
            false => writeln!(w, "{cell_type}")?,
        }
    }
    if binary {
        writeln!(w)?;
    }
    Ok(())
}
