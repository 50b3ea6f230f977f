//! `fit-data synth --preview`: a contact sheet of shapes in a PartNet-layout folder, each part
//! in its own colour, drawn by `fit-render`.

use std::path::Path;

use fit_render::{Item, Rgb, RgbImage, Scene};

use crate::partnet::{leaves, read_hierarchy};
use crate::prepare::load_leaf;
use crate::{DataError, Result};

/// Part colours, cycled.
const PALETTE: [Rgb<u8>; 10] = [
    Rgb([31, 119, 180]),
    Rgb([255, 127, 14]),
    Rgb([44, 160, 44]),
    Rgb([214, 39, 40]),
    Rgb([148, 103, 189]),
    Rgb([140, 86, 75]),
    Rgb([227, 119, 194]),
    Rgb([127, 127, 127]),
    Rgb([188, 189, 34]),
    Rgb([23, 190, 207]),
];

/// One shape (`PARTNET/<id>`) with its leaves coloured.
pub fn render_shape(partnet: &Path, id: &str, size: u32) -> Result<RgbImage> {
    let dir = partnet.join(id);
    let mut scene = Scene::new();
    for (i, leaf) in leaves(&read_hierarchy(&dir)?).iter().enumerate() {
        let mesh = load_leaf(&dir, leaf).map_err(|s| DataError::Invalid(s.detail))?;
        scene.push(Item::Mesh {
            vertices: mesh.vertices,
            triangles: mesh.faces,
            colour: PALETTE[i % PALETTE.len()],
        });
    }
    Ok(scene.render(size, size))
}

/// A contact sheet of `ids`, captioned with their ids, `columns` per row.
pub fn contact_sheet(
    partnet: &Path,
    ids: &[String],
    columns: usize,
    size: u32,
) -> Result<RgbImage> {
    let tiles = ids
        .iter()
        .map(|id| Ok((render_shape(partnet, id, size)?, id.clone())))
        .collect::<Result<Vec<_>>>()?;
    Ok(fit_render::sheet::sheet(&tiles, columns))
}
