//! VTK XML unstructured grids (`.vtu`) and ParaView collections (`.pvd`).

use std::io::{self, Write};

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
}

/// A D-vector as 3 components, zero-padded in 2D.
pub fn pad3<const D: usize>(v: &Vector<D>) -> [f64; 3] {
    [v[0], v[1], if D == 3 { v[D - 1] } else { 0.0 }]
}

impl Field<'_> {
    fn write(&self, w: &mut impl Write) -> io::Result<()> {
        match self {
            Field::Scalar(name, values) => {
                writeln!(
                    w,
                    r#"<DataArray type="Float64" Name="{name}" format="ascii">"#
                )?;
                for v in *values {
                    write!(w, "{v:e} ")?;
                }
            }
            Field::Index(name, values) => {
                writeln!(
                    w,
                    r#"<DataArray type="Int32" Name="{name}" format="ascii">"#
                )?;
                for v in *values {
                    write!(w, "{v} ")?;
                }
            }
            Field::Vector(name, values) => {
                writeln!(
                    w,
                    r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#
                )?;
                for v in *values {
                    write!(w, "{:e} {:e} {:e} ", v[0], v[1], v[2])?;
                }
            }
            Field::Tensor(name, values) => {
                writeln!(
                    w,
                    r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="9" format="ascii">"#
                )?;
                for t in *values {
                    for c in t {
                        write!(w, "{c:e} ")?;
                    }
                }
            }
        }
        writeln!(w, "\n</DataArray>")
    }
}

/// Writes one simplicial mesh (triangles if D = 2, tetrahedra if D = 3).
pub fn write_vtu<const D: usize>(
    w: &mut impl Write,
    positions: &[Vector<D>],
    elements: &[u32],
    point_data: &[Field],
    cell_data: &[Field],
) -> io::Result<()> {
    let k = D + 1;
    let cells = elements.len() / k;
    let cell_type = if D == 2 { TRIANGLE } else { TETRAHEDRON };
    let offsets: Vec<usize> = (1..=cells).map(|c| c * k).collect();
    write_cells(
        w,
        positions,
        elements,
        &offsets,
        &vec![cell_type; cells],
        point_data,
        cell_data,
    )
}

/// VTK cell type of a triangle.
pub const TRIANGLE: u8 = 5;
/// VTK cell type of a tetrahedron.
pub const TETRAHEDRON: u8 = 10;

/// Writes cells of any types: cell c has the nodes
/// `connectivity[offsets[c - 1]..offsets[c]]` and VTK type `types[c]`.
pub fn write_cells<const D: usize>(
    w: &mut impl Write,
    positions: &[Vector<D>],
    connectivity: &[u32],
    offsets: &[usize],
    types: &[u8],
    point_data: &[Field],
    cell_data: &[Field],
) -> io::Result<()> {
    let cells = offsets.len();
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">"#
    )?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(
        w,
        r#"<Piece NumberOfPoints="{}" NumberOfCells="{cells}">"#,
        positions.len()
    )?;
    writeln!(w, "<Points>")?;
    writeln!(
        w,
        r#"<DataArray type="Float64" NumberOfComponents="3" format="ascii">"#
    )?;
    for p in positions {
        let [x, y, z] = pad3(p);
        write!(w, "{x:e} {y:e} {z:e} ")?;
    }
    writeln!(w, "\n</DataArray>\n</Points>")?;
    writeln!(w, "<Cells>")?;
    writeln!(
        w,
        r#"<DataArray type="Int64" Name="connectivity" format="ascii">"#
    )?;
    for n in connectivity {
        write!(w, "{n} ")?;
    }
    writeln!(w, "\n</DataArray>")?;
    writeln!(
        w,
        r#"<DataArray type="Int64" Name="offsets" format="ascii">"#
    )?;
    for o in offsets {
        write!(w, "{o} ")?;
    }
    writeln!(w, "\n</DataArray>")?;
    writeln!(w, r#"<DataArray type="UInt8" Name="types" format="ascii">"#)?;
    for t in types {
        write!(w, "{t} ")?;
    }
    writeln!(w, "\n</DataArray>\n</Cells>")?;
    writeln!(w, "<PointData>")?;
    for f in point_data {
        f.write(w)?;
    }
    writeln!(w, "</PointData>\n<CellData>")?;
    for f in cell_data {
        f.write(w)?;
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
