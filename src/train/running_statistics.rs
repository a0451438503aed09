//! Batch norm's running statistics measured afresh on training patches.
//!
//! Why: the running statistics of a model whose weights were averaged
//! (`model_file::average`) are the mean of the models' statistics, not the
//! statistics the averaged network's own layers produce; read with them, the
//! mean of two fine-tunes read 6–10 % low on its validation patches and worse
//! than either on photos. One pass over the training patches in training
//! mode, each batch weighted alike, gives the network's own.

use super::TrainError;
use super::data::PatchSet;
use crate::model_file;
use crate::patches::augment::AugmentConfig;
use burn::tensor::Device;

/// The model file `bytes` (named `name` in errors) with its batch norms'
/// running statistics replaced by the mean of its batch statistics over
/// `set`, in batches of `batch_size`, each patch augmented as in training
/// (drawn with `seed`); everything else in the file is kept.
pub fn refresh_running_statistics(
    bytes: &[u8],
    name: &str,
    set: &PatchSet,
    batch_size: usize,
    seed: u64,
    device: &Device,
) -> Result<Vec<u8>, TrainError> {
    if set.is_empty() {
        return Err(TrainError::EmptySplit(crate::dataset::Split::Train));
    }
    let (meta, _) = model_file::verify(bytes, name)?;
    let autodiff = device.clone().autodiff();
    let mut net = meta.network.init(&autodiff).with_scale_head(meta.head);
    model_file::load_weights(&mut net, bytes, name, meta.half_precision)?;
    // Shuffled as an epoch is: a dataset lists its patches photo by photo,
    // and batches of one photo's patches would show less variance than the
    // network met in training.
    let order = set.epoch_order(seed, 0);
    let batch_size = batch_size.clamp(2, set.len().max(2));
    // A short last batch would weigh as much as a full one: left out, unless it is the only one.
    let batches: Vec<&[usize]> = order.chunks(batch_size).collect();
    let full = batches.iter().filter(|b| b.len() == batch_size).count().max(1);
    for (k, members) in batches.into_iter().take(full).enumerate() {
        net = net.with_batch_norm_momentum(1.0 / (k as f64 + 1.0));
        let (x, _) = set.batch(members, &AugmentConfig::default(), seed, 0, &autodiff);
        drop(net.forward_raw(x));
    }
    let net = net.with_batch_norm_momentum(burn::nn::BatchNormConfig::new(1).momentum);
    Ok(model_file::to_bytes(&net, &meta)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ScaleNetConfig;
    use crate::model_file::{ModelMeta, from_bytes, to_bytes};
    use burn::tensor::{Tensor, Tolerance};
    use image::GrayImage;

    fn patches(n: usize, level: u8) -> PatchSet {
        let images = (0..n)
            .map(|i| {
                GrayImage::from_fn(64, 64, |x, y| {
                    image::Luma([level.wrapping_add(((x * 7 + y * 3 + i as u32 * 11) % 97) as u8)])
                })
            })
            .collect();
        PatchSet { images, labels: vec![4.0; n], indices: (0..n).collect(), side: 64 }
    }

    fn outputs(bytes: &[u8]) -> burn::tensor::TensorData {
        let device = Device::flex();
        let levels: Vec<f32> = (0..3 * 64 * 64).map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0).collect();
        let x = Tensor::<4>::from_data(burn::tensor::TensorData::new(levels, [3, 1, 64, 64]), &device);
        from_bytes(bytes, "m", &device).unwrap().net.forward(x).into_data()
    }

    /// The statistics come from the weights and the patches alone: whatever a
    /// file held before (here: statistics of quite other patches), refreshing
    /// on the same patches gives the same network.
    #[test]
    fn refreshed_statistics_depend_on_the_weights_and_patches_only() {
        let network = ScaleNetConfig::new().with_width(0.35).with_input_px(64).with_head_width(16);
        let meta = ModelMeta::new(network, 200.0, [2.0, 10.0], "unit test");
        let device = Device::flex();
        let model = to_bytes(&meta.network.init(&device).with_scale_head(meta.head), &meta).unwrap();
        let (set, other) = (patches(12, 30), patches(8, 150));
        let once = refresh_running_statistics(&model, "m", &set, 4, 1, &device).unwrap();
        let elsewhere = refresh_running_statistics(&model, "m", &other, 4, 1, &device).unwrap();
        let back = refresh_running_statistics(&elsewhere, "m", &set, 4, 1, &device).unwrap();
        outputs(&back).assert_approx_eq::<f32>(&outputs(&once), Tolerance::relative(1e-4));
        assert_ne!(outputs(&once), outputs(&elsewhere), "the statistics of other patches give another network");
        assert_ne!(outputs(&once), outputs(&model), "fresh statistics replace the initial ones");
        assert_eq!(from_bytes(&once, "m", &device).unwrap().meta, from_bytes(&model, "m", &device).unwrap().meta);
    }
}
