//! `piola run --render` and `piola render DIR` draw the same pictures from
//! the frame record: a PNG of the last frame and a GIF of the frames.

use crate::common;

use common::{fresh_dir, piola_ok, scene};

/// Width and height from a PNG's IHDR chunk (bytes 16..24, big-endian).
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn run_and_render_write_the_same_preview_pictures() {
    let out = fresh_dir("pictures");
    let dir = out.to_string_lossy().into_owned();
    // The feature tour asks for 480 x 270 pictures and at most 25 GIF frames.
    let tour = scene("feature-tour-2d.json").to_string_lossy().into_owned();
    piola_ok(&["run", &tour, "--out", &dir, "--frames", "2", "--render"]);
    let png = std::fs::read(out.join("preview.png")).unwrap();
    assert_eq!(png_size(&png), (480, 270));

    let mut decoder = gif::DecodeOptions::new();
    decoder.set_color_output(gif::ColorOutput::Indexed);
    let mut reader = decoder
        .read_info(std::fs::File::open(out.join("preview.gif")).unwrap())
        .unwrap();
    assert_eq!((reader.width(), reader.height()), (480, 270));
    let mut frames = 0;
    while let Some(frame) = reader.read_next_frame().unwrap() {
        // 25 frames/s and every frame drawn: 4 hundredths of a second each.
        assert_eq!(frame.delay, 4);
        frames += 1;
    }
    assert_eq!(frames, 3, "frames 0, 1 and 2");

    // Re-rendering from the outputs is deterministic.
    std::fs::remove_file(out.join("preview.png")).unwrap();
    piola_ok(&["render", &dir]);
    assert!(std::fs::read(out.join("preview.png")).unwrap() == png);
    let _ = std::fs::remove_dir_all(&out);
}
