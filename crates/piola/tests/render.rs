//! The software renderer: coverage, camera framing, ground grid, lighting,
//! colouring by stress, 2D layout and PNG output.

use crate::common;

use common::{grid2, grid3};
use piola::deformable::{element_outputs, DeformableDesc, SimplexMesh};
use piola::material::{Lame, LinearIsotropic, MaterialModel};
use piola::render::{render, write_png, Image, RenderSettings, StressRange};
use piola::world::Model;
use piola::Vector;

fn material() -> MaterialModel {
    MaterialModel::LinearIsotropic(LinearIsotropic::new(
        Lame::from_young_poisson(1.0e5, 0.3).unwrap(),
    ))
}

fn model_of<const D: usize>(mesh: SimplexMesh<D>) -> Model<D>
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let mut model = Model::new(Vector::<D>::zeros());
    model
        .add_deformable(DeformableDesc::new("body", mesh, material(), 1000.0))
        .unwrap();
    model
}

fn settings(width: u32, height: u32, range: StressRange) -> RenderSettings {
    RenderSettings {
        colour_bar: false,
        ..RenderSettings::new(width, height, range)
    }
}

/// Viridis is saturated everywhere; background, ground and grid are grey.
fn is_coloured(p: [u8; 3]) -> bool {
    p.iter().max().unwrap() - p.iter().min().unwrap() > 25
}

fn luma(p: [u8; 3]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

fn pixels(image: &Image) -> impl Iterator<Item = (u32, u32, [u8; 3])> + '_ {
    (0..image.height())
        .flat_map(move |y| (0..image.width()).map(move |x| (x, y, image.pixel(x, y))))
}

/// Bounding box (x0, y0, x1, y1) of the coloured pixels and their count.
fn coloured_region(image: &Image) -> ([u32; 4], usize) {
    let mut region = [u32::MAX, u32::MAX, 0, 0];
    let mut count = 0;
    for (x, y, p) in pixels(image) {
        if is_coloured(p) {
            region = [
                region[0].min(x),
                region[1].min(y),
                region[2].max(x),
                region[3].max(y),
            ];
            count += 1;
        }
    }
    (region, count)
}

fn cube_image(range: StressRange) -> Image {
    let model = model_of(grid3([1.0, 1.0, 1.0], [2, 2, 2]));
    render(&model, &model.initial_state(), &settings(320, 240, range)).unwrap()
}

#[test]
fn cube_from_the_default_camera_is_framed_and_covers_a_plausible_fraction() {
    let image = cube_image(StressRange::new(0.0, 1.0));
    let ([x0, y0, x1, y1], count) = coloured_region(&image);
    let fraction = count as f64 / (320.0 * 240.0);
    assert!(
        (0.08..0.6).contains(&fraction),
        "cube covers {fraction} of the image"
    );
    // Entirely inside the picture, not touching its border ...
    assert!(
        x0 > 0 && y0 > 0 && x1 < 319 && y1 < 239,
        "{:?}",
        [x0, y0, x1, y1]
    );
    // ... and roughly centred.
    let centre = ((x0 + x1) as f64 / 2.0, (y0 + y1) as f64 / 2.0);
    assert!(
        (centre.0 - 160.0).abs() < 32.0 && (centre.1 - 120.0).abs() < 36.0,
        "{centre:?}"
    );
    // Three faces are visible from a 3/4 view: the silhouette is a hexagon,
    // wider than tall relative to a square face seen head-on.
    assert!(x1 - x0 > 60 && y1 - y0 > 60);
}

#[test]
fn ground_grid_is_visible_below_the_cube() {
    let image = cube_image(StressRange::new(0.0, 1.0));
    let (region, _) = coloured_region(&image);
    // Grey pixels in the rows below the cube: the ground with its lines.
    let below: Vec<[u8; 3]> = pixels(&image)
        .filter(|&(_, y, p)| y > region[3] && !is_coloured(p))
        .map(|(_, _, p)| p)
        .collect();
    assert!(below.len() > 320 * 10, "too few rows below the cube");
    let lines = below.iter().filter(|&&p| luma(p) < 200.0).count();
    let ground = below.iter().filter(|&&p| luma(p) > 212.0).count();
    assert!(
        lines > below.len() / 50,
        "grid lines: {lines} of {}",
        below.len()
    );
    assert!(
        ground > below.len() / 4,
        "ground: {ground} of {}",
        below.len()
    );
}

