//! fit-data batches as tensors on a device.
//!
//! The point clouds of a batch repeat a lot: in evaluation, the samples of one assembly share
//! their given parts and their toolkit, and in training the negatives of one sample are the
//! parts of the other assemblies of the batch. The input therefore holds each distinct cloud
//! once ([`FitInput::clouds`]) with an index per slot, and the model runs PointNet once per
//! distinct cloud. Clouds are compared by value, so the result is exactly that of running
//! every slot.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};

use burn::prelude::*;
use burn::tensor::TensorData;
use fit_data::batch::Batch;

/// What the model sees.
#[derive(Debug, Clone)]
pub struct FitInput {
    /// `[U, n, 3]` the batch's distinct point clouds: given parts at their poses (shape frame)
    /// and candidates in their canonical frames.
    pub clouds: Tensor<3>,
    /// `[B·G]` row of `clouds` holding each given slot's cloud.
    pub given_cloud: Tensor<1, Int>,
    /// The given parts' clouds are the first rows of `clouds`, `0..given_clouds` (they are
    /// numbered first), so a network that only needs them can skip the candidates'.
    pub given_clouds: usize,
    /// `[B, G, 7]` given parts' poses `[t, q]`.
    pub given_poses: Tensor<3>,
    /// `[B, G]` true for padded slots.
    pub given_pad: Tensor<2, Bool>,
    /// `[B, G]` class index of each given part within the set.
    pub given_inter: Tensor<2, Int>,
    /// `[B, G]` index of each given part within its class.
    pub given_intra: Tensor<2, Int>,
    /// `[B·C]` row of `clouds` holding each candidate slot's cloud.
    pub cand_cloud: Tensor<1, Int>,
    /// `[B, C]` true for padded slots.
    pub cand_pad: Tensor<2, Bool>,
    /// `[B, C]` class index of each candidate within the toolkit.
    pub cand_inter: Tensor<2, Int>,
    /// `[B, C]` index of each candidate within its class.
    pub cand_intra: Tensor<2, Int>,
}

pub(crate) fn float<const D: usize>(v: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v.to_vec(), shape), device)
}

/// A float tensor's values on the host, row-major (the way back of [`float`]); nothing is
/// recorded for autodiff.
pub(crate) fn host_values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.detach()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .expect("float data")
}

fn int<const D: usize>(v: &[i64], shape: [usize; D], device: &Device) -> Tensor<D, Int> {
    Tensor::from_data(TensorData::new(v.to_vec(), shape), device)
}

fn pad(mask: &[f32], shape: [usize; 2], device: &Device) -> Tensor<2, Bool> {
    let padded: Vec<bool> = mask.iter().map(|&m| m < 0.5).collect();
    Tensor::from_data(TensorData::new(padded, shape), device)
}

/// The distinct clouds of several `[slots, len]` buffers (compared bit for bit) and, per
/// buffer, the index of each slot's cloud among them. Clouds are numbered in order of first
/// appearance, buffer by buffer.
pub fn distinct_clouds(buffers: &[&[f32]], len: usize) -> (Vec<f32>, Vec<Vec<i64>>) {
    let len = len.max(1);
    // Buckets by a hash of a prefix; equality is then checked on the whole cloud.
    let mut buckets: HashMap<u64, Vec<usize>> = HashMap::new();
    let mut unique: Vec<f32> = Vec::new();
    let indices = buffers
        .iter()
        .map(|buf| {
            buf.chunks_exact(len)
                .map(|cloud| {
                    let mut h = std::collections::hash_map::DefaultHasher::new();
                    cloud.iter().take(96).for_each(|x| x.to_bits().hash(&mut h));
                    let bucket = buckets.entry(h.finish()).or_default();
                    let same = |&u: &usize| {
                        unique[u * len..(u + 1) * len]
                            .iter()
                            .zip(cloud)
                            .all(|(a, b)| a.to_bits() == b.to_bits())
                    };
                    let u = match bucket.iter().copied().find(same) {
                        Some(u) => u,
                        None => {
                            let u = unique.len() / len;
                            unique.extend_from_slice(cloud);
                            bucket.push(u);
                            u
                        }
                    };
                    u as i64
                })
                .collect()
        })
        .collect();
    (unique, indices)
}

impl FitInput {
    /// Moves a batch's model inputs to `device`, each distinct cloud once.
    pub fn from_batch(b: &Batch, device: &Device) -> FitInput {
        let (bs, g, c, n) = (b.size, b.max_given, b.max_candidates, b.points);
        let (clouds, idx) = distinct_clouds(&[&b.given_points, &b.cand_points], n * 3);
        let u = clouds.len() / (n * 3).max(1);
        FitInput {
            clouds: float(&clouds, [u, n, 3], device),
            given_clouds: idx[0].iter().max().map_or(0, |&m| m as usize + 1),
            given_cloud: int(&idx[0], [bs * g], device),
            given_poses: float(&b.given_poses, [bs, g, 7], device),
            given_pad: pad(&b.given_mask, [bs, g], device),
            given_inter: int(&b.given_inter, [bs, g], device),
            given_intra: int(&b.given_intra, [bs, g], device),
            cand_cloud: int(&idx[1], [bs * c], device),
            cand_pad: pad(&b.cand_mask, [bs, c], device),
            cand_inter: int(&b.cand_inter, [bs, c], device),
            cand_intra: int(&b.cand_intra, [bs, c], device),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_clouds_keeps_one_of_each_and_maps_every_slot() {
        // Clouds of 2 floats: a, b, a | b, c, b. c = [0, -0] differs from [0, 0] by its bits.
        let (a, b2, c) = ([1.0f32, 2.0], [1.0f32, 3.0], [0.0f32, -0.0]);
        let first: Vec<f32> = [a, b2, a].concat();
        let second: Vec<f32> = [b2, c, b2].concat();
        let (unique, idx) = distinct_clouds(&[&first, &second], 2);
        assert_eq!(unique, [a, b2, c].concat());
        assert_eq!(idx, vec![vec![0, 1, 0], vec![1, 2, 1]]);
        // Brute force: every slot's cloud equals the unique cloud it points to.
        for (buf, ix) in [&first, &second].iter().zip(&idx) {
            for (s, &u) in ix.iter().enumerate() {
                assert_eq!(
                    &buf[s * 2..s * 2 + 2],
                    &unique[u as usize * 2..u as usize * 2 + 2]
                );
            }
        }
    }
}
