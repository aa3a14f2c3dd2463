//! `preview.png` (the last frame) and `preview.gif` (the frames, sampled to
//! at most `render.gif_frames`) from a run's frame record, with one camera
//! and one stress colour range for all of them, so the animation does not
//! jump: the camera frames the bounds of every drawn frame unless the scene
//! fixes it.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use super::frame_record;
use crate::dim::{Dim, Spatial, Vector};
use crate::render::{render, scene_bounds, write_png, Camera, Image, RenderSettings, StressRange};
use crate::scene::RenderOptions;
use crate::world::{Model, State};

/// The automatic camera is framed for this fraction of the picture's width:
/// the colour bar takes part of the right edge.
const DRAWING_WIDTH_FRACTION: f64 = 0.8;
/// GIF frame delays are in hundredths of a second; browsers slow delays
/// below 2 down to 10, so 2 is the shortest that plays as written.
const MIN_GIF_DELAY: f64 = 2.0;
/// NeuQuant colour quantisation speed (1 best .. 30 fastest): 10 is the
/// gif crate's suggested balance.
const GIF_QUANTISATION_SPEED: i32 = 10;

/// Renders the pictures of the run in `dir`; returns a one-line summary.
pub fn write<const D: usize>(
    dir: &Path,
    model: &Model<D>,
    options: &RenderOptions,
    frame_rate: f64,
) -> Result<String, String>
where
    Dim<D>: Spatial<D>,
{
    let mut stride = 1;
    let sample = frame_record::read_frames(dir, model, |count| {
        stride = count.div_ceil(options.gif_frames).max(1);
        let mut picked: Vec<usize> = (0..count).step_by(stride).collect();
        if count > 0 && picked.last() != Some(&(count - 1)) {
            picked.push(count - 1);
        }
        picked
    })?;
    let last = sample
        .last()
        .ok_or_else(|| format!("{}: no frames recorded", dir.display()))?;
    let sample: Vec<&State<D>> = sample.iter().collect();
    let data = StressRange::spanning(model, &sample);
    let (low, high) = bounds(model, &sample);
    let mut settings = RenderSettings::new(
        options.width,
        options.height,
        options.stress_range.unwrap_or(data),
    );
    settings.data_range = Some(data);
    if D == 3 {
        let corners: Vec<Vector<3>> = (0..8)
            .map(|c| Vector::<3>::from_fn(|k, _| if c >> k & 1 == 0 { low[k] } else { high[k] }))
            .collect();
        let aspect = DRAWING_WIDTH_FRACTION * options.width as f64 / options.height as f64;
        settings.camera = Some(
            options
                .camera
                .unwrap_or_else(|| Camera::framing(&corners, aspect)),
        );
    } else {
        settings.view_bounds = Some((low, high));
    }
    let draw = |s: &State<D>| render(model, s, &settings).map_err(|e| e.to_string());

    let png = dir.join(super::PREVIEW_PNG);
    write_png(&png, &draw(last)?).map_err(|e| format!("{}: {e}", png.display()))?;

    let gif_path = dir.join(super::PREVIEW_GIF);
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", gif_path.display());
    let (w, h) = (options.width as u16, options.height as u16);
    let file = File::create(&gif_path).map_err(|e| fail(&e))?;
    let mut encoder = gif::Encoder::new(BufWriter::new(file), w, h, &[]).map_err(|e| fail(&e))?;
    encoder
        .set_repeat(gif::Repeat::Infinite)
        .map_err(|e| fail(&e))?;
    let delay = (100.0 * stride as f64 / frame_rate)
        .round()
        .clamp(MIN_GIF_DELAY, u16::MAX as f64) as u16;
    for state in &sample {
        let image: Image = draw(state)?;
        let mut frame = gif::Frame::from_rgb_speed(w, h, image.rgb_bytes(), GIF_QUANTISATION_SPEED);
        frame.delay = delay;
        encoder.write_frame(&frame).map_err(|e| fail(&e))?;
    }
    let range = settings.stress_range;
    let clipped = if data.min < range.min || data.max > range.max {
        format!("; the frames span {:.3e} to {:.3e} Pa", data.min, data.max)
    } else {
        String::new()
    };
    Ok(format!(
        "pictures: {} (t = {} s), {} ({} frames, von Mises {:.3e} to {:.3e} Pa{clipped})",
        png.display(),
        crate::io::time_text(last.time, 1.0 / frame_rate),
        gif_path.display(),
        sample.len(),
        range.min,
        range.max
    ))
}

/// The box around every node and bounded rigid body of the given states,
/// in 3D coordinates.
fn bounds<const D: usize>(model: &Model<D>, states: &[&State<D>]) -> (Vector<3>, Vector<3>)
where
    Dim<D>: Spatial<D>,
{
    let mut low = Vector::<3>::repeat(f64::INFINITY);
    let mut high = Vector::<3>::repeat(f64::NEG_INFINITY);
    for s in states {
        let (l, h) = scene_bounds(model, s);
        low = low.inf(&l);
        high = high.sup(&h);
    }
    (low, high)
}
