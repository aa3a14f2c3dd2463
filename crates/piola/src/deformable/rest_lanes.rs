//! The rest data of the elements, [`LANES`] at a time, in the two forms the
//! explicit force loop uses.
//!
//! Elements `LANES g .. LANES g + LANES` form group g (a short last group is
//! padded with `Dm^-1 = I`, `V = 0`, whose forces are zero). Blocks start at
//! multiples of [`LANES`], so the force loop reads a block's groups in
//! order, with vector loads, and only the form its material needs: each is
//! 80 bytes per element in 3D, and streaming both costs the loop speed
//! (measured: the stable Neo-Hookean beam, then on the `Dm^-1` path, lost 9%
//! when the two shared one array).

use crate::dim::{Dim, Matrix, Spatial};
use crate::linalg::lanes::{dot_lanes, Lanes, MatrixLanes, LANES};

/// The general form: `Dm^-1` and `-V`, for `F = Ds Dm^-1` and the node
/// forces `G = P B`, `B = -V Dm^-T` (Teran et al. 2003). `B` is not stored:
/// `G = -V (P Dm^-T)` costs nine more products per element and streams 72
/// fewer bytes (measured equally fast on one thread; two threads share the
/// memory bandwidth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestLanes<const D: usize> {
    pub dm_inv: MatrixLanes<D>,
    pub neg_volume: Lanes,
}

/// The form for models whose stress is `P = a F + b cof(F)` (energies of
/// `I_C = |F|²` and `J = det F` only, with `a = 2 dpsi/dI_C`, `b =
/// dpsi/dJ`): their node forces need neither F nor P. With `F = Ds Dm^-1`,
///
/// * `-V a F Dm^-T = a Ds M`, where `M = -V Dm^-1 Dm^-T` is minus the rest
///   volume times the inverse of the rest edges' Gram matrix `Dm^T Dm`;
/// * `cof(F) = cof(Ds) cof(Dm^-1)` and `cof(Dm^-1) = det(Dm^-1) Dm^T`, so
///   `-V b cof(F) Dm^-T = -V det(Dm^-1) b cof(Ds) = -(b / D!) cof(Ds)`,
///   since `V = det(Dm) / D!`;
/// * `J = det(Ds) det(Dm^-1)` and `I_C = Ds : (Ds Dm^-1 Dm^-T) = -D!
///   det(Dm^-1) (Ds : Ds M)`.
///
/// Against `F`, `P(F)`, `G = -V P Dm^-T` this saves two of the three matrix
/// products, and takes the last one off the chain of dependent operations
/// through `J` and the model's coefficients, which bounds the loop
/// (paired runs on the standard beam: Neo-Hookean 5.43e7 against 4.94e7
/// tet-evals/s, stable Neo-Hookean 6.12e7 against 5.50e7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricLanes<const D: usize> {
    /// `M = -V Dm^-1 Dm^-T`.
    pub neg_volume_inverse_metric: MatrixLanes<D>,
    /// `det Dm^-1`.
    pub inv_det: Lanes,
}

/// The rest data of one group, both forms.
#[derive(Debug, Clone, Copy)]
pub struct RestGroup<'a, const D: usize> {
    pub edges: &'a RestLanes<D>,
    pub metric: &'a MetricLanes<D>,
}

/// `D!`, the ratio of `det Dm` to the rest measure of a simplex.
const fn simplex_factor(d: usize) -> f64 {
    let mut f = 1;
    let mut k = 2;
    while k <= d {
        f *= k;
        k += 1;
    }
    f as f64
}

impl<const D: usize> RestLanes<D> {
    /// `F = Ds Dm^-1` lane by lane.
    #[inline(always)]
    pub fn deformation_gradient(&self, ds: &MatrixLanes<D>) -> MatrixLanes<D> {
        ds.mul(&self.dm_inv)
    }

    /// `G = P B = -V P Dm^-T` lane by lane: columns are the forces on nodes 1..D.
    #[inline(always)]
    pub fn node_forces(&self, p: &MatrixLanes<D>) -> MatrixLanes<D> {
        p.mul_transpose_scaled(&self.dm_inv, &self.neg_volume)
    }
}

impl<const D: usize> MetricLanes<D> {
    /// `J = det(Ds) det(Dm^-1)`, with `det Ds` expanded along the first
    /// column of its cofactor `cof_ds`.
    #[inline(always)]
    pub fn volume_ratio(&self, ds: &MatrixLanes<D>, cof_ds: &MatrixLanes<D>) -> Lanes {
        let det = dot_lanes(&cof_ds.0[0], &ds.0[0]);
        std::array::from_fn(|l| det[l] * self.inv_det[l])
    }

    /// `Ds M` lane by lane.
    #[inline(always)]
    pub fn stretch(&self, ds: &MatrixLanes<D>) -> MatrixLanes<D> {
        ds.mul(&self.neg_volume_inverse_metric)
    }

    /// `I_C = |F|² = -D! det(Dm^-1) (Ds : Ds M)`, from `ds_m = Ds M`.
    #[inline(always)]
    pub fn first_invariant(&self, ds: &MatrixLanes<D>, ds_m: &MatrixLanes<D>) -> Lanes {
        let mut sum = dot_lanes(&ds.0[0], &ds_m.0[0]);
        for j in 1..D {
            let column = dot_lanes(&ds.0[j], &ds_m.0[j]);
            for l in 0..LANES {
                sum[l] += column[l];
            }
        }
        std::array::from_fn(|l| sum[l] * (-simplex_factor(D) * self.inv_det[l]))
    }

