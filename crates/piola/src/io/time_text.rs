//! Times as people read them.

/// `t` rounded to one more decimal than `resolution` (the frame period)
/// needs, trailing zeros dropped: the sum of a run's steps (3.9999999999996954)
/// reads as the frame time it stands for (4).
pub fn time_text(t: f64, resolution: f64) -> String {
    let decimals = if resolution > 0.0 && resolution.is_finite() {
        (1.0 - resolution.log10().floor()).clamp(0.0, 15.0) as usize
    } else {
        15
    };
    let text = format!("{t:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    match text {
        "-0" => "0".to_string(),
        text => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::time_text;

    #[test]
    fn times_read_at_the_frame_precision() {
        assert_eq!(time_text(3.9999999999996954, 0.05), "4");
        assert_eq!(time_text(1.0333333333333, 1.0 / 30.0), "1.033");
        assert_eq!(time_text(2.5000000000001, 0.05), "2.5");
        assert_eq!(time_text(0.012345678, 1e-3), "0.0123");
        assert_eq!(time_text(-1e-17, 0.05), "0");
        assert_eq!(time_text(120.0, 1.0), "120");
    }
}
