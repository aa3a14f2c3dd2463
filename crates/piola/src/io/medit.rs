//! MEDIT `.mesh` files (ASCII, as written by Gmsh, TetGen, mmg): keyword
//! sections `Vertices`, `Tetrahedra`, `Triangles`, ... each with a count
//! and entries ending in a reference number; indices start at 1; `#`
//! starts a comment. Tetrahedra are kept, or the triangles of a 2D mesh
//! without tetrahedra; corners, ridges, required entities, normals and
//! tangents are skipped; other volume elements are an error. Nonzero
//! references become named sets, one per kind of entity and number:
//! `vertices 3` (nodes), `edges 3` (facets of a 2D mesh), `triangles 3`
//! (facets of a 3D mesh, elements of a 2D one), `tetrahedra 3`.

use std::io::{self, Write};

use super::text::{clip, error_at, Source, Text};
use super::volume_mesh::{point_index, Orientation, ParsedMesh, VolumeMesh};
use crate::error::Result;

/// Tokens per entry of a section, given the dimension.
type EntrySize = fn(usize) -> usize;

/// Sections that are skipped, by lower-case keyword.
const SKIPPED: &[(&str, EntrySize)] = &[
    ("corners", |_| 1),
    ("ridges", |_| 1),
    ("requiredvertices", |_| 1),
    ("requirededges", |_| 1),
    ("requiredtriangles", |_| 1),
    ("requiredtetrahedra", |_| 1),
    ("normals", |d| d),
    ("normalatvertices", |_| 2),
    ("tangents", |d| d),
    ("tangentatvertices", |_| 2),
    ("tangentatedges", |_| 3),
];

/// Reads a MEDIT `.mesh` file.
pub fn read_medit(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_medit_from(Source::bytes(bytes), file)
}

pub(crate) fn read_medit_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut t = Text::new(source, file, Some('#'));
    let (kw, line) = t.next("MeshVersionFormatted")?;
    if !kw.eq_ignore_ascii_case("MeshVersionFormatted") {
        return Err(error_at(
            file,
            line,
            format!("expected 'MeshVersionFormatted', found '{}'", clip(kw)),
        ));
    }
    let line = t.line_number();
    let version = t.usize("the format version (1 or 2)")?;
    if !(1..=4).contains(&version) {
        return Err(t.error(
            line,
            format!("expected format version 1 to 4, found {version}"),
        ));
    }
    let mut dimension = 0;
    let mut mesh = ParsedMesh::default();
    let mut vertices_seen = false;
    let mut quads_line = None;
    loop {
        let (kw, line) = t.next("a section keyword or End")?;
        let kw = kw.to_string();
        let key = kw.to_ascii_lowercase();
        if key == "end" {
            break;
        }
        if key == "dimension" {
            let line = t.line_number();
            dimension = t.usize("the dimension (2 or 3)")?;
            if dimension != 2 && dimension != 3 {
                return Err(t.error(
                    line,
                    format!("expected dimension 2 or 3, found {dimension}"),
                ));
            }
            continue;
        }
        if dimension == 0 {
            return Err(t.error(line, format!("expected 'Dimension' before '{}'", clip(&kw))));
        }
        match key.as_str() {
            "vertices" => {
                let n = t.count("number of vertices", dimension + 1)?;
                vertices_seen = true;
                mesh.points.reserve(n);
                for v in 0..n {
                    let mut p = [0.0; 3];
                    for c in p.iter_mut().take(dimension) {
                        *c = t.f64("vertex coordinate")?;
                    }
                    let reference = t.i64("vertex reference")?;
                    if reference != 0 {
                        mesh.group(0, reference, format!("vertices {reference}"), line)
                            .cells
                            .push(vec![v as u32]);
                    }
                    mesh.points.push(p);
                }
            }
            "tetrahedra" | "triangles" | "edges" => {
                if !vertices_seen {
                    return Err(t.error(line, format!("{kw} before Vertices")));
                }
                let corners = match key.as_str() {
                    "tetrahedra" => 4,
                    "triangles" => 3,
                    _ => 2,
                };
                let n = t.count("number of elements", corners + 1)?;
                for _ in 0..n {
                    let line = t.line_number();
                    let mut c = [0u32; 4];
                    for slot in c.iter_mut().take(corners) {
                        let raw = t.usize("element vertex index")?;
                        *slot = point_index(file, line, raw, 1, mesh.points.len())?;
                    }
                    let reference = t.i64("element reference")?;
                    // A group holds an entity as its nodes (facets, nodes)
                    // and, for simplices, by its index among those read.
                    let (index, cell) = match corners {
                        4 => (mesh.tetrahedra.len(), c.to_vec()),
                        3 => (mesh.triangles.len(), c[..3].to_vec()),
                        _ => (0, c[..2].to_vec()),
                    };
                    if reference != 0 {
                        let g =
                            mesh.group(corners - 1, reference, format!("{key} {reference}"), line);
                        match corners {
                            4 => g.tetrahedra.push(index as u32),
                            3 => g.triangles.push(index as u32),
                            _ => {}
                        }
                        if corners < 4 {
                            g.cells.push(cell);
                        }
                    }
                    match corners {
                        4 => mesh.tetrahedra.push((c, line)),
                        3 => mesh.triangles.push(([c[0], c[1], c[2]], line)),
                        _ => {}
                    }
                }
            }
            "quadrilaterals" => {
                let n = t.count("number of quadrilaterals", 5)?;
                if n > 0 {
                    quads_line.get_or_insert(line);
                }
                for _ in 0..n * 5 {
                    t.next("quadrilateral entry")?;
                }
            }
            "hexahedra" | "prisms" | "pyramids" => {
                let n = t.usize("number of elements")?;
                if n > 0 {
                    return Err(t.error(
                        line,
                        format!("{kw} are not supported: only tetrahedra and triangles"),
                    ));
                }
            }
            other => {
                let Some((_, per)) = SKIPPED.iter().find(|(k, _)| *k == other) else {
                    return Err(t.error(line, format!("expected a MEDIT section keyword (Vertices, Tetrahedra, Triangles, ..., End), found '{}'", clip(&kw))));
                };
                let n = t.count("number of entries", per(dimension))?;
                for _ in 0..n * per(dimension) {
                    t.next("entry")?;
                }
            }
        }
    }
    if let (Some(line), true) = (quads_line, mesh.tetrahedra.is_empty()) {
        return Err(t.error(
            line,
            "quadrilaterals are not supported: only tetrahedra and triangles",
        ));
    }
    if dimension == 2 && !mesh.tetrahedra.is_empty() {
        return Err(t.error(1, "tetrahedra in a file of dimension 2"));
    }
    mesh.into_volume_mesh(file, Orientation::Positive)
}

/// Writes a MEDIT `.mesh` file (version 2, references 0).
pub fn write_medit(w: &mut impl Write, mesh: &VolumeMesh) -> io::Result<()> {
    let d = mesh.dimension;
    writeln!(
        w,
        "MeshVersionFormatted 2\nDimension {d}\nVertices\n{}",
        mesh.points.len()
    )?;
    for p in &mesh.points {
        for c in &p[..d] {
            write!(w, "{c:e} ")?;
        }
        writeln!(w, "0")?;
    }
    writeln!(
        w,
        "{}\n{}",
        if d == 3 { "Tetrahedra" } else { "Triangles" },
        mesh.element_count()
    )?;
    for e in 0..mesh.element_count() {
        for v in mesh.simplex(e) {
            write!(w, "{} ", v + 1)?;
        }
        writeln!(w, "0")?;
    }
    writeln!(w, "End")
}
