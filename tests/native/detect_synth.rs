//! The detector on synthetic scenes with exact ground truth, one subset per
//! difficulty: detection rate, false positives, corner error and scale error.

use image::GrayImage;
use lise::geometry::Point;
use lise::marker::dictionary::rotate_bits;
use lise::marker::{Detection, DetectorConfig, Dictionary, MarkerScale, detect};
use lise::synth::texture::TextureKind;
use lise::synth::{MarkerSpec, SceneSpec, render};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const W: u32 = 800;
const H: u32 = 600;

/// The knobs a subset varies.
#[derive(Clone, Copy)]
struct Subset {
    size: (u32, u32),
    side_px: (f64, f64),
    tilt_deg: (f64, f64),
    blur_px: (f64, f64),
    noise: (f64, f64),
    jpeg: Option<u8>,
    markers: usize,
    decoys: usize,
}

const SHARP: Subset = Subset {
    size: (W, H),
    side_px: (40.0, 160.0),
    tilt_deg: (0.0, 10.0),
    blur_px: (0.0, 0.0),
    noise: (0.0, 0.0),
    jpeg: None,
    markers: 1,
    decoys: 0,
};

fn range(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo { rng.random_range(lo..hi) } else { lo }
}

/// A random scene of the subset and its decoded image.
fn scene(subset: Subset, index: u64, dictionary: &str) -> (GrayImage, Vec<lise::synth::MarkerTruth>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + index);
    let px_per_mm = range(&mut rng, (1.5, 6.0));
    let (width, height) = subset.size;
    let mut spec = SceneSpec {
        width,
        height,
        px_per_mm,
        texture: TextureKind::ALL[index as usize % 3],
        texture_seed: index,
        seed: index,
        markers: Vec::new(),
        ..SceneSpec::default()
    };
    spec.camera.tilt_deg = range(&mut rng, subset.tilt_deg);
    spec.camera.tilt_axis_deg = range(&mut rng, (0.0, 180.0));
    spec.effects.blur_sigma_px = range(&mut rng, subset.blur_px);
    spec.effects.noise_sigma = range(&mut rng, subset.noise);
    spec.effects.jpeg_quality = subset.jpeg;
    let dict = Dictionary::by_name(dictionary).unwrap();
    let count = subset.markers + subset.decoys;
    for k in 0..count {
        let side_px = range(&mut rng, subset.side_px);
        // Markers side by side across the image so they never overlap.
        let slot = width as f64 / count as f64;
        let reach = side_px * 0.9;
        let cx = slot * k as f64 + range(&mut rng, (reach.min(slot / 2.0), (slot - reach).max(slot / 2.0)));
        let cy = range(&mut rng, (reach + 10.0, height as f64 - reach - 10.0));
        let rotation = range(&mut rng, (0.0, 360.0));
        let centre = Point::new(cx, cy);
        let id = rng.random_range(0..dict.len() as u32);
        let mut m = MarkerSpec::code(dictionary, id, side_px / px_per_mm, centre, rotation);
        if k >= subset.markers {
            m.content = lise::synth::render::decoy_content(dictionary, index * 7 + k as u64).unwrap();
        }
        spec.markers.push(m);
    }
    let rendered = render(&spec).expect("scene renders");
    let image = match subset.jpeg {
        Some(q) => jpeg_round_trip(&rendered.image, q),
        None => rendered.image,
    };
    (image, rendered.truth.markers)
}

fn jpeg_round_trip(img: &GrayImage, quality: u8) -> GrayImage {
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).encode_image(img).unwrap();
    lise::photo::decode_gray(&bytes).unwrap()
}

#[derive(Default, Debug)]
struct Tally {
    markers: usize,
    found: usize,
    false_positives: usize,
    corner_errors: Vec<f64>,
    scale_errors: Vec<f64>,
}

impl Tally {
    fn rate(&self) -> f64 {
        self.found as f64 / self.markers.max(1) as f64
    }

    fn median_corner_error(&self) -> f64 {
        let mut e = self.corner_errors.clone();
        e.sort_by(f64::total_cmp);
        e.get(e.len() / 2).copied().unwrap_or(f64::NAN)
    }

    fn max_scale_error(&self) -> f64 {
        self.scale_errors.iter().cloned().fold(0.0, f64::max)
    }
}

/// Runs the detector over `count` scenes of a subset; a detection is true
/// when its id matches a real marker and every corner lies within 2 px of the
/// true one in the same (printed) order.
fn run(subset: Subset, count: u64, dictionary: &str, cfg: &DetectorConfig) -> Tally {
    let mut t = Tally::default();
    for i in 0..count {
        let (img, truth) = scene(subset, i, dictionary);
        let found = detect(&img, cfg);
        let real: Vec<_> = truth.iter().filter(|m| !m.decoy).collect();
        t.markers += real.len();
        let mut used = vec![false; found.len()];
        for m in &real {
            let true_corners = m.corners.map(|[x, y]| Point::new(x, y));
            let hit = found
                .iter()
                .enumerate()
                .find(|(k, d)| !used[*k] && Some(d.id) == m.id && corners_close(d, &true_corners, 2.0));
            let hit = hit.or_else(|| {
                // A code that looks the same after a half or quarter turn has
                // no readable orientation: any of its symmetric orders counts.
                let dict = Dictionary::by_name(&m.dictionary).unwrap();
                found.iter().enumerate().find(|(k, d)| {
                    !used[*k]
                        && Some(d.id) == m.id
                        && (1..4).any(|turns| {
                            let turned = (0..turns).fold(dict.code(d.id), |c, _| rotate_bits(c, dict.marker_size));
                            let shifted: [Point; 4] = std::array::from_fn(|i| true_corners[(i + turns) % 4]);
                            turned == dict.code(d.id) && corners_close(d, &shifted, 2.0)
                        })
                })
            });
            if let Some((k, d)) = hit {
                used[k] = true;
                t.found += 1;
                t.corner_errors.extend(d.corners.iter().zip(&true_corners).map(|(a, b)| a.distance(*b)));
                let side_mm = m.side_mm;
                let got = MarkerScale::from_corners(&d.corners, side_mm).px_per_mm;
                let want = MarkerScale::from_corners(&true_corners, side_mm).px_per_mm;
                t.scale_errors.push((got / want - 1.0).abs());
            }
        }
        t.false_positives += used.iter().filter(|u| !**u).count();
    }
    t
}

