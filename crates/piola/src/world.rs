//! The split of MuJoCo and Newton: an immutable [`Model`] and a mutable,
//! copyable [`State`]. Time advances only through [`crate::Simulation`] (the
//! coupled world step) or, for deformables alone, the integrators, as a
//! function of (Model, State, dt).

use crate::attachment::Attachment;
use crate::contact::{Collider, ContactMaterial, SolverSettings};
use crate::deformable::{DeformableDesc, DeformableModel, DeformableState};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::geometry::{Shape, SurfaceMesh, SurfaceSpatial};
use crate::io::point_field::PointField;
use crate::io::probe::Probe;
use crate::io::series::CellField;
use crate::io::vtk::VtuEncoding;
use crate::ipc::SoftContact;
use crate::rigid::MassProperties;
use crate::rigid::{Joint, RigidBodyModel, RigidBodyState, RigidSpace};

type Angular<const D: usize> = <Dim<D> as RigidSpace<D>>::Angular;

/// A rigid body of the world: its name, mass properties and kind, its
/// collision geometry (none: it collides with nothing) and its pose and
/// velocity at t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub name: String,
    pub model: RigidBodyModel<D>,
    pub collider: Option<Collider<D>>,
    pub initial: RigidBodyState<D>,
}

/// Everything that does not change during a run.
#[derive(Debug, Clone)]
pub struct Model<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub deformables: Vec<DeformableModel<D>>,
    /// Contact material of each deformable body's surface nodes; `None`
    /// (the default) keeps the body out of collision and contact.
    pub deformable_contact: Vec<Option<ContactMaterial>>,
    pub rigid_bodies: Vec<RigidBody<D>>,
    pub joints: Vec<Joint<D>>,
    /// Deformable nodes held to rigid bodies.
    pub attachments: Vec<Attachment<D>>,
    pub gravity: Vector<D>,
    pub solver: SolverSettings,
    /// Barrier contact between and within the deformable bodies that have
    /// a contact material (implicit integration only); `None`: off.
    pub soft_contact: Option<SoftContact>,
    /// The per-element arrays frames write besides the fixed ones.
    pub cell_fields: Vec<CellField>,
    /// How frames store their arrays.
    pub vtu_encoding: VtuEncoding,
    /// The point arrays the `.vtu` frames write besides displacement and
    /// velocity (scene `outputs.point_fields`; none by default).
    pub point_fields: Vec<PointField>,
    /// What `probes.csv` reads each frame.
    pub probes: Vec<Probe>,
}

/// Everything that evolves.
#[derive(Debug, PartialEq)]
pub struct State<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub time: f64,
    pub deformables: Vec<DeformableState<D>>,
    pub rigid: Vec<RigidBodyState<D>>,
}

