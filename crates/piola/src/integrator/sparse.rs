//! A symmetric positive definite sparse matrix with a fixed pattern, and its
//! Cholesky solve through faer (AMD ordering, supernodal/simplicial chosen by
//! faer). The symbolic factorisation is computed once per pattern.
//!
//! A numeric factorisation is the expensive part of a solve, so a solve
//! first tries conjugate gradients preconditioned by a factor it already
//! holds, and factors the matrix only when they do not converge within a
//! few iterations. Each CG iteration is a product with the matrix and two
//! triangular solves: a small fraction of a factorisation. Two factors can
//! serve as the preconditioner:
//! - the *latest* factor, of an earlier matrix of the same minimisation:
//!   between the iterations of a mildly nonlinear solve the Hessian changes
//!   little, so it is a nearly exact inverse. It is dropped at the start of
//!   every minimisation ([`SparseSpd::forget_factor`]);
//! - the *reference* factor ([`SparseSpd::set_reference`]), of a matrix the
//!   caller computes from the model alone (the Newton solver's Hessian at
//!   the rest shape), so it can be kept from one time step to the next:
//!   the step's result still depends only on the state it starts from, and
//!   a run resumed from a checkpoint recomputes the same reference and
//!   continues bit for bit. This is the initial-stiffness idea of nonlinear
//!   finite elements (Zienkiewicz & Taylor, "The Finite Element Method",
//!   vol. 2, modified Newton–Raphson), used here only to precondition an
//!   exact Newton solve, so the Newton iteration does not change.
//!
//! faer runs sequentially here (`Par::Seq`) and CG sums in a fixed order, so
//! a solve is bitwise reproducible whatever the thread count.
//!
//! Large systems are solved instead by conjugate gradients preconditioned
//! with smoothed-aggregation multigrid (`multigrid.rs`): no factor, memory
//! and time linear in the matrix ([`LinearSolver`] chooses). Its
//! hierarchies are held as the factors are: a reference for the rest
//! Hessian, and the latest of a minimisation.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use super::multigrid::{self, CgFailure, CgVectors, Csr, Multigrid, NearNull};
use crate::error::{PiolaError, Result};

/// Which linear solver the Newton systems of an implicit or static solve
/// use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum LinearSolver {
    /// Direct below 60,000 free DOFs (`ITERATIVE_FROM_DOFS`), iterative
    /// from there.
    #[default]
    Auto,
    /// Sparse Cholesky (with CG on a held factor where that converges).
    Direct,
    /// CG preconditioned by smoothed-aggregation algebraic multigrid.
    Iterative,
}

/// The free DOFs from which [`LinearSolver::Auto`] solves iteratively.
pub const ITERATIVE_FROM_DOFS: usize = 60_000;

impl LinearSolver {
    /// Whether a system of `dofs` free DOFs is solved iteratively.
    pub fn iterative(self, dofs: usize) -> bool {
        match self {
            Self::Auto => dofs >= ITERATIVE_FROM_DOFS,
            Self::Direct => false,
            Self::Iterative => true,
        }
    }
}

/// Relative residual at which multigrid-preconditioned CG stops: as the
/// direct path's CG, far below the Newton tolerance.
const MULTIGRID_TOLERANCE: f64 = 1e-10;

/// Multigrid-preconditioned CG iterations before a solve counts as failed.
const MULTIGRID_ITERATIONS: usize = 500;

/// CG iterations tried with a held hierarchy before setting up one for the
/// matrix: a setup costs about as much as 26 iterations (192k tets), and
/// a fresh hierarchy needs about 23, so a held one pays up to about 50.
const HELD_ITERATIONS: usize = 50;

/// A symmetric matrix, written through its lower triangle (row >= column),
/// with the solver of its systems.
pub(crate) struct SparseSpd {
    n: usize,
    storage: Storage,
    method: Method,
    /// Conjugate-gradient iterations so far, of either method.
    cg_iterations: usize,
}

/// The entries of a [`SparseSpd`], held once in the form its solver reads:
/// the lower triangle in compressed columns for the Cholesky factorisation;
/// both triangles in compressed rows for multigrid's parallel products,
/// where the lower entries are written and mirrored before each solve.
enum Storage {
    Lower(Lower),
    Full {
        matrix: Csr,
        /// Index into the values of each diagonal entry.
        diagonal: Vec<usize>,
    },
}

enum Method {
    Direct(Box<Cholesky>),
    Multigrid(Box<MultigridSolver>),
}