fn corners_close(d: &Detection, truth: &[Point; 4], tolerance: f64) -> bool {
    d.corners.iter().zip(truth).all(|(a, b)| a.distance(*b) < tolerance)
}

fn aruco() -> DetectorConfig {
    DetectorConfig::with_dictionaries(vec![Dictionary::by_name("ARUCO_ORIGINAL").unwrap()])
}

#[test]
fn sharp_markers_are_all_found_with_subpixel_corners() {
    let t = run(SHARP, 24, "ARUCO_ORIGINAL", &aruco());
    assert_eq!(t.found, t.markers, "{t:?}");
    assert_eq!(t.false_positives, 0);
    assert!(t.median_corner_error() <= 0.25, "median corner error {}", t.median_corner_error());
    assert!(t.max_scale_error() < 0.005, "scale error {}", t.max_scale_error());
}

#[test]
fn blurred_and_jpeg_compressed_markers_are_found() {
    let subset = Subset { blur_px: (1.0, 2.5), jpeg: Some(80), ..SHARP };
    let t = run(subset, 20, "ARUCO_ORIGINAL", &aruco());
    assert!(t.rate() >= 0.95, "{t:?}");
    assert_eq!(t.false_positives, 0);
    assert!(t.median_corner_error() <= 0.5, "median corner error {}", t.median_corner_error());
}

#[test]
fn noisy_markers_are_found() {
    let subset = Subset { noise: (6.0, 14.0), ..SHARP };
    let t = run(subset, 20, "ARUCO_ORIGINAL", &aruco());
    assert!(t.rate() >= 0.95, "{t:?}");
    assert_eq!(t.false_positives, 0);
}

#[test]
fn tilted_markers_are_found_in_printed_corner_order() {
    let subset = Subset { tilt_deg: (15.0, 25.0), ..SHARP };
    let t = run(subset, 20, "ARUCO_ORIGINAL", &aruco());
    assert!(t.rate() >= 0.95, "{t:?}");
    assert_eq!(t.false_positives, 0);
    assert!(t.median_corner_error() <= 0.3, "median corner error {}", t.median_corner_error());
}

#[test]
fn tiny_markers_of_16_to_29_px_are_found() {
    let subset = Subset { side_px: (16.0, 29.0), noise: (0.0, 2.0), blur_px: (0.0, 0.6), ..SHARP };
    let t = run(subset, 30, "ARUCO_ORIGINAL", &aruco());
    assert!(t.rate() >= 0.8, "{t:?}");
    assert_eq!(t.false_positives, 0);
}

#[test]
fn tiny_markers_in_a_large_photo_are_found_without_a_full_resolution_pass() {
    // 3600 × 2400 px is above the size searched whole at full resolution.
    let subset = Subset {
        size: (3600, 2400),
        side_px: (16.0, 29.0),
        markers: 3,
        noise: (0.0, 2.0),
        blur_px: (0.0, 0.6),
        ..SHARP
    };
    let t = run(subset, 4, "ARUCO_ORIGINAL", &aruco());
    assert!(t.rate() >= 0.8, "{t:?}");
    assert_eq!(t.false_positives, 0);
}

#[test]
fn every_common_dictionary_is_found_by_the_default_search() {
    let cfg = DetectorConfig::default();
    for name in ["4X4_1000", "5X5_1000", "6X6_1000", "7X7_1000", "APRILTAG_36h11", "ARUCO_ORIGINAL"] {
        let t = run(Subset { side_px: (80.0, 160.0), ..SHARP }, 4, name, &cfg);
        assert_eq!(t.found, t.markers, "{name}: {t:?}");
        assert_eq!(t.false_positives, 0, "{name}");
    }
}

#[test]
fn no_marker_and_decoys_give_no_detections() {
    let empty = Subset { markers: 0, ..SHARP };
    let t = run(empty, 12, "ARUCO_ORIGINAL", &DetectorConfig::default());
    assert_eq!(t.false_positives, 0, "{t:?}");
    let decoys = Subset { markers: 0, decoys: 3, ..SHARP };
    let t = run(decoys, 12, "ARUCO_ORIGINAL", &DetectorConfig::default());
    assert_eq!(t.false_positives, 0, "{t:?}");
}

#[test]
fn two_markers_are_both_found() {
    let subset = Subset { markers: 2, side_px: (40.0, 120.0), ..SHARP };
    let t = run(subset, 10, "ARUCO_ORIGINAL", &aruco());
    assert_eq!(t.found, t.markers, "{t:?}");
    assert_eq!(t.false_positives, 0);
}
