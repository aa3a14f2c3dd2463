//! The IPC barrier (Li et al. 2020, eq. 6) and the edge–edge mollifier
//! (supplement, section 2), applied to squared distances as in IPC's
//! implementation: a pair at squared distance `d < dhat^2` contributes
//! `kappa b(d, dhat^2)`.

use super::distance::cross_squared;
use super::local::Local;
use crate::dim::Vector;

/// `b(d) = -(d - dhat)^2 ln(d / dhat)` for `0 < d < dhat`, zero beyond:
/// C2 at `dhat`, infinite at 0.
pub fn barrier(d: f64, dhat: f64) -> f64 {
    if d >= dhat {
        0.0
    } else if d <= 0.0 {
        f64::INFINITY
    } else {
        -(d - dhat) * (d - dhat) * (d / dhat).ln()
    }
}

/// `b'(d) = (dhat - d) (2 ln(d / dhat) - dhat / d + 1)`.
pub fn barrier_first_derivative(d: f64, dhat: f64) -> f64 {
    if d >= dhat {
        0.0
    } else {
        (dhat - d) * (2.0 * (d / dhat).ln() - dhat / d + 1.0)
    }
}

/// `b''(d) = (dhat / d + 2) dhat / d - 2 ln(d / dhat) - 3`.
pub fn barrier_second_derivative(d: f64, dhat: f64) -> f64 {
    if d >= dhat {
        0.0
    } else {
        let r = dhat / d;
        (r + 2.0) * r - 2.0 * (d / dhat).ln() - 3.0
    }
}

/// The mollifier threshold of an edge pair from its rest edges:
/// `eps_x = 1e-3 |a1 - a0|^2 |b1 - b0|^2`.
pub fn mollifier_threshold(rest_a_squared: f64, rest_b_squared: f64) -> f64 {
    1e-3 * rest_a_squared * rest_b_squared
}

/// `m(x) = (2 - x / eps) x / eps` below `eps`, 1 beyond, with its first
/// and second derivatives: multiplies the edge–edge barrier so that it
/// vanishes smoothly as the edges become parallel (`x = |u x v|^2 -> 0`).
pub fn mollifier(x: f64, eps: f64) -> (f64, f64, f64) {
    if x >= eps {
        (1.0, 0.0, 0.0)
    } else {
        let r = x / eps;
        ((2.0 - r) * r, (2.0 - 2.0 * r) / eps, -2.0 / (eps * eps))
    }
}

/// The mollifier of edges `x[0]x[1]` and `x[2]x[3]` as a function of
/// their points: `m(|u x v|^2)` with `u = x1 - x0`, `v = x3 - x2`.
pub fn edge_edge_mollifier(x: &[Vector<3>; 4], eps: f64) -> Local<3, 4> {
    let diffs = [(1, 0), (3, 2)];
    let e = cross_squared(&(x[1] - x[0]), &(x[3] - x[2])).lift::<4>(&diffs);
    let (m, dm, ddm) = mollifier(e.value, eps);
    e.compose(m, dm, ddm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_central_differences() {
        let dhat = 1e-3;
        for &d in &[1e-7f64, 3e-5, 2e-4, 7e-4, 9.9e-4] {
            // A step well inside (0, dhat) on both sides keeps the
            // truncation error small where b' vanishes (near dhat).
            let h = 1e-5 * d.min(dhat - d);
            let fd1 = (barrier(d + h, dhat) - barrier(d - h, dhat)) / (2.0 * h);
            let fd2 = (barrier_first_derivative(d + h, dhat)
                - barrier_first_derivative(d - h, dhat))
                / (2.0 * h);
            // Truncation ~(h / scale)^2 = 1e-10 relative, rounding ~1e-16 / 1e-5:
            // 1e-7 covers both.
            let b1 = barrier_first_derivative(d, dhat);
            let b2 = barrier_second_derivative(d, dhat);
            assert!((fd1 - b1).abs() <= 1e-7 * b1.abs(), "d {d}: {fd1} vs {b1}");
            assert!((fd2 - b2).abs() <= 1e-7 * b2.abs(), "d {d}: {fd2} vs {b2}");
        }
        // C2 at dhat: value and both derivatives vanish there.
        assert_eq!(barrier(dhat, dhat), 0.0);
        assert!(barrier_first_derivative(dhat * (1.0 - 1e-9), dhat).abs() < 1e-20);
        assert!(barrier_second_derivative(dhat * (1.0 - 1e-9), dhat).abs() < 1e-7);
        let eps = 0.3;
        for &x in &[0.01, 0.1, 0.29] {
            let h = 1e-6;
            let (m, dm, ddm) = mollifier(x, eps);
            let (mp, dmp, _) = mollifier(x + h, eps);
            let (mm, dmm, _) = mollifier(x - h, eps);
            // m is quadratic: central differences are exact up to rounding.
            assert!(((mp - mm) / (2.0 * h) - dm).abs() < 1e-8);
            assert!(((dmp - dmm) / (2.0 * h) - ddm).abs() < 1e-6);
            assert!(m > 0.0 && m < 1.0);
        }
        assert_eq!(mollifier(eps, eps), (1.0, 0.0, 0.0));
        assert!((mollifier(eps * (1.0 - 1e-12), eps).0 - 1.0).abs() < 1e-20);
    }
}
