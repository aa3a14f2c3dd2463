//! A sparse matrix in compressed-row form and the products the multigrid
//! solver needs, in parallel over fixed chunks of rows with each entry
//! summed in a fixed order: bitwise the same for any thread count.

use rayon::prelude::*;

/// Rows per parallel task of the products.
const ROWS_PER_TASK: usize = 256;

/// Fine rows per block of [`Csr::galerkin`] (at most `GALERKIN_BLOCKS`
/// blocks): it holds `A P` for one block's fine rows at a time, and
/// recomputes the rows blocks share, which on the coarse levels (few rows,
/// each reaching many) would be most of them.
pub(super) const GALERKIN_ROWS: usize = 8_192;
const GALERKIN_BLOCKS: usize = 16;

/// A sparse matrix in compressed-row form, the columns of each row sorted.
#[derive(Debug, Clone, Default)]
pub(crate) struct Csr {
    pub rows: usize,
    pub cols: usize,
    pub row_ptr: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<f64>,
}

impl Csr {
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col[r.clone()], &self.val[r])
    }

    /// The symmetric matrix whose lower triangle is given in compressed
    /// columns (`col_ptr`, `row_idx`, `values`; row >= column, the
    /// diagonal first in each column): both triangles, rows sorted.
    pub fn from_lower(col_ptr: &[usize], row_idx: &[usize], values: &[f64]) -> Self {
        let n = col_ptr.len() - 1;
        let mut count = vec![0usize; n + 1];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                count[i + 1] += 1;
                if i != j {
                    count[j + 1] += 1;
                }
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut m = Self {
            rows: n,
            cols: n,
            row_ptr: count.clone(),
            col: vec![0; count[n]],
            val: vec![0.0; count[n]],
        };
        m.fill_from_lower(col_ptr, row_idx, values, &mut count);
        m
    }

    /// Index into the values of entry (i, j), if present.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        let (cols, _) = self.row(i);
        let k = cols.binary_search(&(j as u32)).ok()?;
        Some(self.row_ptr[i] + k)
    }

    /// Sets each entry above the diagonal of this symmetric pattern to its
    /// mirror below it: a symmetric matrix written through its lower
    /// triangle. `diagonal[i]`: the index of entry (i, i); `cursor`:
    /// scratch. Row j's entries right of the diagonal are the (i, j) of the
    /// rows i > j, met in that order.
    pub fn mirror_lower(&mut self, diagonal: &[usize], cursor: &mut Vec<usize>) {
        cursor.clear();
        cursor.extend(diagonal.iter().map(|&d| d + 1));
        for (&start, &d) in self.row_ptr.iter().zip(diagonal) {
            for k in start..d {
                let j = self.col[k] as usize;
                self.val[cursor[j]] = self.val[k];
                cursor[j] += 1;
            }
        }
    }

    /// Rows i receive, in column order, the entries (i, j) with j < i
    /// (column j of the lower triangle, visited in order j = 0, 1, ..)
    /// and then (i, j >= i) (column i): sorted without a sort.
    fn fill_from_lower(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
        cursor: &mut [usize],
    ) {
        let n = self.rows;
        for j in 0..n {
            // The diagonal and below of column j are row j's entries j.. ;
            // the entries (i, j), i > j, are row i's entry j.
            for k in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[k];
                if i != j {
                    let slot = cursor[i];
                    (self.col[slot], self.val[slot]) = (j as u32, values[k]);
                    cursor[i] += 1;
                }
            }
            for k in col_ptr[j]..col_ptr[j + 1] {
                let slot = cursor[j];
                (self.col[slot], self.val[slot]) = (row_idx[k] as u32, values[k]);
                cursor[j] += 1;
            }
        }
    }

    /// `y = A x`.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        self.multiply_add(x, y);
    }

    /// `y += A x`.
    pub fn multiply_add(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(ROWS_PER_TASK)
            .enumerate()
            .for_each(|(c, ys)| {
                for (k, y) in ys.iter_mut().enumerate() {
                    let (cols, vals) = self.row(c * ROWS_PER_TASK + k);
                    *y += cols
                        .iter()
                        .zip(vals)
                        .map(|(&j, a)| a * x[j as usize])
                        .sum::<f64>();
                }
            });
    }

    pub fn transpose(&self) -> Self {
        let mut count = vec![0usize; self.cols + 1];
        for &j in &self.col {
            count[j as usize + 1] += 1;
        }
        for j in 0..self.cols {
            count[j + 1] += count[j];
        }
        let mut t = Self {
            rows: self.cols,
            cols: self.rows,
            row_ptr: count.clone(),
            col: vec![0; self.col.len()],
            val: vec![0.0; self.col.len()],
        };
        for i in 0..self.rows {
            let (cols, vals) = self.row(i);
            for (&j, &a) in cols.iter().zip(vals) {
                let slot = &mut count[j as usize];
                (t.col[*slot], t.val[*slot]) = (i as u32, a);
                *slot += 1;
            }
        }
        t
    }

    /// `self * b` (Gustavson's row-by-row product, in two passes: the
    /// pattern's row lengths, then the entries straight into the result):
    /// each entry sums its terms in the order of self's row, then b's rows.
    pub fn product(&self, b: &Csr) -> Csr {
        self.product_of_rows(self.rows, |i| i, b, |k| k as usize)
    }

    /// `count` rows of `self * b`, row i being self's row `row(i)`, where
    /// self's column k meets b's row `b_row(k)` (a selection of rows and a
    /// renumbering of b's), summed as [`Self::product`] sums.
    fn product_of_rows(
        &self,
        count: usize,
        row: impl Fn(usize) -> usize + Sync,
        b: &Csr,
        b_row: impl Fn(u32) -> usize + Sync,
    ) -> Csr {
        let tasks = count.div_ceil(ROWS_PER_TASK);
        let rows_of = |task: usize| task * ROWS_PER_TASK..((task + 1) * ROWS_PER_TASK).min(count);
        let lengths: Vec<Vec<usize>> = (0..tasks)
            .into_par_iter()
            .map_init(
                || vec![usize::MAX; b.cols],
                |marker, task| {
                    rows_of(task)
                        .map(|i| {
                            let mut length = 0;
                            for &k in self.row(row(i)).0 {
                                for &j in b.row(b_row(k)).0 {
                                    if marker[j as usize] != i {
                                        marker[j as usize] = i;
                                        length += 1;
                                    }
                                }
                            }
                            length
                        })
                        .collect()
                },
            )
            .collect();
        let mut row_ptr = Vec::with_capacity(count + 1);
        row_ptr.push(0);
        for l in lengths.iter().flatten() {
            row_ptr.push(row_ptr.last().unwrap() + l);
        }
        let nnz = *row_ptr.last().unwrap();
        let (mut col, mut val) = (vec![0u32; nnz], vec![0.0; nnz]);
        let mut parts = Vec::with_capacity(tasks);
        let (mut col_rest, mut val_rest) = (col.as_mut_slice(), val.as_mut_slice());
        for task in 0..tasks {
            let rows = rows_of(task);
            let size = row_ptr[rows.end] - row_ptr[rows.start];
            let (c, cr) = std::mem::take(&mut col_rest).split_at_mut(size);
            let (v, vr) = std::mem::take(&mut val_rest).split_at_mut(size);
            (col_rest, val_rest) = (cr, vr);
            parts.push((task, c, v));
        }
        parts.into_par_iter().for_each_init(
            || (vec![usize::MAX; b.cols], vec![0.0; b.cols]),
            |(marker, sum), (task, cols, vals)| {
                let mut at = 0;
                for i in rows_of(task) {
                    let start = at;
                    let (a_cols, a_vals) = self.row(row(i));
                    for (&k, &a) in a_cols.iter().zip(a_vals) {
                        let (b_cols, b_vals) = b.row(b_row(k));
                        for (&j, &bv) in b_cols.iter().zip(b_vals) {
                            let j = j as usize;
                            if marker[j] == i {
                                sum[j] += a * bv;
                            } else {
                                (marker[j], sum[j]) = (i, a * bv);
                                cols[at] = j as u32;
                                at += 1;
                            }
                        }
                    }
                    cols[start..at].sort_unstable();
                    for (v, &j) in vals[start..at].iter_mut().zip(&cols[start..at]) {
                        *v = sum[j as usize];
                    }
                }
            },
        );
        Csr {
            rows: count,
            cols: b.cols,
            row_ptr,
            col,
            val,
        }
    }

    /// `R A P` for `R = P^T` (self), the Galerkin coarse operator, with
    /// `A P` held only for the fine rows that one block of R's rows reaches
    /// (recomputed where blocks share a fine row): each entry sums its terms
    /// in the order of `self.product(&a.product(p))`, so the two are
    /// bitwise equal.
    pub fn galerkin(&self, a: &Csr, p: &Csr) -> Csr {
        let blocks = (a.rows / GALERKIN_ROWS).clamp(1, GALERKIN_BLOCKS);
        let block = self.rows.div_ceil(blocks).max(1);
        let mut local = vec![0u32; a.rows];
        let mut out = Csr {
            rows: 0,
            cols: p.cols,
            row_ptr: vec![0],
            col: Vec::new(),
            val: Vec::new(),
        };
        for start in (0..self.rows).step_by(block) {
            let end = (start + block).min(self.rows);
            let reached = &self.col[self.row_ptr[start]..self.row_ptr[end]];
            let mut fine: Vec<usize> = reached.iter().map(|&i| i as usize).collect();
            fine.sort_unstable();
            fine.dedup();
            for (k, &i) in fine.iter().enumerate() {
                local[i] = k as u32;
            }
            // Those rows of A P, then the block's rows of R times them, R's
            // column i meeting row local[i] of the block's A P.
            let ap = a.product_of_rows(fine.len(), |i| fine[i], p, |k| k as usize);
            let r_ap = self.product_of_rows(
                end - start,
                |i| start + i,
                &ap,
                |i| local[i as usize] as usize,
            );
            out.append(&r_ap);
        }
        out
    }

    /// Appends the rows of `below` (of as many columns), growing the
    /// arrays by exactly that much.
    fn append(&mut self, below: &Csr) {
        let offset = self.col.len();
        self.col.reserve_exact(below.col.len());
        self.val.reserve_exact(below.val.len());
        self.row_ptr
            .extend(below.row_ptr[1..].iter().map(|&k| offset + k));
        self.col.extend_from_slice(&below.col);
        self.val.extend_from_slice(&below.val);
        self.rows += below.rows;
    }
}
