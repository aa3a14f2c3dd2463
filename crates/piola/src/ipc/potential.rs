//! The barrier potential of a set of candidate pairs (Li et al. 2020, eq. 5):
//! `B(x) = kappa sum_k m_k(x) b(d_k(x), dhat^2)` over the pairs closer than
//! `dhat`, with `m_k` the edge–edge mollifier (1 for point–face pairs).
//! Each pair's Hessian is projected to positive semi-definite before it is
//! assembled, so Newton's matrix stays definite.

use nalgebra::{SMatrix, SymmetricEigen};

use super::barrier::{
    barrier, barrier_first_derivative, barrier_second_derivative, edge_edge_mollifier,
};
use super::candidates::Candidate;
use super::distance::{distance_squared, distance_squared_derivatives, from3, PairKind};
use super::local::Local;
use crate::dim::{Dim, Matrix, Spatial, Vector};

/// The barrier's reach `dhat` (a distance) and stiffness `kappa`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierPotential {
    pub dhat: f64,
    pub stiffness: f64,
}

/// A local Hessian as one matrix, row `a * D + i` for point a, axis i (padded to 12).
type Dense = SMatrix<f64, 12, 12>;

impl BarrierPotential {
    /// The pair's mollifier at `x` (3D edge–edge pairs; 1 otherwise), value only.
    pub fn mollifier_value<const D: usize>(c: &Candidate, x: &[Vector<D>; 4]) -> f64 {
        if c.kind != PairKind::EdgeEdge {
            return 1.0;
        }
        let (u, v) = (x[1] - x[0], x[3] - x[2]);
        let cross = u.norm_squared() * v.norm_squared() - u.dot(&v).powi(2);
        super::barrier::mollifier(cross.max(0.0), c.mollifier).0
    }

    /// The pair's barrier energy at `x` (zero beyond `dhat`).
    pub fn pair_energy<const D: usize>(&self, c: &Candidate, x: &[Vector<D>; 4]) -> f64
    where
        Dim<D>: Spatial<D>,
    {
        let dhat2 = self.dhat * self.dhat;
        let d = distance_squared(&c.kind.form(x), x);
        if d >= dhat2 {
            return 0.0;
        }
        self.stiffness * Self::mollifier_value(c, x) * barrier(d, dhat2)
    }

    /// The pair's barrier energy with its gradient and (unprojected)
    /// Hessian; `None` beyond `dhat`.
    pub fn pair_derivatives<const D: usize>(
        &self,
        c: &Candidate,
        x: &[Vector<D>; 4],
    ) -> Option<Local<D, 4>>
    where
        Dim<D>: Spatial<D>,
    {
        let dhat2 = self.dhat * self.dhat;
        let form = c.kind.form(x);
        let d = distance_squared(&form, x);
        if d >= dhat2 {
            return None;
        }
        let dist = distance_squared_derivatives(&form, x);
        let b = dist.compose(
            barrier(d, dhat2),
            barrier_first_derivative(d, dhat2),
            barrier_second_derivative(d, dhat2),
        );
        let b = if c.kind == PairKind::EdgeEdge && Self::mollifier_value(c, x) < 1.0 {
            let x3 = x.map(|p| Vector::<3>::from_fn(|i, _| p[i]));
            from3::<D, 4>(&edge_edge_mollifier(&x3, c.mollifier)).product(&b)
        } else {
            b
        };
        Some(b.scaled(self.stiffness))
    }
}

