//! A marker photo cut into examples: squares of the model's patch size away
//! from the markers, each cut to the network's input and labelled with the
//! scale the marker's plane has at its centre (as `lise patches` labels a
//! survey's patches, without zoom: the model is read at its own size).

use crate::estimate::{marker_exclusion, roi_exclusion};
use crate::geometry::{self, Point};
use crate::marker::scale::{MAX_OPPOSITE_SIDE_RATIO, MIN_QUALITY};
use crate::marker::{Detection, MarkerScale, SurfaceScale};
use crate::measure::Roi;
use crate::patches::augment::normalise_level;
use crate::patches::{Patch, PatchSampler, cut_patch};
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// The margin kept around a marker, in its mean sides: the estimator's.
const MARKER_MARGIN: f64 = 0.5;
/// How far the plane's scale may stray from the marker's across the photo
/// before its corners are taken for a misread (as the dataset planner does).
const MAX_SCALE_SPREAD: f64 = 4.0;
/// Examples read by the network at once.
pub const READ_BATCH: usize = 16;
/// Candidates drawn per example before the photo counts as full.
const TRIES_PER_EXAMPLE: usize = 200;

/// How examples are cut: the model's patch size and input, and how many a photo gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExampleSpec {
    /// Side of a square in photo px (the model's patch size).
    pub patch_px: f64,
    /// Side of the network's input, px.
    pub input_px: u32,
    /// Examples wanted from one photo.
    pub count: usize,
    /// Seeds the placement, with the photo's name.
    pub seed: u64,
}

impl ExampleSpec {
    /// Examples a photo gives unless asked otherwise: the patches of one estimate.
    pub const DEFAULT_COUNT: usize = 50;
    /// The seed `lise estimate` places its patches with.
    pub const DEFAULT_SEED: u64 = 7;
}

/// Why a photo gives no examples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExampleError {
    #[error("no marker was found on it")]
    NoMarker,
    #[error("its marker is seen too obliquely (opposite sides differ by {ratio:.2}×)")]
    Oblique { ratio: f64 },
    #[error("its marker's cells read with low confidence (quality {quality:.2})")]
    LowQuality { quality: f64 },
    #[error("its marker's corners give no plausible plane for the surface")]
    Implausible,
    #[error("the marker is {side_mm} mm, which is not a printed size (1–10000 mm)")]
    MarkerSize { side_mm: f64 },
    #[error("it has no room for a {size_px:.0} px patch away from the marker")]
    NoRoom { size_px: f64 },
}

/// The marker that gives a photo's scale, as the app reads it: the surest
/// read, then the largest (`candidates`: each marker's quality and corners).
pub fn primary_marker<'a>(candidates: impl IntoIterator<Item = (f64, &'a [Point; 4])>) -> Option<usize> {
    let all: Vec<(f64, f64)> = candidates.into_iter().map(|(q, c)| (q, geometry::perimeter(c))).collect();
    (0..all.len()).max_by(|&a, &b| all[a].0.total_cmp(&all[b].0).then(all[a].1.total_cmp(&all[b].1)))
}

/// The marker of a photo that gives its scale ([`primary_marker`]), with
/// that scale, where it can label examples: seen squarely enough and read
/// surely enough (the rules of `lise label`).
pub fn usable_marker(found: &[Detection], marker_mm: f64) -> Result<(&Detection, MarkerScale), ExampleError> {
    if !(1.0..=10_000.0).contains(&marker_mm) {
        return Err(ExampleError::MarkerSize { side_mm: marker_mm });
    }
    let marker = primary_marker(found.iter().map(|d| (d.quality, &d.corners)))
        .map(|i| &found[i])
        .ok_or(ExampleError::NoMarker)?;
    let scale = MarkerScale::from_corners(&marker.corners, marker_mm);
    if scale.opposite_side_ratio > MAX_OPPOSITE_SIDE_RATIO {
        return Err(ExampleError::Oblique { ratio: scale.opposite_side_ratio });
    }
    if marker.quality < MIN_QUALITY {
        return Err(ExampleError::LowQuality { quality: marker.quality });
    }
    Ok((marker, scale))
}

