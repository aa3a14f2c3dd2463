//! Boundary conditions by region: constraints (pins, rollers, scripted
//! motion) and loads (traction, pressure, body acceleration).

use nalgebra::{Rotation3, Unit};
use schemars::JsonSchema;
use serde::Deserialize;

use super::error::{at, engine_at, LocatedResult};
use super::vector::{rotation_axis, VectorSpec};
use crate::deformable::{Constraint, Load, MeshSet, Motion, Region, SimplexMesh};
use crate::dim::{Dim, Matrix, Spatial, Vector};

/// A region of space evaluated on the placed rest mesh (scene coordinates).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum RegionSpec {
    /// Every node.
    All,
    /// The axis-aligned box `[min, max]` (inclusive, tolerance 1e-9 of its diagonal).
    Box { min: VectorSpec, max: VectorSpec },
    /// The closed half-space `(x - point) . normal >= 0`.
    HalfSpace {
        point: VectorSpec,
        normal: VectorSpec,
    },
    /// The nodes with these indices (from 0, in the mesh's own order).
    Nodes(Vec<u32>),
    /// A named set of the mesh file (a Gmsh physical group, a MEDIT
    /// reference, a TetGen marker or region: docs/meshes.md): its nodes,
    /// or for a group of boundary facets (dimension D - 1) those facets.
    Set(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// Nodes in a region whose listed axes follow a motion; other axes stay free.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSpec {
    pub region: RegionSpec,
    /// Constrained axes (default: all, a pin); e.g. `["y"]` is a roller.
    #[serde(default)]
    pub axes: Option<Vec<Axis>>,
    /// Default `"fixed"`.
    #[serde(default)]
    pub motion: MotionSpec,
    /// The point the reaction's moment is about (`reactions.csv`; default
    /// the origin).
    #[serde(default)]
    pub moment_about: Option<VectorSpec>,
}

/// Prescribed offset of the constrained nodes from their rest positions.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionSpec {
    /// Stay at rest.
    #[default]
    Fixed,
    /// Constant velocity (m/s) from t = 0.
    Linear { velocity: VectorSpec },
    /// `amplitude sin(2 pi frequency t)`.
    Sinusoid {
        amplitude: VectorSpec,
        frequency: f64,
    },
    /// Piecewise-linear offsets through `[time, [offset]]` keys, held outside.
    Keyframes(Vec<(f64, VectorSpec)>),
    /// Rigid rotation of the region about `center` by `degrees` (about
    /// `axis` in 3D, counter-clockwise in 2D), at a constant rate from t = 0
    /// to `duration`, then held. Expanded into keyframes at most 2 degrees
    /// apart per node (chord error below 1.6e-4 of the radius); `degrees`
    /// within ±36000 (100 turns).
    Rotation {
        center: VectorSpec,
        #[serde(default)]
        axis: Option<VectorSpec>,
        #[schemars(range(min = -36000.0, max = 36000.0))]
        degrees: f64,
        duration: f64,
    },
}

/// A load applied every step.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum LoadSpec {
    /// Nominal traction (Pa: force per rest area, fixed direction) on the
    /// boundary facets inside the region.
    Traction {
        region: RegionSpec,
        traction: VectorSpec,
    },
    /// Pressure (Pa) on the deformed boundary facets inside the region,
    /// against the outward normal (positive pushes in).
    Pressure { region: RegionSpec, pressure: f64 },
    /// Acceleration (m/s^2) of every node, besides gravity.
    BodyAcceleration { acceleration: VectorSpec },
    /// A force (N; N/m in 2D) of fixed direction on each node of the
    /// region: a point load on a region or set of one node.
    NodalForce {
        region: RegionSpec,
        force: VectorSpec,
    },
}

/// The set `name` of `mesh`, or an error listing the sets there are.
fn mesh_set<'m, const D: usize>(
    mesh: &'m SimplexMesh<D>,
    name: &str,
    path: &str,
) -> LocatedResult<&'m MeshSet>
where
    Dim<D>: Spatial<D>,
{
    mesh.set(name).ok_or_else(|| {
        let known: Vec<String> = mesh.sets.iter().map(|s| format!("'{}'", s.name)).collect();
        at(
            format!("{path}.set"),
            if known.is_empty() {
                format!("no set '{name}': the mesh has no named sets (they come from a mesh file's physical groups, references or markers)")
            } else {
                format!("no set '{name}' in the mesh; its sets are {}", known.join(", "))
            },
        )
    })
}

/// Largest rotation between two keys of an expanded rotation motion.
const ROTATION_KEY_DEGREES: f64 = 2.0;
/// Largest rotation of a rotation motion (100 turns).
const MAX_ROTATION_DEGREES: f64 = 36_000.0;

