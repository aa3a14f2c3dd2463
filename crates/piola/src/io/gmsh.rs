//! Gmsh `.msh` meshes, format versions 4.1 and 2.2, ASCII or binary
//! (little-endian, as Gmsh writes on every platform it runs on).
//!
//! Reading keeps the linear tetrahedra (type 4), or the linear triangles
//! (type 2) of a 2D mesh when there are no tetrahedra; points and lines,
//! and triangles and quadrangles next to tetrahedra, are boundary markup
//! and are ignored. Any other volume element (hexahedra, prisms, pyramids,
//! second-order elements) is an error rather than silently dropped.
//! Physical groups become the mesh's named sets (`$PhysicalNames` gives
//! their names; in 4.1 `$Entities` maps each entity to its groups, in 2.2
//! an element's first tag is its group): every group's nodes, and the
//! boundary facets (triangles in 3D, lines in 2D) or the elements of the
//! groups of those dimensions. Other sections are skipped.
//!
//! A binary file has the ASCII file's sections, with the numbers of
//! `$Entities`, `$Nodes` and `$Elements` (in 2.2, those after each count)
//! as `int`, `size_t` (4.1, of the header's data size) and `double`
//! values; its errors name the byte offset instead of the line.

use std::collections::HashMap;
use std::io::{self, Write};

use super::text::{clip, error_at, Source, Text};
use super::volume_mesh::{FileEncoding, Orientation, ParsedMesh, VolumeMesh};
use crate::error::Result;

/// Gmsh element types: (type, nodes, dimension, name).
const ELEMENT_TYPES: &[(usize, usize, usize, &str)] = &[
    (1, 2, 1, "line"),
    (2, 3, 2, "triangle"),
    (3, 4, 2, "quadrangle"),
    (4, 4, 3, "tetrahedron"),
    (5, 8, 3, "hexahedron"),
    (6, 6, 3, "prism"),
    (7, 5, 3, "pyramid"),
    (8, 3, 1, "second-order line"),
    (9, 6, 2, "second-order triangle"),
    (10, 9, 2, "second-order quadrangle"),
    (11, 10, 3, "second-order tetrahedron"),
    (12, 27, 3, "second-order hexahedron"),
    (13, 18, 3, "second-order prism"),
    (14, 14, 3, "second-order pyramid"),
    (15, 1, 0, "point"),
    (16, 8, 2, "serendipity quadrangle"),
    (17, 20, 3, "serendipity hexahedron"),
    (18, 15, 3, "serendipity prism"),
    (19, 13, 3, "serendipity pyramid"),
];

/// The error for elements of kind `name`, with Gmsh's setting for linear
/// elements where they are of a higher order.
fn unsupported(name: &str, supported: &str) -> String {
    let advice = match name.starts_with("second-order") || name.starts_with("serendipity") {
        true => "; export first-order elements from Gmsh (Mesh.ElementOrder = 1, or gmsh -order 1)",
        false => "",
    };
    format!("{name} elements are not supported: only {supported}{advice}")
}

/// The version of a `.msh` file this module writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MshVersion {
    V41,
    V22,
}

/// How the numbers of the mesh sections are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    /// Little-endian binary with `size_t` of `size` bytes.
    Binary {
        size: usize,
    },
}

/// The binary width of an integer: Gmsh's `int` or `size_t`.
#[derive(Debug, Clone, Copy)]
enum Width {
    Int,
    Size,
}

struct Reader<'a> {
    text: Text<'a>,
    encoding: Encoding,
    tags: HashMap<usize, u32>,
    /// Per (dimension, entity tag), its physical groups (4.1).
    entities: HashMap<(usize, i64), Vec<i64>>,
    /// Per (dimension, group number), its name and line.
    names: HashMap<(usize, i64), (String, usize)>,
    mesh: ParsedMesh,
    /// A 2D element other than a linear triangle: an error only if the
    /// mesh turns out to be 2D.
    unsupported_2d: Option<(usize, String)>,
}

/// Reads a `.msh` file of version 4.1 or 2.2, ASCII or binary (`file`
/// names it in errors).
pub fn read_msh(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_msh_from(Source::bytes(bytes), file)
}

