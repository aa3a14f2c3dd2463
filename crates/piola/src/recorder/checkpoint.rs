//! Checkpoints: the whole State after a frame, with the frame and step
//! counters, in a compact binary file whose f64 values are their exact bits,
//! so a resumed run continues bitwise identically.
//!
//! Layout (little-endian): tag `PIOLACK3` (the format's version), D, the
//! fingerprint of the model it was saved from (four CRC-32s, of the
//! deformable bodies, their materials, the rigid bodies and the settings),
//! frame, steps, time, body count, then per body its node and element counts, positions, velocities
//! and element activations, then the rigid body count and per rigid body
//! its position, orientation, velocity and angular momentum, then what the
//! contact solver carries into the next step ([`ContactCarry`]): the warm
//! start (count, and per contact its three key indices and its impulse),
//! the narrow-phase memory's pairs (count, and per pair its two bodies,
//! their two poses as position and rotation matrix, its reach and the range
//! of its contacts) and their contacts (count, and per contact its bodies,
//! sample, point, normal, gap, restitution and friction). Without them the
//! contact steps after a save or a resume would differ. Last, the CRC-32 of
//! every byte before it.
//!
//! Reading checks the tag, the dimension, the fingerprint against the
//! scene's model (naming the parts that differ), every count and index
//! against the model, the checksum, and the state itself: finite, unit
//! quaternions, activations in [0, 1], time not negative.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, BufReader, Read, Write};
use std::path::Path;

use crate::contact::{Candidate, ContactCarry, ContactMaterial, PairMemory};
use crate::deformable::{DeformableState, Motion};
use crate::dim::{Dim, Matrix, Spatial};
use crate::io::binary::*;
use crate::io::output_file::write_atomically;
use crate::world::{Model, State};

const TAG: &[u8; 8] = b"PIOLACK3";
pub const FILE_NAME: &str = "checkpoint.bin";

/// A saved point of a run.
pub struct Checkpoint<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub frame: usize,
    pub steps: usize,
    pub state: State<D>,
    /// What the contact solver carries into the next step.
    pub contact: ContactCarry<D>,
}

/// The parts of a model a checkpoint's fingerprint covers, named in the
/// error when they differ.
const PARTS: [&str; 4] = [
    "the deformable bodies (names, meshes, fibres, constraints, loads, activation)",
    "their materials (models, densities, damping, contact materials)",
    "the rigid bodies (mass properties, kinds, colliders)",
    "the settings (gravity, solver, barrier contact, joints, attachments)",
];

/// A CRC-32 of the `Debug` text of model parts (floats print exactly).
#[derive(Default)]
struct Crc(crc32fast::Hasher);

impl std::fmt::Write for Crc {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.0.update(s.as_bytes());
        Ok(())
    }
}

/// The fingerprint of `model`: one CRC-32 per part of [`PARTS`], of what
/// the dynamics depend on rather than how the scene said it: nodes held in
/// place enter as their per-node axis masks (one region or a box per node
/// select the same), other constraints with their motion. The rigid
/// bodies' initial poses are left out (a checkpoint holds their poses).
pub fn fingerprint<const D: usize>(model: &Model<D>) -> [u32; 4]
where
    Dim<D>: Spatial<D>,
{
    let mut parts: [Crc; 4] = Default::default();
    let (bodies, rest) = parts.split_at_mut(1);
    let (materials, rest) = rest.split_at_mut(1);
    let (rigid, settings) = rest.split_at_mut(1);
    // Writing into a hasher cannot fail.
    for (b, contact) in model.deformables.iter().zip(&model.deformable_contact) {
        let moving: Vec<_> = b
            .constraints
            .iter()
            .filter(|c| c.motion != Motion::Fixed)
            .collect();
        let _ = write!(
            bodies[0],
            "{:?}{:?}{:?}{:?}{:?}{:?}{:?}",
            b.name, b.mesh, b.fibers, b.constrained_axes, moving, b.loads, b.activation
        );
        let _ = write!(
            materials[0],
            "{:?}{:?}{:?}{:?}",
            b.material, b.density, b.damping, contact
        );
    }
    for r in &model.rigid_bodies {
        let _ = write!(rigid[0], "{:?}{:?}{:?}", r.name, r.model, r.collider);
    }
    let _ = write!(
        settings[0],
        "{:?}{:?}{:?}{:?}{:?}",
        model.gravity, model.solver, model.soft_contact, model.joints, model.attachments
    );
    parts.map(|p| p.0.finalize())
}

/// A writer or reader that keeps the CRC-32 of the bytes through it.
struct Checksummed<T> {
    inner: T,
    crc: crc32fast::Hasher,
}

impl<W: Write> Write for Checksummed<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl<R: Read> Read for Checksummed<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
}

