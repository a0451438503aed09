//! Survey options (ranges for every knob) and the draw of each image's
//! [`SceneSpec`] from them.
//!
//! Every choice derives from the survey seed: scene `s` draws its surface
//! (family and texture seed) from a ChaCha8 stream seeded by `(seed, s)`, and
//! image `i` of it draws its camera, markers and effects from a stream seeded
//! by `(seed, s, i)`. So the same seed and options give the same specs, and
//! hence byte-identical files; and one image can be re-rendered alone.
//! All images of a scene show the same surface (one location photographed
//! several times), each from its own camera.

use super::SynthError;
use super::camera::{CameraPose, PlaneView};
use super::effects::Effects;
use super::noise::derive;
use super::print::{MarkerContent, MarkerSpec};
use super::render::{SceneSpec, decoy_content, place_print, plane_view};
use super::texture::TextureKind;
use super::texture::photo::{PhotoPlacement, PhotoTextures};
use crate::geometry::Point;
use crate::marker::Dictionary;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A closed range of values, written `lo:hi` (or one value for both).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Span {
    pub min: f64,
    pub max: f64,
}

impl Span {
    pub const fn new(min: f64, max: f64) -> Span {
        Span { min, max }
    }

    pub const fn fixed(v: f64) -> Span {
        Span { min: v, max: v }
    }

    /// Uniform over the range.
    pub fn uniform(&self, rng: &mut ChaCha8Rng) -> f64 {
        if self.max > self.min { rng.random_range(self.min..=self.max) } else { self.min }
    }

    /// Log-uniform over the range (equal odds for each ratio, as for scales).
    pub fn log_uniform(&self, rng: &mut ChaCha8Rng) -> f64 {
        if self.max > self.min && self.min > 0.0 {
            rng.random_range(self.min.ln()..=self.max.ln()).exp()
        } else {
            self.min
        }
    }

    /// A whole number in the range, ends included.
    pub fn integer(&self, rng: &mut ChaCha8Rng) -> u64 {
        let (lo, hi) = (self.min.ceil().max(0.0) as u64, self.max.floor().max(0.0) as u64);
        if hi > lo { rng.random_range(lo..=hi) } else { lo }
    }
}

impl FromStr for Span {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let number = |t: &str| t.trim().parse::<f64>().map_err(|_| format!("`{t}` is not a number"));
        let span = match s.split_once(':') {
            Some((a, b)) => Span::new(number(a)?, number(b)?),
            None => Span::fixed(number(s)?),
        };
        if !(span.min.is_finite() && span.max.is_finite()) || span.min > span.max {
            return Err(format!("`{s}` is not a range lo:hi with lo ≤ hi"));
        }
        Ok(span)
    }
}

impl fmt::Display for Span {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.min == self.max { write!(f, "{}", self.min) } else { write!(f, "{}:{}", self.min, self.max) }
    }
}

/// Which surface family a survey uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TextureChoice {
    Concrete,
    Asphalt,
    Masonry,
    /// A family drawn per scene.
    Mixed,
}

impl FromStr for TextureChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("mixed") {
            return Ok(TextureChoice::Mixed);
        }
        Ok(match s.parse::<TextureKind>().map_err(|e| format!("{e}, or mixed"))? {
            TextureKind::Concrete => TextureChoice::Concrete,
            TextureKind::Asphalt => TextureChoice::Asphalt,
            TextureKind::Masonry => TextureChoice::Masonry,
            TextureKind::Photo => return Err("photo textures are given as files (--texture-image)".to_owned()),
        })
    }
}

/// Image file format of a survey.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageFormat {
    Jpeg,
    Png,
}

impl ImageFormat {
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Jpeg => "jpg",
            ImageFormat::Png => "png",
        }
    }
}

impl FromStr for ImageFormat {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "jpg" | "jpeg" => Ok(ImageFormat::Jpeg),
            "png" => Ok(ImageFormat::Png),
            _ => Err(format!("unknown image format `{s}` (expected jpg or png)")),
        }
    }
}

