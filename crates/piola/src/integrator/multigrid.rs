//! Conjugate gradients preconditioned by smoothed-aggregation algebraic
//! multigrid (Vaněk, Mandel & Brezina, "Algebraic multigrid by smoothed
//! aggregation for second and fourth order elliptic problems", Computing
//! 56, 1996): the iterative solver of large Newton systems, whose cost and
//! memory grow linearly with the mesh where a sparse Cholesky factor's
//! grow as n^(4/3) and more (docs/ARCHITECTURE.md, "Linear solvers").
//!
//! Setup, level by level until the operator is small enough to factor:
//! - aggregates of the level's blocks (a node's DOFs on the finest level,
//!   an aggregate's coarse DOFs above it) over the matrix graph
//!   (`aggregation.rs`);
//! - the tentative prolongator `T`: the near-null space `B` (the rigid-body
//!   modes of elasticity) restricted to each aggregate and orthonormalised,
//!   `B_a = Q_a R_a`, `T = diag(Q_a)`; the next level's near-null space is
//!   `R`, so `T` reproduces every rigid motion exactly;
//! - the smoothed prolongator `P = (I - 4/(3 rho) D^-1 A) T`, `rho` the
//!   largest eigenvalue of `D^-1 A` (Lanczos), D the diagonal;
//! - the Galerkin operator `P^T A P` of the next level.
//!
//! Solve: CG with one V-cycle as the preconditioner, Chebyshev smoothing
//! (Adams, Brezina, Hu & Tuminaro, J. Comput. Phys. 188, 2003) before and
//! after each coarse correction (the same polynomial, so the cycle is
//! symmetric), a dense Cholesky solve on the coarsest level.
//!
//! Every product runs in parallel over fixed chunks of rows, each row
//! summed in a fixed order, and every dot product adds fixed chunks in
//! order: a solve is bitwise the same for any thread count.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::aggregation::{aggregate, smooth, tentative_prolongator};
pub(crate) use super::csr::Csr;
use super::newton::chunked_sum;

/// A level with at most this many DOFs is solved by a dense Cholesky
/// factor (2000^3 / 3 flops: a fraction of a second per setup);
/// coarsening stops there.
const COARSEST_DOFS: usize = 2000;

/// Above the finest level, aggregates join only strongly coupled blocks
/// (`|A_IJ| >= theta sqrt(|A_II| |A_JJ|)`, Frobenius norms): a Galerkin
/// operator couples each aggregate to all within two rings, and joining
/// them all coarsened 63,504 DOFs to 1,206 at once (1.5M tets).
const COARSE_STRENGTH: f64 = 0.08;

/// Coarsening stops when a level keeps more than this share of the DOFs
/// of the one below (aggregation has stalled).
const MIN_COARSENING: f64 = 0.75;

const MAX_LEVELS: usize = 12;

/// Lanczos steps for the largest eigenvalue of `D^-1 A`.
const LANCZOS_STEPS: usize = 15;

/// The estimate's margin: Lanczos approaches the largest eigenvalue from
/// below.
const SPECTRAL_MARGIN: f64 = 1.1;

/// Chebyshev smoothing targets the eigenvalues of `D^-1 A` in
/// `[lambda_max / 30, lambda_max]` (the high end of the spectrum, which
/// the coarse levels do not correct; the ratio of Adams et al.).
const CHEBYSHEV_RATIO: f64 = 30.0;

/// Degree of the Chebyshev smoothing polynomial, before and after.
const CHEBYSHEV_DEGREE: usize = 2;

/// The fine level's blocks and near-null space.
#[derive(Debug, Clone)]
pub(crate) struct NearNull {
    /// `block_ptr[b]..block_ptr[b + 1]`: the DOFs of block b (a node's
    /// free DOFs), consecutive.
    pub block_ptr: Vec<usize>,
    /// Modes per DOF (the rigid motions: D translations and D(D-1)/2
    /// rotations).
    pub modes: usize,
    /// `rows[i * modes + m]`: mode m at DOF i.
    pub rows: Vec<f64>,
}

/// One level of the hierarchy: the diagonal's inverse of its operator,
/// the spectral estimate, and the prolongator from the next level.
#[derive(Debug)]
struct Level {
    inverse_diagonal: Vec<f64>,
    /// Largest eigenvalue of `D^-1 A` (with its margin).
    lambda_max: f64,
    prolongator: Csr,
    restriction: Csr,
    /// Right-hand side, correction, residual and two scratch vectors.
    b: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    t: Vec<f64>,
}