pub(crate) fn read_msh_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut r = Reader {
        text: Text::new(source, file, None),
        encoding: Encoding::Ascii,
        tags: HashMap::new(),
        entities: HashMap::new(),
        names: HashMap::new(),
        mesh: ParsedMesh::default(),
        unsupported_2d: None,
    };
    r.text.keyword("$MeshFormat")?;
    let (version, line) = r.text.next("the format version")?;
    let v41 = match version {
        "4.1" => true,
        "2.2" | "2.1" | "2.0" => false,
        other => {
            return Err(error_at(
                file,
                line,
                format!(
                    "expected format version 4.1 or 2.2, found '{}'",
                    clip(other)
                ),
            ))
        }
    };
    let (kind, line) = r.text.next("the file type (0 ASCII, 1 binary)")?;
    let binary = match kind {
        "0" => false,
        "1" => true,
        other => {
            return Err(error_at(
                file,
                line,
                format!(
                    "expected file type 0 (ASCII) or 1 (binary), found '{}'",
                    clip(other)
                ),
            ))
        }
    };
    let (size, line) = r.text.next("the data size")?;
    if binary {
        // 4.1: the size of size_t; 2.2: the size of a double.
        let size = match (size, v41) {
            ("4", true) => 4,
            ("8", _) => 8,
            _ => {
                return Err(error_at(
                    file,
                    line,
                    format!(
                        "expected data size {}, found '{}'",
                        if v41 { "4 or 8" } else { "8" },
                        clip(size)
                    ),
                ))
            }
        };
        r.encoding = Encoding::Binary { size };
        // The integer 1, by which a reader tells the byte order.
        let at = r.text.offset();
        let mut one = [0u8; 4];
        r.text
            .read_exact(&mut one, "the binary integer 1 (byte order)")?;
        match i32::from_le_bytes(one) {
            1 => {}
            0x0100_0000 => {
                return Err(r.text.error_at_byte(
                    at,
                    "a big-endian binary .msh is not supported: save it as ASCII or on a little-endian machine",
                ))
            }
            other => {
                return Err(r.text.error_at_byte(
                    at,
                    format!("expected the binary integer 1 after the format line, found {other}"),
                ))
            }
        }
    }
    r.text.keyword("$EndMeshFormat")?;
    let (mut nodes_seen, mut elements_seen) = (false, false);
    let (mut names_seen, mut entities_seen) = (false, false);
    while !r.text.at_end() {
        let (section, line) = r.text.next("a section")?;
        let section = section.to_string();
        match section.as_str() {
            "$Nodes" if !nodes_seen => {
                nodes_seen = true;
                if v41 {
                    r.nodes_41()?
                } else {
                    r.nodes_22()?
                }
                r.text.keyword("$EndNodes")?;
            }
            "$PhysicalNames" if !names_seen => {
                names_seen = true;
                r.physical_names()?;
                r.text.keyword("$EndPhysicalNames")?;
            }
            "$Entities" if !entities_seen && v41 => {
                entities_seen = true;
                r.entities()?;
                r.text.keyword("$EndEntities")?;
            }
            "$Elements" if !elements_seen => {
                if !nodes_seen {
                    return Err(r.text.error(line, "$Elements before $Nodes"));
                }
                elements_seen = true;
                if v41 {
                    r.elements_41()?
                } else {
                    r.elements_22()?
                }
                r.text.keyword("$EndElements")?;
            }
            s if s.starts_with('$')
                && !s.starts_with("$End")
                && !["$Nodes", "$Elements", "$PhysicalNames", "$Entities"].contains(&s) =>
            {
                r.text.skip_to_line(&format!("$End{}", &s[1..]))?;
            }
            other => {
                return Err(error_at(
                    file,
                    line,
                    format!(
                        "expected a section such as $Nodes or $Elements, found '{}'",
                        clip(other)
                    ),
                ))
            }
        }
    }
    if !elements_seen {
        return Err(error_at(file, r.text.line_number(), "no $Elements section"));
    }
    if r.mesh.tetrahedra.is_empty() {
        if let Some((mark, name)) = &r.unsupported_2d {
            return Err(r.fail(
                *mark,
                unsupported(name, "linear triangles (type 2) and tetrahedra (type 4)"),
            ));
        }
    }
    for (key, group) in &mut r.mesh.groups {
        if let Some((name, line)) = r.names.remove(key) {
            group.name = Some(name);
            group.line = line;
        }
    }
    r.mesh.into_volume_mesh(file, Orientation::Positive)
}

