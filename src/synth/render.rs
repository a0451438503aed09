//! One synthetic image from a fully specified scene: the surface and the
//! prints rendered through the camera's homography, then developed by the
//! camera effects, with the ground truth computed from the same homography.
//!
//! Each pixel's centre is mapped to the surface by the inverse homography and
//! the surface is sampled there with the pixel's footprint (it filters itself,
//! see [`super::texture`]). Pixels that touch a print are supersampled on an
//! S × S grid, since a print's black-on-white cells are the sharpest edges in
//! the scene and their position is what the truth records.

use super::SynthError;
use super::camera::{CameraPose, PlaneView};
use super::effects::{self, Effects};
use super::print::{MarkerContent, MarkerSpec, Print, decoy_cells};
use super::rows::for_each_row;
use super::texture::photo::{PhotoLibrary, PhotoPlacement};
use super::texture::{self, Rect, Surface, TextureKind};
use super::truth::{CameraTruth, GroundTruth, MarkerTruth, PhotoTruth};
use crate::geometry::Point;
use crate::marker::Dictionary;
use image::GrayImage;
use serde::{Deserialize, Serialize};

/// The largest image rendered, in pixels (about 100 MP), to keep memory bounded.
pub const MAX_PIXELS: u64 = 100_000_000;

/// Every knob of one synthetic image. Same spec, same image, byte for byte.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    /// Nominal scale: px/mm at the image centre for a frontal view (the camera
    /// distance is set from it). The recorded label is exact, see [`GroundTruth`].
    pub px_per_mm: f64,
    pub camera: CameraPose,
    pub texture: TextureKind,
    /// Seed of the surface: the same seed is the same piece of surface.
    pub texture_seed: u64,
    /// Seed of the surface's mix (grading, palette, unit sizes) where it is
    /// not drawn from `texture_seed`: scenes of one structure share it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_seed: Option<u64>,
    /// Where the scene lies on its photo when `texture` is
    /// [`TextureKind::Photo`] (the photos themselves are loaded once per
    /// survey and passed to [`render_with`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photo: Option<PhotoPlacement>,
    /// Markers and decoys on the surface, drawn in order (later ones on top).
    pub markers: Vec<MarkerSpec>,
    pub effects: Effects,
    /// Seed of the image's own randomness (sensor noise).
    pub seed: u64,
    /// Subsamples per axis for pixels that touch a print.
    pub supersampling: u32,
}

impl Default for SceneSpec {
    /// A 640 × 480 frontal view of concrete at 4 px/mm with one 94 mm
    /// `ARUCO_ORIGINAL` marker (id 0) in the middle, no blur or noise.
    fn default() -> Self {
        SceneSpec {
            width: 640,
            height: 480,
            px_per_mm: 4.0,
            camera: CameraPose::default(),
            texture: TextureKind::Concrete,
            texture_seed: 0,
            mix_seed: None,
            photo: None,
            markers: vec![MarkerSpec::code("ARUCO_ORIGINAL", 0, 94.0, Point::new(320.0, 240.0), 0.0)],
            effects: Effects::default(),
            seed: 0,
            supersampling: 5,
        }
    }
}

/// A rendered image with its ground truth.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub image: GrayImage,
    pub truth: GroundTruth,
}

/// Renders `spec` on a procedural surface. Errors name what in the spec is
/// wrong; a photo surface needs [`render_with`] and its photos.
pub fn render(spec: &SceneSpec) -> Result<Rendered, SynthError> {
    render_with(spec, None)
}

/// Renders `spec`, taking a photo surface's photo from `photos`.
pub fn render_with(spec: &SceneSpec, photos: Option<&PhotoLibrary>) -> Result<Rendered, SynthError> {
    check_size(spec.width, spec.height)?;
    let view = plane_view(spec)?;
    let prints = spec.markers.iter().map(|m| place_print(m, &view)).collect::<Result<Vec<_>, _>>()?;
    let surface = scene_surface(spec, &view, photos)?;
    let tones = rasterise(spec, &view, surface.as_ref(), &prints);
    let image = effects::develop(tones, spec.width, spec.height, &spec.effects, spec.seed);
    let mut truth = ground_truth(spec, &view, &prints);
    truth.photo = spec.photo.zip(photos).map(|(placement, library)| photo_truth(placement, library));
    Ok(Rendered { image, truth })
}