impl RegionSpec {
    /// The region on `mesh`.
    pub(crate) fn build<const D: usize>(
        &self,
        mesh: &SimplexMesh<D>,
        path: &str,
    ) -> LocatedResult<Region<D>>
    where
        Dim<D>: Spatial<D>,
    {
        let node_count = mesh.node_count();
        Ok(match self {
            RegionSpec::All => Region::All,
            RegionSpec::Set(name) => {
                let set = mesh_set(mesh, name, path)?;
                if set.dimension + 1 == D {
                    Region::Facets {
                        nodes: set.nodes.clone(),
                        facets: set.facets.clone(),
                    }
                } else {
                    Region::Nodes(set.nodes.clone())
                }
            }
            RegionSpec::Nodes(list) => {
                if let Some((i, n)) = list
                    .iter()
                    .enumerate()
                    .find(|(_, &n)| n as usize >= node_count)
                {
                    return Err(at(
                        format!("{path}.nodes[{i}]"),
                        format!("node {n} does not exist: the mesh has {node_count} nodes"),
                    ));
                }
                let mut nodes = list.clone();
                nodes.sort_unstable();
                nodes.dedup();
                Region::Nodes(nodes)
            }
            RegionSpec::Box { min, max } => {
                let (lo, hi) = (
                    min.to::<D>(&format!("{path}.box.min"))?,
                    max.to::<D>(&format!("{path}.box.max"))?,
                );
                if (0..D).any(|k| lo[k] > hi[k]) {
                    return Err(at(
                        format!("{path}.box"),
                        format!("min {:?} exceeds max {:?}", lo.as_slice(), hi.as_slice()),
                    ));
                }
                Region::Box { min: lo, max: hi }
            }
            RegionSpec::HalfSpace { point, normal } => {
                let n = normal.to::<D>(&format!("{path}.half_space.normal"))?;
                if n.norm() == 0.0 {
                    return Err(at(format!("{path}.half_space.normal"), "normal is zero"));
                }
                Region::HalfSpace {
                    point: point.to::<D>(&format!("{path}.half_space.point"))?,
                    normal: n,
                }
            }
        })
    }
}

impl ConstraintSpec {
    /// The engine constraints (a rotation gives one per node) on `mesh`.
    pub(crate) fn build<const D: usize>(
        &self,
        mesh: &SimplexMesh<D>,
        path: &str,
    ) -> LocatedResult<Vec<Constraint<D>>>
    where
        Dim<D>: Spatial<D>,
    {
        let region = self.region.build::<D>(mesh, &format!("{path}.region"))?;
        let nodes = region.select_nodes(mesh);
        if nodes.is_empty() {
            return Err(at(format!("{path}.region"), "selects no nodes of the body"));
        }
        let axes = match &self.axes {
            None => [true; D],
            Some(list) => {
                let mut axes = [false; D];
                for (i, a) in list.iter().enumerate() {
                    let k = *a as usize;
                    if k >= D {
                        return Err(at(
                            format!("{path}.axes[{i}]"),
                            format!("axis z does not exist in a {D}D scene"),
                        ));
                    }
                    axes[k] = true;
                }
                if list.is_empty() {
                    return Err(at(format!("{path}.axes"), "lists no axis"));
                }
                axes
            }
        };
        let motion_path = format!("{path}.motion");
        let motion = match &self.motion {
            MotionSpec::Fixed => Motion::Fixed,
            MotionSpec::Linear { velocity } => Motion::Linear {
                velocity: velocity.to::<D>(&format!("{motion_path}.linear.velocity"))?,
            },
            MotionSpec::Sinusoid {
                amplitude,
                frequency,
            } => Motion::Sinusoid {
                amplitude: amplitude.to::<D>(&format!("{motion_path}.sinusoid.amplitude"))?,
                frequency: *frequency,
            },
            MotionSpec::Keyframes(keys) => Motion::Keyframes {
                keys: keys
                    .iter()
                    .enumerate()
                    .map(|(i, (t, v))| {
                        Ok((*t, v.to::<D>(&format!("{motion_path}.keyframes[{i}][1]"))?))
                    })
                    .collect::<LocatedResult<_>>()?,
            },
            MotionSpec::Rotation {
                center,
                axis,
                degrees,
                duration,
            } => {
                if self.axes.is_some() {
                    return Err(at(
                        format!("{path}.axes"),
                        "a rotation moves every axis; leave axes out",
                    ));
                }
                let rotation = RotationMotion::<D>::new(
                    center.to::<D>(&format!("{motion_path}.rotation.center"))?,
                    axis.as_ref(),
                    *degrees,
                    *duration,
                    &format!("{motion_path}.rotation"),
                )?;
                return Ok(nodes
                    .iter()
                    .map(|&n| Constraint {
                        nodes: vec![n],
                        axes,
                        motion: rotation.keyframes_for(&mesh.positions[n as usize]),
                    })
                    .collect());
            }
        };
        motion.validate().map_err(|e| engine_at(&motion_path, e))?;
        Ok(vec![Constraint {
            nodes,
            axes,
            motion,
        }])
    }
}

