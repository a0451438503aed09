//! Planning: from labels and settings to every patch of the manifest.
//!
//! Each patch draws from its own ChaCha8 streams, seeded by the dataset
//! seed, the photo's path and the patch's slot in that photo, so a patch
//! does not depend on the order photos are planned in, and the seed in the
//! manifest replays it alone.

use super::balance::{BalanceReport, ScaleBins, SplitBalance, even_shares};
use super::labels::{LabelRow, check_labelled};
use super::manifest::{MANIFEST_FORMAT, MANIFEST_VERSION, Manifest, PatchEntry, PhotoEntry, SkippedPhoto};
use super::patch_size::PhotoRoom;
use super::split::{Split, split_scenes};
use super::{DatasetConfig, DatasetError, PatchLabel};
use crate::geometry::Point;
use crate::marker::SurfaceScale;
use crate::patches::{AugmentConfig, Patch, PatchSampler, grow_marker, mix_seed};
use crate::survey::LabelStatus;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, BTreeSet};

/// Purposes mixed into the dataset seed, so each use has its own stream.
const SPLIT_STREAM: u64 = 1;
const SHARES_STREAM: u64 = 2;
const PHOTO_STREAM: u64 = 3;
/// Mixed into a patch's seed for its placement (the zoom uses the seed itself).
const PLACEMENT_STREAM: u64 = 4;

/// An `ok` photo on its way into the manifest.
struct Planned<'a> {
    row: &'a LabelRow,
    px_per_mm: f64,
    /// The plane's scale field, when patches are labelled locally.
    surface: Option<SurfaceScale>,
    exclusions: Vec<Vec<Point>>,
    seed: u64,
    split: Split,
    bin: usize,
}

impl Planned<'_> {
    /// The scale a patch centred at `p` is labelled with, before zoom.
    fn scale_at(&self, p: Point) -> f64 {
        self.surface.and_then(|s| s.px_per_mm_at(p)).unwrap_or(self.px_per_mm)
    }
}

