//! Newton's method on an incremental potential of one deformable body
//!
//! `E(x) = sum_n m_n/(2 dt^2) |x_n - x_hat_n|^2 + Psi(x) + Phi_d(x) - f_ext . x`
//!
//! with a definiteness-fixed Hessian (each element's stress derivative is
//! projected to positive semi-definite before assembly, Teran et al. 2005),
//! a sparse Cholesky solve, and a backtracking (Armijo) line search on E.
//! Prescribed degrees of freedom are eliminated. The same minimiser serves
//! backward Euler (with the inertia term) and quasistatics (without).

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::affine_body::AffinePotential;
use super::contact_term::{ContactScratch, ContactTerm};
use super::multigrid::NearNull;
use super::sparse::{LinearSolver, Pattern, SparseSpd};
use crate::deformable::forces::{accumulate_forces, per_element, ForceScratch};
use crate::deformable::{rigid_mode, rotation_planes, DeformableModel};
use crate::dim::{Dim, EigenFilter, Matrix, Spatial, Tangent, Vector};
use crate::error::{PiolaError, Result};
use crate::ipc::CollisionMesh;
use crate::material::{Material, MaterialPoint};

/// Convergence settings of Newton's method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Stop when the gradient norm over free degrees of freedom falls to this
    /// fraction of the reference force: the largest of the gradient norm,
    /// the external load (gravity, tractions) and the internal elastic and
    /// viscous forces, all at the initial guess. The last two matter when
    /// the initial guess is already almost in balance: then the gradient is
    /// a small difference of large forces, and a tolerance relative to it
    /// alone would ask for a residual below the rounding of those forces.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// The solver of the Newton systems.
    pub linear_solver: LinearSolver,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 50,
            linear_solver: LinearSolver::Auto,
        }
    }
}

/// What one minimisation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonReport {
    pub iterations: usize,
    /// `|grad E(x_final)|` over the reference force (see [`NewtonSettings::tolerance`]).
    pub relative_residual: f64,
    pub converged: bool,
    /// Converged to round-off rather than to the tolerance: the residual
    /// fell below the force floor (the rounding of the positions times the
    /// stiffness), or no step could lower it while the energy could no
    /// longer tell points apart.
    pub round_off: bool,
    /// Numeric Cholesky factorisations computed (the reference factor's
    /// included; the other linear solves were conjugate gradients
    /// preconditioned by a factor already held), or with the iterative
    /// solver its multigrid setups (one per Newton iteration).
    pub factorisations: usize,
    /// Conjugate-gradient iterations of the linear solves, either solver.
    pub cg_iterations: usize,
    /// Surface pairs within the barrier's reach at the end (0 without
    /// barrier contact).
    pub contact_pairs: usize,
    /// The barrier stiffness at the end (0 without barrier contact).
    pub barrier_stiffness: f64,
    /// How many times friction was frozen and solved for (0 without
    /// friction; see `SoftContact::friction_iterations`).
    pub friction_updates: usize,
    /// Wall time of the minimisation by part.
    pub times: NewtonTimes,
}

/// Wall time (s) of a minimisation by part: the barrier contact (broad
/// phase, barrier and friction terms), its CCD, the linear solves
/// (factorisations included), and the rest (elastic, inertial and
/// external terms, assembly, line search).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NewtonTimes {
    pub contact: f64,
    pub ccd: f64,
    pub solve: f64,
    pub total: f64,
}

impl NewtonTimes {
    /// The time outside contact, CCD and the linear solves.
    pub fn rest(&self) -> f64 {
        self.total - self.contact - self.ccd - self.solve
    }

    /// These times with the total since `began` and the contact and CCD
    /// times the contact term measured.
    fn finish<const D: usize>(self, began: Instant, contact: Option<&ContactScratch<D>>) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        let (contact, ccd) = contact.map_or((0.0, 0.0), |c| c.times());
        Self {
            contact,
            ccd,
            total: began.elapsed().as_secs_f64(),
            ..self
        }
    }

    /// The part-wise sum of two timings.
    pub fn plus(&self, other: &Self) -> Self {
        Self {
            contact: self.contact + other.contact,
            ccd: self.ccd + other.ccd,
            solve: self.solve + other.solve,
            total: self.total + other.total,
        }
    }
}

