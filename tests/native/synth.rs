//! Synthetic scenes, checked against what the rendered pixels show: marker
//! corners where the black border really is, sizes in px that match the mm
//! size times the scale, options that do what they say, and determinism.

use image::GrayImage;
use lise::geometry::Point;
use lise::marker::{DetectorConfig, Dictionary, detect};
use lise::synth::{
    CameraPose, Effects, MarkerContent, MarkerSpec, SceneSpec, Span, SurveyOptions, TextureKind, render,
};

/// A clean frontal scene (no blur, noise or lighting) with one marker.
fn clean(width: u32, height: u32, px_per_mm: f64) -> SceneSpec {
    SceneSpec {
        width,
        height,
        px_per_mm,
        effects: Effects { jpeg_quality: None, ..Effects::default() },
        markers: vec![MarkerSpec::code(
            "ARUCO_ORIGINAL",
            7,
            94.0,
            Point::new(width as f64 / 2.0, height as f64 / 2.0),
            0.0,
        )],
        ..SceneSpec::default()
    }
}

fn level(img: &GrayImage, p: Point) -> u8 {
    img.get_pixel(p.x.floor() as u32, p.y.floor() as u32)[0]
}

fn corners(truth: &lise::synth::MarkerTruth) -> [Point; 4] {
    truth.corners.map(|[x, y]| Point::new(x, y))
}

/// Samples `depth` px inside and outside each edge of the marker, at several
/// points along it: inside is the black border, outside the white margin.
fn assert_border_matches(img: &GrayImage, quad: [Point; 4], depth: f64) {
    let centre = quad.iter().fold(Point::default(), |a, &p| a.add(p)).scale(0.25);
    for i in 0..4 {
        let (a, b) = (quad[i], quad[(i + 1) % 4]);
        let along = b.sub(a);
        let mut normal = Point::new(-along.y, along.x).scale(1.0 / along.norm());
        if normal.dot(centre.sub(a)) < 0.0 {
            normal = normal.scale(-1.0);
        }
        for t in [0.2, 0.35, 0.5, 0.65, 0.8] {
            let on_edge = a.add(along.scale(t));
            let inside = level(img, on_edge.add(normal.scale(depth)));
            let outside = level(img, on_edge.sub(normal.scale(depth)));
            assert!(inside < 60, "edge {i} at {t}: inside reads {inside}");
            assert!(outside > 170, "edge {i} at {t}: outside reads {outside}");
        }
    }
}

#[test]
fn same_spec_same_pixels_other_seed_other_pixels() {
    let mut spec = clean(240, 180, 1.0);
    spec.effects = Effects { noise_sigma: 3.0, blur_sigma_px: 0.8, ..Effects::default() };
    let a = render(&spec).unwrap();
    let b = render(&spec).unwrap();
    assert_eq!(a.image, b.image);
    assert_eq!(a.truth, b.truth);
    spec.seed = 1;
    assert_ne!(render(&spec).unwrap().image, a.image, "noise seed changes pixels");
    spec.seed = 0;
    spec.texture_seed = 9;
    assert_ne!(render(&spec).unwrap().image, a.image, "texture seed changes pixels");
}

#[test]
fn frontal_corners_sit_on_the_black_border() {
    let r = render(&clean(640, 480, 3.0)).unwrap();
    let m = &r.truth.markers[0];
    assert!(m.fully_visible && !m.decoy && m.id == Some(7));
    // Frontal, unrotated: an axis-aligned square of 94 × 3 px around the centre.
    let c = corners(m);
    assert!(c[0].distance(Point::new(320.0 - 141.0, 240.0 - 141.0)) < 1e-9);
    assert!(c[2].distance(Point::new(320.0 + 141.0, 240.0 + 141.0)) < 1e-9);
    assert_border_matches(&r.image, c, 3.0);
    assert!((r.truth.px_per_mm - 3.0).abs() < 1e-9);
}

#[test]
fn rotated_and_tilted_corners_sit_on_the_black_border() {
    for (rotation, tilt, axis) in [(90.0, 0.0, 0.0), (33.0, 20.0, 60.0), (200.0, 25.0, 135.0)] {
        let mut spec = clean(800, 600, 2.5);
        spec.camera = CameraPose { tilt_deg: tilt, tilt_axis_deg: axis, rotation_deg: 10.0, focal_px: None };
        spec.markers[0].rotation_deg = rotation;
        spec.markers[0].centre_px = Point::new(420.0, 280.0);
        let r = render(&spec).unwrap();
        assert_border_matches(&r.image, corners(&r.truth.markers[0]), 3.0);
    }
}

