//! Smoothed aggregation (Vaněk, Mandel & Brezina 1996): the aggregates of
//! a level's blocks, the tentative prolongator from the near-null space,
//! and its smoothing by damped Jacobi.

use rayon::prelude::*;

use super::csr::Csr;

/// A column of an aggregate's near-null space whose part orthogonal to the
/// earlier ones is below this fraction of its norm adds no coarse DOF.
const RANK_TOLERANCE: f64 = 1e-10;

/// Aggregates of the blocks (`blocks[b]..blocks[b + 1]`: block b's DOFs)
/// over the graph of `a`'s couplings at least `strength` strong (Vaněk et al.'s three
/// passes, over the blocks in order): a block whose neighbours are all
/// free founds an aggregate with them; a block left joins the aggregate
/// it is most strongly coupled to (Frobenius norm of the coupling); any
/// block still left founds one with its free neighbours. Returns each
/// block's aggregate.
pub(super) fn aggregate(a: &Csr, blocks: &[usize], strength: f64) -> Vec<u32> {
    let nb = blocks.len() - 1;
    let mut block_of = vec![0u32; a.rows];
    for b in 0..nb {
        block_of[blocks[b]..blocks[b + 1]].fill(b as u32);
    }
    // |A_bb|_F per block.
    let diagonal: Vec<f64> = (0..nb)
        .into_par_iter()
        .map(|b| {
            let range = blocks[b]..blocks[b + 1];
            let squares: f64 = range
                .clone()
                .flat_map(|i| {
                    let (cols, vals) = a.row(i);
                    cols.iter()
                        .zip(vals)
                        .filter(|(&j, _)| range.contains(&(j as usize)))
                        .map(|(_, v)| v * v)
                })
                .sum();
            squares.sqrt()
        })
        .collect();
    // The block graph: neighbours of each block with coupling strength.
    let graph: Vec<Vec<(u32, f64)>> = (0..nb)
        .into_par_iter()
        .map_init(
            || vec![usize::MAX; nb],
            |slot, b| {
                let mut neighbours: Vec<(u32, f64)> = Vec::new();
                for i in blocks[b]..blocks[b + 1] {
                    let (cols, vals) = a.row(i);
                    for (&j, &v) in cols.iter().zip(vals) {
                        let c = block_of[j as usize];
                        if c as usize == b || v == 0.0 {
                            continue;
                        }
                        let s = slot[c as usize];
                        if s < neighbours.len() && neighbours[s].0 == c {
                            neighbours[s].1 += v * v;
                        } else {
                            slot[c as usize] = neighbours.len();
                            neighbours.push((c, v * v));
                        }
                    }
                }
                // Strong couplings: |A_bc|_F >= strength sqrt(|A_bb|_F |A_cc|_F).
                neighbours.retain(|&(c, squares)| {
                    squares >= strength * strength * diagonal[b] * diagonal[c as usize]
                });
                neighbours.sort_unstable_by_key(|n| n.0);
                neighbours
            },
        )
        .collect();
    const FREE: u32 = u32::MAX;
    let mut aggregate_of = vec![FREE; nb];
    let mut count = 0u32;
    for b in 0..nb {
        if aggregate_of[b] == FREE
            && graph[b]
                .iter()
                .all(|&(c, _)| aggregate_of[c as usize] == FREE)
        {
            aggregate_of[b] = count;
            for &(c, _) in &graph[b] {
                aggregate_of[c as usize] = count;
            }
            count += 1;
        }
    }
    let first_pass = aggregate_of.clone();
    for b in 0..nb {
        if aggregate_of[b] == FREE {
            let strongest = graph[b]
                .iter()
                .filter(|&&(c, _)| first_pass[c as usize] != FREE)
                .fold(None, |best: Option<(u32, f64)>, &(c, s)| match best {
                    Some((_, t)) if t >= s => best,
                    _ => Some((c, s)),
                });
            if let Some((c, _)) = strongest {
                aggregate_of[b] = first_pass[c as usize];
            }
        }
    }
    for b in 0..nb {
        if aggregate_of[b] == FREE {
            aggregate_of[b] = count;
            for &(c, _) in &graph[b] {
                if aggregate_of[c as usize] == FREE {
                    aggregate_of[c as usize] = count;
                }
            }
            count += 1;
        }
    }
    aggregate_of
}

