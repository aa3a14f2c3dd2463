//! The barrier contact term of a Newton minimisation over several bodies
//! (IPC, Li et al. 2020; `crate::ipc`): its energy, gradient and projected
//! Hessian blocks over the candidate pairs, the collision-free step bound of
//! the line search (additive CCD), and the adaptive barrier stiffness.

use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::ipc::barrier::barrier_second_derivative;
use crate::ipc::ccd::additive_ccd;
use crate::ipc::potential::project_psd;
use crate::ipc::{find_candidates, BarrierPotential, Candidate, CollisionMesh};

/// Barrier contact among the bodies of one minimisation.
pub(crate) struct ContactTerm<'a, const D: usize> {
    /// The bodies' boundary surfaces: vertex `(b, n)` is node n of the b-th
    /// body of the minimisation.
    pub mesh: &'a CollisionMesh<D>,
    /// The barrier's reach (m).
    pub dhat: f64,
    /// A fixed barrier stiffness, or `None` for the adaptive one.
    pub stiffness: Option<f64>,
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
    /// Global node index (over the concatenated bodies) of each mesh vertex.
    vertex_node: Vec<usize>,
    /// Mesh vertex positions at the current point and at a trial point.
    pub x0: Vec<Vector<D>>,
    pub x1: Vec<Vector<D>>,
    /// Pairs that may come within `dhat` on the current search segment.
    pub candidates: Vec<Candidate>,
    pub barrier: BarrierPotential,
    stiffness_max: f64,
    /// Smallest squared distance over the candidates at the last accepted point.
    min_distance: f64,
    /// The diagonal of the surface's bounding box at the start.
    size: f64,
}

impl<const D: usize> ContactScratch<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(mesh: &CollisionMesh<D>, node_offsets: &[usize]) -> Self {
        Self {
            vertex_node: mesh
                .vertices
                .iter()
                .map(|&(b, n)| node_offsets[b as usize] + n as usize)
                .collect(),
            x0: vec![Vector::<D>::zeros(); mesh.vertices.len()],
            x1: vec![Vector::<D>::zeros(); mesh.vertices.len()],
            candidates: Vec::new(),
            barrier: BarrierPotential {
                dhat: 0.0,
                stiffness: 0.0,
            },
            stiffness_max: 0.0,
            min_distance: f64::INFINITY,
            size: 0.0,
        }
    }

    /// The global node of each of a candidate's four points.
    pub fn nodes(&self, c: &Candidate) -> [usize; 4] {
        c.vertices.map(|v| self.vertex_node[v as usize])
    }

    fn gather(&self, x: &[Vector<D>], out: &mut [Vector<D>]) {
        for (o, &n) in out.iter_mut().zip(&self.vertex_node) {
            *o = x[n];
        }
    }

    /// The candidates at `x` alone (pairs within `dhat` of each other's boxes).
    pub fn find_at(&mut self, term: &ContactTerm<'_, D>, x: &[Vector<D>]) {
        let mut x0 = std::mem::take(&mut self.x0);
        self.gather(x, &mut x0);
        self.candidates = find_candidates(term.mesh, &x0, None, term.dhat);
        self.x0 = x0;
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
        let (mut x0, mut x1) = (std::mem::take(&mut self.x0), std::mem::take(&mut self.x1));
        self.gather(x, &mut x0);
        for (o, &n) in x1.iter_mut().zip(&self.vertex_node) {
            *o = x[n] + dx[n];
        }
        self.candidates = find_candidates(term.mesh, &x0, Some(&x1), term.dhat);
        let mut bound = 1.0f64;
        for c in &self.candidates {
            let t = additive_ccd(c.kind, &c.points(&x0), &c.points(&x1), 0.0, bound);
            bound = bound.min(t);
        }
        self.x0 = x0;
        self.x1 = x1;
        bound
    }

    /// The barrier energy at `x` over the current candidates.
    pub fn energy(&mut self, x: &[Vector<D>]) -> f64 {
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        let e = crate::integrator::newton::chunked_sum(self.candidates.len(), |k| {
            let c = &self.candidates[k];
            self.barrier.pair_energy(c, &c.points(&x1))
        });
        self.x1 = x1;
        e
    }

    /// Adds the barrier gradient at `x` to `grad` (per global node);
    /// returns the number of pairs within `dhat` and records the smallest
    /// squared distance.
    pub fn add_gradient(&mut self, x: &[Vector<D>], grad: &mut [Vector<D>]) -> usize {
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        let (mut active, mut min_distance) = (0, f64::INFINITY);
        for c in &self.candidates {
            let points = c.points(&x1);
            min_distance = min_distance.min(c.kind.distance_squared(&points));
            if let Some(f) = self.barrier.pair_derivatives(c, &points) {
                active += 1;
                let nodes = self.nodes(c);
                for a in 0..c.kind.point_count(D) {
                    grad[nodes[a]] += f.gradient[a];
                }
            }
        }
        self.min_distance = min_distance;
        self.x1 = x1;
        active
    }

    /// Calls `block(node_a, node_b, H_ab)` with every projected Hessian
    /// block of the pairs within `dhat` at `x`.
    pub fn for_each_hessian_block(
        &mut self,
        x: &[Vector<D>],
        mut block: impl FnMut(usize, usize, &Matrix<D>),
    ) {
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        for c in &self.candidates {
            if let Some(f) = self.barrier.pair_derivatives(c, &c.points(&x1)) {
                let h = project_psd(&f);
                let nodes = self.nodes(c);
                let n = c.kind.point_count(D);
                for a in 0..n {
                    for b in 0..n {
                        block(nodes[a], nodes[b], &h[a][b]);
                    }
                }
            }
        }
        self.x1 = x1;
    }

    /// Calls `pair(node_a, node_b)` for every pair of nodes that a barrier
    /// Hessian block joins at `x` (the matrix pattern the contacts need).
    pub fn for_each_coupling(&mut self, x: &[Vector<D>], mut pair: impl FnMut(usize, usize)) {
        let mut x1 = std::mem::take(&mut self.x1);
        self.gather(x, &mut x1);
        let dhat2 = self.barrier.dhat * self.barrier.dhat;
        for c in &self.candidates {
            if c.kind.distance_squared(&c.points(&x1)) < dhat2 {
                let nodes = self.nodes(c);
                let n = c.kind.point_count(D);
                for a in 0..n {
                    for b in 0..n {
                        pair(nodes[a], nodes[b]);
                    }
                }
            }
        }
        self.x1 = x1;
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
        self.find_at(term, x);
        let mut lo = Vector::<D>::repeat(f64::INFINITY);
        let mut hi = Vector::<D>::repeat(f64::NEG_INFINITY);
        for p in &self.x0 {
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

    pub fn min_distance(&self) -> f64 {
        self.min_distance
    }
}
