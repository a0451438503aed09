//! The browser's WebGPU as a Burn device: found, started once per thread
//! (page or worker), and trusted only after a warm-up that agrees with the
//! CPU.
//!
//! Every step can fail on a real phone — no `navigator.gpu` (old browser,
//! insecure page, WebGPU switched off), no adapter, a device that cannot be
//! created, a shader the driver miscompiles — and each failure comes back as
//! a sentence for the user, never a panic, so the engine can fall back to
//! the CPU with the photo untouched.

use super::{WarmUpSpeed, now_ms, run_net};
use crate::model::ScaleNet;
use burn::tensor::Device;
use burn::tensor::wgpu::WgpuBackend;
use std::cell::RefCell;

thread_local! {
    /// The started device: Burn registers one runtime per selector and
    /// refuses a second start, so a success is kept and handed out again.
    /// A failure is not kept: the next estimate tries again.
    static STARTED: RefCell<Option<Device>> = const { RefCell::new(None) };
}

/// Agreement the warm-up asks of WebGPU with the CPU, relative.
pub const WARM_UP_TOLERANCE: f32 = 1e-3;

/// Whether this global (window or worker) exposes `navigator.gpu`.
pub fn offered() -> bool {
    let global = js_sys::global();
    js_sys::Reflect::get(&global, &"navigator".into())
        .and_then(|n| js_sys::Reflect::get(&n, &"gpu".into()))
        .is_ok_and(|gpu| !gpu.is_undefined() && !gpu.is_null())
}

/// The WebGPU device, started on first use.
pub async fn device() -> Result<Device, String> {
    if let Some(device) = STARTED.with(|s| s.borrow().clone()) {
        return Ok(device);
    }
    if !offered() {
        return Err("this browser offers no WebGPU (navigator.gpu is missing)".into());
    }
    let device = Device::wgpu_options()
        .graphics_api(WgpuBackend::WebGpu)
        .init_async()
        .await
        .map_err(|e| format!("WebGPU could not start: {e}"))?;
    STARTED.with(|s| *s.borrow_mut() = Some(device.clone()));
    Ok(device)
}

/// Runs `gpu` and `cpu` (the same weights) on the same two inputs and
/// refuses the GPU unless every output agrees within
/// [`WARM_UP_TOLERANCE`]; then times the GPU again, its shaders compiled,
/// against the CPU's time, so the caller can choose the faster.
pub async fn warm_up(gpu: &ScaleNet, cpu: &ScaleNet, input_px: u32, device: &Device) -> Result<WarmUpSpeed, String> {
    let inputs = warm_up_inputs(input_px);
    let failed = |e: crate::estimate::PredictError| format!("WebGPU failed its warm-up: {}", e.0);
    // The CPU's first run is as fast as its next: no kernels to compile.
    let t0 = now_ms();
    let want = run_net(cpu, &inputs, input_px, &Device::flex()).await.map_err(|e| e.0)?;
    let cpu_ms = now_ms() - t0;
    let got = run_net(gpu, &inputs, input_px, device).await.map_err(failed)?;
    let agrees = |g: f32, w: f32| (g - w).abs() <= WARM_UP_TOLERANCE * w.abs().max(1e-3);
    if got.len() != want.len() || got.iter().zip(&want).any(|(&g, &w)| !agrees(g, w)) {
        return Err(format!("WebGPU disagrees with the CPU in its warm-up ({got:?} against {want:?})"));
    }
    let t0 = now_ms();
    run_net(gpu, &inputs, input_px, device).await.map_err(failed)?;
    Ok(WarmUpSpeed { cpu_ms, gpu_ms: now_ms() - t0 })
}

/// Two inputs that exercise every layer: a gradient and a checkerboard.
fn warm_up_inputs(input_px: u32) -> Vec<Vec<f32>> {
    let n = input_px as usize;
    let ramp = (0..n * n).map(|i| (i % n) as f32 / n as f32 * 2.0 - 1.0).collect();
    let checks = (0..n * n).map(|i| if ((i % n) / 4 + (i / n) / 4).is_multiple_of(2) { 0.8 } else { -0.6 }).collect();
    vec![ramp, checks]
}