/// `clone_from` copies field by field into the existing buffers: the step's
/// backup and its rollback then allocate nothing, and a State's node arrays
/// keep their addresses for as long as the body counts and node counts stay
/// the same (the Python bindings hand out NumPy views of them).
impl<const D: usize> Clone for State<D>
where
    Dim<D>: Spatial<D>,
{
    fn clone(&self) -> Self {
        Self {
            time: self.time,
            deformables: self.deformables.clone(),
            rigid: self.rigid.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.time = source.time;
        self.deformables.clone_from(&source.deformables);
        self.rigid.clone_from(&source.rigid);
    }
}

impl<const D: usize> Model<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(gravity: Vector<D>) -> Self {
        Self {
            deformables: Vec::new(),
            deformable_contact: Vec::new(),
            rigid_bodies: Vec::new(),
            joints: Vec::new(),
            attachments: Vec::new(),
            gravity,
            solver: SolverSettings::default(),
            soft_contact: None,
            cell_fields: CellField::DEFAULT.to_vec(),
            vtu_encoding: VtuEncoding::default(),
            point_fields: Vec::new(),
            probes: Vec::new(),
        }
    }

    /// A world of rigid bodies only, without colliders (body `k` is named
    /// `body{k}` and starts in `states[k]`), joined by `joints`.
    pub fn of_rigid_bodies(
        bodies: Vec<RigidBodyModel<D>>,
        states: Vec<RigidBodyState<D>>,
        joints: Vec<Joint<D>>,
        gravity: Vector<D>,
    ) -> Result<Self> {
        if bodies.len() != states.len() {
            return Err(PiolaError::InvalidInput(format!(
                "{} rigid bodies but {} initial states",
                bodies.len(),
                states.len()
            )));
        }
        let mut model = Self::new(gravity);
        for (k, (body, state)) in bodies.into_iter().zip(states).enumerate() {
            model.add_rigid_body(&format!("body{k}"), body, None, state)?;
        }
        for joint in joints {
            model.add_joint(joint)?;
        }
        Ok(model)
    }

    /// Precomputes and adds a deformable body; returns its index.
    pub fn add_deformable(&mut self, desc: DeformableDesc<D>) -> Result<usize> {
        self.deformables.push(DeformableModel::new(desc)?);
        self.deformable_contact.push(None);
        Ok(self.deformables.len() - 1)
    }

    /// Lets the surface nodes of deformable `body` collide with the rigid
    /// bodies, with the given surface material.
    pub fn enable_contact(&mut self, body: usize, material: ContactMaterial) -> Result<()> {
        material.validate()?;
        let slot = self.deformable_contact.get_mut(body).ok_or_else(|| {
            PiolaError::InvalidInput(format!("enable_contact: no deformable body {body}"))
        })?;
        *slot = Some(material);
        Ok(())
    }

    /// Adds a rigid body at the pose and velocity of `initial`; returns its index.
    pub fn add_rigid_body(
        &mut self,
        name: &str,
        model: RigidBodyModel<D>,
        collider: Option<Collider<D>>,
        initial: RigidBodyState<D>,
    ) -> Result<usize> {
        let finite = initial
            .position
            .iter()
            .chain(initial.velocity.iter())
            .all(|x| x.is_finite());
        if !finite {
            return Err(PiolaError::InvalidInput(format!(
                "rigid body '{name}': initial position and velocity must be finite"
            )));
        }
        self.rigid_bodies.push(RigidBody {
            name: name.to_string(),
            model,
            collider,
            initial,
        });
        Ok(self.rigid_bodies.len() - 1)
    }

    /// Adds a dynamic body of uniform `density` shaped as `shape` (centred
    /// on its centre of mass), colliding with `material`.
    pub fn add_dynamic_shape(
        &mut self,
        name: &str,
        shape: Shape<D>,
        density: f64,
        material: ContactMaterial,
        initial: RigidBodyState<D>,
    ) -> Result<usize> {
        let props = Dim::<D>::shape_mass_properties(&shape, density)
            .map_err(|e| PiolaError::InvalidInput(format!("rigid body '{name}': {e}")))?;
        let model = RigidBodyModel::from_mass_properties(&props)?;
        let collider = Collider::new(shape, material)
            .map_err(|e| PiolaError::InvalidInput(format!("rigid body '{name}': {e}")))?;
        self.add_rigid_body(name, model, Some(collider), initial)
    }

    /// Adds a static body whose collision geometry is a closed surface mesh
    /// (object space = world space at `position` / `orientation`), with its
    /// signed distance sampled at `resolution`: a concave bowl, a ring, any
    /// shape with no convex decomposition.
    pub fn add_static_mesh(
        &mut self,
        name: &str,
        surface: &SurfaceMesh<D>,
        resolution: f64,
        material: ContactMaterial,
        position: Vector<D>,
        orientation: <Dim<D> as RigidSpace<D>>::Orientation,
    ) -> Result<usize>
    where
        Dim<D>: SurfaceSpatial<D>,
    {
        let collider = Collider::from_surface(surface, resolution, material)
            .map_err(|e| PiolaError::InvalidInput(format!("rigid body '{name}': {e}")))?;
        self.add_rigid_body(
            name,
            RigidBodyModel::fixed(),
            Some(collider),
            RigidBodyState::at_rest(position, orientation),
        )
    }

    /// Adds a static body shaped as `shape` at `position` / `orientation`.
    pub fn add_static_shape(
        &mut self,
        name: &str,
        shape: Shape<D>,
        material: ContactMaterial,
        position: Vector<D>,
        orientation: <Dim<D> as RigidSpace<D>>::Orientation,
    ) -> Result<usize> {
        let collider = Collider::new(shape, material)
            .map_err(|e| PiolaError::InvalidInput(format!("rigid body '{name}': {e}")))?;
        self.add_rigid_body(
            name,
            RigidBodyModel::fixed(),
            Some(collider),
            RigidBodyState::at_rest(position, orientation),
        )
    }

    /// Adds a static ground named "ground": the half-space below the plane
    /// through the origin with unit normal `up`.
    pub fn add_ground(&mut self, up: Vector<D>, material: ContactMaterial) -> Result<usize> {
        self.add_static_shape(
            "ground",
            Shape::HalfSpace {
                normal: up,
                offset: 0.0,
            },
            material,
            Vector::<D>::zeros(),
            Dim::<D>::identity_orientation(),
        )
    }

    /// Adds a joint after checking that it names two distinct rigid bodies.
    pub fn add_joint(&mut self, joint: Joint<D>) -> Result<usize> {
        self.joints.push(joint);
        if let Err(e) = self.validate_joints() {
            self.joints.pop();
            return Err(e);
        }
        Ok(self.joints.len() - 1)
    }

    /// Joint indices must name two distinct rigid bodies.
    pub fn validate_joints(&self) -> Result<()> {
        let n = self.rigid_bodies.len();
        for (i, j) in self.joints.iter().enumerate() {
            if j.body_a >= n || j.body_b >= n || j.body_a == j.body_b {
                return Err(PiolaError::InvalidInput(format!(
                    "joint {i}: bodies ({}, {}) must be two distinct indices below {n}",
                    j.body_a, j.body_b
                )));
            }
        }
        Ok(())
    }

    /// Holds `nodes` of deformable body `deformable` to rigid body `rigid`
    /// at the points of the body where they are at t = 0 (the nodes' rest
    /// positions, the body's initial pose); returns the attachment's index.
    /// The body may be static (the nodes are then pinned where they are),
    /// kinematic or dynamic. The nodes become prescribed degrees of freedom
    /// of the deformable body (see [`crate::attachment`]).
    pub fn attach(&mut self, deformable: usize, nodes: Vec<u32>, rigid: usize) -> Result<usize> {
        let (Some(body), Some(bone)) = (
            self.deformables.get(deformable),
            self.rigid_bodies.get(rigid),
        ) else {
            return Err(PiolaError::InvalidInput(format!(
                "attach: deformable body {deformable} or rigid body {rigid} does not exist ({} and {} bodies)",
                self.deformables.len(),
                self.rigid_bodies.len()
            )));
        };
        let anchors = nodes
            .iter()
            .map(|&n| {
                body.mesh
                    .positions
                    .get(n as usize)
                    .map_or(Vector::<D>::repeat(f64::NAN), |x| {
                        bone.initial.object_point(x)
                    })
            })
            .collect();
        let attachment = Attachment {
            deformable,
            rigid,
            nodes,
            anchors,
        };
        attachment.validate(self)?;
        crate::attachment::mark_held(self, &attachment);
        self.attachments.push(attachment);
        Ok(self.attachments.len() - 1)
    }

    /// Every attachment names existing bodies and nodes, one anchor per
    /// node (the cheap part of [`Attachment::validate`], checked every step
    /// since the fields are public).
    pub fn check_attachment_indices(&self) -> Result<()> {
        for (i, a) in self.attachments.iter().enumerate() {
            let nodes = self
                .deformables
                .get(a.deformable)
                .map(|b| b.mesh.node_count());
            let fine = nodes.is_some_and(|count| a.nodes.iter().all(|&n| (n as usize) < count))
                && a.rigid < self.rigid_bodies.len()
                && a.anchors.len() == a.nodes.len();
            if !fine {
                return Err(PiolaError::InvalidInput(format!(
                    "attachment {i}: deformable {} / rigid {} / nodes or anchors out of range",
                    a.deformable, a.rigid
                )));
            }
        }
        Ok(())
    }

    /// The deformable bodies' free degrees of freedom: D per node, less
    /// the pinned and scripted axes (the order of an implicit step's
    /// Newton systems without contact).
    pub fn free_dofs(&self) -> usize {
        self.deformables
            .iter()
            .flat_map(|b| b.constrained_axes.iter())
            .map(|&mask| (0..D).filter(|k| mask & (1 << k) == 0).count())
            .sum()
    }

    /// All deformables at rest and the rigid bodies at their initial states, t = 0.
    pub fn initial_state(&self) -> State<D> {
        State {
            time: 0.0,
            deformables: self
                .deformables
                .iter()
                .map(DeformableState::at_rest)
                .collect(),
            rigid: self.rigid_bodies.iter().map(|b| b.initial).collect(),
        }
    }

    /// Barrier contact with its default settings for the deformable bodies
    /// that have a contact material (`None` if none has): `dhat`
    /// [`crate::ipc::SoftContact::DHAT_FRACTION`] of the diagonal of their
    /// bounding box, the stiffness adaptive.
    pub fn default_soft_contact(&self) -> Option<crate::ipc::SoftContact> {
        use crate::ipc::SoftContact;
        let bounds = self
            .deformables
            .iter()
            .zip(&self.deformable_contact)
            .filter(|(_, c)| c.is_some())
            .map(|(b, _)| crate::geometry::Aabb::around(b.mesh.positions.iter()))
            .reduce(|a, b| a.union(&b))?;
        Some(SoftContact {
            dhat: SoftContact::DHAT_FRACTION * bounds.diagonal(),
            stiffness: None,
            friction_velocity: SoftContact::FRICTION_VELOCITY,
            friction_iterations: SoftContact::FRICTION_ITERATIONS,
        })
    }

    /// The surfaces, in world space, of the static rigid bodies other than
    /// half-spaces: the barrier obstacles of barrier contact (half-spaces
    /// are exact ones, `integrator::implicit::barrier_obstacles`).
    pub fn obstacle_surfaces(&self) -> Vec<crate::ipc::RigidSurface<D>> {
        self.rigid_surfaces(|b| b.model.is_static())
            .into_iter()
            .map(|mut s| {
                let pose = &self.rigid_bodies[s.rigid_body].initial;
                s.vertices = s.vertices.iter().map(|v| pose.world_point(v)).collect();
                s
            })
            .collect()
    }

    /// The surfaces, in object space, of the rigid bodies that are degrees
    /// of freedom of the barrier's Newton solve: with barrier contact
    /// between deformable bodies with a contact material, every dynamic
    /// body with a bounded collider and no joint or attachment, and every
    /// kinematic body with a bounded collider, pulled to its scripted pose
    /// (`integrator/affine_body.rs`).
    pub fn barrier_rigid_surfaces(&self) -> Vec<crate::ipc::RigidSurface<D>> {
        if self.soft_contact.is_none() || self.deformable_contact.iter().all(Option::is_none) {
            return Vec::new();
        }
        self.rigid_surfaces(|b| !b.model.is_static())
            .into_iter()
            .filter(|s| !self.is_jointed(s.rigid_body))
            .collect()
    }

    /// Whether a joint or an attachment holds rigid body `i`.
    pub fn is_jointed(&self, i: usize) -> bool {
        self.joints.iter().any(|j| j.body_a == i || j.body_b == i)
            || self.attachments.iter().any(|a| a.rigid == i)
    }

    /// The object-space surfaces of the rigid bodies `keep` selects that
    /// have a bounded collider: a mesh collider gives the surface it was
    /// made from, a primitive its tessellation (`rigid::tessellation`: a
    /// sphere's icosphere lies within 1.2% of its radius).
    fn rigid_surfaces(
        &self,
        keep: impl Fn(&RigidBody<D>) -> bool,
    ) -> Vec<crate::ipc::RigidSurface<D>> {
        use crate::contact::ColliderGeometry;
        self.rigid_bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| keep(b))
            .filter_map(|(i, b)| {
                let collider = b.collider.as_ref()?;
                let (vertices, faces) = match (&collider.geometry, &collider.surface) {
                    (ColliderGeometry::Primitive(Shape::HalfSpace { .. }), _) => return None,
                    (ColliderGeometry::Grid(_), Some(surface)) => {
                        (surface.vertices().to_vec(), surface.faces().to_vec())
                    }
                    (ColliderGeometry::Grid(_), None) => return None,
                    (ColliderGeometry::Primitive(_), _) => {
                        let t = crate::rigid::tessellate(collider).ok()?;
                        (t.vertices, boundary_faces::<D>(&t.triangles))
                    }
                };
                Some(crate::ipc::RigidSurface {
                    rigid_body: i,
                    vertices,
                    faces,
                    friction: collider.material.friction,
                })
            })
            .collect()
    }

    /// Which rigid bodies meet the deformable bodies in contact through the
    /// barrier: the static half-spaces and the bodies of
    /// [`Self::obstacle_surfaces`] and [`Self::barrier_rigid_surfaces`].
    pub fn barrier_bodies(&self) -> Vec<bool> {
        let mut flags: Vec<bool> = self
            .rigid_bodies
            .iter()
            .map(|b| {
                b.model.is_static()
                    && b.collider.as_ref().is_some_and(|c| {
                        matches!(
                            c.geometry,
                            crate::contact::ColliderGeometry::Primitive(Shape::HalfSpace { .. })
                        )
                    })
            })
            .collect();
        for o in self
            .obstacle_surfaces()
            .into_iter()
            .chain(self.barrier_rigid_surfaces())
        {
            flags[o.rigid_body] = true;
        }
        flags
    }

    /// Why `state` cannot start a barrier-contact step, if it cannot: two
    /// contacting surfaces intersect, or a surface vertex is on or behind a
    /// static half-space. Gives the scene path of the offending body and a
    /// message naming both sides (bodies, and an element or node of each).
    pub fn separation_error(&self, state: &State<D>) -> Option<(String, String)> {
        use crate::ipc::SurfaceOwner;
        let (mesh, x) = self.contact_surface(state);
        if let Some(&(a, b)) = crate::ipc::intersection::face_intersections(&mesh, &x, 1).first() {
            let name = |f: usize| match mesh.face_owner(f) {
                SurfaceOwner::Rigid(r) | SurfaceOwner::Obstacle(r) => format!(
                    "rigid body '{}' (rigid_bodies[{r}], surface face {})",
                    self.rigid_bodies[r].name, mesh.face_element[f]
                ),
                SurfaceOwner::Body(body) => format!(
                    "body '{}' (bodies[{body}], element {})",
                    self.deformables[body].name, mesh.face_element[f]
                ),
            };
            return Some((
                "bodies".to_string(),
                format!(
                    "the surfaces of {} and {} intersect; barrier contact needs separated bodies",
                    name(a),
                    name(b)
                ),
            ));
        }
        for (n, offset, _) in crate::integrator::implicit::barrier_obstacles(self) {
            let Some(v) = x[..mesh.fixed_start]
                .iter()
                .position(|p| n.dot(p) <= offset)
            else {
                continue;
            };
            let (body, node) = mesh.vertices[v];
            let (place, what) = match mesh.vertex_owner(v as u32) {
                SurfaceOwner::Rigid(r) => (
                    format!("rigid_bodies[{r}]"),
                    format!(
                        "surface vertex {node} of rigid body '{}'",
                        self.rigid_bodies[r].name
                    ),
                ),
                _ => (
                    format!("bodies[{body}]"),
                    format!(
                        "node {node} of body '{}'",
                        self.deformables[body as usize].name
                    ),
                ),
            };
            return Some((
                place,
                format!(
                    "{what} starts inside a static half-space (normal {:?}); barrier contact needs bodies strictly outside it",
                    n.as_slice()
                ),
            ));
        }
        None
    }

    /// Pairs of surface faces of the deformable bodies with a contact
    /// material that intersect in `state` (away from shared corners): the
    /// independent check of contact (`crate::ipc::intersection`).
    pub fn surface_intersections(&self, state: &State<D>) -> usize {
        let (mesh, x) = self.contact_surface(state);
        crate::ipc::intersection::face_intersections(&mesh, &x, usize::MAX).len()
    }

    /// The barrier's active pairs in `state` (closer than its `dhat`), with
    /// their points and normals: the primitive pairs of the contact surface
    /// ([`crate::ipc::barrier_contacts`]), then each surface vertex near a
    /// static half-space (normal: the half-space's); none without barrier
    /// contact.
    pub fn barrier_contacts(&self, state: &State<D>) -> Vec<crate::ipc::BarrierContact<D>> {
        let Some(soft) = &self.soft_contact else {
            return Vec::new();
        };
        let (mesh, x) = self.contact_surface(state);
        let mut contacts = crate::ipc::barrier_contacts(&mesh, &x, soft.dhat);
        for (normal, offset, _) in crate::integrator::implicit::barrier_obstacles(self) {
            for p in &x[..mesh.fixed_start] {
                let distance = normal.dot(p) - offset;
                if distance > 0.0 && distance < soft.dhat {
                    contacts.push(crate::ipc::BarrierContact {
                        point: *p,
                        normal,
                        distance,
                    });
                }
            }
        }
        contacts
    }

    /// The surfaces of the deformable bodies with a contact material (vertex
    /// `(b, n)`: node n of `deformables[b]`) and, with barrier contact, the
    /// rigid bodies' ([`Self::barrier_rigid_surfaces`]) and the obstacle
    /// surfaces ([`Self::obstacle_surfaces`]).
    pub fn collision_mesh(&self) -> crate::ipc::CollisionMesh<D> {
        let bodies = (0..self.deformables.len()).filter(|&i| self.deformable_contact[i].is_some());
        let obstacles = if self.soft_contact.is_some() {
            self.obstacle_surfaces()
        } else {
            Vec::new()
        };
        crate::ipc::CollisionMesh::new(
            bodies.map(|i| (i, &self.deformables[i])),
            &self.barrier_rigid_surfaces(),
            &obstacles,
        )
    }

    /// [`Self::collision_mesh`] with its vertex positions in `state`.
    pub fn contact_surface(
        &self,
        state: &State<D>,
    ) -> (crate::ipc::CollisionMesh<D>, Vec<Vector<D>>) {
        let mesh = self.collision_mesh();
        let positions: Vec<&[Vector<D>]> = state
            .deformables
            .iter()
            .map(|s| s.positions.as_slice())
            .collect();
        let poses: Vec<_> = state
            .rigid
            .iter()
            .map(|r| (r.position, r.rotation_matrix()))
            .collect();
        let mut x = vec![Vector::<D>::zeros(); mesh.vertices.len()];
        mesh.gather(&positions, &poses, &mut x);
        (mesh, x)
    }

    /// Kinetic energy: `sum m v^2 / 2` over nodes plus the translational and
    /// rotational energy of the dynamic rigid bodies.
    pub fn kinetic_energy(&self, state: &State<D>) -> f64 {
        self.sum_over_nodes(state, |m, _, v| 0.5 * m * v.norm_squared())
            + self
                .rigid_bodies
                .iter()
                .zip(&state.rigid)
                .map(|(b, s)| s.kinetic_energy(&b.model))
                .sum::<f64>()
    }

    /// Elastic (passive strain) energy of all bodies, at activation 0.
    pub fn elastic_energy(&self, state: &State<D>) -> f64 {
        self.deformables
            .iter()
            .zip(&state.deformables)
            .map(|(b, s)| b.elastic_energy(&s.positions))
            .sum()
    }

    /// The active muscle energy of all bodies
    /// ([`DeformableModel::active_energy`]): with the elastic energy, the
    /// stored energy whose gradient the forces are.
    pub fn active_energy(&self, state: &State<D>) -> f64 {
        self.deformables
            .iter()
            .zip(&state.deformables)
            .map(|(b, s)| b.active_energy(&s.positions, &s.activations))
            .sum()
    }

    /// Gravitational potential energy `-sum m g . x` (nodes and dynamic
    /// rigid bodies; static and kinematic bodies do not count).
    pub fn gravitational_energy(&self, state: &State<D>) -> f64 {
        self.sum_over_nodes(state, |m, x, _| -m * self.gravity.dot(x))
            + self
                .rigid_bodies
                .iter()
                .zip(&state.rigid)
                .filter(|(b, _)| b.model.is_dynamic())
                .map(|(b, s)| -b.model.mass * self.gravity.dot(&s.position))
                .sum::<f64>()
    }

    /// `sum f(m, x, v)` over every node of every deformable body, in order.
    fn sum_over_nodes(
        &self,
        state: &State<D>,
        f: impl Fn(f64, &Vector<D>, &Vector<D>) -> f64,
    ) -> f64 {
        self.deformables
            .iter()
            .zip(&state.deformables)
            .flat_map(|(b, s)| b.mass.iter().zip(&s.positions).zip(&s.velocities))
            .map(|((m, x), v)| f(*m, x, v))
            .sum()
    }

    /// Total linear momentum of the nodes and the dynamic rigid bodies.
    pub fn linear_momentum(&self, state: &State<D>) -> Vector<D> {
        let mut p = Vector::<D>::zeros();
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            for (m, v) in b.mass.iter().zip(&s.velocities) {
                p += v * *m;
            }
        }
        for (b, s) in self.rigid_bodies.iter().zip(&state.rigid) {
            p += s.momentum(&b.model);
        }
        p
    }

    /// Total angular momentum about the origin, as the D(D-1)/2 independent
    /// components of `sum m (x ⊗ v - v ⊗ x)` plus the rigid bodies' `x × p + L`:
    /// (L_z) in 2D, (L_x, L_y, L_z) in 3D.
    pub fn angular_momentum(&self, state: &State<D>) -> Vec<f64> {
        let mut l = crate::dim::Matrix::<D>::zeros();
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            for ((m, x), v) in b.mass.iter().zip(&s.positions).zip(&s.velocities) {
                l += (x * v.transpose() - v * x.transpose()) * *m;
            }
        }
        // Component (i, j) of x v^T - v x^T is (x × v) along the axis normal to i, j.
        let mut components = if D == 2 {
            vec![l[(0, 1)]]
        } else {
            vec![l[(1, 2)], l[(2, 0)], l[(0, 1)]]
        };
        let rigid = self.rigid_bodies.iter().zip(&state.rigid).fold(
            Dim::<D>::angular_zero(),
            |acc: Angular<D>, (b, s)| {
                acc + s.angular_momentum_about(&b.model, &Vector::<D>::zeros())
            },
        );
        for (k, c) in components.iter_mut().enumerate() {
            *c += Dim::<D>::angular_component(&rigid, k);
        }
        components
    }

    /// Checks that every state quantity is finite (the time, each node's
    /// position and velocity, each element's activation, each rigid body's
    /// position, orientation, velocity, angular momentum and the angular
    /// velocity derived from it), naming the first that is not.
    pub fn check_finite(&self, state: &State<D>) -> Result<()> {
        let fail = |quantity, location: String| {
            Err(PiolaError::NonFinite {
                quantity,
                location,
                time: state.time,
            })
        };
        if !state.time.is_finite() {
            return fail("time", "the state".into());
        }
        let finite = |v: &Vector<D>| v.iter().all(|c| c.is_finite());
        for (b, s) in self.deformables.iter().zip(&state.deformables) {
            if let Some(n) = s.positions.iter().position(|x| !finite(x)) {
                return fail("position", format!("body '{}' node {n}", b.name));
            }
            if let Some(n) = s.velocities.iter().position(|v| !finite(v)) {
                return fail("velocity", format!("body '{}' node {n}", b.name));
            }
            if let Some(e) = s.activations.iter().position(|a| !a.is_finite()) {
                return fail("activation", format!("body '{}' element {e}", b.name));
            }
        }
        let angular_finite = |w: &Angular<D>| {
            (0..Dim::<D>::ANGULAR_DIM).all(|k| Dim::<D>::angular_component(w, k).is_finite())
        };
        for (b, s) in self.rigid_bodies.iter().zip(&state.rigid) {
            let location = || format!("rigid body '{}'", b.name);
            if !finite(&s.position) {
                return fail("position", location());
            }
            if !Dim::<D>::quaternion_wxyz(&s.orientation)
                .iter()
                .all(|c| c.is_finite())
            {
                return fail("orientation", location());
            }
            if !finite(&s.velocity) {
                return fail("velocity", location());
            }
            if !angular_finite(&s.angular_momentum) {
                return fail("angular momentum", location());
            }
            if !angular_finite(&s.angular_velocity(&b.model)) {
                return fail("angular velocity", location());
            }
        }
        Ok(())
    }
}

