//! Gmsh `.msh` meshes, ASCII format versions 4.1 and 2.2.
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

use std::collections::HashMap;
use std::io::{self, Write};

use super::text::{clip, error_at, Source, Text};
use super::volume_mesh::{Orientation, ParsedMesh, VolumeMesh};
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

/// The version of a `.msh` file this module writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MshVersion {
    V41,
    V22,
}

struct Reader<'a> {
    text: Text<'a>,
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

/// Reads an ASCII `.msh` file of version 4.1 or 2.2 (`file` names it in errors).
pub fn read_msh(bytes: &[u8], file: &str) -> Result<VolumeMesh> {
    read_msh_from(Source::bytes(bytes), file)
}

pub(crate) fn read_msh_from(source: Source<'_>, file: &str) -> Result<VolumeMesh> {
    let mut r = Reader {
        text: Text::new(source, file, None),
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
    let (kind, line) = r.text.next("the file type (0 for ASCII)")?;
    if kind != "0" {
        return Err(error_at(
            file,
            line,
            format!("expected file type 0 (ASCII), found '{}': binary .msh is not supported, save as ASCII", clip(kind)),
        ));
    }
    r.text.next("the data size")?;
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
                let end = format!("$End{}", &s[1..]);
                while r.text.next(&format!("'{end}'"))?.0 != end {}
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
        if let Some((line, name)) = r.unsupported_2d {
            return Err(r.text.error(
                line,
                format!("{name} elements are not supported: only linear triangles (type 2) and tetrahedra (type 4)"),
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
    fn add_node(&mut self, tag: usize, line: usize, p: [f64; 3]) -> Result<()> {
        let index = self.mesh.points.len() as u32;
        if self.tags.insert(tag, index).is_some() {
            return Err(self
                .text
                .error(line, format!("node tag {tag} defined twice")));
        }
        self.mesh.points.push(p);
        Ok(())
    }

    fn point(&mut self) -> Result<[f64; 3]> {
        Ok([
            self.text.f64("node x coordinate")?,
            self.text.f64("node y coordinate")?,
            self.text.f64("node z coordinate")?,
        ])
    }

    fn nodes_41(&mut self) -> Result<()> {
        let blocks = self.text.count("number of node blocks", 4)?;
        self.text.count("number of nodes", 4)?;
        self.text.usize("minimum node tag")?;
        self.text.usize("maximum node tag")?;
        for _ in 0..blocks {
            let entity_dim = self.text.usize("entity dimension")?;
            self.text.usize("entity tag")?;
            let line = self.text.line_number();
            let parametric = self.text.usize("parametric flag (0 or 1)")?;
            if parametric > 1 || entity_dim > 3 {
                return Err(self.text.error(
                    line,
                    "expected entity dimension 0..3 and parametric flag 0 or 1",
                ));
            }
            let n = self.text.count("number of nodes in block", 4)?;
            let mut tags = Vec::with_capacity(n);
            for _ in 0..n {
                let line = self.text.line_number();
                tags.push((self.text.usize("node tag")?, line));
            }
            for (tag, _) in tags {
                let line = self.text.line_number();
                let p = self.point()?;
                for _ in 0..parametric * entity_dim {
                    self.text.f64("parametric coordinate")?;
                }
                self.add_node(tag, line, p)?;
            }
        }
        Ok(())
    }

    fn nodes_22(&mut self) -> Result<()> {
        let n = self.text.count("number of nodes", 4)?;
        for _ in 0..n {
            let line = self.text.line_number();
            let tag = self.text.usize("node tag")?;
            let p = self.point()?;
            self.add_node(tag, line, p)?;
        }
        Ok(())
    }

    /// `$PhysicalNames`: `dimension number "name"` per group.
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
            self.text.count("number of points", 5)?,
            self.text.count("number of curves", 8)?,
            self.text.count("number of surfaces", 8)?,
            self.text.count("number of volumes", 8)?,
        ];
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let tag = self.integer("entity tag")?;
                // A point has its coordinates, the others their bounding box.
                for _ in 0..if dim == 0 { 3 } else { 6 } {
                    self.text.f64("entity coordinate")?;
                }
                let groups = self.text.count("number of physical tags", 1)?;
                let mut physical = Vec::with_capacity(groups);
                for _ in 0..groups {
                    physical.push(self.integer("physical tag")?);
                }
                if dim > 0 {
                    let bounding = self.text.count("number of bounding entities", 1)?;
                    for _ in 0..bounding {
                        self.integer("bounding entity tag")?;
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

    /// Reads `count` node tags of one element of `element_type`, a member
    /// of the physical groups `physical`.
    fn element(&mut self, element_type: usize, line: usize, physical: &[i64]) -> Result<()> {
        let Some(&(_, count, dim, name)) = ELEMENT_TYPES.iter().find(|t| t.0 == element_type)
        else {
            return Err(self.text.error(
                line,
                format!("element type {element_type} is not supported: only linear triangles (type 2) and tetrahedra (type 4)"),
            ));
        };
        let mut nodes = Vec::with_capacity(count);
        for _ in 0..count {
            let file = self.text.file();
            let (t, l) = self.text.next("element node tag")?;
            let index = t
                .parse::<usize>()
                .ok()
                .and_then(|tag| self.tags.get(&tag).copied())
                .ok_or_else(|| {
                    error_at(
                        file,
                        l,
                        format!(
                            "element node tag '{}' is not a node of the $Nodes section",
                            clip(t)
                        ),
                    )
                })?;
            nodes.push(index);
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
        match (element_type, dim) {
            (4, _) => self
                .mesh
                .tetrahedra
                .push(([nodes[0], nodes[1], nodes[2], nodes[3]], line)),
            (2, _) => self
                .mesh
                .triangles
                .push(([nodes[0], nodes[1], nodes[2]], line)),
            (_, 3) => {
                return Err(self.text.error(
                    line,
                    format!("{name} elements are not supported: only linear tetrahedra (type 4)"),
                ))
            }
            (_, 2) => {
                self.unsupported_2d.get_or_insert((line, name.to_string()));
            }
            _ => {}
        }
        Ok(())
    }

    fn elements_41(&mut self) -> Result<()> {
        let blocks = self.text.count("number of element blocks", 4)?;
        self.text.count("number of elements", 2)?;
        self.text.usize("minimum element tag")?;
        self.text.usize("maximum element tag")?;
        for _ in 0..blocks {
            let dim = self.text.usize("entity dimension")?;
            let entity = self.integer("entity tag")?;
            let element_type = self.text.usize("element type")?;
            let n = self.text.count("number of elements in block", 2)?;
            let physical = self
                .entities
                .get(&(dim, entity))
                .cloned()
                .unwrap_or_default();
            for _ in 0..n {
                let line = self.text.line_number();
                self.text.usize("element tag")?;
                self.element(element_type, line, &physical)?;
            }
        }
        Ok(())
    }

    fn elements_22(&mut self) -> Result<()> {
        let n = self.text.count("number of elements", 4)?;
        for _ in 0..n {
            let line = self.text.line_number();
            self.text.usize("element number")?;
            let element_type = self.text.usize("element type")?;
            let tags = self.text.count("number of tags", 1)?;
            let mut physical = Vec::new();
            for t in 0..tags {
                let tag = self.integer("element tag")?;
                // The first tag is the physical group (0: none).
                if t == 0 && tag != 0 {
                    physical.push(tag);
                }
            }
            self.element(element_type, line, &physical)?;
        }
        Ok(())
    }
}

/// Writes an ASCII `.msh` file: one entity holding every node and element.
pub fn write_msh(w: &mut impl Write, mesh: &VolumeMesh, version: MshVersion) -> io::Result<()> {
    let d = mesh.dimension;
    let element_type = if d == 3 { 4 } else { 2 };
    let (n, e) = (mesh.points.len(), mesh.element_count());
    match version {
        MshVersion::V41 => {
            writeln!(w, "$MeshFormat\n4.1 0 8\n$EndMeshFormat")?;
            writeln!(w, "$Nodes\n1 {n} 1 {n}\n{d} 1 0 {n}")?;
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
        MshVersion::V22 => {
            writeln!(w, "$MeshFormat\n2.2 0 8\n$EndMeshFormat")?;
            writeln!(w, "$Nodes\n{n}")?;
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
    }
    writeln!(w, "$EndElements")
}
