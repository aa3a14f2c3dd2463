//! Canonical scenes shared by the verification suite, the benchmarks and the
//! CLI, so that all three measure exactly the same set-up.

use crate::deformable::{Constraint, DeformableDesc, Region};
use crate::error::Result;
use crate::material::MaterialModel;
use crate::mesh_gen::{structured_grid, GridSpec};
use crate::world::Model;
use crate::Vector;

/// Length of the standard beam along x (m).
pub const BEAM_LENGTH: f64 = 0.4;

/// The standard beam: 0.4 x 0.1 x 0.1 m, 40 x 10 x 10 cubic cells, each cube
/// split into the 6 Kuhn tetrahedra (24,000 tets, 4,961 nodes), lumped mass
/// rho V / 4 per tet node, density 1000 kg/m^3, gravity -9.81 m/s^2 along y,
/// the nodes on x = 0 pinned, no damping.
pub fn standard_beam(material: MaterialModel) -> Result<Model<3>> {
    beam(material, STANDARD_BEAM_CELLS)
}

/// The standard beam's box cells along x, y and z (24,000 tetrahedra).
pub const STANDARD_BEAM_CELLS: [usize; 3] = [40, 10, 10];

/// The standard beam geometry and boundary conditions at another resolution.
pub fn beam(material: MaterialModel, cells: [usize; 3]) -> Result<Model<3>> {
    let mesh = structured_grid(&GridSpec {
        origin: Vector::<3>::zeros(),
        size: Vector::<3>::new(BEAM_LENGTH, 0.1, 0.1),
        cells,
    })?;
    let mut desc = DeformableDesc::new("beam", mesh, material, 1000.0);
    let clamp = Region::HalfSpace {
        point: Vector::<3>::zeros(),
        normal: -Vector::<3>::x(),
    }
    .select_nodes(&desc.mesh);
    desc.constraints.push(Constraint::pin(clamp));
    let mut model = Model::new(Vector::<3>::new(0.0, -9.81, 0.0));
    model.add_deformable(desc)?;
    Ok(model)
}

/// Indices of the nodes on the free end face x = 0.4 m.
pub fn beam_tip_nodes(model: &Model<3>) -> Vec<u32> {
    Region::HalfSpace {
        point: Vector::<3>::new(BEAM_LENGTH, 0.0, 0.0),
        normal: Vector::<3>::x(),
    }
    .select_nodes(&model.deformables[0].mesh)
}

/// Mean y-displacement of the given nodes of body 0.
pub fn mean_y_displacement(model: &Model<3>, positions: &[Vector<3>], nodes: &[u32]) -> f64 {
    let rest = &model.deformables[0].mesh.positions;
    nodes
        .iter()
        .map(|&n| positions[n as usize].y - rest[n as usize].y)
        .sum::<f64>()
        / nodes.len() as f64
}
