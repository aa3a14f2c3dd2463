//! Nodal values of per-element fields on the rest mesh: the volume-weighted
//! average and the L2 projection onto the linear (P1) nodal basis.
//!
//! With `phi_i` the linear hat functions and `f` constant per element, the
//! L2 projection `u = sum_j u_j phi_j` solves `M u = b` with the consistent
//! mass `M_ij = sum_e V_e (1 + delta_ij) / ((D + 1)(D + 2))` and
//! `b_i = sum_e V_e f_e / (D + 1)`; the volume average `b_i / sum_j M_ij`
//! is the same projection with the mass matrix lumped by rows.

use schemars::JsonSchema;
use serde::Deserialize;

use super::body::DeformableModel;
use crate::dim::{Dim, Spatial};

/// How per-element values become nodal ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NodalMethod {
    /// Each node: the mean of its elements' values weighted by their rest
    /// volumes (areas in 2D).
    VolumeAverage,
    /// The nodal field closest to the element values in the L2 norm over
    /// the rest mesh (the consistent-mass solve).
    L2Projection,
}

/// Relative residual `|M u - b| / |b|` at which the projection's conjugate
/// gradients stop: a few hundred ulps of the values projected.
const L2_TOLERANCE: f64 = 1e-13;
/// Jacobi-preconditioned P1 mass matrices have condition number at most
/// D + 2 (Wathen 1987), so CG gains a factor 0.38 per iteration or better:
/// 35 iterations reach 1e-14; 200 is a bound never met.
const L2_MAX_ITERATIONS: usize = 200;

impl NodalMethod {
    /// Every method, in the order of the docs.
    pub const ALL: [NodalMethod; 2] = [NodalMethod::VolumeAverage, NodalMethod::L2Projection];

    /// The suffix of its point arrays' names (`von_mises_l2_projection`).
    pub fn name(self) -> &'static str {
        match self {
            NodalMethod::VolumeAverage => "volume_average",
            NodalMethod::L2Projection => "l2_projection",
        }
    }
}

/// The nodal values of the first `components` of the per-element `values`
/// of `model` by `method` (components beyond them are 0).
pub fn nodal_values<const D: usize>(
    model: &DeformableModel<D>,
    method: NodalMethod,
    values: &[[f64; 9]],
    components: usize,
) -> Vec<[f64; 9]>
where
    Dim<D>: Spatial<D>,
{
    let n = model.node_count();
    let mut lumped = vec![0.0; n];
    let mut rhs = vec![[0.0; 9]; n];
    for (e, value) in values.iter().enumerate() {
        let share = model.rest_measure[e] / (D + 1) as f64;
        for &node in model.mesh.element(e) {
            let node = node as usize;
            lumped[node] += share;
            for k in 0..components {
                rhs[node][k] += share * value[k];
            }
        }
    }
    let average: Vec<[f64; 9]> = rhs
        .iter()
        .zip(&lumped)
        .map(|(b, m)| b.map(|v| v / m))
        .collect();
    match method {
        NodalMethod::VolumeAverage => average,
        NodalMethod::L2Projection => {
            let mut out = average;
            let mut scratch = Scratch::new(n);
            for k in 0..components {
                let b: Vec<f64> = rhs.iter().map(|r| r[k]).collect();
                let mut u: Vec<f64> = out.iter().map(|v| v[k]).collect();
                scratch.solve_mass(model, &lumped, &b, &mut u);
                for (o, x) in out.iter_mut().zip(&u) {
                    o[k] = *x;
                }
            }
            out
        }
    }
}

/// Work vectors of the conjugate gradients, one per node.
struct Scratch {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        }
    }

    /// Solves `M u = b` for the consistent mass of `model` by conjugate
    /// gradients preconditioned with its diagonal `2 lumped / (D + 2)`,
    /// from the guess in `u`.
    fn solve_mass<const D: usize>(
        &mut self,
        model: &DeformableModel<D>,
        lumped: &[f64],
        b: &[f64],
        u: &mut [f64],
    ) where
        Dim<D>: Spatial<D>,
    {
        let norm_b = dot(b, b).sqrt();
        if norm_b == 0.0 {
            u.fill(0.0);
            return;
        }
        let scale = (D + 2) as f64 / 2.0;
        mass_product(model, u, &mut self.q);
        for (((r, z), (b, q)), m) in self
            .r
            .iter_mut()
            .zip(&mut self.z)
            .zip(b.iter().zip(&self.q))
            .zip(lumped)
        {
            *r = b - q;
            *z = *r * scale / m;
        }
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        for _ in 0..L2_MAX_ITERATIONS {
            if dot(&self.r, &self.r).sqrt() <= L2_TOLERANCE * norm_b {
                return;
            }
            mass_product(model, &self.p, &mut self.q);
            let alpha = rz / dot(&self.p, &self.q);
            for ((((u, r), z), (p, q)), m) in u
                .iter_mut()
                .zip(&mut self.r)
                .zip(&mut self.z)
                .zip(self.p.iter().zip(&self.q))
                .zip(lumped)
            {
                *u += alpha * p;
                *r -= alpha * q;
                *z = *r * scale / m;
            }
            let rz_next = dot(&self.r, &self.z);
            let beta = rz_next / rz;
            rz = rz_next;
            for (p, z) in self.p.iter_mut().zip(&self.z) {
                *p = z + beta * *p;
            }
        }
    }
}

/// `out = M x` for the consistent P1 mass of `model` (unit density).
fn mass_product<const D: usize>(model: &DeformableModel<D>, x: &[f64], out: &mut [f64])
where
    Dim<D>: Spatial<D>,
{
    out.fill(0.0);
    let scale = 1.0 / ((D + 1) * (D + 2)) as f64;
    for e in 0..model.element_count() {
        let nodes = model.mesh.element(e);
        let c = model.rest_measure[e] * scale;
        let sum: f64 = nodes.iter().map(|&n| x[n as usize]).sum();
        for &n in nodes {
            out[n as usize] += c * (x[n as usize] + sum);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