/// The tentative prolongator of `aggregates` (each block's aggregate) for
/// the near-null space `modes` (m per DOF), with the next level's blocks
/// (an aggregate's coarse DOFs) and near-null space: per aggregate, its
/// DOFs' rows of B orthonormalised by modified Gram–Schmidt (twice, for
/// orthogonality to rounding), dropping columns dependent on the earlier
/// ones; T holds Q, the coarse near-null space is `R = Q^T B`.
pub(super) fn tentative_prolongator(
    blocks: &[usize],
    aggregates: &[u32],
    modes: &[f64],
    m: usize,
) -> (Csr, Vec<usize>, Vec<f64>) {
    let count = aggregates
        .iter()
        .map(|&a| a as usize + 1)
        .max()
        .unwrap_or(0);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (b, &a) in aggregates.iter().enumerate() {
        members[a as usize].extend(blocks[b]..blocks[b + 1]);
    }
    // Per aggregate: its orthonormal columns (DOF-major, k per DOF) and R.
    let bases: Vec<(usize, Vec<f64>, Vec<f64>)> = members
        .par_iter()
        .map(|dofs| {
            let rows = dofs.len();
            let column =
                |c: usize| -> Vec<f64> { dofs.iter().map(|&i| modes[i * m + c]).collect() };
            let mut q: Vec<Vec<f64>> = Vec::with_capacity(m);
            for c in 0..m {
                let mut v = column(c);
                let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                for _ in 0..2 {
                    for u in &q {
                        let p: f64 = u.iter().zip(&v).map(|(a, b)| a * b).sum();
                        for (x, y) in v.iter_mut().zip(u) {
                            *x -= p * y;
                        }
                    }
                }
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                if norm > RANK_TOLERANCE * norm0 && norm > 0.0 {
                    v.iter_mut().for_each(|x| *x /= norm);
                    q.push(v);
                }
            }
            let k = q.len();
            let mut r = vec![0.0; k * m];
            for (qi, u) in q.iter().enumerate() {
                for c in 0..m {
                    r[qi * m + c] = (0..rows).map(|row| u[row] * modes[dofs[row] * m + c]).sum();
                }
            }
            let mut t = vec![0.0; rows * k];
            for (qi, u) in q.iter().enumerate() {
                for row in 0..rows {
                    t[row * k + qi] = u[row];
                }
            }
            (k, t, r)
        })
        .collect();
    let mut coarse_blocks = vec![0usize];
    for (k, _, _) in &bases {
        coarse_blocks.push(coarse_blocks.last().unwrap() + k);
    }
    let fine = *blocks.last().unwrap();
    // Each fine DOF's row: its aggregate's k columns.
    let mut position = vec![(0u32, 0u32); fine];
    for (a, dofs) in members.iter().enumerate() {
        for (row, &i) in dofs.iter().enumerate() {
            position[i] = (a as u32, row as u32);
        }
    }
    let mut t = Csr {
        rows: fine,
        cols: *coarse_blocks.last().unwrap(),
        row_ptr: vec![0],
        col: Vec::new(),
        val: Vec::new(),
    };
    for &(a, row) in &position {
        let (k, values, _) = &bases[a as usize];
        let start = coarse_blocks[a as usize];
        t.col.extend((start..start + k).map(|c| c as u32));
        t.val
            .extend_from_slice(&values[row as usize * k..(row as usize + 1) * k]);
        t.row_ptr.push(t.col.len());
    }
    let coarse_modes = bases.into_iter().flat_map(|(_, _, r)| r).collect();
    (t, coarse_blocks, coarse_modes)
}

/// `P = T - omega D^-1 A T` with `omega = 4 / (3 lambda_max)`: one
/// damped-Jacobi smoothing of the tentative prolongator.
pub(super) fn smooth(a: &Csr, tentative: &Csr, inverse_diagonal: &[f64], lambda_max: f64) -> Csr {
    let omega = 4.0 / (3.0 * lambda_max);
    let mut p = a.product(tentative);
    for (i, &d) in inverse_diagonal.iter().enumerate() {
        let range = p.row_ptr[i]..p.row_ptr[i + 1];
        for v in &mut p.val[range.clone()] {
            *v *= -omega * d;
        }
        // T's row i is within the pattern of (A T)'s row i (A has its
        // diagonal), both sorted.
        let (t_cols, t_vals) = tentative.row(i);
        let cols = &p.col[range.clone()];
        for (&j, &tv) in t_cols.iter().zip(t_vals) {
            let k = cols.binary_search(&j).expect("T's entry in A T's pattern");
            p.val[range.start + k] += tv;
        }
    }
    p
}
