//! STL closed surfaces, ASCII and binary, the mesher's other input. A file
//! is binary when its length is exactly 84 + 50 n bytes for the n triangles
//! its header declares (binary headers may start with "solid" too), else
//! ASCII if it starts with `solid`. STL stores every triangle with its own
//! corners: corners with bit-identical coordinates are welded into one
//! vertex. Stored facet normals are ignored; orientation comes from the
//! corner order (counter-clockwise seen from outside).

use std::collections::HashMap;
use std::io::{self, BufReader, Cursor, Read, Write};

use super::obj::surface;
use super::text::{clip, error_at, Source, Text};
use crate::dim::Vector;
use crate::error::{PiolaError, Result};
use crate::geometry::SurfaceMesh;

/// Welds triangle corners by their exact coordinates.
struct Welder {
    index: HashMap<[u64; 3], u32>,
    vertices: Vec<Vector<3>>,
}

impl Welder {
    fn vertex(&mut self, p: Vector<3>) -> u32 {
        // +0.0 and -0.0 are the same point.
        let key = [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f64::to_bits);
        *self.index.entry(key).or_insert_with(|| {
            self.vertices.push(p);
            self.vertices.len() as u32 - 1
        })
    }
}

/// Reads an ASCII or binary `.stl` file as a closed surface.
pub fn read_stl(bytes: &[u8], file: &str) -> Result<SurfaceMesh<3>> {
    read_stl_from(Source::bytes(bytes), file)
}

/// Reads STL as it streams: binary in 50-byte records, ASCII a line at a
/// time, so an error is found when its record or line is read.
pub(crate) fn read_stl_from(source: Source<'_>, file: &str) -> Result<SurfaceMesh<3>> {
    let mut welder = Welder {
        index: HashMap::new(),
        vertices: Vec::new(),
    };
    let mut faces = Vec::new();
    let (mut reader, len) = source.into_parts();
    let cannot_read = |e: io::Error| PiolaError::InvalidInput(format!("{file}: cannot read: {e}"));
    let mut header = Vec::with_capacity(84);
    (&mut reader)
        .take(84)
        .read_to_end(&mut header)
        .map_err(cannot_read)?;
    let declared = (header.len() == 84)
        .then(|| u32::from_le_bytes([header[80], header[81], header[82], header[83]]));
    if let Some(n) = declared.filter(|&n| len == 84 + 50 * n as u64) {
        let mut record = [0u8; 50];
        for t in 0..n as usize {
            reader.read_exact(&mut record).map_err(cannot_read)?;
            let float = |k: usize| {
                let b = &record[4 * k..4 * k + 4];
                f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64
            };
            for c in 0..3 {
                // Floats 0..3 are the stored normal; the corners follow.
                let p = Vector::<3>::new(float(3 + 3 * c), float(4 + 3 * c), float(5 + 3 * c));
                if !p.iter().all(|v| v.is_finite()) {
                    return Err(PiolaError::InvalidInput(format!(
                        "{file}: triangle {t} (byte {}): corner coordinates are not finite",
                        84 + 50 * t
                    )));
                }
                faces.push(welder.vertex(p));
            }
        }
        return surface(welder.vertices, faces, file, &|f| {
            format!("triangle {f} (byte {})", 84 + 50 * f)
        });
    }
    let start = header
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(header.len());
    // Text cut by the end of the header is left to the ASCII reader to judge.
    let head = &header[start..];
    if !(head.starts_with(b"solid") || b"solid".starts_with(head)) {
        let declared = match declared {
            Some(n) => format!(
                "its header declares {n} triangles, which take {} bytes",
                84 + 50 * n as u64
            ),
            None => "it is shorter than the 84-byte binary header".to_string(),
        };
        return Err(error_at(
            file,
            1,
            format!(
                "neither ASCII STL (which starts with 'solid') nor binary STL: the file has {len} bytes and {declared}"
            ),
        ));
    }
    let rest = Cursor::new(header).chain(reader);
    let mut t = Text::new(Source::new(BufReader::new(rest), len), file, None);
    let mut face_lines = Vec::new();
    let line = t.keyword("solid")?;
    skip_name(&mut t, line)?;
    loop {
        let (kw, line) = t.next("'facet' or 'endsolid'")?;
        let facet = match kw {
            "facet" => true,
            "endsolid" => false,
            other => {
                return Err(error_at(
                    file,
                    line,
                    format!("expected 'facet' or 'endsolid', found '{}'", clip(other)),
                ))
            }
        };
        if facet {
            t.keyword("normal")?;
            for _ in 0..3 {
                t.next("normal component")?;
            }
            t.keyword("outer")?;
            t.keyword("loop")?;
            for _ in 0..3 {
                t.keyword("vertex")?;
                let p =
                    Vector::<3>::new(t.f64("vertex x")?, t.f64("vertex y")?, t.f64("vertex z")?);
                faces.push(welder.vertex(p));
            }
            t.keyword("endloop")?;
            t.keyword("endfacet")?;
            face_lines.push(line);
        } else {
            // The name after endsolid, if any; then the end or another solid.
            skip_name(&mut t, line)?;
            if t.at_end() {
                break;
            }
            let line = t.keyword("solid")?;
            skip_name(&mut t, line)?;
        }
    }
    surface(welder.vertices, faces, file, &|f| {
        format!("facet {f} (line {})", face_lines[f])
    })
}

