//! `piola run SCENE --out DIR`: simulate a scene file and write its outputs
//! (`scene.pvd` + `frames/*.vtu`, `stats.csv`, `energy.svg`, the frame
//! record `frames.bin`, `run.json`; with `--render` also `preview.png` and
//! `preview.gif`). Ctrl-C stops after the current frame with every output
//! complete and a checkpoint to `--resume` from.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use clap::Args;
use piola::io::probe::probe_values;
use piola::recorder::checkpoint::{self, Checkpoint};
use piola::recorder::{self, OutputTiming, Recorder, MANIFEST};
use piola::scene::{Limits, Run, SceneFile};
use piola::world::{Model, State};
use piola::{Dim, Spatial};

use crate::progress::Progress;

/// Signals this close together are one signal delivered twice.
const SAME_SIGNAL: Duration = Duration::from_secs(1);

#[derive(Args)]
pub struct RunArgs {
    /// The scene file (JSON).
    pub scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulate this many seconds instead of the scene's duration.
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Stop after this many frames (at most the scene's count).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Also write preview.png and preview.gif.
    #[arg(long)]
    pub render: bool,
    /// Write DIR/checkpoint.bin every N frames.
    #[arg(long, value_name = "N")]
    pub checkpoint_every: Option<usize>,
    /// Continue the run in DIR from its checkpoint.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// Replace the outputs of an earlier run in the output directory.
    #[arg(long)]
    pub overwrite: bool,
    /// Run even where the work estimate exceeds the limits (memory, free
    /// disk, steps, frames: `piola info` shows them).
    #[arg(long)]
    pub no_limits: bool,
}

/// What a run printed and whether Ctrl-C stopped it.
pub struct RunOutcome {
    pub text: String,
    pub interrupted: bool,
}

/// Parses a `--duration`: a finite, positive number of seconds.
pub fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(format!("{text} is not a positive number of seconds")),
    }
}

pub fn run(args: &RunArgs) -> Result<RunOutcome, String> {
    let mut file = SceneFile::load(&args.scene).map_err(|e| e.to_string())?;
    if args.no_limits {
        file.limits = Limits::none();
    }
    if let Some(t) = args.duration {
        file.scene.settings.duration = t;
    }
    if args.frames == Some(0) {
        return Err("--frames must be at least 1".into());
    }
    if args.checkpoint_every == Some(0) {
        return Err("--checkpoint-every must be at least 1".into());
    }
    if args.overwrite && args.resume.is_some() {
        return Err("--overwrite and --resume: a resumed run continues its own outputs".into());
    }
    let out = match (&args.out, &args.resume) {
        (None, None) => return Err("give the output directory with --out DIR".into()),
        (Some(o), Some(r)) if o != r => {
            return Err(format!(
                "--out {} and --resume {} differ: a resumed run continues in its own directory",
                o.display(),
                r.display()
            ))
        }
        (Some(o), _) => o.clone(),
        (None, Some(r)) => r.clone(),
    };
    match file.dimension() {
        2 => run_in::<2>(&file, args, &out),
        3 => run_in::<3>(&file, args, &out),
        d => Err(format!(
            "{}: dimension {d} must be 2 or 3",
            file.path.display()
        )),
    }
}