#[test]
fn corner_order_follows_the_print_not_the_image() {
    let mut spec = clean(640, 480, 3.0);
    spec.markers[0].rotation_deg = 90.0;
    let r = render(&spec).unwrap();
    let c = corners(&r.truth.markers[0]);
    // Turned 90° clockwise: the printed top-left corner is now at the image's top right.
    assert!(c[0].x > 320.0 && c[0].y < 240.0, "{:?}", c[0]);
    assert!(c[1].x > 320.0 && c[1].y > 240.0, "{:?}", c[1]);
}

#[test]
fn the_detector_finds_the_marker_at_its_true_corners() {
    let mut spec = clean(800, 600, 2.0);
    spec.camera = CameraPose { tilt_deg: 15.0, tilt_axis_deg: 30.0, rotation_deg: 25.0, focal_px: None };
    spec.effects = Effects { blur_sigma_px: 0.7, noise_sigma: 2.0, jpeg_quality: None, ..Effects::default() };
    let r = render(&spec).unwrap();
    let cfg = DetectorConfig::with_dictionaries(vec![Dictionary::by_name("ARUCO_ORIGINAL").unwrap()]);
    let found = detect(&r.image, &cfg);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].id, 7);
    for (d, t) in found[0].corners.iter().zip(corners(&r.truth.markers[0])) {
        assert!(d.distance(t) < 1.0, "detected {d:?}, true {t:?}");
    }
}

/// Length in px of the dark run along an image row, with partial pixels
/// counted by their darkness (so antialiased edges measure sub-pixel).
fn dark_length(img: &GrayImage, y: u32, x0: u32, x1: u32, black: f64, white: f64) -> f64 {
    (x0..x1).map(|x| ((white - img.get_pixel(x, y)[0] as f64) / (white - black)).clamp(0.0, 1.0)).sum()
}

#[test]
fn a_marker_of_known_mm_has_the_right_px_size() {
    for px_per_mm in [1.7, 3.1] {
        let r = render(&clean(640, 480, px_per_mm)).unwrap();
        let c = corners(&r.truth.markers[0]);
        // Along a row through the top border cell the black run is the full side
        // (ARUCO_ORIGINAL: 5 bits + 2 border cells = 7 cells per side).
        let side_px = c[1].x - c[0].x;
        let y = (c[0].y + side_px / 14.0) as u32;
        let margin = side_px / 7.0;
        let (x0, x1) = ((c[0].x - margin * 0.5) as u32, (c[1].x + margin * 0.5) as u32);
        let measured = dark_length(&r.image, y, x0, x1, 0.05 * 255.0, 0.9 * 255.0);
        let expected = 94.0 * px_per_mm;
        assert!((measured - expected).abs() < 0.5, "{px_per_mm} px/mm: {measured} px, expected {expected}");
    }
}

/// Lag (px) at which the horizontal autocorrelation of the image first drops
/// below one half: a texture's characteristic size in pixels.
fn correlation_length(img: &GrayImage) -> f64 {
    let (w, h) = img.dimensions();
    let v: Vec<f64> = img.pixels().map(|p| p[0] as f64).collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let d: Vec<f64> = v.iter().map(|x| x - mean).collect();
    let corr = |lag: u32| {
        let mut s = 0.0;
        for y in 0..h {
            for x in 0..w - lag {
                s += d[(y * w + x) as usize] * d[(y * w + x + lag) as usize];
            }
        }
        s / (h * (w - lag)) as f64
    };
    let c0 = corr(0);
    let mut previous = 1.0;
    for lag in 1..w / 2 {
        let r = corr(lag) / c0;
        if r < 0.5 {
            return lag as f64 - 1.0 + (previous - 0.5) / (previous - r);
        }
        previous = r;
    }
    f64::INFINITY
}

/// Box-filters an image down by an integer factor.
fn shrink(img: &GrayImage, k: u32) -> GrayImage {
    GrayImage::from_fn(img.width() / k, img.height() / k, |x, y| {
        let sum: u32 = (0..k * k).map(|i| img.get_pixel(x * k + i % k, y * k + i / k)[0] as u32).sum();
        image::Luma([(sum as f64 / (k * k) as f64).round() as u8])
    })
}