/// The settings of a synthetic survey: counts, sizes and a range for every knob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurveyOptions {
    pub seed: u64,
    pub scenes: usize,
    pub images_per_scene: usize,
    pub width: u32,
    pub height: u32,
    /// Nominal px/mm, drawn log-uniformly.
    pub px_per_mm: Span,
    pub texture: TextureChoice,
    /// Structures the scenes belong to (scene `s` to structure `s % structures`).
    /// All scenes of a structure share its mix — grading, palette, unit sizes —
    /// as the locations of one bridge or wall do, and differ in layout; with
    /// `mixed` the structures take the families in turn. 0: every scene has a
    /// mix of its own.
    #[serde(default)]
    pub structures: usize,
    /// Seed of the structures' mixes (the survey's `seed` when `None`): a
    /// survey with another seed and the same structure seed photographs the
    /// same structures at new locations.
    #[serde(default)]
    pub structure_seed: Option<u64>,
    /// Real photographs of surfaces to use instead of the procedural
    /// `texture`: each scene shows one of them (structure `k` photo `k` in
    /// turn, or one drawn per scene without structures).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photos: Option<PhotoTextures>,
    /// Real markers per image.
    pub markers: usize,
    /// Decoys per image (a whole number drawn from the range).
    pub decoys: Span,
    /// Chance that the first marker is placed across the image border.
    pub cut_probability: f64,
    pub dictionary: String,
    /// Marker ids to draw from; `None` for the whole dictionary.
    pub ids: Option<Span>,
    /// Marker side, mm (outer black square).
    pub marker_mm: Span,
    /// Marker side in image pixels instead; the side in mm is then derived from
    /// the local scale where the marker lands.
    pub marker_side_px: Option<Span>,
    pub tilt_deg: Span,
    /// Camera roll about the optical axis.
    pub rotation_deg: Span,
    /// Focal length as a multiple of the image width.
    pub focal_factor: f64,
    pub blur_px: Span,
    pub noise: Span,
    pub gamma: Span,
    pub brightness: Span,
    pub vignetting: Span,
    pub gradient: Span,
    pub format: ImageFormat,
    pub jpeg_quality: Span,
    pub supersampling: u32,
}

impl Default for SurveyOptions {
    fn default() -> Self {
        SurveyOptions {
            seed: 0,
            scenes: 4,
            images_per_scene: 5,
            width: 2592,
            height: 1728,
            px_per_mm: Span::new(2.0, 10.0),
            texture: TextureChoice::Mixed,
            structures: 0,
            structure_seed: None,
            photos: None,
            markers: 1,
            decoys: Span::fixed(0.0),
            cut_probability: 0.0,
            dictionary: "ARUCO_ORIGINAL".to_owned(),
            ids: None,
            marker_mm: Span::fixed(94.0),
            marker_side_px: None,
            tilt_deg: Span::new(0.0, 25.0),
            rotation_deg: Span::new(0.0, 360.0),
            focal_factor: 1.0,
            blur_px: Span::new(0.0, 1.5),
            noise: Span::new(0.0, 4.0),
            gamma: Span::new(0.85, 1.2),
            brightness: Span::new(0.85, 1.15),
            vignetting: Span::new(0.0, 0.3),
            gradient: Span::new(0.0, 0.25),
            format: ImageFormat::Jpeg,
            jpeg_quality: Span::new(80.0, 95.0),
            supersampling: 5,
        }
    }
}

impl SurveyOptions {
    /// Checks the settings before anything is rendered, so that a long run does
    /// not stop half-way on an impossible draw: ranges in their domains, and
    /// the largest marker sheet fitting the image at the largest scale.
    pub fn validate(&self) -> Result<(), SynthError> {
        let invalid = |m: String| Err(SynthError::Invalid(m));
        if self.width == 0 || self.height == 0 {
            return invalid(format!("image size {}×{} is empty", self.width, self.height));
        }
        if self.px_per_mm.min <= 0.0 {
            return invalid(format!("px/mm must be positive, got {}", self.px_per_mm));
        }
        if self.marker_mm.min <= 0.0 || self.marker_side_px.is_some_and(|s| s.min <= 0.0) {
            return invalid("marker sides must be positive".to_owned());
        }
        if !(0.0..=1.0).contains(&self.cut_probability) {
            return invalid(format!("the cut probability must be within 0..1, got {}", self.cut_probability));
        }
        if self.tilt_deg.min < 0.0 || self.focal_factor <= 0.0 {
            return invalid("tilt must be ≥ 0° and the focal factor positive".to_owned());
        }
        self.check_ranges()?;
        if let Some(photos) = &self.photos {
            validate_photos(photos)?;
        }
        let dictionary = Dictionary::by_name(&self.dictionary)
            .ok_or_else(|| SynthError::UnknownDictionary(self.dictionary.clone()))?;
        let sheet_cells = (dictionary.marker_size + 4) as f64 / (dictionary.marker_size + 2) as f64;
        let side_px = match self.marker_side_px {
            Some(px) => px.max,
            None => self.marker_mm.max * self.px_per_mm.max,
        };
        let sheet_px = side_px * sheet_cells;
        let room = self.width.min(self.height) as f64;
        if (self.markers > 0 || self.decoys.max >= 1.0) && sheet_px > room {
            return invalid(format!(
                "a {} mm marker at {} px/mm needs a {:.0} px sheet (with its margin), more than the {} px the {}×{} image has; \
                 use a smaller marker or scale range, or a larger image",
                self.marker_mm.max, self.px_per_mm.max, sheet_px, room, self.width, self.height
            ));
        }
        Ok(())
    }
}

