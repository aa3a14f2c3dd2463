//! The colour bar at the right edge of a picture: the colour map from the
//! stress range's minimum (bottom) to its maximum (top), titled with the
//! quantity and its unit and ticked at both ends and the middle, in DejaVu
//! Sans (the `dejavu` crate) rasterised by `ab_glyph`. An end that the
//! data pass is marked clipped: "≥ max" (or "≤ min") and the data's extreme.

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};

use super::colour_map::viridis;
use super::image::Image;
use super::raster::to_byte;
use super::StressRange;

const TEXT: [u8; 3] = [40, 40, 48];
const FRAME: [u8; 3] = [60, 60, 70];
/// The quantity the deformables are coloured by, and its unit.
const TITLE: [&str; 2] = ["von Mises", "stress (Pa)"];

/// Where the bar and its labels go in an image of the given size.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourBar {
    /// Tick labels with the row they mark: top, middle, bottom.
    ticks: [(String, u32); 3],
    /// Under the top label and over the bottom one: the data's extreme
    /// where it passes that end of the range.
    clipped: [Option<String>; 2],
    /// Font size (pixels per em).
    px: f32,
    bar_x: u32,
    bar_width: u32,
    bar_top: u32,
    bar_bottom: u32,
    /// Columns taken from the right edge of the image.
    reserved_width: u32,
}

/// DejaVu Sans, embedded in the binary.
fn font() -> FontRef<'static> {
    FontRef::try_from_slice(dejavu::sans::regular()).expect("DejaVu Sans is a valid font")
}