/// One photo's examples: where each was cut, its label and its pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoExamples {
    /// The photo's name, which seeds where its examples go.
    pub photo: String,
    /// The printed marker side the labels are for, mm.
    pub marker_mm: f64,
    /// The photo's scale at its marker, px/mm.
    pub marker_px_per_mm: f64,
    pub patch_px: f64,
    pub input_px: u32,
    /// Each square's centre (photo px) and angle (radians).
    pub squares: Vec<[f64; 3]>,
    /// The scale of the marker's plane at each centre, px/mm.
    pub labels: Vec<f64>,
    /// The cut squares, `input_px²` 8-bit levels each, row-major, in order;
    /// carried beside the rest (as bytes), not in its JSON.
    #[serde(skip)]
    pub pixels: Vec<u8>,
}

/// Cuts up to `spec.count` examples from `gray`, whose markers are `found`:
/// the one that gives the scale labels them (see [`usable_marker`]); every
/// marker is kept clear of. Fewer come back where the photo has no room for more.
pub fn cut_examples(
    name: &str,
    gray: &GrayImage,
    found: &[Detection],
    marker_mm: f64,
    spec: &ExampleSpec,
) -> Result<PhotoExamples, ExampleError> {
    let (marker, scale) = usable_marker(found, marker_mm)?;
    let surface = plausible_surface(marker, scale.px_per_mm, marker_mm, gray.dimensions())?;
    let keep_clear: Vec<Vec<Point>> = found.iter().map(|m| marker_exclusion(m, MARKER_MARGIN)).collect();
    let sampler = PatchSampler::new(gray.width(), gray.height(), &keep_clear);
    let seed = crate::patches::mix_seed(spec.seed, name_hash(name));
    let sampled = sampler.sample(spec.patch_px, spec.count, seed, spec.count.max(1) * TRIES_PER_EXAMPLE);
    let mut out = PhotoExamples {
        photo: name.to_owned(),
        marker_mm,
        marker_px_per_mm: scale.px_per_mm,
        patch_px: spec.patch_px,
        input_px: spec.input_px,
        squares: Vec::new(),
        labels: Vec::new(),
        pixels: Vec::new(),
    };
    for patch in sampled.patches {
        let Some(label) = surface.px_per_mm_at(patch.centre) else { continue };
        out.squares.push([patch.centre.x, patch.centre.y, patch.angle_rad]);
        out.labels.push(label);
        out.pixels.extend_from_slice(cut_patch(gray, &patch, spec.input_px).as_raw());
    }
    if out.is_empty() {
        return Err(ExampleError::NoRoom { size_px: spec.patch_px });
    }
    Ok(out)
}

/// The marker's plane, refused when it puts a photo corner beyond its
/// horizon or at a scale implausibly far from the marker's.
fn plausible_surface(
    marker: &Detection,
    marker_px_per_mm: f64,
    marker_mm: f64,
    (width, height): (u32, u32),
) -> Result<SurfaceScale, ExampleError> {
    let surface = SurfaceScale::from_marker(&marker.corners, marker_mm).ok_or(ExampleError::Implausible)?;
    let (w, h) = (f64::from(width), f64::from(height));
    let corners = [Point::new(0.0, 0.0), Point::new(w, 0.0), Point::new(w, h), Point::new(0.0, h)];
    let plausible = corners.iter().all(|&c| {
        surface.px_per_mm_at(c).is_some_and(|s| {
            s.is_finite() && s > marker_px_per_mm / MAX_SCALE_SPREAD && s < marker_px_per_mm * MAX_SCALE_SPREAD
        })
    });
    if plausible { Ok(surface) } else { Err(ExampleError::Implausible) }
}

