//! The impulse solvers of the world step (DESIGN.md section 4, after
//! Guendelman, Bridson & Fedkiw 2003).
//!
//! Every participant is a solver body (`body.rs`): the rigid bodies
//! (indices `0..rigid_count`; static and kinematic ones with zero inverse
//! mass and inertia) followed by the surface nodes of the deformables that
//! collide. A contact (`row.rs`) is a point of body `a` near the surface of
//! rigid body `b`: the normal is the outward normal of `b`'s signed distance
//! field there, the gap the distance (negative when penetrating); the
//! impulse `j` goes to `a` and `-j` to `b` at the same world point, which
//! conserves total linear and angular momentum.
//!
//! Departure from the paper: contacts are found once per step
//! (`detection.rs`), at the positions of the start of the step, with a
//! speculative margin that covers the motion over the step; the passes then
//! use the linearised predicted gap `gap + dt v_n` instead of re-running
//! detection at predicted positions after every impulse. For bodies that
//! rotate little within a step the two agree to first order, and detection
//! runs once instead of once per pass.

use rustc_hash::FxHashMap;

use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::rigid::RigidSpace;
use crate::world::{Model, State};

use super::body::{Angular, SolverBody};
use super::broad_phase::SweepAndPrune;
use super::detection::Candidate;
use super::graph::{ContactGraph, UNSUPPORTED};
use super::memory::{ContactCarry, NarrowPhaseMemory};
use super::row::{Contact, ContactKey, Coupling};
use super::settings::SolverSettings;
use super::soft_surface::{soft_faces, SoftFace};
use crate::geometry::{Aabb, SignedDistance};

/// What the first side of a contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactBody {
    Rigid(usize),
    Node { body: usize, node: usize },
}

/// A contact of the last step, for output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint<const D: usize> {
    pub a: ContactBody,
    /// The rigid body whose surface the point is near.
    pub b: usize,
    pub point: Vector<D>,
    /// Outward normal of `b` at the contact (world axes).
    pub normal: Vector<D>,
    /// Signed distance at the start of the step (negative: penetration).
    pub gap: f64,
    /// Total impulse on `a` in the step (collision and contact passes);
    /// `b` received its opposite.
    pub impulse: Vector<D>,
}

/// Velocity change, as a fraction of `recovery_slop / dt`, below which an
/// iteration of shock propagation ends its level (see
/// `ContactSolver::shock_propagation`).
const SHOCK_TOLERANCE: f64 = 1e-5;

