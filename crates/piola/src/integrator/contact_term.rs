//! The barrier contact term of a Newton minimisation over several bodies
//! (IPC, Li et al. 2020; `crate::ipc`): its energy, gradient and projected
//! Hessian blocks over the candidate pairs, the collision-free step bound of
//! the line search (additive CCD), and the adaptive barrier stiffness.

use std::time::Instant;

use rayon::prelude::*;

use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::ipc::barrier::{barrier, barrier_first_derivative, barrier_second_derivative};
use crate::ipc::ccd::{additive_ccd, CONSERVATIVE_RESCALING};
use crate::ipc::distance::{closest_vector_weights, distance_squared};
use crate::ipc::friction::tangential;
use crate::ipc::potential::project_psd;
use crate::ipc::{
    count_nearest_in_patches, find_candidates, BarrierPotential, Candidate, CollisionMesh, Local,
    ObstacleTrees, SoftContact,
};

/// Barrier contact among the bodies of one minimisation.
pub(crate) struct ContactTerm<'a, const D: usize> {
    /// The bodies' boundary surfaces: vertex `(b, n)` is node n of the b-th
    /// body of the minimisation.
    pub mesh: &'a CollisionMesh<D>,
    /// The barrier's reach (m).
    pub dhat: f64,
    /// A fixed barrier stiffness, or `None` for the adaptive one.
    pub stiffness: Option<f64>,
    /// Static half-spaces `{x : n.x <= offset}` as `(n, offset, mu)`, unit
    /// `n`: obstacles every surface vertex is kept out of (the ground), with
    /// the friction coefficient of their contact material.
    pub obstacles: &'a [(Vector<D>, f64, f64)],
    /// The friction coefficient of each body's contact material.
    pub friction: &'a [f64],
    /// The positions friction's displacement is measured from (the step's
    /// start), concatenated.
    pub step_start: &'a [Vector<D>],
    /// The positions its normal forces, tangent planes and closest points
    /// are frozen at (the step's start, then the last solution).
    pub lag_at: &'a [Vector<D>],
    /// The tangential displacement over which friction rises to its full
    /// value: `eps_v dt` (IPC's smoothing).
    pub friction_eps: f64,
}

impl<'a, const D: usize> ContactTerm<'a, D> {
    /// The barrier of `contact` with no friction frozen: what CCD checks a
    /// motion against (friction is read only inside a minimisation).
    pub fn frictionless(
        mesh: &'a CollisionMesh<D>,
        contact: &SoftContact,
        obstacles: &'a [(Vector<D>, f64, f64)],
        friction: &'a [f64],
    ) -> Self {
        Self {
            mesh,
            dhat: contact.dhat,
            stiffness: contact.stiffness,
            obstacles,
            friction,
            step_start: &[],
            lag_at: &[],
            friction_eps: 0.0,
        }
    }
}

/// Lagged friction of a contact (a surface pair, or a vertex on a static
/// half-space): the pair's relative position `r = sum_a w_a x_a` (the
/// closest-point weights at the lagged state) moves over the step by
/// `r - r_start`; projected on the lagged tangent plane, that sliding is
/// resisted by `mu lambda f0(|P (r - r_start)|)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrictionContact<const D: usize> {
    /// Collision-mesh vertices and their weights; `count` of them are used.
    vertices: [u32; 4],
    weights: [f64; 4],
    count: usize,
    /// Tangent projector `I - n n^T`.
    projector: Matrix<D>,
    mu_lambda: f64,
    /// `sum_a w_a x_a` at the step's start.
    start: Vector<D>,
}

/// A surface vertex against a static half-space: its squared distance
/// `s^2`, `s = n.x - offset`, and the barrier of it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Obstacle<const D: usize> {
    normal: Vector<D>,
    offset: f64,
}

impl<const D: usize> Obstacle<D> {
    fn gap(&self, x: &Vector<D>) -> f64 {
        self.normal.dot(x) - self.offset
    }
}

/// Where a collision-mesh vertex is, in terms of the minimisation's nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Embedding<const D: usize> {
    /// A deformable body's node.
    Node(usize),
    /// `t + A p` of an affine body (`affine_body.rs`): t is node `offset`,
    /// column k of A node `offset + 1 + k`, p the object-space `point`.
    Affine { offset: usize, point: Vector<D> },
    /// An obstacle vertex, which never moves.
    Fixed(Vector<D>),
}

