//! The paper's learned baselines (Table 2), adapted to this task's inputs and outputs so that the
//! same engine, losses and metrics serve them (see `docs/baselines.md` for what each keeps and
//! leaves out of its original):
//!
//! - [`GlobalFeature`]: one PointNet feature of the whole incomplete shape, concatenated with each
//!   candidate's feature (and its part-aware encoding); MLP heads. No part-level relations.
//! - [`Complement`]: embeddings of the incomplete shape and of each candidate (its PointNet
//!   feature and part-aware encoding), scored by their
//!   similarity and trained contrastively (the missing parts against the rest of the toolkit);
//!   a placement head for the pose.
//!
//! The DGL baseline is FiT itself with graph relations in place of attention
//! ([`crate::relation`], `model.kind = "dgl"`), as the paper builds it.

mod complement;
mod global_feature;

pub use complement::Complement;
pub use global_feature::GlobalFeature;

use burn::prelude::*;

/// Max over the real slots (padded ones never win).
///
/// # Shapes
/// - x: `[B, S, d]`, pad: `[B, S]` (true = padded) → `[B, d]`
pub(crate) fn masked_max(x: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<2> {
    let [b, _, d] = x.dims();
    x.mask_fill(pad.unsqueeze_dim::<3>(2), -1e9)
        .max_dim(1)
        .reshape([b, d])
}

/// The feature of the whole incomplete shape: PointNet of the union of the given parts' posed
/// points. The per-point MLP is shared and max-pooling is associative, so that is the max over
/// the given parts of their own PointNet features — computed once per distinct given cloud
/// (the first `given_clouds` rows of the batch's clouds; the candidates' are not needed).
///
/// # Shapes
/// - input: see [`crate::FitInput`] → `[B, d]`
pub(crate) fn shape_feature(
    shape_net: &crate::pointnet::PointNet,
    input: &crate::FitInput,
) -> Tensor<2> {
    let [b, g] = input.given_pad.dims();
    let [_, n, _] = input.clouds.dims();
    let given =
        shape_net.forward_clouds(
            input
                .clouds
                .clone()
                .slice([0..input.given_clouds, 0..n, 0..3]),
        );
    masked_max(
        crate::pointnet::per_slot(&given, input.given_cloud.clone(), b, g),
        input.given_pad.clone(),
    )
}

/// Each candidate's feature: its PointNet feature, then — with `position` (`model.position_dim
/// > 0`) — its part-aware encoding, the same indices FiT's candidates carry.
///
/// # Shapes
/// - input: see [`crate::FitInput`] → `[B, C, d + 2·position_dim]`
pub(crate) fn candidate_features(
    part_net: &crate::pointnet::PointNet,
    position: Option<&crate::position::PartPositionEncoding>,
    input: &crate::FitInput,
) -> Tensor<3> {
    let [b, c] = input.cand_pad.dims();
    let f = crate::pointnet::per_slot(
        &part_net.forward_clouds(input.clouds.clone()),
        input.cand_cloud.clone(),
        b,
        c,
    );
    match position {
        Some(pe) => Tensor::cat(
            vec![
                f,
                pe.forward(input.cand_inter.clone(), input.cand_intra.clone()),
            ],
            2,
        ),
        None => f,
    }
}

/// The part-aware encoding a baseline's candidates carry (`None` when `position_dim` is 0).
pub(crate) fn position_encoding(
    cfg: &crate::FitConfig,
    device: &Device,
) -> Option<crate::position::PartPositionEncoding> {
    (cfg.position_dim > 0)
        .then(|| crate::position::PartPositionEncoding::new(cfg.position_dim, device))
}

/// `[shape ; candidate]` per candidate.
///
/// # Shapes
/// - shape: `[B, d]`, cands: `[B, C, e]` → `[B, C, d + e]`
pub(crate) fn with_shape(shape: Tensor<2>, cands: Tensor<3>) -> Tensor<3> {
    let [b, c, _] = cands.dims();
    let [_, d] = shape.dims();
    Tensor::cat(
        vec![shape.unsqueeze_dim::<3>(1).expand([b, c, d]), cands],
        2,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_max_ignores_padded_slots() {
        let device = Device::default();
        let x = Tensor::<3>::from_floats([[[1.0, 5.0], [3.0, -2.0], [9.0, 9.0]]], &device);
        let pad = Tensor::<2, Bool>::from_data(
            burn::tensor::TensorData::new(vec![false, false, true], [1, 3]),
            &device,
        );
        let m: Vec<f32> = masked_max(x, pad).into_data().try_to_vec().unwrap();
        assert_eq!(m, vec![3.0, 5.0]);
    }
}