/// Plans the dataset: see the [module](super) doc for what each split gets.
pub fn plan_dataset(labels: &[LabelRow], cfg: &DatasetConfig) -> Result<Manifest, DatasetError> {
    cfg.validate()?;
    let (rows, skipped) = usable_rows(labels)?;
    let mut photos: Vec<Planned> = rows
        .into_iter()
        .map(|row| {
            let surface = match cfg.patch_label {
                PatchLabel::Local => Some(surface_of(row)?),
                PatchLabel::Photo => None,
            };
            Ok(Planned {
                row,
                px_per_mm: row.px_per_mm.unwrap_or_default(),
                surface,
                exclusions: vec![grown_marker(row, cfg.marker_margin)],
                seed: mix_seed(mix_seed(cfg.seed, PHOTO_STREAM), path_hash(&row.path)),
                split: Split::Train,
                bin: 0,
            })
        })
        .collect::<Result<_, DatasetError>>()?;

    let rooms: Vec<PhotoRoom> = photos
        .iter()
        .map(|p| PhotoRoom {
            path: &p.row.path,
            width: p.row.width,
            height: p.row.height,
            px_per_mm: p.px_per_mm,
            exclusions: &p.exclusions,
        })
        .collect();
    let size = cfg.patch_size.choose(&rooms, cfg.max_zoom())?;

    let scene_names: Vec<String> =
        photos.iter().map(|p| p.row.scene.clone()).collect::<BTreeSet<_>>().into_iter().collect();
    let scenes =
        split_scenes(&scene_names, cfg.test_fraction, cfg.validation_fraction, mix_seed(cfg.seed, SPLIT_STREAM))?;
    let bins = ScaleBins::spanning(&photos.iter().map(|p| p.px_per_mm).collect::<Vec<_>>(), cfg.bins, cfg.bin_spacing);
    for p in &mut photos {
        p.split = scenes.of(&p.row.scene).unwrap_or(Split::Train);
        p.bin = bins.bin_of(p.px_per_mm);
    }

    let mut placers: Vec<Placer> = photos.iter().map(|p| Placer::new(p, size.size_px, cfg)).collect();
    for split in Split::ALL {
        if split == Split::Test {
            for placer in placers.iter_mut().filter(|p| p.photo.split == split) {
                placer.wanted = cfg.test_patches_per_photo;
                for _ in 0..cfg.test_patches_per_photo {
                    placer.place_one();
                }
            }
            continue;
        }
        let per_bin = if split == Split::Train { cfg.train_patches_per_bin } else { cfg.validation_patches_per_bin };
        for bin in 0..bins.count() {
            let members: Vec<usize> = (0..placers.len())
                .filter(|&i| placers[i].photo.split == split && placers[i].photo.bin == bin)
                .collect();
            if members.is_empty() {
                continue;
            }
            let shares_seed = mix_seed(mix_seed(cfg.seed, SHARES_STREAM), ((split as u64) << 32) | bin as u64);
            fill_bin(&mut placers, &members, per_bin, shares_seed).map_err(|placed| DatasetError::BinShort {
                bin: bin + 1,
                lo: bins.edges[bin],
                hi: bins.edges[bin + 1],
                split,
                wanted: per_bin,
                placed,
                size_px: size.size_px,
                photos: members.iter().map(|&i| placers[i].photo.row.path.clone()).collect(),
            })?;
        }
    }

    let balance = BalanceReport {
        splits: Split::ALL
            .into_iter()
            .map(|split| {
                let of_split = || placers.iter().filter(move |p| p.photo.split == split);
                SplitBalance {
                    split,
                    photos_per_bin: bins.histogram(of_split().map(|p| p.photo.px_per_mm)),
                    patches_per_bin: (0..bins.count())
                        .map(|b| of_split().filter(|p| p.photo.bin == b).map(|p| p.placed.len()).sum())
                        .collect(),
                }
            })
            .collect(),
        bins,
    };
    let photo_entries = placers.iter().map(Placer::entry).collect();
    let patches = Split::ALL
        .into_iter()
        .flat_map(|split| placers.iter().filter(move |p| p.photo.split == split))
        .flat_map(|p| p.placed.iter().cloned())
        .collect();
    Ok(Manifest {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        labels_file: None,
        config: cfg.clone(),
        patch_size_px: size.size_px,
        patch_size_note: size.note,
        out_px: cfg.out_px,
        scenes,
        balance,
        photos: photo_entries,
        skipped,
        patches,
    })
}

/// The `ok` rows, checked and sorted by path, and the others as skipped.
fn usable_rows(labels: &[LabelRow]) -> Result<(Vec<&LabelRow>, Vec<SkippedPhoto>), DatasetError> {
    let (mut ok, others): (Vec<&LabelRow>, Vec<&LabelRow>) = labels.iter().partition(|r| r.status == LabelStatus::Ok);
    let skipped: Vec<SkippedPhoto> = others.iter().map(|r| SkippedPhoto::new(&r.path, r.status, &r.reason)).collect();
    if ok.is_empty() {
        return Err(DatasetError::NoLabelledPhotos { summary: status_summary(labels) });
    }
    for row in &ok {
        check_labelled(row).map_err(|reason| DatasetError::BadLabel { photo: row.path.clone(), reason })?;
    }
    ok.sort_by(|a, b| a.path.cmp(&b.path));
    if let Some(w) = ok.windows(2).find(|w| w[0].path == w[1].path) {
        return Err(DatasetError::BadLabel { photo: w[0].path.clone(), reason: "labelled twice".into() });
    }
    Ok((ok, skipped))
}

/// "12 rows: 7 no_marker, 5 unreadable", or "no rows".
fn status_summary(labels: &[LabelRow]) -> String {
    if labels.is_empty() {
        return "the labels have no rows".into();
    }
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for r in labels {
        *counts.entry(r.status.to_string()).or_default() += 1;
    }
    let parts: Vec<String> = counts.iter().map(|(s, n)| format!("{n} {s}")).collect();
    format!("{} rows: {}", labels.len(), parts.join(", "))
}