/// The sparse Cholesky solver: the symbolic factorisation of the pattern,
/// the held factors and CG's scratch.
struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    /// The latest factor of this minimisation, valid when `factored`.
    factor_values: Vec<f64>,
    factored: bool,
    /// The reference factor, valid when `has_reference`.
    reference_values: Vec<f64>,
    has_reference: bool,
    /// Numeric factorisations computed so far (attempts that met a
    /// non-positive pivot included).
    factorisations: usize,
    /// Conjugate-gradient solves that failed in a row since the last
    /// `forget_factor`.
    cg_failures: usize,
    shifted: Vec<f64>,
    scratch: MemBuffer,
    /// Conjugate-gradient vectors: iterate, residual, preconditioned
    /// residual, search direction, matrix times search direction.
    cg: [Vec<f64>; 5],
}

/// The multigrid solver: the fine level's near-null space, CG's scratch.
struct MultigridSolver {
    near_null: std::sync::Arc<NearNull>,
    /// The unshifted diagonal while a shifted matrix is solved.
    unshifted: Vec<f64>,
    cursor: Vec<usize>,
    vectors: CgVectors,
    /// The hierarchy of the reference matrix (as the direct solver's
    /// reference factor), and whether a setup dropped it.
    reference: Option<Multigrid>,
    reference_lost: bool,
    /// The hierarchy set up in this minimisation, if any.
    latest: Option<Multigrid>,
    /// Hierarchy setups so far.
    setups: usize,
}

/// The lower triangle in compressed columns, the rows of each column
/// sorted, the diagonal first.
struct Lower {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    /// Index into `values` of each diagonal entry.
    diagonal: Vec<usize>,
}

/// Which held factor preconditions a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Factor {
    Latest,
    Reference,
}

/// Conjugate-gradient iterations tried with a held factor before
/// refactoring. Each costs a product with the matrix and two triangular
/// solves with the factor; a handful of them stay well below the cost of
/// a factorisation, which is what a failed attempt wastes at most.
const CG_ITERATIONS: usize = 6;

/// Failed conjugate-gradient solves in a row after which a minimisation
/// factors every matrix without trying them: its Hessian then changes too
/// much between iterations for an earlier factor to precondition it (as
/// when barrier contacts come and go), and each attempt costs two
/// triangular solves with the factor and two products with the matrix.
const CG_FAILURES: usize = 2;

/// How far above the tolerance the extrapolated residual may lie before CG
/// gives up early. CG converges superlinearly, faster than the geometric
/// rate of its first iterations predicts: over the ~2,800 preconditioned
/// solves of the 3D implicit recovery test, no solve that went on to
/// converge had an extrapolated residual above 20x the tolerance.
const CG_PREDICTION_MARGIN: f64 = 100.0;

/// Relative residual `|b - A x| / |b|` at which CG stops: far below the
/// Newton tolerance (1e-6 of the reference force by default), so the
/// inexact solve does not change the Newton iteration.
const CG_TOLERANCE: f64 = 1e-10;

/// The pattern of a lower triangle (row >= column) in compressed-column
/// form, the rows of each column sorted, the diagonal first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Pattern {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl Pattern {
    /// `columns[j]`: the row indices (>= j, including j) present in column
    /// j, in any order, repetitions allowed.
    pub fn from_columns(mut columns: Vec<Vec<usize>>) -> Self {
        for rows in &mut columns {
            rows.sort_unstable();
            rows.dedup();
        }
        let mut col_ptr = Vec::with_capacity(columns.len() + 1);
        let mut row_idx = Vec::with_capacity(columns.iter().map(Vec::len).sum());
        col_ptr.push(0);
        for (j, rows) in columns.into_iter().enumerate() {
            debug_assert!(rows.first() == Some(&j));
            row_idx.extend(rows);
            col_ptr.push(row_idx.len());
        }
        Self { col_ptr, row_idx }
    }

    /// Index into the values of entry (row, col), row >= col, if present.
    #[cfg(test)]
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let start = self.col_ptr[col];
        let rows = &self.row_idx[start..self.col_ptr[col + 1]];
        rows.binary_search(&row).ok().map(|k| start + k)
    }

    /// This pattern with the entries `extra` (`(column, row)`, row > column,
    /// sorted, no repetitions) added.
    pub fn merged(&self, extra: &[(usize, usize)]) -> Self {
        let n = self.col_ptr.len() - 1;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(self.row_idx.len() + extra.len());
        let mut extra = extra.iter().peekable();
        col_ptr.push(0);
        for j in 0..n {
            for &row in &self.row_idx[self.col_ptr[j]..self.col_ptr[j + 1]] {
                while let Some(&&(_, r)) = extra.peek().filter(|&&&(c, r)| c == j && r < row) {
                    row_idx.push(r);
                    extra.next();
                }
                if extra.peek().is_some_and(|&&e| e == (j, row)) {
                    extra.next();
                }
                row_idx.push(row);
            }
            while let Some(&&(_, r)) = extra.peek().filter(|&&&(c, _)| c == j) {
                row_idx.push(r);
                extra.next();
            }
            col_ptr.push(row_idx.len());
        }
        debug_assert!(extra.next().is_none(), "an extra entry is out of range");
        Self { col_ptr, row_idx }
    }
}

