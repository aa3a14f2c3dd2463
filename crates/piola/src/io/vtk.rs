//! VTK XML unstructured grids (`.vtu`) and ParaView collections (`.pvd`).

use std::io::{self, Write};

use schemars::JsonSchema;
use serde::Deserialize;

use super::vtk_data::{write_compressed, Value};
use crate::dim::Vector;

/// A named per-point or per-cell array with 1, 3 or 9 components.
pub enum Field<'a> {
    Scalar(&'a str, &'a [f64]),
    /// An index per point or cell (written as Int32).
    Index(&'a str, &'a [u32]),
    /// Vectors as 3 components (2D vectors padded with a zero, see [`pad3`]).
    Vector(&'a str, &'a [[f64; 3]]),
    /// 3 x 3 tensors, row by row (2D tensors padded with zeros).
    Tensor(&'a str, &'a [[f64; 9]]),
    /// An array encoded before ([`encode_field`]), written as is.
    Encoded(&'a [u8]),
}

/// `field` as its `<DataArray>` element, for writing into many files.
pub fn encode_field(field: &Field, encoding: VtuEncoding) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    field.write(&mut bytes, encoding)?;
    Ok(bytes)
}

/// A D-vector as 3 components, zero-padded in 2D.
pub fn pad3<const D: usize>(v: &Vector<D>) -> [f64; 3] {
    [v[0], v[1], if D == 3 { v[D - 1] } else { 0.0 }]
}

/// How a `.vtu` file stores its data arrays.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum VtuEncoding {
    /// zlib-compressed binary (base64 in the XML, `vtkZLibDataCompressor`):
    /// exact values, read by ParaView, VTK and meshio.
    #[default]
    Compressed,
    /// Numbers as text (`{:e}`, shortest round-trip form): for reading by eye.
    Ascii,
}

/// Writes one `<DataArray>` with the attributes `attributes` (name,
/// components) and the values `values`.
fn data_array<T: Value>(
    w: &mut impl Write,
    encoding: VtuEncoding,
    attributes: &str,
    values: &[T],
) -> io::Result<()> {
    let format = match encoding {
        VtuEncoding::Compressed => "binary",
        VtuEncoding::Ascii => "ascii",
    };
    writeln!(
        w,
        r#"<DataArray type="{}" {attributes}format="{format}">"#,
        T::TYPE
    )?;
    match encoding {
        VtuEncoding::Ascii => {
            for v in values {
                v.text(w)?;
            }
        }
        VtuEncoding::Compressed => write_compressed(w, values)?,
    }
    writeln!(w, "\n</DataArray>")
}

