//! Natural logarithm written without branches, so the explicit force loop
//! can take the `ln J` of several elements in one SIMD register.
//!
//! The library `ln` is an opaque call that cannot be vectorised, and on the
//! standard beam it cost about 40% of the Neo-Hookean force pass. This one
//! is the textbook reduction: `x = 2^e m` with `m` in `[sqrt(1/2), sqrt(2))`,
//! then `ln m = 2 atanh(s)` with `s = (m - 1) / (m + 1)`, `|s| < 0.172`,
//! summed as a truncated Taylor series in `z = s^2 < 0.0295`: after the
//! eleven terms `2s (1 + z/3 + ... + z^10/21)` the rest is below
//! `z^11 / 23 < 1e-18` of the result, a hundredth of an ulp. Every step is a select, an integer bit operation or an IEEE
//! operation, so the lanes of a [`Lanes`] vectorise and each lane equals the
//! scalar [`ln_normal`] bit for bit.

use super::lanes::{Lanes, LANES};

const MANTISSA: u64 = (1 << 52) - 1;
const EXPONENT_ONE: u64 = 0x3ff << 52;
/// `2^52 + 1023` as the bits of a float: OR-ing a 11-bit biased exponent into
/// its low mantissa bits and subtracting the float gives the unbiased
/// exponent, with no integer-to-float conversion (none is packed in SSE2).
const EXPONENT_MAGIC: u64 = 0x4330 << 48;
const EXPONENT_OFFSET: f64 = 4_503_599_627_370_496.0 + 1023.0;

/// `ln x` for positive, normal, finite `x` (any other input gives an
/// unspecified value: callers check the range), within 2 units in the last
/// place of the correctly rounded result.
#[inline(always)]
pub fn ln_normal(x: f64) -> f64 {
    let bits = x.to_bits();
    let exponent = f64::from_bits(EXPONENT_MAGIC | (bits >> 52)) - EXPONENT_OFFSET;
    // m in [1, 2); above sqrt 2 halve it, so m - 1 is small on both sides of 1.
    let m = f64::from_bits((bits & MANTISSA) | EXPONENT_ONE);
    let high = m > std::f64::consts::SQRT_2;
    let m = if high { 0.5 * m } else { m };
    let exponent = if high { exponent + 1.0 } else { exponent };
    // f = m - 1 is exact (Sterbenz); 2s = f - s f since s (2 + f) = f.
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    // t = 2 (z/3 + z^2/5 + ... + z^10/21), so ln m = 2s + s t = f - s (f - t).
    // Estrin's scheme: pairs, then pairs of pairs in z^2, z^4, z^8, four
    // dependent steps where Horner's rule takes nine.
    let c = |k: usize| 2.0 / (2 * k + 3) as f64;
    let (z2, z4) = (z * z, (z * z) * (z * z));
    let pair = |k: usize| c(k) + c(k + 1) * z;
    let quad = |k: usize| pair(k) + pair(k + 2) * z2;
    let series = (quad(0) + quad(4) * z4) + pair(8) * (z4 * z4);
    let t = series * z;
    exponent * std::f64::consts::LN_2 + (f - s * (f - t))
}

/// [`ln_normal`] of every lane.
#[inline(always)]
pub fn ln_normal_lanes(x: &Lanes) -> Lanes {
    let mut out = [0.0; LANES];
    for l in 0..LANES {
        out[l] = ln_normal(x[l]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between `ln_normal(x)` and the library's `ln`
    /// (itself within one ulp of the exact value).
    fn ulps(x: f64) -> f64 {
        let exact = x.ln();
        if exact == 0.0 {
            return ln_normal(x).abs() / f64::MIN_POSITIVE;
        }
        let ulp = f64::from_bits(exact.abs().to_bits() + 1) - exact.abs();
        (ln_normal(x) - exact).abs() / ulp
    }

    #[test]
    fn matches_the_library_logarithm_to_two_ulps() {
        // Volume ratios an element can have, densely around J = 1 where
        // ln J is small and relative accuracy is hardest, then the whole
        // normal range.
        let mut worst: f64 = 0.0;
        for i in 0..200_000 {
            let u = i as f64 / 200_000.0;
            for x in [
                0.2 + 9.8 * u,
                1.0 + (u - 0.5) * 1e-3,
                (1.0 - 1e-9) + 2e-9 * u,
                f64::MIN_POSITIVE * 2f64.powf(2000.0 * u),
            ] {
                worst = worst.max(ulps(x));
            }
        }
        assert!(worst <= 2.0, "worst error {worst} ulps");
        assert_eq!(ln_normal(1.0), 0.0);
    }

    #[test]
    fn lanes_equal_the_scalar_function_bitwise() {
        let samples = [0.25, 1.0 - 1e-12, 3.0, 1e200, 0.5, 1.0, 1.0 + 1e-15, 7e-300];
        let x: Lanes = std::array::from_fn(|l| samples[l % samples.len()]);
        let lanes = ln_normal_lanes(&x);
        for l in 0..LANES {
            assert_eq!(lanes[l].to_bits(), ln_normal(x[l]).to_bits());
        }
    }
}