impl SparseSpd {
    /// A matrix of `pattern`, zero, solved by sparse Cholesky (ordered by
    /// approximate minimum degree), or by multigrid-preconditioned CG with
    /// the near-null space `multigrid` when given.
    pub fn new(pattern: Pattern, multigrid: Option<std::sync::Arc<NearNull>>) -> Result<Self> {
        let method = match multigrid {
            None => Method::Direct(Box::new(Cholesky::new(symbolic_cholesky(
                &pattern,
                SymmetricOrdering::Amd,
            )?))),
            Some(near_null) => Method::Multigrid(Box::new(MultigridSolver {
                near_null,
                unshifted: Vec::new(),
                cursor: Vec::new(),
                vectors: CgVectors::default(),
                reference: None,
                reference_lost: false,
                latest: None,
                setups: 0,
            })),
        };
        let mut matrix = Self {
            n: 0,
            storage: Storage::Full {
                matrix: Csr::default(),
                diagonal: Vec::new(),
            },
            method,
            cg_iterations: 0,
        };
        matrix.take_pattern(pattern);
        Ok(matrix)
    }

    /// Gives the matrix the pattern `pattern`, which must hold the current
    /// one, keeping its fill-reducing ordering (computing one afresh costs
    /// more than the rest of the symbolic factorisation, and a few added
    /// entries change little what a good order is). The values become zero
    /// and the held factors are dropped.
    pub fn grow_pattern(&mut self, pattern: Pattern) -> Result<()> {
        if let Method::Direct(cholesky) = &mut self.method {
            let (forward, inverse) = match cholesky.symbolic.perm() {
                Some(perm) => {
                    let (f, i) = perm.arrays();
                    (f.to_vec(), i.to_vec())
                }
                None => ((0..self.n).collect(), (0..self.n).collect()),
            };
            let perm = PermRef::new_checked(&forward, &inverse, self.n);
            cholesky.symbolic = symbolic_cholesky(&pattern, SymmetricOrdering::Custom(perm))?;
        }
        self.take_pattern(pattern);
        Ok(())
    }

    /// Sizes the storage for `pattern` (of which a direct solver's
    /// symbolic factorisation is the analysis), the values zero.
    fn take_pattern(&mut self, pattern: Pattern) {
        let Pattern { col_ptr, row_idx } = pattern;
        let n = col_ptr.len() - 1;
        self.n = n;
        self.storage = match &mut self.method {
            Method::Direct(cholesky) => {
                cholesky.take_pattern(n, row_idx.len());
                Storage::Lower(Lower {
                    n,
                    diagonal: col_ptr[..n].to_vec(),
                    values: vec![0.0; row_idx.len()],
                    col_ptr,
                    row_idx,
                })
            }
            Method::Multigrid(_) => {
                let matrix = Csr::from_lower(&col_ptr, &row_idx, &vec![0.0; row_idx.len()]);
                let diagonal = (0..n)
                    .map(|i| matrix.find(i, i).expect("a diagonal entry"))
                    .collect();
                Storage::Full { matrix, diagonal }
            }
        };
    }

    /// The values the entries are written into (see [`Self::entry`]).
    pub fn values(&self) -> &[f64] {
        match &self.storage {
            Storage::Lower(lower) => &lower.values,
            Storage::Full { matrix, .. } => &matrix.val,
        }
    }

    pub fn values_mut(&mut self) -> &mut [f64] {
        match &mut self.storage {
            Storage::Lower(lower) => &mut lower.values,
            Storage::Full { matrix, .. } => &mut matrix.val,
        }
    }

    /// Index into the values of diagonal entry (i, i).
    pub fn diagonal(&self, i: usize) -> usize {
        match &self.storage {
            Storage::Lower(lower) => lower.diagonal[i],
            Storage::Full { diagonal, .. } => diagonal[i],
        }
    }