/// The surface `spec` shows: its procedural family prepared over what the
/// camera sees, or its photo from `photos`.
fn scene_surface<'a>(
    spec: &SceneSpec,
    view: &PlaneView,
    photos: Option<&'a PhotoLibrary>,
) -> Result<Box<dyn Surface + 'a>, SynthError> {
    match (spec.texture, spec.photo) {
        (TextureKind::Photo, Some(placement)) => {
            let library = photos.ok_or_else(|| {
                SynthError::Invalid("the scene shows a texture photo, but no photos were loaded".to_owned())
            })?;
            let surface = library.surface(placement).ok_or_else(|| {
                SynthError::Invalid(format!(
                    "the scene shows texture photo {}, but only {} are loaded",
                    placement.photo,
                    library.photos.len()
                ))
            })?;
            Ok(Box::new(surface))
        }
        (TextureKind::Photo, None) => {
            Err(SynthError::Invalid("a photo texture needs its placement on the photo".to_owned()))
        }
        (kind, _) => {
            let (area, finest) = visible_surface(view, spec.width, spec.height);
            let surface = texture::build(kind, spec.texture_seed, spec.mix_seed, area.grown(2.0), finest);
            Ok(surface.expect("every family but photos is procedural"))
        }
    }
}

/// What the truth records of a photo surface: enough to find the pixels again.
fn photo_truth(placement: PhotoPlacement, library: &PhotoLibrary) -> PhotoTruth {
    let photo = &library.photos[placement.photo];
    PhotoTruth {
        file: photo.file.to_string_lossy().into_owned(),
        px_per_mm: library.px_per_mm,
        photo_size: [photo.photo_size.0, photo.photo_size.1],
        columns: [photo.columns.0, photo.columns.1],
        offset: placement.offset,
        quarter_turns: placement.quarter_turns,
    }
}

/// The camera's view of the surface for `spec`.
pub fn plane_view(spec: &SceneSpec) -> Result<PlaneView, SynthError> {
    if !(spec.px_per_mm.is_finite() && spec.px_per_mm > 0.0) {
        return Err(SynthError::Invalid(format!("px/mm must be positive, got {}", spec.px_per_mm)));
    }
    PlaneView::new(spec.width, spec.height, spec.px_per_mm, &spec.camera).ok_or_else(|| {
        SynthError::Invalid(format!(
            "a tilt of {}° with a focal length of {:?} px shows the surface too obliquely",
            spec.camera.tilt_deg, spec.camera.focal_px
        ))
    })
}

fn check_size(width: u32, height: u32) -> Result<(), SynthError> {
    if width == 0 || height == 0 || width as u64 * height as u64 > MAX_PIXELS {
        return Err(SynthError::Invalid(format!("image size {width}×{height} is empty or above {MAX_PIXELS} px")));
    }
    Ok(())
}

/// The cells a marker spec prints, checked against its dictionary.
fn print_cells(spec: &MarkerSpec) -> Result<(Vec<bool>, usize), SynthError> {
    let dictionary =
        Dictionary::by_name(&spec.dictionary).ok_or_else(|| SynthError::UnknownDictionary(spec.dictionary.clone()))?;
    let n = dictionary.marker_size;
    match &spec.content {
        MarkerContent::Code { id } if (*id as usize) < dictionary.len() => Ok((dictionary.cells(*id), n)),
        MarkerContent::Code { id } => Err(SynthError::Invalid(format!(
            "marker id {id} is out of range for {} (ids 0..{})",
            dictionary.name,
            dictionary.len()
        ))),
        MarkerContent::Decoy { cells } if cells.len() == n * n => Ok((cells.clone(), n)),
        MarkerContent::Decoy { cells } => {
            Err(SynthError::Invalid(format!("a {n}×{n} decoy needs {} cells, got {}", n * n, cells.len())))
        }
    }
}

/// Random decoy cells for `dictionary` (see [`decoy_cells`]).
pub fn decoy_content(dictionary: &str, seed: u64) -> Result<MarkerContent, SynthError> {
    let d = Dictionary::by_name(dictionary).ok_or_else(|| SynthError::UnknownDictionary(dictionary.to_owned()))?;
    let cells = decoy_cells(d, seed)
        .ok_or_else(|| SynthError::Invalid(format!("found no decoy bits that {} rejects", d.name)))?;
    Ok(MarkerContent::Decoy { cells })
}

/// Lays the print of `spec` on the surface: its centre and top-edge direction
/// are given in the image, and taken back to the surface through the view.
pub fn place_print(spec: &MarkerSpec, view: &PlaneView) -> Result<Print, SynthError> {
    if !(spec.side_mm.is_finite() && spec.side_mm > 0.0 && spec.margin_cells >= 0.0) {
        return Err(SynthError::Invalid(format!("marker side must be positive, got {} mm", spec.side_mm)));
    }
    let (cells, n) = print_cells(spec)?;
    let centre = view.to_world.apply(spec.centre_px);
    let (s, c) = spec.rotation_deg.to_radians().sin_cos();
    let ahead = view.to_world.apply(spec.centre_px.add(Point::new(c, s)));
    Ok(Print::new(centre, ahead.sub(centre), spec.side_mm, cells, n, spec.margin_cells))
}

