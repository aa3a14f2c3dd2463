//! Deformable bodies: mesh, placement, material, initial velocity, fibers,
//! damping, boundary conditions and muscle activation.

use std::path::Path;

use nalgebra::{Rotation3, Unit};
use schemars::JsonSchema;
use serde::Deserialize;

use super::boundary::{ConstraintSpec, LoadSpec};
use super::contact::ContactRef;
use super::error::{at, LocatedResult};
use super::material::{BuiltMaterial, MaterialRef};
use super::mesh::MeshSpec;
use super::set::SetSpec;
use super::vector::{rotation_axis, VectorSpec};
use crate::deformable::{Damping, DeformableDesc, SimplexMesh};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::material::MaterialModel;

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Unique name (default `body N`), used in messages and outputs.
    #[serde(default)]
    pub name: Option<String>,
    /// A name from `materials`, or a material object.
    pub material: MaterialRef,
    pub mesh: MeshSpec,
    /// Placement of the mesh: scale, then rotate, then translate.
    #[serde(default)]
    pub transform: TransformSpec,
    /// Initial velocity of every node (m/s); prescribed axes start at rest.
    #[serde(default)]
    pub velocity: Option<VectorSpec>,
    /// Fiber direction in scene coordinates for every element (default x);
    /// read by the muscle model.
    #[serde(default)]
    pub fiber: Option<VectorSpec>,
    #[serde(default)]
    pub damping: DampingSpec,
    /// Named sets defined here (node lists, regions, a set's boundary), in
    /// order, after the mesh file's: constraints, loads and probes name
    /// them as they name the file's.
    #[serde(default)]
    pub sets: Vec<SetSpec>,
    #[serde(default)]
    pub constraints: Vec<ConstraintSpec>,
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// Muscle activation keys `[time, level]`, level in [0, 1], times
    /// increasing; piecewise linear, held outside (muscle materials only).
    #[serde(default)]
    pub activation: Vec<[f64; 2]>,
    /// Lets the body's surface nodes collide with the rigid bodies: a name
    /// from `contact_materials` or `{restitution, friction}` (default: no contact).
    #[serde(default)]
    pub contact: Option<ContactRef>,
}

/// `x = translation + R (scale * X)` for every rest node X of the mesh.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TransformSpec {
    /// Per-axis scale factors (default 1); their product must be positive.
    #[serde(default)]
    pub scale: Option<VectorSpec>,
    #[serde(default)]
    pub rotation: Option<RotationSpec>,
    /// Offset (m).
    #[serde(default)]
    pub translation: Option<VectorSpec>,
}

/// A rotation by `degrees` about `axis` (3D), counter-clockwise in 2D.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RotationSpec {
    #[serde(default)]
    pub axis: Option<VectorSpec>,
    pub degrees: f64,
}

/// Viscous damping (see `docs/deformables.md`); every coefficient defaults to 0.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DampingSpec {
    /// Rayleigh stiffness-proportional coefficient k (s): `eta = k mu`,
    /// `zeta = k lambda` (isotropic materials only; excludes the two below).
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub stiffness_proportional: Option<f64>,
    /// Shear viscosity eta (Pa s).
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub shear_viscosity: Option<f64>,
    /// Bulk-like viscosity zeta (Pa s).
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub volume_viscosity: Option<f64>,
    /// Mass-proportional coefficient c (1/s): force `-c m v`.
    #[serde(default)]
    #[schemars(range(min = 0.0))]
    pub mass: Option<f64>,
}

/// A body ready for `Model::add_deformable`, and its initial velocity.
pub(crate) struct BuiltBody<const D: usize> {
    pub desc: DeformableDesc<D>,
    pub velocity: Vector<D>,
}