impl Reader<'_> {
    /// Where the next number is: its line, or in binary its byte offset.
    fn mark(&mut self) -> usize {
        match self.encoding {
            Encoding::Ascii => self.text.line_number(),
            Encoding::Binary { .. } => self.text.offset() as usize,
        }
    }

    /// An error at a [`Reader::mark`].
    fn fail(&self, mark: usize, message: impl std::fmt::Display) -> crate::error::PiolaError {
        match self.encoding {
            Encoding::Ascii => self.text.error(mark, message),
            Encoding::Binary { .. } => self.text.error_at_byte(mark as u64, message),
        }
    }

    /// The line an element of the mesh records for a mark (0: none).
    fn line_of(&self, mark: usize) -> usize {
        match self.encoding {
            Encoding::Ascii => mark,
            Encoding::Binary { .. } => 0,
        }
    }

    /// The next `N` bytes of binary data and their offset.
    fn bytes<const N: usize>(&mut self, what: &str) -> Result<([u8; N], u64)> {
        let at = self.text.offset();
        let mut b = [0u8; N];
        self.text.read_exact(&mut b, what)?;
        Ok((b, at))
    }

    /// A signed integer: a token, or a binary `int` or `size_t`.
    fn integer_of(&mut self, what: &str, width: Width) -> Result<(i64, u64)> {
        let size = match self.encoding {
            Encoding::Ascii => return Ok((self.integer(what)?, 0)),
            Encoding::Binary { size } => size,
        };
        Ok(match (width, size) {
            (Width::Int, _) | (Width::Size, 4) => {
                let (b, at) = self.bytes::<4>(what)?;
                match width {
                    Width::Int => (i32::from_le_bytes(b) as i64, at),
                    Width::Size => (u32::from_le_bytes(b) as i64, at),
                }
            }
            (Width::Size, _) => {
                let (b, at) = self.bytes::<8>(what)?;
                let v = u64::from_le_bytes(b);
                let v = i64::try_from(v).map_err(|_| {
                    self.text
                        .error_at_byte(at, format!("{what} {v} is out of range"))
                })?;
                (v, at)
            }
        })
    }

    /// A non-negative integer of `width`.
    fn unsigned(&mut self, what: &str, width: Width) -> Result<usize> {
        if self.encoding == Encoding::Ascii {
            return self.text.usize(what);
        }
        let (v, at) = self.integer_of(what, width)?;
        usize::try_from(v).map_err(|_| {
            self.text
                .error_at_byte(at, format!("expected {what} (an integer >= 0), found {v}"))
        })
    }

    /// A finite number: a token or a binary `double`.
    fn real(&mut self, what: &str) -> Result<f64> {
        if self.encoding == Encoding::Ascii {
            return self.text.f64(what);
        }
        let (b, at) = self.bytes::<8>(what)?;
        let v = f64::from_le_bytes(b);
        if !v.is_finite() {
            return Err(self
                .text
                .error_at_byte(at, format!("expected {what} (a finite number), found {v}")));
        }
        Ok(v)
    }

    /// A count of items of at least `numbers_each` more numbers each: one
    /// the rest of the file cannot hold is an error before any allocation.
    fn count(&mut self, what: &str, numbers_each: usize, width: Width) -> Result<usize> {
        if self.encoding == Encoding::Ascii {
            return self.text.count(what, numbers_each);
        }
        let at = self.text.offset();
        let n = self.unsigned(what, width)?;
        // Every binary number takes at least 4 bytes.
        if (n as u64).saturating_mul(4 * numbers_each as u64) > self.text.unread() {
            return Err(self.text.error_at_byte(
                at,
                format!("{what} {n} is more than the rest of the file holds (truncated file?)"),
            ));
        }
        Ok(n)
    }

    fn add_node(&mut self, tag: usize, mark: usize, p: [f64; 3]) -> Result<()> {
        let index = self.mesh.points.len() as u32;
        if self.tags.insert(tag, index).is_some() {
            return Err(self.fail(mark, format!("node tag {tag} defined twice")));
        }
        self.mesh.points.push(p);
        Ok(())
    }

    fn point(&mut self) -> Result<[f64; 3]> {
        Ok([
            self.real("node x coordinate")?,
            self.real("node y coordinate")?,
            self.real("node z coordinate")?,
        ])
    }

    fn nodes_41(&mut self) -> Result<()> {
        let blocks = self.count("number of node blocks", 4, Width::Size)?;
        self.count("number of nodes", 4, Width::Size)?;
        self.unsigned("minimum node tag", Width::Size)?;
        self.unsigned("maximum node tag", Width::Size)?;
        for _ in 0..blocks {
            let mark = self.mark();
            let entity_dim = self.unsigned("entity dimension", Width::Int)?;
            self.integer_of("entity tag", Width::Int)?;
            let parametric = self.unsigned("parametric flag (0 or 1)", Width::Int)?;
            if parametric > 1 || entity_dim > 3 {
                return Err(self.fail(
                    mark,
                    "expected entity dimension 0..3 and parametric flag 0 or 1",
                ));
            }
            let n = self.count("number of nodes in block", 4, Width::Size)?;
            let mut tags = Vec::with_capacity(n);
            for _ in 0..n {
                let mark = self.mark();
                tags.push((self.unsigned("node tag", Width::Size)?, mark));
            }
            for (tag, tag_mark) in tags {
                let mark = match self.encoding {
                    Encoding::Ascii => self.mark(),
                    Encoding::Binary { .. } => tag_mark,
                };
                let p = self.point()?;
                for _ in 0..parametric * entity_dim {
                    self.real("parametric coordinate")?;
                }
                self.add_node(tag, mark, p)?;
            }
        }
        Ok(())
    }

    fn nodes_22(&mut self) -> Result<()> {
        // The count is text in either encoding.
        let n = self.text.count("number of nodes", 4)?;
        for _ in 0..n {
            let mark = self.mark();
            let tag = self.unsigned("node tag", Width::Int)?;
            let p = self.point()?;
            self.add_node(tag, mark, p)?;
        }
        Ok(())
    }

    /// `$PhysicalNames` (text in either encoding): `dimension number
    /// "name"` per group.
    fn physical_names(&mut self) -> Result<()> {
        let n = self.text.count("number of physical names", 3)?;
        for _ in 0..n {
            let dim = self.text.usize("physical group dimension")?;
            let tag = self.integer("physical group number")?;
            let (name, line) = self.text.rest_of_line("the group's name")?;
            let name = name.trim();
            let name = name
                .strip_prefix('"')
                .and_then(|n| n.strip_suffix('"'))
                .unwrap_or(name)
                .to_string();
            if name.is_empty() {
                return Err(self.text.error(line, "a physical group with an empty name"));
            }
            self.names.insert((dim, tag), (name, line));
        }
        Ok(())
    }

    /// `$Entities` (4.1): each entity's physical groups.
    fn entities(&mut self) -> Result<()> {
        let counts = [
            self.count("number of points", 5, Width::Size)?,
            self.count("number of curves", 8, Width::Size)?,
            self.count("number of surfaces", 8, Width::Size)?,
            self.count("number of volumes", 8, Width::Size)?,
        ];
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let (tag, _) = self.integer_of("entity tag", Width::Int)?;
                // A point has its coordinates, the others their bounding box.
                for _ in 0..if dim == 0 { 3 } else { 6 } {
                    self.real("entity coordinate")?;
                }
                let groups = self.count("number of physical tags", 1, Width::Size)?;
                let mut physical = Vec::with_capacity(groups);
                for _ in 0..groups {
                    physical.push(self.integer_of("physical tag", Width::Int)?.0);
                }
                if dim > 0 {
                    let bounding = self.count("number of bounding entities", 1, Width::Size)?;
                    for _ in 0..bounding {
                        self.integer_of("bounding entity tag", Width::Int)?;
                    }
                }
                self.entities.insert((dim, tag), physical);
            }
        }
        Ok(())
    }

    /// A signed integer token.
    fn integer(&mut self, what: &str) -> Result<i64> {
        let file = self.text.file();
        let (t, line) = self.text.next(what)?;
        t.parse::<i64>().map_err(|_| {
            error_at(
                file,
                line,
                format!("expected {what} (an integer), found '{}'", clip(t)),
            )
        })
    }

    /// A node tag of an element, as its index among the nodes.
    fn element_node(&mut self, width: Width) -> Result<u32> {
        let mark = self.mark();
        let what = "element node tag";
        let tag = match self.encoding {
            Encoding::Ascii => {
                let (t, _) = self.text.next(what)?;
                t.parse::<usize>().map_err(|_| clip(t))
            }
            Encoding::Binary { .. } => {
                let (v, _) = self.integer_of(what, width)?;
                usize::try_from(v).map_err(|_| v.to_string())
            }
        };
        tag.as_ref()
            .ok()
            .and_then(|tag| self.tags.get(tag).copied())
            .ok_or_else(|| {
                let shown = match tag {
                    Ok(t) => t.to_string(),
                    Err(t) => t,
                };
                self.fail(
                    mark,
                    format!("element node tag '{shown}' is not a node of the $Nodes section"),
                )
            })
    }

    /// Reads the node tags (of `width` in binary) of one element of
    /// `element_type`, a member of the physical groups `physical`.
    fn element(
        &mut self,
        element_type: usize,
        mark: usize,
        physical: &[i64],
        width: Width,
    ) -> Result<()> {
        let Some(&(_, count, dim, name)) = ELEMENT_TYPES.iter().find(|t| t.0 == element_type)
        else {
            return Err(self.fail(
                mark,
                format!("element type {element_type} is not supported: only linear triangles (type 2) and tetrahedra (type 4)"),
            ));
        };
        let mut nodes = Vec::with_capacity(count);
        for _ in 0..count {
            nodes.push(self.element_node(width)?);
        }
        let (tets, tris) = (
            self.mesh.tetrahedra.len() as u32,
            self.mesh.triangles.len() as u32,
        );
        for &group in physical {
            let entry = self.mesh.groups.entry((dim, group)).or_default();
            match element_type {
                4 => entry.tetrahedra.push(tets),
                2 => {
                    entry.triangles.push(tris);
                    entry.cells.push(nodes.clone());
                }
                1 | 15 => entry.cells.push(nodes.clone()),
                _ => {}
            }
        }
        let line = self.line_of(mark);
        match (element_type, dim) {
            (4, _) => self
                .mesh
                .tetrahedra
                .push(([nodes[0], nodes[1], nodes[2], nodes[3]], line)),
            (2, _) => self
                .mesh
                .triangles
                .push(([nodes[0], nodes[1], nodes[2]], line)),
            (_, 3) => return Err(self.fail(mark, unsupported(name, "linear tetrahedra (type 4)"))),
            (_, 2) => {
                self.unsupported_2d.get_or_insert((mark, name.to_string()));
            }
            _ => {}
        }
        Ok(())
    }

    fn elements_41(&mut self) -> Result<()> {
        let blocks = self.count("number of element blocks", 4, Width::Size)?;
        self.count("number of elements", 2, Width::Size)?;
        self.unsigned("minimum element tag", Width::Size)?;
        self.unsigned("maximum element tag", Width::Size)?;
        for _ in 0..blocks {
            let dim = self.unsigned("entity dimension", Width::Int)?;
            let (entity, _) = self.integer_of("entity tag", Width::Int)?;
            let element_type = self.unsigned("element type", Width::Int)?;
            let n = self.count("number of elements in block", 2, Width::Size)?;
            let physical = self
                .entities
                .get(&(dim, entity))
                .cloned()
                .unwrap_or_default();
            for _ in 0..n {
                let mark = self.mark();
                self.unsigned("element tag", Width::Size)?;
                self.element(element_type, mark, &physical, Width::Size)?;
            }
        }
        Ok(())
    }

    fn elements_22(&mut self) -> Result<()> {
        // The count is text in either encoding; binary elements come in
        // runs of one type behind a header (type, count, number of tags).
        let n = self.text.count("number of elements", 4)?;
        let (mut run, mut left_in_run) = ((0, 0), 0);
        for _ in 0..n {
            let mark = self.mark();
            let (element_type, tags) = match self.encoding {
                Encoding::Ascii => {
                    self.unsigned("element number", Width::Int)?;
                    (
                        self.unsigned("element type", Width::Int)?,
                        self.count("number of tags", 1, Width::Int)?,
                    )
                }
                Encoding::Binary { .. } => {
                    if left_in_run == 0 {
                        let element_type = self.unsigned("element type", Width::Int)?;
                        left_in_run =
                            self.count("number of elements that follow", 2, Width::Int)?;
                        run = (element_type, self.count("number of tags", 1, Width::Int)?);
                        if left_in_run == 0 {
                            return Err(self.fail(mark, "an element header of 0 elements"));
                        }
                    }
                    left_in_run -= 1;
                    self.unsigned("element number", Width::Int)?;
                    run
                }
            };
            let mut physical = Vec::new();
            for t in 0..tags {
                let (tag, _) = self.integer_of("element tag", Width::Int)?;
                // The first tag is the physical group (0: none).
                if t == 0 && tag != 0 {
                    physical.push(tag);
                }
            }
            self.element(element_type, mark, &physical, Width::Int)?;
        }
        Ok(())
    }
}