/// The terms of the potential besides elasticity.
pub(crate) struct Potential<'a, const D: usize> {
    pub body: &'a DeformableModel<D>,
    pub activations: &'a [f64],
    /// Inertia: `(x_hat, 1/dt^2)`.
    pub inertia: Option<(&'a [Vector<D>], f64)>,
    /// Mass-proportional damping: `(x_n, c/dt)` adds `c m /(2 dt) |x - x_n|^2`.
    pub mass_damping: Option<(&'a [Vector<D>], f64)>,
    /// Viscous stress with F frozen at the step start: `(F_n per element, 1/dt)`.
    /// `P_d = F_n (2 eta A + zeta tr(A) I) / dt` with `A = sym(F_n^T (F - F_n))`,
    /// the gradient of `V (eta |A|^2 + zeta/2 tr(A)^2) / dt`.
    pub viscous: Option<(&'a [Matrix<D>], f64)>,
    /// Dead external node forces (gravity, traction, ...).
    pub external: &'a [Vector<D>],
}

impl<const D: usize> Potential<'_, D>
where
    Dim<D>: Spatial<D>,
{
    fn point(&self, e: usize) -> MaterialPoint<D> {
        MaterialPoint {
            fiber: self.body.fibers[e],
            activation: self.activations[e],
        }
    }

    fn viscous_stress(&self, e: usize, f: &Matrix<D>) -> Option<Matrix<D>> {
        self.viscous.map(|(f_n, inv_dt)| {
            let fe = f_n[e];
            let a = fe.transpose() * (f - fe);
            let a = 0.5 * (a + a.transpose());
            let d = self.body.damping;
            fe * (2.0 * d.shear_viscosity * a
                + Matrix::<D>::identity() * (d.volume_viscosity * a.trace()))
                * inv_dt
        })
    }

    fn element_energy(&self, e: usize, x: &[Vector<D>]) -> f64 {
        let body = self.body;
        let f = body.deformation_gradient(e, x);
        let mut psi = body.material.energy_density(&f, &self.point(e));
        if let Some((f_n, inv_dt)) = self.viscous {
            let fe = f_n[e];
            let a = fe.transpose() * (f - fe);
            let a = 0.5 * (a + a.transpose());
            let d = body.damping;
            psi += (d.shear_viscosity * a.norm_squared()
                + 0.5 * d.volume_viscosity * a.trace().powi(2))
                * inv_dt;
        }
        body.rest_measure[e] * psi
    }

    fn node_energy(&self, n: usize, x: &Vector<D>) -> f64 {
        let m = self.body.mass[n];
        let mut e = -self.external[n].dot(x);
        if let Some((x_hat, inv_dt2)) = self.inertia {
            e += 0.5 * m * inv_dt2 * (x - x_hat[n]).norm_squared();
        }
        if let Some((x_n, c)) = self.mass_damping {
            e += 0.5 * m * c * (x - x_n[n]).norm_squared();
        }
        e
    }

    /// E(x), summed in fixed chunks so the value is independent of the thread count.
    pub fn energy(&self, x: &[Vector<D>]) -> f64 {
        let body = self.body;
        let elements = chunked_sum(body.element_count(), |e| self.element_energy(e, x));
        let nodes = chunked_sum(body.node_count(), |n| self.node_energy(n, &x[n]));
        elements + nodes
    }

    /// grad E(x) into `grad` (per node); `forces` receives the internal forces.
    pub fn gradient(
        &self,
        x: &[Vector<D>],
        scratch: &mut ForceScratch<D>,
        forces: &mut [Vector<D>],
        grad: &mut [Vector<D>],
    ) {
        let body = self.body;
        let stress = per_element(|e, f| {
            let p = body.material.first_piola(f, &self.point(e));
            match self.viscous_stress(e, f) {
                Some(pd) => p + pd,
                None => p,
            }
        });
        accumulate_forces(body, x, scratch, forces, stress);
        let forces = &*forces;
        grad.par_iter_mut().enumerate().for_each(|(n, g)| {
            // Internal forces are minus the gradient of the internal energy.
            let m = body.mass[n];
            let mut v = -forces[n] - self.external[n];
            if let Some((x_hat, inv_dt2)) = self.inertia {
                v += (x[n] - x_hat[n]) * (m * inv_dt2);
            }
            if let Some((x_n, c)) = self.mass_damping {
                v += (x[n] - x_n[n]) * (m * c);
            }
            *g = v;
        });
    }

    /// Element Hessian (row (a, i), column (b, k)), `(D+1) D` square, row-major.
    fn element_hessian(&self, e: usize, x: &[Vector<D>], out: &mut [f64], filter: EigenFilter) {
        let body = self.body;
        let f = body.deformation_gradient(e, x);
        let mut t = body
            .material
            .stress_derivative_definite(&f, &self.point(e), filter);
        if let Some((f_n, inv_dt)) = self.viscous {
            add_viscous_tangent(&mut t, &f_n[e], &body.damping, inv_dt);
        }
        let inv = body.dm_inv[e];
        // Barycentric gradients: dF = sum_b dx_b h_b^T.
        // D + 1 <= 4 for the supported dimensions.
        let mut h = [Vector::<D>::zeros(); 4];
        let mut sum = Vector::<D>::zeros();
        for a in 0..D {
            h[a + 1] = inv.row(a).transpose();
            sum += h[a + 1];
        }
        h[0] = -sum;
        let v = body.rest_measure[e];
        let n = (D + 1) * D;
        for b in 0..=D {
            for kk in 0..D {
                // dP for dF = e_kk h_b^T.
                let mut dp = Matrix::<D>::zeros();
                for l in 0..D {
                    dp += t[kk][l] * h[b][l];
                }
                for a in 0..=D {
                    let col = dp * h[a] * v;
                    for i in 0..D {
                        out[(a * D + i) * n + b * D + kk] = col[i];
                    }
                }
            }
        }
    }
}

fn add_viscous_tangent<const D: usize>(
    t: &mut Tangent<D>,
    f_n: &Matrix<D>,
    d: &crate::deformable::Damping,
    inv_dt: f64,
) {
    for (k, row) in t.iter_mut().enumerate() {
        for (l, entry) in row.iter_mut().enumerate() {
            let mut unit = Matrix::<D>::zeros();
            unit[(k, l)] = 1.0;
            let a = f_n.transpose() * unit;
            let a = 0.5 * (a + a.transpose());
            *entry += f_n
                * (2.0 * d.shear_viscosity * a
                    + Matrix::<D>::identity() * (d.volume_viscosity * a.trace()))
                * inv_dt;
        }
    }
}

/// Relative size of an energy change below which the energy, a sum of
/// terms each rounded to ~1e-16 of its magnitude, cannot tell two points apart.
const ENERGY_RESOLUTION: f64 = 1e-10;

/// Relative size of the force rounding floor, in units of modulus times the
/// body's characteristic area. Positions carry ~1e-16 relative error; the
/// node forces this makes are ~1e-16 of modulus times an element's area,
/// and their norm over a body of n nodes grows like sqrt(n): 1e-14 covers
/// that for the meshes we run (the recovery tests sit at rest ~100x below
/// it) while staying below 1e-6 of the weight of the stiffest (E = 1e9)
/// standard beam.
const FORCE_FLOOR: f64 = 1e-14;

/// Energy rounding in units of modulus times volume: 1e-16 per term with
/// a margin of 1e4 for the number of terms and their cancellation.
const ENERGY_FLOOR: f64 = 1e-12;

/// Items per parallel work item of the sums and element loops here.
const CHUNK: usize = 1024;

/// Elements whose Hessians are held at once during assembly (4.7 MB in
/// 3D, with 2.4 MB of slots): they are computed in parallel, in tasks of
/// `ASSEMBLY_TASK` (enough of them to balance the threads), then added in
/// element order, so the matrix is the same as if all were held.
const ASSEMBLY_BLOCK: usize = 4 * CHUNK;
const ASSEMBLY_TASK: usize = 256;

/// Sum of `f(i)` for i in 0..n in fixed chunks of `CHUNK`, partial
/// sums added in chunk order: deterministic for any thread count.
pub(crate) fn chunked_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let chunks = n.div_ceil(CHUNK);
    let partial: Vec<f64> = (0..chunks)
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum())
        .collect();
    partial.iter().sum()
}

/// Newton solver state for a group of bodies minimised together (one body,
/// or the bodies that touch through barrier contact): the linearised
/// system (free-DOF numbering over the bodies' nodes taken in order,
/// sparse pattern with its symbolic factorisation) and scratch.
pub(crate) struct NewtonSolver<const D: usize> {
    system: LinearSystem,
    buffers: Buffers<D>,
    /// `node_offsets[b]..node_offsets[b + 1]`: body b's nodes in the
    /// concatenated position array.
    node_offsets: Vec<usize>,
    /// The first node of each affine body (its D + 1 nodes follow the
    /// bodies' nodes).
    affine_offsets: Vec<usize>,
    /// The end of each body's node range, deformable bodies then affine
    /// ones (the units `hold_back_colliding` holds at their start).
    body_ends: Vec<usize>,
    contact: Option<ContactScratch<D>>,
}