#[test]
fn cube_top_face_is_lit_brighter_than_its_sides() {
    let image = cube_image(StressRange::new(-2.0, -1.0));
    let ([_, y0, _, y1], _) = coloured_region(&image);
    let band = (y1 - y0) / 5;
    let mean_luma = |rows: std::ops::Range<u32>| {
        let values: Vec<f64> = pixels(&image)
            .filter(|&(_, y, p)| rows.contains(&y) && is_coloured(p))
            .map(|(_, _, p)| luma(p))
            .collect();
        values.iter().sum::<f64>() / values.len() as f64
    };
    let top = mean_luma(y0..y0 + band);
    let bottom = mean_luma(y1 - band..y1);
    assert!(top > bottom + 20.0, "top {top}, bottom {bottom}");
}

#[test]
fn colour_follows_the_stress_range() {
    // Zero stress at the bottom of the range: viridis' dark purple end.
    let low = cube_image(StressRange::new(0.0, 1.0));
    // Zero stress above the range: the yellow end.
    let high = cube_image(StressRange::new(-2.0, -1.0));
    let mean = |image: &Image| {
        let mut sum = [0.0; 3];
        let mut n = 0.0;
        for (_, _, p) in pixels(image).filter(|&(_, _, p)| is_coloured(p)) {
            for k in 0..3 {
                sum[k] += p[k] as f64;
            }
            n += 1.0;
        }
        sum.map(|s| s / n)
    };
    let (purple, yellow) = (mean(&low), mean(&high));
    assert!(purple[2] > purple[1] && purple[0] > purple[1], "{purple:?}");
    assert!(
        yellow[0] > yellow[2] + 60.0 && yellow[1] > yellow[2] + 60.0,
        "{yellow:?}"
    );
}

#[test]
fn stress_range_spans_the_given_states() {
    let model = model_of(grid3([1.0, 1.0, 1.0], [2, 2, 2]));
    let rest = model.initial_state();
    assert_eq!(
        StressRange::spanning(&model, &[&rest]),
        StressRange::new(0.0, 0.0)
    );
    let mut stretched = rest.clone();
    for x in &mut stretched.deformables[0].positions {
        x.x *= 1.0 + 0.1 * x.y;
    }
    let range = StressRange::spanning(&model, &[&rest, &stretched]);
    let outputs = element_outputs(
        &model.deformables[0],
        &stretched.deformables[0].positions,
        &stretched.deformables[0].activations,
    );
    let largest = outputs.iter().map(|o| o.von_mises).fold(0.0, f64::max);
    assert_eq!(range, StressRange::new(0.0, largest));
    assert!(largest > 0.0);
    assert_eq!(range.fraction(largest), 1.0);
    assert_eq!(range.fraction(-1.0), 0.0);
}

#[test]
fn square_in_2d_covers_the_expected_region() {
    let model = model_of(grid2([1.0, 1.0], [4, 4]));
    let image = render(
        &model,
        &model.initial_state(),
        &settings(200, 100, StressRange::new(0.0, 1.0)),
    )
    .unwrap();
    // The square fills 85% of the height, centred: x in [57.5, 142.5], y in [7.5, 92.5].
    for (x, y, p) in pixels(&image) {
        let inside = (59..=141).contains(&x) && (9..=91).contains(&y);
        let outside = !(56..=143).contains(&x) || !(6..=93).contains(&y);
        if inside {
            assert!(is_coloured(p), "({x}, {y}) not covered: {p:?}");
        } else if outside {
            assert!(!is_coloured(p), "({x}, {y}) covered: {p:?}");
        }
    }
}