/// The valid range of each setting (the command line's help states them):
/// beyond these a draw is meaningless or its rendering unbounded in time or
/// memory (a blur of 1e6 px convolves every pixel with a kernel of millions).
pub const RANGES: &[(&str, f64, f64)] = &[
    ("image side (px)", 16.0, 20_000.0),
    ("image pixels (MP)", 0.0, 80.0),
    ("px/mm", 0.01, 1000.0),
    ("marker side (mm)", 1.0, 10_000.0),
    ("marker side (px)", 4.0, 20_000.0),
    ("tilt (°)", 0.0, 60.0),
    ("focal factor", 0.1, 10.0),
    ("blur (px)", 0.0, 50.0),
    ("noise (levels)", 0.0, 128.0),
    ("gamma", 0.1, 10.0),
    ("brightness", 0.0, 10.0),
    ("vignetting", 0.0, 1.0),
    ("gradient", 0.0, 1.0),
    ("JPEG quality", 1.0, 100.0),
    ("supersampling", 1.0, 16.0),
    ("scenes", 1.0, 1_000_000.0),
    ("images per scene", 1.0, 10_000.0),
    ("markers per image", 0.0, 16.0),
    ("decoys per image", 0.0, 64.0),
    ("structures", 0.0, 10_000.0),
];

/// Whether `lo..=hi` lies within the range [`RANGES`] gives `name`.
fn check_range(name: &str, lo: f64, hi: f64) -> Result<(), SynthError> {
    let &(_, min, max) = RANGES.iter().find(|(n, ..)| *n == name).expect("a named range");
    if lo.is_finite() && hi.is_finite() && min <= lo && hi <= max {
        return Ok(());
    }
    let short = |v: f64| if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) { format!("{v:e}") } else { format!("{v}") };
    let got = if lo == hi { short(lo) } else { format!("{}:{}", short(lo), short(hi)) };
    Err(SynthError::Invalid(format!("{name} must lie within {min}–{max}, got {got}")))
}

impl SurveyOptions {
    fn check_ranges(&self) -> Result<(), SynthError> {
        let span = |name: &str, s: Span| check_range(name, s.min, s.max);
        let one = |name: &str, v: f64| check_range(name, v, v);
        span("image side (px)", Span::new(self.width.min(self.height) as f64, self.width.max(self.height) as f64))?;
        one("image pixels (MP)", self.width as f64 * self.height as f64 / 1e6)?;
        span("px/mm", self.px_per_mm)?;
        span("marker side (mm)", self.marker_mm)?;
        if let Some(px) = self.marker_side_px {
            span("marker side (px)", px)?;
        }
        span("tilt (°)", self.tilt_deg)?;
        one("focal factor", self.focal_factor)?;
        span("blur (px)", self.blur_px)?;
        span("noise (levels)", self.noise)?;
        span("gamma", self.gamma)?;
        span("brightness", self.brightness)?;
        span("vignetting", self.vignetting)?;
        span("gradient", self.gradient)?;
        span("JPEG quality", self.jpeg_quality)?;
        one("supersampling", self.supersampling as f64)?;
        one("scenes", self.scenes as f64)?;
        one("images per scene", self.images_per_scene as f64)?;
        one("markers per image", self.markers as f64)?;
        one("structures", self.structures as f64)?;
        span("decoys per image", self.decoys)
    }
}

impl SurveyOptions {
    /// The texture photos' nominal resolution, px/mm: the one given, or
    /// [`default_photo_px_per_mm`]. `None` without photos.
    pub fn photo_px_per_mm(&self) -> Option<f64> {
        let photos = self.photos.as_ref()?;
        Some(photos.px_per_mm.unwrap_or_else(|| default_photo_px_per_mm(self)))
    }

    /// These options with the photos' resolution filled in, as the survey's
    /// record should state it.
    pub fn resolved(&self) -> SurveyOptions {
        let mut options = self.clone();
        let px_per_mm = self.photo_px_per_mm();
        if let Some(photos) = options.photos.as_mut() {
            photos.px_per_mm = px_per_mm;
        }
        options
    }
}

