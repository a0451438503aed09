//! A loaded model on the backend that runs it, and the asynchronous estimate
//! that the app, the browser tests and the benchmarks all call.
//!
//! [`Engine`] owns the network twice over: on the CPU (`flex`), which always
//! works, and, in the browser, on WebGPU when the page has an adapter whose
//! results agree with the CPU's ([`webgpu`]). [`estimate`] drives the
//! step-wise [`Estimator`](crate::estimate::Estimator) batch by batch, awaiting every read back (WebGPU
//! can only read asynchronously), yielding to the event loop between
//! batches, and reporting progress. When the GPU fails during an estimate
//! the engine falls back to the CPU for the rest of it: the photo, the ROIs
//! and the batches already done are kept.
//!
//! The same code runs natively (where every read completes at once), so the
//! browser and `lise estimate` give the same patches and the same answer.

pub mod spread;
#[cfg(target_arch = "wasm32")]
pub mod webgpu;

use crate::estimate::{Confidence, Estimate, EstimateError, EstimateOptions, PredictError, Progress};
use crate::marker::Detection;
use crate::measure::Roi;
use crate::model::ScaleNet;
use crate::model::predictor::batch_tensor;
use crate::model_file::{LoadedModel, ModelMeta};
use burn::tensor::Device;
use image::GrayImage;
use serde::Serialize;
use std::fmt;
use std::ops::ControlFlow;

/// Where the network ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendName {
    /// Burn's `flex` on the CPU (in the browser: wasm, one thread).
    Cpu,
    /// Burn on the browser's WebGPU.
    WebGpu,
}

impl fmt::Display for BackendName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BackendName::Cpu => "cpu",
            BackendName::WebGpu => "webgpu",
        })
    }
}

/// Which backend an engine should run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Prefer {
    /// WebGPU where the page has a working adapter that beat the CPU in the
    /// warm-up, else the CPU. A software adapter (SwiftShader) or a weak GPU
    /// loses to the CPU, and then the CPU runs.
    #[default]
    Fastest,
    /// WebGPU where the page has a working adapter, however fast.
    Gpu,
    /// The CPU only.
    Cpu,
}

impl Prefer {
    /// From a setting's text: "webgpu", "cpu", anything else the default.
    pub fn from_setting(text: &str) -> Prefer {
        match text {
            "webgpu" | "gpu" => Prefer::Gpu,
            "cpu" => Prefer::Cpu,
            _ => Prefer::Fastest,
        }
    }

    pub fn setting(self) -> &'static str {
        match self {
            Prefer::Fastest => "auto",
            Prefer::Gpu => "webgpu",
            Prefer::Cpu => "cpu",
        }
    }
}

/// A model ready to predict, on the CPU and maybe on a GPU.
pub struct Engine {
    meta: ModelMeta,
    cpu: ScaleNet,
    gpu: Option<(ScaleNet, Device)>,
    /// Why the engine runs on the CPU although a GPU was preferred.
    fallback: Option<String>,
}

impl Engine {
    /// The model on the CPU only. `model` must have been loaded on
    /// [`Device::flex`].
    pub fn cpu(model: LoadedModel) -> Engine {
        Engine { meta: model.meta, cpu: model.net, gpu: None, fallback: None }
    }

    /// The model on the backend `prefer` asks for, where it works here: in
    /// the browser, WebGPU when an adapter is there and its warm-up agrees
    /// with the CPU (and, for [`Prefer::Fastest`], was faster); otherwise
    /// the CPU, with the reason kept in [`Engine::fallback`].
    pub async fn start(model: LoadedModel, prefer: Prefer) -> Engine {
        let mut engine = Engine::cpu(model);
        if prefer == Prefer::Cpu {
            return engine;
        }
        match engine.gpu_copy().await {
            Ok((net, device, speed)) if prefer == Prefer::Fastest && speed.gpu_ms > speed.cpu_ms => {
                drop((net, device));
                engine.fallback = Some(format!(
                    "the CPU was faster than this WebGPU adapter in the warm-up ({:.0} against {:.0} ms a batch)",
                    speed.cpu_ms, speed.gpu_ms
                ));
            }
            Ok((net, device, _)) => engine.gpu = Some((net, device)),
            Err(why) => engine.fallback = Some(why),
        }
        engine
    }

    #[cfg(target_arch = "wasm32")]
    async fn gpu_copy(&self) -> Result<(ScaleNet, Device, WarmUpSpeed), String> {
        use burn::module::Module;
        let device = webgpu::device().await?;
        let net = self.cpu.clone().to_device(&device);
        let speed = webgpu::warm_up(&net, &self.cpu, self.input_px(), &device).await?;
        Ok((net, device, speed))
    }

    #[cfg(not(target_arch = "wasm32"))]
    async fn gpu_copy(&self) -> Result<(ScaleNet, Device, WarmUpSpeed), String> {
        Err("GPU inference outside the browser is `lise estimate --backend wgpu` (a build with that feature)".into())
    }

