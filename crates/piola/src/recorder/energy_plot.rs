//! `energy.svg`: kinetic, elastic, active (muscle, drawn only where it is
//! not 0) and gravitational energy and their sum over time, read back from
//! `stats.csv`, as a small hand-written SVG.
//! Gravitational energy and the total are drawn relative to frame 0 (their
//! absolute level depends only on where the origin is).

use std::fmt::Write as _;
use std::path::Path;

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 400.0;
/// Plot area margins: left (tick labels), right, top, bottom (time labels).
const MARGIN: [f64; 4] = [90.0, 170.0, 20.0, 40.0];
/// About this many intervals between ticks on each axis.
const TICKS: f64 = 5.0;

/// One curve: legend label, colour, values per frame.
struct Series {
    label: &'static str,
    colour: &'static str,
    values: Vec<f64>,
}

/// Reads `dir/stats.csv` and writes `dir/energy.svg`.
pub fn write(dir: &Path) -> Result<(), String> {
    let stats = dir.join("stats.csv");
    let text = std::fs::read_to_string(&stats).map_err(|e| format!("{}: {e}", stats.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", stats.display()))
    };
    let columns = [
        column("time")?,
        column("kinetic_energy")?,
        column("elastic_energy")?,
        column("active_energy")?,
        column("gravitational_energy")?,
    ];
    let mut rows: Vec<[f64; 5]> = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let mut row = [0.0; 5];
        for (slot, &c) in row.iter_mut().zip(&columns) {
            *slot = cells
                .get(c)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| format!("{}: row {} is malformed", stats.display(), i + 1))?;
        }
        rows.push(row);
    }
    let svg = plot(&rows);
    let out = dir.join("energy.svg");
    std::fs::write(&out, svg).map_err(|e| format!("{}: {e}", out.display()))
}

/// Rows of time, kinetic, elastic, active and gravitational energy.
fn plot(rows: &[[f64; 5]]) -> String {
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let total = |r: &[f64; 5]| r[1] + r[2] + r[3] + r[4];
    let (g0, e0) = rows.first().map_or((0.0, 0.0), |r| (r[4], total(r)));
    let mut series = vec![
        Series {
            label: "kinetic",
            colour: "#d62728",
            values: rows.iter().map(|r| r[1]).collect(),
        },
        Series {
            label: "elastic",
            colour: "#1f77b4",
            values: rows.iter().map(|r| r[2]).collect(),
        },
        Series {
            label: "gravitational − E(0)",
            colour: "#2ca02c",
            values: rows.iter().map(|r| r[4] - g0).collect(),
        },
        Series {
            label: "total − E(0)",
            colour: "#000000",
            values: rows.iter().map(|r| total(r) - e0).collect(),
        },
    ];
    if rows.iter().any(|r| r[3] != 0.0) {
        series.insert(
            2,
            Series {
                label: "active (muscle)",
                colour: "#9467bd",
                values: rows.iter().map(|r| r[3]).collect(),
            },
        );
    }
    let finite = |v: &&f64| v.is_finite();
    let all = || series.iter().flat_map(|s| s.values.iter()).filter(finite);
    let (mut lo, mut hi) = (
        all().copied().fold(0.0, f64::min),
        all().copied().fold(0.0, f64::max),
    );
    if hi - lo <= 0.0 {
        (lo, hi) = (lo - 1.0, hi + 1.0);
    }
    let (t0, mut t1) = (
        times.first().copied().unwrap_or(0.0),
        times.last().copied().unwrap_or(1.0),
    );
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let energy_ticks = Ticks::spanning(lo, hi);
    (lo, hi) = (energy_ticks.first(), energy_ticks.last());
    let time_ticks = Ticks::spanning(t0, t1);
    let (t0, t1) = (time_ticks.first(), time_ticks.last());
    let [left, right, top, bottom] = MARGIN;
    let (w, h) = (WIDTH - left - right, HEIGHT - top - bottom);
    let x = |t: f64| left + (t - t0) / (t1 - t0) * w;
    let y = |v: f64| top + (hi - v) / (hi - lo) * h;

    let mut svg = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for v in energy_ticks.values() {
        let _ = writeln!(
            svg,
            r##"<line x1="{left}" y1="{yv:.1}" x2="{xr:.1}" y2="{yv:.1}" stroke="#ddd"/><text x="{xl:.1}" y="{ty:.1}" text-anchor="end">{label}</text>"##,
            yv = y(v),
            xr = left + w,
            xl = left - 6.0,
            ty = y(v) + 4.0,
            label = energy_ticks.label(v),
        );
    }
    for t in time_ticks.values() {
        let _ = writeln!(
            svg,
            r#"<text x="{xt:.1}" y="{yb:.1}" text-anchor="middle">{label}</text>"#,
            xt = x(t),
            yb = top + h + 18.0,
            label = time_ticks.label(t),
        );
    }
    let _ = writeln!(
        svg,
        r#"<rect x="{left}" y="{top}" width="{w}" height="{h}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        svg,
        r#"<text x="{xm:.1}" y="{yb:.1}" text-anchor="middle">time (s)</text><text x="14" y="{ym:.1}" transform="rotate(-90 14 {ym:.1})" text-anchor="middle">energy (J)</text>"#,
        xm = left + w / 2.0,
        yb = HEIGHT - 4.0,
        ym = top + h / 2.0,
    );
    for (i, s) in series.iter().enumerate() {
        let points: Vec<String> = times
            .iter()
            .zip(&s.values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&t, &v)| format!("{:.2},{:.2}", x(t), y(v)))
            .collect();
        let _ = writeln!(
            svg,
            r#"<polyline fill="none" stroke="{}" stroke-width="1.5" points="{}"/>"#,
            s.colour,
            points.join(" ")
        );
        let ly = top + 14.0 + 20.0 * i as f64;
        let lx = left + w + 12.0;
        let _ = writeln!(
            svg,
            r#"<line x1="{lx}" y1="{ly}" x2="{lx2}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{tx}" y="{ty}">{label}</text>"#,
            lx2 = lx + 20.0,
            c = s.colour,
            tx = lx + 26.0,
            ty = ly + 4.0,
            label = s.label,
        );
    }
    svg.push_str("</svg>\n");
    svg
}

