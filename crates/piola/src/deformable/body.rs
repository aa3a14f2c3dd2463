//! A simplicial mesh as a deformable body: the rest-state precompute of
//! Teran et al. 2003 and everything else that does not change during a run.

use super::boundary::Constraint;
use super::loads::Load;
use super::mesh::SimplexMesh;
use super::rest_lanes::{group_rest_lanes, MetricLanes, RestLanes};
use crate::dim::{inverse, Dim, Matrix, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::linalg::lanes::LANES;
use crate::material::{Material, MaterialModel, MaterialPoint, PlaneMode};

/// Viscous damping. The damping stress acts on the Green strain rate
/// `E_dot = sym(F^T F_dot)`, so rigid motion is never damped:
/// `S_d = 2 eta E_dot + zeta tr(E_dot) I`, `P_d = F S_d`. In the small-strain
/// limit this is Rayleigh stiffness-proportional damping with
/// `eta = k mu`, `zeta = k lambda` (see [`Damping::stiffness_proportional`]).
/// `mass` adds Rayleigh mass-proportional damping `f = -mass * m v` (1/s),
/// which also damps rigid motion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Damping {
    /// Shear viscosity eta (Pa s).
    pub shear_viscosity: f64,
    /// Bulk-like viscosity zeta (Pa s).
    pub volume_viscosity: f64,
    /// Mass-proportional coefficient (1/s).
    pub mass: f64,
}

impl Damping {
    /// Rayleigh stiffness-proportional damping with coefficient `k` seconds.
    pub fn stiffness_proportional(k: f64, lame: crate::material::Lame) -> Self {
        Self {
            shear_viscosity: k * lame.mu,
            volume_viscosity: k * lame.lambda,
            mass: 0.0,
        }
    }

    pub fn is_viscous(&self) -> bool {
        self.shear_viscosity != 0.0 || self.volume_viscosity != 0.0
    }

    /// The viscous first Piola stress for a deformation gradient and its rate.
    #[inline(always)]
    pub fn first_piola<const D: usize>(&self, f: &Matrix<D>, f_dot: &Matrix<D>) -> Matrix<D> {
        let ft_fdot = f.transpose() * f_dot;
        let e_dot = 0.5 * (ft_fdot + ft_fdot.transpose());
        let s = 2.0 * self.shear_viscosity * e_dot
            + Matrix::<D>::identity() * (self.volume_viscosity * e_dot.trace());
        f * s
    }
}

/// Description of a deformable body, before precompute.
#[derive(Debug, Clone)]
pub struct DeformableDesc<const D: usize> {
    pub name: String,
    pub mesh: SimplexMesh<D>,
    pub material: MaterialModel,
    /// Mass density (kg/m^3 in 3D, kg/m^2 in 2D).
    pub density: f64,
    pub damping: Damping,
    /// Fiber direction per element (rest coordinates); `None` = x axis.
    pub fibers: Option<Vec<Vector<D>>>,
    /// 2D: the solid the body stands for (outputs give plane strain its
    /// out-of-plane stress); ignored in 3D.
    pub plane_mode: PlaneMode,
    pub constraints: Vec<Constraint<D>>,
    /// The reaction set of each constraint, numbered from 0 in order of
    /// first use (the constraints of one set report one summed reaction,
    /// e.g. the per-node constraints of a scene's rotation); empty: each
    /// constraint its own set.
    pub constraint_sets: Vec<u32>,
    /// The point each reaction set's moment is taken about, one per set
    /// (empty: the origin for every set).
    pub reaction_points: Vec<Vector<D>>,
    pub loads: Vec<Load<D>>,
    /// Muscle activation over time as piecewise-linear `(time, level)` keys.
    pub activation: Vec<(f64, f64)>,
}

impl<const D: usize> DeformableDesc<D> {
    pub fn new(
        name: impl Into<String>,
        mesh: SimplexMesh<D>,
        material: MaterialModel,
        density: f64,
    ) -> Self {
        Self {
            name: name.into(),
            mesh,
            material,
            density,
            damping: Damping::default(),
            fibers: None,
            plane_mode: PlaneMode::default(),
            constraints: Vec::new(),
            constraint_sets: Vec::new(),
            reaction_points: Vec::new(),
            loads: Vec::new(),
            activation: Vec::new(),
        }
    }
}