    pub fn meta(&self) -> &ModelMeta {
        &self.meta
    }

    /// The side of the network's input.
    pub fn input_px(&self) -> u32 {
        self.meta.network.input_px as u32
    }

    /// The backend the next batch runs on.
    pub fn backend(&self) -> BackendName {
        if self.gpu.is_some() { BackendName::WebGpu } else { BackendName::Cpu }
    }

    /// Why this engine runs on the CPU although the GPU was preferred.
    pub fn fallback(&self) -> Option<&str> {
        self.fallback.as_deref()
    }

    /// Drops the GPU for good, keeping `why` for the user.
    pub fn fall_back_to_cpu(&mut self, why: String) {
        self.gpu = None;
        self.fallback = Some(why);
    }

    /// The estimator's options with the patch size and input side that this
    /// model was trained for (the model decides them, not the caller).
    pub fn options(&self, options: &EstimateOptions) -> EstimateOptions {
        EstimateOptions { patch: self.meta.patch_spec(), ..*options }
    }

    /// One px/mm per input, on the current backend. A GPU that fails or
    /// answers with something that is not a scale is dropped and the batch
    /// rerun on the CPU.
    pub async fn predict(&mut self, inputs: &[Vec<f32>]) -> Result<Vec<f32>, PredictError> {
        if let Some((net, device)) = &self.gpu {
            match run_net(net, inputs, self.input_px(), device).await {
                Ok(scales) if scales.iter().all(|s| s.is_finite() && *s > 0.0) => return Ok(scales),
                Ok(scales) => {
                    let bad = scales.iter().find(|s| !(s.is_finite() && **s > 0.0)).copied().unwrap_or(f32::NAN);
                    self.fall_back_to_cpu(format!("WebGPU returned {bad} as a scale; the CPU took over"));
                }
                Err(e) => self.fall_back_to_cpu(format!("WebGPU failed ({}); the CPU took over", e.0)),
            }
        }
        run_net(&self.cpu, inputs, self.input_px(), &Device::flex()).await
    }
}

/// How long the warm-up batch took on each backend once compiled, ms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WarmUpSpeed {
    pub cpu_ms: f64,
    pub gpu_ms: f64,
}

/// The network's outputs for a batch, read back asynchronously (the only
/// way WebGPU can; on the CPU the read is ready at once).
pub async fn run_net(
    net: &ScaleNet,
    inputs: &[Vec<f32>],
    input_px: u32,
    device: &Device,
) -> Result<Vec<f32>, PredictError> {
    let x = batch_tensor(inputs, input_px, device)?;
    let data = net.forward(x).into_data_async().await.map_err(|e| PredictError(format!("{e:?}")))?;
    data.convert::<f32>().try_into_vec::<f32>().map_err(|e| PredictError(format!("{e:?}")))
}

/// A photo's scale from its texture, with where and how fast it ran.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScaleEstimate {
    #[serde(flatten)]
    pub estimate: Estimate,
    /// Its interval and warnings, by the model's calibration.
    pub confidence: Confidence,
    /// The backend that predicted the last batch.
    pub backend: BackendName,
    /// Why that is the CPU, when a GPU was preferred.
    pub fallback: Option<String>,
    /// Copies of the network that read its batches (1: this engine alone;
    /// more with [`spread::estimate_spread`]'s helpers).
    pub workers: usize,
    /// Wall time from sampling to the median, ms.
    pub ms: f64,
}

/// The scale of `photo` from `engine`'s model, away from `rois` and
/// `markers`, batch by batch: `on_batch` hears the progress after each batch
/// and cancels the estimate by breaking. Between batches the task yields to
/// the event loop, so a page that runs this on its own thread stays
/// responsive.
pub async fn estimate(
    photo: &GrayImage,
    rois: &[Roi],
    markers: &[Detection],
    engine: &mut Engine,
    options: &EstimateOptions,
    on_batch: impl FnMut(Progress) -> ControlFlow<()>,
) -> Result<ScaleEstimate, EstimateError> {
    spread::estimate_spread(photo, rois, markers, engine, &[], options, on_batch).await
}

/// Milliseconds on a monotonic clock: `performance.now()` in a page or a
/// worker, the process's clock natively.
pub fn now_ms() -> f64 {
    #[cfg(target_arch = "wasm32")]
    {
        PERFORMANCE.with(|p| p.as_ref().map_or_else(js_sys::Date::now, web_sys::Performance::now))
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        use std::sync::OnceLock;
        use std::time::Instant;
        static START: OnceLock<Instant> = OnceLock::new();
        START.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e3
    }
}

#[cfg(target_arch = "wasm32")]
thread_local! {
    /// The global scope's `performance`, looked up once: finding it through
    /// the global object costs about 2 ms a time in Chromium, which a
    /// clock read around one patch cannot afford.
    static PERFORMANCE: Option<web_sys::Performance> = {
        use wasm_bindgen::JsCast;
        js_sys::Reflect::get(&js_sys::global(), &"performance".into())
            .ok()
            .and_then(|p| p.dyn_into::<web_sys::Performance>().ok())
    };
}

