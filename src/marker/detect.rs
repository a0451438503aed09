//! The detector: candidates from the pyramid, cells read and matched against
//! each dictionary in all four rotations, corners refined, duplicates merged.

use super::Detection;
use super::bits::read_cells;
use super::candidates::{Candidate, find_candidates};
use super::dictionary::Dictionary;
use super::refine::refine_corners;
use crate::geometry::Point;
use image::GrayImage;

/// What to look for and how hard.
#[derive(Debug, Clone)]
pub struct DetectorConfig {
    /// Dictionaries to match, in order of preference when a candidate matches
    /// several equally well.
    pub dictionaries: Vec<&'static Dictionary>,
    /// Smallest marker side, in pixels, that is searched for. Lower finds
    /// smaller markers and costs time on large photos.
    pub min_marker_side_px: f64,
    /// How much darker than its neighbourhood a pixel must be to count as
    /// dark, in grey levels.
    pub threshold_delta: i32,
    /// Largest share of border cells allowed to read white.
    pub max_border_errors: f64,
    /// Sub-pixel corner refinement by edge-line fitting.
    pub refine_corners: bool,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            dictionaries: Dictionary::common(),
            min_marker_side_px: 16.0,
            threshold_delta: 7,
            max_border_errors: 0.15,
            refine_corners: true,
        }
    }
}

impl DetectorConfig {
    /// The default settings searching only `dictionaries`.
    pub fn with_dictionaries(dictionaries: Vec<&'static Dictionary>) -> Self {
        DetectorConfig { dictionaries, ..Default::default() }
    }
}

/// Every marker of the configured dictionaries found in `img`.
pub fn detect(img: &GrayImage, cfg: &DetectorConfig) -> Vec<Detection> {
    if img.width() < 8 || img.height() < 8 || cfg.dictionaries.is_empty() {
        return Vec::new();
    }
    let candidates = find_candidates(img, cfg.min_marker_side_px, cfg.threshold_delta);
    let found = crate::parallel::filter_map(&candidates, |c| decode_candidate(img, c, cfg));
    merge_duplicates(found)
}

/// Share of a dictionary's correctable bits that the detector corrects (as
/// OpenCV's `errorCorrectionRate`): correcting all of them would let random
/// texture decode too often.
const ERROR_CORRECTION_RATE: f64 = 0.6;
/// Grids fitting the candidate worse than this are not read.
const MIN_GRID_FIT: f64 = 0.75;
/// A dictionary that random cells match with more than this chance
/// ([`Dictionary::chance_of_random_match`]) is loose: texture decodes as one
/// of its codes too often for a weak read to count as a marker.
const LOOSE_DICTIONARY_CHANCE: f64 = 0.01;
/// The quality a match from a loose dictionary must reach, its corners
/// refined. On 450 marker-free `lise synth` photos (concrete, asphalt,
/// masonry; 1–10 px/mm) the default search found 6 `4X4_1000` markers of
/// 19–24 px that were texture, all with edges that no refinement could fit
/// (quality halved, to 0.40–0.48); real `4X4_1000` markers of 16–40 px read
/// at 0.86 and above, and at 0.61 and above under a blur of 1.5–3 px.
const LOOSE_MIN_QUALITY: f64 = 0.55;