impl Field<'_> {
    fn write(&self, w: &mut impl Write, encoding: VtuEncoding) -> io::Result<()> {
        match self {
            Field::Scalar(name, values) => {
                data_array(w, encoding, &format!(r#"Name="{name}" "#), values)
            }
            Field::Index(name, values) => data_array(
                w,
                encoding,
                &format!(r#"Name="{name}" "#),
                &values.iter().map(|&v| v as i32).collect::<Vec<_>>(),
            ),
            Field::Vector(name, values) => data_array(
                w,
                encoding,
                &format!(r#"Name="{name}" NumberOfComponents="3" "#),
                values.as_flattened(),
            ),
            Field::Tensor(name, values) => data_array(
                w,
                encoding,
                &format!(r#"Name="{name}" NumberOfComponents="9" "#),
                values.as_flattened(),
            ),
            Field::Encoded(bytes) => w.write_all(bytes),
        }
    }
}

/// Writes one simplicial mesh (triangles if D = 2, tetrahedra if D = 3).
pub fn write_vtu<const D: usize>(
    w: &mut impl Write,
    encoding: VtuEncoding,
    positions: &[Vector<D>],
    elements: &[u32],
    point_data: &[Field],
    cell_data: &[Field],
) -> io::Result<()> {
    let k = D + 1;
    let cells = elements.len() / k;
    let cell_type = if D == 2 { TRIANGLE } else { TETRAHEDRON };
    let offsets: Vec<usize> = (1..=cells).map(|c| c * k).collect();
    let types = vec![cell_type; cells];
    let cell_list = CellList {
        connectivity: elements,
        offsets: &offsets,
        types: &types,
    };
    let points: Vec<[f64; 3]> = positions.iter().map(pad3).collect();
    let cells = EncodedCells::new(encoding, &cell_list)?;
    write_cells(w, encoding, &points, &cells, point_data, cell_data)
}

/// VTK cell type of a triangle.
pub const TRIANGLE: u8 = 5;
/// VTK cell type of a tetrahedron.
pub const TETRAHEDRON: u8 = 10;

/// Cells of any types: cell c has the nodes
/// `connectivity[offsets[c - 1]..offsets[c]]` and VTK type `types[c]`.
pub struct CellList<'a> {
    pub connectivity: &'a [u32],
    pub offsets: &'a [usize],
    pub types: &'a [u8],
}

/// The `<Cells>` arrays of a [`CellList`], encoded once to be written
/// with many sets of points.
pub struct EncodedCells {
    count: usize,
    bytes: Vec<u8>,
}

impl EncodedCells {
    pub fn new(encoding: VtuEncoding, cell_list: &CellList) -> io::Result<Self> {
        let CellList {
            connectivity,
            offsets,
            types,
        } = cell_list;
        let mut bytes = Vec::new();
        let connectivity: Vec<i64> = connectivity.iter().map(|&n| n as i64).collect();
        data_array(
            &mut bytes,
            encoding,
            r#"Name="connectivity" "#,
            &connectivity,
        )?;
        let offsets: Vec<i64> = offsets.iter().map(|&o| o as i64).collect();
        data_array(&mut bytes, encoding, r#"Name="offsets" "#, &offsets)?;
        data_array(&mut bytes, encoding, r#"Name="types" "#, types)?;
        Ok(Self {
            count: cell_list.offsets.len(),
            bytes,
        })
    }

    /// Cells listed.
    pub fn count(&self) -> usize {
        self.count
    }
}

/// Writes `cells` over `points` (3 coordinates each, 2D padded with a zero).
pub fn write_cells(
    w: &mut impl Write,
    encoding: VtuEncoding,
    points: &[[f64; 3]],
    cells: &EncodedCells,
    point_data: &[Field],
    cell_data: &[Field],
) -> io::Result<()> {
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    let compression = match encoding {
        VtuEncoding::Compressed => r#" header_type="UInt64" compressor="vtkZLibDataCompressor""#,
        VtuEncoding::Ascii => "",
    };
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian"{compression}>"#
    )?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(
        w,
        r#"<Piece NumberOfPoints="{}" NumberOfCells="{}">"#,
        points.len(),
        cells.count
    )?;
    writeln!(w, "<Points>")?;
    data_array(
        w,
        encoding,
        r#"NumberOfComponents="3" "#,
        points.as_flattened(),
    )?;
    writeln!(w, "</Points>\n<Cells>")?;
    w.write_all(&cells.bytes)?;
    writeln!(w, "</Cells>\n<PointData>")?;
    for f in point_data {
        f.write(w, encoding)?;
    }
    writeln!(w, "</PointData>\n<CellData>")?;
    for f in cell_data {
        f.write(w, encoding)?;
    }
    writeln!(w, "</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>")
}

/// Writes a ParaView collection pointing at `(time, relative file)` frames.
pub fn write_pvd(w: &mut impl Write, frames: &[(f64, String)]) -> io::Result<()> {
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
    )?;
    writeln!(w, "<Collection>")?;
    for (t, file) in frames {
        writeln!(
            w,
            r#"<DataSet timestep="{t}" group="" part="0" file="{file}"/>"#
        )?;
    }
    writeln!(w, "</Collection>\n</VTKFile>")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vtu_lists_every_point_and_cell() {
        let x = [Vector::<2>::zeros(), Vector::<2>::x(), Vector::<2>::y()];
        let mut out = Vec::new();
        write_vtu(
            &mut out,
            VtuEncoding::Ascii,
            &x,
            &[0, 1, 2],
            &[Field::Vector(
                "velocity",
                &x.iter().map(pad3).collect::<Vec<_>>(),
            )],
            &[Field::Scalar("J", &[1.0])],
        )
        .unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains(r#"NumberOfPoints="3" NumberOfCells="1""#));
        assert!(text.contains("\n5 \n"));
        assert!(text.contains(r#"Name="J""#) && text.contains("1e0"));
    }
}
