//! A symmetric positive definite sparse matrix with a fixed pattern, and its
//! Cholesky solve through faer (AMD ordering, supernodal/simplicial chosen by
//! faer). The symbolic factorisation is computed once per pattern. Within a
//! minimisation the numeric factorisation is kept after use: the solve of
//! the next Newton iteration, with the values refilled, first runs conjugate
//! gradients preconditioned by that old factor, and refactors only when
//! they do not converge within a few iterations. Between the iterations of
//! a mildly nonlinear solve the Hessian changes little, so the old factor
//! is a nearly exact inverse and CG converges in a few iterations, each a
//! product with the matrix and two triangular solves: a small fraction of a
//! factorisation. The factor is not kept from one time step to the next
//! (see [`SparseSpd::forget_factor`]). faer runs sequentially here
//! (`Par::Seq`) and CG sums in a fixed order, so a solve is bitwise
//! reproducible whatever the thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{PiolaError, Result};

/// Lower triangle (row >= column) in compressed-column form.
pub(crate) struct SparseSpd {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    pub values: Vec<f64>,
    /// Index into `values` of each diagonal entry.
    pub diagonal: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    factor_values: Vec<f64>,
    /// Whether `factor_values` holds the factor of an earlier matrix of
    /// this pattern, the preconditioner of [`Self::solve`].
    factored: bool,
    shifted: Vec<f64>,
    scratch: MemBuffer,
    /// Conjugate-gradient vectors: iterate, residual, preconditioned
    /// residual, search direction, matrix times search direction.
    cg: [Vec<f64>; 5],
}

/// Conjugate-gradient iterations tried with the old factor before
/// refactoring. Each costs a product with the matrix and two triangular
/// solves with the factor; a handful of them stay well below the cost of
/// a factorisation, which is what a failed attempt wastes at most.
const CG_ITERATIONS: usize = 6;

/// Relative residual `|b - A x| / |b|` at which CG stops: far below the
/// Newton tolerance (1e-6 of the reference force by default), so the
/// inexact solve does not change the Newton iteration.
const CG_TOLERANCE: f64 = 1e-10;

