//! Little-endian binary encoding shared by checkpoints and the frame record:
//! f64 as its IEEE bits (`f64::to_bits`), so every value round-trips exactly.

use std::io::{self, Read, Write};

use crate::dim::{Dim, Spatial, Vector};
use crate::rigid::{RigidBodyState, RigidSpace};

pub fn write_u64(w: &mut impl Write, v: u64) -> io::Result<()> {
    w.write_all(&v.to_le_bytes())
}

pub fn write_f64(w: &mut impl Write, v: f64) -> io::Result<()> {
    write_u64(w, v.to_bits())
}

pub fn write_vectors<const D: usize>(w: &mut impl Write, vs: &[Vector<D>]) -> io::Result<()> {
    for v in vs {
        for &c in v.iter() {
            write_f64(w, c)?;
        }
    }
    Ok(())
}

pub fn write_f64s(w: &mut impl Write, vs: &[f64]) -> io::Result<()> {
    vs.iter().try_for_each(|&v| write_f64(w, v))
}

pub fn read_u64(r: &mut impl Read) -> io::Result<u64> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    Ok(u64::from_le_bytes(b))
}

pub fn read_f64(r: &mut impl Read) -> io::Result<f64> {
    read_u64(r).map(f64::from_bits)
}

pub fn read_vectors<const D: usize>(r: &mut impl Read, n: usize) -> io::Result<Vec<Vector<D>>> {
    (0..n)
        .map(|_| {
            let mut v = Vector::<D>::zeros();
            for k in 0..D {
                v[k] = read_f64(r)?;
            }
            Ok(v)
        })
        .collect()
}

pub fn read_f64s(r: &mut impl Read, n: usize) -> io::Result<Vec<f64>> {
    (0..n).map(|_| read_f64(r)).collect()
}

/// Checks an 8-byte file tag, naming `what` the file should be.
pub fn expect_tag(r: &mut impl Read, tag: &[u8; 8], what: &str) -> io::Result<()> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    if &b == tag {
        Ok(())
    } else {
        Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("not a {what} (wrong file tag)"),
        ))
    }
}

/// f64 values of one rigid-body state: position, orientation, velocity and
/// angular momentum (`2 D + 2` in 2D, `2 D + 7` in 3D).
pub fn rigid_state_len<const D: usize>() -> usize
where
    Dim<D>: Spatial<D>,
{
    2 * D + <Dim<D> as RigidSpace<D>>::ORIENTATION_DIM + <Dim<D> as RigidSpace<D>>::ANGULAR_DIM
}

pub fn write_rigid_state<const D: usize>(
    w: &mut impl Write,
    s: &RigidBodyState<D>,
) -> io::Result<()>
where
    Dim<D>: Spatial<D>,
{
    write_vectors(w, &[s.position])?;
    for i in 0..<Dim<D> as RigidSpace<D>>::ORIENTATION_DIM {
        write_f64(w, Dim::<D>::orientation_component(&s.orientation, i))?;
    }
    write_vectors(w, &[s.velocity])?;
    for i in 0..<Dim<D> as RigidSpace<D>>::ANGULAR_DIM {
        write_f64(w, Dim::<D>::angular_component(&s.angular_momentum, i))?;
    }
    Ok(())
}

pub fn read_rigid_state<const D: usize>(r: &mut impl Read) -> io::Result<RigidBodyState<D>>
where
    Dim<D>: Spatial<D>,
{
    let position = read_vectors::<D>(r, 1)?[0];
    let mut values = |n: usize| {
        (0..n)
            .map(|_| read_f64(r))
            .collect::<io::Result<Vec<f64>>>()
    };
    let q = values(<Dim<D> as RigidSpace<D>>::ORIENTATION_DIM)?;
    let velocity = read_vectors::<D>(r, 1)?[0];
    let l = (0..<Dim<D> as RigidSpace<D>>::ANGULAR_DIM)
        .map(|_| read_f64(r))
        .collect::<io::Result<Vec<f64>>>()?;
    Ok(RigidBodyState {
        position,
        orientation: Dim::<D>::orientation_from_fn(|i| q[i]),
        velocity,
        angular_momentum: Dim::<D>::angular_from_fn(|i| l[i]),
    })
}
