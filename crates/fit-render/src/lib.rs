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
