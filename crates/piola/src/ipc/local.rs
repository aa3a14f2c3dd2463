//! A scalar function of a few points with its gradient and Hessian, by
//! D x D blocks. The closed forms of `distance.rs` are written over the
//! difference vectors they depend on (`w = p - t0`, `u = t1 - t0`, ...) and
//! lifted to the points of a primitive pair by the chain rule, `lift`.

use crate::dim::{Matrix, Vector};

/// `value = f(x_0 .. x_{N-1})`, `gradient[a] = df/dx_a`,
/// `hessian[a][b] = d2f / dx_a dx_b` (a D x D block).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Local<const D: usize, const N: usize> {
    pub value: f64,
    pub gradient: [Vector<D>; N],
    pub hessian: [[Matrix<D>; N]; N],
}

impl<const D: usize, const N: usize> Local<D, N> {
    pub fn zero() -> Self {
        Self {
            value: 0.0,
            gradient: [Vector::<D>::zeros(); N],
            hessian: [[Matrix::<D>::zeros(); N]; N],
        }
    }

    /// The same function of `M >= N` points, where variable `k` is the
    /// difference `x[diffs[k].0] - x[diffs[k].1]` of two of them.
    pub fn lift<const M: usize>(&self, diffs: &[(usize, usize); N]) -> Local<D, M> {
        let mut out = Local::<D, M>::zero();
        out.value = self.value;
        for (k, &(p, q)) in diffs.iter().enumerate() {
            out.gradient[p] += self.gradient[k];
            out.gradient[q] -= self.gradient[k];
            for (l, &(r, s)) in diffs.iter().enumerate() {
                let h = self.hessian[k][l];
                out.hessian[p][r] += h;
                out.hessian[p][s] -= h;
                out.hessian[q][r] -= h;
                out.hessian[q][s] += h;
            }
        }
        out
    }

    /// `g(f)` for a scalar function g with `g(f)`, `g'(f)`, `g''(f)` given:
    /// `grad = g' grad f`, `H = g'' grad f grad f^T + g' H_f`.
    pub fn compose(&self, g: f64, dg: f64, ddg: f64) -> Self {
        let mut out = Self::zero();
        out.value = g;
        for a in 0..N {
            out.gradient[a] = self.gradient[a] * dg;
            for b in 0..N {
                out.hessian[a][b] =
                    self.gradient[a] * self.gradient[b].transpose() * ddg + self.hessian[a][b] * dg;
            }
        }
        out
    }

    /// The product `self * other` of two functions of the same points.
    pub fn product(&self, other: &Self) -> Self {
        let (f, g) = (self.value, other.value);
        let mut out = Self::zero();
        out.value = f * g;
        for a in 0..N {
            out.gradient[a] = self.gradient[a] * g + other.gradient[a] * f;
            for b in 0..N {
                out.hessian[a][b] = self.hessian[a][b] * g
                    + other.hessian[a][b] * f
                    + self.gradient[a] * other.gradient[b].transpose()
                    + other.gradient[a] * self.gradient[b].transpose();
            }
        }
        out
    }

    /// The function times a constant.
    pub fn scaled(&self, c: f64) -> Self {
        let mut out = *self;
        out.value *= c;
        for a in 0..N {
            out.gradient[a] *= c;
            for b in 0..N {
                out.hessian[a][b] *= c;
            }
        }
        out
    }
}