impl ColourBar {
    /// The bar for `range`; `data`, the span of the stresses drawn (where
    /// known), marks the ends it passes as clipped.
    pub fn layout(
        range: &StressRange,
        data: Option<&StressRange>,
        width: u32,
        height: u32,
    ) -> Self {
        let px = (height as f32 / 36.0).clamp(10.0, 28.0);
        let line = (1.25 * px).ceil() as u32;
        let margin = (px / 2.0).ceil() as u32;
        let above = data.filter(|d| d.max > range.max).map(|d| d.max);
        let below = data.filter(|d| d.min < range.min).map(|d| d.min);
        let bar_top = (height / 8).max(margin + 3 * line);
        let bar_bottom = height - height / 8;
        let ticks = [
            (bound_label(range.max, above.map(|_| "≥ ")), bar_top),
            (
                stress_label(0.5 * (range.min + range.max)),
                (bar_top + bar_bottom) / 2,
            ),
            (bound_label(range.min, below.map(|_| "≤ ")), bar_bottom - 1),
        ];
        let clipped = [
            above.map(|v| format!("(max {})", stress_label(v))),
            below.map(|v| format!("(min {})", stress_label(v))),
        ];
        let font = font();
        let widest = ticks
            .iter()
            .map(|t| t.0.as_str())
            .chain(clipped.iter().flatten().map(String::as_str))
            .map(|t| text_width(&font, px, t))
            .fold(0.0f32, f32::max)
            .ceil() as u32;
        let title = TITLE
            .iter()
            .map(|t| text_width(&font, px, t))
            .fold(0.0f32, f32::max)
            .ceil() as u32;
        let bar_width = (px / 2.0).ceil() as u32;
        let tick = margin;
        let reserved_width =
            (margin + (bar_width + tick + margin + widest).max(title) + margin).min(width / 2);
        Self {
            ticks,
            clipped,
            px,
            bar_x: width - reserved_width + margin,
            bar_width,
            bar_top,
            bar_bottom,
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
        let font = font();
        let line = 1.25 * self.px;
        for (k, title) in TITLE.iter().enumerate() {
            let y = self.bar_top as f32 - (TITLE.len() - k) as f32 * line - 0.5 * line;
            draw_text(image, &font, self.px, title, self.bar_x as f32, y);
        }
        let tick_end = x_end + (self.px / 2.0).ceil() as u32;
        let label_x = (tick_end + (self.px / 3.0).ceil() as u32) as f32;
        for (k, (label, y)) in self.ticks.iter().enumerate() {
            for x in x_end..tick_end.min(image.width()) {
                if *y < image.height() {
                    image.set_pixel(x, *y, FRAME);
                }
            }
            // The top label hangs from its tick, the bottom one stands on
            // it, the middle one is centred.
            let top = *y as f32 - [0.0, 0.5, 1.0][k] * line;
            draw_text(image, &font, self.px, label, label_x, top);
        }
        if let Some(note) = &self.clipped[0] {
            draw_text(
                image,
                &font,
                self.px,
                note,
                label_x,
                self.bar_top as f32 + line,
            );
        }
        if let Some(note) = &self.clipped[1] {
            let top = self.bar_bottom as f32 - 2.0 * line;
            draw_text(image, &font, self.px, note, label_x, top);
        }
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

/// A stress with three significant digits: "0", "1.25e5".
fn stress_label(pascals: f64) -> String {
    if pascals == 0.0 {
        "0".to_string()
    } else {
        format!("{pascals:.2e}")
    }
}

/// An end of the range, with `clipped` before it ("≥ ") where the data pass it.
fn bound_label(pascals: f64, clipped: Option<&str>) -> String {
    format!("{}{}", clipped.unwrap_or(""), stress_label(pascals))
}

/// The advance width of `text` at `px` pixels per em, kerning included.
fn text_width(font: &FontRef<'_>, px: f32, text: &str) -> f32 {
    let scaled = font.as_scaled(PxScale::from(px));
    let mut width = 0.0;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            width += scaled.kern(p, id);
        }
        width += scaled.h_advance(id);
        previous = Some(id);
    }
    width
}

/// Draws `text` with its line's top-left corner at (x, y), anti-aliased
/// (each pixel blended towards the text colour by its coverage) and
/// clipped to the image.
fn draw_text(image: &mut Image, font: &FontRef<'_>, px: f32, text: &str, x: f32, y: f32) {
    let scaled = font.as_scaled(PxScale::from(px));
    let baseline = y + scaled.ascent();
    let (mut caret, mut previous) = (x, None);
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(px, point(caret, baseline));
        if let Some(outline) = font.outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                let (px, py) = (bounds.min.x + gx as f32, bounds.min.y + gy as f32);
                if px < 0.0 || py < 0.0 {
                    return;
                }
                let (px, py) = (px as u32, py as u32);
                if px < image.width() && py < image.height() {
                    let under = image.pixel(px, py);
                    let c = coverage.clamp(0.0, 1.0);
                    let blended = std::array::from_fn(|k| {
                        (f32::from(under[k]) * (1.0 - c) + f32::from(TEXT[k]) * c).round() as u8
                    });
                    image.set_pixel(px, py, blended);
                }
            });
        }
        caret += scaled.h_advance(id);
        previous = Some(id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::colour_map::VIRIDIS;

    #[test]
    fn every_label_character_is_in_the_font() {
        let font = font();
        let range = StressRange::new(-7.0e9, 123456.0);
        let data = StressRange::new(-8.0e9, 2.5e6);
        let bar = ColourBar::layout(&range, Some(&data), 400, 300);
        let labels = bar
            .ticks
            .iter()
            .map(|t| t.0.clone())
            .chain(bar.clipped.iter().flatten().cloned());
        for label in labels.chain(TITLE.iter().map(|t| t.to_string())) {
            assert!(
                label.chars().all(|c| c == ' ' || font.glyph_id(c).0 != 0),
                "{label}"
            );
        }
        assert_eq!(stress_label(125000.0), "1.25e5");
    }

    #[test]
    fn an_end_the_data_pass_is_marked_clipped_with_the_data_extreme() {
        let range = StressRange::new(0.0, 2.0e4);
        let within = ColourBar::layout(&range, Some(&StressRange::new(0.0, 1.5e4)), 400, 300);
        assert_eq!(within.ticks[0].0, "2.00e4");
        assert_eq!(within.clipped, [None, None]);
        let past = ColourBar::layout(&range, Some(&StressRange::new(0.0, 3.8e4)), 400, 300);
        assert_eq!(past.ticks[0].0, "≥ 2.00e4");
        assert_eq!(past.ticks[1].0, "1.00e4");
        assert_eq!(past.ticks[2].0, "0");
        assert_eq!(past.clipped, [Some("(max 3.80e4)".to_string()), None]);
    }

    #[test]
    fn bar_runs_from_the_minimum_colour_at_the_bottom_to_the_maximum_at_the_top() {
        let range = StressRange::new(0.0, 1.0e5);
        let mut image = Image::new(400, 300, [255; 3]);
        let bar = ColourBar::layout(&range, None, 400, 300);
        bar.draw(&mut image);
        let x = bar.bar_x + bar.bar_width / 2;
        assert_eq!(image.pixel(x, bar.bar_top), VIRIDIS[VIRIDIS.len() - 1]);
        assert_eq!(image.pixel(x, bar.bar_bottom - 1), VIRIDIS[0]);
        // Text is drawn right of the bar (the labels) and above it (the
        // title): pixels at least half-way to the text colour.
        let dark = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
            xs.flat_map(|x| ys.clone().map(move |y| (x, y)))
                .filter(|&(x, y)| image.pixel(x, y)[0] < 150)
                .count()
        };
        let label_x = bar.bar_x + bar.bar_width + bar.px.ceil() as u32 + 1;
        assert!(dark(label_x..400, bar.bar_top..bar.bar_top + 12) > 10);
        assert!(dark(bar.bar_x..400, 0..bar.bar_top - 2) > 20);
    }
}
