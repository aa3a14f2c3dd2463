//! IPC's smoothed, lagged Coulomb friction (Li et al. 2020, section 5):
//! a contact pressed by the normal force `lambda` (frozen at the lagged
//! state) resists the tangential displacement `u` of its closest points
//! over the step with the potential `mu lambda f0(|u|)`, where `f0` is
//! `|u|` smoothed below `eps = eps_v dt`: its derivative `f1` rises from 0
//! to 1 over `|u| < eps` (sticking within a creep of `eps_v`), then stays 1
//! (sliding, a force of exactly `mu lambda`).

use crate::dim::{Matrix, Vector};

/// `f0(y) = -y^3 / (3 eps^2) + y^2 / eps + eps / 3` below `eps`, `y` beyond.
pub fn f0(y: f64, eps: f64) -> f64 {
    if y >= eps {
        y
    } else {
        y * y * (1.0 / eps - y / (3.0 * eps * eps)) + eps / 3.0
    }
}

/// `f1 = f0' = 2 y / eps - y^2 / eps^2` below `eps`, 1 beyond.
pub fn f1(y: f64, eps: f64) -> f64 {
    if y >= eps {
        1.0
    } else {
        y * (2.0 / eps - y / (eps * eps))
    }
}

/// The friction potential `c f0(|u|)` of a tangential displacement `u`
/// (already projected onto the tangent plane by `projector`), `c = mu
/// lambda`, with its gradient and Hessian with respect to the displaced
/// point. The Hessian `c [(f1' y - f1) / y^3 u u^T + f1 / y P]` is positive
/// semi-definite as it stands: its eigenvalue along u is `c f1'` (>= 0) and
/// across it `c f1 / y`.
pub fn tangential<const D: usize>(
    u: &Vector<D>,
    projector: &Matrix<D>,
    c: f64,
    eps: f64,
) -> (f64, Vector<D>, Matrix<D>) {
    let y = u.norm();
    let value = c * f0(y, eps);
    if y >= eps {
        let gradient = u * (c / y);
        let hessian = (projector - u * u.transpose() / (y * y)) * (c / y);
        return (value, gradient, hessian);
    }
    // Below eps: f1 / y = 2 / eps - y / eps^2, (f1' y - f1) / y^3 = -1 / (eps^2 y).
    let f1_over_y = 2.0 / eps - y / (eps * eps);
    let mut hessian = projector * (c * f1_over_y);
    if y > 0.0 {
        hessian -= u * u.transpose() * (c / (eps * eps * y));
    }
    (value, u * (c * f1_over_y), hessian)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        // A tangent plane z = 0, displacements below and beyond eps.
        let p = Matrix::<3>::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        let (c, eps) = (2.5, 1e-3);
        for u0 in [
            Vector::<3>::new(3e-4, -2e-4, 0.0),
            Vector::<3>::new(2e-3, 1e-3, 0.0),
        ] {
            let (_, g, h) = tangential(&u0, &p, c, eps);
            let step = 1e-9;
            for i in 0..3 {
                let mut e = Vector::<3>::zeros();
                e[i] = step;
                let at = |x: Vector<3>| tangential(&(p * x), &p, c, eps);
                let (vp, gp, _) = at(u0 + e);
                let (vm, gm, _) = at(u0 - e);
                // Smooth functions of u at scale eps = 1e-3 with step 1e-9:
                // truncation ~1e-12 relative, rounding ~1e-16 / 1e-9.
                assert!(((vp - vm) / (2.0 * step) - g[i]).abs() < 1e-6 * c);
                let column = (gp - gm) / (2.0 * step);
                for k in 0..3 {
                    assert!(
                        (column[k] - h[(k, i)]).abs() < 1e-5 * c / eps,
                        "{u0:?} ({k},{i})"
                    );
                }
            }
            let eig = nalgebra::SymmetricEigen::new(h).eigenvalues;
            assert!(eig.iter().all(|&l| l >= -1e-12 * c / eps), "{eig:?}");
        }
        // f0 meets y at eps with slope 1 (C1), and f1 reaches 1 there:
        // 1e-9 below eps they differ by O((1e-9)^2) relative.
        let y = 1e-3 * (1.0 - 1e-9);
        assert!((f0(y, 1e-3) - y).abs() < 1e-18);
        assert!((f1(1e-3 * (1.0 - 1e-9), 1e-3) - 1.0).abs() < 1e-12);
    }
}