/// The coarsest level: its Cholesky factor (dense) and the vector its
/// solves work in.
#[derive(Debug)]
struct Coarsest {
    factor: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    x: DVector<f64>,
}

/// A multigrid hierarchy below the fine matrix it was set up for.
#[derive(Debug)]
pub(crate) struct Multigrid {
    levels: Vec<Level>,
    /// The operators of levels 1.. above the finest, but the coarsest.
    operators: Vec<Csr>,
    coarsest: Coarsest,
}

/// What a multigrid setup found wrong: the coarsest operator is not
/// positive definite (nor the fine one, then).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NotDefinite;

impl Multigrid {
    /// The hierarchy for `a` (symmetric, both triangles) with the
    /// near-null space `near_null`.
    pub fn new(a: &Csr, near_null: &NearNull) -> Result<Self, NotDefinite> {
        let (mut levels, mut operators) = (Vec::new(), Vec::<Csr>::new());
        let mut blocks = near_null.block_ptr.clone();
        let mut modes = near_null.rows.clone();
        let m = near_null.modes;
        while levels.len() < MAX_LEVELS {
            let operator = operators.last().unwrap_or(a);
            if operator.rows <= COARSEST_DOFS {
                break;
            }
            let n = operator.rows;
            let mut level = Level {
                inverse_diagonal: Vec::with_capacity(n),
                lambda_max: 0.0,
                prolongator: Csr::default(),
                restriction: Csr::default(),
                b: vec![0.0; n],
                x: vec![0.0; n],
                r: vec![0.0; n],
                d: vec![0.0; n],
                t: vec![0.0; n],
            };
            level.fit_smoother(operator)?;
            let strength = if levels.is_empty() {
                0.0
            } else {
                COARSE_STRENGTH
            };
            let aggregates = aggregate(operator, &blocks, strength);
            let (tentative, coarse_blocks, coarse_modes) =
                tentative_prolongator(&blocks, &aggregates, &modes, m);
            if tentative.cols as f64 > MIN_COARSENING * operator.rows as f64 {
                break;
            }
            level.prolongator = smooth(
                operator,
                &tentative,
                &level.inverse_diagonal,
                level.lambda_max,
            );
            level.restriction = level.prolongator.transpose();
            let coarse = level.restriction.galerkin(operator, &level.prolongator);
            levels.push(level);
            operators.push(coarse);
            (blocks, modes) = (coarse_blocks, coarse_modes);
        }
        let coarsest = operators.last().unwrap_or(a);
        let n = coarsest.rows;
        let mut dense = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            let (cols, vals) = coarsest.row(i);
            for (&j, &a) in cols.iter().zip(vals) {
                dense[(i, j as usize)] = a;
            }
        }
        let factor = nalgebra::Cholesky::new(dense).ok_or(NotDefinite)?;
        // The coarsest level is solved by its factor alone.
        operators.pop();
        Ok(Self {
            levels,
            operators,
            coarsest: Coarsest {
                factor,
                x: DVector::zeros(n),
            },
        })
    }

    /// Refits the finest level's smoother to `fine`, a matrix of the same
    /// pattern as the one the hierarchy was set up for: its diagonal and
    /// spectral estimate. The coarse levels stay those of the old matrix,
    /// a coarse correction that is still symmetric positive definite.
    pub fn refresh_finest(&mut self, fine: &Csr) -> Result<(), NotDefinite> {
        let Some(level) = self.levels.first_mut() else {
            return Ok(());
        };
        level.fit_smoother(fine)
    }

    /// The DOFs of each level, finest first.
    #[cfg(test)]
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels
            .iter()
            .map(|l| l.b.len())
            .chain([self.coarsest.x.len()])
            .collect()
    }

    /// `z = M^-1 r`: one V-cycle from zero, `fine` the finest level's matrix.
    fn precondition(&mut self, fine: &Csr, r: &[f64], z: &mut [f64]) {
        if self.levels.is_empty() {
            self.coarsest.x.as_mut_slice().copy_from_slice(r);
            self.coarsest.factor.solve_mut(&mut self.coarsest.x);
            z.copy_from_slice(self.coarsest.x.as_slice());
            return;
        }
        self.levels[0].b.copy_from_slice(r);
        self.cycle(fine, 0);
        z.copy_from_slice(&self.levels[0].x);
    }

    /// `levels[l].x` from `levels[l].b`: smooth, correct from the next
    /// level, smooth.
    fn cycle(&mut self, fine: &Csr, l: usize) {
        let a = if l == 0 { fine } else { &self.operators[l - 1] };
        let coarsest = l + 1 == self.levels.len();
        let level = &mut self.levels[l];
        level.x.fill(0.0);
        level.smooth(a);
        a.multiply(&level.x, &mut level.r);
        for (r, b) in level.r.iter_mut().zip(&level.b) {
            *r = b - *r;
        }
        if !coarsest {
            let (this, coarser) = self.levels.split_at_mut(l + 1);
            this[l].restriction.multiply(&this[l].r, &mut coarser[0].b);
            self.cycle(fine, l + 1);
            let (this, coarser) = self.levels.split_at_mut(l + 1);
            this[l]
                .prolongator
                .multiply_add(&coarser[0].x, &mut this[l].x);
        } else {
            let coarse = self.coarsest.x.as_mut_slice();
            level.restriction.multiply(&level.r, coarse);
            self.coarsest.factor.solve_mut(&mut self.coarsest.x);
            level
                .prolongator
                .multiply_add(self.coarsest.x.as_slice(), &mut level.x);
        }
        let a = if l == 0 { fine } else { &self.operators[l - 1] };
        self.levels[l].smooth(a);
    }
}