/// A rotation motion before it is expanded per node.
struct RotationMotion<const D: usize> {
    center: Vector<D>,
    /// Rotation per key and the key times.
    key_rotations: Vec<(f64, Matrix<D>)>,
}

impl<const D: usize> RotationMotion<D> {
    fn new(
        center: Vector<D>,
        axis: Option<&VectorSpec>,
        degrees: f64,
        duration: f64,
        path: &str,
    ) -> LocatedResult<Self> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(at(
                format!("{path}.duration"),
                format!("duration {duration} must be positive"),
            ));
        }
        // Keyframes every ROTATION_KEY_DEGREES per node: the range bounds their memory.
        if !(-MAX_ROTATION_DEGREES..=MAX_ROTATION_DEGREES).contains(&degrees) {
            return Err(at(
                format!("{path}.degrees"),
                format!("degrees {degrees} must be within ±{MAX_ROTATION_DEGREES} (100 turns)"),
            ));
        }
        let axis = rotation_axis::<D>(axis, path)?;
        let axis = Unit::new_normalize(axis);
        let keys = (degrees.abs() / ROTATION_KEY_DEGREES).ceil().max(1.0) as usize;
        let key_rotations = (0..=keys)
            .map(|k| {
                let s = k as f64 / keys as f64;
                let r = Rotation3::from_axis_angle(&axis, (degrees * s).to_radians());
                (duration * s, Matrix::<D>::from_fn(|i, j| r[(i, j)]))
            })
            .collect();
        Ok(Self {
            center,
            key_rotations,
        })
    }

    /// Keyframed offsets `R(t) (x - c) + c - x` of a node at rest position x.
    fn keyframes_for(&self, x: &Vector<D>) -> Motion<D> {
        let arm = x - self.center;
        Motion::Keyframes {
            keys: self
                .key_rotations
                .iter()
                .map(|(t, r)| (*t, r * arm - arm))
                .collect(),
        }
    }
}

impl LoadSpec {
    pub(crate) fn build<const D: usize>(
        &self,
        mesh: &SimplexMesh<D>,
        path: &str,
    ) -> LocatedResult<Load<D>>
    where
        Dim<D>: Spatial<D>,
    {
        let facets_in = |region: &RegionSpec, sub: &str| -> LocatedResult<_> {
            let region_path = format!("{path}.{sub}.region");
            if let RegionSpec::Set(name) = region {
                let set = mesh_set(mesh, name, &region_path)?;
                if set.dimension + 1 != D {
                    return Err(at(
                        format!("{region_path}.set"),
                        format!(
                            "set '{name}' is a group of dimension {}: a {sub} acts on boundary facets, a group of dimension {} ({} in {D}D)",
                            set.dimension,
                            D - 1,
                            if D == 3 { "surfaces" } else { "lines" }
                        ),
                    ));
                }
            }
            let built = region.build::<D>(mesh, &region_path)?;
            let facets = built.select_facets(mesh);
            if let Region::Facets { facets: listed, .. } = &built {
                let missing = listed.len() / D - facets.len();
                if missing > 0 {
                    return Err(at(
                        format!("{region_path}.set"),
                        format!("{missing} of the {} facets of the set are not on the boundary of the body", listed.len() / D),
                    ));
                }
            }
            if facets.is_empty() {
                return Err(at(region_path, "selects no boundary facets of the body"));
            }
            Ok(facets)
        };
        let load = match self {
            LoadSpec::Traction { region, traction } => Load::Traction {
                facets: facets_in(region, "traction")?,
                traction: traction.to::<D>(&format!("{path}.traction.traction"))?,
            },
            LoadSpec::Pressure { region, pressure } => Load::Pressure {
                facets: facets_in(region, "pressure")?,
                pressure: *pressure,
            },
            LoadSpec::NodalForce { region, force } => {
                let region_path = format!("{path}.nodal_force.region");
                let nodes = region.build::<D>(mesh, &region_path)?.select_nodes(mesh);
                if nodes.is_empty() {
                    return Err(at(region_path, "selects no nodes of the body"));
                }
                Load::NodalForce {
                    nodes,
                    force: force.to::<D>(&format!("{path}.nodal_force.force"))?,
                }
            }
            LoadSpec::BodyAcceleration { acceleration } => Load::BodyAcceleration {
                acceleration: acceleration
                    .to::<D>(&format!("{path}.body_acceleration.acceleration"))?,
            },
        };
        load.validate(mesh.node_count())
            .map_err(|e| engine_at(path, e))?;
        Ok(load)
    }
}