/// DOF numbering, matrix, and the map from element Hessians to it.
struct LinearSystem {
    /// Free index of DOF `node * D + axis`, or `u32::MAX` if prescribed.
    dof: Vec<u32>,
    matrix: SparseSpd,
    /// The pattern the elements and masses fill, kept where barrier
    /// contact joins the bodies: the matrix pattern is this plus the
    /// couplings of the contacts.
    element_pattern: Option<Pattern>,
    /// The node pairs `(a, b)`, a >= b, that barrier Hessian blocks may
    /// join, in the pattern now (sorted).
    couplings: Vec<(u32, u32)>,
    /// The couplings needed at the latest point (sorted).
    needed: Vec<(u32, u32)>,
    /// Whether the pattern grew in a minimisation (its ordering is then
    /// that of an earlier pattern, which a minimisation must not inherit).
    pattern_grown: bool,
    /// The Hessians of up to [`ASSEMBLY_BLOCK`] elements and the index
    /// into the matrix values of each entry (`u32::MAX` when it is
    /// prescribed or in the upper triangle), computed in parallel, then
    /// added to the matrix in element order.
    element_hessians: Vec<f64>,
    element_slots: Vec<u32>,
    /// The matrix values of the potentials alone (without the barrier).
    elastic_values: Vec<f64>,
    rhs: Vec<f64>,
    /// Absolute force below which the residual counts as converged:
    /// `FORCE_FLOOR` times the bodies' force scale (P-wave modulus times
    /// rest measure to the power (D-1)/D, a characteristic area, summed).
    force_floor: f64,
    /// Absolute energy rounding: every element's energy density loses
    /// ~1e-16 of the modulus to cancellation (`|F|^2 - D` near rest), so
    /// the sum is uncertain by ~1e-16 (times a margin) of modulus times volume.
    energy_floor: f64,
    /// The coefficients (inertia, mass damping, viscosity) of each body's
    /// potential the matrix's reference factor was computed for; `None`
    /// before the first minimisation without contact.
    reference_key: Option<Vec<[Option<u64>; 3]>>,
    /// Factorisations (or multigrid setups) and CG iterations of the
    /// matrices that pattern changes replaced.
    retired_factorisations: usize,
    retired_cg_iterations: usize,
    /// The rigid-body modes at the free DOFs, when the iterative solver
    /// solves this system.
    near_null: Option<Arc<NearNull>>,
}

/// Per-node scratch of the minimisation (node arrays over all bodies).
struct Buffers<const D: usize> {
    scratch: Vec<ForceScratch<D>>,
    forces: Vec<Vector<D>>,
    grad: Vec<Vector<D>>,
    trial: Vec<Vector<D>>,
    trial_grad: Vec<Vector<D>>,
    /// The Newton step per node (zero on prescribed axes).
    step: Vec<Vector<D>>,
    /// From `x` to a line-search trial point (its CCD path).
    chord: Vec<Vector<D>>,
    /// Per node: whether a colliding pair of the initial guess touches it.
    touched: Vec<bool>,
    /// Per body: activation 0 on every element, and `F = I` on every
    /// element of a viscous body (empty otherwise): the state of the
    /// reference Hessian.
    rest_activations: Vec<Vec<f64>>,
    rest_deformation: Vec<Vec<Matrix<D>>>,
}