/// The local Hessian over the `moving` points (the blocks of the others
/// zero) with its negative eigenvalues set to zero: the projection of the
/// Hessian of the pair's energy as a function of its free points (the
/// whole pair's projection, restricted, is PSD too but keeps curvature
/// that only the fixed obstacle points' directions had).
pub fn project_psd<const D: usize>(f: &Local<D, 4>, moving: [bool; 4]) -> [[Matrix<D>; 4]; 4] {
    let mut h = Dense::zeros();
    for a in (0..4).filter(|&a| moving[a]) {
        for b in (0..4).filter(|&b| moving[b]) {
            for i in 0..D {
                for k in 0..D {
                    h[(a * D + i, b * D + k)] = f.hessian[a][b][(i, k)];
                }
            }
        }
    }
    let h = (h + h.transpose()) * 0.5;
    let mut eig = SymmetricEigen::new(h);
    for l in eig.eigenvalues.iter_mut() {
        *l = l.max(0.0);
    }
    let p = eig.recompose();
    std::array::from_fn(|a| {
        std::array::from_fn(|b| Matrix::<D>::from_fn(|i, k| p[(a * D + i, b * D + k)]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::distance::PairKind;

    #[test]
    fn pair_gradient_and_hessian_match_finite_differences() {
        // A point 1e-3 above a triangle, an edge pair 2e-3 apart, nearly
        // parallel (mollified) and crossing, all within dhat = 1e-2.
        let p = BarrierPotential {
            dhat: 1e-2,
            stiffness: 3.0,
        };
        let cases = [
            (
                PairKind::PointFace,
                [
                    Vector::<3>::new(0.2, 0.3, 1e-3),
                    Vector::<3>::new(0.0, 0.0, 0.0),
                    Vector::<3>::new(1.0, 0.1, 0.0),
                    Vector::<3>::new(0.1, 1.0, 0.0),
                ],
                0.0,
            ),
            (
                PairKind::EdgeEdge,
                [
                    Vector::<3>::new(0.0, 0.0, 0.0),
                    Vector::<3>::new(1.0, 0.0, 0.0),
                    Vector::<3>::new(0.3, -0.01, 2e-3),
                    Vector::<3>::new(0.8, 0.02, 2.5e-3),
                ],
                1e-3,
            ),
            (
                PairKind::EdgeEdge,
                [
                    Vector::<3>::new(0.0, 0.0, 0.0),
                    Vector::<3>::new(1.0, 0.0, 0.0),
                    Vector::<3>::new(0.5, -0.5, 2e-3),
                    Vector::<3>::new(0.5, 0.5, 3e-3),
                ],
                1e-3,
            ),
        ];
        for (kind, x, eps) in cases {
            let c = Candidate {
                kind,
                vertices: [0, 1, 2, 3],
                mollifier: eps,
                patch: crate::ipc::collision_mesh::NO_PATCH,
            };
            let f = p.pair_derivatives(&c, &x).expect("within dhat");
            assert!((f.value - p.pair_energy(&c, &x)).abs() <= 1e-12 * f.value.abs());
            let h = 1e-8;
            for a in 0..4 {
                for i in 0..3 {
                    let (mut xp, mut xm) = (x, x);
                    xp[a][i] += h;
                    xm[a][i] -= h;
                    let fd = (p.pair_energy(&c, &xp) - p.pair_energy(&c, &xm)) / (2.0 * h);
                    let g = f.gradient[a][i];
                    // h = 1e-8 against distances of 1e-3: truncation ~(h/d)^2 = 1e-10
                    // relative; rounding of energies ~1 over 2h: ~1e-8 absolute.
                    assert!(
                        (fd - g).abs() <= 1e-5 * g.abs().max(1.0),
                        "{kind:?} grad ({a},{i}) {fd} vs {g}"
                    );
                    let (fp, fm) = (
                        p.pair_derivatives(&c, &xp).unwrap(),
                        p.pair_derivatives(&c, &xm).unwrap(),
                    );
                    for b in 0..4 {
                        for k in 0..3 {
                            let fd = (fp.gradient[b][k] - fm.gradient[b][k]) / (2.0 * h);
                            let e = f.hessian[b][a][(k, i)];
                            let scale = f
                                .hessian
                                .iter()
                                .flatten()
                                .map(|m| m.amax())
                                .fold(0.0, f64::max);
                            assert!(
                                (fd - e).abs() <= 1e-5 * scale,
                                "{kind:?} H ({b},{k})x({a},{i}) {fd} vs {e}"
                            );
                        }
                    }
                }
            }
            // The projection keeps the matrix symmetric and removes negative directions.
            let q = project_psd(&f, [true; 4]);
            let mut dense = Dense::zeros();
            for (a, row) in q.iter().enumerate() {
                for (b, block) in row.iter().enumerate() {
                    dense.fixed_view_mut::<3, 3>(a * 3, b * 3).copy_from(block);
                }
            }
            let scale = dense.amax();
            let eig = SymmetricEigen::new(dense).eigenvalues;
            assert!(
                eig.iter().all(|&l| l >= -1e-12 * scale),
                "{kind:?}: {eig:?}"
            );
        }
    }
}
