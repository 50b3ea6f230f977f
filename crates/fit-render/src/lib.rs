//! # fit-render
//!
//! Pictures without a window or a GPU: triangle meshes and point clouds rasterised with a
//! z-buffer and simple Lambert shading from a fixed three-quarter view ([`scene`]), labelled
//! contact sheets ([`sheet`]), and the 2-D primitives (lines, bitmap text) the training
//! curves use ([`draw`]). PNG encoding is the `image` crate's.

pub mod draw;
pub mod scene;
pub mod sheet;

pub use image::{Rgb, RgbImage};
pub use scene::{Item, Scene};

/// A picture encoded as PNG.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)?;
    Ok(bytes.into_inner())
}
