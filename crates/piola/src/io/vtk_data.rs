//! The encodings of VTK XML data arrays: `format="binary"` (base64 text in
//! the tag) and `format="appended"` (raw or base64 bytes in
//! `<AppendedData>`), each a size header (UInt32 or UInt64, the file's
//! `header_type`) followed by the values, or, with
//! `compressor="vtkZLibDataCompressor"`, a block header
//! `[blocks, block size, last block size, compressed sizes...]` followed by
//! the zlib-compressed blocks. Decoding for the `.vtu` reader, encoding
//! (zlib, UInt64 headers) for the writer.

use std::io::{self, Read, Write};

use base64::engine::general_purpose::STANDARD;
use base64::write::EncoderWriter;
use base64::Engine;
use flate2::read::ZlibDecoder;
use flate2::{Compress, Compression, FlushCompress, Status};
use rayon::prelude::*;

/// VTK's scalar types of data arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    Int8,
    Int16,
    Int32,
    Int64,
    UInt8,
    UInt16,
    UInt32,
    UInt64,
    Float32,
    Float64,
}

impl Scalar {
    /// The `type` attribute's value (VTK also accepts the old C names).
    pub(crate) fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "Int8" | "char" => Self::Int8,
            "Int16" | "short" => Self::Int16,
            "Int32" | "int" => Self::Int32,
            "Int64" | "long" | "vtkIdType" => Self::Int64,
            "UInt8" | "unsigned_char" => Self::UInt8,
            "UInt16" | "unsigned_short" => Self::UInt16,
            "UInt32" | "unsigned_int" => Self::UInt32,
            "UInt64" | "unsigned_long" => Self::UInt64,
            "Float32" | "float" => Self::Float32,
            "Float64" | "double" => Self::Float64,
            _ => return None,
        })
    }

    pub(crate) fn bytes(self) -> usize {
        match self {
            Self::Int8 | Self::UInt8 => 1,
            Self::Int16 | Self::UInt16 => 2,
            Self::Int32 | Self::UInt32 | Self::Float32 => 4,
            Self::Int64 | Self::UInt64 | Self::Float64 => 8,
        }
    }

    pub(crate) fn is_integer(self) -> bool {
        !matches!(self, Self::Float32 | Self::Float64)
    }
}

/// How a file's binary arrays are laid out, from its `<VTKFile>` tag.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub header_u64: bool,
    pub big_endian: bool,
    pub zlib: bool,
}

impl Layout {
    /// From the root's `header_type`, `byte_order` and `compressor`.
    pub(crate) fn of(attribute: impl Fn(&str) -> Option<String>) -> Result<Self, String> {
        let header_u64 = match attribute("header_type").as_deref() {
            None | Some("UInt32") => false,
            Some("UInt64") => true,
            Some(other) => return Err(format!("header_type=\"{other}\" is not UInt32 or UInt64")),
        };
        let big_endian = match attribute("byte_order").as_deref() {
            None | Some("LittleEndian") => false,
            Some("BigEndian") => true,
            Some(other) => {
                return Err(format!(
                    "byte_order=\"{other}\" is not LittleEndian or BigEndian"
                ))
            }
        };
        let zlib = match attribute("compressor").as_deref() {
            None | Some("") => false,
            Some("vtkZLibDataCompressor") => true,
            Some(other) => {
                return Err(format!(
                    "compressor=\"{other}\" is not supported: only vtkZLibDataCompressor (zlib); \
                     write the file with zlib or without compression"
                ))
            }
        };
        Ok(Self {
            header_u64,
            big_endian,
            zlib,
        })
    }

    fn word(self) -> usize {
        if self.header_u64 {
            8
        } else {
            4
        }
    }

    /// The header word at index `k` of `bytes`, if it is there.
    fn header(self, bytes: &[u8], k: usize) -> Option<u64> {
        let w = self.word();
        let b = bytes.get(k * w..(k + 1) * w)?;
        Some(
            b.iter()
                .enumerate()
                .fold(0u64, |v, (i, &x)| match self.big_endian {
                    true => v << 8 | x as u64,
                    false => v | (x as u64) << (8 * i),
                }),
        )
    }

