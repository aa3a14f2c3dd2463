//! Checkpoints: the whole State after a frame, with the frame and step
//! counters, in a compact binary file whose f64 values are their exact bits,
//! so a resumed run continues bitwise identically.
//!
//! Layout (little-endian): tag `PIOLACK1`, D, frame, steps, time, body
//! count, then per body its node and element counts, positions, velocities
//! and element activations, then the rigid body count and per rigid body
//! its position, orientation, velocity and angular momentum, then the
//! contact warm start (count, and per contact its three key indices and
//! its impulse), without which contact steps after a resume would differ.

use std::fs::{self, File};
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

use crate::deformable::DeformableState;
use crate::dim::{Dim, Spatial, Vector};
use crate::io::binary::*;
use crate::world::{Model, State};

const TAG: &[u8; 8] = b"PIOLACK2";
pub const FILE_NAME: &str = "checkpoint.bin";

/// A saved point of a run.
pub struct Checkpoint<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub frame: usize,
    pub steps: usize,
    pub state: State<D>,
    /// The contact impulses the next step starts from.
    pub warm_start: Vec<((u32, u32, u32), Vector<D>)>,
}

/// Writes `dir/checkpoint.bin` through a temporary file and a rename, so a
/// run stopped while writing leaves the previous checkpoint intact.
pub fn save<const D: usize>(dir: &Path, checkpoint: &Checkpoint<D>) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    let tmp = dir.join("checkpoint.bin.tmp");
    let mut w = BufWriter::new(File::create(&tmp)?);
    write(&mut w, checkpoint)?;
    w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    fs::rename(tmp, dir.join(FILE_NAME))
}

/// Reads `dir/checkpoint.bin`, checking it fits the model.
pub fn load<const D: usize>(dir: &Path, model: &Model<D>) -> Result<Checkpoint<D>, String>
where
    Dim<D>: Spatial<D>,
{
    let path = dir.join(FILE_NAME);
    let file = File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    read(&mut BufReader::new(file), model).map_err(|e| format!("{}: {e}", path.display()))
}

/// The checkpoint's bytes, in the layout above (a file, or the bytes of
/// Python's `World.save_state`).
pub fn write<const D: usize>(w: &mut impl Write, checkpoint: &Checkpoint<D>) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    w.write_all(TAG)?;
    write_u64(w, D as u64)?;
    write_u64(w, checkpoint.frame as u64)?;
    write_u64(w, checkpoint.steps as u64)?;
    write_f64(w, checkpoint.state.time)?;
    write_u64(w, checkpoint.state.deformables.len() as u64)?;
    for s in &checkpoint.state.deformables {
        write_u64(w, s.positions.len() as u64)?;
        write_u64(w, s.activations.len() as u64)?;
        write_vectors(w, &s.positions)?;
        write_vectors(w, &s.velocities)?;
        write_f64s(w, &s.activations)?;
    }
    write_u64(w, checkpoint.state.rigid.len() as u64)?;
    for s in &checkpoint.state.rigid {
        write_rigid_state(w, s)?;
    }
    write_u64(w, checkpoint.warm_start.len() as u64)?;
    for ((a, b, k), impulse) in &checkpoint.warm_start {
        for i in [a, b, k] {
            write_u64(w, *i as u64)?;
        }
        write_vectors(w, &[*impulse])?;
    }
    Ok(())
}

/// Reads what [`write`] wrote, checking it fits the model and that nothing
/// follows it.
pub fn read<const D: usize>(r: &mut impl Read, model: &Model<D>) -> Result<Checkpoint<D>, String>
where
    Dim<D>: Spatial<D>,
{
    let fail = |e: io::Error| {
        if e.kind() == io::ErrorKind::UnexpectedEof {
            "the checkpoint is truncated".to_string()
        } else {
            e.to_string()
        }
    };
    expect_tag(r, TAG, "piola checkpoint").map_err(fail)?;
    let dimension = read_u64(r).map_err(fail)?;
    if dimension != D as u64 {
        return Err(format!("a {dimension}D checkpoint for a {D}D scene"));
    }
    let frame = read_u64(r).map_err(fail)? as usize;
    let steps = read_u64(r).map_err(fail)? as usize;
    let time = read_f64(r).map_err(fail)?;
    let bodies = read_u64(r).map_err(fail)? as usize;
    if bodies != model.deformables.len() {
        return Err(format!(
            "{bodies} bodies, the scene has {}",
            model.deformables.len()
        ));
    }
    let mut deformables = Vec::with_capacity(bodies);
    for body in &model.deformables {
        let nodes = read_u64(r).map_err(fail)? as usize;
        let elements = read_u64(r).map_err(fail)? as usize;
        if nodes != body.node_count() || elements != body.element_count() {
            return Err(format!(
                "body '{}' has {nodes} nodes and {elements} elements, the scene's {} and {}",
                body.name,
                body.node_count(),
                body.element_count()
            ));
        }
        deformables.push(DeformableState {
            positions: read_vectors(r, nodes).map_err(fail)?,
            velocities: read_vectors(r, nodes).map_err(fail)?,
            activations: read_f64s(r, elements).map_err(fail)?,
        });
    }
    let rigid_count = read_u64(r).map_err(fail)? as usize;
    if rigid_count != model.rigid_bodies.len() {
        return Err(format!(
            "{rigid_count} rigid bodies, the scene has {}",
            model.rigid_bodies.len()
        ));
    }
    let rigid = (0..rigid_count)
        .map(|_| read_rigid_state::<D>(r))
        .collect::<io::Result<Vec<_>>>()
        .map_err(fail)?;
    let contacts = read_u64(r).map_err(fail)? as usize;
    let mut warm_start = Vec::with_capacity(contacts.min(1 << 20));
    for _ in 0..contacts {
        let mut key = [0u32; 3];
        for k in &mut key {
            let v = read_u64(r).map_err(fail)?;
            *k = u32::try_from(v).map_err(|_| "corrupt contact key".to_string())?;
        }
        let impulse = read_vectors::<D>(r, 1).map_err(fail)?[0];
        warm_start.push(((key[0], key[1], key[2]), impulse));
    }
    if r.read(&mut [0u8; 1]).map_err(fail)? != 0 {
        return Err("bytes past the end of the checkpoint".to_string());
    }
    Ok(Checkpoint {
        frame,
        steps,
        warm_start,
        state: State {
            time,
            deformables,
            rigid,
        },
    })
}