impl Level {
    /// The smoother's `D^-1` and spectral bound for `a`, computed in the
    /// level's own vectors (the cycle's scratch, free between cycles): no
    /// allocation once they have their size.
    fn fit_smoother(&mut self, a: &Csr) -> Result<(), NotDefinite> {
        inverse_diagonal(a, &mut self.inverse_diagonal)?;
        let work = [
            &mut self.b,
            &mut self.x,
            &mut self.r,
            &mut self.d,
            &mut self.t,
        ];
        self.lambda_max = spectral_radius(a, &self.inverse_diagonal, work);
        Ok(())
    }

    /// Chebyshev iteration on `A x = b` from the current x, over
    /// `[lambda_max / CHEBYSHEV_RATIO, lambda_max]` of `D^-1 A` (Saad,
    /// "Iterative Methods for Sparse Linear Systems", Algorithm 12.1).
    fn smooth(&mut self, a: &Csr) {
        let upper = self.lambda_max;
        let lower = upper / CHEBYSHEV_RATIO;
        let (theta, delta) = ((upper + lower) / 2.0, (upper - lower) / 2.0);
        let sigma = theta / delta;
        let mut rho = 1.0 / sigma;
        // d = D^-1 (b - A x) / theta
        a.multiply(&self.x, &mut self.t);
        for i in 0..self.x.len() {
            self.d[i] = (self.b[i] - self.t[i]) * self.inverse_diagonal[i] / theta;
        }
        for k in 0..CHEBYSHEV_DEGREE {
            for (x, d) in self.x.iter_mut().zip(&self.d) {
                *x += d;
            }
            if k + 1 == CHEBYSHEV_DEGREE {
                break;
            }
            let rho_next = 1.0 / (2.0 * sigma - rho);
            a.multiply(&self.x, &mut self.t);
            for i in 0..self.x.len() {
                let r = (self.b[i] - self.t[i]) * self.inverse_diagonal[i];
                self.d[i] = rho_next * rho * self.d[i] + 2.0 * rho_next / delta * r;
            }
            rho = rho_next;
        }
    }
}

/// `D^-1` of `a`'s diagonal D, which must be positive, into `out`.
fn inverse_diagonal(a: &Csr, out: &mut Vec<f64>) -> Result<(), NotDefinite> {
    out.clear();
    for i in 0..a.rows {
        let (cols, vals) = a.row(i);
        let d = cols.binary_search(&(i as u32)).map_or(0.0, |k| vals[k]);
        if d > 0.0 {
            out.push(1.0 / d);
        } else {
            return Err(NotDefinite);
        }
    }
    Ok(())
}

