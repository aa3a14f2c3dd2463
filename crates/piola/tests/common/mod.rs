//! Helpers shared by the verification suite.
#![allow(dead_code)]

use piola::deformable::{Constraint, DeformableDesc, Region, SimplexMesh};
use piola::mesh_gen::{structured_grid, GridSpec};
use piola::{Matrix, Vector};

/// A small deterministic generator (xorshift64*) so tests need no dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in [-1, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        2.0 * (bits as f64 / (1u64 << 53) as f64) - 1.0
    }

    pub fn vector<const D: usize>(&mut self) -> Vector<D> {
        Vector::<D>::from_fn(|_, _| self.uniform())
    }

    pub fn matrix<const D: usize>(&mut self) -> Matrix<D> {
        Matrix::<D>::from_fn(|_, _| self.uniform())
    }
}

pub fn grid3(size: [f64; 3], cells: [usize; 3]) -> SimplexMesh<3> {
    structured_grid(&GridSpec {
        origin: Vector::<3>::zeros(),
        size: Vector::<3>::from(size),
        cells,
    })
    .unwrap()
}

pub fn grid2(size: [f64; 2], cells: [usize; 2]) -> SimplexMesh<2> {
    structured_grid(&GridSpec {
        origin: Vector::<2>::zeros(),
        size: Vector::<2>::from(size),
        cells,
    })
    .unwrap()
}

/// Pin every node of the face x = 0.
pub fn clamp_x0<const D: usize>(desc: &mut DeformableDesc<D>)
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let mut normal = Vector::<D>::zeros();
    normal[0] = -1.0;
    let nodes = Region::HalfSpace {
        point: Vector::<D>::zeros(),
        normal,
    }
    .select_nodes(&desc.mesh);
    desc.constraints.push(Constraint::pin(nodes));
}

/// A world of rigid bodies (no colliders) and joints, its initial state and
/// a world stepper.
pub fn rig<const D: usize>(
    bodies: Vec<piola::rigid::RigidBodyModel<D>>,
    states: Vec<piola::rigid::RigidBodyState<D>>,
    joints: Vec<piola::rigid::Joint<D>>,
    gravity: Vector<D>,
) -> piola::Result<(
    piola::world::Model<D>,
    piola::world::State<D>,
    piola::Simulation<D>,
)>
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let model = piola::world::Model::of_rigid_bodies(bodies, states, joints, gravity)?;
    let state = model.initial_state();
    let sim = piola::Simulation::explicit(&model);
    Ok((model, state, sim))
}

/// The unit vector along the last axis (up: y in 2D, z in 3D).
pub fn up<const D: usize>() -> Vector<D> {
    let mut u = Vector::<D>::zeros();
    u[D - 1] = 1.0;
    u
}

/// A static ground half-space through the origin, normal [`up`].
pub fn ground<const D: usize>(
    model: &mut piola::world::Model<D>,
    material: piola::contact::ContactMaterial,
) where
    piola::Dim<D>: piola::Spatial<D>,
{
    model.add_ground(up::<D>(), material).unwrap();
}