impl BodySpec {
    /// Builds body `index` (its JSON path is `bodies[index]`).
    pub(crate) fn build<const D: usize>(
        &self,
        index: usize,
        name: String,
        material: BuiltMaterial,
        scene_dir: &Path,
    ) -> LocatedResult<BuiltBody<D>>
    where
        Dim<D>: Spatial<D>,
    {
        let path = format!("bodies[{index}]");
        let mut mesh = self.mesh.build::<D>(scene_dir, &format!("{path}.mesh"))?;
        self.transform
            .apply(&mut mesh, &format!("{path}.transform"))?;
        for (k, set) in self.sets.iter().enumerate() {
            set.add_to(&mut mesh, &format!("{path}.sets[{k}]"))?;
        }
        let mut desc = DeformableDesc::new(name, mesh, material.model, material.density);
        desc.plane_mode = material.plane_mode;
        desc.damping = self.damping.build(material, &format!("{path}.damping"))?;
        if let Some(fiber) = &self.fiber {
            let f = fiber.to::<D>(&format!("{path}.fiber"))?;
            if f.norm() == 0.0 {
                return Err(at(format!("{path}.fiber"), "fiber direction is zero"));
            }
            desc.fibers = Some(vec![f; desc.mesh.element_count()]);
        }
        for (c, spec) in self.constraints.iter().enumerate() {
            let built = spec.build::<D>(&desc.mesh, &format!("{path}.constraints[{c}]"))?;
            desc.constraint_sets
                .extend(std::iter::repeat_n(c as u32, built.len()));
            desc.constraints.extend(built);
            desc.reaction_points.push(match &spec.moment_about {
                Some(p) => p.to::<D>(&format!("{path}.constraints[{c}].moment_about"))?,
                None => Vector::<D>::zeros(),
            });
        }
        for (l, spec) in self.loads.iter().enumerate() {
            desc.loads
                .push(spec.build::<D>(&desc.mesh, &format!("{path}.loads[{l}]"))?);
        }
        if !self.activation.is_empty() && !matches!(material.model, MaterialModel::Muscle(_)) {
            return Err(at(
                format!("{path}.activation"),
                "activation needs a muscle material",
            ));
        }
        for (k, &[t, a]) in self.activation.iter().enumerate() {
            if !(0.0..=1.0).contains(&a) {
                return Err(at(
                    format!("{path}.activation[{k}]"),
                    format!("activation {a} at time {t} must lie in [0, 1]"),
                ));
            }
            if k > 0 && t <= self.activation[k - 1][0] {
                return Err(at(
                    format!("{path}.activation[{k}]"),
                    format!(
                        "time {t} must be after the previous key's {}",
                        self.activation[k - 1][0]
                    ),
                ));
            }
        }
        desc.activation = self.activation.iter().map(|&[t, a]| (t, a)).collect();
        let velocity = match &self.velocity {
            Some(v) => v.to::<D>(&format!("{path}.velocity"))?,
            None => Vector::<D>::zeros(),
        };
        Ok(BuiltBody { desc, velocity })
    }
}

impl TransformSpec {
    fn apply<const D: usize>(&self, mesh: &mut SimplexMesh<D>, path: &str) -> LocatedResult<()>
    where
        Dim<D>: Spatial<D>,
    {
        let scale = match &self.scale {
            Some(s) => s.to::<D>(&format!("{path}.scale"))?,
            None => Vector::<D>::repeat(1.0),
        };
        let det: f64 = scale.iter().product();
        if det < 0.0 {
            return Err(at(
                format!("{path}.scale"),
                format!(
                    "scale {:?} has a negative determinant {det}: it would turn every element inside out",
                    scale.as_slice()
                ),
            ));
        }
        if det == 0.0 {
            return Err(at(
                format!("{path}.scale"),
                format!(
                    "scale {:?} flattens the mesh (a factor is zero)",
                    scale.as_slice()
                ),
            ));
        }
        let rotation = match &self.rotation {
            Some(r) => r.matrix::<D>(&format!("{path}.rotation"))?,
            None => Matrix::<D>::identity(),
        };
        let translation = match &self.translation {
            Some(t) => t.to::<D>(&format!("{path}.translation"))?,
            None => Vector::<D>::zeros(),
        };
        for x in &mut mesh.positions {
            *x = translation + rotation * x.component_mul(&scale);
        }
        Ok(())
    }
}

impl RotationSpec {
    fn matrix<const D: usize>(&self, path: &str) -> LocatedResult<Matrix<D>> {
        let axis = rotation_axis::<D>(self.axis.as_ref(), path)?;
        if !self.degrees.is_finite() {
            return Err(at(format!("{path}.degrees"), "must be finite"));
        }
        let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), self.degrees.to_radians());
        Ok(Matrix::<D>::from_fn(|i, j| r[(i, j)]))
    }
}

impl DampingSpec {
    fn build(&self, material: BuiltMaterial, path: &str) -> LocatedResult<Damping> {
        let check = |name: &str, v: Option<f64>| -> LocatedResult<f64> {
            match v {
                Some(v) if !(v.is_finite() && v >= 0.0) => Err(at(
                    format!("{path}.{name}"),
                    format!("{name} {v} must be non-negative"),
                )),
                v => Ok(v.unwrap_or(0.0)),
            }
        };
        let mass = check("mass", self.mass)?;
        let shear = check("shear_viscosity", self.shear_viscosity)?;
        let volume = check("volume_viscosity", self.volume_viscosity)?;
        let mut damping = match self.stiffness_proportional {
            None => Damping {
                shear_viscosity: shear,
                volume_viscosity: volume,
                mass: 0.0,
            },
            Some(_) if self.shear_viscosity.is_some() || self.volume_viscosity.is_some() => {
                return Err(at(
                    format!("{path}.stiffness_proportional"),
                    "give either stiffness_proportional or the viscosities, not both",
                ))
            }
            Some(k) => {
                let k = check("stiffness_proportional", Some(k))?;
                let lame = material.lame.ok_or_else(|| {
                    at(
                        format!("{path}.stiffness_proportional"),
                        "needs an isotropic material (give shear_viscosity and volume_viscosity instead)",
                    )
                })?;
                Damping::stiffness_proportional(k, lame)
            }
        };
        damping.mass = mass;
        Ok(damping)
    }
}
