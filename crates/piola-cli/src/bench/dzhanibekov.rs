//! `piola bench dzhanibekov --json`: torque-free tumbling about the
//! intermediate axis (principal inertia (1, 2, 3) kg m^2, body angular
//! velocity (0.01, 5, 0) rad/s, dt = 1e-3 s, 60 s). The case itself is
//! `piola::rigid::tumbling`; this file only formats its report.

use piola::rigid::tumbling;

/// Duration of the benchmark run (s).
const DURATION: f64 = 60.0;
/// Time step (s).
const DT: f64 = 1e-3;

/// Run the case and return one JSON line.
pub fn run() -> String {
    match tumbling(DURATION, DT) {
        Ok(r) => format!(
            "{{\"bench\":\"dzhanibekov\",\"duration\":{DURATION},\"dt\":{DT},\"flip_interval_mean\":{},\"flip_count\":{},\"energy_drift_rel\":{:e},\"momentum_drift_rel\":{:e}}}",
            json_number(r.flip_interval_mean),
            r.flip_count,
            r.energy_drift_rel,
            r.momentum_drift_rel
        ),
        Err(e) => format!(
            "{{\"bench\":\"dzhanibekov\",\"error\":\"{}\"}}",
            e.to_string().replace('\\', "\\\\").replace('"', "\\\"")
        ),
    }
}

/// JSON has no NaN: a run with fewer than two flips has no mean interval.
fn json_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "null".to_string()
    }
}