/// The best dictionary match of a candidate, with its corners refined and
/// put in the printed marker's order.
///
/// The corners are refined before the cells are read: on small markers a
/// cell is two or three pixels, and a pixel of corner error misreads them.
/// The candidate is then read at each configured grid size that fits its
/// cells about as well as the neighbouring sizes (see [`plausible_grids`]),
/// and the closest dictionary match wins.
fn decode_candidate(img: &GrayImage, candidate: &Candidate, cfg: &DetectorConfig) -> Option<Detection> {
    let finest_grid = cfg.dictionaries.iter().map(|d| d.marker_size + 2).max()?;
    // A corner found on pyramid level k is off by up to about 2^k pixels.
    let initial_error = f64::from(1u32 << candidate.level.min(8));
    let refined =
        if cfg.refine_corners { refine_corners(img, &candidate.corners, finest_grid, initial_error) } else { None };
    let corners = refined.unwrap_or(candidate.corners);
    let mut best: Option<(Detection, usize, f64, bool)> = None;
    for (n, reading) in plausible_grids(img, &corners, cfg) {
        if reading.border_errors > cfg.max_border_errors {
            continue;
        }
        for dict in cfg.dictionaries.iter().filter(|d| d.marker_size == n) {
            let allowed = (ERROR_CORRECTION_RATE * f64::from(dict.max_correction_bits)).floor() as u32;
            let Some(m) = dict.identify_within(reading.bits, allowed) else { continue };
            let better =
                best.as_ref().is_none_or(|(b, _, fit, _)| (m.distance, -reading.grid_fit) < (b.corrected_bits, -fit));
            if better {
                let quality =
                    quality(reading.contrast_margin, m.distance, dict.max_correction_bits, reading.border_errors);
                let corners = printed_order(&corners, m.rotation);
                let detection =
                    Detection { id: m.id, dictionary: dict.name, corners, quality, corrected_bits: m.distance };
                let loose = dict.chance_of_random_match(allowed) > LOOSE_DICTIONARY_CHANCE;
                best = Some((detection, n, reading.grid_fit, loose));
            }
        }
    }
    let (mut detection, n, _, loose) = best?;
    if cfg.refine_corners {
        // Once more with the marker's own cell size, which sets how far the
        // edges are searched; kept only if the marker still reads the same.
        match refine_corners(img, &detection.corners, n + 2, 1.0).filter(|fine| reads_as(img, fine, &detection, cfg)) {
            Some(fine) => detection.corners = fine,
            None if refined.is_some() => {}
            // The cells decoded, so it is a marker; its edges are just too
            // blurred or cluttered to fit. Keep the coarse corners, flagged.
            None => detection.quality *= 0.5,
        }
    }
    (!loose || detection.quality >= LOOSE_MIN_QUALITY).then_some(detection)
}

/// Grid fits within this of a neighbouring size's are taken as equally good:
/// a finer grid always fits a little better, and on markers of a few pixels
/// per cell the fit cannot tell sizes apart more finely.
const GRID_FIT_TIE: f64 = 0.05;

/// The configured marker sizes worth reading the candidate at: those whose
/// grid fits its cells at least `MIN_GRID_FIT` and not clearly worse than the
/// next smaller or larger grid. A 5×5 marker read as a 4×4 grid may well show
/// a valid 4×4 code, but the 4×4 cells straddle printed edges and the 5×5 grid
/// fits clearly better.
fn plausible_grids(img: &GrayImage, corners: &[Point; 4], cfg: &DetectorConfig) -> Vec<(usize, super::bits::Reading)> {
    let mut sizes: Vec<usize> = cfg.dictionaries.iter().map(|d| d.marker_size).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let fit = |n: usize| if n < 2 { 0.0 } else { read_cells(img, corners, n).map_or(0.0, |r| r.grid_fit) };
    sizes
        .into_iter()
        .filter_map(|n| read_cells(img, corners, n).map(|r| (n, r)))
        .filter(|(n, r)| {
            r.grid_fit >= MIN_GRID_FIT
                && r.grid_fit >= fit(n - 1) - GRID_FIT_TIE
                && r.grid_fit >= fit(n + 1) - GRID_FIT_TIE
        })
        .collect()
}