/// Scratch and results of the contact pipeline; reused between steps, so a
/// step allocates nothing once the buffers have grown.
#[derive(Debug, Clone)]
pub struct ContactSolver<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    /// Surface nodes of each deformable body (empty when it does not collide).
    pub(super) surface_nodes: Vec<Vec<u32>>,
    /// Boundary facets of the colliding deformable bodies, tested against
    /// rigid samples (`soft_surface.rs`).
    pub(super) faces: Vec<SoftFace<D>>,
    /// Per deformable body and node, the rigid body it is attached to
    /// (`u32::MAX`: none); a held node does not collide with its own body.
    pub(super) held_by: Vec<Vec<u32>>,
    /// Pairs of rigid bodies (lower index first, sorted) that a joint
    /// connects: they do not collide, the joint decides how they touch
    /// (an elbow's bones overlap at the hinge).
    pub(super) jointed_pairs: Vec<(u32, u32)>,
    pub(super) bodies: Vec<SolverBody<D>>,
    /// (deformable body, node) of solver bodies `rigid_count..`.
    pub(super) node_refs: Vec<(u32, u32)>,
    pub(super) rigid_count: usize,
    pub(super) rotations: Vec<Matrix<D>>,
    pub(super) boxes: Vec<Aabb<D>>,
    pub(super) box_owner: Vec<u32>,
    pub(super) unbounded: Vec<u32>,
    pub(super) sweep: SweepAndPrune,
    pub(super) pairs: Vec<(u32, u32)>,
    pub(super) contacts: Vec<Contact<D>>,
    /// Per sample of the body pair being tested: its world centre and the
    /// other body's signed distance there, when within the margin (scratch
    /// of the narrow phase, kept to avoid allocating in the step).
    pub(super) sample_hits: Vec<Option<(Vector<D>, SignedDistance<D>)>>,
    /// Contacts of rigid pairs kept from step to step (`memory.rs`).
    pub(super) memory: NarrowPhaseMemory<D>,
    pub(super) candidates: Vec<Candidate<D>>,
    /// Deepest-first sort keys of the candidates (see [`depth_order_key`]).
    sort_keys: Vec<u128>,
    /// World contact-pass impulses of the last step: the starting guess of
    /// this step's contact pass (warm start), found through `previous_index`
    /// (packed key to position; a hash map, as a sorted array's binary
    /// searches cost a pile of 4,000 contacts 0.3 ms a step).
    previous: Vec<(ContactKey, Vector<D>)>,
    previous_index: FxHashMap<u128, u32>,
    /// A warm start restored from a checkpoint, used by the next detection
    /// instead of the (then empty) contacts of the last step.
    restored: Option<Vec<(ContactKey, Vector<D>)>>,
    graph: ContactGraph,
    /// Impact correction per rigid body, added to its position after the drift.
    displacement: Vec<Vector<D>>,
    node_velocity_before: Vec<Vector<D>>,
    /// Per rigid body, the total normal impulse of its carried node
    /// contacts (scratch of [`Self::node_warm_start`]).
    support: Vec<f64>,
    /// Per deformable body, its node contacts with immovable bodies as
    max_penetration: f64,
    /// The rigid bodies (static half-spaces and obstacle surfaces) that
    /// meet the deformable nodes through the barrier of the implicit solve
    /// (`integrator/contact_term.rs`), not here; empty: none.
    pub(super) in_barrier: Vec<bool>,
}

