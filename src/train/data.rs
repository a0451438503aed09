//! The patches a run trains and validates on, held in memory as 8-bit
//! images, and the batches made from them: shuffled per epoch and augmented
//! per sample, both from seeds that depend only on the run's seed, the epoch
//! and the patch, so a resumed run sees exactly the batches it would have.

use super::TrainError;
use crate::dataset::cut::patch_file;
use crate::dataset::{Manifest, Split};
use crate::patches::AugmentConfig;
pub use crate::patches::augment::mix;
use burn::tensor::{Device, Tensor, TensorData};
use image::GrayImage;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// The patches of one split.
#[derive(Debug, Clone)]
pub struct PatchSet {
    pub images: Vec<GrayImage>,
    /// The label of each patch, px/mm (already divided by its zoom).
    pub labels: Vec<f32>,
    /// Index of each patch in the manifest, which seeds its augmentation.
    pub indices: Vec<usize>,
    pub side: u32,
}

impl PatchSet {
    /// Reads the PNG patches of `split` that `lise patches` wrote under `dir`.
    pub fn load(manifest: &Manifest, dir: &Path, split: Split) -> Result<PatchSet, TrainError> {
        let side = manifest.out_px;
        let entries: Vec<_> = manifest.patches_of(split).collect();
        let images = entries
            .par_iter()
            .map(|(index, entry)| read_patch(&dir.join(patch_file(*index, entry)), side))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PatchSet {
            images,
            labels: entries.iter().map(|(_, e)| e.label_px_per_mm as f32).collect(),
            indices: entries.iter().map(|(i, _)| *i).collect(),
            side,
        })
    }

    pub fn len(&self) -> usize {
        self.images.len()
    }

    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// Smallest and largest label.
    pub fn label_range(&self) -> [f64; 2] {
        let lo = self.labels.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = self.labels.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        [f64::from(lo), f64::from(hi)]
    }

    /// The median label: the centre of the scale-free output.
    pub fn median_label(&self) -> f64 {
        let mut labels: Vec<f64> = self.labels.iter().map(|&l| f64::from(l)).collect();
        labels.sort_by(f64::total_cmp);
        crate::stats::quantile(&labels, 0.5).unwrap_or(1.0)
    }

    /// The order patches are visited in during `epoch`.
    pub fn epoch_order(&self, seed: u64, epoch: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(mix(seed, epoch as u64, u64::MAX)));
        order
    }

    /// The network input and labels of the patches at `members`, augmented
    /// by `augment` as drawn for `epoch` (pass [`AugmentConfig::NONE`] to
    /// read them as they are).
    pub fn batch(
        &self,
        members: &[usize],
        augment: &AugmentConfig,
        seed: u64,
        epoch: usize,
        device: &Device,
    ) -> (Tensor<4>, Tensor<2>) {
        let side = self.side as usize;
        let inputs: Vec<f32> = members
            .par_iter()
            .flat_map_iter(|&m| {
                let draw = augment.draw(mix(seed, epoch as u64, self.indices[m] as u64));
                draw.network_input(&self.images[m])
            })
            .collect();
        let labels: Vec<f32> = members.iter().map(|&m| self.labels[m]).collect();
        let n = members.len();
        (
            Tensor::from_data(TensorData::new(inputs, [n, 1, side, side]), device),
            Tensor::from_data(TensorData::new(labels, [n, 1]), device),
        )
    }
}

fn read_patch(path: &Path, side: u32) -> Result<GrayImage, TrainError> {
    let bad = |reason: String| TrainError::Patch { path: path.into(), reason };
    let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_PHOTO_FILE_BYTES)
        .map_err(|e| bad(format!("cannot read it ({e}); run `lise patches` first")))?;
    let img = image::load_from_memory(&bytes).map_err(|e| bad(format!("not an image: {e}")))?.into_luma8();
    if img.dimensions() != (side, side) {
        return Err(bad(format!("{}×{} px, the manifest says {side}×{side}", img.width(), img.height())));
    }
    Ok(img)
}