/// The settings of the texture photos that can be checked without reading them.
fn validate_photos(photos: &PhotoTextures) -> Result<(), SynthError> {
    let invalid = |m: String| Err(SynthError::Invalid(m));
    if photos.files.is_empty() {
        return invalid("texture photos are switched on but no file is given".to_owned());
    }
    if !(photos.split > 0.0 && photos.split < 1.0) {
        return invalid(format!("the texture split must lie strictly between 0 and 1, got {}", photos.split));
    }
    if photos.px_per_mm.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
        return invalid(format!("the texture photos' px/mm must be positive, got {:?}", photos.px_per_mm));
    }
    Ok(())
}

/// Tilts at which [`default_photo_px_per_mm`] looks for the largest scale.
const TILT_STEPS: usize = 8;

/// The resolution a texture photo is assumed to have when none is given: the
/// largest local scale, px/mm, that any image of the survey can have (the
/// largest nominal scale, made larger at the near corners of a tilted view),
/// rounded up to 0.1 px/mm. One rendered pixel then always covers at least one
/// photo pixel, so the renderer only ever averages the photo and never has to
/// invent detail by magnifying it; any larger value would shrink the photo's
/// surface further for no gain in fidelity.
///
/// The local scale of a homography is extreme at the image corners, and it
/// depends on the tilt, and on the direction of the tilt axis relative to the
/// image (axis and roll together), so a sweep over those is exhaustive up to
/// the 1° step, which the rounding up covers.
pub fn default_photo_px_per_mm(options: &SurveyOptions) -> f64 {
    let (w, h) = (options.width as f64, options.height as f64);
    let corners = [Point::new(0.0, 0.0), Point::new(w, 0.0), Point::new(w, h), Point::new(0.0, h)];
    let mut largest = options.px_per_mm.max;
    for step in 0..=TILT_STEPS {
        let tilt_deg =
            options.tilt_deg.min + (options.tilt_deg.max - options.tilt_deg.min) * step as f64 / TILT_STEPS as f64;
        for axis in 0..360 {
            let pose = CameraPose {
                tilt_deg,
                tilt_axis_deg: axis as f64,
                rotation_deg: 0.0,
                focal_px: Some(options.focal_factor * w),
            };
            let Some(view) = PlaneView::new(options.width, options.height, options.px_per_mm.max, &pose) else {
                continue;
            };
            largest = corners.iter().map(|&c| view.px_per_mm_at(c)).fold(largest, f64::max);
        }
    }
    (largest * 10.0).ceil() / 10.0
}

/// How often a random placement is retried before giving up.
const PLACEMENT_TRIES: usize = 500;

/// The surface of one scene: its family, the seed of its layout, the seed of
/// its mix where the scene's structure sets one, and for a photo surface
/// where the scene lies on its photo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneSurface {
    pub kind: TextureKind,
    pub seed: u64,
    pub mix_seed: Option<u64>,
    /// Where the scene lies on its photo, for photo surfaces.
    pub photo: Option<PhotoPlacement>,
}

/// The surface of scene `scene`.
pub fn scene_surface(options: &SurveyOptions, scene: usize) -> SceneSurface {
    let mut rng = ChaCha8Rng::seed_from_u64(derive(options.seed, 0x5CE0_0000 + scene as u64));
    let structure = (options.structures > 0).then(|| scene % options.structures);
    if let Some(photos) = options.photos.as_ref().filter(|p| !p.files.is_empty()) {
        return photo_scene_surface(photos.files.len(), structure, &mut rng);
    }
    let kind = match (options.texture, structure) {
        (TextureChoice::Concrete, _) => TextureKind::Concrete,
        (TextureChoice::Asphalt, _) => TextureKind::Asphalt,
        (TextureChoice::Masonry, _) => TextureKind::Masonry,
        (TextureChoice::Mixed, Some(k)) => TextureKind::ALL[k % TextureKind::ALL.len()],
        (TextureChoice::Mixed, None) => TextureKind::ALL[rng.random_range(0..TextureKind::ALL.len())],
    };
    let structure_seed = options.structure_seed.unwrap_or(options.seed);
    let mix_seed = structure.map(|k| derive(structure_seed, 0x57C0_0000 + k as u64));
    SceneSurface { kind, seed: rng.random(), mix_seed, photo: None }
}

