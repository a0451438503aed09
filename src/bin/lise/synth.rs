//! `lise synth`: a synthetic photo survey with exact ground truth.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lise::synth::{ImageFormat, PhotoPart, PhotoTextures, Span, SurveyOptions, TextureChoice, write_survey};
use std::path::PathBuf;

/// Shown after the flags in `lise synth --help`.
const AFTER_HELP: &str = "\
Ranges are written LO:HI (a value drawn per image) or as one value. The same seed and
options always give byte-identical files.

Each image's ground truth sits beside it as <image>.json: px_per_mm, marker corners in
OpenCV order (top-left, top-right, bottom-right, bottom-left of the printed marker, in
pixels with the image spanning [0,W]x[0,H]), decoys, camera settings and the surface-mm
to image-px homography. survey.json at the root records the settings. With tilt the scale
varies over the image: px_per_mm is what a perfect reading of the first real marker gives
(mean side in px / side in mm), or the scale at the image centre when there is no marker.

With --texture-image the surface is a real photo, taken to show it at --texture-px-per-mm
(default: the largest scale any image can have, so photos are only ever reduced); the
truth's \"photo\" says which photo, region and spot. --texture-part train and test use
disjoint parts of every photo (split at --texture-split of its width), e.g. marker photos
to train on and marker-free photos of other parts of the same surfaces to test on.

Examples:
  lise synth out/train --scenes 50 --images-per-scene 10 --seed 1
  lise synth out/tiny --markers 2 --marker-side-px 16:29 --px-per-mm 1:4 --size 1200x800
  lise synth out/bare --markers 0 --decoys 2:4 --marker-side-px 40:160 --texture masonry
  lise synth out/real-train --texture-image a.jpg --texture-image b.jpg --structures 2 --texture-part train
  lise synth out/real-test --texture-image a.jpg --texture-image b.jpg --structures 2 --texture-part test --markers 0";

/// The examples and the valid range of every setting.
fn after_help() -> String {
    let ranges: Vec<String> = lise::synth::RANGES.iter().map(|(name, lo, hi)| format!("{name} {lo}–{hi}")).collect();
    let lines: Vec<String> = ranges.chunks(4).map(|c| format!("  {}", c.join(", "))).collect();
    format!("{AFTER_HELP}\n\nValid ranges, checked before anything is rendered:\n{}", lines.join("\n"))
}