/// How far the local scale may stray from the marker's within a photo
/// before the plane its corners give is taken for a misread: 4× is a tilt
/// of about 60° across a phone's field of view, far beyond a usable photo.
const MAX_LOCAL_SCALE_RATIO: f64 = 4.0;

/// The plane of a labelled row's marker, checked at the photo's corners:
/// it must lie on the visible side of the plane's horizon everywhere, and
/// not stray implausibly far from the marker's scale.
fn surface_of(row: &LabelRow) -> Result<SurfaceScale, DatasetError> {
    let bad = |reason: String| DatasetError::BadLabel { photo: row.path.clone(), reason };
    let corners = row.corners.unwrap_or_default();
    let px_per_mm = row.px_per_mm.unwrap_or_default();
    let side_mm = crate::marker::scale::side_lengths(&corners).iter().sum::<f64>() / 4.0 / px_per_mm;
    let surface = SurfaceScale::from_marker(&corners, side_mm)
        .ok_or_else(|| bad("its marker's corners are degenerate: no plane fits them".into()))?;
    let (w, h) = (f64::from(row.width), f64::from(row.height));
    for p in [Point::new(0.0, 0.0), Point::new(w, 0.0), Point::new(w, h), Point::new(0.0, h)] {
        let ratio = surface.px_per_mm_at(p).map(|s| s / px_per_mm);
        if !ratio.is_some_and(|r| (1.0 / MAX_LOCAL_SCALE_RATIO..=MAX_LOCAL_SCALE_RATIO).contains(&r)) {
            let found = ratio.map_or("beyond the horizon".to_owned(), |r| format!("{r:.2}× the marker's scale"));
            return Err(bad(format!(
                "the plane its marker's corners give is implausible: at the photo's corner ({:.0}, {:.0}) it is {found}; \
                 relabel the photo, or label patches with the photo's scale (--photo-labels)",
                p.x, p.y
            )));
        }
    }
    Ok(surface)
}

/// The photo's marker grown by `margin` of its mean side.
fn grown_marker(row: &LabelRow, margin: f64) -> Vec<Point> {
    grow_marker(&row.corners.unwrap_or_default(), margin)
}

/// FNV-1a of the path, so a photo's seed follows its name, not its place in the list.
fn path_hash(path: &str) -> u64 {
    path.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The zoom factor and square of the patch with `seed`, or `None` when no
/// candidate fitted in `max_tries`. What the planner does for each slot, and
/// what an auditor can rerun from the manifest's seed.
pub(super) fn replay_patch(
    sampler: &PatchSampler,
    base_size_px: f64,
    zoom: Option<[f64; 2]>,
    seed: u64,
    max_tries: usize,
) -> (f64, Option<Patch>) {
    let k = AugmentConfig { zoom, ..AugmentConfig::NONE }.draw(seed).zoom;
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(seed, PLACEMENT_STREAM));
    (k, sampler.place(base_size_px * k, &mut rng, max_tries).0)
}

/// Places one photo's patches, slot by slot, until it is full.
struct Placer<'a> {
    photo: &'a Planned<'a>,
    sampler: PatchSampler<'a>,
    base_size_px: f64,
    zoom: Option<[f64; 2]>,
    max_tries: usize,
    next_slot: u64,
    full: bool,
    wanted: usize,
    placed: Vec<PatchEntry>,
}

impl<'a> Placer<'a> {
    fn new(photo: &'a Planned<'a>, base_size_px: f64, cfg: &DatasetConfig) -> Self {
        Placer {
            photo,
            sampler: PatchSampler::new(photo.row.width, photo.row.height, &photo.exclusions),
            base_size_px,
            zoom: if photo.split == Split::Train { cfg.zoom } else { None },
            max_tries: cfg.max_tries_per_patch,
            next_slot: 0,
            full: false,
            wanted: 0,
            placed: Vec::new(),
        }
    }