/// A scene on one of `count` photos: structure `k` is photo `k` (in turn when
/// there are more structures than photos), and without structures each scene
/// draws its photo. Either way the scene draws its own spot on the photo and
/// turn, as a new location on the same structure would be.
fn photo_scene_surface(count: usize, structure: Option<usize>, rng: &mut ChaCha8Rng) -> SceneSurface {
    let photo = match structure {
        Some(k) => k % count,
        None => rng.random_range(0..count),
    };
    let placement =
        PhotoPlacement { photo, offset: [rng.random(), rng.random()], quarter_turns: rng.random_range(0..4) };
    SceneSurface { kind: TextureKind::Photo, seed: rng.random(), mix_seed: None, photo: Some(placement) }
}

/// The seed of image `image` of scene `scene`.
pub fn image_seed(options: &SurveyOptions, scene: usize, image: usize) -> u64 {
    derive(derive(options.seed, 0x1A6E_0000 + scene as u64), image as u64)
}

/// Draws the full spec of image `image` of scene `scene`.
pub fn scene_spec(options: &SurveyOptions, scene: usize, image: usize) -> Result<SceneSpec, SynthError> {
    let seed = image_seed(options, scene, image);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let surface = scene_surface(options, scene);
    let mut spec = SceneSpec {
        width: options.width,
        height: options.height,
        px_per_mm: options.px_per_mm.log_uniform(&mut rng),
        camera: CameraPose {
            tilt_deg: options.tilt_deg.uniform(&mut rng),
            tilt_axis_deg: rng.random_range(0.0..180.0),
            rotation_deg: options.rotation_deg.uniform(&mut rng),
            focal_px: Some(options.focal_factor * options.width as f64),
        },
        texture: surface.kind,
        texture_seed: surface.seed,
        mix_seed: surface.mix_seed,
        photo: surface.photo,
        markers: Vec::new(),
        effects: draw_effects(options, &mut rng),
        seed,
        supersampling: options.supersampling,
    };
    let view = plane_view(&spec)?;
    let dictionary = Dictionary::by_name(&options.dictionary)
        .ok_or_else(|| SynthError::UnknownDictionary(options.dictionary.clone()))?;
    let ids = draw_ids(options, dictionary, &mut rng)?;
    let decoys = options.decoys.integer(&mut rng) as usize;
    for (k, id) in ids.into_iter().enumerate() {
        let cut = k == 0 && rng.random_bool(options.cut_probability.clamp(0.0, 1.0));
        let marker = place_marker(options, &spec, &view, MarkerContent::Code { id }, cut, &mut rng)?;
        spec.markers.push(marker);
    }
    for _ in 0..decoys {
        let content = decoy_content(&options.dictionary, rng.random())?;
        let marker = place_marker(options, &spec, &view, content, false, &mut rng)?;
        spec.markers.push(marker);
    }
    Ok(spec)
}

fn draw_effects(options: &SurveyOptions, rng: &mut ChaCha8Rng) -> Effects {
    Effects {
        blur_sigma_px: options.blur_px.uniform(rng),
        noise_sigma: options.noise.uniform(rng),
        gamma: options.gamma.uniform(rng),
        brightness: options.brightness.uniform(rng),
        vignetting: options.vignetting.uniform(rng),
        gradient: options.gradient.uniform(rng),
        gradient_angle_deg: rng.random_range(0.0..360.0),
        jpeg_quality: match options.format {
            ImageFormat::Jpeg => Some(options.jpeg_quality.integer(rng).clamp(1, 100) as u8),
            ImageFormat::Png => None,
        },
    }
}

