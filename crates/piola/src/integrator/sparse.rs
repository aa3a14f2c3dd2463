//! A symmetric positive definite sparse matrix with a fixed pattern, and its
//! Cholesky solve through faer (AMD ordering, supernodal/simplicial chosen by
//! faer). The symbolic factorisation is computed once per pattern; every
//! Newton iteration refills the values and refactors numerically. faer runs
//! sequentially here (`Par::Seq`) so a solve is bitwise reproducible
//! whatever the thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky};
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
    shifted: Vec<f64>,
    scratch: MemBuffer,
}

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
            symbolic,
            shifted: vec![0.0; nnz],
            scratch,
        })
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

    /// Solves `A x = rhs` in place. If the numeric factorisation meets a
    /// non-positive pivot (a matrix that is only semi-definite up to
    /// rounding), retries with the diagonal scaled by `1 + shift` for a
    /// growing shift, a Levenberg–Marquardt step that keeps the descent
    /// direction; returns the shift used (0 when none was needed).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<f64> {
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
                Ok(llt) => {
                    let stack = MemStack::new(&mut self.scratch);
                    llt.solve_in_place_with_conj(
                        Conj::No,
                        MatMut::from_column_major_slice_mut(rhs, self.n, 1),
                        Par::Seq,
                        stack,
                    );
                    return Ok(shift);
                }
                Err(_) => shift = if shift == 0.0 { 1e-10 } else { shift * 100.0 },
            }
        }
        Err(PiolaError::NotConverged {
            solver: "sparse Cholesky",
            detail: "the Hessian stayed indefinite after diagonal shifts up to 1e10 (is the body constrained against rigid motion?)".into(),
        })
    }
}
