//! The colour bar at the right edge of a picture: the colour map from the
//! stress range's minimum (bottom) to its maximum (top), labelled with both
//! in a built-in 3x5 pixel font.

use super::colour_map::viridis;
use super::image::Image;
use super::raster::to_byte;
use super::StressRange;

const TEXT: [u8; 3] = [40, 40, 48];
const FRAME: [u8; 3] = [60, 60, 70];

/// Where the bar and its labels go in an image of the given size.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourBar {
    max_label: String,
    min_label: String,
    /// Pixels per font pixel.
    scale: u32,
    bar_x: u32,
    bar_width: u32,
    bar_top: u32,
    bar_bottom: u32,
    /// Columns taken from the right edge of the image.
    reserved_width: u32,
}

impl ColourBar {
    pub fn layout(range: &StressRange, width: u32, height: u32) -> Self {
        let (max_label, min_label) = (stress_label(range.max), stress_label(range.min));
        let scale = (height / 200).max(1);
        let margin = 4 * scale;
        let label_width = max_label.len().max(min_label.len()) as u32 * GLYPH_ADVANCE * scale;
        let bar_width = 5 * scale;
        let reserved_width = (margin + bar_width + margin + label_width + margin).min(width / 2);
        let bar_x = width - reserved_width + margin;
        Self {
            max_label,
            min_label,
            scale,
            bar_x,
            bar_width,
            bar_top: height / 8,
            bar_bottom: height - height / 8,
            reserved_width,
        }
    }

    /// Columns at the right edge that the scene should leave free.
    pub fn reserved_width(&self) -> u32 {
        self.reserved_width
    }

    pub fn draw(&self, image: &mut Image) {
        let x_end = (self.bar_x + self.bar_width).min(image.width());
        let rows = (self.bar_bottom - self.bar_top).max(1);
        for y in self.bar_top..self.bar_bottom.min(image.height()) {
            let t = (self.bar_bottom - 1 - y) as f64 / (rows - 1).max(1) as f64;
            let colour = viridis(t).map(to_byte);
            for x in self.bar_x..x_end {
                image.set_pixel(x, y, colour);
            }
        }
        self.draw_frame(image, x_end);
        let label_x = x_end + 4 * self.scale;
        draw_text(image, &self.max_label, label_x, self.bar_top, self.scale);
        let min_y = self.bar_bottom.saturating_sub(GLYPH_ROWS * self.scale);
        draw_text(image, &self.min_label, label_x, min_y, self.scale);
    }

    fn draw_frame(&self, image: &mut Image, x_end: u32) {
        let (left, top) = (self.bar_x.saturating_sub(1), self.bar_top.saturating_sub(1));
        let (right, bottom) = (x_end, self.bar_bottom);
        let (width, height) = (image.width(), image.height());
        let inside = |x: u32, y: u32| x < width && y < height;
        for x in left..=right {
            for y in [top, bottom] {
                if inside(x, y) {
                    image.set_pixel(x, y, FRAME);
                }
            }
        }
        for y in top..=bottom {
            for x in [left, right] {
                if inside(x, y) {
                    image.set_pixel(x, y, FRAME);
                }
            }
        }
    }
}

/// A stress in pascals with three significant digits: "0 Pa", "1.25e5 Pa".
fn stress_label(pascals: f64) -> String {
    if pascals == 0.0 {
        "0 Pa".to_string()
    } else {
        format!("{pascals:.2e} Pa")
    }
}

const GLYPH_ROWS: u32 = 5;
/// Glyph width plus one column of spacing.
const GLYPH_ADVANCE: u32 = 4;

/// Rows of a 3x5 glyph, most significant of the three bits on the left.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        'e' => [0b000, 0b011, 0b111, 0b100, 0b011],
        'P' => [0b110, 0b101, 0b110, 0b100, 0b100],
        'a' => [0b000, 0b110, 0b011, 0b101, 0b011],
        _ => [0; 5],
    }
}

/// Draws text with its top-left corner at (x, y), clipped to the image.
fn draw_text(image: &mut Image, text: &str, x: u32, y: u32, scale: u32) {
    for (i, c) in text.chars().enumerate() {
        let left = x + i as u32 * GLYPH_ADVANCE * scale;
        for (row, bits) in glyph(c).iter().enumerate() {
            for column in 0..3u32 {
                if bits & (0b100 >> column) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (px, py) = (left + column * scale + dx, y + row as u32 * scale + dy);
                        if px < image.width() && py < image.height() {
                            image.set_pixel(px, py, TEXT);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::colour_map::VIRIDIS;

    #[test]
    fn labels_use_only_glyphs_the_font_has() {
        for value in [0.0, 1.0, 123456.0, 2.5e-3, -7.0e9] {
            let label = stress_label(value);
            assert!(
                label.chars().all(|c| c == ' ' || glyph(c) != [0; 5]),
                "{label}"
            );
        }
        assert_eq!(stress_label(125000.0), "1.25e5 Pa");
    }

    #[test]
    fn bar_runs_from_the_minimum_colour_at_the_bottom_to_the_maximum_at_the_top() {
        let range = StressRange::new(0.0, 1.0e5);
        let mut image = Image::new(400, 300, [255; 3]);
        let bar = ColourBar::layout(&range, 400, 300);
        bar.draw(&mut image);
        let x = bar.bar_x + bar.bar_width / 2;
        assert_eq!(image.pixel(x, bar.bar_top), VIRIDIS[VIRIDIS.len() - 1]);
        assert_eq!(image.pixel(x, bar.bar_bottom - 1), VIRIDIS[0]);
        // Some label pixels are drawn right of the bar.
        let label_pixels = (bar.bar_x + bar.bar_width..400)
            .flat_map(|x| (bar.bar_top..bar.bar_top + 5).map(move |y| (x, y)))
            .filter(|&(x, y)| image.pixel(x, y) == TEXT)
            .count();
        assert!(label_pixels > 10);
    }
}