/// The largest eigenvalue of `D^-1 A` (`inverse_diagonal` = D^-1), that
/// of the symmetric `D^-1/2 A D^-1/2`: the largest Ritz value of
/// [`LANCZOS_STEPS`] Lanczos steps from a fixed start (a lower bound that
/// converges much faster than power iteration's on the clustered top of a
/// stiffness spectrum), capped by Gershgorin's bound `max_i sum_j
/// |a_ij| / a_ii` (an upper one). `work`: five vectors of any content,
/// sized to a's order here.
fn spectral_radius(a: &Csr, inverse_diagonal: &[f64], work: [&mut Vec<f64>; 5]) -> f64 {
    let n = a.rows;
    let [scale, mut v, mut previous, w, scaled] = work;
    for x in [&mut *scale, &mut *v, &mut *previous, &mut *w, &mut *scaled] {
        x.clear();
        x.resize(n, 0.0);
    }
    for (s, d) in scale.iter_mut().zip(inverse_diagonal) {
        *s = d.sqrt();
    }
    let gershgorin = (0..n)
        .map(|i| a.row(i).1.iter().map(|v| v.abs()).sum::<f64>() * inverse_diagonal[i])
        .fold(0.0, f64::max);
    for (i, x) in v.iter_mut().enumerate() {
        *x = 1.0 + (i as f64 * 0.618_033_988_749_895).fract();
    }
    let norm = chunked_sum(n, |i| v[i] * v[i]).sqrt();
    v.iter_mut().for_each(|x| *x /= norm);
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut beta = 0.0;
    for _ in 0..LANCZOS_STEPS.min(n) {
        for i in 0..n {
            scaled[i] = v[i] * scale[i];
        }
        a.multiply(scaled, w);
        for i in 0..n {
            w[i] = w[i] * scale[i] - beta * previous[i];
        }
        let alpha = chunked_sum(n, |i| w[i] * v[i]);
        for i in 0..n {
            w[i] -= alpha * v[i];
        }
        alphas.push(alpha);
        beta = chunked_sum(n, |i| w[i] * w[i]).sqrt();
        if beta.is_nan() || beta <= 1e-12 * alpha.abs() {
            break;
        }
        betas.push(beta);
        std::mem::swap(&mut previous, &mut v);
        for i in 0..n {
            v[i] = w[i] / beta;
        }
    }
    let k = alphas.len();
    let tridiagonal = DMatrix::from_fn(k, k, |i, j| match i.abs_diff(j) {
        0 => alphas[i],
        1 => betas[i.min(j)],
        _ => 0.0,
    });
    let ritz = tridiagonal.symmetric_eigenvalues().max();
    (ritz * SPECTRAL_MARGIN).min(gershgorin)
}

/// Why a preconditioned CG solve stopped without converging.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CgFailure {
    /// A search direction met non-positive curvature.
    Indefinite,
    /// The iteration limit.
    NotConverged,
}

/// CG vectors: iterate, residual, preconditioned residual, direction,
/// matrix times direction.
#[derive(Debug, Default)]
pub(crate) struct CgVectors([Vec<f64>; 5]);

