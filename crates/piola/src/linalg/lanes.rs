//! Small matrices of [`LANES`] elements at once, for the explicit force loop.
//!
//! A [`MatrixLanes`] holds the same D x D matrix of `LANES` different
//! elements, component by component (`m.0[column][row][lane]`). Every
//! operation here is a loop over the lanes of one component, the same scalar
//! arithmetic in the same order as on one [`Matrix`], so the compiler turns
//! it into packed SIMD instructions and each lane's result is bitwise equal
//! to the scalar computation (IEEE operations are exact per lane, and Rust
//! never contracts `a * b + c` into a fused multiply-add on its own).

// Lane loops index several arrays with one lane index, the form the
// vectoriser recognises; iterator zips of three or four arrays only hide it.
#![allow(clippy::needless_range_loop)]

use crate::dim::Matrix;

/// Elements evaluated together: eight f64, two AVX registers (four SSE2
/// ones) per operation. Two independent vectors per operation matter more
/// than register pressure: the Neo-Hookean stress is one long dependency
/// chain (cofactor, J, a logarithm with a division, P) that one vector per
/// operation leaves the core waiting on. Measured on the standard beam
/// (paired runs): 4.26e7 tet-evals/s with 8 lanes against 4.14e7 with 4
/// (before the loop was staged), and with the staged loop 4.86e7 against
/// 3.99e7 with 16 (spills).
pub const LANES: usize = 8;

/// One scalar per lane.
pub type Lanes = [f64; LANES];

/// `LANES` D x D matrices stored component-major: `self.0[j][i][l]` is
/// entry (i, j) of the matrix in lane l.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatrixLanes<const D: usize>(pub [[Lanes; D]; D]);

impl<const D: usize> MatrixLanes<D> {
    pub const ZERO: Self = Self([[[0.0; LANES]; D]; D]);

    /// The identity in every lane.
    pub fn identity() -> Self {
        let mut m = Self::ZERO;
        for i in 0..D {
            m.0[i][i] = [1.0; LANES];
        }
        m
    }

    /// The matrix of lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Matrix<D> {
        Matrix::from_fn(|i, j| self.0[j][i][l])
    }

    /// Overwrites lane `l` with `m`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, m: &Matrix<D>) {
        for j in 0..D {
            for i in 0..D {
                self.0[j][i][l] = m[(i, j)];
            }
        }
    }

    /// `A B` lane by lane (the k = 0 product starts each sum, rather than
    /// a zero that `0 + x` would keep the compiler from dropping).
    #[inline(always)]
    pub fn mul(&self, b: &Self) -> Self {
        let mut c = Self::ZERO;
        for j in 0..D {
            for i in 0..D {
                for l in 0..LANES {
                    c.0[j][i][l] = self.0[0][i][l] * b.0[j][0][l];
                }
            }
            for k in 1..D {
                for i in 0..D {
                    for l in 0..LANES {
                        c.0[j][i][l] += self.0[k][i][l] * b.0[j][k][l];
                    }
                }
            }
        }
        c
    }

    /// `s_l (A B^T)` lane by lane (with `B = Dm^-1` and `s = -V` these are
    /// the node forces `G = P B`, `B = -V Dm^-T`, of Teran et al. 2003).
    #[inline(always)]
    pub fn mul_transpose_scaled(&self, b: &Self, s: &Lanes) -> Self {
        let mut c = Self::ZERO;
        for j in 0..D {
            for i in 0..D {
                for l in 0..LANES {
                    c.0[j][i][l] = self.0[0][i][l] * b.0[0][j][l];
                }
            }
            for k in 1..D {
                for i in 0..D {
                    for l in 0..LANES {
                        c.0[j][i][l] += self.0[k][i][l] * b.0[k][j][l];
                    }
                }
            }
            for i in 0..D {
                for l in 0..LANES {
                    c.0[j][i][l] *= s[l];
                }
            }
        }
        c
    }

    /// `a A + s_l B` in every lane.
    #[inline(always)]
    pub fn scaled_sum(a: f64, m: &Self, s: &Lanes, n: &Self) -> Self {
        let mut c = Self::ZERO;
        for j in 0..D {
            for i in 0..D {
                for l in 0..LANES {
                    c.0[j][i][l] = a * m.0[j][i][l] + n.0[j][i][l] * s[l];
                }
            }
        }
        c
    }
}

/// `sum_i a_i b_i` over the lanes of two columns.
#[inline(always)]
pub fn dot_lanes<const D: usize>(a: &[Lanes; D], b: &[Lanes; D]) -> Lanes {
    let mut s = [0.0; LANES];
    for i in 0..D {
        for l in 0..LANES {
            s[l] += a[i][l] * b[i][l];
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(seed: usize) -> MatrixLanes<3> {
        let mut m = MatrixLanes::<3>::ZERO;
        for l in 0..LANES {
            m.set_lane(
                l,
                &Matrix::<3>::from_fn(|i, j| ((seed + 7 * l + 3 * i + j) as f64 * 0.37).sin()),
            );
        }
        m
    }

    #[test]
    fn lane_product_equals_the_matrix_product() {
        let (a, b) = (sample(1), sample(2));
        let ab = a.mul(&b);
        for l in 0..LANES {
            // Entries are O(1) sums of three products: a few ulps of 1.
            assert!((ab.lane(l) - a.lane(l) * b.lane(l)).amax() < 1e-15);
        }
    }

    #[test]
    fn scaled_transposed_product_equals_the_matrix_product() {
        let (a, b) = (sample(3), sample(4));
        let s: Lanes = std::array::from_fn(|l| [0.5, -2.0, 3.0, -0.25][l % 4]);
        let c = a.mul_transpose_scaled(&b, &s);
        for l in 0..LANES {
            let expected = a.lane(l) * b.lane(l).transpose() * s[l];
            // Entries up to 3 * 3 = 9 in size: a few ulps of 9.
            assert!((c.lane(l) - expected).amax() < 1e-14);
        }
    }
}
