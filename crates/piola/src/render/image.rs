//! An 8-bit RGB image and its PNG encoding.

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

/// Row-major 8-bit RGB pixels, the top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    /// An image filled with one colour.
    pub fn new(width: u32, height: u32, fill: [u8; 3]) -> Self {
        Self {
            width,
            height,
            rgb: fill.repeat(width as usize * height as usize),
        }
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixel at column x, row y (row 0 is the top).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = self.index(x, y);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    pub fn set_pixel(&mut self, x: u32, y: u32, colour: [u8; 3]) {
        let i = self.index(x, y);
        self.rgb[i..i + 3].copy_from_slice(&colour);
    }

    /// All pixels as R, G, B bytes, row by row.
    pub fn rgb_bytes(&self) -> &[u8] {
        &self.rgb
    }

    fn index(&self, x: u32, y: u32) -> usize {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside a {}x{} image",
            self.width,
            self.height
        );
        3 * (y as usize * self.width as usize + x as usize)
    }
}

/// Writes the image as an 8-bit RGB PNG.
pub fn write_png(path: &Path, image: &Image) -> io::Result<()> {
    let file = BufWriter::new(File::create(path)?);
    let mut encoder = png::Encoder::new(file, image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&image.rgb)?;
    writer.finish()?;
    Ok(())
}