    /// Drops the latest factor: the next solve tries the reference factor,
    /// or factors anew. Called at the start of every minimisation, so that
    /// a time step's result depends on the state it starts from alone (a
    /// run resumed from a checkpoint then continues bit for bit as the
    /// uninterrupted run would).
    pub fn forget_factor(&mut self) {
        match &mut self.method {
            Method::Direct(cholesky) => {
                cholesky.factored = false;
                cholesky.cg_failures = 0;
            }
            Method::Multigrid(solver) => solver.latest = None,
        }
    }

    /// Whether the reference was dropped since the last
    /// [`Self::set_reference`] (multigrid holds one hierarchy at a time, to
    /// bound its memory), so that it must be set again.
    pub fn reference_lost(&self) -> bool {
        match &self.method {
            Method::Direct(_) => false,
            Method::Multigrid(solver) => solver.reference_lost,
        }
    }

    /// Factors the current `values` (or sets up their multigrid hierarchy)
    /// as the reference, which preconditions every later solve that holds
    /// no latest factor, until the next call. Returns whether the matrix
    /// was positive definite; if not, there is no reference.
    pub fn set_reference(&mut self) -> bool {
        match (&mut self.method, &mut self.storage) {
            (Method::Direct(cholesky), Storage::Lower(lower)) => {
                cholesky
                    .reference_values
                    .resize(cholesky.symbolic.len_val(), 0.0);
                cholesky.has_reference = cholesky.factorize(lower, Factor::Reference, 0.0);
                cholesky.has_reference
            }
            (Method::Multigrid(solver), Storage::Full { matrix, diagonal }) => {
                solver.set_reference(matrix, diagonal)
            }
            _ => unreachable!("{STORAGE_OF_METHOD}"),
        }
    }

    /// Numeric factorisations (direct) or multigrid setups computed so far.
    pub fn factorisations(&self) -> usize {
        match &self.method {
            Method::Direct(cholesky) => cholesky.factorisations,
            Method::Multigrid(solver) => solver.setups,
        }
    }

    /// Conjugate-gradient iterations so far.
    pub fn cg_iterations(&self) -> usize {
        self.cg_iterations
    }

    pub fn dimension(&self) -> usize {
        self.n
    }

    /// Index into the values of entry (row, col) with row >= col.
    pub fn entry(&self, row: usize, col: usize) -> usize {
        let found = match &self.storage {
            Storage::Lower(lower) => {
                let start = lower.col_ptr[col];
                let rows = &lower.row_idx[start..lower.col_ptr[col + 1]];
                rows.binary_search(&row).ok().map(|k| start + k)
            }
            Storage::Full { matrix, .. } => matrix.find(row, col),
        };
        found.expect("entry is in the sparsity pattern")
    }

    /// Solves `A x = rhs` in place by a new factorisation (or multigrid
    /// setup) if `A` is positive definite; returns false (and leaves
    /// `rhs`) if it is not.
    pub fn solve_if_definite(&mut self, rhs: &mut [f64]) -> bool {
        match (&mut self.method, &mut self.storage) {
            (Method::Direct(cholesky), Storage::Lower(lower)) => {
                cholesky.factored = cholesky.factorize(lower, Factor::Latest, 0.0);
                if cholesky.factored {
                    cholesky.precondition(lower.n, Factor::Latest, rhs);
                }
                cholesky.factored
            }
            (Method::Multigrid(solver), Storage::Full { matrix, diagonal }) => {
                let (outcome, iterations) = solver.solve(matrix, diagonal, 0.0, rhs);
                self.cg_iterations += iterations;
                outcome.is_ok()
            }
            _ => unreachable!("{STORAGE_OF_METHOD}"),
        }
    }