#[test]
fn texture_features_scale_with_px_per_mm() {
    // The same surface at three times the scale, shrunk three times, shows
    // features of the same pixel size as at the base scale; and a direct render
    // at the larger scale shows them larger.
    for texture in [TextureKind::Concrete, TextureKind::Asphalt] {
        let at = |s: f64, w: u32, h: u32| {
            let spec = SceneSpec { texture, texture_seed: 3, markers: vec![], ..clean(w, h, s) };
            render(&spec).unwrap().image
        };
        let base = correlation_length(&at(2.0, 480, 360));
        let shrunk = correlation_length(&shrink(&at(6.0, 1440, 1080), 3));
        let large = correlation_length(&at(6.0, 480, 360));
        assert!((shrunk / base - 1.0).abs() < 0.2, "{texture}: {base} px at 2 px/mm, {shrunk} px at 6 px/mm shrunk 3×");
        assert!(large > 1.8 * base, "{texture}: {base} px at 2 px/mm, {large} px at 6 px/mm");
    }
}

#[test]
fn brick_courses_repeat_at_their_mm_pitch() {
    // Row means of frontal masonry peak in the bed joints; their period is the
    // course height plus a joint: 65 + 8..12 mm for bricks, 215 + 8..12 for blocks.
    let s = 1.5;
    let spec = SceneSpec { texture: TextureKind::Masonry, texture_seed: 4, markers: vec![], ..clean(400, 900, s) };
    let img = render(&spec).unwrap().image;
    let rows: Vec<f64> =
        (0..img.height()).map(|y| (0..img.width()).map(|x| img.get_pixel(x, y)[0] as f64).sum::<f64>()).collect();
    let mean = rows.iter().sum::<f64>() / rows.len() as f64;
    let d: Vec<f64> = rows.iter().map(|r| r - mean).collect();
    let corr = |lag: usize| (0..d.len() - lag).map(|i| d[i] * d[i + lag]).sum::<f64>() / (d.len() - lag) as f64;
    // Multiples of the period correlate as well as the period: take the
    // shortest lag that comes close to the strongest.
    let lags = (40.0 * s) as usize..(300.0 * s) as usize;
    let strongest = lags.clone().map(corr).fold(f64::MIN, f64::max);
    let first = lags.clone().find(|&lag| corr(lag) > 0.8 * strongest).unwrap();
    let peak = (first..first + (10.0 * s) as usize).max_by(|&a, &b| corr(a).total_cmp(&corr(b))).unwrap();
    let best = peak as f64 / s;
    assert!((72.0..78.0).contains(&best) || (222.0..228.0).contains(&best), "course pitch {best} mm");
}