/// Distinct marker ids for the image's real markers.
fn draw_ids(options: &SurveyOptions, dictionary: &Dictionary, rng: &mut ChaCha8Rng) -> Result<Vec<u32>, SynthError> {
    let last = dictionary.len() as f64 - 1.0;
    let span = options.ids.unwrap_or(Span::new(0.0, last));
    if span.max > last || span.min < 0.0 {
        return Err(SynthError::Invalid(format!("ids {span} are outside {} (ids 0:{last})", dictionary.name)));
    }
    let available = (span.max.floor() - span.min.ceil() + 1.0).max(0.0) as usize;
    if available < options.markers {
        return Err(SynthError::Invalid(format!(
            "{} markers need {} distinct ids, the range {span} has {available}",
            options.markers, options.markers
        )));
    }
    let mut ids: Vec<u32> = Vec::with_capacity(options.markers);
    while ids.len() < options.markers {
        let id = span.integer(rng) as u32;
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    Ok(ids)
}

/// Places one marker or decoy at random: fully inside the image (or across its
/// border when `cut`), clear of the prints already placed.
fn place_marker(
    options: &SurveyOptions,
    spec: &SceneSpec,
    view: &PlaneView,
    content: MarkerContent,
    cut: bool,
    rng: &mut ChaCha8Rng,
) -> Result<MarkerSpec, SynthError> {
    let (w, h) = (spec.width as f64, spec.height as f64);
    let placed: Vec<(Point, f64)> = spec.markers.iter().map(|m| reach_px(m, view)).collect::<Result<_, _>>()?;
    let side_px_wanted = options.marker_side_px.map(|s| s.uniform(rng));
    let side_mm_drawn = options.marker_mm.uniform(rng);
    for _ in 0..PLACEMENT_TRIES {
        let centre =
            if cut { border_point(w, h, rng) } else { Point::new(rng.random_range(0.0..w), rng.random_range(0.0..h)) };
        let side_mm = match side_px_wanted {
            Some(px) => px / view.px_per_mm_at(centre),
            None => side_mm_drawn,
        };
        let marker = MarkerSpec {
            dictionary: options.dictionary.clone(),
            content: content.clone(),
            side_mm,
            centre_px: centre,
            rotation_deg: rng.random_range(0.0..360.0),
            margin_cells: 1.0,
        };
        let (c, r) = reach_px(&marker, view)?;
        let fits = if cut { crosses_border(&marker, view, w, h)? } else { sheet_inside(&marker, view, w, h)? };
        let clear = placed.iter().all(|(pc, pr)| pc.distance(c) > pr + r);
        if fits && clear {
            return Ok(marker);
        }
    }
    Err(SynthError::Invalid(format!(
        "could not place a {} mm marker in a {}×{} image at {:.2} px/mm; use a smaller marker or scale, fewer markers, or a larger image",
        side_mm_drawn, spec.width, spec.height, spec.px_per_mm
    )))
}

/// A point near a random image border, for markers that the border cuts.
fn border_point(w: f64, h: f64, rng: &mut ChaCha8Rng) -> Point {
    let along = rng.random_range(0.15..0.85);
    match rng.random_range(0..4) {
        0 => Point::new(along * w, 0.0),
        1 => Point::new(w, along * h),
        2 => Point::new(along * w, h),
        _ => Point::new(0.0, along * h),
    }
}

/// Whether a marker's outer square is partly inside and partly outside the image.
fn crosses_border(marker: &MarkerSpec, view: &PlaneView, w: f64, h: f64) -> Result<bool, SynthError> {
    let corners = place_print(marker, view)?.corners().map(|p| view.to_image.apply(p));
    let inside = corners.iter().filter(|c| c.x >= 0.0 && c.y >= 0.0 && c.x <= w && c.y <= h).count();
    Ok(inside > 0 && inside < 4)
}

/// Whether a print's whole sheet lies inside the image.
fn sheet_inside(marker: &MarkerSpec, view: &PlaneView, w: f64, h: f64) -> Result<bool, SynthError> {
    let corners = place_print(marker, view)?.paper_corners().map(|p| view.to_image.apply(p));
    Ok(corners.iter().all(|c| c.x >= 0.0 && c.y >= 0.0 && c.x <= w && c.y <= h))
}

/// The circle, in image px, that holds a print's whole sheet.
fn reach_px(marker: &MarkerSpec, view: &PlaneView) -> Result<(Point, f64), SynthError> {
    let print = place_print(marker, view)?;
    let centre = marker.centre_px;
    let r = print.paper_corners().iter().map(|&p| view.to_image.apply(p).distance(centre)).fold(0.0, f64::max);
    Ok((centre, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::texture::photo::PhotoPart;

    #[test]
    fn settings_beyond_their_range_are_refused_by_name_before_rendering() {
        let with = |f: fn(&mut SurveyOptions)| {
            let mut o = SurveyOptions::default();
            f(&mut o);
            o.validate().map_err(|e| e.to_string())
        };
        assert!(with(|_| {}).is_ok());
        let err = with(|o| o.blur_px = Span::fixed(1e300)).unwrap_err();
        assert!(err.contains("blur (px) must lie within 0–50, got 1e300"), "{err}");
        assert!(with(|o| o.blur_px = Span::new(0.0, 1e6)).unwrap_err().contains("blur"));
        assert!(with(|o| o.noise = Span::fixed(f64::INFINITY)).unwrap_err().contains("noise"));
        assert!(with(|o| (o.width, o.height) = (20_000, 20_000)).unwrap_err().contains("image pixels"));
        assert!(with(|o| o.supersampling = 0).unwrap_err().contains("supersampling"));
        assert!(with(|o| o.jpeg_quality = Span::fixed(101.0)).unwrap_err().contains("JPEG quality"));
    }

    #[test]
    fn spans_parse() {
        assert_eq!("2:10".parse::<Span>().unwrap(), Span::new(2.0, 10.0));
        assert_eq!("94".parse::<Span>().unwrap(), Span::fixed(94.0));
        assert!("10:2".parse::<Span>().is_err());
        assert!("a:b".parse::<Span>().is_err());
        assert_eq!(Span::new(2.0, 10.0).to_string(), "2:10");
    }

    #[test]
    fn draws_stay_in_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let s = Span::new(2.0, 10.0);
        for _ in 0..100 {
            let v = s.log_uniform(&mut rng);
            assert!((2.0..=10.0).contains(&v));
            let k = Span::new(0.0, 2.0).integer(&mut rng);
            assert!(k <= 2);
        }
    }

    #[test]
    fn choices_parse() {
        assert_eq!("Mixed".parse::<TextureChoice>().unwrap(), TextureChoice::Mixed);
        assert_eq!("asphalt".parse::<TextureChoice>().unwrap(), TextureChoice::Asphalt);
        assert_eq!("jpeg".parse::<ImageFormat>().unwrap(), ImageFormat::Jpeg);
        assert!("tiff".parse::<ImageFormat>().is_err());
    }

    fn small() -> SurveyOptions {
        SurveyOptions { width: 320, height: 240, px_per_mm: Span::new(0.8, 1.2), ..SurveyOptions::default() }
    }

    #[test]
    fn specs_are_reproducible_and_scenes_share_a_surface() {
        let o = small();
        assert_eq!(scene_spec(&o, 1, 2).unwrap(), scene_spec(&o, 1, 2).unwrap());
        let (a, b) = (scene_spec(&o, 1, 0).unwrap(), scene_spec(&o, 1, 1).unwrap());
        assert_eq!((a.texture, a.texture_seed), (b.texture, b.texture_seed));
        assert_ne!(a.seed, b.seed);
        assert_ne!(scene_spec(&o, 0, 0).unwrap().texture_seed, a.texture_seed);
    }

    #[test]
    fn scenes_of_one_structure_share_a_mix_not_a_layout() {
        let o = SurveyOptions { structures: 3, scenes: 7, ..small() };
        let surfaces: Vec<_> = (0..7).map(|s| scene_surface(&o, s)).collect();
        assert_eq!(surfaces[0].mix_seed, surfaces[3].mix_seed);
        assert_eq!(surfaces[0].kind, surfaces[6].kind);
        assert_ne!(surfaces[0].seed, surfaces[3].seed);
        assert_ne!(surfaces[0].mix_seed, surfaces[1].mix_seed);
        let kinds: std::collections::HashSet<_> = surfaces.iter().map(|s| s.kind).collect();
        assert_eq!(kinds.len(), 3, "mixed structures take every family in turn");
        let spec = scene_spec(&o, 3, 1).unwrap();
        assert_eq!((spec.texture, spec.mix_seed), (surfaces[3].kind, surfaces[3].mix_seed));
        assert!(surfaces.iter().all(|s| s.mix_seed.is_some()));
        assert_eq!(scene_surface(&small(), 0).mix_seed, None);

        let revisit = SurveyOptions { seed: o.seed + 1, structure_seed: Some(o.seed), ..o.clone() };
        let again = scene_surface(&revisit, 4);
        assert_eq!((again.kind, again.mix_seed), (surfaces[4].kind, surfaces[4].mix_seed), "the same structure");
        assert_ne!(again.seed, surfaces[4].seed, "at a new location");
    }

    fn with_photos(count: usize) -> SurveyOptions {
        let files = (0..count).map(|i| format!("photo_{i}.png").into()).collect();
        let photos = PhotoTextures { files, px_per_mm: None, part: PhotoPart::Train, split: 0.7 };
        SurveyOptions { photos: Some(photos), scenes: 6, ..small() }
    }

    #[test]
    fn photo_scenes_take_structures_photo_by_photo_and_spots_of_their_own() {
        let o = SurveyOptions { structures: 3, ..with_photos(2) };
        let surfaces: Vec<_> = (0..6).map(|s| scene_surface(&o, s)).collect();
        let photo = |s: usize| surfaces[s].photo.unwrap().photo;
        assert_eq!((0..6).map(photo).collect::<Vec<_>>(), [0, 1, 0, 0, 1, 0], "structure k is photo k mod 2");
        assert!(surfaces.iter().all(|s| s.kind == TextureKind::Photo && s.mix_seed.is_none()));
        assert_ne!(surfaces[0].photo.unwrap().offset, surfaces[3].photo.unwrap().offset, "a new spot");
        let (a, b) = (scene_spec(&o, 4, 0).unwrap(), scene_spec(&o, 4, 1).unwrap());
        assert_eq!((a.texture, a.photo), (TextureKind::Photo, surfaces[4].photo));
        assert_eq!(a.photo, b.photo, "the images of a scene share its spot");

        let drawn = with_photos(3);
        let photos: std::collections::HashSet<_> =
            (0..12).map(|s| scene_surface(&drawn, s).photo.unwrap().photo).collect();
        assert!(photos.len() > 1 && photos.iter().all(|&p| p < 3), "{photos:?}");
    }

    #[test]
    fn without_photos_scenes_stay_procedural() {
        let surface = scene_surface(&small(), 2);
        assert_eq!(surface.photo, None);
        assert_ne!(surface.kind, TextureKind::Photo);
    }

    #[test]
    fn the_default_photo_resolution_is_the_largest_scale_any_image_has() {
        let frontal = SurveyOptions { tilt_deg: Span::fixed(0.0), ..with_photos(1) };
        assert_eq!(default_photo_px_per_mm(&frontal), 1.2);
        let tilted = with_photos(1);
        let resolution = tilted.photo_px_per_mm().unwrap();
        assert!(resolution > 1.2 * 1.1, "tilt raises the near corners' scale: {resolution}");
        for i in 0..20 {
            let spec = scene_spec(&tilted, i % 6, i).unwrap();
            let view = plane_view(&spec).unwrap();
            let (w, h) = (spec.width as f64, spec.height as f64);
            let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
            let largest = corners.iter().map(|&(x, y)| view.px_per_mm_at(Point::new(x, y))).fold(0.0, f64::max);
            assert!(largest <= resolution, "image {i} reaches {largest} px/mm, above {resolution}");
        }
        let given = SurveyOptions {
            photos: Some(PhotoTextures { px_per_mm: Some(7.5), ..tilted.photos.clone().unwrap() }),
            ..tilted.clone()
        };
        assert_eq!(given.photo_px_per_mm(), Some(7.5));
        assert_eq!(tilted.resolved().photos.unwrap().px_per_mm, Some(resolution));
        assert_eq!(small().photo_px_per_mm(), None);
    }

    #[test]
    fn photo_settings_are_checked() {
        let split = |v: f64| SurveyOptions {
            photos: Some(PhotoTextures { split: v, ..with_photos(1).photos.unwrap() }),
            ..small()
        };
        assert!(split(0.7).validate().is_ok());
        assert!(matches!(split(1.0).validate(), Err(SynthError::Invalid(m)) if m.contains("split")));
        assert!(matches!(with_photos(0).validate(), Err(SynthError::Invalid(m)) if m.contains("no file")));
    }

    #[test]
    fn markers_fit_unless_cut() {
        let o = SurveyOptions { markers: 2, decoys: Span::fixed(1.0), width: 640, height: 480, ..small() };
        for i in 0..5 {
            let spec = scene_spec(&o, 0, i).unwrap();
            assert_eq!(spec.markers.len(), 3);
            assert!(spec.markers[2].is_decoy());
        }
        let cut = SurveyOptions { cut_probability: 1.0, ..small() };
        let spec = scene_spec(&cut, 0, 0).unwrap();
        let view = plane_view(&spec).unwrap();
        assert!(crosses_border(&spec.markers[0], &view, 320.0, 240.0).unwrap());
    }

    #[test]
    fn marker_side_in_pixels_sets_the_size() {
        let o = SurveyOptions { marker_side_px: Some(Span::new(16.0, 29.0)), tilt_deg: Span::fixed(0.0), ..small() };
        let spec = scene_spec(&o, 0, 0).unwrap();
        let px = spec.markers[0].side_mm * spec.px_per_mm;
        assert!((16.0..=29.0).contains(&px), "{px}");
    }

    #[test]
    fn a_marker_too_big_for_the_image_is_an_error() {
        let o = SurveyOptions { px_per_mm: Span::fixed(10.0), ..small() };
        assert!(matches!(o.validate(), Err(SynthError::Invalid(_))));
        assert!(matches!(scene_spec(&o, 0, 0), Err(SynthError::Invalid(_))));
        assert!(small().validate().is_ok());
        assert!(SurveyOptions::default().validate().is_ok());
        let unknown = SurveyOptions { dictionary: "9X9_1".into(), ..small() };
        assert!(matches!(unknown.validate(), Err(SynthError::UnknownDictionary(_))));
    }
}