    /// Solves `A x = rhs` in place. Direct: by conjugate gradients
    /// preconditioned with a held factor (the latest one if any, else the
    /// reference) when they converge quickly, by a new factorisation
    /// otherwise. Multigrid: by CG preconditioned with the held hierarchy
    /// when it converges within [`HELD_ITERATIONS`], with one set up for
    /// this matrix otherwise. If the matrix proves not positive definite (a
    /// non-positive pivot, or curvature in CG: a matrix that is only
    /// semi-definite up to rounding), retries with the diagonal scaled by
    /// `1 + shift` for a growing shift, a Levenberg–Marquardt step that
    /// keeps the descent direction; returns the shift used (0 when none
    /// was needed).
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<f64> {
        let mut shift = 0.0;
        match (&mut self.method, &mut self.storage) {
            (Method::Direct(cholesky), Storage::Lower(lower)) => {
                let (solved, iterations) = cholesky.solve_held(lower, rhs);
                self.cg_iterations += iterations;
                if solved {
                    return Ok(0.0);
                }
                for _ in 0..SHIFTS {
                    cholesky.factored = cholesky.factorize(lower, Factor::Latest, shift);
                    if cholesky.factored {
                        cholesky.precondition(lower.n, Factor::Latest, rhs);
                        return Ok(shift);
                    }
                    shift = next_shift(shift);
                }
                Err(PiolaError::NotConverged {
                    solver: "sparse Cholesky",
                    detail: INDEFINITE.into(),
                })
            }
            (Method::Multigrid(solver), Storage::Full { matrix, diagonal }) => {
                for _ in 0..SHIFTS {
                    let (outcome, iterations) = solver.solve(matrix, diagonal, shift, rhs);
                    self.cg_iterations += iterations;
                    match outcome {
                        Ok(()) => return Ok(shift),
                        Err(CgFailure::NotConverged) => {
                            return Err(PiolaError::NotConverged {
                                solver: "multigrid-preconditioned CG",
                                detail: format!(
                                    "the relative residual stayed above {MULTIGRID_TOLERANCE:e} after {MULTIGRID_ITERATIONS} iterations (set settings.integrator.implicit.linear_solver to \"direct\")"
                                ),
                            });
                        }
                        Err(CgFailure::Indefinite) => shift = next_shift(shift),
                    }
                }
                Err(PiolaError::NotConverged {
                    solver: "multigrid-preconditioned CG",
                    detail: INDEFINITE.into(),
                })
            }
            _ => unreachable!("{STORAGE_OF_METHOD}"),
        }
    }
}

const STORAGE_OF_METHOD: &str = "a matrix is stored as its method reads it (take_pattern)";

/// Diagonal shifts tried on a matrix that is not positive definite.
const SHIFTS: usize = 12;

const INDEFINITE: &str = "the Hessian stayed indefinite after diagonal shifts up to 1e10 (is the body constrained against rigid motion?)";

/// The diagonal shift after `shift`: 1e-10, then a hundred times more.
fn next_shift(shift: f64) -> f64 {
    if shift == 0.0 {
        1e-10
    } else {
        shift * 100.0
    }
}

impl MultigridSolver {
    /// The hierarchy of `a` (its lower triangle mirrored first) as the
    /// reference; whether it was definite.
    fn set_reference(&mut self, a: &mut Csr, diagonal: &[usize]) -> bool {
        a.mirror_lower(diagonal, &mut self.cursor);
        // One hierarchy at a time: the old reference goes first.
        (self.reference, self.latest) = (None, None);
        self.setups += 1;
        self.reference = Multigrid::new(a, &self.near_null).ok();
        self.reference_lost = false;
        self.reference.is_some()
    }

    /// CG on `a` (its lower triangle mirrored first; its diagonal, at the
    /// entries `diagonal`, scaled by `1 + shift` for the solve and then
    /// restored): first with the held hierarchy (the latest of this
    /// minimisation, else the reference; its finest level's smoother
    /// refreshed for `a`) for at most [`HELD_ITERATIONS`], then with one set
    /// up for `a`, which becomes the latest (the reference is dropped to
    /// hold one hierarchy at a time). Returns the outcome (x in `rhs`; on
    /// failure `rhs` is kept) and the CG iterations done.
    fn solve(
        &mut self,
        a: &mut Csr,
        diagonal: &[usize],
        shift: f64,
        rhs: &mut [f64],
    ) -> (std::result::Result<(), CgFailure>, usize) {
        a.mirror_lower(diagonal, &mut self.cursor);
        if shift > 0.0 {
            self.unshifted.clear();
            self.unshifted.extend(diagonal.iter().map(|&d| a.val[d]));
            for &d in diagonal {
                a.val[d] *= 1.0 + shift;
            }
        }
        let solved = self.solve_mirrored(a, shift, rhs);
        if shift > 0.0 {
            for (&d, &v) in diagonal.iter().zip(&self.unshifted) {
                a.val[d] = v;
            }
        }
        solved
    }

