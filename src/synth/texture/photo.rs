//! Real photographs of surfaces as the texture of a synthetic scene.
//!
//! A photo is taken to show its surface frontally at a nominal `px_per_mm`
//! (its physical resolution), so a world point in mm maps to a photo pixel by
//! one scale; the camera's homography then decides the rendered scale, and the
//! ground truth stays exact, as for the procedural families.
//!
//! - Region: only part of each photo is used. `--texture-part train` takes the
//!   first `split` of its width, `test` the rest, `all` the whole photo, so a
//!   training survey and a test survey never show the same pixels. The region
//!   is cropped before anything else is computed from it: no filter can reach
//!   across the cut.
//! - Tiling: a camera usually sees more surface than the region holds, so the
//!   region repeats, mirrored at each of its edges (period twice its size).
//!   Mirrored copies meet with equal tones, so there are no seams for the
//!   estimator to learn.
//! - Filtering: the region's mip pyramid (each level the 2 × 2 box average of
//!   the one below) is sampled bilinearly on the two levels whose texel sizes
//!   bracket the pixel footprint, and the two are blended (trilinear). A
//!   render far below the photo's resolution then averages the photo's
//!   texels instead of picking a few of them, so it is not aliased.
//! - Placement: each scene draws an offset within the mirrored period and a
//!   turn by a multiple of 90°, so scenes of one photo show different parts of
//!   it; the images of one scene share them, as photos of one spot do.

use super::Surface;
use crate::synth::SynthError;
use image::GrayImage;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The smallest photo side accepted, px: smaller photos hold too little
/// surface to be worth tiling, and tiling them would repeat visibly.
pub const MIN_PHOTO_SIDE_PX: u32 = 256;

/// The narrowest region accepted after the split, px.
pub const MIN_REGION_WIDTH_PX: u32 = 128;

/// The fewest distinct grey levels a region may have: fewer is a blank
/// image (one flat tone, perhaps with a level or two of compression noise: a
/// lens cap, a failed export), not a surface.
pub const MIN_DISTINCT_TONES: usize = 4;

/// Which part of each photo a survey renders from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhotoPart {
    /// The first `split` of the width.
    Train,
    /// The rest of the width.
    Test,
    /// The whole photo.
    All,
}

impl PhotoPart {
    pub fn name(self) -> &'static str {
        match self {
            PhotoPart::Train => "train",
            PhotoPart::Test => "test",
            PhotoPart::All => "all",
        }
    }

    /// The columns `[x0, x1)` of a photo `width` px wide that this part covers.
    pub fn columns(self, width: u32, split: f64) -> (u32, u32) {
        let cut = ((width as f64 * split).round() as u32).min(width);
        match self {
            PhotoPart::Train => (0, cut),
            PhotoPart::Test => (cut, width),
            PhotoPart::All => (0, width),
        }
    }
}

impl fmt::Display for PhotoPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PhotoPart {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [PhotoPart::Train, PhotoPart::Test, PhotoPart::All]
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown photo part `{s}` (expected train, test or all)"))
    }
}

/// The survey's texture photos: which files, at what resolution, which part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoTextures {
    pub files: Vec<PathBuf>,
    /// The photos' nominal resolution, px/mm; `None` for the survey's default
    /// (see `sample::default_photo_px_per_mm`).
    pub px_per_mm: Option<f64>,
    pub part: PhotoPart,
    /// Fraction of each photo's width that is the training region.
    pub split: f64,
}

/// Where a scene lies on its photo: which photo, the offset into the mirrored
/// period (fractions of twice the region's width and height) and the turn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhotoPlacement {
    /// Index into the survey's photo files.
    pub photo: usize,
    pub offset: [f64; 2],
    /// Counter-clockwise turns of the photo by 90°.
    pub quarter_turns: u8,
}

/// One level of a mip pyramid: tones in `[0, 1]`, row-major.
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    texels: Vec<f32>,
}

