//! Part-aware positional encoding (after Zhang et al. 2022, as the paper cites): an
//! **inter-class** encoding (the index of the part's geometric class) and an **intra-class**
//! encoding (the part's index among the parts of that class), **concatenated** to the part
//! feature (not added).
//!
//! The paper leaves the exact form to its supplement. Chosen here: two learned embedding tables
//! of [`MAX_INDEX`] rows and `dim` channels. Learned rows tell every index apart (a sinusoid of
//! a few channels aliases small integers: at frequency 1, indices 0 and 6 are nearly equal).
//! The classes come from geometry (see `fit_data::batch`), so unlabelled user parts get the
//! same encoding. Recorded in `docs/model.md`.

use burn::nn::{Embedding, EmbeddingConfig};
use burn::prelude::*;

/// Rows of each table; larger indices share the last row (sets hold at most 20 given parts
/// plus a 30-part toolkit here).
pub const MAX_INDEX: usize = 64;

/// The two embedding tables.
#[derive(Module, Debug)]
pub struct PartPositionEncoding {
    inter: Embedding,
    intra: Embedding,
}

impl PartPositionEncoding {
    /// Tables of `dim` channels each.
    pub fn new(dim: usize, device: &Device) -> PartPositionEncoding {
        let table = || {
            EmbeddingConfig::new(MAX_INDEX, dim)
                .with_initializer(burn::nn::Initializer::Normal {
                    mean: 0.0,
                    std: 0.5,
                })
                .init(device)
        };
        PartPositionEncoding {
            inter: table(),
            intra: table(),
        }
    }

    /// `[inter ; intra]` encodings.
    ///
    /// # Shapes
    /// - inter, intra: `[B, S]` → `[B, S, 2·dim]`
    pub fn forward(&self, inter: Tensor<2, Int>, intra: Tensor<2, Int>) -> Tensor<3> {
        let cap = (MAX_INDEX - 1) as i64;
        Tensor::cat(
            vec![
                self.inter.forward(inter.clamp(0, cap)),
                self.intra.forward(intra.clamp(0, cap)),
            ],
            2,
        )
    }
}