    fn solve_mirrored(
        &mut self,
        a: &Csr,
        shift: f64,
        rhs: &mut [f64],
    ) -> (std::result::Result<(), CgFailure>, usize) {
        let mut spent = 0;
        let held = self.latest.as_mut().or(self.reference.as_mut());
        if let Some(held) = held.filter(|_| shift == 0.0) {
            if held.refresh_finest(a).is_ok() {
                let (outcome, iterations) = multigrid::solve(
                    a,
                    held,
                    rhs,
                    MULTIGRID_TOLERANCE,
                    HELD_ITERATIONS,
                    &mut self.vectors,
                );
                if outcome.is_ok() {
                    return (outcome, iterations);
                }
                spent = iterations;
            }
        }
        (self.reference, self.latest) = (None, None);
        self.reference_lost = true;
        self.setups += 1;
        let Ok(mut fresh) = Multigrid::new(a, &self.near_null) else {
            return (Err(CgFailure::Indefinite), spent);
        };
        let (outcome, iterations) = multigrid::solve(
            a,
            &mut fresh,
            rhs,
            MULTIGRID_TOLERANCE,
            MULTIGRID_ITERATIONS,
            &mut self.vectors,
        );
        self.latest = Some(fresh);
        (outcome, spent + iterations)
    }
}

impl Cholesky {
    fn new(symbolic: SymbolicCholesky<usize>) -> Self {
        Self {
            symbolic,
            factor_values: Vec::new(),
            factored: false,
            reference_values: Vec::new(),
            has_reference: false,
            factorisations: 0,
            cg_failures: 0,
            shifted: Vec::new(),
            scratch: MemBuffer::new(StackReq::EMPTY),
            cg: Default::default(),
        }
    }