impl<const D: usize> ContactSolver<D>
where
    Dim<D>: Spatial<D>,
{
    /// Leaves the contacts of deformable nodes with the rigid bodies
    /// flagged in `bodies` (`Model::barrier_obstacle_bodies`) to the
    /// barrier contact of the implicit solve.
    pub fn leave_to_barrier(&mut self, bodies: Vec<bool>) {
        self.in_barrier = bodies;
    }

    pub fn new(model: &Model<D>) -> Self {
        let surface_nodes: Vec<Vec<u32>> = model
            .deformables
            .iter()
            .zip(&model.deformable_contact)
            .map(|(body, contact)| {
                if contact.is_none() {
                    return Vec::new();
                }
                let mut nodes: Vec<u32> = body
                    .mesh
                    .boundary_facets()
                    .iter()
                    .flat_map(|f| f.nodes.iter().copied())
                    .collect();
                nodes.sort_unstable();
                nodes.dedup();
                nodes
            })
            .collect();
        let mut held_by: Vec<Vec<u32>> = model
            .deformables
            .iter()
            .map(|b| vec![u32::MAX; b.mesh.node_count()])
            .collect();
        for a in &model.attachments {
            for &n in &a.nodes {
                held_by[a.deformable][n as usize] = a.rigid as u32;
            }
        }
        let mut jointed_pairs: Vec<(u32, u32)> = model
            .joints
            .iter()
            .map(|j| {
                let (a, b) = (j.body_a as u32, j.body_b as u32);
                (a.min(b), a.max(b))
            })
            .collect();
        jointed_pairs.sort_unstable();
        jointed_pairs.dedup();
        Self {
            faces: soft_faces(model, &surface_nodes),
            surface_nodes,
            held_by,
            jointed_pairs,
            bodies: Vec::new(),
            node_refs: Vec::new(),
            rigid_count: 0,
            rotations: Vec::new(),
            boxes: Vec::new(),
            box_owner: Vec::new(),
            unbounded: Vec::new(),
            sweep: SweepAndPrune::default(),
            pairs: Vec::new(),
            contacts: Vec::new(),
            sample_hits: Vec::new(),
            memory: NarrowPhaseMemory::default(),
            candidates: Vec::new(),
            sort_keys: Vec::new(),
            previous: Vec::new(),
            previous_index: FxHashMap::default(),
            restored: None,
            graph: ContactGraph::default(),
            displacement: Vec::new(),
            node_velocity_before: Vec::new(),
            support: Vec::new(),
            max_penetration: 0.0,
            in_barrier: Vec::new(),
        }
    }

    /// Largest penetration depth among the contacts found at the start of
    /// the last step (0 when nothing penetrates).
    pub fn max_penetration(&self) -> f64 {
        self.max_penetration
    }

    /// Pairs of rigid bodies whose contacts the last step carried over from
    /// an earlier step's narrow phase instead of seeking them again
    /// (`memory.rs`).
    pub fn reused_pairs(&self) -> usize {
        self.memory.reused
    }

    pub fn contact_count(&self) -> usize {
        self.contacts.len()
    }

    /// The contacts of the last step with their total impulses.
    /// A rigid sample against a soft face (`a` rigid, `b` a node) is
    /// reported from the node's side, like every node contact: `a` the
    /// node, `b` the rigid body, the normal and impulse reversed.
    pub fn contacts(&self) -> impl Iterator<Item = ContactPoint<D>> + '_ {
        self.contacts.iter().map(|c| {
            let impulse = c.collision_impulse + c.contact_impulse();
            if c.b as usize >= self.rigid_count {
                ContactPoint {
                    a: self.contact_body(c.b),
                    b: c.a as usize,
                    point: c.point,
                    normal: -c.normal(),
                    gap: c.gap,
                    impulse: -impulse,
                }
            } else {
                ContactPoint {
                    a: self.contact_body(c.a),
                    b: c.b as usize,
                    point: c.point,
                    normal: c.normal(),
                    gap: c.gap,
                    impulse,
                }
            }
        })
    }

    /// Impact correction of rigid body `i` from the last collision pass.
    pub fn displacement(&self, i: usize) -> Vector<D> {
        self.displacement
            .get(i)
            .copied()
            .unwrap_or_else(Vector::<D>::zeros)
    }

    /// Whether rigid body `i` had a contact (within its reach) in the last step.
    pub fn in_contact(&self, i: usize) -> bool {
        self.bodies.get(i).is_some_and(|b| b.in_contact)
    }

    /// Pseudo-velocity and pseudo-angular velocity of rigid body `i` from
    /// the last penetration recovery (zero before any step).
    pub fn pseudo_velocity(&self, i: usize) -> (Vector<D>, Angular<D>) {
        self.bodies
            .get(i)
            .map_or((Vector::<D>::zeros(), Dim::<D>::angular_zero()), |b| {
                (b.pseudo_velocity, b.pseudo_omega)
            })
    }

    fn contact_body(&self, index: u32) -> ContactBody {
        let i = index as usize;
        if i < self.rigid_count {
            ContactBody::Rigid(i)
        } else {
            let (body, node) = self.node_refs[i - self.rigid_count];
            ContactBody::Node {
                body: body as usize,
                node: node as usize,
            }
        }
    }

    /// What the next step carries over from this one (see
    /// [`ContactCarry`]). Saving it with the State and restoring it with
    /// [`Self::set_carry`] makes a resumed run continue bitwise
    /// identically; taking it changes nothing.
    pub fn carry(&self) -> ContactCarry<D> {
        let warm_start = match &self.restored {
            Some(saved) => saved.clone(),
            None => self
                .contacts
                .iter()
                .map(|c| (c.key(), c.carried_impulse()))
                .collect(),
        };
        let mut carry = ContactCarry {
            warm_start,
            ..ContactCarry::default()
        };
        self.memory.save(&mut carry);
        carry
    }

    /// Replaces what the next step carries over (see [`Self::carry`]).
    pub fn set_carry(&mut self, carry: ContactCarry<D>) {
        self.memory.restore(&carry.pairs, &carry.candidates);
        self.restored = Some(carry.warm_start);
    }

    /// Finds the contacts of the coming step of length `dt` at the
    /// positions of `state` (solver bodies, broad phase, narrow phase), in
    /// deepest-first order, with last step's impulses as starting guesses
    /// and the levels of the contact graph.
    pub fn detect(&mut self, model: &Model<D>, state: &State<D>, dt: f64) {
        self.previous.clear();
        match self.restored.take() {
            Some(saved) => self.previous.extend(saved),
            None => self
                .previous
                .extend(self.contacts.iter().map(|c| (c.key(), c.carried_impulse()))),
        }
        self.previous_index.clear();
        self.previous_index.extend(
            self.previous
                .iter()
                .enumerate()
                .map(|(i, p)| (packed_key(p.0), i as u32)),
        );
        self.load_bodies(model, state, dt);
        self.find_pairs(model);
        self.candidates.clear();
        let face_base = self.bodies.len() as u32;
        self.begin_narrow_phase();
        let rigid = self.rigid_count as u32;
        for k in 0..self.pairs.len() {
            match self.pairs[k] {
                (f, rigid) | (rigid, f) if f >= face_base => {
                    self.face_contacts(model, rigid, (f - face_base) as usize);
                }
                (i, j) if i < rigid && j < rigid => self.rigid_pair_contacts(model, i, j),
                (i, j) => self.narrow_phase(model, i, j, 0.0),
            }
        }
        // Deepest first (creation order breaks ties): sort small keys, then
        // build each contact in its place.
        self.sort_keys.clear();
        self.sort_keys.extend(
            self.candidates
                .iter()
                .enumerate()
                .map(|(k, c)| depth_order_key(c.gap, k as u32)),
        );
        self.sort_keys.sort_unstable();
        self.contacts.clear();
        let (bodies, candidates) = (&self.bodies, &self.candidates);
        self.contacts.extend(self.sort_keys.iter().map(|&key| {
            let c = &candidates[key as u32 as usize];
            Contact::new(
                bodies, c.a, c.b, c.point, c.normal, c.gap, c.material, c.feature,
            )
        }));
        for c in self.contacts.iter_mut() {
            let (a_node, b_node) = (
                c.a as usize >= self.rigid_count,
                c.b as usize >= self.rigid_count,
            );
            if a_node != b_node && self.bodies[c.rigid_side(self.rigid_count)].inv_mass > 0.0 {
                c.coupling = Coupling::Carried;
            }
        }
        self.max_penetration = self.contacts.iter().map(|c| -c.gap).fold(0.0, f64::max);
        let groups = 1 + self.rigid_count + model.deformables.len();
        self.graph.assign(&mut self.contacts, &self.bodies, groups);
        self.displacement.clear();
        self.displacement
            .resize(self.rigid_count, Vector::<D>::zeros());
    }

    /// Collision pass (restitution) on the rigid-rigid contacts with
    /// restitution above zero, with the velocities of the start of the step: a contact whose predicted gap
    /// (with the force-updated velocity) is negative and which approaches
    /// gets `j n` with `j = -(1 + e) v_n / (n^T K n)` and Coulomb friction
    /// bounded by `mu j`. Writes the velocities back to `state`.
    pub fn collision_pass(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) {
        let settings = model.solver;
        let rigid = self.rigid_count as u32;
        for sweep in 0..settings.collision_iterations {
            let mut any = false;
            for k in 0..self.contacts.len() {
                let c = &self.contacts[k];
                // Inelastic collisions need no pass of their own: the
                // contact pass stops the same approach after the velocity
                // update (and resting contacts, the bulk of a pile, cost
                // nothing here).
                if c.a >= rigid || c.material.restitution == 0.0 {
                    continue;
                }
                let vn = c.relative_velocity(&self.bodies, 0);
                let (a, b) = (&self.bodies[c.a as usize], &self.bodies[c.b as usize]);
                let gravity = |body: &SolverBody<D>| {
                    if body.inv_mass > 0.0 {
                        model.gravity
                    } else {
                        Vector::<D>::zeros()
                    }
                };
                let an = c.normal().dot(&(gravity(a) - gravity(b)));
                if vn >= 0.0 || c.gap + dt * (vn + dt * an) >= 0.0 {
                    continue;
                }
                let e = c.material.restitution;
                let Some((impulse, _)) = c.solve(
                    &mut self.bodies,
                    &[0.0; D],
                    1.0,
                    c.material.friction,
                    |vn, mass| -(1.0 + e) * vn * mass,
                ) else {
                    continue;
                };
                let j = (0..D).fold(Vector::<D>::zeros(), |j, t| j + c.basis[t] * impulse[t]);
                let (gap, normal) = (c.gap, c.normal());
                let (ia, ib) = (c.a as usize, c.b as usize);
                self.contacts[k].collision_impulse += j;
                any = true;
                // Only where gravity presses the pair together (a body
                // against a static one): between two free bodies the
                // relative motion has no potential energy to keep
                // consistent, and moving them would change the total
                // angular momentum about the origin.
                if sweep == 0 && settings.impact_correction && e > 0.0 && gap > 0.0 && an < 0.0 {
                    self.record_impact_correction(ia, ib, &normal, (1.0 - e * e) * gap);
                }
            }
            if !any {
                break;
            }
        }
        // Gaps as seen after the impact corrections move the bodies.
        for c in self.contacts.iter_mut() {
            let shift = |i: u32| {
                self.displacement
                    .get(i as usize)
                    .copied()
                    .unwrap_or_else(Vector::<D>::zeros)
            };
            c.gap += c.basis[0].dot(&(shift(c.a) - shift(c.b)));
        }
        self.store_rigid(model, state);
    }

    /// Move bodies `a` and `b` towards each other by `depth` (split by
    /// inverse mass); per body keep the largest correction.
    ///
    /// Why `depth = (1 - e^2) gap`: the collision pass reverses the normal
    /// velocity at the gap `gap` where the collision was detected, not at
    /// contact. A ball reflected there with speed `e |v|` rises to
    /// `gap + e^2 v^2 / 2g`; reflected at contact with the speed it would
    /// have reached there (`v^2 + 2 g gap`) it rises to
    /// `e^2 (v^2 / 2g + gap)`. Lowering it by `(1 - e^2) gap` makes the
    /// bounce keep exactly the fraction `e^2` of the energy, whatever the
    /// gap; an elastic bounce (`e = 1`) needs no correction.
    fn record_impact_correction(&mut self, a: usize, b: usize, normal: &Vector<D>, depth: f64) {
        let (ma, mb) = (self.bodies[a].inv_mass, self.bodies[b].inv_mass);
        let total = ma + mb;
        for (index, share, sign) in [(a, ma / total, -1.0), (b, mb / total, 1.0)] {
            let d = normal * (sign * depth * share);
            if index < self.displacement.len() {
                let slot = &mut self.displacement[index];
                if share > 0.0 && d.norm_squared() > slot.norm_squared() {
                    *slot = d;
                }
            }
        }
    }

    /// Contact pass and shock propagation on all contacts, with the
    /// velocities after the forces (rigid kick, joints, deformable
    /// integration) taken from `state`. The target of a contact is the
    /// relative normal velocity that closes its gap exactly by the end of
    /// the step (`-gap/dt` when apart, 0 when already penetrating); sweep
    /// `k` of `n` applies the fraction `(k+1)/n` of the missing impulse
    /// (restitution ramped from -1 to 0). Impulses accumulate per contact,
    /// the normal one clamped at zero and the tangent one to the Coulomb
    /// cone. Writes velocities back; surface nodes also move by `dt` times
    /// their velocity change, so their end-of-step positions follow the
    /// corrected velocity.
    pub fn contact_pass(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) {
        self.reload_velocities(model, state);
        self.warm_start();
        let settings = model.solver;
        let n = settings.contact_iterations.max(1);
        for sweep in 0..n {
            let relaxation = (sweep + 1) as f64 / n as f64;
            for k in 0..self.contacts.len() {
                self.solve_contact(k, relaxation, dt, 0.0);
            }
        }
        if settings.shock_propagation {
            self.shock_propagation(settings.shock_iterations, dt, settings.recovery_slop);
        }
        self.penetration_recovery(&settings, dt);
        self.store_rigid(model, state);
        for (slot, &(body, node)) in self.node_refs.iter().enumerate() {
            let sb = &self.bodies[self.rigid_count + slot];
            let s = &mut state.deformables[body as usize];
            let before = self.node_velocity_before[slot];
            s.positions[node as usize] += (sb.velocity - before + sb.pseudo_velocity) * dt;
            s.velocities[node as usize] = sb.velocity;
        }
    }

    /// Applies the warm start of the contacts between deformable nodes and
    /// dynamic rigid bodies (a node against the rigid body's surface, or a
    /// rigid sample against a soft face) before the velocity update, and writes the
    /// velocities back to `state`, so the deformable integrator sees the
    /// weight of a rigid body resting on it. In backward Euler, adding
    /// `lambda / m` to a node's `v_n` shifts `x_hat = x_n + dt v_n` by
    /// `dt lambda / m`, which changes the incremental potential exactly as
    /// a dead load `lambda / dt` would; the contact pass then starts from
    /// this accumulated impulse and only corrects it. Applied after the
    /// velocity update instead (staggered), the elastic solve lags the load
    /// by a step and a heavy block over-compresses its soft support by
    /// O(dt^2): 41% at dt = 1/1000 s.
    ///
    /// An impulse the contact pass takes back from a node has already
    /// moved the rest of its body inside the elastic solve, so what is
    /// carried is kept to what the support must at least provide: the
    /// resting part of last step's impulse (not the part that stopped an
    /// approach, [`Contact::carried_impulse`]), and per rigid body a total
    /// normal impulse no larger than the body's weight over the step (its
    /// support when it rests on level ground; nothing without gravity).
    /// (Carrying the contacts with the ground too, bounded by the weight of
    /// the soft body, let a soft cube rock on the ground for good: a corner
    /// unloading keeps getting more than it needs. Under the implicit
    /// integrator those contacts are barrier contacts, `crate::ipc`.)
    pub fn node_warm_start(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) {
        if self.node_refs.is_empty() {
            return;
        }
        let g = model.gravity.norm();
        self.support.clear();
        self.support.resize(self.rigid_count, 0.0);
        for k in 0..self.contacts.len() {
            let c = &self.contacts[k];
            if c.coupling != Coupling::Carried {
                continue;
            }
            let mass = c.effective_mass(&self.bodies, 0);
            let vn = c.relative_velocity(&self.bodies, 0);
            let impact = if vn < 0.0 { -vn * mass } else { 0.0 };
            let impulse = self.warm_start_guess(c);
            let c = &mut self.contacts[k];
            c.impact_impulse = impact;
            c.impulse = impulse;
            self.support[c.rigid_side(self.rigid_count)] += impulse[0];
        }
        for k in 0..self.contacts.len() {
            let c = &self.contacts[k];
            if c.coupling != Coupling::Carried {
                continue;
            }
            let holder = c.rigid_side(self.rigid_count);
            let weight = g * dt / self.bodies[holder].inv_mass;
            let support = self.support[holder];
            let mut impulse = c.impulse;
            if support > weight {
                // Without gravity (weight 0) nothing is carried.
                impulse.iter_mut().for_each(|j| *j *= weight / support);
            }
            self.apply_warm_start(k, impulse);
            self.contacts[k].carried_normal = impulse[0];
        }
        self.store_rigid(model, state);
        for (slot, &(body, node)) in self.node_refs.iter().enumerate() {
            let sb = &self.bodies[self.rigid_count + slot];
            state.deformables[body as usize].velocities[node as usize] = sb.velocity;
        }
    }

    /// Applies the impulse each contact carried at the end of the last step
    /// as the starting point of the sweeps: resting contacts then converge
    /// over steps instead of restarting from zero every step (which lets a
    /// box creep down an incline it should stick to). Carried contacts
    /// already have theirs ([`Self::node_warm_start`]).
    fn warm_start(&mut self) {
        for k in 0..self.contacts.len() {
            if self.contacts[k].coupling == Coupling::Staggered {
                let impulse = self.warm_start_guess(&self.contacts[k]);
                self.apply_warm_start(k, impulse);
            }
        }
    }

    /// Last step's impulse of the contact with the same key, decomposed on
    /// this contact's basis and clamped to its cone (zero for a new contact).
    fn warm_start_guess(&self, c: &Contact<D>) -> [f64; D] {
        let key = c.key();
        let Some(&p) = self.previous_index.get(&packed_key(key)) else {
            return [0.0; D];
        };
        let j = self.previous[p as usize].1;
        let mut impulse: [f64; D] = std::array::from_fn(|d| c.basis[d].dot(&j));
        impulse[0] = impulse[0].max(0.0);
        clamp_to_cone(&mut impulse, c.material.friction);
        impulse
    }

    fn apply_warm_start(&mut self, k: usize, impulse: [f64; D]) {
        let c = &self.contacts[k];
        if impulse.iter().any(|&lambda| lambda != 0.0) {
            let j = (0..D).fold(Vector::<D>::zeros(), |j, d| j + c.basis[d] * impulse[d]);
            c.apply_world(&mut self.bodies, &j);
        }
        self.contacts[k].impulse = impulse;
    }

    /// Updates contact `k`; whether it changed the relative velocity of its
    /// bodies by more than `tolerance` along some direction (any change at
    /// all for a zero tolerance).
    fn solve_contact(&mut self, k: usize, relaxation: f64, dt: f64, tolerance: f64) -> bool {
        let c = &self.contacts[k];
        let target = (-c.gap / dt).min(0.0);
        let accumulated = c.impulse;
        let solved = c.solve(
            &mut self.bodies,
            &accumulated,
            relaxation,
            c.material.friction,
            |vn, mass| (accumulated[0] + relaxation * (target - vn) * mass).max(0.0),
        );
        let Some((impulse, mass)) = solved else {
            return false;
        };
        self.contacts[k].impulse = impulse;
        // A change of impulse `dl` changes the velocity by `dl / mass`.
        (0..D).any(|d| {
            let change = (impulse[d] - accumulated[d]).abs();
            change > 0.0 && change >= tolerance * mass[d]
        })
    }

    /// One sweep up the levels of the contact graph: the contacts of level
    /// `L` are solved with every body of a lower level frozen (infinitely
    /// massive), then level `L` is frozen.
    ///
    /// A level stops iterating early once an iteration changes no relative
    /// velocity by more than [`SHOCK_TOLERANCE`] of `slop / dt`: what is left
    /// would move its contacts by less than that fraction of the recovery
    /// slop over the step (and with no slop, once an iteration changes
    /// nothing, when the next ones could not either).
    fn shock_propagation(&mut self, iterations: usize, dt: f64, slop: f64) {
        let tolerance = SHOCK_TOLERANCE * slop / dt;
        for level in 1..=self.graph.top() {
            for _ in 0..iterations {
                let mut changed = false;
                for i in 0..self.graph.level(level).len() {
                    let k = self.graph.level(level)[i] as usize;
                    changed |= self.solve_contact(k, 1.0, dt, tolerance);
                }
                if !changed {
                    break;
                }
            }
            self.graph.freeze(&mut self.bodies, level as u32);
        }
        self.bodies.iter_mut().for_each(|b| b.frozen = false);
    }

    /// Penetration recovery by pseudo-velocities (split impulse, after
    /// Catto 2006): the velocity passes only keep contacts from
    /// penetrating further, so any penetration left by an unconverged sweep
    /// or by rotation would stay. A normal-only sweep on separate
    /// pseudo-velocities pushes the predicted end-of-step penetration beyond
    /// `recovery_slop` out at the rate `recovery_rate / dt`; the
    /// pseudo-velocities move the bodies in this step's position update and
    /// are then dropped, so recovery adds no kinetic energy. It runs up the
    /// contact-graph levels like shock propagation, each finished level
    /// frozen, so a body is only ever pushed away from its supports (a
    /// recovery that could push a lower box down lets a tall pyramid
    /// shake itself apart). Contacts of clusters not connected to a static
    /// body are left alone, so free collisions conserve linear and angular
    /// momentum exactly.
    fn penetration_recovery(&mut self, settings: &SolverSettings, dt: f64) {
        for body in self.bodies.iter_mut() {
            body.pseudo_velocity = Vector::<D>::zeros();
            body.pseudo_omega = Dim::<D>::angular_zero();
        }
        if settings.recovery_iterations == 0 || settings.recovery_rate == 0.0 {
            return;
        }
        for c in self.contacts.iter_mut() {
            c.pseudo_impulse = 0.0;
        }
        for level in 1..=self.graph.top() {
            for _ in 0..settings.recovery_iterations {
                let mut changed = false;
                for i in 0..self.graph.level(level).len() {
                    let k = self.graph.level(level)[i] as usize;
                    changed |= self.recover_contact(k, settings, dt);
                }
                // An iteration that changed nothing leaves the next ones
                // the same input: they would change nothing either.
                if !changed {
                    break;
                }
            }
            self.graph.freeze(&mut self.bodies, level as u32);
        }
        self.bodies.iter_mut().for_each(|b| b.frozen = false);
    }

    /// Updates the pseudo-impulse of contact `k`; whether it changed.
    fn recover_contact(&mut self, k: usize, settings: &SolverSettings, dt: f64) -> bool {
        let c = &self.contacts[k];
        debug_assert!(c.level != UNSUPPORTED);
        let mass = c.effective_mass(&self.bodies, 0);
        if mass == 0.0 {
            return false;
        }
        let real = c.relative_velocity(&self.bodies, 0);
        let depth = -(c.gap + dt * real) - settings.recovery_slop;
        let target = settings.recovery_rate * depth.max(0.0) / dt;
        let pseudo = c.relative_pseudo_velocity(&self.bodies);
        let total = (c.pseudo_impulse + (target - pseudo) * mass).max(0.0);
        if total == c.pseudo_impulse {
            return false;
        }
        c.apply_pseudo(&mut self.bodies, total - c.pseudo_impulse);
        self.contacts[k].pseudo_impulse = total;
        true
    }

    fn reload_velocities(&mut self, model: &Model<D>, state: &State<D>) {
        for (i, (body, s)) in model.rigid_bodies.iter().zip(&state.rigid).enumerate() {
            let sb = &mut self.bodies[i];
            sb.velocity = s.velocity;
            sb.omega = s.angular_velocity(&body.model);
            sb.angular_impulse = Dim::<D>::angular_zero();
        }
        self.node_velocity_before.clear();
        for (slot, &(body, node)) in self.node_refs.iter().enumerate() {
            let v = state.deformables[body as usize].velocities[node as usize];
            self.bodies[self.rigid_count + slot].velocity = v;
            self.node_velocity_before.push(v);
        }
    }

    fn store_rigid(&mut self, model: &Model<D>, state: &mut State<D>) {
        for (i, (body, s)) in model
            .rigid_bodies
            .iter()
            .zip(state.rigid.iter_mut())
            .enumerate()
        {
            if !body.model.is_dynamic() {
                continue;
            }
            let sb = &mut self.bodies[i];
            s.velocity = sb.velocity;
            s.angular_momentum += sb.angular_impulse;
            sb.angular_impulse = Dim::<D>::angular_zero();
        }
    }
}

/// A contact key as one integer.
#[inline]
fn packed_key((a, b, feature): ContactKey) -> u128 {
    (u128::from(a) << 64) | (u128::from(b) << 32) | u128::from(feature)
}

/// A sort key ordering candidates by gap (IEEE total order, deepest
/// first), then by index: the gap's bits mapped to an unsigned integer of
/// the same order, above the index.
#[inline]
fn depth_order_key(gap: f64, index: u32) -> u128 {
    let bits = gap.to_bits();
    let ordered = if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    };
    (u128::from(ordered) << 32) | u128::from(index)
}

/// Scales the tangent components of a contact impulse (basis components,
/// normal first) into the Coulomb cone of its normal component.
fn clamp_to_cone<const D: usize>(impulse: &mut [f64; D], friction: f64) {
    let limit = friction * impulse[0];
    let tangent2: f64 = impulse[1..].iter().map(|t| t * t).sum();
    if tangent2 > limit * limit {
        let scale = limit / tangent2.sqrt();
        impulse[1..].iter_mut().for_each(|t| *t *= scale);
    }
}
