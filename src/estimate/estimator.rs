//! The step-wise estimator: sample once, then hand out batches of network
//! inputs and take their predictions back, until every patch has a scale.
//!
//! Steps rather than one call so that the caller owns the waiting: a
//! synchronous backend loops in [`Estimator::run`], an asynchronous one
//! awaits each batch between [`Estimator::next_batch`] and
//! [`Estimator::accept`]. Either way progress is known after every batch,
//! and cancelling is simply not asking for the next one. Patches are cut
//! only when their batch is asked for, so memory holds one batch of inputs
//! beside the photo, however many patches there are.
//!
//! What goes through the network are views ([`Views`]): each patch at one
//! or more sizes, mirrored or not. Batches, progress and predictions count
//! views; the estimate reports patches, each the geometric mean of its
//! views' readings.

use super::exclusion::exclusions;
use super::{Estimate, EstimateError, EstimateOptions, MIN_PATCHES, PatchEstimate, PatchPredictor, Views};
use crate::marker::Detection;
use crate::measure::Roi;
use crate::patches::{Patch, PatchSpec, cut_patch, normalise, sample_patches_partial};
use crate::stats::spread;
use image::GrayImage;
use serde::{Deserialize, Serialize};
use std::ops::{ControlFlow, Range};

/// Which patches a batch holds: `len` of them from patch `first`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct BatchId {
    pub first: usize,
    pub len: usize,
}

impl BatchId {
    /// The indices of its patches in the estimate's sampling order.
    pub fn range(&self) -> Range<usize> {
        self.first..self.first + self.len
    }
}

/// Network inputs for some patches: each `out_px × out_px` levels in
/// `[−1, 1]`, row-major, in the order of [`BatchId::range`].
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub id: BatchId,
    pub inputs: Vec<Vec<f32>>,
}

/// One view of a patch as the network reads it: the square to cut (its
/// size already that of the view) and whether it is mirrored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct View {
    pub patch: Patch,
    pub mirrored: bool,
}

/// A batch not yet cut: what a copy of the network that holds the photo
/// itself (another worker) needs to cut and read it ([`cut_views`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchPlan {
    pub id: BatchId,
    pub views: Vec<View>,
}

/// The network inputs of `views` of `photo`, each `out_px²` levels: cut
/// and normalised as in training (8-bit levels, then [`normalise`]).
pub fn cut_views(photo: &GrayImage, views: &[View], out_px: u32) -> Vec<Vec<f32>> {
    views
        .iter()
        .map(|view| {
            let mut cut = cut_patch(photo, &view.patch, out_px);
            if view.mirrored {
                image::imageops::flip_horizontal_in_place(&mut cut);
            }
            normalise(&cut)
        })
        .collect()
}

/// How far an estimate has got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Patches with a scale, of `total`.
    pub done: usize,
    pub total: usize,
    /// Batches accepted, of `batches_total`.
    pub batches_done: usize,
    pub batches_total: usize,
}

/// One photo's estimate in progress; see the module doc.
#[derive(Debug, Clone)]
pub struct Estimator<'a> {
    photo: &'a GrayImage,
    spec: PatchSpec,
    batch: usize,
    patches: Vec<Patch>,
    views: Views,
    /// One reading per view (patch `v / views.count()`), already multiplied
    /// by the view's size factor.
    scales: Vec<Option<f32>>,
    /// The first patch not yet handed out in a batch.
    next: usize,
    batches_done: usize,
}