/// Writes `dir/checkpoint.bin` through a temporary file, synced, and a
/// rename, so a run stopped while writing leaves the previous checkpoint intact.
pub fn save<const D: usize>(
    dir: &Path,
    checkpoint: &Checkpoint<D>,
    model: &Model<D>,
) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    write_atomically(&dir.join(FILE_NAME), true, |w| write(w, checkpoint, model))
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
/// Python's `World.save_state`), for a run of `model`.
pub fn write<const D: usize>(
    w: &mut impl Write,
    checkpoint: &Checkpoint<D>,
    model: &Model<D>,
) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    let mut w = Checksummed {
        inner: w,
        crc: crc32fast::Hasher::new(),
    };
    write_payload(&mut w, checkpoint, model)?;
    let crc = w.crc.finalize();
    write_u64(&mut w.inner, crc as u64)
}

fn write_payload<const D: usize>(
    w: &mut impl Write,
    checkpoint: &Checkpoint<D>,
    model: &Model<D>,
) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    w.write_all(TAG)?;
    write_u64(w, D as u64)?;
    for part in fingerprint(model) {
        write_u64(w, part as u64)?;
    }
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
    let carry = &checkpoint.contact;
    write_u64(w, carry.warm_start.len() as u64)?;
    for ((a, b, k), impulse) in &carry.warm_start {
        for i in [a, b, k] {
            write_u64(w, *i as u64)?;
        }
        write_vectors(w, &[*impulse])?;
    }
    write_u64(w, carry.pairs.len() as u64)?;
    for ((a, b), memory) in &carry.pairs {
        write_u64(w, *a as u64)?;
        write_u64(w, *b as u64)?;
        for (position, rotation) in &memory.poses {
            write_vectors(w, &[*position])?;
            write_f64s(w, rotation.as_slice())?;
        }
        write_f64(w, memory.reach)?;
        write_u64(w, memory.range.0 as u64)?;
        write_u64(w, memory.range.1 as u64)?;
    }
    write_u64(w, carry.candidates.len() as u64)?;
    for c in &carry.candidates {
        for i in [c.a, c.b, c.feature] {
            write_u64(w, i as u64)?;
        }
        write_vectors(w, &[c.point, c.normal])?;
        write_f64s(w, &[c.gap, c.material.restitution, c.material.friction])?;
    }
    Ok(())
}

/// Reads a count or index stored as u64 that must be below `bound`.
fn read_index(r: &mut impl Read, bound: usize, what: &str) -> Result<u32, String> {
    let v = read_u64(r).map_err(read_failure)?;
    if v >= bound as u64 || v > u32::MAX as u64 {
        return Err(format!(
            "corrupt {what}: {v} (at most {})",
            bound.saturating_sub(1)
        ));
    }
    Ok(v as u32)
}

fn read_failure(e: io::Error) -> String {
    if e.kind() == io::ErrorKind::UnexpectedEof {
        "the checkpoint is truncated".to_string()
    } else {
        e.to_string()
    }
}

/// Reads the contact carry written by [`write`], checking its indices
/// against the model (rigid bodies, their colliders' samples).
fn read_carry<const D: usize>(
    r: &mut impl Read,
    model: &Model<D>,
) -> Result<ContactCarry<D>, String>
where
    Dim<D>: Spatial<D>,
{
    let fail = read_failure;
    // Counts are not bounded (a corrupt one ends at the end of the bytes),
    // so capacities are, against a huge count read from a corrupt file.
    let (limit, reserve) = (u32::MAX as usize, 1 << 16);
    let contacts = read_index(r, limit, "contact count")? as usize;
    let mut warm_start = Vec::with_capacity(contacts.min(reserve));
    for _ in 0..contacts {
        let mut key = [0u32; 3];
        for k in &mut key {
            *k = read_index(r, u32::MAX as usize, "contact key")?;
        }
        let impulse = read_vectors::<D>(r, 1).map_err(fail)?[0];
        warm_start.push(((key[0], key[1], key[2]), impulse));
    }
    let rigid = model.rigid_bodies.len();
    let count = read_index(r, limit, "remembered pair count")? as usize;
    let mut pairs = Vec::with_capacity(count.min(reserve));
    for _ in 0..count {
        let a = read_index(r, rigid, "remembered pair body")?;
        let b = read_index(r, rigid, "remembered pair body")?;
        let mut pose = || -> Result<_, String> {
            let position = read_vectors::<D>(r, 1).map_err(fail)?[0];
            let rotation = Matrix::<D>::from_column_slice(&read_f64s(r, D * D).map_err(fail)?);
            Ok((position, rotation))
        };
        let poses = [pose()?, pose()?];
        let reach = read_f64(r).map_err(fail)?;
        let start = read_index(r, u32::MAX as usize, "remembered contact index")?;
        let end = read_index(r, u32::MAX as usize, "remembered contact index")?;
        pairs.push((
            (a, b),
            PairMemory {
                poses,
                reach,
                range: (start, end),
            },
        ));
    }
    let count = read_index(r, limit, "remembered contact count")? as usize;
    let mut candidates = Vec::with_capacity(count.min(reserve));
    for _ in 0..count {
        let a = read_index(r, rigid, "remembered contact body")?;
        let b = read_index(r, rigid, "remembered contact body")?;
        let samples = model.rigid_bodies[a as usize]
            .collider
            .as_ref()
            .map_or(0, |c| c.samples.len());
        let feature = read_index(r, samples, "remembered contact sample")?;
        let v = read_vectors::<D>(r, 2).map_err(fail)?;
        let f = read_f64s(r, 3).map_err(fail)?;
        candidates.push(Candidate {
            a,
            b,
            point: v[0],
            normal: v[1],
            gap: f[0],
            material: ContactMaterial::new(f[1], f[2]).map_err(|e| e.to_string())?,
            feature,
        });
    }
    for (_, memory) in &pairs {
        if memory.range.0 > memory.range.1 || memory.range.1 as usize > candidates.len() {
            return Err(format!(
                "corrupt remembered contact range {:?} of {} contacts",
                memory.range,
                candidates.len()
            ));
        }
    }
    Ok(ContactCarry {
        warm_start,
        pairs,
        candidates,
    })
}