/// Skips a solid's name: the rest of the line of its keyword at `line`.
fn skip_name(t: &mut Text, line: usize) -> Result<()> {
    if !t.at_end() && t.line_number() == line {
        t.skip_line("the solid name")?;
    }
    Ok(())
}

/// Writes a surface as ASCII STL.
pub fn write_stl_ascii(w: &mut impl Write, surface: &SurfaceMesh<3>) -> io::Result<()> {
    writeln!(w, "solid piola")?;
    for f in 0..surface.face_count() {
        let n = surface.face_normal(f);
        writeln!(w, "facet normal {:e} {:e} {:e}\nouter loop", n.x, n.y, n.z)?;
        for &v in surface.face(f) {
            let p = surface.vertices()[v as usize];
            writeln!(w, "vertex {:e} {:e} {:e}", p.x, p.y, p.z)?;
        }
        writeln!(w, "endloop\nendfacet")?;
    }
    writeln!(w, "endsolid piola")
}

/// Writes a surface as binary STL (coordinates rounded to f32).
pub fn write_stl_binary(w: &mut impl Write, surface: &SurfaceMesh<3>) -> io::Result<()> {
    let mut header = [0u8; 80];
    header[..15].copy_from_slice(b"binary by piola");
    w.write_all(&header)?;
    w.write_all(&(surface.face_count() as u32).to_le_bytes())?;
    for f in 0..surface.face_count() {
        let n = surface.face_normal(f);
        let mut floats = vec![n.x, n.y, n.z];
        for &v in surface.face(f) {
            floats.extend(surface.vertices()[v as usize].iter());
        }
        for x in floats {
            w.write_all(&(x as f32).to_le_bytes())?;
        }
        w.write_all(&[0, 0])?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::read_stl_from;
    use crate::io::text::stream::{gigabyte_source, NEAR_THE_START};

    #[test]
    fn an_error_near_the_start_of_a_gigabyte_stl_is_found_after_reading_its_start() {
        // ASCII: the second line is wrong.
        let (source, taken) = gigabyte_source(b"solid big\nfacet nromal 0 0 1\n", b' ');
        let e = read_stl_from(source, "big.stl").unwrap_err().to_string();
        assert!(
            e.contains("big.stl:2: expected 'normal', found 'nromal'"),
            "{e}"
        );
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
        // Binary: 1 GiB is 84 + 50 n bytes for no whole n, so it is not
        // binary, and its header does not start with 'solid'.
        let (source, taken) = gigabyte_source(&[0; 84], 0);
        let e = read_stl_from(source, "big.stl").unwrap_err().to_string();
        assert!(e.contains("neither ASCII STL"), "{e}");
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
    }

    #[test]
    fn a_binary_stl_is_read_in_records_up_to_its_first_bad_triangle() {
        // 2^24 triangles of which the first has a NaN corner.
        let n: u32 = 1 << 24;
        let mut head = vec![0u8; 80];
        head.extend(n.to_le_bytes());
        head.extend([0u8; 12]);
        head.extend(f32::NAN.to_le_bytes());
        let head: &'static [u8] = head.leak();
        let (reader, _, taken) = crate::io::text::stream::gigabyte(head, 0);
        let len = 84 + 50 * n as u64;
        let source = crate::io::text::Source::new(reader, len);
        let e = read_stl_from(source, "big.stl").unwrap_err().to_string();
        assert!(
            e.contains("big.stl: triangle 0 (byte 84): corner coordinates are not finite"),
            "{e}"
        );
        assert!(taken.get() <= NEAR_THE_START, "read {} bytes", taken.get());
    }
}