/// The surface rectangle the image shows and the finest pixel footprint on it.
/// A homography's footprint is monotone along image lines, so both extremes
/// are at the image corners.
fn visible_surface(view: &PlaneView, width: u32, height: u32) -> (Rect, f64) {
    let (w, h) = (width as f64, height as f64);
    let corners = [Point::new(0.0, 0.0), Point::new(w, 0.0), Point::new(w, h), Point::new(0.0, h)];
    let world: Vec<Point> = corners.iter().map(|&p| view.to_world.apply(p)).collect();
    let area = Rect {
        min_x: world.iter().map(|p| p.x).fold(f64::INFINITY, f64::min),
        min_y: world.iter().map(|p| p.y).fold(f64::INFINITY, f64::min),
        max_x: world.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max),
        max_y: world.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max),
    };
    let finest = corners.iter().map(|p| view.mm_per_px(p.x, p.y)).fold(f64::INFINITY, f64::min);
    (area, finest)
}

/// A print's reach in the image: the pixel box its sheet touches.
#[derive(Debug, Clone, Copy)]
struct PixelBox {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

fn print_box(print: &Print, view: &PlaneView, width: u32, height: u32) -> Option<PixelBox> {
    let corners = print.paper_corners().map(|p| view.to_image.apply(p));
    let lo = |f: fn(&Point) -> f64| corners.iter().map(f).fold(f64::INFINITY, f64::min).floor() - 1.0;
    let hi = |f: fn(&Point) -> f64| corners.iter().map(f).fold(f64::NEG_INFINITY, f64::max).ceil() + 1.0;
    let (x0, x1) = (lo(|p| p.x).max(0.0), hi(|p| p.x).min(width as f64 - 1.0));
    let (y0, y1) = (lo(|p| p.y).max(0.0), hi(|p| p.y).min(height as f64 - 1.0));
    (x0 <= x1 && y0 <= y1).then_some(PixelBox { x0: x0 as usize, x1: x1 as usize, y0: y0 as usize, y1: y1 as usize })
}

/// Tones of every pixel, row-parallel.
fn rasterise(spec: &SceneSpec, view: &PlaneView, surface: &dyn Surface, prints: &[Print]) -> Vec<f32> {
    let width = spec.width as usize;
    let boxes: Vec<Option<PixelBox>> = prints.iter().map(|p| print_box(p, view, spec.width, spec.height)).collect();
    let samples = spec.supersampling.clamp(1, 16) as usize;
    let mut tones = vec![0.0f32; width * spec.height as usize];
    for_each_row(&mut tones, width, |y, row| {
        let cy = y as f64 + 0.5;
        let touching: Vec<(usize, PixelBox)> = boxes
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.filter(|b| (b.y0..=b.y1).contains(&y)).map(|b| (i, b)))
            .collect();
        for (x, tone) in row.iter_mut().enumerate() {
            let cx = x as f64 + 0.5;
            let surface_tone = |p: Point| surface.tone(p.x, p.y, view.mm_per_px(cx, cy));
            let near_print = touching.iter().any(|(_, b)| (b.x0..=b.x1).contains(&x));
            *tone = if near_print {
                supersampled_tone(x, y, samples, view, prints, &touching, surface_tone)
            } else {
                surface_tone(view.to_world.apply(Point::new(cx, cy)))
            };
        }
    });
    tones
}

/// Average over an S × S grid in the pixel of the print tones, with the surface
/// (sampled once, at the centre) filling the subsamples no print covers.
fn supersampled_tone(
    x: usize,
    y: usize,
    samples: usize,
    view: &PlaneView,
    prints: &[Print],
    touching: &[(usize, PixelBox)],
    surface_tone: impl Fn(Point) -> f32,
) -> f32 {
    let mut printed = 0.0f32;
    let mut covered = 0usize;
    for sy in 0..samples {
        for sx in 0..samples {
            let p = Point::new(
                x as f64 + (sx as f64 + 0.5) / samples as f64,
                y as f64 + (sy as f64 + 0.5) / samples as f64,
            );
            let world = view.to_world.apply(p);
            // Later prints lie on top of earlier ones.
            if let Some(t) = touching.iter().rev().find_map(|(i, _)| prints[*i].tone_at(world)) {
                printed += t;
                covered += 1;
            }
        }
    }
    let total = (samples * samples) as f32;
    if covered == samples * samples {
        return printed / total;
    }
    let centre = view.to_world.apply(Point::new(x as f64 + 0.5, y as f64 + 0.5));
    (printed + (total - covered as f32) * surface_tone(centre)) / total
}

