//! `piola mesh IN [--out OUT [--binary]] [--resolution H]`: converts volume
//! meshes between formats by extension, tetrahedralises closed OBJ/STL surfaces
//! with the BCC mesher, and prints the quality report.

use std::path::PathBuf;

use clap::Args;
use piola::io::mesh_file::{read_surface_mesh, read_volume_mesh, write_volume_mesh, MeshFormat};
use piola::io::{FileEncoding, VolumeMesh};
use piola::mesh_gen::{bcc_mesh, mesh_quality, BccOptions, MeshQuality};

#[derive(Args, Debug, Clone)]
pub struct MeshArgs {
    /// Input: a volume mesh (.msh, .node/.ele, .vtu, .vtk, .mesh) or a
    /// closed surface to tetrahedralise (.obj, .stl).
    pub input: PathBuf,
    /// Output volume mesh, format by extension; without it only the
    /// quality report is printed.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the output in its format's binary form: Gmsh `Mesh.Binary = 1`
    /// (.msh), legacy VTK `BINARY` (.vtk), zlib-compressed arrays (.vtu).
    #[arg(long, requires = "out")]
    pub binary: bool,
    /// Lattice spacing for a surface input (default: the largest side of
    /// its bounding box / 16).
    #[arg(long)]
    pub resolution: Option<f64>,
}

pub fn run(args: &MeshArgs) -> Result<String, String> {
    let input = args.input.display().to_string();
    let format = MeshFormat::of(&args.input).map_err(|e| e.to_string())?;
    let (mesh, quality, how) = if format.is_surface() {
        let surface = read_surface_mesh(&args.input).map_err(|e| e.to_string())?;
        let b = surface.bounds();
        let h = args
            .resolution
            .unwrap_or_else(|| (b.max - b.min).max() / 16.0);
        let tets = bcc_mesh(&surface, &BccOptions::new(h)).map_err(|e| format!("{input}: {e}"))?;
        let quality = mesh_quality(&tets);
        let enclosed = surface.enclosed_measure();
        let how = format!(
            "tetrahedralised {input} ({} surface triangles, enclosed volume {enclosed:.6e}) at resolution {h:.4e}: the mesh's volume is {:+.3}% of it",
            surface.face_count(),
            100.0 * (quality.total_measure - enclosed) / enclosed
        );
        (VolumeMesh::from_simplex_mesh(&tets), quality, how)
    } else {
        if args.resolution.is_some() {
            return Err(format!(
                "{input}: --resolution applies to surface input (.obj, .stl) only"
            ));
        }
        let mesh = read_volume_mesh(&args.input).map_err(|e| e.to_string())?;
        let quality = quality_of(&mesh).map_err(|e| format!("{input}: {e}"))?;
        (mesh, quality, format!("read {input}"))
    };
    let mut report = format!("{how}\n{quality}");
    if let Some(out) = &args.out {
        let encoding = match args.binary {
            true => FileEncoding::Binary,
            false => FileEncoding::Ascii,
        };
        write_volume_mesh(out, &mesh, encoding).map_err(|e| e.to_string())?;
        report.push_str(&format!("\nwrote {}", out.display()));
    }
    Ok(report)
}

fn quality_of(mesh: &VolumeMesh) -> piola::Result<MeshQuality> {
    Ok(if mesh.dimension == 3 {
        mesh_quality(&mesh.to_simplex_mesh::<3>()?)
    } else {
        mesh_quality(&mesh.to_simplex_mesh::<2>()?)
    })
}
