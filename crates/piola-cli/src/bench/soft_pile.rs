//! `piola bench soft-pile`: the twenty soft balls of `scenes/soft-pile.json`
//! poured into the static bowl, implicit with barrier contact at
//! dt = 1/60 s, stepped as `piola run` steps it (outputs off). Reports the
//! median, mean and longest wall time per step, the Newton iterations, the contact pairs, the
//! time split of the minimisation (contact, CCD, linear solves, the rest)
//! and the surface intersections (checked after every step).

use std::path::Path;
use std::time::Instant;

use piola::integrator::NewtonTimes;
use piola::scene::{Run, SceneFile};

use super::{checked_steps, BenchArgs, JsonLine};

/// The scene, from the source tree the binary was built in.
const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/soft-pile.json");

pub fn run(args: &BenchArgs, threads: usize) -> Result<JsonLine, String> {
    let scene = SceneFile::load(Path::new(SCENE)).map_err(|e| e.to_string())?;
    let mut run =
        Run::new(scene.build::<3>().map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
    let dt = run.max_step();
    let steps = match (args.duration, args.steps) {
        (Some(t), _) => checked_steps(t, dt)?,
        (None, Some(n)) => n,
        (None, None) => 60,
    };
    let (mut times, mut iterations, mut pairs) = (Vec::with_capacity(steps), 0, 0);
    let (mut split, mut intersections) = (NewtonTimes::default(), 0);
    for _ in 0..steps {
        let began = Instant::now();
        run.step(dt).map_err(|e| e.to_string())?;
        times.push(began.elapsed().as_secs_f64() * 1e3);
        for report in run.world().newton_reports() {
            iterations += report.iterations;
            pairs = pairs.max(report.contact_pairs);
            split = split.plus(&report.times);
        }
        intersections += run.model.surface_intersections(&run.state);
    }
    let mean = times.iter().sum::<f64>() / steps as f64;
    times.sort_by(f64::total_cmp);
    let tets: usize = run
        .model
        .deformables
        .iter()
        .map(|b| b.element_count())
        .sum();
    let share = |t: f64| {
        if split.total > 0.0 {
            t / split.total
        } else {
            0.0
        }
    };
    Ok(JsonLine::default()
        .text("bench", "soft-pile")
        .integer("threads", threads as i64)
        .integer("bodies", run.model.deformables.len() as i64)
        .integer("tets", tets as i64)
        .number("dt", dt)
        .integer("steps", steps as i64)
        .number("ms_per_step", times[times.len() / 2])
        .number("mean_ms_per_step", mean)
        .number("max_ms_per_step", times[times.len() - 1])
        .number("newton_iterations", iterations as f64 / steps as f64)
        .integer("contact_pairs", pairs as i64)
        .number("ccd_fraction", share(split.ccd))
        .number("contact_fraction", share(split.contact))
        .number("solve_fraction", share(split.solve))
        .number("rest_fraction", share(split.rest()))
        .integer("intersections", intersections as i64))
}