impl<const D: usize> NewtonSolver<D>
where
    Dim<D>: Spatial<D>,
{
    /// A solver for `bodies` minimised together; `contact`: their surfaces,
    /// when barrier contact joins them (vertex `(b, n)` is node n of
    /// `bodies[b]`), with the affine bodies of the mesh's dynamic rigid
    /// surfaces (D + 1 nodes each, after the bodies' nodes).
    /// `linear_solver` chooses how its Newton systems are solved.
    pub fn new(
        bodies: &[&DeformableModel<D>],
        contact: Option<&CollisionMesh<D>>,
        linear_solver: LinearSolver,
    ) -> Result<Self> {
        let mut node_offsets = vec![0];
        for body in bodies {
            node_offsets.push(node_offsets.last().unwrap() + body.node_count());
        }
        let body_nodes = *node_offsets.last().unwrap();
        let affine_offsets: Vec<usize> = (0..contact.map_or(0, |m| m.rigid.len()))
            .map(|k| body_nodes + k * (D + 1))
            .collect();
        let nodes = body_nodes + affine_offsets.len() * (D + 1);
        let mut dof = vec![u32::MAX; nodes * D];
        let mut free = 0u32;
        for (body, &offset) in bodies.iter().zip(&node_offsets) {
            for (n, &mask) in body.constrained_axes.iter().enumerate() {
                for k in 0..D {
                    if mask & (1 << k) == 0 {
                        dof[(offset + n) * D + k] = free;
                        free += 1;
                    }
                }
            }
        }
        for d in &mut dof[body_nodes * D..] {
            *d = free;
            free += 1;
        }
        let free = free as usize;
        let mut element_columns: Vec<Vec<usize>> = (0..free).map(|j| vec![j]).collect();
        // An affine body's D + 1 nodes are coupled to each other.
        for &offset in &affine_offsets {
            let (first, end) = (
                dof[offset * D] as usize,
                dof[offset * D] as usize + (D + 1) * D,
            );
            for (j, column) in element_columns[first..end].iter_mut().enumerate() {
                column.extend(first + j + 1..end);
            }
        }
        for (b, body) in bodies.iter().enumerate() {
            for e in 0..body.element_count() {
                for (i, j) in element_pairs(body, e, &dof, node_offsets[b])
                    .flatten()
                    .filter(|(i, j)| i > j)
                {
                    element_columns[j].push(i);
                }
            }
        }
        let pattern = Pattern::from_columns(element_columns);
        let elements = bodies.iter().map(|b| b.element_count()).max().unwrap_or(0);
        let near_null = linear_solver
            .iterative(free)
            .then(|| Arc::new(rigid_modes(bodies, &node_offsets, &dof)));
        let element_pattern = contact.is_some().then(|| pattern.clone());
        let matrix = SparseSpd::new(pattern, near_null.clone())?;
        let local2 = ((D + 1) * D).pow(2);
        let system = LinearSystem {
            dof,
            element_hessians: vec![0.0; elements.min(ASSEMBLY_BLOCK) * local2],
            element_slots: vec![0; elements.min(ASSEMBLY_BLOCK) * local2],
            elastic_values: Vec::new(),
            matrix,
            element_pattern,
            couplings: Vec::new(),
            needed: Vec::new(),
            pattern_grown: false,
            rhs: vec![0.0; free],
            force_floor: bodies
                .iter()
                .map(|b| {
                    FORCE_FLOOR
                        * b.material.wave_modulus()
                        * b.rest_measure
                            .iter()
                            .sum::<f64>()
                            .powf((D as f64 - 1.0) / D as f64)
                })
                .sum(),
            energy_floor: bodies
                .iter()
                .map(|b| {
                    ENERGY_FLOOR * b.material.wave_modulus() * b.rest_measure.iter().sum::<f64>()
                })
                .sum(),
            reference_key: None,
            retired_factorisations: 0,
            retired_cg_iterations: 0,
            near_null,
        };
        Ok(Self {
            system,
            buffers: Buffers {
                scratch: bodies.iter().map(|b| ForceScratch::new(b)).collect(),
                forces: vec![Vector::<D>::zeros(); nodes],
                grad: vec![Vector::<D>::zeros(); nodes],
                trial: vec![Vector::<D>::zeros(); nodes],
                trial_grad: vec![Vector::<D>::zeros(); nodes],
                step: vec![Vector::<D>::zeros(); nodes],
                chord: vec![Vector::<D>::zeros(); nodes],
                touched: vec![false; nodes],
                rest_activations: bodies
                    .iter()
                    .map(|b| vec![0.0; b.element_count()])
                    .collect(),
                rest_deformation: bodies
                    .iter()
                    .map(|b| {
                        if b.damping.is_viscous() {
                            vec![Matrix::<D>::identity(); b.element_count()]
                        } else {
                            Vec::new()
                        }
                    })
                    .collect(),
            },
            contact: contact.map(|mesh| ContactScratch::new(mesh, &node_offsets, &affine_offsets)),
            body_ends: node_offsets[1..]
                .iter()
                .copied()
                .chain(affine_offsets.iter().map(|&o| o + D + 1))
                .collect(),
            node_offsets,
            affine_offsets,
        })
    }

    /// The first of affine body k's D + 1 nodes in the concatenated array.
    pub fn affine_offset(&self, k: usize) -> usize {
        self.affine_offsets[k]
    }

    /// Body b's nodes within the concatenated position array.
    pub fn nodes_of(&self, b: usize) -> std::ops::Range<usize> {
        self.node_offsets[b]..self.node_offsets[b + 1]
    }

    /// Moves the free DOFs of `to` back towards `from` (same prescribed
    /// values) by the fraction CCD allows, so the barrier's starting point
    /// is free of intersections; returns the fraction kept.
    pub fn limit_to_collision_free(
        &mut self,
        contact: &ContactTerm<'_, D>,
        from: &[Vector<D>],
        to: &mut [Vector<D>],
    ) -> f64 {
        let Some(scratch) = self.contact.as_mut() else {
            return 1.0;
        };
        let step = &mut self.buffers.step;
        for (s, (a, b)) in step.iter_mut().zip(from.iter().zip(to.iter())) {
            *s = b - a;
        }
        let alpha = scratch.step_bound(contact, from, step);
        if alpha < 1.0 {
            for (t, (a, s)) in to.iter_mut().zip(from.iter().zip(step.iter())) {
                *t = a + s * alpha;
            }
        }
        alpha
    }

    /// Holds at `from` every body (deformable or affine) whose way from
    /// `from` to `to` would bring a surface pair into contact, until no
    /// pair comes into contact: bodies in free flight keep their guess
    /// `to`. Ends, as at most every body is held and `from` is free of
    /// contact.
    pub fn hold_back_colliding(
        &mut self,
        contact: &ContactTerm<'_, D>,
        from: &[Vector<D>],
        to: &mut [Vector<D>],
    ) {
        let Some(scratch) = self.contact.as_mut() else {
            return;
        };
        let Buffers { step, touched, .. } = &mut self.buffers;
        loop {
            for (s, (a, b)) in step.iter_mut().zip(from.iter().zip(to.iter())) {
                *s = b - a;
            }
            touched.fill(false);
            if !scratch.mark_colliding(contact, from, step, touched) {
                return;
            }
            let (mut begin, mut held) = (0, false);
            for &end in &self.body_ends {
                if touched[begin..end].iter().any(|&t| t) && to[begin..end] != from[begin..end] {
                    to[begin..end].copy_from_slice(&from[begin..end]);
                    held = true;
                }
                begin = end;
            }
            if !held {
                // Only pairs of bodies already held report contact (CCD's
                // rounding): scale the whole motion back instead.
                self.limit_to_collision_free(contact, from, to);
                return;
            }
        }
    }

    /// The gradient of the last minimisation's potential at its final point,
    /// every DOF included: on a prescribed axis, the force the constraint
    /// exerts on the body (its momentum balance, `R = m a - f_int - f_ext`).
    pub fn gradient(&self) -> &[Vector<D>] {
        &self.buffers.grad
    }

    /// Minimises the potentials (one per body, in the solver's body order)
    /// and the affine bodies' plus the barrier over the free DOFs, starting
    /// from `x` (the bodies' positions concatenated, then the affine
    /// bodies' nodes; prescribed DOFs must already hold their values and,
    /// with contact, `x` must be free of intersections).
    pub fn minimise(
        &mut self,
        potentials: &[Potential<'_, D>],
        affine: &[AffinePotential<D>],
        contact: Option<&ContactTerm<'_, D>>,
        x: &mut [Vector<D>],
        settings: &NewtonSettings,
    ) -> Result<NewtonReport> {
        let contact = contact.and_then(|c| self.contact.as_mut().map(|s| (c, s)));
        self.system.minimise(
            Terms { potentials, affine },
            contact,
            &self.node_offsets,
            x,
            settings,
            &mut self.buffers,
        )
    }
}

/// The rigid motions at the free DOFs (`dof`: node-major, each node's
/// free axes consecutive), the multigrid near-null space: D translations
/// and a rotation in each coordinate plane about the centroid of the
/// bodies' rest nodes. The affine bodies' nodes (after the bodies') are
/// taken at the identity pose, `t = 0` and `a_k = e_k`, on which a
/// rotation acts as on points and a translation moves `t` alone.
fn rigid_modes<const D: usize>(
    bodies: &[&DeformableModel<D>],
    node_offsets: &[usize],
    dof: &[u32],
) -> NearNull
where
    Dim<D>: Spatial<D>,
{
    let rest: Vec<Vector<D>> = bodies
        .iter()
        .flat_map(|b| b.mesh.positions.iter().copied())
        .collect();
    let centroid = rest.iter().sum::<Vector<D>>() / rest.len().max(1) as f64;
    let body_nodes = *node_offsets.last().unwrap();
    let planes = rotation_planes::<D>();
    let modes = D + planes.len();
    let (mut block_ptr, mut rows) = (vec![0], Vec::new());
    for n in 0..dof.len() / D {
        let (point, translates) = if n < body_nodes {
            (rest[n] - centroid, true)
        } else {
            let k = (n - body_nodes) % (D + 1);
            let mut p = Vector::<D>::zeros();
            if k > 0 {
                p[k - 1] = 1.0;
            }
            (p, k == 0)
        };
        let mut free = 0;
        for axis in 0..D {
            if dof[n * D + axis] == u32::MAX {
                continue;
            }
            free += 1;
            rows.extend((0..modes).map(|m| {
                if m < D && !translates {
                    0.0
                } else {
                    rigid_mode(&planes, &point, axis, m)
                }
            }));
        }
        if free > 0 {
            block_ptr.push(block_ptr.last().unwrap() + free);
        }
    }
    NearNull {
        block_ptr,
        modes,
        rows,
    }
}

/// The free-DOF pair `(row, column)` of each entry of element e's Hessian
/// of `body` (nodes from `offset` on; local entries row-major), `None`
/// where either DOF is prescribed.
fn element_pairs<'a, const D: usize>(
    body: &'a DeformableModel<D>,
    e: usize,
    dof: &'a [u32],
    offset: usize,
) -> impl Iterator<Item = Option<(usize, usize)>> + 'a
where
    Dim<D>: Spatial<D>,
{
    let local = (D + 1) * D;
    let nodes = body.mesh.element(e);
    let dof_of = move |p: usize| dof[(offset + nodes[p / D] as usize) * D + p % D];
    (0..local * local).map(move |pq| {
        let (i, j) = (dof_of(pq / local), dof_of(pq % local));
        (i != u32::MAX && j != u32::MAX).then_some((i as usize, j as usize))
    })
}