#[derive(clap::Args)]
#[command(after_help = after_help())]
pub struct Args {
    /// Output folder; scenes become sub-folders `scene_000/`, images `img_000.jpg` + `img_000.json`.
    pub out: PathBuf,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of scenes (one surface location each, photographed several times).
    #[arg(long, default_value_t = 4)]
    pub scenes: usize,
    /// Images per scene (same surface, each with its own camera and markers).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub images_per_scene: usize,
    /// Image size in pixels, WIDTHxHEIGHT (e.g. 5184x3456 for 18 MP).
    #[arg(long, default_value = "2592x1728", value_parser = parse_size, value_name = "WxH")]
    pub size: (u32, u32),
    /// Nominal scale, px/mm, drawn log-uniformly (frontal scale at the image centre; the truth records the exact label).
    #[arg(long, default_value = "2:10", value_name = "LO:HI")]
    pub px_per_mm: Span,
    /// Surface family: concrete, asphalt, masonry, or mixed (a family drawn per scene).
    #[arg(long, default_value = "mixed", value_name = "FAMILY")]
    pub texture: TextureChoice,
    /// Structures the scenes belong to, in turn: the scenes of one structure share its mix (grading, palette, brick size)
    /// and differ in layout, as locations on one bridge do; with `mixed` the structures take the families in turn.
    /// 0: every scene has a mix of its own.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub structures: usize,
    /// Seed of the structures' mixes (default: --seed): another --seed with the same structure seed photographs the
    /// same structures at new locations, e.g. photos to test a model on.
    #[arg(long, value_name = "SEED")]
    pub structure_seed: Option<u64>,
    /// A real photo of a surface (JPEG or PNG, at least 256 px a side) as the texture instead of --texture; repeat
    /// for several. Each scene shows one (with --structures, structure k shows photo k in turn), at a spot and
    /// quarter turn of its own, tiled by mirrored repeats where the camera sees more than the photo holds.
    #[arg(long = "texture-image", value_name = "FILE", conflicts_with = "texture")]
    pub texture_images: Vec<PathBuf>,
    /// The texture photos' resolution, px/mm (default: the largest local scale any image of the survey can have,
    /// so that photos are only ever reduced).
    #[arg(long, value_name = "R", requires = "texture_images")]
    pub texture_px_per_mm: Option<f64>,
    /// Which part of each texture photo to show: train (the first --texture-split of its width), test (the rest,
    /// never seen by a train survey) or all.
    #[arg(long, default_value = "all", value_name = "PART")]
    pub texture_part: PhotoPart,
    /// Fraction of each texture photo's width that is its training part.
    #[arg(long, default_value_t = 0.7, value_name = "F")]
    pub texture_split: f64,
    /// Real markers per image (0 for none; several get distinct ids).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub markers: usize,
    /// Decoys per image: marker-like squares whose bits are no code of the dictionary (marked "decoy": true).
    #[arg(long, default_value = "0", value_name = "LO:HI")]
    pub decoys: Span,
    /// Chance (0–1) that the first marker is placed across the image border, cut by it.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub cut_probability: f64,
    /// Marker dictionary, by its OpenCV name with or without DICT_ (e.g. ARUCO_ORIGINAL, 4X4_50, APRILTAG_36h11).
    #[arg(long, default_value = "ARUCO_ORIGINAL", value_name = "NAME")]
    pub dictionary: String,
    /// Marker ids to draw from (default: the whole dictionary).
    #[arg(long, value_name = "LO:HI")]
    pub ids: Option<Span>,
    /// Printed marker side (outer black square), mm.
    #[arg(long, default_value = "94", value_name = "LO:HI")]
    pub marker_mm: Span,
    /// Marker side in image pixels instead of mm (e.g. 16:29 for tiny markers); the side in mm then follows from the local scale.
    #[arg(long, value_name = "LO:HI", conflicts_with = "marker_mm")]
    pub marker_side_px: Option<Span>,
    /// Out-of-plane tilt of the surface, degrees (about an in-plane axis of random direction).
    #[arg(long, default_value = "0:25", value_name = "LO:HI")]
    pub tilt_deg: Span,
    /// In-plane camera rotation, degrees.
    #[arg(long, default_value = "0:360", value_name = "LO:HI")]
    pub rotation_deg: Span,
    /// Focal length as a multiple of the image width (1 ≈ a 36 mm lens on a full-frame 3:2 camera).
    #[arg(long, default_value_t = 1.0, value_name = "F")]
    pub focal_factor: f64,
    /// Defocus blur, Gaussian sigma in pixels.
    #[arg(long, default_value = "0:1.5", value_name = "LO:HI")]
    pub blur_px: Span,
    /// Sensor noise, Gaussian sigma in 8-bit levels.
    #[arg(long, default_value = "0:4", value_name = "LO:HI")]
    pub noise: Span,
    /// Tone-curve exponent (output = input^gamma).
    #[arg(long, default_value = "0.85:1.2", value_name = "LO:HI")]
    pub gamma: Span,
    /// Exposure factor.
    #[arg(long, default_value = "0.85:1.15", value_name = "LO:HI")]
    pub brightness: Span,
    /// Vignetting: relative light loss at the image corners.
    #[arg(long, default_value = "0:0.3", value_name = "LO:HI")]
    pub vignetting: Span,
    /// Linear lighting gradient: relative change from the centre to the edge, in a random direction.
    #[arg(long, default_value = "0:0.25", value_name = "LO:HI")]
    pub gradient: Span,
    /// Image format: jpg or png.
    #[arg(long, default_value = "jpg", value_name = "FORMAT")]
    pub format: ImageFormat,
    /// JPEG quality, 1–100.
    #[arg(long, default_value = "80:95", value_name = "LO:HI")]
    pub jpeg_quality: Span,
    /// Subsamples per axis for pixels touching a marker (antialiasing of the print).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub supersampling: u32,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X', '×']).ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT"))?;
    let parse = |t: &str| t.trim().parse::<u32>().map_err(|_| format!("`{t}` is not a whole number of pixels"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 {
        return Err("image size must not be zero".into());
    }
    Ok((w, h))
}

impl Args {
    /// The texture photos, when any are given.
    fn photo_textures(&self) -> Option<PhotoTextures> {
        (!self.texture_images.is_empty()).then(|| PhotoTextures {
            files: self.texture_images.clone(),
            px_per_mm: self.texture_px_per_mm,
            part: self.texture_part,
            split: self.texture_split,
        })
    }

    fn options(&self) -> SurveyOptions {
        SurveyOptions {
            seed: self.seed,
            scenes: self.scenes,
            images_per_scene: self.images_per_scene,
            width: self.size.0,
            height: self.size.1,
            px_per_mm: self.px_per_mm,
            texture: self.texture,
            structures: self.structures,
            structure_seed: self.structure_seed,
            photos: self.photo_textures(),
            markers: self.markers,
            decoys: self.decoys,
            cut_probability: self.cut_probability,
            dictionary: self.dictionary.clone(),
            ids: self.ids,
            marker_mm: self.marker_mm,
            marker_side_px: self.marker_side_px,
            tilt_deg: self.tilt_deg,
            rotation_deg: self.rotation_deg,
            focal_factor: self.focal_factor,
            blur_px: self.blur_px,
            noise: self.noise,
            gamma: self.gamma,
            brightness: self.brightness,
            vignetting: self.vignetting,
            gradient: self.gradient,
            format: self.format,
            jpeg_quality: self.jpeg_quality,
            supersampling: self.supersampling,
        }
    }
}

pub fn run(args: Args) -> Result<()> {
    let options = args.options();
    options.validate().context("invalid options")?;
    let total = options.scenes * options.images_per_scene;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let bar = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} images  {elapsed} (eta {eta})  {msg}")
            .expect("valid template"),
    );
    let written = write_survey(&options, &args.out, |w| {
        bar.set_message(format!("{} ({:.2} px/mm)", w.image.display(), w.px_per_mm));
        bar.inc(1);
    })
    .with_context(|| format!("synthetic survey in {}", args.out.display()))?;
    bar.finish_and_clear();
    println!(
        "{} images in {} scenes written to {} (survey.json lists the settings)",
        written.len(),
        options.scenes,
        args.out.display()
    );
    if let (Some(photos), Some(px_per_mm)) = (&options.photos, options.photo_px_per_mm()) {
        println!("texture photos taken at {px_per_mm} px/mm, {} part", photos.part);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("5184x3456").unwrap(), (5184, 3456));
        assert!(parse_size("5184").is_err());
        assert!(parse_size("0x10").is_err());
    }

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(flags: &[&str]) -> Result<Args, clap::Error> {
        use clap::Parser;
        Cli::try_parse_from(["synth", "out"].iter().chain(flags)).map(|c| c.args)
    }

    #[test]
    fn texture_photo_flags_make_the_photo_options() {
        let args = parse(&["--texture-image", "a.jpg", "--texture-image", "b.png", "--texture-part", "test"]).unwrap();
        let photos = args.options().photos.unwrap();
        assert_eq!(photos.files, [PathBuf::from("a.jpg"), PathBuf::from("b.png")]);
        assert_eq!((photos.part, photos.split, photos.px_per_mm), (PhotoPart::Test, 0.7, None));
        assert!(parse(&[]).unwrap().options().photos.is_none());
        assert!(parse(&["--texture-image", "a.jpg", "--texture", "masonry"]).is_err(), "one texture or the other");
        assert!(parse(&["--texture-px-per-mm", "12"]).is_err(), "a resolution needs photos");
    }
}