impl<const D: usize> Embedding<D> {
    #[inline]
    fn position(&self, x: &[Vector<D>]) -> Vector<D> {
        match *self {
            Self::Node(n) => x[n],
            Self::Affine { offset, point } => {
                let mut p = x[offset];
                for k in 0..D {
                    p += x[offset + 1 + k] * point[k];
                }
                p
            }
            Self::Fixed(p) => p,
        }
    }

    /// The vertex's motion for the nodes' motion `dx` (linear in it).
    #[inline]
    fn displacement(&self, dx: &[Vector<D>]) -> Vector<D> {
        match self {
            Self::Fixed(_) => Vector::<D>::zeros(),
            Self::Node(_) | Self::Affine { .. } => self.position(dx),
        }
    }

    fn is_fixed(&self) -> bool {
        matches!(self, Self::Fixed(_))
    }

    /// Calls `f(node, weight)` for each node the vertex's position is the
    /// weighted sum of (none for an obstacle vertex).
    #[inline]
    fn for_each_node(&self, mut f: impl FnMut(usize, f64)) {
        match *self {
            Self::Node(n) => f(n, 1.0),
            Self::Affine { offset, point } => {
                f(offset, 1.0);
                for k in 0..D {
                    f(offset + 1 + k, point[k]);
                }
            }
            Self::Fixed(_) => {}
        }
    }
}

/// Adds the vertex gradient `g` of vertex `v` to the nodes' `grad`.
fn scatter<const D: usize>(
    embedding: &[Embedding<D>],
    v: u32,
    g: &Vector<D>,
    grad: &mut [Vector<D>],
) {
    embedding[v as usize].for_each_node(|n, w| grad[n] += g * w);
}

/// Calls `block(node_a, node_b, w_a w_b h)` for the vertex block `h`
/// joining vertices `a` and `b`.
fn spread_block<const D: usize>(
    embedding: &[Embedding<D>],
    a: u32,
    b: u32,
    h: &Matrix<D>,
    block: &mut impl FnMut(usize, usize, &Matrix<D>),
) {
    embedding[a as usize].for_each_node(|na, wa| {
        embedding[b as usize].for_each_node(|nb, wb| {
            if wa * wb == 1.0 {
                block(na, nb, h);
            } else {
                block(na, nb, &(h * (wa * wb)));
            }
        });
    });
}

/// Scale of the smallest barrier stiffness relative to the node mass
/// (IPC's supplement, section 4.3: kappa_min = 1e11 m / (4 d0 b''(d0))).
const STIFFNESS_SCALE: f64 = 1e11;
/// The adaptive stiffness stays within this factor of its minimum.
const STIFFNESS_RANGE: f64 = 100.0;
/// Distances below this fraction of the scene's size count as "too close"
/// when deciding to stiffen the barrier.
const CLOSE: f64 = 1e-9;

/// What the contact term keeps between the evaluations of a minimisation.
pub(crate) struct ContactScratch<const D: usize> {
    /// Each mesh vertex in terms of the nodes (over the concatenated bodies).
    embedding: Vec<Embedding<D>>,
    fixed_start: usize,
    /// Mesh vertex positions at the current point and at a trial point.
    pub x0: Vec<Vector<D>>,
    pub x1: Vec<Vector<D>>,
    /// Pairs that may come within `dhat` on the current search segment.
    pub candidates: Vec<Candidate>,
    /// The obstacles' trees for the broad phase, built at the first query.
    obstacle_trees: Option<ObstacleTrees<D>>,
    /// Which candidates enter the potential at `x1` (`count_nearest_in_patches`).
    counted: Vec<bool>,
    /// Per candidate, its squared distance at the latest evaluation.
    distances: Vec<f64>,
    /// The counted candidates within `dhat` then, in candidate order.
    active: Vec<u32>,
    /// The active pairs' barrier gradients, or Hessians, at the latest
    /// gradient, or Hessian, evaluation.
    pair_gradients: Vec<[Vector<D>; 4]>,
    pair_hessians: Vec<[[Matrix<D>; 4]; 4]>,
    pub barrier: BarrierPotential,
    stiffness_max: f64,
    /// Smallest squared distance over the candidates at the last accepted point.
    min_distance: f64,
    /// The diagonal of the bodies' surfaces' bounding box at the start
    /// (obstacles left out: their extent is not the scene's scale).
    size: f64,
    /// The static half-spaces of the minimisation.
    obstacles: Vec<Obstacle<D>>,
    /// The lagged friction of the pairs and of the vertices touching an
    /// obstacle, and its smoothing.
    friction: Vec<FrictionContact<D>>,
    friction_eps: f64,
    /// Wall time (s) in the contact terms and in CCD since `start`.
    contact_seconds: f64,
    ccd_seconds: f64,
}

