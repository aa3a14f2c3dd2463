//! `piola bench NAME`: reproducible benchmarks that print one
//! machine-readable JSON line with `--json`.

mod contact_scenes;
mod dzhanibekov;
mod fem_beam;
mod json;
mod scene;

use std::path::PathBuf;

use clap::Args;
use piola::scene::MAX_STEPS;

pub use json::JsonLine;

#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Benchmark: fem-beam | dzhanibekov | rigid-pile | pyramid | ball-bounce | cradle | soft-pile
    /// (or none with --scene).
    pub name: Option<String>,
    /// Time `piola run`'s stepping of this scene file instead (outputs off).
    #[arg(long, value_name = "FILE", conflicts_with = "name")]
    pub scene: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Number of time steps (default 1000 explicit / 6 implicit; --duration overrides).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Constitutive model of deformable bodies, by its scene name
    /// (linear, st_venant_kirchhoff, corotated, neo_hookean, stable_neo_hookean).
    #[arg(long, default_value = "neo_hookean")]
    pub material: String,
    /// explicit | implicit
    #[arg(long, default_value = "explicit")]
    pub integrator: String,
    /// Young's modulus (Pa).
    #[arg(long, default_value_t = 1e5)]
    pub youngs: f64,
    /// Time step in seconds, or `auto` for the largest stable one.
    #[arg(long)]
    pub dt: Option<String>,
    /// Simulated duration in seconds (sets the number of steps).
    #[arg(long, value_parser = crate::run::positive_seconds)]
    pub duration: Option<f64>,
    /// fem-beam: the beam's box cells along x, y and z (default 40 10 10).
    #[arg(long, num_args = 3, value_names = ["NX", "NY", "NZ"])]
    pub cells: Option<Vec<usize>>,
    /// rigid-pile: the number of cubes (default 1000, a 10 x 10 x 10 grid;
    /// N fills layers of a square grid of side ceil(cbrt N) from the bottom).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub boxes: Option<u32>,
    /// fem-beam, implicit: the Newton systems' solver, auto | direct | iterative.
    #[arg(long, default_value = "auto")]
    pub linear_solver: String,
    /// Print one JSON line.
    #[arg(long)]
    pub json: bool,
}

/// The named benchmarks.
const BENCHMARKS: &str =
    "fem-beam, dzhanibekov, rigid-pile, pyramid, ball-bounce, cradle, soft-pile";

/// Most threads `--threads` may ask for, per core of the machine.
const THREADS_PER_CORE: usize = 8;

/// Time steps of `duration` (positive) seconds at `dt`, at most [`MAX_STEPS`].
pub fn checked_steps(duration: f64, dt: f64) -> Result<usize, String> {
    let steps = (duration / dt).round().max(1.0);
    if !(0.0..=MAX_STEPS).contains(&steps) {
        return Err(format!(
            "--duration {duration} at dt {dt} s is {steps:.3e} steps, more than the limit of {MAX_STEPS:.0e}"
        ));
    }
    Ok(steps as usize)
}

pub fn run(args: &BenchArgs) -> Result<String, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if let Some(n) = args.threads {
        if !(1..=THREADS_PER_CORE * cores).contains(&n) {
            return Err(format!(
                "--threads {n} must be from 1 to {} ({THREADS_PER_CORE} per core of this machine's {cores})",
                THREADS_PER_CORE * cores
            ));
        }
    }
    if let Some(n) = args.steps {
        if !(1..=MAX_STEPS as usize).contains(&n) {
            return Err(format!("--steps {n} must be from 1 to {MAX_STEPS:.0e}"));
        }
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let name = match (&args.name, &args.scene) {
        (Some(name), None) => name.as_str(),
        (None, Some(scene)) => {
            return finish(pool.install(|| scene::scene(scene, args, threads))?, args)
        }
        _ => {
            return Err(format!(
                "name a benchmark ({BENCHMARKS}) or give --scene FILE"
            ))
        }
    };
    let line = pool.install(|| match name {
        "fem-beam" => fem_beam::run(args, threads),
        "dzhanibekov" => dzhanibekov::run(),
        "rigid-pile" => contact_scenes::rigid_pile(args),
        "pyramid" => contact_scenes::pyramid(args),
        "ball-bounce" => contact_scenes::ball_bounce(args),
        "cradle" => contact_scenes::cradle(args),
        "soft-pile" => scene::soft_pile(args, threads),
        other => Err(format!(
            "unknown benchmark '{other}' (available: {BENCHMARKS}; or --scene FILE)"
        )),
    })?;
    finish(line, args)
}

fn finish(line: JsonLine, args: &BenchArgs) -> Result<String, String> {
    Ok(if args.json {
        line.to_json()
    } else {
        line.to_text()
    })
}

/// The resident memory high-water mark of this process (Linux's `VmHWM`).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}
