//! `piola bench dzhanibekov --json`: torque-free tumbling about the
//! intermediate axis (principal inertia (1, 2, 3) kg m^2, body angular
//! velocity (0.01, 5, 0) rad/s, dt = 1e-3 s, 60 s). The case itself is
//! `piola::rigid::tumbling`; this file only formats its report.

use piola::rigid::tumbling;

use super::JsonLine;

/// Duration of the benchmark run (s).
const DURATION: f64 = 60.0;
/// Time step (s).
const DT: f64 = 1e-3;

pub fn run() -> Result<JsonLine, String> {
    let r = tumbling(DURATION, DT).map_err(|e| e.to_string())?;
    Ok(JsonLine::default()
        .text("bench", "dzhanibekov")
        .number("duration", DURATION)
        .number("dt", DT)
        .number("flip_interval_mean", r.flip_interval_mean)
        .integer("flip_count", r.flip_count as i64)
        .number("energy_drift_rel", r.energy_drift_rel)
        .number("momentum_drift_rel", r.momentum_drift_rel))
}