impl<const D: usize> ContactScratch<D>
where
    Dim<D>: Spatial<D>,
{
    /// The scratch of `mesh`, whose body b's nodes start at
    /// `node_offsets[b]` and whose rigid body k's affine nodes at
    /// `affine_offsets[k]` in the concatenated nodes.
    pub fn new(mesh: &CollisionMesh<D>, node_offsets: &[usize], affine_offsets: &[usize]) -> Self {
        Self {
            embedding: mesh
                .vertices
                .iter()
                .enumerate()
                .map(|(v, &(b, n))| {
                    if mesh.is_fixed(v as u32) {
                        Embedding::Fixed(mesh.fixed[v - mesh.fixed_start])
                    } else if v >= mesh.rigid_start {
                        Embedding::Affine {
                            offset: affine_offsets[b as usize],
                            point: mesh.rigid_points[v - mesh.rigid_start],
                        }
                    } else {
                        Embedding::Node(node_offsets[b as usize] + n as usize)
                    }
                })
                .collect(),
            fixed_start: mesh.fixed_start,
            x0: vec![Vector::<D>::zeros(); mesh.vertices.len()],
            x1: vec![Vector::<D>::zeros(); mesh.vertices.len()],
            candidates: Vec::new(),
            obstacle_trees: None,
            counted: Vec::new(),
            distances: Vec::new(),
            active: Vec::new(),
            pair_gradients: Vec::new(),
            pair_hessians: Vec::new(),
            barrier: BarrierPotential {
                dhat: 0.0,
                stiffness: 0.0,
            },
            stiffness_max: 0.0,
            min_distance: f64::INFINITY,
            size: 0.0,
            obstacles: Vec::new(),
            friction: Vec::new(),
            friction_eps: 0.0,
            contact_seconds: 0.0,
            ccd_seconds: 0.0,
        }
    }

    /// Wall time (s) in the contact terms and in CCD since `start`.
    pub fn times(&self) -> (f64, f64) {
        (self.contact_seconds, self.ccd_seconds)
    }

    /// The broad phase's pairs of `mesh` at `x0` (to `x1`) within `dhat`,
    /// with the obstacles' trees built once.
    fn find_candidates(
        &mut self,
        mesh: &CollisionMesh<D>,
        x0: &[Vector<D>],
        x1: Option<&[Vector<D>]>,
        dhat: f64,
    ) -> Vec<Candidate> {
        if self
            .obstacle_trees
            .as_ref()
            .is_none_or(|t| t.margin() != dhat)
        {
            self.obstacle_trees = Some(ObstacleTrees::new(mesh, x0, dhat));
        }
        let trees = self.obstacle_trees.as_ref().expect("built above");
        find_candidates(mesh, x0, x1, trees)
    }

    fn gather(&self, x: &[Vector<D>], out: &mut [Vector<D>]) {
        for (o, e) in out.iter_mut().zip(&self.embedding) {
            *o = e.position(x);
        }
    }

    /// The candidates at `x` alone (pairs within `dhat` of each other's boxes).
    pub fn find_at(&mut self, term: &ContactTerm<'_, D>, x: &[Vector<D>]) {
        let began = Instant::now();
        let mut x0 = std::mem::take(&mut self.x0);
        self.gather(x, &mut x0);
        self.candidates = self.find_candidates(term.mesh, &x0, None, term.dhat);
        self.x0 = x0;
        self.contact_seconds += began.elapsed().as_secs_f64();
    }

    /// The candidates along the segment from `x` to `x + dx`, and the
    /// largest fraction of the segment, at most 1, that keeps every pair
    /// apart (additive CCD).
    pub fn step_bound(
        &mut self,
        term: &ContactTerm<'_, D>,
        x: &[Vector<D>],
        dx: &[Vector<D>],
    ) -> f64 {
        let (x0, x1, ccd_began) = self.sweep(term, x, dx);
        let mut bound = 1.0f64;
        for c in &self.candidates {
            let t = additive_ccd(c.kind, &c.points(&x0), &c.points(&x1), 0.0, bound);
            bound = bound.min(t);
        }
        // A vertex moving towards a half-space along a line: its gap is
        // linear in t, so it keeps (1 - s) of its gap up to an exact time.
        for o in &self.obstacles {
            for (p0, p1) in x0[..self.fixed_start].iter().zip(&x1[..self.fixed_start]) {
                let (s0, s1) = (o.gap(p0), o.gap(p1));
                if s1 < (1.0 - CONSERVATIVE_RESCALING) * s0 {
                    bound = bound.min(CONSERVATIVE_RESCALING * s0 / (s0 - s1));
                }
            }
        }
        self.x0 = x0;
        self.x1 = x1;
        self.ccd_seconds += ccd_began.elapsed().as_secs_f64();
        bound
    }

    /// The broad phase of the motion `dx` from `x`: the candidates of the
    /// swept boxes, and the mesh vertices at both ends.
    fn sweep(
        &mut self,
        term: &ContactTerm<'_, D>,
        x: &[Vector<D>],
        dx: &[Vector<D>],
    ) -> (Vec<Vector<D>>, Vec<Vector<D>>, Instant) {
        let began = Instant::now();
        self.set_obstacles(term);
        let (mut x0, mut x1) = (std::mem::take(&mut self.x0), std::mem::take(&mut self.x1));
        self.gather(x, &mut x0);
        for ((o, p), e) in x1.iter_mut().zip(&x0).zip(&self.embedding) {
            *o = p + e.displacement(dx);
        }
        self.candidates = self.find_candidates(term.mesh, &x0, Some(&x1), term.dhat);
        let ccd_began = Instant::now();
        self.contact_seconds += (ccd_began - began).as_secs_f64();
        (x0, x1, ccd_began)
    }

    /// Marks in `touched` (per node) the nodes of every vertex of a pair
    /// that the whole motion `dx` from `x` would bring into contact, and
    /// of every vertex it would take into a half-space; returns whether it
    /// marked any.
    pub fn mark_colliding(
        &mut self,
        term: &ContactTerm<'_, D>,
        x: &[Vector<D>],
        dx: &[Vector<D>],
        touched: &mut [bool],
    ) -> bool {
        let (x0, x1, ccd_began) = self.sweep(term, x, dx);
        let mut any = false;
        let embedding = &self.embedding;
        let mut mark = |v: u32| {
            embedding[v as usize].for_each_node(|n, _| touched[n] = true);
            any = true;
        };
        for c in &self.candidates {
            if additive_ccd(c.kind, &c.points(&x0), &c.points(&x1), 0.0, 1.0) < 1.0 {
                c.vertices.iter().for_each(|&v| mark(v));
            }
        }
        for o in &self.obstacles {
            for (v, (p0, p1)) in x0[..self.fixed_start]
                .iter()
                .zip(&x1[..self.fixed_start])
                .enumerate()
            {
                let (s0, s1) = (o.gap(p0), o.gap(p1));
                if s1 < (1.0 - CONSERVATIVE_RESCALING) * s0 {
                    mark(v as u32);
                }
            }
        }
        self.x0 = x0;
        self.x1 = x1;
        self.ccd_seconds += ccd_began.elapsed().as_secs_f64();
        any
    }

    /// The barrier energy at `x` over the current candidates and obstacles.
    pub fn energy(&mut self, x: &[Vector<D>]) -> f64 {
        let began = Instant::now();
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        count_nearest_in_patches(&self.candidates, &x1, &mut self.counted);
        let e = crate::integrator::newton::chunked_sum(self.candidates.len(), |k| {
            let c = &self.candidates[k];
            if self.counted[k] {
                self.barrier.pair_energy(c, &c.points(&x1))
            } else {
                0.0
            }
        });
        let dhat2 = self.barrier.dhat * self.barrier.dhat;
        let mut obstacles = 0.0;
        for o in &self.obstacles {
            for p in &x1[..self.fixed_start] {
                let s = o.gap(p);
                if s < self.barrier.dhat {
                    obstacles += if s > 0.0 {
                        barrier(s * s, dhat2)
                    } else {
                        f64::INFINITY
                    };
                }
            }
        }
        let mut friction = 0.0;
        self.for_each_friction(&x1, |_, value, _, _| friction += value);
        self.x1 = x1;
        self.contact_seconds += began.elapsed().as_secs_f64();
        e + self.barrier.stiffness * obstacles + friction
    }

    /// Calls `f(vertex, obstacle, s, b'(s^2), b''(s^2))` (stiffness
    /// included) for every vertex within `dhat` of an obstacle at `x1`.
    fn for_each_obstacle_contact(
        &self,
        x1: &[Vector<D>],
        mut f: impl FnMut(usize, &Obstacle<D>, f64, f64, f64),
    ) {
        let (dhat, k) = (self.barrier.dhat, self.barrier.stiffness);
        for o in &self.obstacles {
            for (v, p) in x1[..self.fixed_start].iter().enumerate() {
                let s = o.gap(p);
                if s < dhat {
                    let d = s * s;
                    f(
                        v,
                        o,
                        s,
                        k * barrier_first_derivative(d, dhat * dhat),
                        k * barrier_second_derivative(d, dhat * dhat),
                    );
                }
            }
        }
    }

    /// The candidates' squared distances at `x1` (in parallel) and the
    /// counted ones within `dhat`, in candidate order.
    fn find_active(&mut self, x1: &[Vector<D>]) {
        count_nearest_in_patches(&self.candidates, x1, &mut self.counted);
        let candidates = &self.candidates;
        self.distances.clear();
        self.distances.resize(candidates.len(), 0.0);
        self.distances
            .par_iter_mut()
            .zip(candidates.par_iter())
            .for_each(|(d, c)| *d = c.kind.distance_squared(&c.points(x1)));
        let dhat2 = self.barrier.dhat * self.barrier.dhat;
        self.active.clear();
        self.active.extend(
            (0..candidates.len() as u32)
                .filter(|&k| self.counted[k as usize] && self.distances[k as usize] < dhat2),
        );
    }

    /// `value(pair, its barrier derivatives)` of every active pair at `x1`,
    /// in parallel, into `out` (one slot per active pair, in candidate
    /// order, `zero` where the barrier is flat).
    fn per_active_pair<T: Copy + Send + Sync>(
        &self,
        x1: &[Vector<D>],
        out: &mut Vec<T>,
        zero: T,
        value: impl Fn(&Candidate, Local<D, 4>) -> T + Sync,
    ) {
        let (candidates, barrier) = (&self.candidates, &self.barrier);
        out.clear();
        out.resize(self.active.len(), zero);
        out.par_iter_mut()
            .zip(self.active.par_iter())
            .for_each(|(slot, &k)| {
                let c = &candidates[k as usize];
                if let Some(f) = barrier.pair_derivatives(c, &c.points(x1)) {
                    *slot = value(c, f);
                }
            });
    }

    /// Adds the barrier gradient at `x` to `grad` (per global node);
    /// returns the number of pairs within `dhat` and records the smallest
    /// squared distance.
    pub fn add_gradient(&mut self, x: &[Vector<D>], grad: &mut [Vector<D>]) -> usize {
        let began = Instant::now();
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        self.find_active(&x1);
        // Each active pair's gradient in parallel into its own slot, then
        // added in candidate order: the same sum for any thread count.
        let mut gradients = std::mem::take(&mut self.pair_gradients);
        self.per_active_pair(&x1, &mut gradients, [Vector::<D>::zeros(); 4], |_, f| {
            f.gradient
        });
        let candidates = &self.candidates;
        for (g, &k) in gradients.iter().zip(&self.active) {
            let c = &candidates[k as usize];
            for (a, ga) in g.iter().enumerate().take(c.kind.point_count(D)) {
                scatter(&self.embedding, c.vertices[a], ga, grad);
            }
        }
        self.pair_gradients = gradients;
        let mut active = self.active.len();
        let mut min_distance = self.distances.iter().copied().fold(f64::INFINITY, f64::min);
        let embedding = &self.embedding;
        self.for_each_obstacle_contact(&x1, |v, o, s, b1, _| {
            active += 1;
            min_distance = min_distance.min(s * s);
            // d(s^2)/dx = 2 s n.
            scatter(embedding, v as u32, &(o.normal * (b1 * 2.0 * s)), grad);
        });
        self.for_each_friction(&x1, |c, _, g, _| {
            for a in 0..c.count {
                scatter(embedding, c.vertices[a], &(g * c.weights[a]), grad);
            }
        });
        self.min_distance = min_distance;
        self.x1 = x1;
        self.contact_seconds += began.elapsed().as_secs_f64();
        active
    }

    /// Calls `block(node_a, node_b, H_ab)` with every Hessian block of the
    /// pairs within `dhat` at `x`, each pair's projected to PSD if `project`.
    pub fn for_each_hessian_block(
        &mut self,
        x: &[Vector<D>],
        project: bool,
        mut block: impl FnMut(usize, usize, &Matrix<D>),
    ) {
        let began = Instant::now();
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        self.find_active(&x1);
        // As in `add_gradient`: each active pair's (projected) Hessian in
        // parallel, then spread in candidate order.
        let mut hessians = std::mem::take(&mut self.pair_hessians);
        let embedding = &self.embedding;
        self.per_active_pair(
            &x1,
            &mut hessians,
            [[Matrix::<D>::zeros(); 4]; 4],
            |c, f| {
                if project {
                    project_psd(&f, c.vertices.map(|v| !embedding[v as usize].is_fixed()))
                } else {
                    f.hessian
                }
            },
        );
        let candidates = &self.candidates;
        for (h, &k) in hessians.iter().zip(&self.active) {
            let c = &candidates[k as usize];
            // The vertices are linear in the nodes: the nodes' Hessian
            // is J^T H J, PSD when H is.
            let n = c.kind.point_count(D);
            for (row, &va) in h.iter().zip(&c.vertices).take(n) {
                for (hab, &vb) in row.iter().zip(&c.vertices).take(n) {
                    spread_block(embedding, va, vb, hab, &mut block);
                }
            }
        }
        self.pair_hessians = hessians;
        self.for_each_obstacle_contact(&x1, |v, o, s, b1, b2| {
            // Hessian of b(s^2): (4 s^2 b'' + 2 b') n n^T, rank one: its
            // projection to PSD clamps the coefficient at zero.
            let c = 4.0 * s * s * b2 + 2.0 * b1;
            let c = if project { c.max(0.0) } else { c };
            let v = v as u32;
            spread_block(
                embedding,
                v,
                v,
                &(o.normal * o.normal.transpose() * c),
                &mut block,
            );
        });
        // The friction Hessian of u, PSD, becomes w_a w_b H: PSD too.
        self.for_each_friction(&x1, |c, _, _, h| {
            for a in 0..c.count {
                for b in 0..c.count {
                    let h = h * (c.weights[a] * c.weights[b]);
                    spread_block(embedding, c.vertices[a], c.vertices[b], &h, &mut block);
                }
            }
        });
        self.x1 = x1;
        self.contact_seconds += began.elapsed().as_secs_f64();
    }

    /// Calls `pair(node_a, node_b)` for every pair of nodes that a barrier
    /// Hessian block joins at `x` (the matrix pattern the contacts need).
    pub fn for_each_coupling(&mut self, x: &[Vector<D>], mut pair: impl FnMut(usize, usize)) {
        let began = Instant::now();
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        self.find_active(&x1);
        for &k in &self.active {
            let c = &self.candidates[k as usize];
            let n = c.kind.point_count(D);
            for a in 0..n {
                for b in 0..n {
                    self.couple(c.vertices[a], c.vertices[b], &mut pair);
                }
            }
        }
        for c in &self.friction {
            for a in 0..c.count {
                for b in 0..c.count {
                    self.couple(c.vertices[a], c.vertices[b], &mut pair);
                }
            }
        }
        self.x1 = x1;
        self.contact_seconds += began.elapsed().as_secs_f64();
    }

    /// The static half-spaces of `term` (a function of the term alone, so
    /// that the first CCD of a solver, before any minimisation, sees them).
    fn set_obstacles(&mut self, term: &ContactTerm<'_, D>) {
        self.obstacles.clear();
        self.obstacles.extend(
            term.obstacles
                .iter()
                .map(|&(normal, offset, _)| Obstacle { normal, offset }),
        );
    }

    /// Calls `pair(node_a, node_b)` for the nodes of vertices `a` and `b`.
    fn couple(&self, a: u32, b: u32, pair: &mut impl FnMut(usize, usize)) {
        self.embedding[a as usize].for_each_node(|na, _| {
            self.embedding[b as usize].for_each_node(|nb, _| pair(na, nb));
        });
    }

    /// Sets the barrier for a new minimisation starting at `x`: `dhat`, the
    /// stiffness bounds from the mean node mass (times `inertia`, the 1/dt^2
    /// of the potential, which IPC's energy, scaled by dt^2, leaves out) and
    /// the stiffness itself, fixed or — with no contact at `x` — the minimum.
    /// Returns whether the stiffness is adaptive.
    pub fn start(
        &mut self,
        term: &ContactTerm<'_, D>,
        x: &[Vector<D>],
        mean_mass: f64,
        inertia: f64,
    ) -> bool {
        self.set_obstacles(term);
        self.friction.clear();
        (self.contact_seconds, self.ccd_seconds) = (0.0, 0.0);
        self.find_at(term, x);
        let mut lo = Vector::<D>::repeat(f64::INFINITY);
        let mut hi = Vector::<D>::repeat(f64::NEG_INFINITY);
        for p in &self.x0[..self.fixed_start] {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        self.size = (hi - lo).norm();
        let dhat2 = term.dhat * term.dhat;
        let mut d0 = (1e-8 * self.size).powi(2);
        if d0 >= dhat2 {
            d0 = 0.5 * dhat2;
        }
        let minimum = STIFFNESS_SCALE * mean_mass * inertia
            / (4.0 * d0 * barrier_second_derivative(d0, dhat2));
        self.stiffness_max = STIFFNESS_RANGE * minimum;
        self.barrier = BarrierPotential {
            dhat: term.dhat,
            stiffness: term.stiffness.unwrap_or(minimum),
        };
        self.min_distance = f64::INFINITY;
        term.stiffness.is_none()
    }

    /// Balances the barrier against the rest of the potential: the
    /// stiffness minimising `|g_E + kappa g_B|` with `g_B` the unit-stiffness
    /// barrier gradient, within its bounds (IPC's initial stiffness).
    pub fn balance(
        &mut self,
        rest: &[Vector<D>],
        unit_barrier: &[Vector<D>],
        free: impl Fn(usize, usize) -> bool,
    ) {
        let (mut eb, mut bb) = (0.0, 0.0);
        for (n, (g, b)) in rest.iter().zip(unit_barrier).enumerate() {
            for k in 0..D {
                if free(n, k) {
                    eb += g[k] * b[k];
                    bb += b[k] * b[k];
                }
            }
        }
        if bb > 0.0 {
            let minimum = self.stiffness_max / STIFFNESS_RANGE;
            self.barrier.stiffness = (-eb / bb).clamp(minimum, self.stiffness_max);
        }
    }

    /// Doubles the stiffness when the closest pair is within `CLOSE` of the
    /// scene's size and still approaching (IPC's stiffness update); returns
    /// whether it changed.
    pub fn stiffen(&mut self, previous_min_distance: f64) -> bool {
        let close = (CLOSE * self.size).powi(2);
        if previous_min_distance < close
            && self.min_distance < close
            && self.min_distance < previous_min_distance
            && self.barrier.stiffness < self.stiffness_max
        {
            self.barrier.stiffness = (2.0 * self.barrier.stiffness).min(self.stiffness_max);
            return true;
        }
        false
    }

    /// Freezes friction at `term.lag_at` for the pairs within `dhat` there
    /// and the vertices within `dhat` of an obstacle: normal force
    /// `lambda = -kappa m b'(d^2) 2 d` (m the edge–edge mollifier, which
    /// takes the friction of nearly parallel edges away with their barrier),
    /// coefficient `sqrt(mu_a mu_b)` of the two sides' contact materials
    /// (`ContactMaterial::combine`). Returns the number of frictional contacts.
    pub fn lag_friction(&mut self, term: &ContactTerm<'_, D>) -> usize {
        let began = Instant::now();
        let mesh = term.mesh;
        self.friction.clear();
        self.friction_eps = term.friction_eps;
        let (mut lagged, mut start) = (std::mem::take(&mut self.x1), std::mem::take(&mut self.x0));
        self.gather(term.lag_at, &mut lagged);
        self.gather(term.step_start, &mut start);
        let (dhat, kappa) = (self.barrier.dhat, self.barrier.stiffness);
        let dhat2 = dhat * dhat;
        let normal_force = |d: f64| -kappa * barrier_first_derivative(d, dhat2) * 2.0 * d.sqrt();
        let mu_of = |v: u32| mesh.friction_at(v, term.friction);
        if term.friction.iter().any(|&mu| mu > 0.0) {
            let candidates = self.find_candidates(mesh, &lagged, None, dhat);
            let mut counted = Vec::new();
            count_nearest_in_patches(&candidates, &lagged, &mut counted);
            for (c, _) in candidates.iter().zip(&counted).filter(|p| *p.1) {
                let mu = (mu_of(c.vertices[0]) * mu_of(c.vertices[c.kind.first_side()])).sqrt();
                let points = c.points(&lagged);
                let form = c.kind.form(&points);
                let d = distance_squared(&form, &points);
                if mu > 0.0 && d < dhat2 && d > 0.0 {
                    let weights = closest_vector_weights(&form, &points);
                    let r: Vector<D> = (0..4).map(|a| points[a] * weights[a]).sum();
                    let n = r / d.sqrt();
                    let from = c.points(&start);
                    self.friction.push(FrictionContact {
                        vertices: c.vertices,
                        weights,
                        count: c.kind.point_count(D),
                        projector: Matrix::<D>::identity() - n * n.transpose(),
                        mu_lambda: mu
                            * BarrierPotential::mollifier_value(c, &points)
                            * normal_force(d),
                        start: (0..4).map(|a| from[a] * weights[a]).sum(),
                    });
                }
            }
        }
        for (o, &(_, _, mu_o)) in self.obstacles.iter().zip(term.obstacles) {
            for (v, p) in lagged[..self.fixed_start].iter().enumerate() {
                let s = o.gap(p);
                let mu = (mu_of(v as u32) * mu_o).sqrt();
                if s < dhat && s > 0.0 && mu > 0.0 {
                    self.friction.push(FrictionContact {
                        vertices: [v as u32, 0, 0, 0],
                        weights: [1.0, 0.0, 0.0, 0.0],
                        count: 1,
                        projector: Matrix::<D>::identity() - o.normal * o.normal.transpose(),
                        mu_lambda: mu * normal_force(s * s),
                        start: start[v],
                    });
                }
            }
        }
        self.x1 = lagged;
        self.x0 = start;
        self.contact_seconds += began.elapsed().as_secs_f64();
        self.friction.len()
    }

    /// Calls `f(contact, value, gradient, Hessian)` with the friction of
    /// every lagged contact at the vertex positions `x1`, the derivatives
    /// with respect to the contact's relative displacement.
    fn for_each_friction(
        &self,
        x1: &[Vector<D>],
        mut f: impl FnMut(&FrictionContact<D>, f64, Vector<D>, Matrix<D>),
    ) {
        for c in &self.friction {
            let r: Vector<D> = (0..c.count)
                .map(|a| x1[c.vertices[a] as usize] * c.weights[a])
                .sum();
            let u = c.projector * (r - c.start);
            let (value, gradient, hessian) =
                tangential(&u, &c.projector, c.mu_lambda, self.friction_eps);
            f(c, value, gradient, hessian);
        }
    }

    pub fn min_distance(&self) -> f64 {
        self.min_distance
    }
}
