//! 2-D drawing into an RGB image: pixels, two-pixel lines (Bresenham), filled rectangles and
//! text from the `font8x8` bitmap font (8 × 8 pixels per character, so no system font).

use font8x8::UnicodeFonts;
use image::{Rgb, RgbImage};

/// Sets one pixel, ignoring coordinates outside the image.
pub fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A line two pixels thick from `(x0, y0)` to `(x1, y1)`.
pub fn line(img: &mut RgbImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: Rgb<u8>) {
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (x0, y0, dx + dy);
    loop {
        put(img, x, y, c);
        put(img, x, y + 1, c);
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// A filled rectangle.
pub fn rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for yy in y..y + h {
        for xx in x..x + w {
            put(img, xx, yy, c);
        }
    }
}

/// Text with its top-left corner at `(x, y)`; characters outside the basic font are skipped.
pub fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, c: Rgb<u8>) {
    for (i, ch) in s.chars().enumerate() {
        if let Some(glyph) = font8x8::BASIC_FONTS.get(ch) {
            for (row, bits) in glyph.iter().enumerate() {
                for bit in 0..8 {
                    if bits & (1 << bit) != 0 {
                        put(img, x + i as i64 * 8 + bit, y + row as i64, c);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_text_draw_inside_and_clip_outside() {
        let mut img = RgbImage::from_pixel(20, 10, Rgb([255, 255, 255]));
        line(&mut img, (-5, 0), (25, 0), Rgb([0, 0, 0]));
        assert_eq!(
            (0..20)
                .filter(|&x| img.get_pixel(x, 0).0 == [0, 0, 0])
                .count(),
            20
        );
        text(&mut img, 0, 2, "A", Rgb([1, 2, 3]));
        assert!(img.pixels().any(|p| p.0 == [1, 2, 3]));
    }
}
