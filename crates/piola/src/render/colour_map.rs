//! The perceptual colour map used for stress: viridis (van der Walt and
//! Smith, matplotlib's default), as eleven evenly spaced samples with
//! linear interpolation between them.

/// Viridis at t = 0, 0.1, ..., 1 (sRGB, 8 bits per channel).
pub const VIRIDIS: [[u8; 3]; 11] = [
    [68, 1, 84],
    [72, 36, 117],
    [65, 68, 135],
    [53, 95, 141],
    [42, 120, 142],
    [33, 145, 140],
    [34, 168, 132],
    [68, 191, 112],
    [122, 209, 81],
    [189, 223, 38],
    [253, 231, 37],
];

/// The colour of `t` in [0, 1] (clamped; NaN maps to the low end), with
/// channels in [0, 1].
pub fn viridis(t: f64) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let scaled = t * (VIRIDIS.len() - 1) as f64;
    let low = (scaled.floor() as usize).min(VIRIDIS.len() - 2);
    let s = (scaled - low as f64) as f32;
    let (a, b) = (VIRIDIS[low], VIRIDIS[low + 1]);
    [0, 1, 2].map(|c| ((1.0 - s) * a[c] as f32 + s * b[c] as f32) / 255.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn to_bytes(c: [f32; 3]) -> [u8; 3] {
        c.map(|x| (x * 255.0).round() as u8)
    }

    #[test]
    fn endpoints_are_the_table_endpoints() {
        assert_eq!(to_bytes(viridis(0.0)), VIRIDIS[0]);
        assert_eq!(to_bytes(viridis(1.0)), VIRIDIS[VIRIDIS.len() - 1]);
        assert_eq!(to_bytes(viridis(-3.0)), VIRIDIS[0]);
        assert_eq!(to_bytes(viridis(7.0)), VIRIDIS[VIRIDIS.len() - 1]);
        assert_eq!(to_bytes(viridis(f64::NAN)), VIRIDIS[0]);
    }

    #[test]
    fn samples_hit_the_table_and_lightness_increases() {
        for (i, entry) in VIRIDIS.iter().enumerate() {
            assert_eq!(to_bytes(viridis(i as f64 / 10.0)), *entry);
        }
        let luma = |c: [f32; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        let mut previous = luma(viridis(0.0));
        for k in 1..=100 {
            let l = luma(viridis(k as f64 / 100.0));
            assert!(
                l > previous,
                "lightness not increasing at t = {}",
                k as f64 / 100.0
            );
            previous = l;
        }
    }
}