    /// One array's values from `bytes`, which begin with its header; the
    /// values' bytes and how many bytes of `bytes` the array took.
    pub(crate) fn unpack(self, bytes: &[u8]) -> Result<(Vec<u8>, usize), String> {
        let truncated =
            || "the binary data ends inside the array (truncated or corrupt)".to_string();
        let w = self.word();
        if !self.zlib {
            let n = self.header(bytes, 0).ok_or_else(truncated)? as usize;
            let data = bytes.get(w..w.saturating_add(n)).ok_or_else(truncated)?;
            return Ok((data.to_vec(), w + n));
        }
        let word = |k| self.header(bytes, k).ok_or_else(truncated);
        let (blocks, block, last) = (word(0)? as usize, word(1)? as usize, word(2)? as usize);
        if blocks > bytes.len() / w {
            return Err(format!(
                "a compressed array declares {blocks} blocks, more than its data holds (corrupt?)"
            ));
        }
        let mut at = (3 + blocks) * w;
        let mut data = Vec::new();
        for k in 0..blocks {
            let size = word(3 + k)? as usize;
            let expected = if k + 1 == blocks && last != 0 {
                last
            } else {
                block
            };
            let compressed = bytes
                .get(at..at.saturating_add(size))
                .ok_or_else(truncated)?;
            let before = data.len();
            ZlibDecoder::new(compressed)
                .take(expected as u64 + 1)
                .read_to_end(&mut data)
                .map_err(|e| {
                    format!("compressed block {k} does not inflate: {e} (corrupt data)")
                })?;
            if data.len() - before != expected {
                return Err(format!(
                    "compressed block {k} inflates to {} bytes, its header says {expected} (corrupt data)",
                    data.len() - before
                ));
            }
            at += size;
        }
        Ok((data, at))
    }

    /// The values of `bytes` (of type `scalar`) as integers, or `None` if
    /// one does not fit an i64.
    pub(crate) fn integers(self, scalar: Scalar, bytes: &[u8]) -> Option<Vec<i64>> {
        self.numbers(scalar, bytes, |raw, s| match s {
            Scalar::Int8 => Some(raw as u8 as i8 as i64),
            Scalar::Int16 => Some(raw as u16 as i16 as i64),
            Scalar::Int32 => Some(raw as u32 as i32 as i64),
            Scalar::Int64 => Some(raw as i64),
            Scalar::Float32 | Scalar::Float64 => None,
            _ => i64::try_from(raw).ok(),
        })
    }

    /// The values of `bytes` (of type `scalar`) as f64.
    pub(crate) fn floats(self, scalar: Scalar, bytes: &[u8]) -> Vec<f64> {
        self.numbers(scalar, bytes, |raw, s| {
            Some(match s {
                Scalar::Float32 => f32::from_bits(raw as u32) as f64,
                Scalar::Float64 => f64::from_bits(raw),
                Scalar::Int8 => raw as u8 as i8 as f64,
                Scalar::Int16 => raw as u16 as i16 as f64,
                Scalar::Int32 => raw as u32 as i32 as f64,
                Scalar::Int64 => raw as i64 as f64,
                _ => raw as f64,
            })
        })
        .expect("every value converts")
    }

    /// Each value's bytes as an unsigned word, converted by `convert`.
    fn numbers<T>(
        self,
        scalar: Scalar,
        bytes: &[u8],
        convert: impl Fn(u64, Scalar) -> Option<T>,
    ) -> Option<Vec<T>> {
        bytes
            .chunks_exact(scalar.bytes())
            .map(|b| {
                let raw = b
                    .iter()
                    .enumerate()
                    .fold(0u64, |v, (i, &x)| match self.big_endian {
                        true => v << 8 | x as u64,
                        false => v | (x as u64) << (8 * i),
                    });
                convert(raw, scalar)
            })
            .collect()
    }
}

/// Decodes base64 text that may be several padded pieces one after the
/// other (VTK encodes a compressed array's header and its blocks apart).
pub(crate) fn base64_pieces(text: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut rest = text;
    while !rest.is_empty() {
        // A piece ends after its padding, or at the end of the text.
        let end = match rest.iter().position(|&b| b == b'=') {
            Some(p) => p + rest[p..].iter().take_while(|&&b| b == b'=').count(),
            None => rest.len(),
        };
        STANDARD
            .decode_vec(&rest[..end], &mut out)
            .map_err(|e| format!("invalid base64 data: {e}"))?;
        rest = &rest[end..];
    }
    Ok(out)
}

/// A value of a data array: its VTK type, text and little-endian bytes.
pub(crate) trait Value: Copy + Send + Sync {
    const TYPE: &'static str;
    fn text(self, w: &mut impl Write) -> io::Result<()>;
    fn bytes(self, out: &mut Vec<u8>);
}