fn run_in<const D: usize>(
    file: &SceneFile,
    args: &RunArgs,
    out: &Path,
) -> Result<RunOutcome, String>
where
    Dim<D>: Spatial<D>,
{
    let built = file.build::<D>().map_err(|e| e.to_string())?;
    let render_options = built.render.clone();
    let frame_rate = built.schedule.frame_rate;
    let mut total = built.schedule.frame_count();
    if let Some(n) = args.frames {
        total = total.min(n);
    }
    if !args.no_limits {
        built.work.check_disk(out, total as f64)?;
    }
    let mut sim = Run::new(built).map_err(|e| format!("{}: {e}", file.path.display()))?;

    let mut recorder = if args.resume.is_some() {
        let saved = checkpoint::load::<D>(out, &sim.model)?;
        if saved.frame > total {
            return Err(format!(
                "{}: the checkpoint is at frame {}, past the {total} frames of this run",
                out.display(),
                saved.frame
            ));
        }
        // Frames end where the schedule says, up to the rounding of summed
        // steps (the time is finite: `load` validated it).
        let end = sim.schedule.frame_end(saved.frame);
        if (saved.state.time - end).abs() > 1e-9 * end.abs().max(1.0) {
            return Err(format!(
                "{}: the checkpoint is at t = {} s, but frame {} of this scene ends at t = {end} s",
                out.display(),
                saved.state.time,
                saved.frame
            ));
        }
        sim.resume_at(saved.state, saved.contact, saved.frame, saved.steps);
        Recorder::resume(out, &sim.model, sim.frame + 1)?
    } else {
        let mut recorder = Recorder::create(out, &sim.model, args.overwrite)?;
        write_manifest(out, &file.path, D)?;
        recorder
            .record(&sim.model, &sim.state, &sim.measures())
            .map_err(|e| format!("{}: {e}", file.path.display()))?;
        recorder
    };

    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let first_signal = Mutex::new(None::<Instant>);
    // SIGINT, SIGTERM or SIGHUP stops after the current frame; another
    // signal a second or more later ends at once (the outputs of finished
    // frames stay valid). One signal sent to the process and to its group
    // (as `timeout` does) arrives twice within the second: it counts once.
    ctrlc::set_handler(move || {
        let mut first = first_signal.lock().unwrap_or_else(|e| e.into_inner());
        match *first {
            None => {
                *first = Some(Instant::now());
                flag.store(true, Ordering::SeqCst);
            }
            Some(t) if t.elapsed() < SAME_SIGNAL => {}
            Some(_) => std::process::exit(130),
        }
    })
    .map_err(|e| format!("cannot install the signal handler: {e}"))?;

    let start = Instant::now();
    let first_steps = sim.steps;
    let mut progress = Progress::new(total, 1.0 / frame_rate, sim.frame, sim.steps);
    let mut failure = None;
    while sim.frame < total && !stop.load(Ordering::SeqCst) {
        if let Err(e) = sim.advance_frame() {
            failure = Some(format!(
                "{}: frame {}: {e}",
                file.path.display(),
                sim.frame + 1
            ));
            break;
        }
        if let Err(e) = recorder.record(&sim.model, &sim.state, &sim.measures()) {
            failure = Some(format!("{}: {e}", file.path.display()));
            break;
        }
        if args.checkpoint_every.is_some_and(|n| sim.frame % n == 0) {
            // A checkpoint is never ahead of the frames on disk.
            if let Err(e) = recorder.flush() {
                failure = Some(format!("{}: {e}", file.path.display()));
                break;
            }
            save_checkpoint(out, &sim)?;
        }
        progress.frame(sim.frame, sim.state.time, sim.steps);
    }
    progress.finish();
    let finished = recorder.finish();
    if let (None, Err(e)) = (&failure, finished) {
        failure = Some(format!("{}: {e}", file.path.display()));
    }
    let wall = start.elapsed().as_secs_f64();
    let interrupted = sim.frame < total && failure.is_none();
    // After a failed frame the state is where the failing step left it,
    // inside the frame, or past a frame that was not written: the last
    // periodic checkpoint stays the one to resume from.
    if failure.is_none() && (interrupted || args.checkpoint_every.is_some()) {
        save_checkpoint(out, &sim)?;
    }
    if let Some(message) = failure {
        return Err(format!(
            "{message} (outputs up to frame {} are complete)",
            recorder.frame_count() - 1
        ));
    }
    let mut text = format!(
        "piola run: {} frames ({} steps, t = {} s) in {:.2} s wall time\noutputs: {}/scene.pvd ({} frames), stats.csv, rigid.csv, reactions.csv, probes.csv, energy.svg, {}",
        sim.frame,
        sim.steps - first_steps,
        piola::io::time_text(sim.state.time, 1.0 / frame_rate),
        wall,
        out.display(),
        recorder.frame_count(),
        recorder::FRAME_RECORD,
    );
    text.push_str(&output_line(recorder.timing(), wall));
    let time = piola::io::time_text(sim.state.time, 1.0 / frame_rate);
    text.push_str(&probe_lines(&sim.model, &sim.state, &time));
    if args.render {
        text.push('\n');
        text.push_str(&recorder::write_pictures(
            out,
            &sim.model,
            &render_options,
            frame_rate,
        )?);
    }
    if interrupted {
        text.push_str(&format!(
            "\nstopped by a signal (Ctrl-C or SIGTERM) after frame {} of {total}; continue with: {}",
            sim.frame,
            resume_command(args, &file.path, out)
        ));
    }
    Ok(RunOutcome { text, interrupted })
}