impl Level {
    fn from_gray(img: &GrayImage) -> Level {
        let texels = img.as_raw().iter().map(|&v| f32::from(v) / 255.0).collect();
        Level { width: img.width() as usize, height: img.height() as usize, texels }
    }

    /// The next coarser level: 2 × 2 box averages. An odd last row or column
    /// is averaged with itself, which is what mirroring at the edge gives.
    fn halved(&self) -> Level {
        let (width, height) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let at = |x: usize, y: usize| self.texels[y.min(self.height - 1) * self.width + x.min(self.width - 1)];
        let mut texels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let (x0, y0) = (2 * x, 2 * y);
                texels.push((at(x0, y0) + at(x0 + 1, y0) + at(x0, y0 + 1) + at(x0 + 1, y0 + 1)) / 4.0);
            }
        }
        Level { width, height, texels }
    }

    /// Bilinear tone at `(x, y)` in this level's texels (centres at + 0.5),
    /// tiled by mirrored repeats.
    fn bilinear(&self, x: f64, y: f64) -> f32 {
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (ix, iy) = (fx.floor(), fy.floor());
        let (tx, ty) = ((fx - ix) as f32, (fy - iy) as f32);
        let (x0, x1) = (mirror(ix as i64, self.width), mirror(ix as i64 + 1, self.width));
        let (y0, y1) = (mirror(iy as i64, self.height), mirror(iy as i64 + 1, self.height));
        let at = |x: usize, y: usize| self.texels[y * self.width + x];
        let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
        let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
        top * (1.0 - ty) + bottom * ty
    }
}

/// Index `i` folded into `0..n` by mirrored repeats (period `2n`): …, 1, 0,
/// 0, 1, …, n − 1, n − 1, n − 2, …
fn mirror(i: i64, n: usize) -> usize {
    let period = 2 * n as i64;
    let m = i.rem_euclid(period);
    (if m >= n as i64 { period - 1 - m } else { m }) as usize
}

/// A region's mip pyramid, finest level first, down to one texel.
#[derive(Debug, Clone)]
struct Pyramid {
    levels: Vec<Level>,
}

impl Pyramid {
    fn new(img: &GrayImage) -> Pyramid {
        let mut levels = vec![Level::from_gray(img)];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let next = last.halved();
            levels.push(next);
        }
        Pyramid { levels }
    }

    /// Tone at `(u, v)` in finest-level texels for a footprint of `footprint`
    /// finest texels. Each level is addressed in fractions of its own size,
    /// so that every level spans exactly the region (odd sizes round up when
    /// halved) and all mirror at the same place.
    fn sample(&self, u: f64, v: f64, footprint: f64) -> f32 {
        let finest = &self.levels[0];
        let (s, t) = (u / finest.width as f64, v / finest.height as f64);
        let at = |k: usize| {
            let level = &self.levels[k];
            level.bilinear(s * level.width as f64, t * level.height as f64)
        };
        let lod = footprint.max(1.0).log2();
        let coarsest = self.levels.len() - 1;
        let lower = (lod.floor() as usize).min(coarsest);
        let blend = (lod - lower as f64).clamp(0.0, 1.0) as f32;
        if lower == coarsest || blend == 0.0 {
            return at(lower);
        }
        at(lower) * (1.0 - blend) + at(lower + 1) * blend
    }
}

/// One photo, decoded, checked and cut to the survey's part of it.
#[derive(Debug, Clone)]
pub struct PhotoTexture {
    /// The file as given (for errors and the ground truth).
    pub file: PathBuf,
    /// The whole photo's size, px.
    pub photo_size: (u32, u32),
    /// Columns `[x0, x1)` of the photo that the region covers.
    pub columns: (u32, u32),
    pyramid: Pyramid,
}

impl PhotoTexture {
    /// Reads, decodes and checks the photo at `path` (see [`Self::from_gray`]).
    pub fn load(path: &Path, part: PhotoPart, split: f64) -> Result<PhotoTexture, SynthError> {
        let bytes = crate::fsutil::read_file(path, crate::fsutil::MAX_PHOTO_FILE_BYTES)
            .map_err(|e| photo_error(path, format!("cannot read it: {e}")))?;
        let gray = crate::photo::decode_gray(&bytes).map_err(|e| photo_error(path, e.to_string()))?;
        PhotoTexture::from_gray(path, gray, part, split)
    }