impl Model<3> {
    /// Adds a dynamic body of uniform `density` bounded by the closed
    /// triangle mesh `surface` (any position: it is re-centred on its
    /// centre of mass, which `initial.position` then places), colliding
    /// through a signed distance grid of spacing `resolution`.
    pub fn add_dynamic_mesh(
        &mut self,
        name: &str,
        surface: &SurfaceMesh<3>,
        density: f64,
        resolution: f64,
        material: ContactMaterial,
        initial: RigidBodyState<3>,
    ) -> Result<usize> {
        let fail = |e: PiolaError| PiolaError::InvalidInput(format!("rigid body '{name}': {e}"));
        let triangles: Vec<[usize; 3]> = (0..surface.face_count())
            .map(|f| {
                let t = surface.face(f);
                [t[0] as usize, t[1] as usize, t[2] as usize]
            })
            .collect();
        let props =
            MassProperties::triangle_mesh(density, surface.vertices(), &triangles).map_err(fail)?;
        let centred: Vec<Vector<3>> = surface
            .vertices()
            .iter()
            .map(|v| v - props.center_of_mass)
            .collect();
        let centred = SurfaceMesh::new(centred, surface.faces().to_vec()).map_err(fail)?;
        let model = RigidBodyModel::dynamic(props.mass, props.inertia).map_err(fail)?;
        let collider = Collider::from_surface(&centred, resolution, material).map_err(fail)?;
        self.add_rigid_body(name, model, Some(collider), initial)
    }
}

/// The boundary faces of a tessellation: its triangles in 3D, in 2D the
/// edges of its filled triangles that no other triangle shares.
fn boundary_faces<const D: usize>(triangles: &[[u32; 3]]) -> Vec<u32> {
    if D == 3 {
        return triangles.iter().flatten().copied().collect();
    }
    let mut count = std::collections::BTreeMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .filter(|&(a, b)| count[&(a.min(b), a.max(b))] == 1)
        .flat_map(|(a, b)| [a, b])
        .collect()
}