/// FNV-1a of the name, so a photo's examples follow its name, not its place
/// among the others.
pub(crate) fn name_hash(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

impl PhotoExamples {
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Whether the pixels are as many as the squares say (a record read
    /// back from storage may not be).
    pub fn is_whole(&self) -> bool {
        self.squares.len() == self.labels.len()
            && self.pixels.len() == self.labels.len() * (self.input_px as usize).pow(2)
    }

    /// Example `i` as the network reads it.
    pub fn input(&self, i: usize) -> Vec<f32> {
        let side = (self.input_px as usize).pow(2);
        self.pixels[i * side..(i + 1) * side].iter().map(|&v| normalise_level(f32::from(v))).collect()
    }

    /// Every example as the network reads it, `batch` at a time.
    pub fn input_batches(&self, batch: usize) -> impl Iterator<Item = Vec<Vec<f32>>> + '_ {
        let all: Vec<usize> = (0..self.len()).collect();
        let chunks: Vec<Vec<usize>> = all.chunks(batch.max(1)).map(<[usize]>::to_vec).collect();
        chunks.into_iter().map(move |c| c.into_iter().map(|i| self.input(i)).collect())
    }

    /// What `predictor` reads from these examples, beside their labels for
    /// a marker of `marker_mm`.
    pub fn read_by(
        &self,
        predictor: &mut dyn crate::estimate::PatchPredictor,
        marker_mm: f64,
    ) -> Result<crate::site::PhotoReadings, crate::estimate::PredictError> {
        let mut predicted = Vec::with_capacity(self.len());
        for batch in self.input_batches(READ_BATCH) {
            predicted.extend(predictor.predict(&batch)?.into_iter().map(f64::from));
        }
        Ok(self.readings(predicted, marker_mm))
    }

    /// The readings `predicted` (one per example, in order) make of these
    /// examples for a marker of `marker_mm`.
    pub fn readings(&self, predicted: Vec<f64>, marker_mm: f64) -> crate::site::PhotoReadings {
        crate::site::PhotoReadings { photo: self.photo.clone(), labels: self.labels_for_marker(marker_mm), predicted }
    }

    /// The square of example `i`.
    pub fn patch(&self, i: usize) -> Patch {
        let [x, y, angle_rad] = self.squares[i];
        Patch { centre: Point::new(x, y), angle_rad, size_px: self.patch_px }
    }

    /// The labels for a marker of `marker_mm` instead: the same squares
    /// read at another printed size scale inversely with it.
    pub fn labels_for_marker(&self, marker_mm: f64) -> Vec<f64> {
        let k = self.marker_mm / marker_mm;
        self.labels.iter().map(|l| l * k).collect()
    }

    /// These examples without those whose square comes within `margin_px`
    /// of an ROI: an ROI's content is the defect, not the surface.
    pub fn away_from(&self, rois: &[Roi], margin_px: f64) -> PhotoExamples {
        let zones: Vec<Vec<Point>> =
            rois.iter().map(|r| roi_exclusion(r, margin_px)).filter(|z| !z.is_empty()).collect();
        let side = (self.input_px as usize).pow(2);
        let mut out = PhotoExamples { squares: Vec::new(), labels: Vec::new(), pixels: Vec::new(), ..self.clone() };
        for i in 0..self.len() {
            let corners = self.patch(i).corners();
            if zones.iter().any(|z| crate::patches::polygons_touch(&corners, z) || geometry::contains(z, corners[0])) {
                continue;
            }
            out.squares.push(self.squares[i]);
            out.labels.push(self.labels[i]);
            out.pixels.extend_from_slice(&self.pixels[i * side..(i + 1) * side]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    fn marker_at(x: f64, y: f64, side: f64) -> Detection {
        Detection {
            id: 3,
            dictionary: "5X5_100",
            corners: [
                Point::new(x, y),
                Point::new(x + side, y),
                Point::new(x + side, y + side),
                Point::new(x, y + side),
            ],
            quality: 0.9,
            corrected_bits: 0,
        }
    }

    fn photo() -> GrayImage {
        GrayImage::from_fn(800, 600, |x, y| Luma([((x * 7 + y * 13) % 251) as u8]))
    }

    fn spec() -> ExampleSpec {
        ExampleSpec { patch_px: 96.0, input_px: 32, count: 20, seed: 7 }
    }

    #[test]
    fn a_square_marker_labels_every_example_with_its_scale() {
        let m = marker_at(100.0, 100.0, 120.0);
        let ex = cut_examples("a.jpg", &photo(), std::slice::from_ref(&m), 40.0, &spec()).unwrap();
        assert_eq!(ex.len(), 20);
        assert!(ex.is_whole());
        assert!((ex.marker_px_per_mm - 3.0).abs() < 1e-9);
        assert!(ex.labels.iter().all(|l| (l - 3.0).abs() < 1e-6), "{:?}", ex.labels);
        let clear = marker_exclusion(&m, MARKER_MARGIN);
        for i in 0..ex.len() {
            assert!(!crate::patches::polygons_touch(&ex.patch(i).corners(), &clear), "example {i} touches the marker");
        }
        assert_eq!(ex.input(0).len(), 32 * 32);
    }

    #[test]
    fn the_same_name_gives_the_same_examples_and_another_name_others() {
        let m = [marker_at(100.0, 100.0, 120.0)];
        let a = cut_examples("a.jpg", &photo(), &m, 40.0, &spec()).unwrap();
        assert_eq!(a, cut_examples("a.jpg", &photo(), &m, 40.0, &spec()).unwrap());
        assert_ne!(a.squares, cut_examples("b.jpg", &photo(), &m, 40.0, &spec()).unwrap().squares);
    }

    #[test]
    fn photos_that_cannot_label_examples_say_why() {
        let p = photo();
        assert_eq!(cut_examples("a", &p, &[], 40.0, &spec()), Err(ExampleError::NoMarker));
        // Of two markers, the surer read gives the scale, as on the page; both are kept clear of.
        let mut two = [marker_at(100.0, 100.0, 120.0), marker_at(500.0, 300.0, 80.0)];
        two[0].quality = 0.5;
        let ex = cut_examples("a", &p, &two, 40.0, &spec()).unwrap();
        assert!(ex.labels.iter().all(|l| (l - 2.0).abs() < 1e-6), "{:?}", ex.labels);
        for i in 0..ex.len() {
            let corners = ex.patch(i).corners();
            assert!(two.iter().all(|m| !crate::patches::polygons_touch(&corners, &marker_exclusion(m, MARKER_MARGIN))));
        }
        let mut oblique = marker_at(100.0, 100.0, 120.0);
        oblique.corners[2].y += 80.0;
        assert!(matches!(cut_examples("a", &p, &[oblique], 40.0, &spec()), Err(ExampleError::Oblique { .. })));
        let mut unsure = marker_at(100.0, 100.0, 120.0);
        unsure.quality = 0.1;
        assert!(matches!(cut_examples("a", &p, &[unsure], 40.0, &spec()), Err(ExampleError::LowQuality { .. })));
        let huge = ExampleSpec { patch_px: 700.0, ..spec() };
        assert_eq!(
            cut_examples("a", &p, &[marker_at(300.0, 200.0, 200.0)], 40.0, &huge),
            Err(ExampleError::NoRoom { size_px: 700.0 })
        );
    }

    #[test]
    fn examples_near_an_roi_are_left_out_and_labels_follow_the_marker_size() {
        let m = [marker_at(20.0, 20.0, 60.0)];
        let ex = cut_examples("a", &photo(), &m, 20.0, &ExampleSpec { count: 40, ..spec() }).unwrap();
        let crack = Roi::Line { a: Point::new(400.0, 0.0), b: Point::new(400.0, 600.0) };
        let kept = ex.away_from(std::slice::from_ref(&crack), 10.0);
        assert!(kept.len() < ex.len() && !kept.is_empty(), "{} of {}", kept.len(), ex.len());
        assert!(kept.is_whole());
        let zone = roi_exclusion(&crack, 10.0);
        for i in 0..kept.len() {
            assert!(!crate::patches::polygons_touch(&kept.patch(i).corners(), &zone));
        }
        let halved = ex.labels_for_marker(40.0);
        assert!((halved[0] - ex.labels[0] / 2.0).abs() < 1e-12);
    }
}