    /// Checks a decoded photo (large enough, not blank, a wide enough region)
    /// and prepares the pyramid of its `part`. `file` names it in errors.
    pub fn from_gray(file: &Path, photo: GrayImage, part: PhotoPart, split: f64) -> Result<PhotoTexture, SynthError> {
        let (width, height) = photo.dimensions();
        if width.min(height) < MIN_PHOTO_SIDE_PX {
            return Err(photo_error(
                file,
                format!(
                    "it is {width}×{height} px; a texture photo needs at least {MIN_PHOTO_SIDE_PX} px on each side"
                ),
            ));
        }
        let (x0, x1) = part.columns(width, split);
        if x1 - x0 < MIN_REGION_WIDTH_PX {
            return Err(photo_error(
                file,
                format!(
                    "its {part} region is {} px wide after the split at {split} (at least {MIN_REGION_WIDTH_PX} px \
                     needed); use a wider photo or another --texture-split",
                    x1 - x0
                ),
            ));
        }
        let region = image::imageops::crop_imm(&photo, x0, 0, x1 - x0, height).to_image();
        let tones = distinct_tones(&region);
        if tones < MIN_DISTINCT_TONES {
            return Err(photo_error(
                file,
                format!(
                    "its {part} region has only {tones} distinct grey level(s) (at least {MIN_DISTINCT_TONES} needed): \
                     a blank image shows no surface"
                ),
            ));
        }
        Ok(PhotoTexture {
            file: file.to_owned(),
            photo_size: (width, height),
            columns: (x0, x1),
            pyramid: Pyramid::new(&region),
        })
    }

    /// The region's size, px.
    pub fn region_size(&self) -> (usize, usize) {
        let finest = &self.pyramid.levels[0];
        (finest.width, finest.height)
    }
}

fn distinct_tones(img: &GrayImage) -> usize {
    let mut seen = [false; 256];
    img.as_raw().iter().for_each(|&v| seen[v as usize] = true);
    seen.iter().filter(|&&s| s).count()
}

fn photo_error(file: &Path, reason: String) -> SynthError {
    SynthError::Photo { path: file.to_owned(), reason }
}

/// The survey's photos, loaded once and shared by every scene.
#[derive(Debug, Clone)]
pub struct PhotoLibrary {
    /// The photos' nominal resolution, px/mm.
    pub px_per_mm: f64,
    pub photos: Vec<PhotoTexture>,
}

impl PhotoLibrary {
    /// Loads every file of `textures`, stopping at the first that fails, with
    /// `px_per_mm` as the photos' nominal resolution.
    pub fn load(textures: &PhotoTextures, px_per_mm: f64) -> Result<PhotoLibrary, SynthError> {
        let photos = textures
            .files
            .iter()
            .map(|f| PhotoTexture::load(f, textures.part, textures.split))
            .collect::<Result<_, _>>()?;
        Ok(PhotoLibrary { px_per_mm, photos })
    }

    /// The surface of a scene placed by `placement`; `None` when it names a
    /// photo the library does not hold.
    pub fn surface(&self, placement: PhotoPlacement) -> Option<PhotoSurface<'_>> {
        let photo = self.photos.get(placement.photo)?;
        Some(PhotoSurface::new(photo, self.px_per_mm, placement))
    }
}

/// A photo's region laid on the world plane: `px_per_mm` photo pixels per mm,
/// turned and shifted by the scene's placement, tiled by mirrored repeats.
#[derive(Debug, Clone, Copy)]
pub struct PhotoSurface<'a> {
    photo: &'a PhotoTexture,
    px_per_mm: f64,
    quarter_turns: u8,
    /// The region pixel that the world origin lands on.
    origin: (f64, f64),
}