/// Whether the cells inside `corners` (in printed order) still read as the
/// detected marker: refined corners must not have slid off it.
fn reads_as(img: &GrayImage, corners: &[Point; 4], detection: &Detection, cfg: &DetectorConfig) -> bool {
    let Some(dict) = cfg.dictionaries.iter().find(|d| d.name == detection.dictionary) else { return false };
    read_cells(img, corners, dict.marker_size)
        .filter(|r| r.border_errors <= cfg.max_border_errors)
        .and_then(|r| dict.identify(r.bits))
        .is_some_and(|m| m.id == detection.id && m.rotation == 0)
}

/// Candidate corners (clockwise, starting anywhere) reordered so the first is
/// the printed marker's top-left. The cells were read with the candidate's
/// first corner as the grid's top-left; the dictionary says the grid shows the
/// code turned `rotation` quarter turns clockwise, which moves the printed
/// top-left corner to the grid's corner number `rotation`.
fn printed_order(corners: &[Point; 4], rotation: u8) -> [Point; 4] {
    let k = rotation as usize % 4;
    std::array::from_fn(|i| corners[(i + k) % 4])
}

/// A 0–1 figure of how surely a detection is real: the contrast margin of its
/// cells, lowered by corrected bits and white border cells.
fn quality(contrast_margin: f64, corrected: u32, max_correction: u32, border_errors: f64) -> f64 {
    let correction_penalty = f64::from(corrected) / f64::from(max_correction + 1);
    (contrast_margin * (1.0 - 0.5 * correction_penalty) * (1.0 - border_errors)).clamp(0.0, 1.0)
}

/// One detection per physical marker: candidates from neighbouring pyramid
/// levels (or the inner and outer outline of one border) find the same marker.
fn merge_duplicates(mut found: Vec<Detection>) -> Vec<Detection> {
    found.sort_by(|a, b| b.quality.total_cmp(&a.quality));
    let mut kept: Vec<Detection> = Vec::new();
    for d in found {
        let (centre, side) = centre_and_side(&d.corners);
        let duplicate = kept.iter().any(|k| {
            let (kc, ks) = centre_and_side(&k.corners);
            centre.distance(kc) < 0.3 * side.min(ks)
        });
        if !duplicate {
            kept.push(d);
        }
    }
    kept.sort_by(|a, b| (a.dictionary, a.id).cmp(&(b.dictionary, b.id)));
    kept
}

fn centre_and_side(corners: &[Point; 4]) -> (Point, f64) {
    let centre = crate::geometry::mean_point(corners);
    let side = crate::marker::scale::side_lengths(corners).iter().sum::<f64>() / 4.0;
    (centre, side)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_image_shapes_give_no_detections_and_no_panic() {
        let cfg = DetectorConfig::default();
        for (w, h) in [(1, 1), (8, 8), (10, 10), (13, 200), (24, 1000), (27, 900), (50, 3000), (3000, 9), (8, 1000)] {
            let img = GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 31 + y * 17) % 256) as u8]));
            assert!(detect(&img, &cfg).is_empty(), "{w}×{h}");
        }
    }

    #[test]
    fn printed_order_rotates_the_corner_list() {
        let c = [Point::new(0.0, 0.0), Point::new(1.0, 0.0), Point::new(1.0, 1.0), Point::new(0.0, 1.0)];
        assert_eq!(printed_order(&c, 0), c);
        assert_eq!(printed_order(&c, 1)[0], c[1]);
        assert_eq!(printed_order(&c, 3)[0], c[3]);
    }

    #[test]
    fn duplicates_of_one_marker_merge_into_the_best() {
        let square = |x: f64, q: f64| Detection {
            id: 1,
            dictionary: "4X4_50",
            corners: [Point::new(x, 0.0), Point::new(x + 50.0, 0.0), Point::new(x + 50.0, 50.0), Point::new(x, 50.0)],
            quality: q,
            corrected_bits: 0,
        };
        let merged = merge_duplicates(vec![square(0.0, 0.5), square(1.0, 0.9), square(200.0, 0.7)]);
        assert_eq!(merged.len(), 2);
        assert!(merged.iter().any(|d| d.quality == 0.9));
    }
}