impl SparseSpd {
    /// `columns[j]`: the row indices (>= j, including j) present in column j.
    pub fn new(columns: Vec<Vec<usize>>) -> Result<Self> {
        let n = columns.len();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diagonal = Vec::with_capacity(n);
        col_ptr.push(0);
        for (j, mut rows) in columns.into_iter().enumerate() {
            rows.sort_unstable();
            rows.dedup();
            debug_assert!(rows.first() == Some(&j));
            diagonal.push(row_idx.len());
            row_idx.extend(rows);
            col_ptr.push(row_idx.len());
        }
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| {
            PiolaError::InvalidInput(format!("sparse symbolic factorisation failed: {e:?}"))
        })?;
        let scratch = MemBuffer::new(
            symbolic
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)),
        );
        let nnz = row_idx.len();
        Ok(Self {
            n,
            col_ptr,
            row_idx,
            values: vec![0.0; nnz],
            diagonal,
            factor_values: vec![0.0; symbolic.len_val()],
            factored: false,
            symbolic,
            shifted: vec![0.0; nnz],
            scratch,
            cg: std::array::from_fn(|_| vec![0.0; n]),
        })
    }

    /// Drops the kept factor: the next solve factors anew. Called at the
    /// start of every minimisation, so that a time step's result depends on
    /// the state it starts from alone (a run resumed from a checkpoint then
    /// continues bit for bit as the uninterrupted run would).
    pub fn forget_factor(&mut self) {
        self.factored = false;
    }

    /// `y = A x` from the stored lower triangle, summed in a fixed order.
    fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for j in 0..self.n {
            let range = self.col_ptr[j]..self.col_ptr[j + 1];
            let mut column_dot = 0.0;
            for (&i, &a) in self.row_idx[range.clone()].iter().zip(&self.values[range]) {
                y[i] += a * x[j];
                if i != j {
                    column_dot += a * x[i];
                }
            }
            y[j] += column_dot;
        }
    }

    /// Applies the kept factor's inverse to `v` in place.
    fn precondition(&mut self, v: &mut [f64]) {
        let llt = LltRef::new(&self.symbolic, &self.factor_values);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(v, self.n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }

    /// Preconditioned conjugate gradients for `A x = rhs` from `x = 0` with
    /// the kept factor; on success writes x into `rhs`. Fails (leaving `rhs`
    /// as it was) without convergence within [`CG_ITERATIONS`] or when a
    /// search direction meets non-positive curvature.
    fn solve_preconditioned(&mut self, rhs: &mut [f64]) -> bool {
        let b_norm = dot(rhs, rhs).sqrt();
        if b_norm == 0.0 {
            // x = 0, which `rhs` already holds.
            return true;
        }
        let [mut x, mut r, mut z, mut p, mut q] = std::mem::take(&mut self.cg);
        x.fill(0.0);
        r.copy_from_slice(rhs);
        z.copy_from_slice(rhs);
        self.precondition(&mut z);
        p.copy_from_slice(&z);
        let mut rz = dot(&r, &z);
        let mut converged = false;
        for _ in 0..CG_ITERATIONS {
            self.multiply(&p, &mut q);
            let curvature = dot(&p, &q);
            if !(curvature > 0.0 && rz.is_finite()) {
                break;
            }
            let alpha = rz / curvature;
            for i in 0..self.n {
                x[i] += alpha * p[i];
                r[i] -= alpha * q[i];
            }
            converged = dot(&r, &r).sqrt() <= CG_TOLERANCE * b_norm;
            if converged {
                break;
            }
            z.copy_from_slice(&r);
            self.precondition(&mut z);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..self.n {
                p[i] = z[i] + beta * p[i];
            }
        }
        if converged {
            rhs.copy_from_slice(&x);
        }
        self.cg = [x, r, z, p, q];
        converged
    }

    pub fn dimension(&self) -> usize {
        self.n
    }

    /// Index into `values` of entry (row, col) with row >= col.
    pub fn entry(&self, row: usize, col: usize) -> usize {
        let rows = &self.row_idx[self.col_ptr[col]..self.col_ptr[col + 1]];
        self.col_ptr[col]
            + rows
                .binary_search(&row)
                .expect("entry is in the sparsity pattern")
    }

    /// Solves `A x = rhs` in place: by conjugate gradients preconditioned
    /// with the factor of an earlier matrix when they converge quickly, by
    /// a new factorisation otherwise. If the numeric factorisation meets a
    /// non-positive pivot (a matrix that is only semi-definite up to
    /// rounding), retries with the diagonal scaled by `1 + shift` for a
    /// growing shift, a Levenberg–Marquardt step that keeps the descent
    /// direction; returns the shift used (0 when none was needed).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<f64> {
        if self.factored && self.solve_preconditioned(rhs) {
            return Ok(0.0);
        }
        let mut shift = 0.0;
        for _ in 0..12 {
            self.shifted.copy_from_slice(&self.values);
            if shift > 0.0 {
                for &d in &self.diagonal {
                    self.shifted[d] *= 1.0 + shift;
                }
            }
            let pattern = SymbolicSparseColMatRef::new_checked(
                self.n,
                self.n,
                &self.col_ptr,
                None,
                &self.row_idx,
            );
            let matrix = SparseColMatRef::new(pattern, &self.shifted);
            let stack = MemStack::new(&mut self.scratch);
            match self.symbolic.factorize_numeric_llt::<f64>(
                &mut self.factor_values,
                matrix,
                Side::Lower,
                Default::default(),
                Par::Seq,
                stack,
                Default::default(),
            ) {
                Ok(_) => {
                    self.factored = true;
                    self.precondition(rhs);
                    return Ok(shift);
                }
                Err(_) => {
                    self.factored = false;
                    shift = if shift == 0.0 { 1e-10 } else { shift * 100.0 };
                }
            }
        }
        Err(PiolaError::NotConverged {
            solver: "sparse Cholesky",
            detail: "the Hessian stayed indefinite after diagonal shifts up to 1e10 (is the body constrained against rigid motion?)".into(),
        })
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal SPD matrix of order 60: `diagonal` on the diagonal,
    /// `-1` beside it.
    fn fill(m: &mut SparseSpd, diagonal: impl Fn(usize) -> f64) {
        for j in 0..m.n {
            let d = m.diagonal[j];
            m.values[d] = diagonal(j);
            if j + 1 < m.n {
                m.values[d + 1] = -1.0;
            }
        }
    }

    fn residual(m: &SparseSpd, x: &[f64], b: &[f64]) -> f64 {
        let mut ax = vec![0.0; m.n];
        m.multiply(x, &mut ax);
        let r: f64 = ax.iter().zip(b).map(|(a, b)| (a - b).powi(2)).sum();
        r.sqrt() / dot(b, b).sqrt()
    }

    #[test]
    fn a_kept_factor_preconditions_the_next_solves() {
        let n = 60;
        let columns = (0..n).map(|j| (j..(j + 2).min(n)).collect()).collect();
        let mut m = SparseSpd::new(columns).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let solve = |m: &mut SparseSpd| {
            let mut x = b.clone();
            assert_eq!(m.solve(&mut x).unwrap(), 0.0);
            x
        };
        // First solve: a factorisation, exact to rounding (the matrix has
        // condition number below 10, so 1e-13 is ~100 ulps).
        fill(&mut m, |j| 2.5 + 0.01 * j as f64);
        let x = solve(&mut m);
        assert!(residual(&m, &x, &b) < 1e-13);
        let factor = m.factor_values.clone();
        // A 0.1% change: CG with the old factor converges, no refactoring;
        // the residual meets CG's stopping tolerance.
        fill(&mut m, |j| (2.5 + 0.01 * j as f64) * 1.001);
        let x = solve(&mut m);
        assert!(residual(&m, &x, &b) <= CG_TOLERANCE);
        assert_eq!(m.factor_values, factor, "the old factor was kept");
        // A change CG cannot absorb in CG_ITERATIONS: refactored, exact again.
        fill(&mut m, |j| 2.0 + 3.0 * ((j * 7) % 5) as f64);
        let x = solve(&mut m);
        assert!(residual(&m, &x, &b) < 1e-13);
        assert_ne!(m.factor_values, factor, "a new factor was computed");
    }
}