impl<'a> Estimator<'a> {
    /// Samples the background patches of `photo` away from `rois` and
    /// `markers`; refuses a photo where fewer than [`MIN_PATCHES`] (or all
    /// asked for, if fewer) fit.
    pub fn new(
        photo: &'a GrayImage,
        rois: &[Roi],
        markers: &[Detection],
        options: &EstimateOptions,
    ) -> Result<Self, EstimateError> {
        options.validate()?;
        let (width, height) = photo.dimensions();
        let keep_clear = exclusions(rois, markers, options.roi_margin_px, options.marker_margin);
        let needed = MIN_PATCHES.min(options.patches);
        let sample = |size_px: f64| {
            let spec = PatchSpec { size_px, ..options.patch };
            sample_patches_partial(width, height, &spec, &keep_clear, options.patches, options.seed, options.max_tries)
        };
        // Placed so that the largest view fits too; where that leaves too
        // little room, placed at the trained size, and the larger views may
        // then reach into the margins (never beyond what `cut_patch` reads).
        let largest = options.patch.size_px * options.views.largest();
        let mut sampled = sample(largest)?;
        if sampled.patches.len() < needed && options.views.largest() > 1.0 {
            sampled = sample(options.patch.size_px)?;
        }
        if sampled.patches.len() < needed {
            return Err(EstimateError::NoRoom {
                placed: sampled.patches.len(),
                wanted: options.patches,
                needed,
                size_px: options.patch.size_px,
                width,
                height,
            });
        }
        let patches: Vec<Patch> =
            sampled.patches.into_iter().map(|p| Patch { size_px: options.patch.size_px, ..p }).collect();
        let scales = vec![None; patches.len() * options.views.count()];
        Ok(Estimator {
            photo,
            spec: options.patch,
            batch: options.batch,
            patches,
            views: options.views,
            scales,
            next: 0,
            batches_done: 0,
        })
    }

    /// The sampled patches, in the order batches hand them out (for drawing
    /// them over the photo).
    pub fn patches(&self) -> &[Patch] {
        &self.patches
    }

    /// The side of the inputs this estimator cuts.
    pub fn input_px(&self) -> u32 {
        self.spec.out_px
    }

    /// Views read so far, of all (see the module doc).
    pub fn progress(&self) -> Progress {
        Progress {
            done: self.scales.iter().filter(|s| s.is_some()).count(),
            total: self.scales.len(),
            batches_done: self.batches_done,
            batches_total: self.scales.len().div_ceil(self.batch),
        }
    }

    /// The next batch not yet handed out, its patches cut and normalised as
    /// in training (8-bit levels, then [`normalise`]), or `None` when all
    /// have been. Several may be out at once, for backends that pipeline.
    pub fn next_batch(&mut self) -> Option<Batch> {
        let plan = self.next_plan()?;
        let inputs = cut_views(self.photo, &plan.views, self.spec.out_px);
        Some(Batch { id: plan.id, inputs })
    }

    /// The next batch not yet handed out, as what to cut rather than cut,
    /// or `None` when all have been. It counts as handed out.
    pub fn next_plan(&mut self) -> Option<BatchPlan> {
        let id = self.batch_at(self.next)?;
        self.next = id.range().end;
        let views = id
            .range()
            .map(|v| {
                let (patch, _, mirrored) = self.view(v);
                View { patch, mirrored }
            })
            .collect();
        Some(BatchPlan { id, views })
    }

    /// The batch that starts at view `first`, if one does.
    fn batch_at(&self, first: usize) -> Option<BatchId> {
        let total = self.scales.len();
        (first < total && first.is_multiple_of(self.batch))
            .then(|| BatchId { first, len: self.batch.min(total - first) })
    }

    /// The patch of view `v`, its size factor and whether it is mirrored.
    fn view(&self, v: usize) -> (Patch, f64, bool) {
        let per_patch = self.views.count();
        let patch = self.patches[v / per_patch];
        let (factor, mirrored) = self.views.view(v % per_patch);
        (Patch { size_px: patch.size_px * factor, ..patch }, factor, mirrored)
    }