/// The immutable, precomputed part of a deformable body.
#[derive(Debug, Clone)]
pub struct DeformableModel<const D: usize> {
    pub name: String,
    pub mesh: SimplexMesh<D>,
    pub material: MaterialModel,
    pub density: f64,
    pub damping: Damping,
    /// `Dm^-1` per element.
    pub dm_inv: Vec<Matrix<D>>,
    /// Rest measure (volume in 3D, area in 2D) per element.
    pub rest_measure: Vec<f64>,
    /// The smallest element altitude at rest ([`Self::min_altitude`]).
    min_altitude: f64,
    /// The same rest data grouped [`LANES`] elements at a time, for the
    /// explicit force loop's vector loads, in its two forms (see
    /// [`super::rest_lanes`]): `Dm^-1` and `-V` ...
    pub rest_lanes: Vec<RestLanes<D>>,
    /// ... and `-V Dm^-1 Dm^-T` and `det Dm^-1`.
    pub metric_lanes: Vec<MetricLanes<D>>,
    /// Lumped node masses: every element gives `rho V / (D + 1)` to each node.
    pub mass: Vec<f64>,
    /// Fixed partition of the elements for the force accumulation
    /// (see [`super::forces`]); depends on the mesh only, never on the thread count.
    pub blocks: Vec<ElementBlock>,
    pub fibers: Vec<Vector<D>>,
    /// See [`DeformableDesc::plane_mode`].
    pub plane_mode: PlaneMode,
    pub constraints: Vec<Constraint<D>>,
    /// The reaction set of each constraint (see [`DeformableDesc::constraint_sets`]).
    pub constraint_sets: Vec<u32>,
    /// Per reaction set, the point its moment is about.
    pub reaction_points: Vec<Vector<D>>,
    /// Bit k set: axis k of the node is prescribed by a constraint, or the
    /// node is held by an attachment to a rigid body (then also the bit
    /// [`crate::attachment::HELD`]).
    pub constrained_axes: Vec<u8>,
    pub loads: Vec<Load<D>>,
    pub activation: Vec<(f64, f64)>,
}

/// Rest elements whose measure is below this fraction of (longest edge)^D / D!
/// are rejected as degenerate: such slivers give unusable `Dm^-1`.
const DEGENERATE_RATIO: f64 = 1e-12;