    /// Sizes the storage for a matrix of order n with nnz entries (the
    /// symbolic factorisation already that of its pattern).
    fn take_pattern(&mut self, n: usize, nnz: usize) {
        self.shifted.resize(nnz, 0.0);
        self.factor_values.resize(self.symbolic.len_val(), 0.0);
        (self.factored, self.has_reference) = (false, false);
        self.scratch = MemBuffer::new(
            self.symbolic
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                .or(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)),
        );
        for v in &mut self.cg {
            v.resize(n, 0.0);
        }
    }

    /// Factors `a`, with the diagonal scaled by `1 + shift`, into the
    /// storage of `target`; false at a non-positive pivot.
    fn factorize(&mut self, a: &Lower, target: Factor, shift: f64) -> bool {
        self.factorisations += 1;
        self.shifted.copy_from_slice(&a.values);
        if shift > 0.0 {
            for &d in &a.diagonal {
                self.shifted[d] *= 1.0 + shift;
            }
        }
        let pattern = SymbolicSparseColMatRef::new_checked(a.n, a.n, &a.col_ptr, None, &a.row_idx);
        let matrix = SparseColMatRef::new(pattern, &self.shifted);
        let out = match target {
            Factor::Latest => &mut self.factor_values,
            Factor::Reference => &mut self.reference_values,
        };
        self.symbolic
            .factorize_numeric_llt::<f64>(
                out,
                matrix,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.scratch),
                Default::default(),
            )
            .is_ok()
    }

    /// Applies the inverse of the factor `with` to `v` (of length n) in place.
    fn precondition(&mut self, n: usize, with: Factor, v: &mut [f64]) {
        let values = match with {
            Factor::Latest => &self.factor_values,
            Factor::Reference => &self.reference_values,
        };
        let llt = LltRef::new(&self.symbolic, values);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(v, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }

    /// CG preconditioned with a held factor (the latest if any, else the
    /// reference), unless such solves keep failing: whether it solved
    /// (x in `rhs`), and the iterations it took.
    fn solve_held(&mut self, a: &Lower, rhs: &mut [f64]) -> (bool, usize) {
        let held = if self.factored {
            Some(Factor::Latest)
        } else {
            self.has_reference.then_some(Factor::Reference)
        };
        if self.cg_failures >= CG_FAILURES {
            return (false, 0);
        }
        let Some(with) = held else {
            return (false, 0);
        };
        let (solved, iterations) = self.solve_preconditioned(a, with, rhs);
        if solved {
            self.cg_failures = 0;
        } else {
            self.cg_failures += 1;
        }
        (solved, iterations)
    }

    /// Preconditioned conjugate gradients for `A x = rhs` from `x = 0` with
    /// the factor `with`; on success writes x into `rhs`. Fails (leaving
    /// `rhs` as it was) without convergence within [`CG_ITERATIONS`] or when
    /// a search direction meets non-positive curvature. Returns whether it
    /// converged and the iterations done.
    fn solve_preconditioned(&mut self, a: &Lower, with: Factor, rhs: &mut [f64]) -> (bool, usize) {
        let n = a.n;
        let b_norm = dot(rhs, rhs).sqrt();
        if b_norm == 0.0 {
            // x = 0, which `rhs` already holds.
            return (true, 0);
        }
        let [mut x, mut r, mut z, mut p, mut q] = std::mem::take(&mut self.cg);
        x.fill(0.0);
        r.copy_from_slice(rhs);
        z.copy_from_slice(rhs);
        self.precondition(n, with, &mut z);
        p.copy_from_slice(&z);
        let mut rz = dot(&r, &z);
        let mut converged = false;
        let mut first_residual = 0.0;
        let mut iterations = 0;
        for k in 0..CG_ITERATIONS {
            a.multiply(&p, &mut q);
            let curvature = dot(&p, &q);
            if !(curvature > 0.0 && rz.is_finite()) {
                break;
            }
            iterations += 1;
            let alpha = rz / curvature;
            for i in 0..n {
                x[i] += alpha * p[i];
                r[i] -= alpha * q[i];
            }
            let residual = dot(&r, &r).sqrt() / b_norm;
            converged = residual <= CG_TOLERANCE;
            if converged {
                break;
            }
            // Give up early when the residual's geometric rate so far,
            // extrapolated over the iterations left, misses the tolerance
            // by more than CG_PREDICTION_MARGIN: a factorisation is then
            // due anyway, and the iterations left would be wasted.
            if k == 0 {
                first_residual = residual;
            } else {
                let rate = (residual / first_residual).powf(1.0 / k as f64);
                let predicted = residual * rate.powi((CG_ITERATIONS - 1 - k) as i32);
                if predicted > CG_PREDICTION_MARGIN * CG_TOLERANCE {
                    break;
                }
            }
            z.copy_from_slice(&r);
            self.precondition(n, with, &mut z);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        if converged {
            rhs.copy_from_slice(&x);
        }
        self.cg = [x, r, z, p, q];
        (converged, iterations)
    }
}

impl Lower {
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
}

/// The symbolic Cholesky factorisation of `pattern` with the ordering `ordering`.
fn symbolic_cholesky(
    pattern: &Pattern,
    ordering: SymmetricOrdering<'_, usize>,
) -> Result<SymbolicCholesky<usize>> {
    let n = pattern.col_ptr.len() - 1;
    let structure =
        SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
    factorize_symbolic_cholesky(structure, Side::Lower, ordering, Default::default()).map_err(|e| {
        PiolaError::InvalidInput(format!("sparse symbolic factorisation failed: {e:?}"))
    })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pattern of a tridiagonal matrix of order 60, and a right-hand side.
    fn tridiagonal_system() -> (SparseSpd, Vec<f64>) {
        let n = 60;
        let columns = (0..n).map(|j| (j..(j + 2).min(n)).collect()).collect();
        let b = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        (
            SparseSpd::new(Pattern::from_columns(columns), None).unwrap(),
            b,
        )
    }

    fn cholesky(m: &SparseSpd) -> &Cholesky {
        match &m.method {
            Method::Direct(c) => c,
            Method::Multigrid(_) => panic!("a direct solver"),
        }
    }

    /// The fill-reducing ordering of the direct solver.
    fn ordering(m: &SparseSpd) -> Vec<usize> {
        cholesky(m)
            .symbolic
            .perm()
            .map_or(Vec::new(), |p| p.arrays().0.to_vec())
    }

    /// `A^-1 b`, asserting that no diagonal shift was needed.
    fn solve_unshifted(m: &mut SparseSpd, b: &[f64]) -> Vec<f64> {
        let mut x = b.to_vec();
        assert_eq!(m.solve(&mut x).unwrap(), 0.0);
        x
    }

    /// Fills the tridiagonal SPD matrix: `diagonal` on the diagonal, `-1`
    /// beside it.
    fn fill(m: &mut SparseSpd, diagonal: impl Fn(usize) -> f64) {
        for j in 0..m.n {
            let d = m.diagonal(j);
            m.values_mut()[d] = diagonal(j);
            if j + 1 < m.n {
                m.values_mut()[d + 1] = -1.0;
            }
        }
    }

    fn residual(m: &mut SparseSpd, x: &[f64], b: &[f64]) -> f64 {
        let mut ax = vec![0.0; m.n];
        let Storage::Lower(lower) = &m.storage else {
            panic!("a direct solver's matrix");
        };
        lower.multiply(x, &mut ax);
        let r: f64 = ax.iter().zip(b).map(|(a, b)| (a - b).powi(2)).sum();
        r.sqrt() / dot(b, b).sqrt()
    }

    #[test]
    fn a_merged_pattern_is_the_union() {
        // Two columns of rows {j, j + 3, j + 5} in a matrix of order 9, plus
        // entries before, between, equal to and after the existing ones.
        let n = 9;
        let columns: Vec<Vec<usize>> = (0..n)
            .map(|j| [j, j + 3, j + 5].into_iter().filter(|&r| r < n).collect())
            .collect();
        let pattern = Pattern::from_columns(columns.clone());
        let extra = [(0, 1), (0, 3), (0, 4), (0, 8), (2, 6), (7, 8)];
        let mut union = columns;
        for &(c, r) in &extra {
            union[c].push(r);
        }
        assert_eq!(pattern.merged(&extra), Pattern::from_columns(union));
    }

    #[test]
    fn a_grown_pattern_keeps_the_ordering_and_solves_exactly() {
        let (mut m, b) = tridiagonal_system();
        let order = ordering(&m);
        // The tridiagonal matrix plus a coupling of the two ends, filled as
        // the SPD matrix 2.5 on the diagonal, -1 beside it and at the ends.
        let grown = Pattern::from_columns(
            (0..m.n)
                .map(|j| {
                    let mut rows: Vec<usize> = (j..(j + 2).min(m.n)).collect();
                    if j == 0 {
                        rows.push(m.n - 1);
                    }
                    rows
                })
                .collect(),
        );
        m.grow_pattern(grown.clone()).unwrap();
        let order_after = ordering(&m);
        assert_eq!(order_after, order);
        fill(&mut m, |_| 2.5);
        let corner = grown.find(m.n - 1, 0).unwrap();
        m.values_mut()[corner] = -1.0;
        let x = solve_unshifted(&mut m, &b);
        // Condition number below 10 (Gershgorin: eigenvalues in [0.5, 4.5]).
        assert!(residual(&mut m, &x, &b) < 1e-13);
    }

    #[test]
    fn a_kept_factor_preconditions_the_next_solves() {
        let (mut m, b) = tridiagonal_system();
        let solve = |m: &mut SparseSpd| solve_unshifted(m, &b);
        // First solve: a factorisation, exact to rounding (the matrix has
        // condition number below 10, so 1e-13 is ~100 ulps).
        fill(&mut m, |j| 2.5 + 0.01 * j as f64);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) < 1e-13);
        let factor = cholesky(&m).factor_values.clone();
        // A 0.1% change: CG with the old factor converges, no refactoring;
        // the residual meets CG's stopping tolerance.
        fill(&mut m, |j| (2.5 + 0.01 * j as f64) * 1.001);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) <= CG_TOLERANCE);
        assert_eq!(
            cholesky(&m).factor_values,
            factor,
            "the old factor was kept"
        );
        // A change CG cannot absorb in CG_ITERATIONS: refactored, exact again.
        fill(&mut m, |j| 2.0 + 3.0 * ((j * 7) % 5) as f64);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) < 1e-13);
        assert_ne!(
            cholesky(&m).factor_values,
            factor,
            "a new factor was computed"
        );
    }

    #[test]
    fn a_reference_factor_preconditions_solves_across_minimisations() {
        let (mut m, b) = tridiagonal_system();
        let solve = |m: &mut SparseSpd| solve_unshifted(m, &b);
        let reference = |j: usize| 2.5 + 0.01 * j as f64;
        fill(&mut m, reference);
        assert!(m.set_reference());
        assert_eq!(m.factorisations(), 1);
        // Two minimisations near the reference: CG with the reference
        // factor, no new factorisation, residual at CG's tolerance.
        for scale in [1.001, 0.999] {
            m.forget_factor();
            fill(&mut m, |j| reference(j) * scale);
            let x = solve(&mut m);
            assert!(residual(&mut m, &x, &b) <= CG_TOLERANCE);
            assert_eq!(m.factorisations(), 1, "scale {scale}");
        }
        // Far from it: factored anew (exact to rounding, as above), and
        // that latest factor, not the reference, serves the next solve of
        // the same minimisation.
        let far = |j: usize| 2.0 + 3.0 * ((j * 7) % 5) as f64;
        fill(&mut m, far);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) < 1e-13);
        assert_eq!(m.factorisations(), 2);
        fill(&mut m, |j| far(j) * 1.001);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) <= CG_TOLERANCE);
        assert_eq!(m.factorisations(), 2);
        // An indefinite matrix is no reference: the next minimisation factors.
        fill(&mut m, |j| if j == 30 { -1.0 } else { reference(j) });
        assert!(!m.set_reference());
        m.forget_factor();
        fill(&mut m, reference);
        let x = solve(&mut m);
        assert!(residual(&mut m, &x, &b) < 1e-13);
        assert_eq!(m.factorisations(), 4);
    }
}