fn ground_truth(spec: &SceneSpec, view: &PlaneView, prints: &[Print]) -> GroundTruth {
    let (w, h) = (spec.width as f64, spec.height as f64);
    let markers: Vec<MarkerTruth> =
        spec.markers.iter().zip(prints).map(|(m, p)| marker_truth(m, p, view, w, h)).collect();
    let centre_scale = view.px_per_mm_at(Point::new(w / 2.0, h / 2.0));
    let label = markers.iter().find(|m| !m.decoy);
    let corner_scales: Vec<f64> =
        [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)].iter().map(|&(x, y)| view.px_per_mm_at(Point::new(x, y))).collect();
    let e = &spec.effects;
    GroundTruth {
        image: String::new(),
        width: spec.width,
        height: spec.height,
        px_per_mm: label.map_or(centre_scale, |m| m.px_per_mm),
        px_per_mm_source: if label.is_some() { "marker" } else { "centre" }.to_owned(),
        px_per_mm_at_centre: centre_scale,
        px_per_mm_range: [
            corner_scales.iter().copied().fold(f64::INFINITY, f64::min),
            corner_scales.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        texture: spec.texture,
        texture_seed: spec.texture_seed,
        mix_seed: spec.mix_seed,
        photo: None,
        seed: spec.seed,
        markers,
        camera: CameraTruth {
            tilt_deg: spec.camera.tilt_deg,
            tilt_axis_deg: spec.camera.tilt_axis_deg,
            rotation_deg: spec.camera.rotation_deg,
            focal_px: spec.camera.focal_px.unwrap_or(w),
            blur_sigma_px: e.blur_sigma_px,
            noise_sigma: e.noise_sigma,
            gamma: e.gamma,
            brightness: e.brightness,
            vignetting: e.vignetting,
            gradient: e.gradient,
            gradient_angle_deg: e.gradient_angle_deg,
            jpeg_quality: e.jpeg_quality,
        },
        homography: view.to_image.0,
    }
}