    /// The node forces of `P = a F + b cof(F)`: `G = a Ds M - (b / D!)
    /// cof(Ds)`, from `ds_m = Ds M`.
    #[inline(always)]
    pub fn node_forces(
        &self,
        ds_m: &MatrixLanes<D>,
        cof_ds: &MatrixLanes<D>,
        a: &Lanes,
        b: &Lanes,
    ) -> MatrixLanes<D> {
        let b = b.map(|b| b * (-1.0 / simplex_factor(D)));
        let mut g = MatrixLanes::ZERO;
        for j in 0..D {
            for i in 0..D {
                for l in 0..LANES {
                    g.0[j][i][l] = a[l] * ds_m.0[j][i][l] + b[l] * cof_ds.0[j][i][l];
                }
            }
        }
        g
    }
}

/// Both forms of the rest data, group by group, from `Dm^-1` and the rest
/// measure `V` of every element.
pub fn group_rest_lanes<const D: usize>(
    dm_inv: &[Matrix<D>],
    rest_measure: &[f64],
) -> (Vec<RestLanes<D>>, Vec<MetricLanes<D>>)
where
    Dim<D>: Spatial<D>,
{
    let count = dm_inv.len();
    (0..count.div_ceil(LANES))
        .map(|g| {
            let mut edges = RestLanes {
                dm_inv: MatrixLanes::identity(),
                neg_volume: [0.0; LANES],
            };
            let mut metric = MetricLanes {
                neg_volume_inverse_metric: MatrixLanes::ZERO,
                inv_det: [1.0; LANES],
            };
            for (l, e) in (LANES * g..(LANES * g + LANES).min(count)).enumerate() {
                let (m, v) = (dm_inv[e], rest_measure[e]);
                edges.dm_inv.set_lane(l, &m);
                edges.neg_volume[l] = -v;
                metric
                    .neg_volume_inverse_metric
                    .set_lane(l, &(m * m.transpose() * -v));
                metric.inv_det[l] = Dim::<D>::determinant(&m);
            }
            (edges, metric)
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Dm^-1`, `V` and `Ds` of [`LANES`] random elements, rest ones
    /// positively oriented, current ones of either orientation.
    fn sample<const D: usize>() -> (Vec<Matrix<D>>, Vec<f64>, Vec<Matrix<D>>)
    where
        Dim<D>: Spatial<D>,
    {
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut dm_inv, mut volume, mut ds) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..LANES {
            let mut dm = Matrix::<D>::from_fn(|_, _| next()) + Matrix::<D>::identity() * 2.0;
            if Dim::<D>::determinant(&dm) < 0.0 {
                dm.swap_columns(0, 1);
            }
            dm_inv.push(dm.try_inverse().unwrap());
            volume.push(Dim::<D>::determinant(&dm) / simplex_factor(D));
            ds.push(Matrix::<D>::from_fn(|_, _| next() * 2.0));
        }
        (dm_inv, volume, ds)
    }

    fn lanes<const D: usize>(m: &[Matrix<D>]) -> MatrixLanes<D> {
        let mut out = MatrixLanes::ZERO;
        for (l, m) in m.iter().enumerate() {
            out.set_lane(l, m);
        }
        out
    }

    /// Both forms give the node forces `-V P Dm^-T` of `P = a F + b cof F`
    /// and the invariants of F. Tolerance: a handful of roundings of terms
    /// of the size of the result, 1e-12 relative, leaves room for the
    /// cancellation in the cofactors of random matrices.
    fn check<const D: usize>()
    where
        Dim<D>: Spatial<D>,
    {
        let (dm_inv, volume, ds_list) = sample::<D>();
        let (edges, metric) = group_rest_lanes(&dm_inv, &volume);
        let (edges, metric) = (&edges[0], &metric[0]);
        let ds = lanes(&ds_list);
        let cof = Dim::<D>::cofactor_lanes(&ds);
        let ds_m = metric.stretch(&ds);
        let j = metric.volume_ratio(&ds, &cof);
        let i_c = metric.first_invariant(&ds, &ds_m);
        let a: Lanes = std::array::from_fn(|l| 0.3 + l as f64);
        let b: Lanes = std::array::from_fn(|l| 1.7 - l as f64);
        let f = edges.deformation_gradient(&ds);
        let p: Vec<Matrix<D>> = (0..LANES)
            .map(|l| f.lane(l) * a[l] + Dim::<D>::cofactor(&f.lane(l)) * b[l])
            .collect();
        let by_metric = metric.node_forces(&ds_m, &cof, &a, &b);
        let by_stress = edges.node_forces(&lanes(&p));
        for l in 0..LANES {
            let f_l = ds_list[l] * dm_inv[l];
            assert!((f.lane(l) - f_l).amax() <= 1e-14 * f_l.amax());
            let det = Dim::<D>::determinant(&f_l);
            assert!((j[l] - det).abs() <= 1e-12 * f_l.norm().powi(D as i32));
            assert!((i_c[l] - f_l.norm_squared()).abs() <= 1e-12 * f_l.norm_squared());
            let expected = p[l] * dm_inv[l].transpose() * -volume[l];
            for g in [by_metric.lane(l), by_stress.lane(l)] {
                assert!((g - expected).amax() <= 1e-12 * expected.amax(), "lane {l}");
            }
        }
    }

    #[test]
    fn metric_form_equals_the_stress_form_2d() {
        check::<2>();
    }

    #[test]
    fn metric_form_equals_the_stress_form_3d() {
        check::<3>();
    }
}
