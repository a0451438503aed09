//! LISE: scale estimation and measurement for the visual inspection of civil
//! structures from a single photo.
//!
//! The library is shared by both faces of the crate, the web app (wasm32) and
//! the native command-line binary. Its modules in layers, each using only
//! those before it in this list (`tests/native/layers.rs` checks it):
//! - primitives: [`geometry`], [`fsutil`] (bounded reads of regular files,
//!   atomic writes, checksums, folder locks), [`photo`] (bounded decoding),
//!   [`stats`] (quantiles, spread), `parallel` (rayon where there are
//!   threads);
//! - domain: [`marker`] (ArUco dictionaries, detection, scale from a marker);
//!   [`patches`] (sampling texture patches away from the marker and ROIs,
//!   the rotated area-averaged cut, augmentation, normalisation);
//!   [`measure`] (ROI geometry to physical lengths, areas and crack widths
//!   with the range the scale allows, IAEA width grades, the results table,
//!   the scale across a tilted photo);
//! - the estimator and its network: [`estimate`] (a photo's scale from its
//!   background patches through any [`estimate::PatchPredictor`]:
//!   exclusions, batches, median, interval); [`site`] (a structure's marker
//!   photos as labelled examples, and the quick correction of a model's
//!   output they give, checked on photos left out); [`model`] (MobileNetV2 with the
//!   scale-regression head, device-agnostic: one such predictor);
//!   [`model_file`] (weights plus metadata in one checked file); [`tune`]
//!   (a model's last layer tuned to one structure on its marker photos'
//!   examples, checked as the correction is);
//!   [`inference`] (a loaded model on the CPU or WebGPU, and the async
//!   estimate the app and the browser tests call);
//! - [`synth`] (procedural survey scenes with exact ground truth);
//! - native only: [`survey`] (labelling a folder of photos by their markers);
//!   [`dataset`] (labels → a balanced, scene-split patch manifest, and
//!   cutting its patches); [`evaluate`] (the accuracy report: the thesis's
//!   table and plots); [`train`] (the resumable training loop);
//! - the photo view's arithmetic: [`view`] (zoom and pan, hit testing of
//!   ROIs and their vertices, the patch histogram's bins);
//! - the app: [`app`] (its state and reducer, the inspection record and the
//!   worker's messages in plain Rust on every target; in the browser only,
//!   the page's Yew components with feature `ui`, and the analysis worker's
//!   side with feature `net`).
//!
//! Feature `net` (the default) brings the network: [`model`], [`model_file`],
//! [`inference`], training and evaluation. The web page is built without it
//! and hands that work to its worker.

pub mod estimate;
pub mod fsutil;
pub mod geometry;
#[cfg(feature = "net")]
pub mod inference;
pub mod marker;
pub mod measure;
#[cfg(feature = "net")]
pub mod model;
#[cfg(feature = "net")]
pub mod model_file;
mod parallel;
pub mod patches;
pub mod photo;
pub mod site;
pub mod stats;
pub mod synth;
pub mod tune;
pub mod view;

#[cfg(all(not(target_arch = "wasm32"), feature = "net"))]
pub mod dataset;
#[cfg(all(not(target_arch = "wasm32"), feature = "net"))]
pub mod evaluate;
#[cfg(not(target_arch = "wasm32"))]
pub mod survey;
#[cfg(all(not(target_arch = "wasm32"), feature = "net"))]
pub mod train;

pub mod app;