fn marker_truth(spec: &MarkerSpec, print: &Print, view: &PlaneView, w: f64, h: f64) -> MarkerTruth {
    let corners = print.corners().map(|p| view.to_image.apply(p).to_array());
    let inside = |c: &[f64; 2]| (0.0..=w).contains(&c[0]) && (0.0..=h).contains(&c[1]);
    MarkerTruth {
        dictionary: spec.dictionary.clone(),
        id: match spec.content {
            MarkerContent::Code { id } => Some(id),
            MarkerContent::Decoy { .. } => None,
        },
        side_mm: spec.side_mm,
        fully_visible: corners.iter().all(inside),
        px_per_mm: MarkerTruth::mean_side_px(&corners) / spec.side_mm,
        px_per_mm_local: view.px_per_mm_at(view.to_image.apply(print.centre())),
        corners,
        decoy: spec.is_decoy(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::texture::photo::{PhotoPart, PhotoTexture};

    fn small_scene() -> SceneSpec {
        SceneSpec {
            width: 300,
            height: 200,
            px_per_mm: 1.0,
            camera: CameraPose { tilt_deg: 12.0, tilt_axis_deg: 40.0, rotation_deg: 15.0, focal_px: None },
            effects: Effects { blur_sigma_px: 1.0, noise_sigma: 2.0, ..Effects::default() },
            markers: vec![MarkerSpec::code("ARUCO_ORIGINAL", 3, 94.0, Point::new(150.0, 100.0), 30.0)],
            ..SceneSpec::default()
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    #[test]
    fn pixels_do_not_depend_on_the_thread_count() {
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| render(&small_scene()).unwrap().image)
        };
        assert_eq!(on(1), on(3));
    }

    #[test]
    fn bad_specs_are_refused_with_a_reason() {
        let unknown = SceneSpec {
            markers: vec![MarkerSpec::code("NO_SUCH", 0, 94.0, Point::new(1.0, 1.0), 0.0)],
            ..small_scene()
        };
        assert!(matches!(render(&unknown), Err(SynthError::UnknownDictionary(_))));
        let id = SceneSpec {
            markers: vec![MarkerSpec::code("4X4_50", 50, 94.0, Point::new(1.0, 1.0), 0.0)],
            ..small_scene()
        };
        assert!(matches!(render(&id), Err(SynthError::Invalid(m)) if m.contains("out of range")));
        let empty = SceneSpec { width: 0, ..small_scene() };
        assert!(render(&empty).is_err());
        let edge_on = SceneSpec { camera: CameraPose { tilt_deg: 75.0, ..CameraPose::default() }, ..small_scene() };
        assert!(render(&edge_on).is_err());
    }

    /// A library of one photo: left half tones 20–40, right half 200–220.
    fn halves_library(part: PhotoPart) -> PhotoLibrary {
        let halves = GrayImage::from_fn(512, 384, |x, y| {
            let grain = ((x * 7 + y * 13) % 21) as u8;
            image::Luma([if x < 256 { 20 + grain } else { 200 + grain }])
        });
        let photo = PhotoTexture::from_gray(std::path::Path::new("halves.png"), halves, part, 0.5).unwrap();
        PhotoLibrary { px_per_mm: 4.0, photos: vec![photo] }
    }

    /// A tilted, marker-free photo scene, developed without any effect.
    fn photo_scene() -> SceneSpec {
        SceneSpec {
            texture: TextureKind::Photo,
            photo: Some(PhotoPlacement { photo: 0, offset: [0.4, 0.7], quarter_turns: 3 }),
            markers: vec![],
            effects: Effects { jpeg_quality: None, ..Effects::default() },
            ..small_scene()
        }
    }

    #[test]
    fn a_photo_scene_shows_only_its_part_of_the_photo() {
        let spec = photo_scene();
        for (part, levels) in [(PhotoPart::Train, 20..=40), (PhotoPart::Test, 200..=220)] {
            let library = halves_library(part);
            let rendered = render_with(&spec, Some(&library)).unwrap();
            let outside = rendered.image.pixels().filter(|p| !levels.contains(&p[0])).count();
            assert_eq!(outside, 0, "{part}: pixels outside {levels:?}");
            let truth = rendered.truth.photo.unwrap();
            assert_eq!((truth.file.as_str(), truth.px_per_mm), ("halves.png", 4.0));
            assert_eq!(rendered.truth.texture, TextureKind::Photo);
        }
    }

    #[test]
    fn a_photo_scene_is_reproducible_and_its_placement_matters() {
        let library = halves_library(PhotoPart::Train);
        let spec = SceneSpec { effects: Effects { noise_sigma: 2.0, ..Effects::default() }, ..photo_scene() };
        let a = render_with(&spec, Some(&library)).unwrap();
        assert_eq!(a.image, render_with(&spec, Some(&library)).unwrap().image);
        let moved =
            SceneSpec { photo: Some(PhotoPlacement { offset: [0.1, 0.2], ..spec.photo.unwrap() }), ..spec.clone() };
        assert_ne!(a.image, render_with(&moved, Some(&library)).unwrap().image);
        // The scale is the camera's, whatever the photo.
        assert_eq!(a.truth.px_per_mm, render(&SceneSpec { markers: vec![], ..small_scene() }).unwrap().truth.px_per_mm);
    }

    #[test]
    fn a_photo_scene_without_its_photo_is_refused() {
        let spec = photo_scene();
        assert!(matches!(render(&spec), Err(SynthError::Invalid(m)) if m.contains("no photos")));
        let far = SceneSpec { photo: Some(PhotoPlacement { photo: 3, ..spec.photo.unwrap() }), ..spec.clone() };
        let library = halves_library(PhotoPart::All);
        assert!(matches!(render_with(&far, Some(&library)), Err(SynthError::Invalid(m)) if m.contains("photo 3")));
    }

    #[test]
    fn the_label_comes_from_the_first_real_marker() {
        let mut spec = small_scene();
        spec.markers.insert(
            0,
            MarkerSpec {
                content: decoy_content("ARUCO_ORIGINAL", 1).unwrap(),
                side_mm: 40.0,
                centre_px: Point::new(40.0, 40.0),
                ..spec.markers[0].clone()
            },
        );
        let truth = render(&spec).unwrap().truth;
        assert!(truth.markers[0].decoy);
        // Over a 94 mm marker the scale barely changes: label and local scale agree.
        let m = &truth.markers[1];
        assert!((m.px_per_mm / m.px_per_mm_local - 1.0).abs() < 0.01, "{} vs {}", m.px_per_mm, m.px_per_mm_local);
        assert_eq!(truth.px_per_mm_source, "marker");
        assert_eq!(truth.px_per_mm, truth.markers[1].px_per_mm);
        let [lo, hi] = truth.px_per_mm_range;
        assert!(lo < truth.px_per_mm_at_centre && truth.px_per_mm_at_centre < hi);
    }
}