    /// Takes the scales the model gave a batch handed out by
    /// [`Self::next_batch`]. A wrong count, a batch never handed out or
    /// already accepted, or a scale that is not a positive finite number is
    /// refused, naming the patch, and nothing of that batch is kept.
    pub fn accept(&mut self, id: BatchId, scales: &[f32]) -> Result<Progress, EstimateError> {
        if self.batch_at(id.first) != Some(id) || id.first >= self.next {
            return Err(EstimateError::UnknownBatch { first: id.first, len: id.len });
        }
        if scales.len() != id.len {
            return Err(EstimateError::PredictionCount { first: id.first, expected: id.len, got: scales.len() });
        }
        if self.scales[id.first].is_some() {
            return Err(EstimateError::AlreadyPredicted { index: id.first });
        }
        if let Some((k, &value)) = scales.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
            return Err(EstimateError::BadPrediction { index: id.first + k, value });
        }
        for (v, &s) in id.range().zip(scales) {
            let (_, factor, _) = self.view(v);
            self.scales[v] = Some((f64::from(s) * factor) as f32);
        }
        self.batches_done += 1;
        Ok(self.progress())
    }

    /// The estimate, once every patch has a scale.
    pub fn finish(self) -> Result<Estimate, EstimateError> {
        let progress = self.progress();
        if progress.done < progress.total {
            return Err(EstimateError::Incomplete { done: progress.done, total: progress.total });
        }
        let per_patch: Vec<PatchEstimate> = self
            .patches
            .iter()
            .zip(self.scales.chunks(self.views.count()))
            .map(|(&patch, readings)| PatchEstimate { patch, px_per_mm: geometric_mean(readings) })
            .collect();
        let values: Vec<f64> = per_patch.iter().map(|p| f64::from(p.px_per_mm)).collect();
        // Never empty: `new` refuses a photo where no patch fits.
        let s = spread(&values).ok_or(EstimateError::Incomplete { done: 0, total: 0 })?;
        Ok(Estimate {
            px_per_mm: s.median,
            mean: s.mean,
            p25: s.p25,
            p75: s.p75,
            trimmed_mean: s.trimmed_mean,
            patches: values.len(),
            per_patch,
        })
    }

    /// The views each patch is read in.
    pub fn views(&self) -> Views {
        self.views
    }

    /// Every batch through `predictor`, reporting progress after each; the
    /// estimate is cancelled when `on_batch` breaks.
    pub fn run(
        mut self,
        predictor: &mut dyn PatchPredictor,
        mut on_batch: impl FnMut(Progress) -> ControlFlow<()>,
    ) -> Result<Estimate, EstimateError> {
        if predictor.input_px() != self.spec.out_px {
            return Err(EstimateError::InputSize { model_px: predictor.input_px(), patch_px: self.spec.out_px });
        }
        while let Some(batch) = self.next_batch() {
            let scales = predictor.predict(&batch.inputs)?;
            let progress = self.accept(batch.id, &scales)?;
            if on_batch(progress).is_break() {
                return Err(EstimateError::Cancelled { done: progress.done, total: progress.total });
            }
        }
        self.finish()
    }
}

