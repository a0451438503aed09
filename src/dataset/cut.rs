//! Cutting a manifest's patches out of its photos: in memory for a trainer,
//! or to PNG files (`<out>/<split>/<index>.png`, the index being the patch's
//! place in the manifest).
//!
//! Each photo is decoded once for all its patches, photos in parallel; a
//! photo whose size differs from the manifest's is refused, since its
//! patches would be cut from the wrong places.

use super::DatasetError;
use super::manifest::{Manifest, PatchEntry};
use crate::patches::cut_patch;
use crate::photo::decode_gray;
use image::GrayImage;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The file a patch is written to, relative to the output folder.
pub fn patch_file(index: usize, entry: &PatchEntry) -> PathBuf {
    PathBuf::from(entry.split.to_string()).join(format!("{index:06}.png"))
}

/// Where the photo of a manifest path is: relative paths are taken from
/// `base` when given (e.g. the folder `lise label` ran in), else from the
/// current folder.
pub fn photo_path(base: Option<&Path>, photo: &str) -> PathBuf {
    match base {
        Some(b) if Path::new(photo).is_relative() => b.join(photo),
        _ => PathBuf::from(photo),
    }
}

/// Reads a photo and checks it is the size the manifest planned for.
pub fn load_photo(path: &Path, width: u32, height: u32) -> Result<GrayImage, DatasetError> {
    let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_PHOTO_FILE_BYTES)
        .map_err(|source| DatasetError::Read { path: path.into(), source })?;
    let img = decode_gray(&bytes).map_err(|source| DatasetError::Photo { path: path.into(), source })?;
    if img.dimensions() != (width, height) {
        return Err(DatasetError::PhotoChanged {
            path: path.into(),
            reason: format!(
                "the photo is {}×{} px but was labelled at {width}×{height}: it changed since, so its patches would be misplaced",
                img.width(),
                img.height()
            ),
        });
    }
    Ok(img)
}

/// What [`write_patch_images`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CutSummary {
    pub photos: usize,
    pub patches: usize,
}

/// Cuts every patch of the manifest and writes it as PNG under `out_dir`
/// (see [`patch_file`]); `progress` is told each photo's patch count as it
/// is done. Stops at the first photo that cannot be read or written.
pub fn write_patch_images(
    manifest: &Manifest,
    base: Option<&Path>,
    out_dir: &Path,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<CutSummary, DatasetError> {
    let mut by_photo: BTreeMap<&str, Vec<(usize, &PatchEntry)>> = BTreeMap::new();
    for (i, p) in manifest.patches.iter().enumerate() {
        by_photo.entry(p.photo.as_str()).or_default().push((i, p));
    }
    let sizes: BTreeMap<&str, (u32, u32)> =
        manifest.photos.iter().map(|p| (p.path.as_str(), (p.width, p.height))).collect();
    for split in manifest.patches.iter().map(|p| p.split.to_string()).collect::<std::collections::BTreeSet<_>>() {
        let dir = out_dir.join(split);
        std::fs::create_dir_all(&dir).map_err(|source| DatasetError::Write { path: dir, source })?;
    }
    by_photo.par_iter().try_for_each(|(photo, entries)| {
        let path = photo_path(base, photo);
        let &(w, h) = sizes.get(photo).ok_or_else(|| DatasetError::Manifest {
            path: path.clone(),
            reason: "has patches in the manifest but is not among its photos".into(),
        })?;
        let img = load_photo(&path, w, h)?;
        for &(index, entry) in entries {
            let file = out_dir.join(patch_file(index, entry));
            cut_patch(&img, &entry.patch(), manifest.out_px)
                .save_with_format(&file, image::ImageFormat::Png)
                .map_err(|source| DatasetError::Encode { path: file, source })?;
        }
        progress(entries.len());
        Ok(())
    })?;
    Ok(CutSummary { photos: by_photo.len(), patches: manifest.patches.len() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{DatasetConfig, LabelRow, PatchSizeRule, plan_dataset};
    use crate::geometry::Point;
    use image::Luma;

    #[test]
    fn writes_every_patch_and_refuses_a_changed_photo() {
        let dir = tempfile::tempdir().unwrap();
        let mut rows = Vec::new();
        for s in 0..3 {
            let rel = format!("photos/s{s}/a.png");
            let file = dir.path().join(&rel);
            std::fs::create_dir_all(file.parent().unwrap()).unwrap();
            GrayImage::from_fn(400, 300, |x, y| Luma([((x + y * 3 + s * 50) % 256) as u8])).save(&file).unwrap();
            let m = [Point::new(20.0, 20.0), Point::new(60.0, 20.0), Point::new(60.0, 60.0), Point::new(20.0, 60.0)];
            rows.push(LabelRow::labelled(&rel, &format!("s{s}"), 400, 300, 1.0 + s as f64, m));
        }
        let cfg = DatasetConfig {
            patch_size: PatchSizeRule::Fixed { px: 100.0 },
            out_px: 32,
            train_patches_per_bin: 4,
            validation_patches_per_bin: 2,
            test_patches_per_photo: 3,
            ..DatasetConfig::default()
        };
        let manifest = plan_dataset(&rows, &cfg).unwrap();
        let out = dir.path().join("patches");
        let done = std::sync::atomic::AtomicUsize::new(0);
        let summary = write_patch_images(&manifest, Some(dir.path()), &out, &|n| {
            done.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
        assert_eq!(summary, CutSummary { photos: 3, patches: 9 });
        assert_eq!(done.into_inner(), 9);
        for (i, p) in manifest.patches.iter().enumerate() {
            let written = image::open(out.join(patch_file(i, p))).unwrap().into_luma8();
            let img = image::open(dir.path().join(&p.photo)).unwrap().into_luma8();
            assert_eq!(written, cut_patch(&img, &p.patch(), 32));
        }
        // The same photo turned on its side is not the one that was planned.
        let first = dir.path().join(&rows[0].path);
        GrayImage::new(300, 400).save(&first).unwrap();
        let err = write_patch_images(&manifest, Some(dir.path()), &out, &|_| {}).unwrap_err().to_string();
        assert!(err.contains("s0/a.png: the photo is 300×400 px but was labelled at 400×300"), "{err}");
    }
}