#[test]
fn families_differ_and_none_is_flat() {
    let stats = |texture| {
        let spec = SceneSpec { texture, texture_seed: 2, markers: vec![], ..clean(320, 240, 2.0) };
        let img = render(&spec).unwrap().image;
        let n = img.len() as f64;
        let mean = img.iter().map(|&v| v as f64).sum::<f64>() / n;
        let sd = (img.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        (img, mean, sd)
    };
    let all: Vec<_> = TextureKind::ALL.iter().map(|&k| stats(k)).collect();
    for (k, (_, mean, sd)) in TextureKind::ALL.iter().zip(&all) {
        assert!(*sd > 8.0, "{k} is nearly flat: sd {sd}");
        assert!((5.0..250.0).contains(mean), "{k}: mean {mean}");
    }
    for i in 0..3 {
        for j in i + 1..3 {
            let diff = all[i].0.iter().zip(all[j].0.iter()).map(|(&a, &b)| (a as f64 - b as f64).abs()).sum::<f64>();
            assert!(
                diff / all[i].0.len() as f64 > 10.0,
                "{:?} and {:?} look alike",
                TextureKind::ALL[i],
                TextureKind::ALL[j]
            );
        }
    }
}

#[test]
fn survey_options_place_what_they_say() {
    let base = SurveyOptions { width: 640, height: 480, px_per_mm: Span::new(0.8, 1.2), ..SurveyOptions::default() };
    let none = SurveyOptions { markers: 0, ..base.clone() };
    let r = render(&lise::synth::scene_spec(&none, 0, 0).unwrap()).unwrap();
    assert!(r.truth.markers.is_empty());
    assert_eq!(r.truth.px_per_mm_source, "centre");
    assert!((r.truth.px_per_mm - r.truth.px_per_mm_at_centre).abs() < 1e-12);

    let two = SurveyOptions { markers: 2, ..base.clone() };
    let r = render(&lise::synth::scene_spec(&two, 0, 1).unwrap()).unwrap();
    assert_eq!(r.truth.markers.len(), 2);
    assert_ne!(r.truth.markers[0].id, r.truth.markers[1].id);
    assert!(r.truth.markers.iter().all(|m| m.fully_visible));
    let [lo, hi] = r.truth.px_per_mm_range;
    assert!(lo <= r.truth.px_per_mm && r.truth.px_per_mm <= hi);

    let cut = SurveyOptions { cut_probability: 1.0, ..base.clone() };
    let r = render(&lise::synth::scene_spec(&cut, 0, 0).unwrap()).unwrap();
    assert!(!r.truth.markers[0].fully_visible);
}

#[test]
fn decoys_are_no_valid_code_and_are_not_detected() {
    let options = SurveyOptions {
        width: 640,
        height: 480,
        px_per_mm: Span::fixed(1.2),
        markers: 0,
        decoys: Span::fixed(2.0),
        tilt_deg: Span::fixed(0.0),
        blur_px: Span::fixed(0.0),
        noise: Span::fixed(0.0),
        ..SurveyOptions::default()
    };
    let dictionary = Dictionary::by_name("ARUCO_ORIGINAL").unwrap();
    let spec = lise::synth::scene_spec(&options, 0, 0).unwrap();
    for m in &spec.markers {
        let MarkerContent::Decoy { cells } = &m.content else { panic!("expected only decoys") };
        assert!(dictionary.identify(Dictionary::pack_cells(cells)).is_none());
    }
    let r = render(&spec).unwrap();
    assert!(r.truth.markers.iter().all(|m| m.decoy && m.id.is_none()));
    assert_eq!(r.truth.px_per_mm_source, "centre");
    let found = detect(&r.image, &DetectorConfig::with_dictionaries(vec![dictionary]));
    assert!(found.is_empty(), "decoys read as markers: {found:?}");
}

#[test]
fn tiny_markers_are_the_requested_pixel_size() {
    let options = SurveyOptions {
        width: 320,
        height: 240,
        px_per_mm: Span::new(2.0, 10.0),
        marker_side_px: Some(Span::new(16.0, 29.0)),
        ..SurveyOptions::default()
    };
    for i in 0..6 {
        let r = render(&lise::synth::scene_spec(&options, 0, i).unwrap()).unwrap();
        let side = lise::synth::MarkerTruth::mean_side_px(&r.truth.markers[0].corners);
        assert!((15.0..30.0).contains(&side), "side {side} px");
    }
}

#[test]
fn the_cli_writes_a_survey_and_explains_its_flags() {
    let dir = tempfile::tempdir().unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_lise"))
        .arg("synth")
        .arg(dir.path())
        .args(["--scenes", "2", "--images-per-scene", "2", "--size", "320x240", "--px-per-mm", "0.8:1.2"])
        .args(["--format", "png", "--texture", "masonry", "--seed", "5"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    for scene in ["scene_000", "scene_001"] {
        for stem in ["img_000", "img_001"] {
            let png = dir.path().join(scene).join(format!("{stem}.png"));
            let img = image::open(&png).unwrap().to_luma8();
            let truth: lise::synth::GroundTruth =
                serde_json::from_slice(&std::fs::read(png.with_extension("json")).unwrap()).unwrap();
            assert_eq!((truth.width, truth.height), img.dimensions());
            assert_eq!(truth.texture, TextureKind::Masonry);
            assert_eq!(truth.camera.jpeg_quality, None);
        }
    }
    let survey: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("survey.json")).unwrap()).unwrap();
    assert_eq!(survey["images"].as_array().unwrap().len(), 4);
    assert_eq!(survey["options"]["seed"], 5);

    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_lise"))
        .arg("synth")
        .arg(dir.path())
        .args(["--size", "320x240", "--px-per-mm", "10"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("larger image"));

    let help = std::process::Command::new(env!("CARGO_BIN_EXE_lise")).args(["synth", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for flag in ["--px-per-mm", "--marker-side-px", "--decoys", "--cut-probability", "--tilt-deg", "--jpeg-quality"] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}