#[test]
fn colour_bar_moves_the_scene_left() {
    let model = model_of(grid2([1.0, 1.0], [4, 4]));
    let range = StressRange::new(0.0, 1.0e5);
    let with_bar = RenderSettings::new(400, 200, range);
    let image = render(&model, &model.initial_state(), &with_bar).unwrap();
    let square: Vec<u32> = (0..400)
        .filter(|&x| is_coloured(image.pixel(x, 100)))
        .collect();
    // The square's row and, separated by a gap, the bar's.
    let gap = square.windows(2).position(|w| w[1] > w[0] + 1).unwrap();
    let square_centre = (square[0] + square[gap]) as f64 / 2.0;
    assert!(square_centre < 190.0, "square centred at {square_centre}");
    assert!(square[gap + 1] > 300, "bar starts at {}", square[gap + 1]);
}

/// A world of rigid bodies only has nothing coloured by stress, so it gets
/// no colour bar: no pixel of the picture is coloured (rigid bodies, sky
/// and ground are grey), while the same settings draw the bar beside a
/// deformable body.
#[test]
fn rigid_only_world_has_no_colour_bar() {
    let mut model = Model::<3>::new(Vector::<3>::zeros());
    model
        .add_static_shape(
            "ball",
            piola::geometry::Shape::Ball { radius: 0.5 },
            piola::contact::ContactMaterial::default(),
            Vector::<3>::zeros(),
            nalgebra::UnitQuaternion::identity(),
        )
        .unwrap();
    let settings = RenderSettings::new(200, 100, StressRange::new(0.0, 1.0));
    let image = render(&model, &model.initial_state(), &settings).unwrap();
    let coloured = (0..200)
        .flat_map(|x| (0..100).map(move |y| (x, y)))
        .filter(|&(x, y)| is_coloured(image.pixel(x, y)))
        .count();
    assert_eq!(coloured, 0);
}

#[test]
fn png_round_trips() {
    let image = cube_image(StressRange::new(0.0, 1.0));
    let path = std::env::temp_dir().join(format!("piola-render-{}.png", std::process::id()));
    write_png(&path, &image).unwrap();
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut bytes = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut bytes).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!((info.width, info.height), (image.width(), image.height()));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    assert_eq!(&bytes[..info.buffer_size()], image.rgb_bytes());
}

#[test]
fn invalid_sizes_are_rejected() {
    let model = model_of(grid2([1.0, 1.0], [1, 1]));
    let state = model.initial_state();
    let range = StressRange::new(0.0, 1.0);
    assert!(render(&model, &state, &settings(0, 10, range)).is_err());
    let no_samples = RenderSettings {
        supersampling: 0,
        ..settings(10, 10, range)
    };
    assert!(render(&model, &state, &no_samples).is_err());
}

#[test]
fn rigid_bodies_are_drawn_grey_and_framed_with_the_deformables() {
    use piola::contact::ContactMaterial;
    use piola::geometry::Shape;
    let mut model = model_of(grid2([1.0, 1.0], [4, 4]));
    model
        .add_static_shape(
            "disk",
            Shape::Ball { radius: 0.5 },
            ContactMaterial::default(),
            Vector::<2>::new(2.0, 0.5),
            0.0,
        )
        .unwrap();
    let image = render(
        &model,
        &model.initial_state(),
        &settings(300, 100, StressRange::new(0.0, 1.0)),
    )
    .unwrap();
    // Bounds x in [0, 2.5], y in [0, 1]: 85 px/m (85% of the height) about
    // the centre (1.25, 0.5), so the square's centre is at x = 86.25 and the
    // disk's at x = 213.75, both at y = 50 (pixels well inside each shape).
    assert!(
        is_coloured(image.pixel(86, 50)),
        "{:?}",
        image.pixel(86, 50)
    );
    let disk = image.pixel(214, 50);
    // The neutral grey (0.72, 0.72, 0.74) is about 184 in 8 bits; the
    // background's gradient is near 224 at mid-height. 10 levels cover
    // the rounding of the supersampled average.
    assert!(!is_coloured(disk), "{disk:?}");
    assert!((luma(disk) - 184.0).abs() < 10.0, "{disk:?}");
}
