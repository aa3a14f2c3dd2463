//! Continuous collision detection: additive CCD (Li, Kaufman & Jiang 2021,
//! "Codimensional Incremental Potential Contact", section 5 and algorithm 1).
//!
//! Along the straight-line trajectory `x(t) = x0 + t (x1 - x0)` the distance
//! between two primitives changes at most as fast as `l`, the largest
//! displacement of a point of one side plus that of the other (after
//! removing their mean, which moves both alike). So from a state with gap
//! `g = d - xi` the pair stays apart for at least `g / l` of the step: CCD
//! advances by such safe fractions and stops once a fraction `s` of the
//! starting gap is used up. The time returned is conservative by
//! construction, and at it the gap is at least `(1 - s)` of the starting one.

use super::distance::PairKind;
use crate::dim::{Dim, Spatial, Vector};

/// The fraction of the starting gap a step may use up (IPC's 0.9).
pub const CONSERVATIVE_RESCALING: f64 = 0.9;

/// Iteration cap: a near miss with large motion advances in steps of at
/// least `(1 - s) g0 / l`; past this many steps CCD stops at the last safe time.
const MAX_ITERATIONS: usize = 100_000;

/// The largest `t` in `[0, t_max]` such that the pair moved from `x0`
/// towards `x1` by `t` keeps at least `(1 - s)` of its starting gap above
/// `min_distance` (all the way to `t`); `t_max` if it never comes closer
/// than that. A pair already within `min_distance` returns 0.
pub fn additive_ccd<const D: usize>(
    kind: PairKind,
    x0: &[Vector<D>; 4],
    x1: &[Vector<D>; 4],
    min_distance: f64,
    t_max: f64,
) -> f64
where
    Dim<D>: Spatial<D>,
{
    let n = kind.point_count(D);
    let split = kind.first_side();
    let mut dx = [Vector::<D>::zeros(); 4];
    let mut mean = Vector::<D>::zeros();
    for i in 0..n {
        dx[i] = x1[i] - x0[i];
        mean += dx[i];
    }
    mean /= n as f64;
    for d in dx.iter_mut().take(n) {
        *d -= mean;
    }
    let largest = |r: std::ops::Range<usize>| r.map(|i| dx[i].norm()).fold(0.0, f64::max);
    let l = largest(0..split) + largest(split..n);
    let gap = |x: &[Vector<D>; 4]| kind.distance_squared(x).sqrt() - min_distance;
    let g0 = gap(x0);
    if g0 <= 0.0 {
        return 0.0;
    }
    if l == 0.0 {
        return t_max;
    }
    let target = (1.0 - CONSERVATIVE_RESCALING) * g0;
    let mut x = *x0;
    let mut t = 0.0;
    // The first step uses s of the gap, so it alone can never go below the target.
    let mut step = CONSERVATIVE_RESCALING * g0 / l;
    for _ in 0..MAX_ITERATIONS {
        for i in 0..n {
            x[i] = x0[i] + dx[i] * (t + step) + mean * (t + step);
        }
        let g = gap(&x);
        if t > 0.0 && g < target {
            return t;
        }
        t += step;
        if t >= t_max {
            return t_max;
        }
        step = CONSERVATIVE_RESCALING * g / l;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_falling_onto_a_triangle_stops_before_it() {
        // A point 1 above the triangle moving 2 down: impact at t = 0.5.
        let tri = [
            Vector::<3>::new(-1.0, -1.0, 0.0),
            Vector::<3>::new(2.0, -1.0, 0.0),
            Vector::<3>::new(-1.0, 2.0, 0.0),
        ];
        let x0 = [Vector::<3>::new(0.1, 0.1, 1.0), tri[0], tri[1], tri[2]];
        let mut x1 = x0;
        x1[0].z = -1.0;
        let t = additive_ccd(PairKind::PointFace, &x0, &x1, 0.0, 1.0);
        // Conservative, and within the 1 - s = 10% of the gap it keeps.
        assert!((0.5 * CONSERVATIVE_RESCALING..0.5).contains(&t), "t = {t}");
        // Moving away or sideways within the plane's distance: the whole step.
        x1[0] = Vector::<3>::new(0.5, 0.3, 1.5);
        assert_eq!(additive_ccd(PairKind::PointFace, &x0, &x1, 0.0, 1.0), 1.0);
        // A common translation of both sides changes nothing.
        let shift = Vector::<3>::new(3.0, -2.0, 5.0);
        let x1 = x0.map(|p| p + shift);
        assert_eq!(additive_ccd(PairKind::PointFace, &x0, &x1, 0.0, 1.0), 1.0);
    }

    #[test]
    fn crossing_edges_stop_before_they_meet() {
        // Edge a along x at z = 1 moves down by 2; edge b along y at z = 0
        // moves up by 1: they meet at t = 1/3.
        let x0 = [
            Vector::<3>::new(-1.0, 0.0, 1.0),
            Vector::<3>::new(1.0, 0.0, 1.0),
            Vector::<3>::new(0.0, -1.0, 0.0),
            Vector::<3>::new(0.0, 1.0, 0.0),
        ];
        let x1 = [
            x0[0] - Vector::<3>::z() * 2.0,
            x0[1] - Vector::<3>::z() * 2.0,
            x0[2] + Vector::<3>::z(),
            x0[3] + Vector::<3>::z(),
        ];
        let t = additive_ccd(PairKind::EdgeEdge, &x0, &x1, 0.0, 1.0);
        assert!(
            (CONSERVATIVE_RESCALING / 3.0..1.0 / 3.0).contains(&t),
            "t = {t}"
        );
        // With a minimum separation of 0.3 they must stop at gap >= 0.3:
        // the gap 1 - 3t reaches 0.3 at t = 0.7 / 3.
        let t = additive_ccd(PairKind::EdgeEdge, &x0, &x1, 0.3, 1.0);
        assert!(
            (CONSERVATIVE_RESCALING * 0.7 / 3.0..0.7 / 3.0).contains(&t),
            "t = {t}"
        );
    }
}
