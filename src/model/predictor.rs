//! The network as the estimator's [`PatchPredictor`], on any device whose
//! results can be read back synchronously (every native device; the CPU in
//! the browser).

use super::ScaleNet;
use crate::estimate::{PatchPredictor, PredictError};
use burn::tensor::{Device, Tensor, TensorData};

/// A loaded network and the device it runs on.
pub struct NetPredictor<'a> {
    net: &'a ScaleNet,
    device: Device,
    input_px: u32,
}

impl<'a> NetPredictor<'a> {
    pub fn new(net: &'a ScaleNet, input_px: u32, device: Device) -> Self {
        NetPredictor { net, device, input_px }
    }
}

/// A batch of normalised inputs as one `[n, 1, px, px]` tensor.
pub fn batch_tensor(batch: &[Vec<f32>], input_px: u32, device: &Device) -> Result<Tensor<4>, PredictError> {
    let side = input_px as usize;
    if let Some((i, bad)) = batch.iter().enumerate().find(|(_, v)| v.len() != side * side) {
        return Err(PredictError(format!("input {i} has {} values, {side}×{side} expected", bad.len())));
    }
    let data: Vec<f32> = batch.concat();
    Ok(Tensor::from_data(TensorData::new(data, [batch.len(), 1, side, side]), device))
}

impl PatchPredictor for NetPredictor<'_> {
    fn input_px(&self) -> u32 {
        self.input_px
    }

    fn predict(&mut self, batch: &[Vec<f32>]) -> Result<Vec<f32>, PredictError> {
        let x = batch_tensor(batch, self.input_px, &self.device)?;
        self.net.forward(x).into_data().try_to_vec::<f32>().map_err(|e| PredictError(format!("{e:?}")))
    }
}