impl<'a> PhotoSurface<'a> {
    pub fn new(photo: &'a PhotoTexture, px_per_mm: f64, placement: PhotoPlacement) -> PhotoSurface<'a> {
        let (w, h) = photo.region_size();
        let origin = (placement.offset[0] * 2.0 * w as f64, placement.offset[1] * 2.0 * h as f64);
        PhotoSurface { photo, px_per_mm, quarter_turns: placement.quarter_turns % 4, origin }
    }

    /// Region pixel coordinates of world point `(x, y)` mm.
    fn region_point(&self, x: f64, y: f64) -> (f64, f64) {
        let (x, y) = match self.quarter_turns {
            0 => (x, y),
            1 => (-y, x),
            2 => (-x, -y),
            _ => (y, -x),
        };
        (self.origin.0 + x * self.px_per_mm, self.origin.1 + y * self.px_per_mm)
    }
}

impl Surface for PhotoSurface<'_> {
    fn tone(&self, x: f64, y: f64, mm_per_px: f64) -> f32 {
        let (u, v) = self.region_point(x, y);
        self.photo.pyramid.sample(u, v, mm_per_px * self.px_per_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    fn texture(img: GrayImage, part: PhotoPart, split: f64) -> PhotoTexture {
        PhotoTexture::from_gray(Path::new("test.png"), img, part, split).unwrap()
    }

    fn at_origin(photo: usize) -> PhotoPlacement {
        PhotoPlacement { photo, offset: [0.0, 0.0], quarter_turns: 0 }
    }

    /// A photo whose tone is its column, so positions can be read back.
    fn ramp(width: u32, height: u32) -> GrayImage {
        GrayImage::from_fn(width, height, |x, _| Luma([(x % 256) as u8]))
    }

    #[test]
    fn mirrored_indices_fold_back_at_both_ends() {
        let folded: Vec<usize> = (-4..8).map(|i| mirror(i, 3)).collect();
        assert_eq!(folded, [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1]);
    }

    #[test]
    fn mirror_tiling_is_continuous_at_the_region_edges() {
        let photo = texture(ramp(256, 256), PhotoPart::All, 0.7);
        let surface = PhotoSurface::new(&photo, 1.0, at_origin(0));
        let fine = 0.01;
        for edge in [0.0, 256.0, 512.0, -256.0] {
            let (before, after) = (surface.tone(edge - 0.05, 10.0, fine), surface.tone(edge + 0.05, 10.0, fine));
            assert!((before - after).abs() < 1e-3, "seam at x = {edge}: {before} vs {after}");
        }
        // Mirrored, not wrapped: beyond the right edge the ramp runs back down.
        assert!(surface.tone(300.0, 10.0, fine) < surface.tone(250.0, 10.0, fine));
        assert!((surface.tone(256.0 + 10.5, 10.0, fine) - surface.tone(256.0 - 10.5, 10.0, fine)).abs() < 1e-6);
    }

    #[test]
    fn a_coarse_footprint_averages_a_fine_checkerboard_to_grey() {
        // Black and white cells of one photo pixel, each a level or two off so
        // that the photo is not refused as blank.
        let checker = GrayImage::from_fn(512, 512, |x, y| {
            let off = ((x / 2 + y / 2) % 4) as u8;
            Luma([if (x + y) % 2 == 0 { off } else { 255 - off }])
        });
        let photo = texture(checker, PhotoPart::All, 0.7);
        let surface = PhotoSurface::new(&photo, 10.0, at_origin(0));
        for k in 0..200 {
            let (x, y) = (k as f64 * 1.37, k as f64 * 0.91);
            let tone = surface.tone(x, y, 0.8); // 8 photo px per rendered pixel
            assert!((tone - 0.5).abs() < 0.02, "at ({x}, {y}): {tone}");
        }
        // At the native resolution the checkerboard is still there.
        let (a, b) = (surface.tone(0.05, 0.05, 0.1), surface.tone(0.15, 0.05, 0.1));
        assert!((a - b).abs() > 0.9, "{a} vs {b}");
    }

    #[test]
    fn each_part_samples_only_its_own_columns() {
        let halves = GrayImage::from_fn(400, 300, |x, y| {
            let grain = ((x * 7 + y * 13) % 21) as u8;
            Luma([if x < 200 { 20 + grain } else { 200 + grain }])
        });
        for (part, range) in [(PhotoPart::Train, 19.9..=40.1), (PhotoPart::Test, 199.9..=220.1)] {
            let photo = texture(halves.clone(), part, 0.5);
            assert_eq!(photo.region_size(), (200, 300));
            let surface =
                PhotoSurface::new(&photo, 2.0, PhotoPlacement { photo: 0, offset: [0.3, 0.6], quarter_turns: 1 });
            for k in 0..2000 {
                let (x, y, footprint) = (k as f64 * 3.1 - 2000.0, k as f64 * 1.7 - 900.0, 0.1 * (k % 300) as f64);
                let level = surface.tone(x, y, footprint) * 255.0;
                assert!(range.contains(&level), "{part}: {level} at ({x}, {y}), footprint {footprint}");
            }
        }
    }

    #[test]
    fn placement_turns_and_shifts_the_photo() {
        let photo = texture(ramp(256, 256), PhotoPart::All, 0.7);
        let (fine, placed) = (0.01, |offset, turns| PhotoPlacement { photo: 0, offset, quarter_turns: turns });
        let plain = PhotoSurface::new(&photo, 1.0, placed([0.0, 0.0], 0));
        let turned = PhotoSurface::new(&photo, 1.0, placed([0.0, 0.0], 1));
        let shifted = PhotoSurface::new(&photo, 1.0, placed([0.25, 0.0], 0));
        // The ramp runs along world x unturned, along world y after a quarter turn.
        assert!(plain.tone(100.5, 5.5, fine) > plain.tone(50.5, 5.5, fine));
        assert_eq!(turned.tone(100.5, 5.5, fine), turned.tone(50.5, 5.5, fine));
        assert!((shifted.tone(20.5, 5.5, fine) - plain.tone(128.0 + 20.5, 5.5, fine)).abs() < 1e-6);
    }

    #[test]
    fn bad_photos_are_refused_with_the_file_and_the_reason() {
        let message = |img: GrayImage, part, split| {
            PhotoTexture::from_gray(Path::new("wall.png"), img, part, split).unwrap_err().to_string()
        };
        let small = message(ramp(200, 300), PhotoPart::All, 0.7);
        assert!(small.contains("wall.png") && small.contains("200×300"), "{small}");
        let blank = message(GrayImage::from_pixel(300, 300, Luma([128])), PhotoPart::All, 0.7);
        assert!(blank.contains("wall.png") && blank.contains("blank"), "{blank}");
        let narrow = message(ramp(300, 300), PhotoPart::Test, 0.7);
        assert!(narrow.contains("test region is 90 px wide"), "{narrow}");

        let dir = tempfile::tempdir().unwrap();
        let text = dir.path().join("notes.jpg");
        std::fs::write(&text, b"not a photo").unwrap();
        let not_image = PhotoTexture::load(&text, PhotoPart::All, 0.7).unwrap_err().to_string();
        assert!(not_image.contains("notes.jpg") && not_image.contains("not an image"), "{not_image}");
        let missing = PhotoTexture::load(&dir.path().join("gone.png"), PhotoPart::All, 0.7).unwrap_err().to_string();
        assert!(missing.contains("gone.png") && missing.contains("cannot read"), "{missing}");
    }

    #[test]
    fn parts_parse_and_split_the_width() {
        assert_eq!("TEST".parse::<PhotoPart>().unwrap(), PhotoPart::Test);
        assert!("half".parse::<PhotoPart>().is_err());
        assert_eq!(PhotoPart::Train.columns(1000, 0.7), (0, 700));
        assert_eq!(PhotoPart::Test.columns(1000, 0.7), (700, 1000));
        assert_eq!(PhotoPart::All.columns(1000, 0.7), (0, 1000));
    }
}
