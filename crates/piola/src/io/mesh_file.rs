//! Mesh files by extension: `.msh` (Gmsh; read 4.1 or 2.2, written 4.1),
//! `.node`/`.ele` (TetGen, the pair read and written together), `.vtu`,
//! `.vtk` (legacy), `.mesh` (MEDIT) for volume meshes; `.obj` and `.stl`
//! for closed surfaces. Every error names the file.

use std::fs::File;
use std::io::{BufReader, BufWriter, Cursor, Read, Write};
use std::path::{Path, PathBuf};

use super::gmsh::{read_msh_from, write_msh, MshVersion};
use super::medit::{read_medit_from, write_medit};
use super::obj::read_obj_from;
use super::stl::read_stl_from;
use super::tetgen::{read_tetgen_from, write_tetgen};
use super::text::Source;
use super::volume_mesh::{FileEncoding, VolumeMesh};
use super::vtk::VtuEncoding;
use super::vtk_legacy::{read_vtk_from, write_vtk};
use super::vtu::{read_vtu_from, write_vtu_mesh};
use crate::error::{PiolaError, Result};
use crate::geometry::SurfaceMesh;

/// What a file holds, judged by its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    Msh,
    TetGen,
    Vtu,
    VtkLegacy,
    Medit,
    Obj,
    Stl,
}

impl MeshFormat {
    pub fn of(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "msh" => Self::Msh,
            "node" | "ele" => Self::TetGen,
            "vtu" => Self::Vtu,
            "vtk" => Self::VtkLegacy,
            "mesh" => Self::Medit,
            "obj" => Self::Obj,
            "stl" => Self::Stl,
            _ => {
                return Err(PiolaError::InvalidInput(format!(
                    "{}: unknown mesh format '.{ext}' (expected .msh, .node/.ele, .vtu, .vtk, .mesh, .obj or .stl)",
                    path.display()
                )))
            }
        })
    }

    /// A closed surface (OBJ, STL) rather than a volume mesh.
    pub fn is_surface(self) -> bool {
        matches!(self, Self::Obj | Self::Stl)
    }
}

/// Bytes read to judge a file by its beginning.
const HEAD_BYTES: usize = 512;

/// Opens `path` as a file of `format`: its beginning must look like the
/// format, so that a large file of another kind is refused before more of
/// it is read; the text formats are then parsed as they are read.
fn open(path: &Path, format: MeshFormat) -> Result<Source<'static>> {
    let fail = |e: std::io::Error| {
        PiolaError::InvalidInput(format!("{}: cannot read: {e}", path.display()))
    };
    let mut file = File::open(path).map_err(fail)?;
    let len = file.metadata().map_err(fail)?.len();
    let mut head = Vec::with_capacity(HEAD_BYTES);
    (&mut file)
        .take(HEAD_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(fail)?;
    if let Some(expected) = format.mismatch(&head, len) {
        let shown = String::from_utf8_lossy(&head[..head.len().min(24)]).into_owned();
        return Err(PiolaError::InvalidInput(format!(
            "{}: not {expected}: it begins with {shown:?}",
            path.display()
        )));
    }
    Ok(Source::new(
        BufReader::new(Cursor::new(head).chain(file)),
        len,
    ))
}

/// The text after leading whitespace and `comment`-prefixed lines.
fn first_token(head: &[u8], comment: u8) -> &[u8] {
    let mut rest = head;
    loop {
        let start = rest
            .iter()
            .position(|b| !b.is_ascii_whitespace())
            .unwrap_or(rest.len());
        rest = &rest[start..];
        if rest.first() != Some(&comment) {
            return rest;
        }
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        rest = &rest[end..];
    }
}

impl MeshFormat {
    /// What a file of this format begins with, if `head` (its first bytes,
    /// of a file of `len` bytes) does not: `None` when it may be one.
    fn mismatch(self, head: &[u8], len: u64) -> Option<&'static str> {
        let starts = |prefix: &[u8], comment: u8| {
            let token = first_token(head, comment);
            token.len() >= prefix.len() && token[..prefix.len()].eq_ignore_ascii_case(prefix)
        };
        // UTF-8, up to a character cut by the end of `head`.
        let text = || {
            !head.contains(&0)
                && std::str::from_utf8(head).map_or_else(|e| e.error_len().is_none(), |_| true)
        };
        let fits = match self {
            Self::Msh => starts(b"$MeshFormat", 0),
            Self::Vtu => starts(b"<?xml", 0) || starts(b"<VTKFile", 0),
            Self::VtkLegacy => starts(b"# vtk DataFile", 0),
            Self::Medit => starts(b"MeshVersionFormatted", b'#'),
            Self::TetGen => first_token(head, b'#')
                .first()
                .is_none_or(|b| b.is_ascii_digit()),
            Self::Obj => text(),
            // Binary: an 80-byte header, a triangle count, 50 bytes per triangle.
            Self::Stl => {
                let binary = head.len() >= 84 && {
                    let count = u32::from_le_bytes([head[80], head[81], head[82], head[83]]);
                    len == 84 + 50 * count as u64
                };
                binary || starts(b"solid", 0)
            }
        };
        (!fits).then_some(match self {
            Self::Msh => "a Gmsh file ($MeshFormat)",
            Self::Vtu => "a VTK XML file (<?xml or <VTKFile)",
            Self::VtkLegacy => "a legacy VTK file (# vtk DataFile Version)",
            Self::Medit => "a MEDIT file (MeshVersionFormatted)",
            Self::TetGen => "a TetGen file (a line of counts)",
            Self::Obj => "an OBJ text file",
            Self::Stl => "an STL file (solid, or a binary header with its triangle count)",
        })
    }
}