/// The terms of a minimisation besides the barrier: the deformable bodies'
/// potentials and the affine bodies'.
#[derive(Clone, Copy)]
struct Terms<'t, 'a, const D: usize> {
    potentials: &'t [Potential<'a, D>],
    affine: &'t [AffinePotential<D>],
}

/// The barrier term of a minimisation with its scratch.
type Contact<'s, 't, const D: usize> = Option<(&'t ContactTerm<'t, D>, &'s mut ContactScratch<D>)>;

impl LinearSystem {
    fn free_norm<const D: usize>(&self, g: &[Vector<D>]) -> f64 {
        self.free_norm_from(0, g)
    }

    /// The norm over free DOFs of `g`, the values of the nodes from `offset` on.
    fn free_norm_from<const D: usize>(&self, offset: usize, g: &[Vector<D>]) -> f64 {
        let mut s = 0.0;
        for (n, gn) in g.iter().enumerate() {
            for k in 0..D {
                if self.dof[(offset + n) * D + k] != u32::MAX {
                    s += gn[k] * gn[k];
                }
            }
        }
        s.sqrt()
    }

    /// Numeric factorisations so far, of this matrix and those it replaced.
    fn factorisations(&self) -> usize {
        self.retired_factorisations + self.matrix.factorisations()
    }

    /// CG iterations so far, of this matrix and those it replaced.
    fn cg_iterations(&self) -> usize {
        self.retired_cg_iterations + self.matrix.cg_iterations()
    }

    /// Makes the matrix pattern hold every coupling the barrier needs at
    /// `x`. At the start of a minimisation (`start`) the pattern becomes
    /// exactly the one needed there, so that it depends on the step's
    /// starting state alone; later it only grows, so that the symbolic
    /// factorisation is redone only when a new coupling appears.
    fn fit_pattern<const D: usize>(
        &mut self,
        scratch: &mut ContactScratch<D>,
        x: &[Vector<D>],
        start: bool,
    ) -> Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        let mut needed = std::mem::take(&mut self.needed);
        needed.clear();
        scratch.for_each_coupling(x, |a, b| {
            needed.push((a.max(b) as u32, a.min(b) as u32));
        });
        needed.sort_unstable();
        needed.dedup();
        let grown = if start {
            (needed != self.couplings || self.pattern_grown).then(|| needed.clone())
        } else {
            let mut known = self.couplings.iter().peekable();
            let covered = needed.iter().all(|pair| {
                while known.next_if(|&k| k < pair).is_some() {}
                known.peek() == Some(&pair)
            });
            (!covered).then(|| {
                let mut union = self.couplings.clone();
                union.extend_from_slice(&needed);
                union.sort_unstable();
                union.dedup();
                union
            })
        };
        self.needed = needed;
        let Some(couplings) = grown else {
            return Ok(());
        };
        let dof = &self.dof;
        let mut extra = Vec::new();
        for &(a, b) in &couplings {
            for i in 0..D {
                for k in 0..D {
                    let (r, c) = (dof[a as usize * D + i], dof[b as usize * D + k]);
                    if r != u32::MAX && c != u32::MAX && r != c {
                        extra.push((r.min(c) as usize, r.max(c) as usize));
                    }
                }
            }
        }
        extra.sort_unstable();
        extra.dedup();
        let pattern = self
            .element_pattern
            .as_ref()
            .expect("a solver with contact keeps its element pattern")
            .merged(&extra);
        if start {
            self.retired_factorisations += self.matrix.factorisations();
            self.retired_cg_iterations += self.matrix.cg_iterations();
            self.matrix = SparseSpd::new(pattern, self.near_null.clone())?;
        } else {
            self.matrix.grow_pattern(pattern)?;
        }
        self.pattern_grown = !start;
        self.couplings = couplings;
        self.reference_key = None;
        Ok(())
    }

    /// Makes the matrix's reference factor that of the Hessian of the
    /// potentials at the bodies' rest shapes: passive material (activation
    /// 0), the viscous term with `F_n = I`, the same
    /// inertia and damping coefficients. It depends on the model and those
    /// coefficients alone, not on the state, so a run resumed from a
    /// checkpoint computes the same one; it is recomputed only when the
    /// coefficients change (a new dt). Near rest it is close to the
    /// Hessian of every Newton iteration, and CG preconditioned by it
    /// replaces most factorisations of a run.
    fn update_reference<const D: usize>(
        &mut self,
        potentials: &[Potential<'_, D>],
        rest_activations: &[Vec<f64>],
        rest_deformation: &[Vec<Matrix<D>>],
    ) where
        Dim<D>: Spatial<D>,
    {
        let key: Vec<[Option<u64>; 3]> = potentials
            .iter()
            .map(|p| {
                [
                    p.inertia.map(|(_, c)| c.to_bits()),
                    p.mass_damping.map(|(_, c)| c.to_bits()),
                    p.viscous.map(|(_, c)| c.to_bits()),
                ]
            })
            .collect();
        if self.reference_key.as_ref() == Some(&key) && !self.matrix.reference_lost() {
            return;
        }
        let reference: Vec<Potential<'_, D>> = potentials
            .iter()
            .enumerate()
            .map(|(b, p)| {
                let rest = p.body.mesh.positions.as_slice();
                Potential {
                    body: p.body,
                    activations: &rest_activations[b],
                    inertia: p.inertia.map(|(_, c)| (rest, c)),
                    mass_damping: p.mass_damping.map(|(_, c)| (rest, c)),
                    viscous: p.viscous.map(|(_, c)| (rest_deformation[b].as_slice(), c)),
                    external: p.external,
                }
            })
            .collect();
        let rest: Vec<Vector<D>> = potentials
            .iter()
            .flat_map(|p| p.body.mesh.positions.iter().copied())
            .collect();
        self.assemble(
            Terms {
                potentials: &reference,
                affine: &[],
            },
            &rest,
            EigenFilter::Clamp,
        );
        self.matrix.set_reference();
        self.reference_key = Some(key);
    }

    /// The Hessian of the potentials at `x` into the matrix, the element
    /// tangents made definite by `filter` (the affine bodies'
    /// orthogonality projected to PSD).
    fn assemble<const D: usize>(
        &mut self,
        terms: Terms<'_, '_, D>,
        x: &[Vector<D>],
        filter: EigenFilter,
    ) where
        Dim<D>: Spatial<D>,
    {
        let potentials = terms.potentials;
        let local2 = ((D + 1) * D).pow(2);
        self.matrix.values_mut().fill(0.0);
        let mut offset = 0;
        for potential in potentials {
            let xb = &x[offset..offset + potential.body.node_count()];
            let elements = potential.body.element_count();
            for first in (0..elements).step_by(ASSEMBLY_BLOCK) {
                let count = ASSEMBLY_BLOCK.min(elements - first);
                let (dof, matrix) = (&self.dof, &self.matrix);
                self.element_hessians[..count * local2]
                    .par_chunks_mut(local2 * ASSEMBLY_TASK)
                    .zip(
                        self.element_slots[..count * local2].par_chunks_mut(local2 * ASSEMBLY_TASK),
                    )
                    .enumerate()
                    .for_each(|(chunk, (out, slots))| {
                        let blocks = out
                            .chunks_exact_mut(local2)
                            .zip(slots.chunks_exact_mut(local2));
                        for (i, (h, s)) in blocks.enumerate() {
                            let e = first + chunk * ASSEMBLY_TASK + i;
                            potential.element_hessian(e, xb, h, filter);
                            let pairs = element_pairs(potential.body, e, dof, offset);
                            for (slot, pair) in s.iter_mut().zip(pairs) {
                                *slot = match pair {
                                    Some((i, j)) if i >= j => matrix.entry(i, j) as u32,
                                    _ => u32::MAX,
                                };
                            }
                        }
                    });
                let values = self.matrix.values_mut();
                let slots = &self.element_slots[..count * local2];
                for (&slot, &h) in slots.iter().zip(&self.element_hessians) {
                    if slot != u32::MAX {
                        values[slot as usize] += h;
                    }
                }
            }
            offset += potential.body.node_count();
        }
        let mut offset = 0;
        for potential in potentials {
            let body = potential.body;
            let inertia = potential.inertia.map_or(0.0, |(_, c)| c)
                + potential.mass_damping.map_or(0.0, |(_, c)| c);
            if inertia != 0.0 {
                for n in 0..body.node_count() {
                    for k in 0..D {
                        let i = self.dof[(offset + n) * D + k];
                        if i != u32::MAX {
                            let d = self.matrix.diagonal(i as usize);
                            self.matrix.values_mut()[d] += body.mass[n] * inertia;
                        }
                    }
                }
            }
            offset += body.node_count();
        }
        for a in terms.affine {
            a.hessian_blocks(x, true, |i, j, h| self.add_block(i, j, h));
        }
    }

    /// Adds the barrier's Hessian at `x` (with `project`, each pair's
    /// projected to PSD) to the matrix.
    fn add_contact<const D: usize>(
        &mut self,
        scratch: &mut ContactScratch<D>,
        x: &[Vector<D>],
        project: bool,
    ) where
        Dim<D>: Spatial<D>,
    {
        scratch.for_each_hessian_block(x, project, |a, b, h| self.add_block(a, b, h));
    }

    /// Adds the lower-triangle part of the block `h` joining nodes a and b.
    fn add_block<const D: usize>(&mut self, a: usize, b: usize, h: &Matrix<D>) {
        for i in 0..D {
            for k in 0..D {
                let (r, c) = (self.dof[a * D + i], self.dof[b * D + k]);
                if r != u32::MAX && c != u32::MAX && r >= c {
                    let slot = self.matrix.entry(r as usize, c as usize);
                    self.matrix.values_mut()[slot] += h[(i, k)];
                }
            }
        }
    }

    /// `E(x)`: the potentials of the bodies plus the barrier.
    fn energy<const D: usize>(
        terms: Terms<'_, '_, D>,
        contact: &mut Option<&mut ContactScratch<D>>,
        x: &[Vector<D>],
    ) -> f64
    where
        Dim<D>: Spatial<D>,
    {
        let mut offset = 0;
        let mut e = 0.0;
        for p in terms.potentials {
            e += p.energy(&x[offset..offset + p.body.node_count()]);
            offset += p.body.node_count();
        }
        for a in terms.affine {
            e += a.energy(x);
        }
        if let Some(scratch) = contact {
            e += scratch.energy(x);
        }
        e
    }

    /// `grad E(x)` into `grad`, the internal forces into `forces`; returns
    /// the number of barrier pairs within `dhat`.
    fn gradient<const D: usize>(
        terms: Terms<'_, '_, D>,
        contact: &mut Option<&mut ContactScratch<D>>,
        x: &[Vector<D>],
        scratch: &mut [ForceScratch<D>],
        forces: &mut [Vector<D>],
        grad: &mut [Vector<D>],
    ) -> usize
    where
        Dim<D>: Spatial<D>,
    {
        let mut offset = 0;
        for (p, s) in terms.potentials.iter().zip(scratch.iter_mut()) {
            let r = offset..offset + p.body.node_count();
            p.gradient(&x[r.clone()], s, &mut forces[r.clone()], &mut grad[r]);
            offset += p.body.node_count();
        }
        grad[offset..].fill(Vector::<D>::zeros());
        for a in terms.affine {
            a.add_gradient(x, grad);
        }
        contact.as_mut().map_or(0, |c| c.add_gradient(x, grad))
    }

    /// Puts in `trial` the point `alpha` along the Newton step from `x`: the
    /// straight line, with the affine bodies' rotations on their curve
    /// (`AffinePotential::retract`). The curve is checked by CCD along the
    /// chord from `x` (the straight path to the trial point must keep every
    /// pair apart) and `alpha` shrunk until it does; returns that `alpha`.
    fn trial_point<const D: usize>(
        terms: Terms<'_, '_, D>,
        (term, contact): (
            Option<&ContactTerm<'_, D>>,
            &mut Option<&mut ContactScratch<D>>,
        ),
        x: &[Vector<D>],
        step: &[Vector<D>],
        mut alpha: f64,
        trial: &mut [Vector<D>],
        chord: &mut [Vector<D>],
    ) -> f64
    where
        Dim<D>: Spatial<D>,
    {
        loop {
            for (t, (xn, s)) in trial.iter_mut().zip(x.iter().zip(step)) {
                *t = xn + s * alpha;
            }
            let mut curved = false;
            for a in terms.affine {
                curved |= a.retract(x, step, alpha, trial);
            }
            let (Some(term), Some(c), true) = (term, contact.as_deref_mut(), curved) else {
                return alpha;
            };
            for (d, (t, xn)) in chord.iter_mut().zip(trial.iter().zip(x)) {
                *d = t - xn;
            }
            let bound = c.step_bound(term, x, chord);
            if bound >= 1.0 {
                return alpha;
            }
            alpha *= bound;
        }
    }

    fn minimise<const D: usize>(
        &mut self,
        terms: Terms<'_, '_, D>,
        contact: Contact<'_, '_, D>,
        node_offsets: &[usize],
        x: &mut [Vector<D>],
        settings: &NewtonSettings,
        buffers: &mut Buffers<D>,
    ) -> Result<NewtonReport>
    where
        Dim<D>: Spatial<D>,
    {
        let potentials = terms.potentials;
        let name = || {
            potentials
                .iter()
                .map(|p| format!("'{}'", p.body.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let began = Instant::now();
        let factorisations_before = self.factorisations();
        let cg_before = self.cg_iterations();
        self.matrix.forget_factor();
        let (term, mut contact) = match contact {
            Some((term, scratch)) => (Some(term), Some(scratch)),
            None => (None, None),
        };
        let mut adaptive = false;
        if let (Some(term), Some(scratch)) = (term, contact.as_mut()) {
            // The mean mass of the bodies' nodes (IPC's kappa scale).
            let mass: f64 = potentials
                .iter()
                .map(|p| p.body.mass.iter().sum::<f64>())
                .sum();
            let nodes: usize = potentials.iter().map(|p| p.body.node_count()).sum();
            let inertia = potentials
                .iter()
                .filter_map(|p| p.inertia.map(|(_, c)| c))
                .fold(1.0f64, f64::max);
            adaptive = scratch.start(term, x, mass / nodes as f64, inertia);
        }
        let active = Self::gradient(
            terms,
            &mut contact,
            x,
            &mut buffers.scratch,
            &mut buffers.forces,
            &mut buffers.grad,
        );
        if adaptive && active > 0 {
            // The barrier's own gradient at unit stiffness, against the rest.
            let unit = contact.as_mut().expect("contact");
            let kappa = unit.barrier.stiffness;
            buffers.trial_grad.fill(Vector::<D>::zeros());
            unit.barrier.stiffness = 1.0;
            unit.add_gradient(x, &mut buffers.trial_grad);
            unit.barrier.stiffness = kappa;
            for (g, b) in buffers.grad.iter_mut().zip(&buffers.trial_grad) {
                *g -= b * kappa;
            }
            let dof = &self.dof;
            unit.balance(&buffers.grad, &buffers.trial_grad, |n, k| {
                dof[n * D + k] != u32::MAX
            });
            let kappa = unit.barrier.stiffness;
            for (g, b) in buffers.grad.iter_mut().zip(&buffers.trial_grad) {
                *g += b * kappa;
            }
        }
        let (mut active, mut frictional) = (active, false);
        if let (Some(term), Some(scratch)) = (term, contact.as_mut()) {
            // Friction is frozen at `term.lag_at` with the stiffness just
            // chosen; the gradient then includes it.
            frictional = scratch.lag_friction(term) > 0;
            if frictional {
                active = Self::gradient(
                    terms,
                    &mut contact,
                    x,
                    &mut buffers.scratch,
                    &mut buffers.forces,
                    &mut buffers.grad,
                );
            }
        }
        let Buffers {
            scratch,
            forces,
            grad,
            trial,
            trial_grad,
            step,
            chord,
            rest_activations,
            rest_deformation,
            ..
        } = buffers;
        let externals: f64 = potentials
            .iter()
            .zip(node_offsets)
            .map(|(p, &offset)| self.free_norm_from(offset, p.external))
            .fold(0.0, f64::hypot);
        let g0 = self
            .free_norm(grad)
            .max(externals)
            .max(self.free_norm(forces));
        if !g0.is_finite() {
            return Err(PiolaError::NonFinite {
                quantity: "energy gradient",
                location: format!("body {}", name()),
                time: f64::NAN,
            });
        }
        // Forces below this are rounding of the positions amplified by the
        // stiffness: no Newton step can reduce them further.
        let floor = self.force_floor;
        let converged = |g: f64| g <= settings.tolerance * g0 || g <= floor;
        let round_off = |g: f64| g > settings.tolerance * g0 && g <= floor;
        let g_start = self.free_norm(grad);
        let mut report = NewtonReport {
            iterations: 0,
            relative_residual: if g0 > 0.0 { g_start / g0 } else { 0.0 },
            converged: converged(g_start),
            round_off: round_off(g_start),
            factorisations: 0,
            cg_iterations: 0,
            contact_pairs: active,
            barrier_stiffness: contact.as_ref().map_or(0.0, |c| c.barrier.stiffness),
            friction_updates: usize::from(frictional),
            times: NewtonTimes::default(),
        };
        if report.converged || self.matrix.dimension() == 0 {
            report.converged = true;
            report.times = report.times.finish(began, contact.as_deref());
            return Ok(report);
        }
        if contact.is_none() {
            self.update_reference(potentials, rest_activations, rest_deformation);
        }
        let mut energy = Self::energy(terms, &mut contact, x);
        let mut full_step = false;
        // Clamped curvatures, and absolute values for the step after one
        // whose line search had to backtrack (its model overshot).
        let mut filter = EigenFilter::Clamp;
        while report.iterations < settings.max_iterations {
            report.iterations += 1;
            if let Some(c) = contact.as_mut() {
                self.fit_pattern(c, x, report.iterations == 1)?;
            }
            for (n, g) in grad.iter().enumerate() {
                for k in 0..D {
                    let i = self.dof[n * D + k];
                    if i != u32::MAX {
                        self.rhs[i as usize] = -g[k];
                    }
                }
            }
            // With contact, after a full step (the quadratic model was
            // good) the exact Hessian first: the elastic tangents as they
            // are, then made definite, each with the barrier's exact
            // Hessian; near a stable equilibrium the whole matrix is
            // definite without projecting each term (which drops curvature
            // and makes Newton converge only linearly); where neither is
            // definite, and after a backtracked step, the projected terms.
            let mut exact = false;
            if let Some(c) = contact.as_deref_mut().filter(|_| full_step) {
                for elastic in [EigenFilter::Keep, EigenFilter::Clamp] {
                    self.assemble(terms, x, elastic);
                    self.elastic_values.clear();
                    self.elastic_values.extend_from_slice(self.matrix.values());
                    self.add_contact(c, x, false);
                    let solve_start = Instant::now();
                    exact = self.matrix.solve_if_definite(&mut self.rhs);
                    report.times.solve += solve_start.elapsed().as_secs_f64();
                    if exact {
                        break;
                    }
                    self.matrix
                        .values_mut()
                        .copy_from_slice(&self.elastic_values);
                }
                if !exact {
                    self.add_contact(c, x, true);
                }
            } else {
                self.assemble(terms, x, filter);
                if let Some(c) = contact.as_deref_mut() {
                    self.add_contact(c, x, true);
                }
            }
            let solve_start = Instant::now();
            let solved = if exact {
                Ok(0.0)
            } else {
                self.matrix.solve(&mut self.rhs)
            };
            report.times.solve += solve_start.elapsed().as_secs_f64();
            solved.map_err(|e| match e {
                PiolaError::NotConverged { solver, detail } => PiolaError::NotConverged {
                    solver,
                    detail: format!("body {}: {detail}", name()),
                },
                other => other,
            })?;
            let mut slope = 0.0;
            for (n, (g, s)) in grad.iter().zip(step.iter_mut()).enumerate() {
                for k in 0..D {
                    let i = self.dof[n * D + k];
                    s[k] = if i != u32::MAX {
                        self.rhs[i as usize]
                    } else {
                        0.0
                    };
                    slope += g[k] * s[k];
                }
            }
            // The largest step that keeps every surface pair apart (CCD);
            // the line search starts there.
            let mut alpha = match (term, contact.as_mut()) {
                (Some(term), Some(c)) => c.step_bound(term, x, step),
                _ => 1.0,
            };
            // Backtracking line search (Armijo, c = 1e-4). When the predicted
            // decrease is below what the energy can resolve (it is a sum of
            // terms like mu/2 (|F|^2 - 3) that lose ~1e-16 of their size to
            // cancellation), the energy cannot rank the points: then the full
            // step is judged by the gradient norm instead.
            let gradient_norm = self.free_norm(grad);
            let step_size = step.iter().map(|s| s.amax()).fold(0.0, f64::max);
            let reach = x.iter().map(|p| p.amax()).fold(0.0, f64::max);
            let unresolved = -slope <= ENERGY_RESOLUTION * energy.abs() + self.energy_floor;
            let mut accepted = false;
            let mut gradient_updated = false;
            filter = EigenFilter::Clamp;
            for attempt in 0..40 {
                alpha =
                    Self::trial_point(terms, (term, &mut contact), x, step, alpha, trial, chord);
                if alpha * step_size <= f64::EPSILON * reach {
                    // The step has shrunk below the rounding of the positions.
                    break;
                }
                let e = Self::energy(terms, &mut contact, trial);
                if e.is_finite() && e <= energy + 1e-4 * alpha * slope {
                    energy = e;
                    accepted = true;
                    break;
                }
                if attempt == 0 && e.is_finite() && unresolved {
                    report.contact_pairs =
                        Self::gradient(terms, &mut contact, trial, scratch, forces, trial_grad);
                    if self.free_norm(trial_grad) < gradient_norm {
                        energy = e;
                        accepted = true;
                        gradient_updated = true;
                        std::mem::swap(grad, trial_grad);
                        break;
                    }
                }
                alpha *= 0.5;
                filter = EigenFilter::Abs;
            }
            if !accepted {
                // Stagnation at round-off: the energy cannot rank the
                // points and the full step did not lower the gradient.
                report.relative_residual = gradient_norm / g0;
                report.round_off = unresolved;
                report.converged = unresolved;
                break;
            }
            full_step = alpha == 1.0;
            x.copy_from_slice(trial);
            let previous_min_distance =
                contact.as_ref().map_or(f64::INFINITY, |c| c.min_distance());
            if !gradient_updated {
                report.contact_pairs =
                    Self::gradient(terms, &mut contact, x, scratch, forces, grad);
            }
            if adaptive
                && contact
                    .as_mut()
                    .is_some_and(|c| c.stiffen(previous_min_distance))
            {
                energy = Self::energy(terms, &mut contact, x);
                report.contact_pairs =
                    Self::gradient(terms, &mut contact, x, scratch, forces, grad);
            }
            let g = self.free_norm(grad);
            report.relative_residual = g / g0;
            if converged(g) {
                report.converged = true;
                report.round_off = round_off(g);
                break;
            }
        }
        report.barrier_stiffness = contact.as_ref().map_or(0.0, |c| c.barrier.stiffness);
        report.factorisations = self.factorisations() - factorisations_before;
        report.cg_iterations = self.cg_iterations() - cg_before;
        report.times = report.times.finish(began, contact.as_deref());
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deformable::{DeformableDesc, SimplexMesh};
    use crate::material::{Lame, LinearIsotropic, MaterialModel};

    #[test]
    fn element_hessian_matches_finite_difference_of_gradient() {
        let mesh = SimplexMesh::<3>::new(
            vec![
                Vector::<3>::zeros(),
                Vector::<3>::x(),
                Vector::<3>::y(),
                Vector::<3>::z(),
            ],
            vec![0, 1, 2, 3],
        )
        .unwrap();
        let material = MaterialModel::LinearIsotropic(LinearIsotropic::new(
            Lame::from_young_poisson(1e3, 0.3).unwrap(),
        ));
        let mut desc = DeformableDesc::new("tet", mesh, material, 10.0);
        desc.damping = crate::deformable::Damping {
            shear_viscosity: 2.0,
            volume_viscosity: 1.0,
            mass: 0.5,
        };
        let body = DeformableModel::new(desc).unwrap();
        let x: Vec<Vector<3>> = vec![
            Vector::<3>::new(0.01, -0.02, 0.0),
            Vector::<3>::new(1.1, 0.05, -0.1),
            Vector::<3>::new(0.1, 0.9, 0.05),
            Vector::<3>::new(-0.05, 0.1, 1.2),
        ];
        let x_hat: Vec<Vector<3>> = x.iter().map(|p| p * 0.9).collect();
        let f_n = vec![Matrix::<3>::identity() * 1.05];
        let ext = vec![Vector::<3>::new(0.0, -1.0, 0.0); 4];
        let acts = vec![0.0];
        let pot = Potential {
            body: &body,
            activations: &acts,
            inertia: Some((&x_hat, 100.0)),
            mass_damping: Some((&x_hat, 5.0)),
            viscous: Some((&f_n, 10.0)),
            external: &ext,
        };
        let mut h = vec![0.0; 144];
        pot.element_hessian(0, &x, &mut h, EigenFilter::Clamp);
        let mut scratch = ForceScratch::new(&body);
        let mut forces = vec![Vector::<3>::zeros(); 4];
        let (mut gp, mut gm) = (vec![Vector::<3>::zeros(); 4], vec![Vector::<3>::zeros(); 4]);
        let eps = 1e-6;
        for col in 0..12 {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[col / 3][col % 3] += eps;
            xm[col / 3][col % 3] -= eps;
            pot.gradient(&xp, &mut scratch, &mut forces, &mut gp);
            pot.gradient(&xm, &mut scratch, &mut forces, &mut gm);
            for row in 0..12 {
                let fd = (gp[row / 3][row % 3] - gm[row / 3][row % 3]) / (2.0 * eps);
                // Node-mass diagonal terms are added at assembly, not in the element Hessian.
                let m = if row == col {
                    body.mass[row / 3] * (100.0 + 5.0)
                } else {
                    0.0
                };
                // The gradient is linear in x here (linear material, frozen viscous F):
                // central differences are exact up to rounding, ~1e-8 of the entries.
                assert!(
                    (fd - h[row * 12 + col] - m).abs() < 1e-6 * (1.0 + fd.abs()),
                    "({row},{col}) fd {fd} h {}",
                    h[row * 12 + col] + m
                );
            }
        }
        // The energy gradient is consistent with the energy (central difference).
        pot.gradient(&x, &mut scratch, &mut forces, &mut gp);
        for col in 0..12 {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[col / 3][col % 3] += eps;
            xm[col / 3][col % 3] -= eps;
            let fd = (pot.energy(&xp) - pot.energy(&xm)) / (2.0 * eps);
            assert!((fd - gp[col / 3][col % 3]).abs() < 1e-6 * (1.0 + fd.abs()));
        }
    }
}