/// Writes a `.msh` file: one entity holding every node and element, in
/// text or as Gmsh's little-endian binary (`int` and 8-byte `size_t`).
pub fn write_msh(
    w: &mut impl Write,
    mesh: &VolumeMesh,
    version: MshVersion,
    encoding: FileEncoding,
) -> io::Result<()> {
    let d = mesh.dimension;
    let element_type = if d == 3 { 4 } else { 2 };
    let (n, e) = (mesh.points.len(), mesh.element_count());
    let binary = encoding == FileEncoding::Binary;
    let int = |w: &mut dyn Write, v: usize| w.write_all(&(v as i32).to_le_bytes());
    let size = |w: &mut dyn Write, v: usize| w.write_all(&(v as u64).to_le_bytes());
    let version_line = match version {
        MshVersion::V41 => "4.1",
        MshVersion::V22 => "2.2",
    };
    writeln!(w, "$MeshFormat\n{version_line} {} 8", u8::from(binary))?;
    if binary {
        // The byte-order check: the int 1.
        int(w, 1)?;
        writeln!(w)?;
    }
    writeln!(w, "$EndMeshFormat\n$Nodes")?;
    match (version, binary) {
        (MshVersion::V41, false) => {
            writeln!(w, "1 {n} 1 {n}\n{d} 1 0 {n}")?;
            for i in 1..=n {
                writeln!(w, "{i}")?;
            }
            for p in &mesh.points {
                writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
            }
            writeln!(
                w,
                "$EndNodes\n$Elements\n1 {e} 1 {e}\n{d} 1 {element_type} {e}"
            )?;
            for i in 0..e {
                write!(w, "{}", i + 1)?;
                for v in mesh.simplex(i) {
                    write!(w, " {}", v + 1)?;
                }
                writeln!(w)?;
            }
        }
        (MshVersion::V41, true) => {
            // Blocks, count, least and greatest tag; then the block's
            // entity dimension, tag, parametric flag and count.
            [1, n, 1, n].into_iter().try_for_each(|v| size(w, v))?;
            [d, 1, 0].into_iter().try_for_each(|v| int(w, v))?;
            size(w, n)?;
            (1..=n).try_for_each(|t| size(w, t))?;
            for p in &mesh.points {
                p.iter().try_for_each(|v| w.write_all(&v.to_le_bytes()))?;
            }
            writeln!(w, "\n$EndNodes\n$Elements")?;
            [1, e, 1, e].into_iter().try_for_each(|v| size(w, v))?;
            [d, 1, element_type]
                .into_iter()
                .try_for_each(|v| int(w, v))?;
            size(w, e)?;
            for i in 0..e {
                size(w, i + 1)?;
                mesh.simplex(i)
                    .iter()
                    .try_for_each(|&v| size(w, v as usize + 1))?;
            }
            writeln!(w)?;
        }
        (MshVersion::V22, false) => {
            writeln!(w, "{n}")?;
            for (i, p) in mesh.points.iter().enumerate() {
                writeln!(w, "{} {:e} {:e} {:e}", i + 1, p[0], p[1], p[2])?;
            }
            writeln!(w, "$EndNodes\n$Elements\n{e}")?;
            for i in 0..e {
                // Two tags: no physical group (0), elementary entity 1.
                write!(w, "{} {element_type} 2 0 1", i + 1)?;
                for v in mesh.simplex(i) {
                    write!(w, " {}", v + 1)?;
                }
                writeln!(w)?;
            }
        }
        (MshVersion::V22, true) => {
            writeln!(w, "{n}")?;
            for (i, p) in mesh.points.iter().enumerate() {
                int(w, i + 1)?;
                p.iter().try_for_each(|v| w.write_all(&v.to_le_bytes()))?;
            }
            writeln!(w, "\n$EndNodes\n$Elements\n{e}")?;
            // One run of (type, count, tags), then per element its number,
            // tags (no physical group, entity 1) and nodes.
            [element_type, e, 2]
                .into_iter()
                .try_for_each(|v| int(w, v))?;
            for i in 0..e {
                [i + 1, 0, 1].into_iter().try_for_each(|v| int(w, v))?;
                mesh.simplex(i)
                    .iter()
                    .try_for_each(|&v| int(w, v as usize + 1))?;
            }
            writeln!(w)?;
        }
    }
    writeln!(w, "$EndElements")
}
