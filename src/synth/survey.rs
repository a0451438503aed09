//! Writing a synthetic survey to disk (native only): one folder per scene,
//! each image with its ground truth beside it, and `survey.json` at the root.
//!
//! ```text
//! <out>/survey.json
//! <out>/scene_000/img_000.jpg
//! <out>/scene_000/img_000.json
//! ```

use super::SynthError;
use super::encode::encode;
use super::render::render_with;
use super::sample::{ImageFormat, SurveyOptions, scene_spec};
use super::texture::photo::PhotoLibrary;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The root file of a survey: how it was made and what it holds.
#[derive(Debug, Serialize)]
struct SurveyManifest<'a> {
    generator: &'static str,
    version: &'static str,
    options: &'a SurveyOptions,
    /// Image paths relative to the root, scene by scene.
    images: Vec<String>,
}

/// What was written for one image.
#[derive(Debug, Clone)]
pub struct WrittenImage {
    pub image: PathBuf,
    pub truth: PathBuf,
    pub px_per_mm: f64,
}

/// Folder name of scene `s`.
pub fn scene_name(scene: usize) -> String {
    format!("scene_{scene:03}")
}

/// File stem of image `i` within its scene.
pub fn image_stem(image: usize) -> String {
    format!("img_{image:03}")
}

/// Renders and writes every image of the survey under `out`, calling
/// `on_image` after each (for progress). Existing files of the same names are
/// replaced; nothing else in `out` is touched. Texture photos are read (and
/// checked) once, before the first image.
pub fn write_survey(
    options: &SurveyOptions,
    out: &Path,
    mut on_image: impl FnMut(&WrittenImage),
) -> Result<Vec<WrittenImage>, SynthError> {
    options.validate()?;
    let options = &options.resolved();
    let photos = load_photos(options)?;
    let mut written = Vec::new();
    for scene in 0..options.scenes {
        let folder = out.join(scene_name(scene));
        std::fs::create_dir_all(&folder).map_err(|source| SynthError::Io { path: folder.clone(), source })?;
        for index in 0..options.images_per_scene {
            let image = write_image(options, photos.as_ref(), &folder, scene, index)?;
            on_image(&image);
            written.push(image);
        }
    }
    let manifest = SurveyManifest {
        generator: "lise synth",
        version: env!("CARGO_PKG_VERSION"),
        options,
        images: written
            .iter()
            .map(|w| w.image.strip_prefix(out).unwrap_or(&w.image).to_string_lossy().replace('\\', "/"))
            .collect(),
    };
    write_file(&out.join("survey.json"), &json_bytes(&manifest)?)?;
    Ok(written)
}

/// The survey's texture photos, if it has any.
fn load_photos(options: &SurveyOptions) -> Result<Option<PhotoLibrary>, SynthError> {
    let (Some(photos), Some(px_per_mm)) = (&options.photos, options.photo_px_per_mm()) else { return Ok(None) };
    PhotoLibrary::load(photos, px_per_mm).map(Some)
}

/// Renders image `index` of `scene` and writes it with its truth into `folder`.
fn write_image(
    options: &SurveyOptions,
    photos: Option<&PhotoLibrary>,
    folder: &Path,
    scene: usize,
    index: usize,
) -> Result<WrittenImage, SynthError> {
    let spec = scene_spec(options, scene, index)?;
    let mut rendered = render_with(&spec, photos)?;
    let name = format!("{}.{}", image_stem(index), options.format.extension());
    rendered.truth.image = name.clone();
    let quality = spec.effects.jpeg_quality.unwrap_or(90);
    let format = if spec.effects.jpeg_quality.is_some() { options.format } else { ImageFormat::Png };
    let image_path = folder.join(&name);
    write_file(&image_path, &encode(&rendered.image, format, quality)?)?;
    let truth_path = folder.join(format!("{}.json", image_stem(index)));
    write_file(&truth_path, &json_bytes(&rendered.truth)?)?;
    Ok(WrittenImage { image: image_path, truth: truth_path, px_per_mm: rendered.truth.px_per_mm })
}

fn json_bytes(value: &impl Serialize) -> Result<Vec<u8>, SynthError> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    Ok(bytes)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), SynthError> {
    crate::fsutil::write_atomically(path, bytes).map_err(|source| SynthError::Io { path: path.to_owned(), source })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::sample::Span;

    #[test]
    fn writes_the_layout_and_is_byte_identical_for_a_seed() {
        let options = SurveyOptions {
            scenes: 2,
            images_per_scene: 2,
            width: 200,
            height: 160,
            px_per_mm: Span::new(0.6, 0.9),
            ..SurveyOptions::default()
        };
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let written = write_survey(&options, a.path(), |_| {}).unwrap();
        write_survey(&options, b.path(), |_| {}).unwrap();
        assert_eq!(written.len(), 4);
        for rel in ["survey.json", "scene_000/img_000.jpg", "scene_001/img_001.json"] {
            let (x, y) = (std::fs::read(a.path().join(rel)).unwrap(), std::fs::read(b.path().join(rel)).unwrap());
            assert_eq!(x, y, "{rel} differs between runs");
        }
        let truth: crate::synth::GroundTruth =
            serde_json::from_slice(&std::fs::read(a.path().join("scene_001/img_001.json")).unwrap()).unwrap();
        assert_eq!(truth.image, "img_001.jpg");
        assert_eq!(truth.markers.len(), 1);
    }
}
