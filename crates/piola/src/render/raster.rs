//! A z-buffered triangle rasteriser over a floating-point colour buffer.
//!
//! Depth is stored as "nearness" `1/z` (z = distance along the view
//! direction; 0 means nothing drawn yet). `1/z` is affine in screen space
//! under a perspective projection, so interpolating it with the screen-space
//! barycentric weights is exact; the larger value is the nearer surface.

use super::image::Image;

/// RGB with channels in [0, 1].
pub type Colour = [f32; 3];

/// A triangle corner in pixel coordinates (x right, y down) with its nearness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenVertex {
    pub x: f64,
    pub y: f64,
    pub nearness: f64,
}

/// Colour and depth buffers of one frame.
#[derive(Debug, Clone)]
pub struct Framebuffer {
    width: usize,
    height: usize,
    colour: Vec<Colour>,
    nearness: Vec<f64>,
}

impl Framebuffer {
    /// A frame with every pixel at `background(y)` (a function of the row,
    /// for gradients) and nothing drawn.
    pub fn new(width: usize, height: usize, background: impl Fn(usize) -> Colour) -> Self {
        let mut colour = Vec::with_capacity(width * height);
        for y in 0..height {
            colour.extend(std::iter::repeat_n(background(y), width));
        }
        Self {
            width,
            height,
            colour,
            nearness: vec![0.0; width * height],
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn colour(&self, x: usize, y: usize) -> Colour {
        self.colour[y * self.width + x]
    }

    /// Writes a pixel if `nearness` is nearer than what is there.
    pub fn plot(&mut self, x: usize, y: usize, nearness: f64, colour: Colour) {
        let i = y * self.width + x;
        if nearness > self.nearness[i] {
            self.nearness[i] = nearness;
            self.colour[i] = colour;
        }
    }

    /// Fills the pixels whose centres lie inside the triangle (either
    /// winding), depth-tested per pixel.
    pub fn fill_triangle(&mut self, corners: [ScreenVertex; 3], colour: Colour) {
        let [a, b, c] = corners;
        let area = edge(a, b, c.x, c.y);
        if area.abs() < 1e-12 || !area.is_finite() {
            return;
        }
        let x_min = a.x.min(b.x).min(c.x).floor().max(0.0);
        let y_min = a.y.min(b.y).min(c.y).floor().max(0.0);
        let x_max = a.x.max(b.x).max(c.x).ceil().min(self.width as f64 - 1.0);
        let y_max = a.y.max(b.y).max(c.y).ceil().min(self.height as f64 - 1.0);
        if x_min > x_max || y_min > y_max {
            return;
        }
        for y in y_min as usize..=y_max as usize {
            let py = y as f64 + 0.5;
            for x in x_min as usize..=x_max as usize {
                let px = x as f64 + 0.5;
                let wa = edge(b, c, px, py) / area;
                let wb = edge(c, a, px, py) / area;
                let wc = 1.0 - wa - wb;
                if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                    continue;
                }
                let nearness = wa * a.nearness + wb * b.nearness + wc * c.nearness;
                self.plot(x, y, nearness, colour);
            }
        }
    }

    /// Averages `factor x factor` blocks into one 8-bit pixel (box filter).
    pub fn downsample(&self, factor: usize) -> Image {
        let (width, height) = (self.width / factor, self.height / factor);
        let mut image = Image::new(width as u32, height as u32, [0, 0, 0]);
        let weight = 1.0 / (factor * factor) as f32;
        for y in 0..height {
            for x in 0..width {
                let mut sum = [0.0f32; 3];
                for sy in 0..factor {
                    for sx in 0..factor {
                        let c = self.colour(x * factor + sx, y * factor + sy);
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                    }
                }
                image.set_pixel(x as u32, y as u32, sum.map(|s| to_byte(s * weight)));
            }
        }
        image
    }
}

/// A [0, 1] channel as a byte.
pub fn to_byte(channel: f32) -> u8 {
    (channel.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Twice the signed area of (a, b, p).
fn edge(a: ScreenVertex, b: ScreenVertex, px: f64, py: f64) -> f64 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: Colour = [1.0, 0.0, 0.0];
    const BLUE: Colour = [0.0, 0.0, 1.0];

    fn triangle(nearness: f64, shift: f64) -> [ScreenVertex; 3] {
        let v = |x: f64, y: f64| ScreenVertex {
            x: x + shift,
            y,
            nearness,
        };
        [v(2.0, 2.0), v(30.0, 4.0), v(10.0, 28.0)]
    }

    #[test]
    fn z_buffer_keeps_the_nearer_triangle_in_either_drawing_order() {
        for near_first in [true, false] {
            let mut frame = Framebuffer::new(32, 32, |_| [1.0; 3]);
            let near = triangle(1.0 / 2.0, 0.0);
            let far = triangle(1.0 / 5.0, 1.0);
            if near_first {
                frame.fill_triangle(near, BLUE);
                frame.fill_triangle(far, RED);
            } else {
                frame.fill_triangle(far, RED);
                frame.fill_triangle(near, BLUE);
            }
            assert_eq!(frame.colour(12, 10), BLUE, "near first: {near_first}");
            // Covered by the far triangle only (it is shifted right by one pixel).
            assert_eq!(frame.colour(30, 4), RED, "near first: {near_first}");
            assert_eq!(frame.colour(30, 30), [1.0; 3]);
        }
    }

    #[test]
    fn depth_is_interpolated_across_the_triangle() {
        // Two triangles that cross: each is nearer on one side.
        let mut frame = Framebuffer::new(40, 10, |_| [1.0; 3]);
        let v = |x: f64, y: f64, nearness: f64| ScreenVertex { x, y, nearness };
        // Square split into two triangles, nearness rising left to right.
        let rising = [
            [v(0.0, 0.0, 0.1), v(40.0, 0.0, 0.9), v(40.0, 10.0, 0.9)],
            [v(0.0, 0.0, 0.1), v(40.0, 10.0, 0.9), v(0.0, 10.0, 0.1)],
        ];
        let falling = [
            [v(0.0, 0.0, 0.9), v(40.0, 0.0, 0.1), v(40.0, 10.0, 0.1)],
            [v(0.0, 0.0, 0.9), v(40.0, 10.0, 0.1), v(0.0, 10.0, 0.9)],
        ];
        for t in rising {
            frame.fill_triangle(t, RED);
        }
        for t in falling {
            frame.fill_triangle(t, BLUE);
        }
        assert_eq!(frame.colour(5, 5), BLUE);
        assert_eq!(frame.colour(35, 5), RED);
    }

    #[test]
    fn downsampling_averages_blocks() {
        let mut frame = Framebuffer::new(4, 2, |_| [0.0; 3]);
        frame.plot(0, 0, 1.0, [1.0, 1.0, 1.0]);
        frame.plot(1, 1, 1.0, [1.0, 1.0, 1.0]);
        let image = frame.downsample(2);
        assert_eq!((image.width(), image.height()), (2, 1));
        assert_eq!(image.pixel(0, 0), [128, 128, 128]);
        assert_eq!(image.pixel(1, 0), [0, 0, 0]);
    }
}