/// Solves `a x = rhs` by CG preconditioned with one V-cycle of
/// `multigrid` per iteration, to `|rhs - a x| <= tolerance |rhs|`, writing
/// x into `rhs` (on failure `rhs` is kept). Gives up once the residual's
/// geometric rate since the first iteration, over 5 or more, predicts more
/// than `max_iterations`. Returns the outcome and the iterations done.
pub(crate) fn solve(
    a: &Csr,
    multigrid: &mut Multigrid,
    rhs: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
    vectors: &mut CgVectors,
) -> (Result<(), CgFailure>, usize) {
    let n = a.rows;
    let b_norm = chunked_sum(n, |i| rhs[i] * rhs[i]).sqrt();
    if b_norm == 0.0 {
        return (Ok(()), 0);
    }
    for v in &mut vectors.0 {
        v.resize(n, 0.0);
    }
    let [x, r, z, p, q] = &mut vectors.0;
    x.fill(0.0);
    r.copy_from_slice(rhs);
    multigrid.precondition(a, r, z);
    p.copy_from_slice(z);
    let mut rz = chunked_sum(n, |i| r[i] * z[i]);
    let mut first_residual = 0.0;
    for k in 1..=max_iterations {
        a.multiply(p, q);
        let curvature = chunked_sum(n, |i| p[i] * q[i]);
        if !(curvature > 0.0 && rz > 0.0 && rz.is_finite()) {
            return (Err(CgFailure::Indefinite), k);
        }
        let alpha = rz / curvature;
        x.par_iter_mut()
            .zip(r.par_iter_mut())
            .zip(p.par_iter().zip(q.par_iter()))
            .for_each(|((x, r), (p, q))| {
                *x += alpha * p;
                *r -= alpha * q;
            });
        let residual = chunked_sum(n, |i| r[i] * r[i]).sqrt() / b_norm;
        if residual <= tolerance {
            rhs.copy_from_slice(x);
            return (Ok(()), k);
        }
        if k == 1 {
            first_residual = residual;
        } else if k >= 5 {
            // The rate from the first iteration on (CG's residual may grow
            // at first: it minimises the error's energy norm).
            let rate = (residual / first_residual).powf(1.0 / (k - 1) as f64);
            let left = (tolerance / residual).ln() / rate.ln();
            if rate.is_nan() || rate >= 1.0 || k as f64 + left > max_iterations as f64 {
                return (Err(CgFailure::NotConverged), k);
            }
        }
        multigrid.precondition(a, r, z);
        let rz_next = chunked_sum(n, |i| r[i] * z[i]);
        let beta = rz_next / rz;
        rz = rz_next;
        p.par_iter_mut()
            .zip(z.par_iter())
            .for_each(|(p, z)| *p = z + beta * *p);
    }
    (Err(CgFailure::NotConverged), max_iterations)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 2D linear-elasticity-like block Laplacian of an `nx` x `ny`
    /// grid of nodes with 2 DOFs each (5-point coupling per component
    /// plus a small mass term), and its near-null space of translations
    /// and the rotation.
    fn grid_system(nx: usize, ny: usize, mass: f64) -> (Csr, NearNull) {
        let nodes = nx * ny;
        let n = 2 * nodes;
        let mut columns: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let id = |x: usize, y: usize| y * nx + x;
        for y in 0..ny {
            for x in 0..nx {
                let a = id(x, y);
                let mut neighbours = Vec::new();
                if x + 1 < nx {
                    neighbours.push(id(x + 1, y));
                }
                if y + 1 < ny {
                    neighbours.push(id(x, y + 1));
                }
                for c in 0..2 {
                    columns[2 * a + c].push((2 * a + c, mass));
                }
                for b in neighbours {
                    for c in 0..2 {
                        let (i, j) = (2 * a + c, 2 * b + c);
                        columns[i].push((i, 1.0));
                        columns[j].push((j, 1.0));
                        columns[i.min(j)].push((i.max(j), -1.0));
                    }
                }
            }
        }
        let mut col_ptr = vec![0];
        let (mut row_idx, mut values) = (Vec::new(), Vec::new());
        for mut column in columns {
            column.sort_by_key(|e| e.0);
            let mut merged: Vec<(usize, f64)> = Vec::new();
            for (r, v) in column {
                match merged.last_mut() {
                    Some(last) if last.0 == r => last.1 += v,
                    _ => merged.push((r, v)),
                }
            }
            row_idx.extend(merged.iter().map(|e| e.0));
            values.extend(merged.iter().map(|e| e.1));
            col_ptr.push(row_idx.len());
        }
        let a = Csr::from_lower(&col_ptr, &row_idx, &values);
        let mut rows = Vec::new();
        for y in 0..ny {
            for x in 0..nx {
                let (px, py) = (x as f64, y as f64);
                rows.extend([1.0, 0.0, -py]);
                rows.extend([0.0, 1.0, px]);
            }
        }
        let near_null = NearNull {
            block_ptr: (0..=nodes).map(|b| 2 * b).collect(),
            modes: 3,
            rows,
        };
        (a, near_null)
    }

    /// The finest level's tentative prolongator of `a`, with the coarse
    /// blocks and near-null space.
    fn tentative(a: &Csr, near_null: &NearNull) -> (Csr, Vec<usize>, Vec<f64>) {
        let aggregates = aggregate(a, &near_null.block_ptr, 0.0);
        tentative_prolongator(&near_null.block_ptr, &aggregates, &near_null.rows, 3)
    }

    #[test]
    fn the_full_matrix_from_the_lower_triangle_is_symmetric_and_sorted() {
        let (a, _) = grid_system(7, 5, 0.1);
        let t = a.transpose();
        assert_eq!((&a.row_ptr, &a.col, &a.val), (&t.row_ptr, &t.col, &t.val));
        for i in 0..a.rows {
            assert!(a.row(i).0.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn mirroring_the_lower_triangle_gives_back_the_symmetric_matrix() {
        let (a, _) = grid_system(7, 5, 0.1);
        let diagonal: Vec<usize> = (0..a.rows).map(|i| a.find(i, i).unwrap()).collect();
        let mut written = a.clone();
        // The entries right of the diagonal hold garbage until mirrored.
        for (&d, &end) in diagonal.iter().zip(&a.row_ptr[1..]) {
            written.val[d + 1..end].fill(f64::NAN);
        }
        written.mirror_lower(&diagonal, &mut Vec::new());
        assert_eq!(written.val, a.val);
        assert_eq!(a.find(0, a.cols - 1), None);
    }

    #[test]
    fn the_tentative_prolongator_reproduces_the_near_null_space() {
        // T R = B exactly (to rounding): the rigid modes pass to the
        // coarse level unchanged.
        let (a, near_null) = grid_system(12, 9, 0.0);
        let (t, coarse_blocks, coarse_modes) = tentative(&a, &near_null);
        assert!(t.cols < a.rows / 3, "coarsened {} to {}", a.rows, t.cols);
        assert_eq!(*coarse_blocks.last().unwrap(), t.cols);
        for mode in 0..3 {
            let coarse: Vec<f64> = (0..t.cols).map(|c| coarse_modes[c * 3 + mode]).collect();
            let mut fine = vec![0.0; t.rows];
            t.multiply(&coarse, &mut fine);
            for (i, v) in fine.iter().enumerate() {
                assert!(
                    (v - near_null.rows[i * 3 + mode]).abs() < 1e-12,
                    "mode {mode} DOF {i}"
                );
            }
        }
    }

    #[test]
    fn the_galerkin_product_matches_dense_arithmetic() {
        let (a, near_null) = grid_system(6, 5, 0.3);
        let (t, _, _) = tentative(&a, &near_null);
        let dense = |m: &Csr| {
            let mut d = DMatrix::<f64>::zeros(m.rows, m.cols);
            for i in 0..m.rows {
                let (cols, vals) = m.row(i);
                for (&j, &v) in cols.iter().zip(vals) {
                    d[(i, j as usize)] = v;
                }
            }
            d
        };
        let coarse = t.transpose().product(&a.product(&t));
        let expected = dense(&t).transpose() * dense(&a) * dense(&t);
        // Sums of at most a few hundred terms of size ~4: rounding ~1e-13.
        assert!((dense(&coarse) - expected).amax() < 1e-12);
        // In blocks of coarse rows (three here), the same sums in the same order.
        let (a, near_null) = grid_system(160, 160, 0.3);
        assert!(a.rows >= 3 * crate::integrator::csr::GALERKIN_ROWS);
        let (t, _, _) = tentative(&a, &near_null);
        let coarse = t.transpose().product(&a.product(&t));
        let blocked = t.transpose().galerkin(&a, &t);
        assert_eq!(
            (blocked.rows, &blocked.row_ptr, &blocked.col, &blocked.val),
            (coarse.rows, &coarse.row_ptr, &coarse.col, &coarse.val)
        );
    }

    #[test]
    fn multigrid_cg_iterations_stay_flat_as_the_grid_grows() {
        // A grid Laplacian's condition number grows as h^-2 (x16 from 40
        // to 160 nodes a side); plain CG's iterations would grow x4. With
        // the multigrid preconditioner they stay within a small band.
        let mut iterations = Vec::new();
        for side in [40, 80, 160] {
            let (a, near_null) = grid_system(side, side, 1e-4);
            let mut mg = Multigrid::new(&a, &near_null).unwrap();
            assert!(mg.level_sizes().len() >= 2);
            let mut rhs: Vec<f64> = (0..a.rows).map(|i| (i as f64 * 0.37).sin()).collect();
            let b = rhs.clone();
            let (outcome, k) = solve(&a, &mut mg, &mut rhs, 1e-10, 200, &mut CgVectors::default());
            outcome.unwrap();
            let mut ax = vec![0.0; a.rows];
            a.multiply(&rhs, &mut ax);
            let residual = ax
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
                / b.iter().map(|y| y * y).sum::<f64>().sqrt();
            assert!(residual <= 1e-10, "side {side}: residual {residual}");
            iterations.push(k);
        }
        assert!(
            iterations[2] <= iterations[0] + iterations[0] / 2 + 3,
            "iterations {iterations:?}"
        );
    }
}
