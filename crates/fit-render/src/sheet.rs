//! Contact sheets: pictures of equal size in a grid, each with a caption underneath.

use image::{Rgb, RgbImage};

use crate::draw::{rect, text};

/// Caption band height in pixels (one 8-pixel text line with margins).
pub const CAPTION: u32 = 14;

/// Lays `tiles` (all the size of the first) out in rows of `columns`, captions beneath.
pub fn sheet(tiles: &[(RgbImage, String)], columns: usize) -> RgbImage {
    let Some((first, _)) = tiles.first() else {
        return RgbImage::from_pixel(1, 1, Rgb([255, 255, 255]));
    };
    let (tw, th) = first.dimensions();
    let cols = columns.clamp(1, tiles.len());
    let rows = tiles.len().div_ceil(cols);
    let mut out = RgbImage::from_pixel(
        tw * cols as u32,
        (th + CAPTION) * rows as u32,
        Rgb([255, 255, 255]),
    );
    for (i, (tile, caption)) in tiles.iter().enumerate() {
        let (x, y) = ((i % cols) as u32 * tw, (i / cols) as u32 * (th + CAPTION));
        image::imageops::overlay(&mut out, tile, x as i64, y as i64);
        let max_chars = (tw / 8).saturating_sub(1) as usize;
        let caption: String = caption.chars().take(max_chars).collect();
        text(
            &mut out,
            x as i64 + 4,
            (y + th + 3) as i64,
            &caption,
            Rgb([40, 40, 40]),
        );
        // A thin frame between tiles.
        rect(
            &mut out,
            (x + tw - 1) as i64,
            y as i64,
            1,
            (th + CAPTION) as i64,
            Rgb([220, 220, 220]),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_size_and_placement() {
        let tile = |v: u8| (RgbImage::from_pixel(10, 8, Rgb([v, v, v])), format!("t{v}"));
        let s = sheet(&[tile(1), tile(2), tile(3)], 2);
        assert_eq!(s.dimensions(), (20, 2 * (8 + CAPTION)));
        assert_eq!(s.get_pixel(0, 0).0, [1, 1, 1]);
        assert_eq!(s.get_pixel(10, 0).0, [2, 2, 2]);
        assert_eq!(s.get_pixel(0, 8 + CAPTION).0, [3, 3, 3]);
    }
}