/// The share of the run that writing frames took: the stepping thread's
/// (gathering a frame, waiting for the writer) and the writer's, beside it.
fn output_line(timing: OutputTiming, wall: f64) -> String {
    let caller = timing.caller.as_secs_f64();
    let writing = timing.writing.as_secs_f64();
    format!(
        "\nframe output: {:.2} s of the run's {wall:.2} s on the stepping thread ({:.1}%, {:.2} s of it waiting for the writer), {writing:.2} s of writing beside it ({:.3} s per frame)",
        caller,
        100.0 * caller / wall.max(f64::MIN_POSITIVE),
        timing.waiting.as_secs_f64(),
        writing / timing.frames.max(1) as f64,
    )
}

/// One line per probe with its value at the last frame (as in `probes.csv`).
fn probe_lines<const D: usize>(model: &Model<D>, state: &State<D>, time: &str) -> String
where
    Dim<D>: Spatial<D>,
{
    let mut text = String::new();
    for (probe, value) in model.probes.iter().zip(probe_values(model, state)) {
        let values: Vec<String> = probe
            .field
            .components()
            .iter()
            .zip(value)
            .map(|(c, v)| format!("{c} = {v:.6e}"))
            .collect();
        text.push_str(&format!(
            "\nprobe '{}' ({}) at t = {time} s: {}",
            probe.name,
            probe.field.name(),
            values.join(", ")
        ));
    }
    text
}

/// The command that continues this run where it stopped: the same scene,
/// duration, frame limit and checkpoint period.
fn resume_command(args: &RunArgs, scene: &Path, out: &Path) -> String {
    let mut command = format!("piola run {} --resume {}", scene.display(), out.display());
    if let Some(t) = args.duration {
        command.push_str(&format!(" --duration {t}"));
    }
    if let Some(n) = args.frames {
        command.push_str(&format!(" --frames {n}"));
    }
    if let Some(n) = args.checkpoint_every {
        command.push_str(&format!(" --checkpoint-every {n}"));
    }
    if args.render {
        command.push_str(" --render");
    }
    if args.no_limits {
        command.push_str(" --no-limits");
    }
    command
}

fn save_checkpoint<const D: usize>(out: &Path, sim: &Run<D>) -> Result<(), String>
where
    Dim<D>: Spatial<D>,
{
    checkpoint::save(
        out,
        &Checkpoint {
            frame: sim.frame,
            steps: sim.steps,
            state: sim.state.clone(),
            contact: sim.world().contact_carry(),
        },
        &sim.model,
    )
    .map_err(|e| format!("{}: {e}", out.join(checkpoint::FILE_NAME).display()))
}

fn write_manifest(out: &Path, scene: &Path, dimension: usize) -> Result<(), String> {
    let scene = std::fs::canonicalize(scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    let manifest = serde_json::json!({ "scene": scene, "dimension": dimension });
    let path = out.join(MANIFEST);
    std::fs::write(&path, format!("{manifest:#}\n")).map_err(|e| format!("{}: {e}", path.display()))
}

/// The scene file named by `dir/run.json`.
pub fn manifest_scene(dir: &Path) -> Result<PathBuf, String> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    value["scene"]
        .as_str()
        .map(PathBuf::from)
        .ok_or_else(|| format!("{}: no scene path", path.display()))
}