/// Reads what [`write`] wrote, checking it fits the model and that nothing
/// follows it.
pub fn read<const D: usize>(r: &mut impl Read, model: &Model<D>) -> Result<Checkpoint<D>, String>
where
    Dim<D>: Spatial<D>,
{
    let mut r = Checksummed {
        inner: r,
        crc: crc32fast::Hasher::new(),
    };
    let checkpoint = read_payload(&mut r, model)?;
    let computed = r.crc.clone().finalize();
    let stored = read_u64(&mut r.inner).map_err(read_failure)?;
    if stored != computed as u64 {
        return Err(format!(
            "the checkpoint is corrupt (its checksum is {stored:#010x}, its bytes' {computed:#010x})"
        ));
    }
    if r.inner.read(&mut [0u8; 1]).map_err(read_failure)? != 0 {
        return Err("bytes past the end of the checkpoint".to_string());
    }
    validate(&checkpoint.state, model)?;
    Ok(checkpoint)
}

/// A checkpoint's state must be one a run can continue from.
fn validate<const D: usize>(state: &State<D>, model: &Model<D>) -> Result<(), String>
where
    Dim<D>: Spatial<D>,
{
    if !(state.time.is_finite() && state.time >= 0.0) {
        return Err(format!("its time {} is not a finite time >= 0", state.time));
    }
    model.check_finite(state).map_err(|e| e.to_string())?;
    for (body, s) in model.deformables.iter().zip(&state.deformables) {
        if let Some(e) = s.activations.iter().position(|a| !(0.0..=1.0).contains(a)) {
            return Err(format!(
                "body '{}': element {e} has activation {}, outside [0, 1]",
                body.name, s.activations[e]
            ));
        }
    }
    for (body, s) in model.rigid_bodies.iter().zip(&state.rigid) {
        let q = <Dim<D> as crate::rigid::RigidSpace<D>>::quaternion_wxyz(&s.orientation);
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        // Renormalised every step: 1 to rounding (NaN fails too).
        if (norm - 1.0).abs() > 1e-9 || norm.is_nan() {
            return Err(format!(
                "rigid body '{}': its orientation {q:?} is not a unit quaternion (norm {norm})",
                body.name
            ));
        }
    }
    Ok(())
}

fn read_payload<const D: usize>(
    r: &mut impl Read,
    model: &Model<D>,
) -> Result<Checkpoint<D>, String>
where
    Dim<D>: Spatial<D>,
{
    let fail = read_failure;
    expect_tag(r, TAG, "piola checkpoint").map_err(fail)?;
    let dimension = read_u64(r).map_err(fail)?;
    if dimension != D as u64 {
        return Err(format!("a {dimension}D checkpoint for a {D}D scene"));
    }
    let mut differ = Vec::new();
    for (part, expected) in PARTS.iter().zip(fingerprint(model)) {
        if read_u64(r).map_err(fail)? != expected as u64 {
            differ.push(*part);
        }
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
    // After the shapes, whose mismatch says more than a fingerprint's.
    if !differ.is_empty() {
        return Err(format!(
            "the checkpoint was saved from a different scene: {} differ",
            differ.join("; ")
        ));
    }
    let contact = read_carry(r, model)?;
    Ok(Checkpoint {
        frame,
        steps,
        contact,
        state: State {
            time,
            deformables,
            rigid,
        },
    })
}
