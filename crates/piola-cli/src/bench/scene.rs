//! `piola bench --scene FILE`: times `piola run`'s own stepping of a scene
//! (frame by frame, the same steps, outputs off), and `piola bench
//! soft-pile`, the same on `scenes/soft-pile.json` (twenty soft balls
//! poured into the static bowl, implicit with barrier contact at
//! dt = 1/60 s). Reports the median, mean and longest wall time per step,
//! the element steps per second, the Newton iterations, the contact
//! pairs, the time split of the minimisations (contact, CCD, linear
//! solves, the rest), the surface intersections (checked after every
//! frame, as `piola run` does) and the peak resident memory.

use std::path::Path;
use std::time::Instant;

use piola::integrator::NewtonTimes;
use piola::scene::{Run, SceneFile};
use piola::{Dim, Spatial};

use super::{peak_rss_bytes, BenchArgs, JsonLine};

/// The soft pile, from the source tree the binary was built in.
const SOFT_PILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/soft-pile.json");

/// `piola bench soft-pile`: its first second (60 steps) unless told.
pub fn soft_pile(args: &BenchArgs, threads: usize) -> Result<JsonLine, String> {
    let steps = match (args.duration, args.steps) {
        (None, None) => Some(60),
        _ => None,
    };
    run(Path::new(SOFT_PILE), "soft-pile", args, threads, steps)
}

/// `piola bench --scene FILE`: the whole scene unless `--steps` or
/// `--duration` ask for fewer (rounded up to whole frames).
pub fn scene(path: &Path, args: &BenchArgs, threads: usize) -> Result<JsonLine, String> {
    run(path, "scene", args, threads, None)
}

fn run(
    path: &Path,
    name: &str,
    args: &BenchArgs,
    threads: usize,
    steps: Option<usize>,
) -> Result<JsonLine, String> {
    let mut file = SceneFile::load(path).map_err(|e| e.to_string())?;
    if let Some(t) = args.duration {
        file.scene.settings.duration = t;
    }
    let line = match file.dimension() {
        2 => stepped::<2>(&file, args.steps.or(steps))?,
        3 => stepped::<3>(&file, args.steps.or(steps))?,
        d => return Err(format!("{}: dimension {d} must be 2 or 3", path.display())),
    };
    Ok(JsonLine::default()
        .text("bench", name)
        .text("scene", &path.display().to_string())
        .integer("threads", threads as i64)
        .join(line)
        .integer("peak_rss_bytes", peak_rss_bytes().map_or(-1, |b| b as i64)))
}

/// Steps the scene frame by frame until `steps` (or all its frames) are done.
fn stepped<const D: usize>(file: &SceneFile, steps: Option<usize>) -> Result<JsonLine, String>
where
    Dim<D>: Spatial<D>,
{
    let built = file.build::<D>().map_err(|e| e.to_string())?;
    let frames = built.schedule.frame_count();
    let mut run = Run::new(built).map_err(|e| format!("{}: {e}", file.path.display()))?;
    let (mut times, mut iterations, mut pairs) = (Vec::new(), 0, 0);
    let (mut factorisations, mut cg_iterations) = (0, 0);
    let (mut split, mut intersections) = (NewtonTimes::default(), 0);
    let began = Instant::now();
    while run.frame < frames && steps.is_none_or(|n| times.len() < n) {
        let mut last = Instant::now();
        run.advance_frame_observed(|run| {
            times.push(last.elapsed().as_secs_f64() * 1e3);
            for report in run.world().newton_reports() {
                iterations += report.iterations;
                factorisations += report.factorisations;
                cg_iterations += report.cg_iterations;
                pairs = pairs.max(report.contact_pairs);
                split = split.plus(&report.times);
            }
            last = Instant::now();
        })
        .map_err(|e| format!("{}: frame {}: {e}", file.path.display(), run.frame + 1))?;
        intersections += run.model.surface_intersections(&run.state);
    }
    let wall = began.elapsed().as_secs_f64();
    let count = times.len();
    let stepping = times.iter().sum::<f64>() / 1e3;
    times.sort_by(f64::total_cmp);
    let elements: usize = run
        .model
        .deformables
        .iter()
        .map(|b| b.element_count())
        .sum();
    let nodes: usize = run.model.deformables.iter().map(|b| b.node_count()).sum();
    let share = |t: f64| {
        if split.total > 0.0 {
            t / split.total
        } else {
            0.0
        }
    };
    Ok(JsonLine::default()
        .integer("dimension", D as i64)
        .integer("bodies", run.model.deformables.len() as i64)
        .integer("rigid_bodies", run.model.rigid_bodies.len() as i64)
        .integer("elements", elements as i64)
        .integer("nodes", nodes as i64)
        .number("time", run.state.time)
        .integer("frames", run.frame as i64)
        .integer("steps", count as i64)
        .number("ms_per_step", times[count / 2])
        .number("mean_ms_per_step", stepping * 1e3 / count as f64)
        .number("max_ms_per_step", times[count - 1])
        .number("element_steps_per_s", (elements * count) as f64 / stepping)
        .number("stepping_fraction", stepping / wall)
        .number("newton_iterations", iterations as f64 / count as f64)
        .integer("factorisations", factorisations as i64)
        .number(
            "cg_iterations_per_newton",
            cg_iterations as f64 / iterations.max(1) as f64,
        )
        .integer("contact_pairs", pairs as i64)
        .number("ccd_fraction", share(split.ccd))
        .number("contact_fraction", share(split.contact))
        .number("solve_fraction", share(split.solve))
        .number("rest_fraction", share(split.rest()))
        .integer("intersections", intersections as i64))
}