    /// Places the next slot's patch; false (and full from now on) when it did not fit.
    fn place_one(&mut self) -> bool {
        if self.full {
            return false;
        }
        let seed = mix_seed(self.photo.seed, self.next_slot);
        self.next_slot += 1;
        match replay_patch(&self.sampler, self.base_size_px, self.zoom, seed, self.max_tries) {
            (zoom, Some(patch)) => {
                let scale = self.photo.scale_at(patch.centre);
                self.placed.push(PatchEntry {
                    photo: self.photo.row.path.clone(),
                    scene: self.photo.row.scene.clone(),
                    split: self.photo.split,
                    centre: patch.centre,
                    angle_rad: patch.angle_rad,
                    size_px: patch.size_px,
                    zoom,
                    photo_px_per_mm: self.photo.px_per_mm,
                    local_px_per_mm: self.photo.surface.is_some().then_some(scale),
                    label_px_per_mm: crate::patches::augment::zoomed_label(scale, zoom),
                    seed,
                });
                true
            }
            (_, None) => {
                self.full = true;
                false
            }
        }
    }

    fn entry(&self) -> PhotoEntry {
        let row = self.photo.row;
        PhotoEntry {
            path: row.path.clone(),
            scene: row.scene.clone(),
            split: self.photo.split,
            width: row.width,
            height: row.height,
            px_per_mm: self.photo.px_per_mm,
            marker_centre: row.corners.map(|c| crate::geometry::mean_point(&c)),
            bin: self.photo.bin,
            wanted: self.wanted,
            placed: self.placed.len(),
        }
    }
}