/// The geometric mean of a patch's readings (all present once the estimate is complete).
fn geometric_mean(readings: &[Option<f32>]) -> f32 {
    let logs: Vec<f64> = readings.iter().map(|r| f64::from(r.unwrap_or(f32::NAN)).ln()).collect();
    (logs.iter().sum::<f64>() / logs.len().max(1) as f64).exp() as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::{PredictError, estimate};
    use crate::geometry::{self, Point};
    use crate::patches::region::segments_touch;
    use image::Luma;

    /// A photo whose mean level differs from patch to patch.
    fn photo() -> GrayImage {
        GrayImage::from_fn(1200, 800, |x, y| Luma([((x / 5 + y / 3) % 256) as u8]))
    }

    fn options() -> EstimateOptions {
        EstimateOptions {
            patches: 23,
            patch: PatchSpec { size_px: 100.0, out_px: 8 },
            batch: 5,
            seed: 7,
            ..EstimateOptions::default()
        }
    }

    fn marker() -> Detection {
        let c =
            [Point::new(500.0, 300.0), Point::new(700.0, 300.0), Point::new(700.0, 500.0), Point::new(500.0, 500.0)];
        Detection { id: 1, dictionary: "4X4_50", corners: c, quality: 1.0, corrected_bits: 0 }
    }

    fn rois() -> Vec<Roi> {
        let p = Point::new;
        vec![
            Roi::Line { a: p(50.0, 50.0), b: p(1100.0, 120.0) },
            Roi::Polyline { points: vec![p(100.0, 700.0), p(300.0, 600.0), p(400.0, 750.0)] },
            Roi::Polygon { points: vec![p(900.0, 500.0), p(1100.0, 450.0), p(1050.0, 700.0)] },
            Roi::Rect { a: p(150.0, 250.0), b: p(300.0, 400.0) },
            Roi::Width { a: p(800.0, 650.0), b: p(820.0, 660.0) },
        ]
    }

    /// Says each patch's scale is its mean input level plus 2 (so positive),
    /// and records what it was given.
    struct MeanLevel {
        input_px: u32,
        calls: Vec<Vec<Vec<f32>>>,
    }

    impl PatchPredictor for MeanLevel {
        fn input_px(&self) -> u32 {
            self.input_px
        }
        fn predict(&mut self, batch: &[Vec<f32>]) -> Result<Vec<f32>, PredictError> {
            self.calls.push(batch.to_vec());
            Ok(batch.iter().map(|x| x.iter().sum::<f32>() / x.len() as f32 + 2.0).collect())
        }
    }

    fn mean_level(input_px: u32) -> MeanLevel {
        MeanLevel { input_px, calls: vec![] }
    }

    /// Gap between two closed outlines that may be open paths (`closed` false
    /// for the second): 0 when they touch or one holds the other.
    fn gap(square: &[Point; 4], shape: &[Point], closed: bool) -> f64 {
        let edges = |p: &[Point], close: bool| {
            let n = p.len();
            let m = if close { n } else { n.saturating_sub(1) };
            (0..m).map(|i| (p[i], p[(i + 1) % n])).collect::<Vec<_>>()
        };
        let (a, b) = (edges(square, true), edges(shape, closed && shape.len() > 2));
        let b = if b.is_empty() { vec![(shape[0], shape[0])] } else { b };
        if geometry::contains(square, shape[0]) || (closed && shape.len() > 2 && geometry::contains(shape, square[0])) {
            return 0.0;
        }
        let d = crate::patches::region::distance_to_segment;
        a.iter()
            .flat_map(|&(p0, p1)| b.iter().map(move |&(q0, q1)| (p0, p1, q0, q1)))
            .map(|(p0, p1, q0, q1)| {
                if segments_touch(p0, p1, q0, q1) {
                    0.0
                } else {
                    d(p0, q0, q1).min(d(p1, q0, q1)).min(d(q0, p0, p1)).min(d(q1, p0, p1))
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn patches_keep_their_margins_from_every_roi_and_the_marker() {
        let (img, rois) = (photo(), rois());
        let opts = EstimateOptions { patches: 60, roi_margin_px: 25.0, marker_margin: 0.5, ..options() };
        let est = Estimator::new(&img, &rois, &[marker()], &opts).unwrap();
        assert_eq!(est.patches().len(), 60);
        let shapes: Vec<(Vec<Point>, bool, f64)> = rois
            .iter()
            .map(|r| match r {
                Roi::Line { a, b } | Roi::Width { a, b } => (vec![*a, *b], false, 25.0),
                Roi::Polyline { points } => (points.clone(), false, 25.0),
                Roi::Polygon { points } => (points.clone(), true, 25.0),
                Roi::Rect { a, b } => (vec![*a, Point::new(b.x, a.y), *b, Point::new(a.x, b.y)], true, 25.0),
            })
            .chain(std::iter::once((marker().corners.to_vec(), true, 100.0)))
            .collect();
        for p in est.patches() {
            let sq = p.corners();
            assert!(sq.iter().all(|c| c.x >= 0.0 && c.y >= 0.0 && c.x <= 1200.0 && c.y <= 800.0), "{p:?}");
            for (shape, closed, margin) in &shapes {
                let g = gap(&sq, shape, *closed);
                assert!(g >= margin * 0.999, "patch {p:?} is {g} px from {shape:?}");
            }
        }
    }

    #[test]
    fn a_photo_without_room_is_refused_with_the_counts() {
        let img = GrayImage::new(1200, 800);
        let almost_all = [Roi::Rect { a: Point::new(0.0, 0.0), b: Point::new(1200.0, 700.0) }];
        let opts = EstimateOptions { patches: 50, patch: PatchSpec { size_px: 850.0, out_px: 8 }, ..options() };
        let e = Estimator::new(&img, &almost_all, &[], &opts).unwrap_err();
        assert!(
            e.to_string().starts_with(
                "no room for texture patches: only 0 of 50 patches of 850 px fit outside the ROIs and the marker \
                 in this 1200×800 photo"
            ),
            "{e}"
        );
        let small = GrayImage::new(40, 40);
        assert!(matches!(Estimator::new(&small, &[], &[], &options()), Err(EstimateError::NoRoom { placed: 0, .. })));
    }

    #[test]
    fn batches_cover_every_patch_once_with_progress() {
        let img = photo();
        let mut est = Estimator::new(&img, &[], &[], &options()).unwrap();
        assert_eq!(est.progress(), Progress { done: 0, total: 23, batches_done: 0, batches_total: 5 });
        let mut seen = vec![0; 23];
        let mut predictor = mean_level(8);
        while let Some(b) = est.next_batch() {
            assert_eq!(b.inputs.len(), b.id.len);
            b.id.range().for_each(|i| seen[i] += 1);
            let scales = predictor.predict(&b.inputs).unwrap();
            let p = est.accept(b.id, &scales).unwrap();
            assert_eq!(p.done, b.id.range().end);
            assert_eq!(p.batches_done, b.id.first / 5 + 1);
        }
        assert_eq!(seen, vec![1; 23]);
        assert_eq!(predictor.calls.iter().map(Vec::len).collect::<Vec<_>>(), [5, 5, 5, 5, 3]);
        assert_eq!(est.progress(), Progress { done: 23, total: 23, batches_done: 5, batches_total: 5 });
        assert_eq!(est.finish().unwrap().patches, 23);
    }

    #[test]
    fn inputs_reach_the_predictor_normalised_at_its_size() {
        let img = photo();
        let est = Estimator::new(&img, &[], &[], &options()).unwrap();
        let patches = est.patches().to_vec();
        let mut predictor = mean_level(8);
        let e = est.run(&mut predictor, |_| ControlFlow::Continue(())).unwrap();
        let inputs: Vec<Vec<f32>> = predictor.calls.concat();
        assert_eq!(inputs.len(), 23);
        for (k, (x, p)) in inputs.iter().zip(&patches).enumerate() {
            assert_eq!(x.len(), 64);
            assert!(x.iter().all(|v| (-1.0..=1.0).contains(v)));
            assert_eq!(*x, normalise(&cut_patch(&img, p, 8)));
            assert_eq!(e.per_patch[k].patch, *p);
            assert_eq!(e.per_patch[k].px_per_mm, x.iter().sum::<f32>() / 64.0 + 2.0);
        }
        let values: Vec<f64> = e.per_patch.iter().map(|p| f64::from(p.px_per_mm)).collect();
        let s = spread(&values).unwrap();
        assert_eq!((e.px_per_mm, e.mean, e.p25, e.p75), (s.median, s.mean, s.p25, s.p75));
        assert!(e.p25 <= e.px_per_mm && e.px_per_mm <= e.p75 && e.p25 < e.p75);
    }

    /// Says 1 px/mm for every input.
    struct One;

    impl PatchPredictor for One {
        fn input_px(&self) -> u32 {
            8
        }
        fn predict(&mut self, batch: &[Vec<f32>]) -> Result<Vec<f32>, PredictError> {
            Ok(vec![1.0; batch.len()])
        }
    }

    #[test]
    fn each_patch_is_read_at_every_size_and_mirrored_and_its_readings_rescaled_by_size() {
        let img = photo();
        let views = Views { zooms: 3, zoom_span: 1.25, mirror: true };
        assert_eq!(views.count(), 6);
        assert_eq!(views.view(0), (0.8, false));
        assert_eq!(views.view(4), (1.0, true));
        let opts = EstimateOptions { views, ..options() };
        let mut est = Estimator::new(&img, &[], &[], &opts).unwrap();
        assert_eq!(est.progress().total, 23 * 6);
        let first = est.next_batch().unwrap();
        let p = est.patches()[0];
        let big = Patch { size_px: p.size_px * 1.25, ..p };
        assert_eq!(first.inputs[2], normalise(&cut_patch(&img, &big, 8)));
        let mut flipped = cut_patch(&img, &Patch { size_px: p.size_px * 0.8, ..p }, 8);
        image::imageops::flip_horizontal_in_place(&mut flipped);
        assert_eq!(first.inputs[3], normalise(&flipped));
        // A network that reads 1 px/mm at every size says k px/mm for a view
        // k times the trained size; the geometric mean over 0.8, 1 and 1.25 is 1.
        let est = Estimator::new(&img, &[], &[], &opts).unwrap();
        let e = est.run(&mut One, |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(e.patches, 23);
        assert!(e.per_patch.iter().all(|p| (p.px_per_mm - 1.0).abs() < 1e-6), "{:?}", e.per_patch[0]);
        assert!(e.per_patch.iter().all(|q| q.patch.size_px == 100.0));
    }

    #[test]
    fn a_predictor_of_another_size_is_refused() {
        let img = photo();
        let e = estimate(&img, &[], &[], &options(), &mut mean_level(16)).unwrap_err();
        assert_eq!(e, EstimateError::InputSize { model_px: 16, patch_px: 8 });
    }

    #[test]
    fn cancelling_stops_after_the_current_batch() {
        let img = photo();
        let est = Estimator::new(&img, &[], &[], &options()).unwrap();
        let mut predictor = mean_level(8);
        let mut reports = vec![];
        let e = est
            .run(&mut predictor, |p| {
                reports.push(p.done);
                if p.batches_done == 2 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
            })
            .unwrap_err();
        assert_eq!(e, EstimateError::Cancelled { done: 10, total: 23 });
        assert_eq!(reports, [5, 10]);
        assert_eq!(predictor.calls.len(), 2);
    }

    #[test]
    fn bad_scales_name_their_patch_and_nothing_of_the_batch_is_kept() {
        let img = photo();
        let mut est = Estimator::new(&img, &[], &[], &options()).unwrap();
        let (b0, b1, b2) = (est.next_batch().unwrap(), est.next_batch().unwrap(), est.next_batch().unwrap());
        let mut scales = vec![3.0; 5];
        scales[2] = f32::NAN;
        let e = est.accept(b2.id, &scales).unwrap_err();
        assert_eq!(e.to_string(), "the model returned NaN for patch 12; a scale must be a positive, finite px/mm");
        scales[2] = -1.0;
        assert_eq!(est.accept(b1.id, &scales), Err(EstimateError::BadPrediction { index: 7, value: -1.0 }));
        scales[2] = 0.0;
        assert!(est.accept(b0.id, &scales).is_err());
        assert_eq!(est.progress().done, 0);
        assert_eq!(est.accept(b0.id, &[1.0; 4]), Err(EstimateError::PredictionCount { first: 0, expected: 5, got: 4 }));
        assert!(est.accept(b1.id, &[1.0; 5]).is_ok());
        assert_eq!(est.accept(b1.id, &[1.0; 5]), Err(EstimateError::AlreadyPredicted { index: 5 }));
        let not_out = BatchId { first: 15, len: 5 };
        assert_eq!(est.accept(not_out, &[1.0; 5]), Err(EstimateError::UnknownBatch { first: 15, len: 5 }));
        assert_eq!(
            est.accept(BatchId { first: 1, len: 5 }, &[1.0; 5]).unwrap_err().to_string(),
            "no batch of 5 patches starts at patch 1 of this estimate"
        );
        assert_eq!(est.finish().unwrap_err(), EstimateError::Incomplete { done: 5, total: 23 });
    }

    #[test]
    fn a_failing_backend_stops_the_estimate_with_its_reason() {
        struct Broken;
        impl PatchPredictor for Broken {
            fn input_px(&self) -> u32 {
                8
            }
            fn predict(&mut self, _: &[Vec<f32>]) -> Result<Vec<f32>, PredictError> {
                Err(PredictError("device lost".into()))
            }
        }
        let e = estimate(&photo(), &[], &[], &options(), &mut Broken).unwrap_err();
        assert_eq!(e.to_string(), "the model could not predict: device lost");
    }

    #[test]
    fn the_same_seed_gives_the_same_estimate() {
        let (img, rois) = (photo(), rois());
        let run = |seed| estimate(&img, &rois, &[marker()], &EstimateOptions { seed, ..options() }, &mut mean_level(8));
        let (a, b, c) = (run(3).unwrap(), run(3).unwrap(), run(4).unwrap());
        assert_eq!(a, b);
        assert_ne!(a.per_patch[0].patch, c.per_patch[0].patch);
    }
}
