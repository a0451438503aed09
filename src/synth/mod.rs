//! Procedural survey scenes with exact ground truth.
//!
//! A scene is a flat surface (concrete, asphalt or masonry, modelled in
//! millimetres) with printed markers and decoys lying on it, photographed by a
//! pinhole camera: tilted up to tens of degrees, rolled, at a chosen scale,
//! then blurred, lit unevenly, tone-mapped, noised and JPEG-compressed. Since
//! every pixel comes from one known plane-to-image homography, the truth is
//! exact: each marker's corners and the px/mm anywhere in the image.
//!
//! Uses: testing the marker detector (tiny, tilted, cut and decoy markers) and
//! the survey labeller, and training the scale estimator on surfaces whose
//! true scale is known without a marker.
//!
//! Parts:
//! - [`render()`]: one image from a fully specified [`SceneSpec`];
//! - [`sample`]: [`SurveyOptions`] with ranges, and the seeded draw of each
//!   image's spec ([`scene_spec`]);
//! - [`write_survey`] (native only): a survey folder with truth files;
//! - [`camera`], [`texture`], [`mod@print`], [`effects`]: the models;
//!   [`texture::photo`] lays real surface photos on the plane instead.
//!
//! Determinism: every random choice derives from the seeds (ChaCha8 for the
//! per-image draws, a stateless integer hash inside the renderer), so the same
//! seed and options give byte-identical files on any thread count.

pub mod camera;
pub mod effects;
mod encode;
pub mod noise;
pub mod print;
pub mod render;
mod rows;
pub mod sample;
#[cfg(not(target_arch = "wasm32"))]
pub mod survey;
pub mod texture;
pub mod truth;

pub use camera::{CameraPose, PlaneView};
pub use effects::Effects;
pub use encode::encode;
pub use print::{MarkerContent, MarkerSpec};
pub use render::{Rendered, SceneSpec, render, render_with};
pub use sample::{ImageFormat, RANGES, Span, SurveyOptions, TextureChoice, scene_spec};
#[cfg(not(target_arch = "wasm32"))]
pub use survey::{WrittenImage, write_survey};
pub use texture::TextureKind;
pub use texture::photo::{PhotoLibrary, PhotoPart, PhotoPlacement, PhotoTextures};
pub use truth::{CameraTruth, GroundTruth, MarkerTruth, PhotoTruth};

use std::path::PathBuf;

/// Why a scene could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("unknown marker dictionary `{0}`")]
    UnknownDictionary(String),
    #[error("{0}")]
    Invalid(String),
    #[error("could not encode the image: {0}")]
    Encode(#[from] image::ImageError),
    #[error("could not serialise the ground truth: {0}")]
    Json(#[from] serde_json::Error),
    #[error("texture photo {}: {reason}", path.display())]
    Photo { path: PathBuf, reason: String },
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
}