impl<const D: usize> DeformableModel<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(desc: DeformableDesc<D>) -> Result<Self> {
        let DeformableDesc {
            name,
            mesh,
            material,
            density,
            damping,
            fibers,
            plane_mode,
            constraints,
            constraint_sets,
            reaction_points,
            loads,
            activation,
        } = desc;
        let constraint_sets = if constraint_sets.is_empty() {
            (0..constraints.len() as u32).collect()
        } else {
            let numbered = constraint_sets.len() == constraints.len()
                && constraint_sets
                    .iter()
                    .scan(0u32, |next, &s| {
                        let ok = s <= *next;
                        *next = (*next).max(s + 1);
                        Some(ok)
                    })
                    .all(|ok| ok);
            if !numbered {
                return Err(PiolaError::InvalidInput(format!(
                    "body '{name}': {} constraint sets for {} constraints, or not numbered from 0 in order of first use",
                    constraint_sets.len(),
                    constraints.len()
                )));
            }
            constraint_sets
        };
        let sets = constraint_sets.last().map_or(0, |&s| s as usize + 1);
        let reaction_points = if reaction_points.is_empty() {
            vec![Vector::<D>::zeros(); sets]
        } else if reaction_points.len() != sets {
            return Err(PiolaError::InvalidInput(format!(
                "body '{name}': {} reaction points for {sets} constraint sets",
                reaction_points.len()
            )));
        } else if let Some(k) = reaction_points
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(PiolaError::InvalidInput(format!(
                "body '{name}': the reaction point of constraint set {k} is not finite"
            )));
        } else {
            reaction_points
        };
        if !(density.is_finite() && density > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "body '{name}': density {density} must be positive"
            )));
        }
        for (label, v) in [
            ("shear_viscosity", damping.shear_viscosity),
            ("volume_viscosity", damping.volume_viscosity),
            ("mass damping", damping.mass),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PiolaError::InvalidInput(format!(
                    "body '{name}': {label} {v} must be non-negative"
                )));
            }
        }
        let element_count = mesh.element_count();
        let measure_name = if D == 2 { "area" } else { "volume" };
        let mut dm_inv = Vec::with_capacity(element_count);
        let mut rest_measure = Vec::with_capacity(element_count);
        let mut mass = vec![0.0; mesh.node_count()];
        for e in 0..element_count {
            let nodes = mesh.element(e);
            let x0 = mesh.positions[nodes[0] as usize];
            let dm = Matrix::<D>::from_fn(|i, j| mesh.positions[nodes[j + 1] as usize][i] - x0[i]);
            let measure = Dim::<D>::determinant(&dm) * Dim::<D>::SIMPLEX_FACTOR;
            let longest = (0..=D)
                .flat_map(|a| (a + 1..=D).map(move |c| (a, c)))
                .map(|(a, c)| {
                    (mesh.positions[nodes[a] as usize] - mesh.positions[nodes[c] as usize]).norm()
                })
                .fold(0.0, f64::max);
            let scale = longest.powi(D as i32) * Dim::<D>::SIMPLEX_FACTOR;
            if measure.is_nan() || measure <= 0.0 || measure < DEGENERATE_RATIO * scale {
                let reason = if measure < 0.0 {
                    "negative (inverted element: swap two of its nodes)"
                } else {
                    "zero or too small (degenerate element)"
                };
                return Err(PiolaError::DegenerateElement {
                    body: name.clone(),
                    index: e,
                    measure_name,
                    measure,
                    reason,
                });
            }
            let inv = inverse::<D>(&dm).ok_or_else(|| PiolaError::DegenerateElement {
                body: name.clone(),
                index: e,
                measure_name,
                measure,
                reason: "singular",
            })?;
            dm_inv.push(inv);
            rest_measure.push(measure);
            let node_mass = density * measure / (D + 1) as f64;
            for &n in nodes {
                mass[n as usize] += node_mass;
            }
        }
        if let Some((n, _)) = mass.iter().enumerate().find(|(_, &m)| m == 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "body '{name}': node {n} belongs to no element (it would have zero mass)"
            )));
        }
        let blocks = element_blocks::<D>(&mesh);
        let fibers = match fibers {
            Some(f) if f.len() != element_count => {
                return Err(PiolaError::InvalidInput(format!(
                    "body '{name}': {} fiber directions for {element_count} elements",
                    f.len()
                )))
            }
            Some(f) => {
                let mut out = Vec::with_capacity(f.len());
                for (e, v) in f.into_iter().enumerate() {
                    let len = v.norm();
                    if !(len.is_finite() && len > 0.0) {
                        return Err(PiolaError::InvalidInput(format!(
                            "body '{name}': element {e}: fiber direction has zero or non-finite length"
                        )));
                    }
                    out.push(v / len);
                }
                out
            }
            None => vec![MaterialPoint::<D>::default().fiber; element_count],
        };
        let mut constrained_axes = vec![0u8; mesh.node_count()];
        for (c, constraint) in constraints.iter().enumerate() {
            constraint.motion.validate().map_err(|e| {
                PiolaError::InvalidInput(format!("body '{name}': constraint {c}: {e}"))
            })?;
            for &n in &constraint.nodes {
                let slot = constrained_axes.get_mut(n as usize).ok_or_else(|| {
                    PiolaError::InvalidInput(format!(
                        "body '{name}': constraint {c}: node {n} out of range"
                    ))
                })?;
                for (k, &on) in constraint.axes.iter().enumerate() {
                    if on {
                        *slot |= 1 << k;
                    }
                }
            }
        }
        for (l, load) in loads.iter().enumerate() {
            load.validate(mesh.node_count())
                .map_err(|e| PiolaError::InvalidInput(format!("body '{name}': load {l}: {e}")))?;
        }
        super::boundary::check_keys("activation", &activation, |a| a.is_finite())
            .map_err(|e| PiolaError::InvalidInput(format!("body '{name}': {e}")))?;
        if let Some(&(t, a)) = activation.iter().find(|(_, a)| !(0.0..=1.0).contains(a)) {
            return Err(PiolaError::InvalidInput(format!(
                "body '{name}': activation {a} at time {t} must lie in [0, 1]"
            )));
        }
        let (rest_lanes, metric_lanes) = group_rest_lanes(&dm_inv, &rest_measure);
        let min_altitude = smallest_altitude(&dm_inv);
        Ok(Self {
            name,
            mesh,
            material,
            density,
            damping,
            dm_inv,
            rest_measure,
            min_altitude,
            rest_lanes,
            metric_lanes,
            mass,
            blocks,
            fibers,
            plane_mode,
            constraints,
            constraint_sets,
            reaction_points,
            constrained_axes,
            loads,
            activation,
        })
    }

    pub fn node_count(&self) -> usize {
        self.mesh.node_count()
    }

    pub fn element_count(&self) -> usize {
        self.mesh.element_count()
    }

    /// The activation level scripted for time t (piecewise linear, held at the ends; 0 when unscripted).
    pub fn activation_at(&self, t: f64) -> f64 {
        let keys = &self.activation;
        match keys.len() {
            0 => 0.0,
            _ if t <= keys[0].0 => keys[0].1,
            n if t >= keys[n - 1].0 => keys[n - 1].1,
            _ => {
                let i = keys.partition_point(|k| k.0 <= t) - 1;
                let (t0, a0) = keys[i];
                let (t1, a1) = keys[i + 1];
                a0 + (a1 - a0) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// `B = -V Dm^-T` of element e: its columns are the precomputed `b_i` of
    /// the notes for nodes 1..D (node 0's is minus their sum), so the node
    /// forces are the columns of `G = P B`.
    pub fn b(&self, e: usize) -> Matrix<D> {
        -self.rest_measure[e] * self.dm_inv[e].transpose()
    }

    /// Deformation gradient `F = Ds Dm^-1` of element e.
    #[inline(always)]
    pub fn deformation_gradient(&self, e: usize, x: &[Vector<D>]) -> Matrix<D> {
        edge_matrix::<D>(self.mesh.element(e), x) * self.dm_inv[e]
    }

    /// The stored energy `sum_e V_e psi(F_e, a_e)` at the activations `a`:
    /// the node forces are minus its gradient.
    pub fn potential_energy(&self, x: &[Vector<D>], activations: &[f64]) -> f64 {
        self.energy_at(x, |e| activations[e])
    }

    /// The elastic (passive strain) energy `sum_e V_e psi(F_e, 0)`.
    pub fn elastic_energy(&self, x: &[Vector<D>]) -> f64 {
        self.energy_at(x, |_| 0.0)
    }

    /// The active term `potential_energy - elastic_energy`: the potential of
    /// the muscle fibers' active tension, which falls below 0 as active
    /// fibers shorten (it is the work the activation does); 0 at activation 0.
    pub fn active_energy(&self, x: &[Vector<D>], activations: &[f64]) -> f64 {
        if activations.iter().all(|&a| a == 0.0) {
            return 0.0;
        }
        self.potential_energy(x, activations) - self.elastic_energy(x)
    }

    /// `sum_e V_e psi(F_e, a_e)` with `a_e = activation(e)`.
    fn energy_at(&self, x: &[Vector<D>], activation: impl Fn(usize) -> f64) -> f64 {
        (0..self.element_count())
            .map(|e| {
                let point = MaterialPoint {
                    fiber: self.fibers[e],
                    activation: activation(e),
                };
                self.rest_measure[e]
                    * self
                        .material
                        .energy_density(&self.deformation_gradient(e, x), &point)
            })
            .sum()
    }

    /// The smallest altitude over all elements (rest configuration), for the CFL estimate.
    pub fn min_altitude(&self) -> f64 {
        self.min_altitude
    }
}

/// The smallest altitude of the elements whose `Dm^-1` are `dm_inv`.
fn smallest_altitude<const D: usize>(dm_inv: &[Matrix<D>]) -> f64 {
    let mut h = f64::INFINITY;
    for inv in dm_inv {
        // Altitude of node a = D V / (measure of the opposite facet) = 1 / |row a of Dm^-1|
        // (the gradient of the barycentric coordinate of node a has length 1/altitude).
        let mut sum = Vector::<D>::zeros();
        for a in 0..D {
            let g = inv.row(a).transpose();
            sum += g;
            h = h.min(1.0 / g.norm());
        }
        h = h.min(1.0 / sum.norm());
    }
    h
}

/// `Ds`: columns `x_i - x_0` for the nodes of one element.
#[inline(always)]
pub fn edge_matrix<const D: usize>(nodes: &[u32], x: &[Vector<D>]) -> Matrix<D> {
    let x0 = x[nodes[0] as usize];
    let mut ds = Matrix::<D>::zeros();
    for j in 0..D {
        ds.set_column(j, &(x[nodes[j + 1] as usize] - x0));
    }
    ds
}

/// A contiguous range of elements and the nodes they touch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ElementBlock {
    pub elements: (u32, u32),
    /// The nodes the block's elements touch, ascending: the rows of its
    /// force buffer, which holds only those, wherever the mesh numbers them.
    pub touched: Vec<u32>,
    /// Per element corner of the block, in element order, its node's row
    /// in `touched`.
    pub rows: Vec<u16>,
}

/// Elements per accumulation block: enough work per parallel item, and a
/// private force buffer (one row per touched node, at most `(D + 1) *
/// BLOCK_ELEMENTS`, so a row index fits a `u16`) that stays in L1/L2
/// cache. A multiple of [`LANES`], so the groups of [`super::rest_lanes`] never straddle blocks.
pub const BLOCK_ELEMENTS: usize = 2048;
const _: () = assert!(BLOCK_ELEMENTS.is_multiple_of(LANES));
const _: () = assert!(4 * BLOCK_ELEMENTS <= u16::MAX as usize + 1);

fn element_blocks<const D: usize>(mesh: &SimplexMesh<D>) -> Vec<ElementBlock>
where
    Dim<D>: Spatial<D>,
{
    let count = mesh.element_count();
    (0..count.div_ceil(BLOCK_ELEMENTS))
        .map(|b| {
            let (first, last) = (b * BLOCK_ELEMENTS, ((b + 1) * BLOCK_ELEMENTS).min(count));
            let nodes = &mesh.elements[first * (D + 1)..last * (D + 1)];
            let mut touched = nodes.to_vec();
            touched.sort_unstable();
            touched.dedup();
            let rows = nodes
                .iter()
                .map(|n| touched.binary_search(n).expect("a node of the block") as u16)
                .collect();
            ElementBlock {
                elements: (first as u32, last as u32),
                touched,
                rows,
            }
        })
        .collect()
}

/// The evolving part of a deformable body.
#[derive(Debug, PartialEq)]
pub struct DeformableState<const D: usize> {
    pub positions: Vec<Vector<D>>,
    pub velocities: Vec<Vector<D>>,
    /// Muscle activation per element.
    pub activations: Vec<f64>,
}

/// `clone_from` copies into the existing buffers (see [`crate::world::State`]).
impl<const D: usize> Clone for DeformableState<D> {
    fn clone(&self) -> Self {
        Self {
            positions: self.positions.clone(),
            velocities: self.velocities.clone(),
            activations: self.activations.clone(),
        }
    }

    fn clone_from(&mut self, source: &Self) {
        self.positions.clone_from(&source.positions);
        self.velocities.clone_from(&source.velocities);
        self.activations.clone_from(&source.activations);
    }
}

impl<const D: usize> DeformableState<D>
where
    Dim<D>: Spatial<D>,
{
    /// At rest: rest positions, zero velocity, the activation scripted for t = 0.
    pub fn at_rest(model: &DeformableModel<D>) -> Self {
        Self {
            positions: model.mesh.positions.clone(),
            velocities: vec![Vector::<D>::zeros(); model.node_count()],
            activations: vec![model.activation_at(0.0); model.element_count()],
        }
    }
}