impl Value for f64 {
    const TYPE: &'static str = "Float64";
    fn text(self, w: &mut impl Write) -> io::Result<()> {
        write!(w, "{self:e} ")
    }
    fn bytes(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Integer arrays are written as `$t` (the reader of any VTK tool).
macro_rules! integer_value {
    ($t:ty, $name:literal) => {
        impl Value for $t {
            const TYPE: &'static str = $name;
            fn text(self, w: &mut impl Write) -> io::Result<()> {
                write!(w, "{self} ")
            }
            fn bytes(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
integer_value!(i32, "Int32");
integer_value!(i64, "Int64");
integer_value!(u8, "UInt8");

/// Bytes per compressed block, as VTK writes them.
const BLOCK: usize = 1 << 15;

/// Writes `values` as the text of a `format="binary"` array of a file with
/// `header_type="UInt64"` and `compressor="vtkZLibDataCompressor"`: the
/// base64 block header, then the base64 zlib blocks (each block's bytes
/// made and compressed in parallel; the output does not depend on the
/// thread count).
pub(crate) fn write_compressed<T: Value>(w: &mut impl Write, values: &[T]) -> io::Result<()> {
    // Value sizes (1, 4, 8 bytes) divide the block size.
    let per_block = BLOCK / size_of::<T>();
    let blocks: Vec<Vec<u8>> = values
        .par_chunks(per_block)
        .map_init(
            || (Compress::new(Compression::fast(), true), Vec::new()),
            |(z, bytes), chunk| {
                bytes.clear();
                chunk.iter().for_each(|v| v.bytes(bytes));
                deflate_block(z, bytes)
            },
        )
        .collect::<io::Result<_>>()?;
    let last = size_of_val(values) % BLOCK;
    let mut header = Vec::with_capacity(8 * (3 + blocks.len()));
    for v in [blocks.len(), BLOCK, last]
        .into_iter()
        .chain(blocks.iter().map(Vec::len))
    {
        header.extend_from_slice(&(v as u64).to_le_bytes());
    }
    w.write_all(STANDARD.encode(&header).as_bytes())?;
    // The blocks as one base64 stream, encoded as they are written.
    let mut encoder = EncoderWriter::new(w, &STANDARD);
    for block in &blocks {
        encoder.write_all(block)?;
    }
    encoder.finish().map(|_| ())
}

/// `chunk` as one zlib stream, by compressor `z` (reset first: one
/// compressor serves many blocks, its tables allocated once).
fn deflate_block(z: &mut Compress, chunk: &[u8]) -> io::Result<Vec<u8>> {
    z.reset();
    // Deflate's worst case is 5 bytes per 16 KiB stored block over the input.
    let mut out = Vec::with_capacity(chunk.len() + chunk.len() / 1024 + 64);
    loop {
        let read = z.total_in() as usize;
        let status = z
            .compress_vec(&chunk[read..], &mut out, FlushCompress::Finish)
            .map_err(io::Error::other)?;
        match status {
            Status::StreamEnd => return Ok(out),
            Status::Ok | Status::BufError => out.reserve(out.capacity().max(64)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(header_u64: bool, zlib: bool) -> Layout {
        Layout {
            header_u64,
            big_endian: false,
            zlib,
        }
    }

    #[test]
    fn compressed_arrays_round_trip_across_block_boundaries() {
        for n in [0usize, 1, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 17] {
            let data: Vec<u8> = (0..n).map(|i| (i * 7 % 251) as u8).collect();
            let mut text = Vec::new();
            write_compressed(&mut text, &data).unwrap();
            let bytes = base64_pieces(&text).unwrap();
            let (back, used) = layout(true, true).unpack(&bytes).unwrap();
            assert_eq!(back, data, "{n} bytes");
            assert_eq!(used, bytes.len());
        }
    }

    #[test]
    fn base64_pieces_join_separately_padded_parts() {
        let joined = [STANDARD.encode([1u8, 2, 3, 4]), STANDARD.encode([5u8])].concat();
        assert_eq!(base64_pieces(joined.as_bytes()).unwrap(), [1, 2, 3, 4, 5]);
        let whole = STANDARD.encode([1u8, 2, 3, 4, 5]);
        assert_eq!(base64_pieces(whole.as_bytes()).unwrap(), [1, 2, 3, 4, 5]);
        assert!(base64_pieces(b"AA*A").is_err());
    }

    #[test]
    fn an_uncompressed_array_is_its_size_then_its_values() {
        let mut bytes = 8u32.to_le_bytes().to_vec();
        bytes.extend_from_slice(&(-2.5f64).to_le_bytes());
        bytes.extend_from_slice(b"next");
        let l = layout(false, false);
        let (data, used) = l.unpack(&bytes).unwrap();
        assert_eq!((l.floats(Scalar::Float64, &data), used), (vec![-2.5], 12));
        let big = Layout {
            big_endian: true,
            ..l
        };
        let ints = big
            .integers(Scalar::Int16, &[0xff, 0xfe, 0x01, 0x00])
            .unwrap();
        assert_eq!(ints, [-2, 256]);
        assert!(l.unpack(&bytes[..10]).is_err());
    }

    #[test]
    fn a_corrupt_compressed_block_is_an_error_not_a_panic() {
        let mut text = Vec::new();
        write_compressed(&mut text, &[9u8; 1000]).unwrap();
        let mut bytes = base64_pieces(&text).unwrap();
        let n = bytes.len();
        bytes[n - 6] ^= 0x55;
        let e = layout(true, true).unpack(&bytes).unwrap_err();
        assert!(e.contains("compressed block 0"), "{e}");
    }
}
