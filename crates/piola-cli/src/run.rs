//! `piola run SCENE --out DIR`: simulate a scene file and write its outputs
//! (`scene.pvd` + `frames/*.vtu`, `stats.csv`, `energy.svg`, the frame
//! record `frames.bin`, `run.json`; with `--render` also `preview.png` and
//! `preview.gif`). Ctrl-C stops after the current frame with every output
//! complete and a checkpoint to `--resume` from.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use clap::Args;
use piola::io::series::FrameSeries;
use piola::scene::{Run, SceneFile};
use piola::{Dim, Spatial};

use crate::checkpoint::{self, Checkpoint};
use crate::frame_record::FrameRecord;
use crate::progress::Progress;
use crate::{energy_plot, preview};

#[derive(Args)]
pub struct RunArgs {
    /// The scene file (JSON).
    pub scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulate this many seconds instead of the scene's duration.
    #[arg(long)]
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
}

/// What a run printed and whether Ctrl-C stopped it.
pub struct RunOutcome {
    pub text: String,
    pub interrupted: bool,
}

/// The manifest `piola render DIR` reads to rebuild the scene.
pub const MANIFEST: &str = "run.json";

pub fn run(args: &RunArgs) -> Result<RunOutcome, String> {
    let mut file = SceneFile::load(&args.scene).map_err(|e| e.to_string())?;
    if let Some(t) = args.duration {
        if !(t.is_finite() && t > 0.0) {
            return Err(format!(
                "--duration {t} must be a positive number of seconds"
            ));
        }
        file.scene.settings.duration = t;
    }
    if args.frames == Some(0) {
        return Err("--frames must be at least 1".into());
    }
    if args.checkpoint_every == Some(0) {
        return Err("--checkpoint-every must be at least 1".into());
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
    let mut sim = Run::new(built).map_err(|e| format!("{}: {e}", file.path.display()))?;
    let io_error = |e: std::io::Error| format!("{}: {e}", out.display());

    let (mut series, mut record) = if args.resume.is_some() {
        let saved = checkpoint::load::<D>(out, &sim.model)?;
        if saved.frame > total {
            return Err(format!(
                "{}: the checkpoint is at frame {}, past the {total} frames of this run",
                out.display(),
                saved.frame
            ));
        }
        sim.resume_at(saved.state, saved.warm_start, saved.frame, saved.steps);
        (
            FrameSeries::resume(out, sim.frame + 1).map_err(io_error)?,
            FrameRecord::resume(out, &sim.model, sim.frame + 1).map_err(io_error)?,
        )
    } else {
        clear_stale_outputs(out).map_err(io_error)?;
        let mut series = FrameSeries::create(out).map_err(io_error)?;
        let mut record = FrameRecord::create(out, &sim.model).map_err(io_error)?;
        write_manifest(out, &file.path, D)?;
        series
            .write_frame(&sim.model, &sim.state, sim.steps, sim.max_penetration)
            .map_err(io_error)?;
        record.append(&sim.state).map_err(io_error)?;
        (series, record)
    };

    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    // A second Ctrl-C ends at once; the outputs of finished frames stay valid.
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })
    .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;

    let start = Instant::now();
    let first_steps = sim.steps;
    let mut progress = Progress::new(total, sim.frame, sim.steps);
    let mut failure = None;
    while sim.frame < total && !stop.load(Ordering::SeqCst) {
        if let Err(e) = sim.advance_frame() {
            failure = Some(format!(
                "{}: frame {}: {e} (outputs up to frame {} are complete)",
                file.path.display(),
                sim.frame + 1,
                sim.frame
            ));
            break;
        }
        series
            .write_frame(&sim.model, &sim.state, sim.steps, sim.max_penetration)
            .map_err(io_error)?;
        record.append(&sim.state).map_err(io_error)?;
        if args.checkpoint_every.is_some_and(|n| sim.frame % n == 0) {
            save_checkpoint(out, &sim)?;
        }
        progress.frame(sim.frame, sim.state.time, sim.steps);
    }
    progress.finish();
    let interrupted = sim.frame < total && failure.is_none();
    if interrupted || args.checkpoint_every.is_some() {
        save_checkpoint(out, &sim)?;
    }
    energy_plot::write(out)?;
    if let Some(message) = failure {
        return Err(message);
    }
    let mut text = format!(
        "piola run: {} frames ({} steps, t = {} s) in {:.2} s wall time\noutputs: {}/scene.pvd ({} frames), stats.csv, rigid.csv, energy.svg, {}",
        sim.frame,
        sim.steps - first_steps,
        sim.state.time,
        start.elapsed().as_secs_f64(),
        out.display(),
        series.frame_count(),
        crate::frame_record::FILE_NAME,
    );
    if args.render {
        text.push('\n');
        text.push_str(&preview::write(
            out,
            &sim.model,
            &render_options,
            frame_rate,
        )?);
    }
    if interrupted {
        text.push_str(&format!(
            "\nstopped by Ctrl-C after frame {} of {total}; continue with: piola run {} --resume {}",
            sim.frame,
            file.path.display(),
            out.display()
        ));
    }
    Ok(RunOutcome { text, interrupted })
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
            warm_start: sim.world().warm_start(),
        },
    )
    .map_err(|e| format!("{}: {e}", out.join(checkpoint::FILE_NAME).display()))
}

/// Before a fresh run in a used directory: removes what an earlier run left
/// that this one might not overwrite (frames past its own count, pictures)
/// or that would mislead (a checkpoint of the earlier run).
fn clear_stale_outputs(out: &Path) -> std::io::Result<()> {
    for name in [checkpoint::FILE_NAME, "preview.png", "preview.gif"] {
        match std::fs::remove_file(out.join(name)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    let Ok(entries) = std::fs::read_dir(out.join("frames")) else {
        return Ok(());
    };
    for entry in entries {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // Only files named like our frames, `NNNNN.vtu`.
        let is_frame = name.len() == 9
            && name.ends_with(".vtu")
            && name[..5].bytes().all(|b| b.is_ascii_digit());
        if is_frame {
            std::fs::remove_file(path)?;
        }
    }
    Ok(())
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
