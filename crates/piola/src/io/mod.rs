//! Readers and writers: simulation output (VTK frames and series), volume
//! mesh formats (Gmsh, TetGen, VTK XML and legacy, MEDIT) through one
//! [`VolumeMesh`], and closed surfaces (OBJ, STL) for the mesher.
//! Choosing a format by file extension is in [`mesh_file`]; [`binary`] is
//! the exact little-endian encoding of checkpoints and the frame record.

pub mod binary;
mod field_values;
pub mod frame;
mod gmsh;
mod medit;
pub mod mesh_file;
mod obj;
pub mod output_file;
pub mod point_field;
pub mod probe;
pub mod series;
mod stl;
mod tetgen;
pub(crate) mod text;
mod time_text;
mod volume_mesh;
pub mod vtk;
mod vtk_data;
mod vtk_legacy;
mod vtu;
mod xml;

pub use gmsh::{read_msh, write_msh, MshVersion};
pub use medit::{read_medit, write_medit};
pub use obj::{read_obj, write_obj};
pub use stl::{read_stl, write_stl_ascii, write_stl_binary};
pub use tetgen::{read_tetgen, write_tetgen};
pub use time_text::time_text;
pub use volume_mesh::{FileEncoding, VolumeMesh};
pub use vtk_legacy::{read_vtk, write_vtk};
pub use vtu::{read_vtu, write_vtu_mesh};