/// Ticks at the multiples of a round step (1, 2 or 5 times a power of
/// ten) from the last one at or below the data to the first at or above it.
struct Ticks {
    step: f64,
    first: i64,
    last: i64,
}

impl Ticks {
    fn spanning(lo: f64, hi: f64) -> Self {
        let rough = (hi - lo) / TICKS;
        let e = rough.log10().floor() as i32;
        let step = [(1.0, e), (2.0, e), (5.0, e), (1.0, e + 1)]
            .into_iter()
            .map(|(m, e)| m * pow10(e))
            .find(|&s| s >= rough)
            .unwrap_or(pow10(e + 1));
        Self {
            step,
            first: (lo / step).floor() as i64,
            last: (hi / step).ceil() as i64,
        }
    }

    fn first(&self) -> f64 {
        self.first as f64 * self.step
    }

    fn last(&self) -> f64 {
        self.last as f64 * self.step
    }

    fn values(&self) -> impl Iterator<Item = f64> + '_ {
        (self.first..=self.last).map(|k| k as f64 * self.step)
    }

    /// `v` with as many decimals as the step needs (exponent form beyond
    /// 1e5 or below 1e-3).
    fn label(&self, v: f64) -> String {
        let magnitude = self.first().abs().max(self.last().abs());
        if magnitude >= 1e5 || self.step < 1e-3 {
            let digits = (magnitude.log10().floor() - self.step.log10().floor()).max(0.0);
            format!("{v:.*e}", digits as usize)
        } else {
            let decimals = (-self.step.log10().floor()).max(0.0) as usize;
            // -0 prints as 0.
            format!("{:.*}", decimals, if v == 0.0 { 0.0 } else { v })
        }
    }
}

/// 10^e: exact for e >= 0, correctly rounded (as 1 / 10^-e) below.
fn pow10(e: i32) -> f64 {
    if e >= 0 {
        10f64.powi(e)
    } else {
        1.0 / 10f64.powi(-e)
    }
}

#[cfg(test)]
mod tests {
    use super::{plot, Ticks};

    #[test]
    fn ticks_fall_on_round_steps_and_cover_the_data() {
        let t = Ticks::spanning(-77.69, 12.3);
        assert_eq!(t.step, 20.0);
        let labels: Vec<String> = t.values().map(|v| t.label(v)).collect();
        assert_eq!(labels, ["-80", "-60", "-40", "-20", "0", "20"]);
        let t = Ticks::spanning(0.0, 4.0);
        let labels: Vec<String> = t.values().map(|v| t.label(v)).collect();
        assert_eq!(labels, ["0", "1", "2", "3", "4"]);
        // 3 * 0.1 is 0.30000000000000004: printed with the step's decimals.
        let t = Ticks::spanning(0.0, 0.3);
        let labels: Vec<String> = t.values().map(|v| t.label(v)).collect();
        assert_eq!(labels, ["0.0", "0.1", "0.2", "0.3"]);
        let t = Ticks::spanning(0.0, 3.8e4);
        assert_eq!(t.step, 1e4);
        assert_eq!(t.label(t.last()), "40000");
        let t = Ticks::spanning(0.0, 3.8e6);
        assert_eq!(t.label(t.last()), "4e6");
        assert_eq!(t.label(1e6 * 3.0), "3e6");
        let t = Ticks::spanning(-2.3e-5, 1.1e-5);
        assert_eq!(t.step, 1e-5);
        assert_eq!(t.label(t.first()), "-3e-5");
    }

    #[test]
    fn plot_has_one_polyline_per_series_through_every_frame() {
        let mut rows = [
            [0.0, 0.0, 0.0, 0.0, 5.0],
            [0.5, 1.0, 2.0, 0.0, 1.0],
            [1.0, 0.5, 1.0, 0.0, 2.0],
        ];
        let svg = plot(&rows);
        assert_eq!(svg.matches("<polyline").count(), 4);
        assert!(!svg.contains("active"));
        // A muscle's active energy gets a curve of its own.
        rows[2][3] = -1.0;
        let svg = plot(&rows);
        assert_eq!(svg.matches("<polyline").count(), 5);
        assert!(svg.contains("active (muscle)"));
        // Every polyline lists the three frames.
        for line in svg.lines().filter(|l| l.starts_with("<polyline")) {
            let points = line.split("points=\"").nth(1).unwrap();
            assert_eq!(points.split(' ').count(), 3, "{line}");
        }
        assert!(svg.trim_end().ends_with("</svg>"));
    }
}