/// Places exactly `total` patches in the bin's photos (`members` of
/// `placers`), shared evenly; whatever a full photo could not take is shared
/// again among the others. `Err` with the count placed when all are full.
fn fill_bin(placers: &mut [Placer], members: &[usize], total: usize, seed: u64) -> Result<(), usize> {
    let mut pending: Vec<(usize, usize)> =
        members.iter().copied().zip(even_shares(total, members.len(), seed)).collect();
    for &(i, share) in &pending {
        placers[i].wanted = share;
    }
    for round in 1.. {
        let mut short = 0;
        for &(i, share) in &pending {
            short += (0..share).filter(|_| !placers[i].place_one()).count();
        }
        if short == 0 {
            return Ok(());
        }
        let open: Vec<usize> = members.iter().copied().filter(|&i| !placers[i].full).collect();
        if open.is_empty() {
            return Err(members.iter().map(|&i| placers[i].placed.len()).sum());
        }
        pending = open.iter().copied().zip(even_shares(short, open.len(), mix_seed(seed, round))).collect();
    }
    unreachable!("every round places all or fills a photo")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::PatchSizeRule;
    use crate::geometry::Homography;
    use crate::marker::scale::side_lengths;
    use crate::patches::region::{distance_to_polygon, inside_image};

    fn marker(x: f64, y: f64, side: f64) -> [Point; 4] {
        [Point::new(x, y), Point::new(x + side, y), Point::new(x + side, y + side), Point::new(x, y + side)]
    }

    /// A survey of `scenes` scenes with `per_scene` photos each, scales
    /// crowded at the low end (most photos far away), the marker size
    /// following the scale as a 50 mm marker's would.
    fn survey(scenes: usize, per_scene: usize) -> Vec<LabelRow> {
        let mut rows = Vec::new();
        for s in 0..scenes {
            for i in 0..per_scene {
                let k = s * per_scene + i;
                let t = ((k * 7919) % 101) as f64 / 100.0;
                let px_per_mm = 1.0 + 4.0 * t * t;
                let side = 50.0 * px_per_mm;
                let path = format!("survey/scene{s:02}/img{i:02}.jpg");
                rows.push(LabelRow::labelled(
                    &path,
                    &format!("scene{s:02}"),
                    1600,
                    1200,
                    px_per_mm,
                    marker(1200.0 - side / 2.0, 500.0, side),
                ));
            }
        }
        rows
    }

    fn small_config() -> DatasetConfig {
        DatasetConfig {
            patch_size: PatchSizeRule::Fixed { px: 300.0 },
            train_patches_per_bin: 37,
            validation_patches_per_bin: 11,
            test_patches_per_photo: 5,
            ..DatasetConfig::default()
        }
    }

    #[test]
    fn every_non_empty_bin_gets_the_same_number_of_patches() {
        let rows = survey(12, 6);
        let m = plan_dataset(&rows, &small_config()).unwrap();
        for sb in &m.balance.splits {
            let want = match sb.split {
                Split::Train => 37,
                Split::Validation => 11,
                Split::Test => continue,
            };
            assert!(sb.photos_per_bin.iter().filter(|&&n| n > 0).count() >= 2, "{}", m.balance);
            assert!(sb.photos_per_bin.windows(2).any(|w| w[0] != w[1]), "the survey should be unbalanced");
            for (photos, patches) in sb.photos_per_bin.iter().zip(&sb.patches_per_bin) {
                assert_eq!(*patches, if *photos > 0 { want } else { 0 }, "{}", m.balance);
            }
        }
        // Within a bin, the photos share as evenly as possible.
        for split in [Split::Train, Split::Validation] {
            for bin in 0..10 {
                let counts: Vec<usize> =
                    m.photos.iter().filter(|p| p.split == split && p.bin == bin).map(|p| p.placed).collect();
                if let (Some(lo), Some(hi)) = (counts.iter().min(), counts.iter().max()) {
                    assert!(hi - lo <= 1, "{split} bin {bin}: {counts:?}");
                }
            }
        }
        // The manifest's patches agree with the report.
        let train = m.patches_of(Split::Train).count();
        let filled = m.balance.splits[0].patches_per_bin.iter().filter(|&&n| n > 0).count();
        assert_eq!(train, 37 * filled);
        assert!(m.photos.iter().filter(|p| p.split == Split::Test).all(|p| p.placed == 5));
    }

    #[test]
    fn no_scene_is_on_two_sides() {
        let rows = survey(15, 3);
        for seed in 0..10 {
            let m = plan_dataset(&rows, &DatasetConfig { seed, ..small_config() }).unwrap();
            let mut side_of: BTreeMap<&str, Split> = BTreeMap::new();
            for p in &m.patches {
                let side = *side_of.entry(&p.scene).or_insert(p.split);
                assert_eq!(side, p.split, "seed {seed}: scene {} on two sides", p.scene);
                assert_eq!(m.scenes.of(&p.scene), Some(p.split));
            }
            assert_eq!(m.scenes.test.len(), 3);
            assert_eq!(m.scenes.validation.len(), 2);
            assert_eq!(m.scenes.train.len(), 10);
        }
    }

    #[test]
    fn planned_patches_avoid_the_marker_fit_the_photo_and_carry_zoomed_labels() {
        let rows = survey(6, 4);
        let cfg = small_config();
        let m = plan_dataset(&rows, &cfg).unwrap();
        for p in &m.patches {
            let row = rows.iter().find(|r| r.path == p.photo).unwrap();
            let corners = row.corners.unwrap();
            let margin = cfg.marker_margin * side_lengths(&corners).iter().sum::<f64>() / 4.0;
            let patch = p.patch();
            assert!(inside_image(&patch.corners(), 1600.0, 1200.0));
            for i in 0..=20 {
                for j in 0..=20 {
                    let q = patch.to_image(i as f64 * patch.size_px / 20.0, j as f64 * patch.size_px / 20.0);
                    assert!(distance_to_polygon(&corners, q) >= margin - 1e-6);
                }
            }
            assert!((p.size_px - 300.0 * p.zoom).abs() < 1e-9);
            // A square marker facing the camera: its plane has one scale.
            let local = p.local_px_per_mm.unwrap();
            assert!((local - p.photo_px_per_mm).abs() < 1e-9 * local);
            assert!((p.label_px_per_mm - local / p.zoom).abs() < 1e-12);
            if p.split == Split::Train {
                assert!((0.8..=1.25).contains(&p.zoom));
            } else {
                assert_eq!(p.zoom, 1.0);
            }
        }
        assert!(m.patches.iter().any(|p| p.zoom > 1.1) && m.patches.iter().any(|p| p.zoom < 0.9));
    }

    /// A survey like [`survey`]'s, photographed at a tilt: each marker is the
    /// image of the 50 mm square under a perspective map, so the scale falls
    /// off across the photo.
    fn tilted_survey(scenes: usize, per_scene: usize) -> Vec<LabelRow> {
        survey(scenes, per_scene)
            .into_iter()
            .map(|mut row| {
                // Photo px → plane mm, the scale growing 1.8× from left to right.
                let s = row.px_per_mm.unwrap();
                let to_plane = Homography([1.0 / s, 0.0, -200.0 / s, 0.0, 1.0 / s, -150.0 / s, 3e-4, 0.0, 1.0]);
                let h = to_plane.inverse().unwrap();
                let corners =
                    [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (0.0, 50.0)].map(|(x, y)| h.apply(Point::new(x, y)));
                row.px_per_mm = Some(side_lengths(&corners).iter().sum::<f64>() / 4.0 / 50.0);
                row.corners = Some(corners);
                row
            })
            .collect()
    }

    #[test]
    fn patches_of_a_tilted_photo_are_labelled_where_they_lie() {
        let rows = tilted_survey(6, 4);
        let cfg = small_config();
        let m = plan_dataset(&rows, &cfg).unwrap();
        let mut spread: f64 = 1.0;
        for p in &m.patches {
            let row = rows.iter().find(|r| r.path == p.photo).unwrap();
            let surface = SurfaceScale::from_marker(&row.corners.unwrap(), 50.0).unwrap();
            let local = surface.px_per_mm_at(p.centre).unwrap();
            assert!((p.local_px_per_mm.unwrap() - local).abs() < 1e-9 * local);
            assert!((p.label_px_per_mm - p.local_px_per_mm.unwrap() / p.zoom).abs() < 1e-12);
            spread = spread.max(local / p.photo_px_per_mm).max(p.photo_px_per_mm / local);
        }
        assert!(spread > 1.3, "the tilt must move the labels off the marker's scale: at most {spread:.3}×");

        // With photo labels, every patch of a photo has the marker's scale.
        let photo_wide = plan_dataset(&rows, &DatasetConfig { patch_label: PatchLabel::Photo, ..cfg }).unwrap();
        for p in &photo_wide.patches {
            assert_eq!(p.local_px_per_mm, None);
            assert!((p.label_px_per_mm - p.photo_px_per_mm / p.zoom).abs() < 1e-12);
        }
    }

    #[test]
    fn a_marker_that_gives_no_plausible_plane_is_refused_by_photo() {
        let mut rows = survey(6, 2);
        // A square seen nearly edge-on: the plane's horizon runs through the photo at y = 150.
        rows[3].corners = Some([
            Point::new(100.0, 100.0),
            Point::new(200.0, 100.0),
            Point::new(190.0, 110.0),
            Point::new(110.0, 110.0),
        ]);
        let err = plan_dataset(&rows, &small_config()).unwrap_err().to_string();
        assert!(err.starts_with(&rows[3].path) && err.contains("implausible"), "{err}");
        let cfg = DatasetConfig { patch_label: PatchLabel::Photo, ..small_config() };
        assert!(plan_dataset(&rows, &cfg).is_ok(), "photo labels need no plane");
    }

    #[test]
    fn the_seed_in_the_manifest_replays_each_patch() {
        let rows = survey(5, 3);
        let cfg = small_config();
        let m = plan_dataset(&rows, &cfg).unwrap();
        assert_eq!(m, plan_dataset(&rows, &cfg).unwrap(), "same labels and settings, same manifest");
        for p in m.patches.iter().step_by(7) {
            let row = rows.iter().find(|r| r.path == p.photo).unwrap();
            let exclusions = vec![grown_marker(row, cfg.marker_margin)];
            let sampler = PatchSampler::new(row.width, row.height, &exclusions);
            let zoom = if p.split == Split::Train { cfg.zoom } else { None };
            let (k, patch) = replay_patch(&sampler, m.patch_size_px, zoom, p.seed, cfg.max_tries_per_patch);
            assert_eq!((k, patch), (p.zoom, Some(p.patch())));
        }
        // Planning the photos in another order changes nothing.
        let mut reversed = rows.clone();
        reversed.reverse();
        assert_eq!(plan_dataset(&reversed, &cfg).unwrap().patches, m.patches);
    }

    #[test]
    fn a_calibration_set_holds_every_patch_and_scene_for_validation() {
        let m = plan_dataset(&survey(5, 3), &small_config()).unwrap();
        let (patches, scenes) = (m.patches.clone(), m.photos.len());
        let all = m.into_validation_only();
        assert!(all.photos.iter().all(|p| p.split == Split::Validation));
        assert_eq!(all.patches_of(Split::Validation).count(), patches.len());
        assert!(all.scenes.train.is_empty() && all.scenes.test.is_empty());
        assert_eq!(all.scenes.validation.len(), 5, "{:?} of {scenes} photos", all.scenes);
        let [only] = all.balance.splits.as_slice() else { panic!("{:?}", all.balance.splits) };
        assert_eq!(only.patches_per_bin.iter().sum::<usize>(), patches.len());
        assert_eq!(only.photos_per_bin.iter().sum::<usize>(), scenes);
        for (a, b) in all.patches.iter().zip(&patches) {
            assert_eq!((a.label_px_per_mm, a.patch()), (b.label_px_per_mm, b.patch()), "the patches themselves stay");
        }
    }

    #[test]
    fn a_full_photo_passes_its_share_to_the_others_in_its_bin() {
        // Two photos at the same scale: one roomy, one whose grown marker
        // leaves no room at all.
        let mut rows = vec![
            LabelRow::labelled("s0/roomy.jpg", "s0", 1600, 1200, 2.0, marker(100.0, 100.0, 100.0)),
            LabelRow::labelled("s0/tight.jpg", "s0", 1600, 1200, 2.0, marker(300.0, 300.0, 900.0)),
        ];
        rows.extend(survey(3, 1).into_iter().map(|mut r| {
            r.scene = format!("x{}", r.scene);
            r
        }));
        let cfg = DatasetConfig {
            test_fraction: 0.0,
            validation_fraction: 0.0,
            zoom: None,
            max_tries_per_patch: 300,
            ..small_config()
        };
        let m = plan_dataset(&rows, &cfg).unwrap();
        let roomy = m.photos.iter().find(|p| p.path == "s0/roomy.jpg").unwrap();
        let tight = m.photos.iter().find(|p| p.path == "s0/tight.jpg").unwrap();
        assert_eq!(roomy.bin, tight.bin);
        let in_bin: usize = m.photos.iter().filter(|p| p.bin == roomy.bin).map(|p| p.placed).sum();
        assert_eq!(in_bin, 37);
        assert!(tight.placed < tight.wanted, "{tight:?}");
        assert!(roomy.placed > roomy.wanted, "{roomy:?}");
    }

    #[test]
    fn a_bin_without_room_is_an_error_naming_its_photos() {
        let rows = vec![
            LabelRow::labelled("a/1.jpg", "a", 1000, 800, 2.0, marker(100.0, 100.0, 600.0)),
            LabelRow::labelled("b/1.jpg", "b", 1000, 800, 3.0, marker(100.0, 100.0, 60.0)),
        ];
        let cfg = DatasetConfig {
            patch_size: PatchSizeRule::Fixed { px: 500.0 },
            bin_spacing: crate::dataset::BinSpacing::Linear,
            test_fraction: 0.0,
            validation_fraction: 0.0,
            max_tries_per_patch: 200,
            ..small_config()
        };
        let err = plan_dataset(&rows, &cfg).unwrap_err().to_string();
        assert!(err.starts_with("bin 1 (2.000–2.100 px/mm) of the train set: only 0 of 37 patches of 500 px fit in its 1 photos (a/1.jpg)"), "{err}");
    }

    #[test]
    fn no_labelled_photo_is_a_clear_error() {
        let mut rows = survey(1, 2);
        for r in &mut rows {
            r.status = LabelStatus::NoMarker;
        }
        let err = plan_dataset(&rows, &DatasetConfig::default()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "no photo is labelled `ok` (2 rows: 2 no_marker): there is nothing to cut patches from"
        );
        let err = plan_dataset(&[], &DatasetConfig::default()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "no photo is labelled `ok` (the labels have no rows): there is nothing to cut patches from"
        );
    }

    #[test]
    fn unlabelled_rows_are_reported_not_used() {
        let mut rows = survey(5, 2);
        rows[3].status = LabelStatus::SeveralMarkers;
        rows[3].reason = "2 markers found".into();
        let m = plan_dataset(&rows, &small_config()).unwrap();
        assert_eq!(m.skipped, [SkippedPhoto::new(&rows[3].path, LabelStatus::SeveralMarkers, "2 markers found")]);
        assert!(m.patches.iter().all(|p| p.photo != rows[3].path));
        assert_eq!(m.photos.len(), 9);
    }

    #[test]
    fn the_default_size_follows_the_thesis_rule() {
        let rows = survey(5, 4);
        let cfg =
            DatasetConfig { train_patches_per_bin: 20, validation_patches_per_bin: 5, ..DatasetConfig::default() };
        let m = plan_dataset(&rows, &cfg).unwrap();
        // The closest photo (largest marker) is the one named.
        let closest = rows.iter().max_by(|a, b| a.px_per_mm.unwrap().total_cmp(&b.px_per_mm.unwrap())).unwrap();
        assert!(m.patch_size_note.contains(&closest.path), "{}", m.patch_size_note);
        assert!(m.patch_size_px > 100.0 && m.patch_size_px < 1200.0, "{}", m.patch_size_note);
    }

    #[test]
    fn the_manifest_round_trips_through_its_file() {
        let rows = survey(5, 2);
        let mut m = plan_dataset(&rows, &small_config()).unwrap();
        m.labels_file = Some("survey/labels.csv".into());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("manifest.json");
        m.write(&path).unwrap();
        // Exact, floats included (serde_json's `float_roundtrip`).
        let back = Manifest::read(&path).unwrap();
        assert_eq!(serde_json::to_value(&back).unwrap(), serde_json::to_value(&m).unwrap());
        assert_eq!(back.patches.len(), m.patches.len());
        assert_eq!(back.scenes, m.scenes);
        assert_eq!(back.config, m.config);
        assert!(!dir.path().join("manifest.json.partial").exists());
        std::fs::write(&path, br#"{"format": "something-else", "version": 1}"#).unwrap();
        let err = Manifest::read(&path).unwrap_err().to_string();
        assert!(
            err.ends_with(r#"not a patch manifest (format Some("something-else"), "lise-patch-manifest" expected)"#),
            "{err}"
        );
        std::fs::write(&path, br#"{"format": "lise-patch-manifest", "version": 9}"#).unwrap();
        assert!(Manifest::read(&path).unwrap_err().to_string().contains("manifest version Some(9)"));
    }
}