/// Lets the event loop run (input, painting, messages) before the next batch.
pub async fn yield_now() {
    #[cfg(target_arch = "wasm32")]
    gloo_timers::future::TimeoutFuture::new(0).await;
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::ScaleNetConfig;
    use burn::module::Module;
    use image::Luma;

    pub(crate) fn tiny_engine() -> Engine {
        let network = ScaleNetConfig::new().with_width(0.25).with_input_px(32).with_head_width(8);
        let meta = ModelMeta::new(network.clone(), 120.0, [2.0, 10.0], "unit test");
        let net = network.init(&Device::flex()).with_output_bias(4.0).valid().fold_for_inference();
        Engine::cpu(LoadedModel { net, meta, integrity: crate::model_file::Integrity::Verified })
    }

    pub(crate) fn photo() -> GrayImage {
        GrayImage::from_fn(600, 400, |x, y| Luma([((x * 7 + y * 13) % 251) as u8]))
    }

    /// Polls `f` until it is done: every future here is ready or wakes
    /// itself at once (there is no event loop to wait on natively).
    pub(crate) fn block_on<F: std::future::Future>(f: F) -> F::Output {
        let mut f = std::pin::pin!(f);
        let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
        for _ in 0..1_000_000 {
            if let std::task::Poll::Ready(v) = f.as_mut().poll(&mut cx) {
                return v;
            }
        }
        panic!("the future never finished")
    }

    #[test]
    fn the_async_estimate_equals_the_synchronous_one() {
        let mut engine = tiny_engine();
        let options = EstimateOptions { patches: 12, batch: 5, seed: 3, ..Default::default() };
        let mut seen = Vec::new();
        let got = block_on(estimate(&photo(), &[], &[], &mut engine, &options, |p| {
            seen.push(p.batches_done);
            ControlFlow::Continue(())
        }))
        .unwrap();
        assert_eq!(seen, vec![1, 2, 3]);
        assert_eq!(got.backend, BackendName::Cpu);
        assert_eq!(got.fallback, None);
        assert!(got.ms >= 0.0);

        let options = engine.options(&options);
        let mut sync = crate::model::NetPredictor::new(&engine.cpu, engine.input_px(), Device::flex());
        let want = crate::estimate::estimate(&photo(), &[], &[], &options, &mut sync).unwrap();
        assert_eq!(got.estimate, want);
    }

    #[test]
    fn settings_name_the_preferences() {
        for p in [Prefer::Fastest, Prefer::Gpu, Prefer::Cpu] {
            assert_eq!(Prefer::from_setting(p.setting()), p);
        }
        assert_eq!(Prefer::from_setting("anything"), Prefer::Fastest);
    }

    #[test]
    fn the_model_decides_the_patch_size() {
        let engine = tiny_engine();
        let o = engine.options(&EstimateOptions::default());
        assert_eq!(o.patch, crate::patches::PatchSpec { size_px: 120.0, out_px: 32 });
    }

    #[test]
    fn breaking_cancels_and_names_how_far_it_got() {
        let mut engine = tiny_engine();
        let options = EstimateOptions { patches: 12, batch: 5, ..Default::default() };
        let err =
            block_on(estimate(&photo(), &[], &[], &mut engine, &options, |_| ControlFlow::Break(()))).unwrap_err();
        assert_eq!(err, EstimateError::Cancelled { done: 5, total: 12 });
    }

    #[test]
    fn no_gpu_outside_the_browser_is_said_plainly() {
        for prefer in [Prefer::Gpu, Prefer::Fastest] {
            let engine = block_on(Engine::start(tiny_engine_model(), prefer));
            assert_eq!(engine.backend(), BackendName::Cpu);
            assert!(engine.fallback().unwrap().contains("--backend wgpu"), "{:?}", engine.fallback());
        }
        let engine = block_on(Engine::start(tiny_engine_model(), Prefer::Cpu));
        assert_eq!(engine.fallback(), None);
    }

    fn tiny_engine_model() -> LoadedModel {
        let e = tiny_engine();
        LoadedModel { net: e.cpu, meta: e.meta, integrity: crate::model_file::Integrity::Verified }
    }

    #[test]
    fn a_json_estimate_names_its_backend_and_time() {
        let mut engine = tiny_engine();
        let options = EstimateOptions { patches: 6, batch: 6, ..Default::default() };
        let got = block_on(estimate(&photo(), &[], &[], &mut engine, &options, |_| ControlFlow::Continue(()))).unwrap();
        let json = serde_json::to_value(&got).unwrap();
        assert_eq!(json["backend"], "cpu");
        assert_eq!(json["patches"], 6);
        assert!(json["px_per_mm"].as_f64().unwrap() > 0.0 && json["ms"].is_number());
    }
}