fn tetgen_pair(path: &Path) -> (PathBuf, PathBuf) {
    (path.with_extension("node"), path.with_extension("ele"))
}

/// Reads a volume mesh in the format of the file's extension.
pub fn read_volume_mesh(path: &Path) -> Result<VolumeMesh> {
    let name = path.display().to_string();
    match MeshFormat::of(path)? {
        MeshFormat::Msh => read_msh_from(open(path, MeshFormat::Msh)?, &name),
        MeshFormat::TetGen => {
            let (node, ele) = tetgen_pair(path);
            read_tetgen_from(
                open(&node, MeshFormat::TetGen)?,
                &node.display().to_string(),
                open(&ele, MeshFormat::TetGen)?,
                &ele.display().to_string(),
                |dimension| {
                    // Boundary facets: `.face` in 3D (TetGen), `.edge` in
                    // 2D (Triangle), when the file is there.
                    let facets = path.with_extension(if dimension == 3 { "face" } else { "edge" });
                    facets
                        .is_file()
                        .then(|| {
                            Ok((
                                open(&facets, MeshFormat::TetGen)?,
                                facets.display().to_string(),
                            ))
                        })
                        .transpose()
                },
            )
        }
        MeshFormat::Vtu => read_vtu_from(open(path, MeshFormat::Vtu)?, &name),
        MeshFormat::VtkLegacy => read_vtk_from(open(path, MeshFormat::VtkLegacy)?, &name),
        MeshFormat::Medit => read_medit_from(open(path, MeshFormat::Medit)?, &name),
        MeshFormat::Obj | MeshFormat::Stl => Err(PiolaError::InvalidInput(format!(
            "{name}: a surface, not a volume mesh (tetrahedralise it with the mesher)"
        ))),
    }
}

/// Reads a closed surface (`.obj` or `.stl`).
pub fn read_surface_mesh(path: &Path) -> Result<SurfaceMesh<3>> {
    let name = path.display().to_string();
    match MeshFormat::of(path)? {
        MeshFormat::Obj => read_obj_from(open(path, MeshFormat::Obj)?, &name),
        MeshFormat::Stl => read_stl_from(open(path, MeshFormat::Stl)?, &name),
        _ => Err(PiolaError::InvalidInput(format!(
            "{name}: not a surface file (expected .obj or .stl)"
        ))),
    }
}

fn create(path: &Path) -> Result<BufWriter<File>> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| PiolaError::InvalidInput(format!("{}: cannot write: {e}", path.display())))
}

/// Writes a volume mesh in the format of the file's extension (`.msh` as
/// version 4.1; a TetGen path writes both `.node` and `.ele`), in text or
/// binary (`.msh`, `.vtk`, `.vtu` compressed; TetGen and MEDIT have no
/// binary form here, an error).
pub fn write_volume_mesh(path: &Path, mesh: &VolumeMesh, encoding: FileEncoding) -> Result<()> {
    let failed = |p: &Path, e: std::io::Error| {
        PiolaError::InvalidInput(format!("{}: cannot write: {e}", p.display()))
    };
    let write_one = |p: &Path, f: &dyn Fn(&mut BufWriter<File>) -> std::io::Result<()>| {
        let mut w = create(p)?;
        f(&mut w).and_then(|_| w.flush()).map_err(|e| failed(p, e))
    };
    let format = MeshFormat::of(path)?;
    if encoding == FileEncoding::Binary && matches!(format, MeshFormat::TetGen | MeshFormat::Medit)
    {
        return Err(PiolaError::InvalidInput(format!(
            "{}: TetGen and MEDIT files are written as text only; binary is for .msh, .vtk and .vtu",
            path.display()
        )));
    }
    let vtu = match encoding {
        FileEncoding::Ascii => VtuEncoding::Ascii,
        FileEncoding::Binary => VtuEncoding::Compressed,
    };
    match format {
        MeshFormat::Msh => write_one(path, &|w| write_msh(w, mesh, MshVersion::V41, encoding)),
        MeshFormat::TetGen => {
            let (node, ele) = tetgen_pair(path);
            let mut node_w = create(&node)?;
            let mut ele_w = create(&ele)?;
            write_tetgen(&mut node_w, &mut ele_w, mesh)
                .and_then(|_| node_w.flush())
                .and_then(|_| ele_w.flush())
                .map_err(|e| failed(&node, e))
        }
        MeshFormat::Vtu => write_one(path, &|w| write_vtu_mesh(w, mesh, vtu)),
        MeshFormat::VtkLegacy => write_one(path, &|w| write_vtk(w, mesh, encoding)),
        MeshFormat::Medit => write_one(path, &|w| write_medit(w, mesh)),
        MeshFormat::Obj | MeshFormat::Stl => Err(PiolaError::InvalidInput(format!(
            "{}: cannot write a volume mesh as a surface format",
            path.display()
        ))),
    }
}
