//! `lise calibrate`: sets a model file's output scale from its dataset's
//! validation patches (see `ModelMeta::output_scale`), or from a
//! structure's marker photos as the app does (`lise::site`), then estimates
//! each of those photos as `lise estimate` would and keeps how far those
//! estimates were from the truth (`ModelMeta::reliability`), which every
//! later estimate's interval is scaled by.

use super::estimate::{EstimateFlags, estimate_photo};
use crate::ranges::within;
use anyhow::{Context, Result, bail};
use lise::dataset::cut::photo_path;
use lise::dataset::{Manifest, Split};
use lise::estimate::Reliability;
use lise::estimate::confidence::{COVERAGE, Outcome};
use lise::marker::DetectorConfig;
use lise::model::{Backend, NetPredictor};
use lise::model_file::{self, calibration_factor};
use lise::site::{Correction, ExampleSpec, PhotoExamples, cut_examples};
use lise::survey::{SurveyPhoto, list_survey};
use lise::train::{PatchSet, predict};
use lise::tune::{Head, TuneSpec, tuned_model_bytes};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// The model file, rewritten in place with its new output scale.
    #[arg(long)]
    pub model: PathBuf,
    /// The dataset folder written by `lise patches`; its validation split is used (with --with-training-photos
    /// its training split too; never the test split).
    #[arg(long, default_value = "patches", conflicts_with = "photos")]
    pub patches: PathBuf,
    /// Folder the manifest's relative photo paths start from (default: the current folder).
    #[arg(long, value_name = "DIR", conflicts_with = "photos")]
    pub photos_from: Option<PathBuf>,
    /// Calibrate on the dataset's training photos too (their patches and the photos), not only its validation
    /// ones: for a dataset of a few photos, whose one or two validation photos would set the model's scale by
    /// their own chance error (`lise train --labels` does this below 8 validation photos).
    #[arg(long, conflicts_with = "photos")]
    pub with_training_photos: bool,
    /// Calibrate on a structure's marker photos instead of a dataset: the photos in this folder (directly inside
    /// or in scene folders) are labelled by their markers and cut into examples at the model's patch size, as the
    /// app cuts them; the correction is written only if it reads each photo, left out in turn, better.
    #[arg(long, value_name = "DIR", requires = "marker_mm")]
    pub photos: Option<PathBuf>,
    /// With --photos: printed side of the marker's black square, in millimetres (1–10000).
    #[arg(long, value_name = "MM", value_parser = within(1.0, 10_000.0), requires = "photos")]
    pub marker_mm: Option<f64>,
    /// With --photos: dictionary of the marker (default: search the common ones).
    #[arg(long = "dictionary", short = 'd', value_name = "D", requires = "photos")]
    pub dictionaries: Vec<String>,
    /// With --photos: examples (patches) cut from each photo (1–1000), as the app cuts them.
    #[arg(long, default_value_t = ExampleSpec::DEFAULT_COUNT, value_name = "N", value_parser = within(1usize, 1000))]
    pub examples: usize,
    /// With --photos: write the correction (or tuning) even where it did not beat the model on the photos left
    /// out in turn.
    #[arg(long, requires = "photos")]
    pub force: bool,
    /// With --photos: tune the model's last layer on the examples instead of correcting its output, as the app's
    /// "tune the model" does (`lise::tune`); checked and written as the correction is.
    #[arg(long, requires = "photos")]
    pub tune: bool,
    /// With --tune: views of each example (the example, then augmented copies; 1–16).
    #[arg(long, default_value_t = TuneSpec::default().views, value_name = "N", value_parser = within(1usize, 16), requires = "tune")]
    pub views: usize,
    /// With --tune: full-batch Adam steps per fit (1–10000).
    #[arg(long, default_value_t = TuneSpec::default().steps, value_name = "N", value_parser = within(1usize, 10_000), requires = "tune")]
    pub steps: usize,
    /// With --tune: the learning rate.
    #[arg(long, default_value_t = TuneSpec::default().learning_rate, value_name = "RATE", value_parser = within(1e-6, 1.0), requires = "tune")]
    pub learning_rate: f64,
    /// With --tune: the pull toward the starting weights (MAPE % per unit of squared change; 0: none).
    #[arg(long, default_value_t = TuneSpec::default().anchor, value_name = "W", value_parser = within(0.0, 1e9), requires = "tune")]
    pub anchor: f64,
    /// Patches per validation photo, as `lise estimate --patches` will take (1–1000).
    #[arg(long, default_value_t = 50, value_name = "N", value_parser = within(1usize, 1000))]
    pub photo_patches: usize,
    /// How the validation photos are estimated: as `lise estimate` will be.
    #[command(flatten)]
    pub estimate: EstimateFlags,
    /// Backend: cpu, or wgpu / vulkan / cuda in builds with that feature.
    #[arg(long, default_value = "cpu")]
    pub backend: Backend,
}

pub fn run(args: Args) -> Result<()> {
    let device = args.backend.device().map_err(anyhow::Error::msg)?;
    let Some(photos) = args.photos.clone() else {
        let how = Calibration {
            photos_from: args.photos_from,
            photo_patches: args.photo_patches,
            estimate: args.estimate,
            with_training_photos: args.with_training_photos,
        };
        return calibrate(&args.model, &args.patches, &how, device);
    };
    calibrate_on_photos(&photos, args, device)
}

/// The quick correction of a structure: the model's output scale from the
/// examples of its marker photos (`lise::site`, as the app fits it),
/// written only when it beats the model on each photo left out in turn,
/// and the interval refitted on those photos' estimates.
fn calibrate_on_photos(dir: &Path, args: Args, device: burn::tensor::Device) -> Result<()> {
    let name = args.model.display().to_string();
    let bytes = lise::fsutil::read_file(&args.model, lise::fsutil::MAX_MODEL_FILE_BYTES)
        .with_context(|| format!("cannot read {name}"))?;
    let loaded = model_file::from_bytes(&bytes, &name, &device)?;
    let marker_mm = args.marker_mm.context("--photos needs --marker-mm")?;
    let detector = super::detect::detector_config(&args.dictionaries, 16.0, true)?;
    let spec = ExampleSpec {
        patch_px: loaded.meta.patch_px,
        input_px: loaded.meta.network.input_px as u32,
        count: args.examples,
        seed: ExampleSpec::DEFAULT_SEED,
    };
    let photos = structure_photos(dir)?;
    let cut: Vec<Result<(PathBuf, PhotoExamples), String>> =
        photos.par_iter().map(|p| examples_of_photo(&p.path, marker_mm, &detector, &spec)).collect();
    let mut examples = Vec::new();
    for result in cut {
        match result {
            Ok(e) => examples.push(e),
            Err(why) => eprintln!("lise: {why}"),
        }
    }
    if examples.is_empty() {
        bail!(
            "none of the {} photos in {} shows a {marker_mm} mm marker that could be read (each is named above): \
             there is nothing to calibrate on",
            photos.len(),
            dir.display()
        );
    }
    println!("{} of {} photos in {} labelled by their markers", examples.len(), photos.len(), dir.display());
    if args.tune {
        return tune_on_photos(&bytes, &loaded, &examples, marker_mm, dir, args, device);
    }
    let mut predictor = NetPredictor::new(&loaded.net, spec.input_px, device.clone());
    let readings = examples
        .iter()
        .map(|(_, e)| e.read_by(&mut predictor, marker_mm))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("{name} could not read the examples: {}", e.0))?;
    let correction =
        Correction::fit(&readings).with_context(|| format!("{name} cannot be calibrated on {}", dir.display()))?;
    println!("{}", correction.summary());
    if !correction.is_used() && !args.force {
        println!("{name} is left as it was (--force writes the correction anyway)");
        return Ok(());
    }
    let mut meta = loaded.meta;
    let was = meta.output_scale;
    meta.output_scale = was * correction.factor;
    let net = loaded.net.with_output_scale(meta.output_scale);
    let how = Calibration { photo_patches: args.photo_patches, estimate: args.estimate, ..Default::default() };
    let truths: Vec<(PathBuf, f64)> = examples.iter().map(|(path, e)| (path.clone(), e.marker_px_per_mm)).collect();
    meta.reliability = fit_reliability(&how, &truths, &net, &meta, device)?;
    let rewritten = model_file::replace_meta(&bytes, &name, &meta)?;
    lise::fsutil::write_atomically(&args.model, &rewritten).with_context(|| format!("cannot write {name}"))?;
    println!("{name}: output scale {was:.4} → {:.4}", meta.output_scale);
    Ok(())
}

/// The model's last layer tuned on the examples (`lise::tune`, as the
/// app tunes it), written only when it beats the model on each photo left
/// out in turn, and the interval refitted on those photos' estimates.
fn tune_on_photos(
    bytes: &[u8],
    loaded: &model_file::LoadedModel,
    examples: &[(PathBuf, PhotoExamples)],
    marker_mm: f64,
    dir: &Path,
    args: Args,
    device: burn::tensor::Device,
) -> Result<()> {
    let name = args.model.display().to_string();
    let spec = TuneSpec {
        views: args.views,
        steps: args.steps,
        learning_rate: args.learning_rate,
        anchor: args.anchor,
        ..TuneSpec::default()
    };
    let head = Head::of_model(bytes, &name, &device)?;
    let started = std::time::Instant::now();
    let features = examples
        .iter()
        .map(|(_, e)| head.features(&loaded.net, e, marker_mm, &spec, &device))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("{name} could not read the examples: {}", e.0))?;
    let features_s = started.elapsed().as_secs_f64();
    let tuning = head
        .tune(&features, &spec, &device, &mut |_, _| true)
        .with_context(|| format!("{name} cannot be tuned on {}", dir.display()))?;
    println!(
        "features of {} examples in {} views: {features_s:.1} s; fits: {:.1} s",
        tuning.summary.examples,
        spec.views,
        started.elapsed().as_secs_f64() - features_s
    );
    println!("{}", tuning.summary.sentence());
    if !tuning.summary.is_used() && !args.force {
        println!("{name} is left as it was (--force writes the tuning anyway)");
        return Ok(());
    }
    let tuned = tuned_model_bytes(bytes, &name, &tuning, &dir.display().to_string())?;
    let tuned_model = model_file::from_bytes(&tuned, &name, &device)?;
    let how = Calibration { photo_patches: args.photo_patches, estimate: args.estimate, ..Default::default() };
    let truths: Vec<(PathBuf, f64)> = examples.iter().map(|(path, e)| (path.clone(), e.marker_px_per_mm)).collect();
    let mut meta = tuned_model.meta;
    meta.reliability = fit_reliability(&how, &truths, &tuned_model.net, &meta, device)?;
    let rewritten = model_file::replace_meta(&tuned, &name, &meta)?;
    lise::fsutil::write_atomically(&args.model, &rewritten).with_context(|| format!("cannot write {name}"))?;
    println!("{name}: last layer tuned");
    Ok(())
}

/// A marker photo's examples, named by its file name as the app names a
/// photo, or why it has none.
fn examples_of_photo(
    path: &Path,
    marker_mm: f64,
    detector: &DetectorConfig,
    spec: &ExampleSpec,
) -> Result<(PathBuf, PhotoExamples), String> {
    let left_out = |why: String| format!("{} left out: {why}", path.display());
    let bytes =
        lise::fsutil::read_file(path, lise::fsutil::MAX_PHOTO_FILE_BYTES).map_err(|e| left_out(e.to_string()))?;
    let gray = lise::photo::decode_gray(&bytes).map_err(|e| left_out(format!("unreadable ({e})")))?;
    let found = lise::marker::detect(&gray, detector);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let examples = cut_examples(&name, &gray, &found, marker_mm, spec).map_err(|e| left_out(e.to_string()))?;
    Ok((path.to_owned(), examples))
}

/// The metadata of the model file at `model`, read and checked.
pub fn read_model_meta(model: &Path) -> Result<model_file::ModelMeta> {
    let bytes = lise::fsutil::read_file(model, lise::fsutil::MAX_MODEL_FILE_BYTES)
        .with_context(|| format!("cannot read {}", model.display()))?;
    Ok(lise::model_file::read_meta(&bytes, &model.display().to_string())?)
}

/// The photos in `dir`: those in scene folders, as `lise label` lists them,
/// and those directly inside, each a scene of its own.
fn structure_photos(dir: &Path) -> Result<Vec<SurveyPhoto>> {
    let survey = list_survey(dir).with_context(|| format!("cannot read the photo folder {}", dir.display()))?;
    super::detect::refuse_names(
        &survey.not_utf8,
        "photo or scene names",
        "the patch manifest stores paths as UTF-8 text",
    )?;
    super::label::say_left_out(&survey);
    let mut photos = survey.photos;
    photos.extend(survey.outside_scenes.into_iter().map(|path| {
        let scene = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        SurveyPhoto { path, scene }
    }));
    if photos.is_empty() {
        bail!("no photos (jpg, jpeg, png) in {} or its scene folders", dir.display());
    }
    Ok(photos)
}

/// Which photos a model is calibrated on, and how they are estimated.
pub struct Calibration {
    pub photos_from: Option<PathBuf>,
    pub photo_patches: usize,
    pub estimate: EstimateFlags,
    /// The training split's patches and photos as well as the validation split's.
    pub with_training_photos: bool,
}

impl Default for Calibration {
    /// As `lise calibrate` does by default.
    fn default() -> Self {
        Calibration {
            photos_from: None,
            photo_patches: 50,
            estimate: EstimateFlags::default(),
            with_training_photos: false,
        }
    }
}

impl Calibration {
    fn splits(&self) -> &'static [Split] {
        if self.with_training_photos { &[Split::Train, Split::Validation] } else { &[Split::Validation] }
    }

    fn photos_named(&self) -> &'static str {
        if self.with_training_photos { "training and validation" } else { "validation" }
    }
}

/// Rewrites `model` with the output scale its validation patches in
/// `patches` ask for (with the training ones too, if `how` says so), and the
/// reliability of its estimates of their photos.
pub fn calibrate(model: &Path, patches: &Path, how: &Calibration, device: burn::tensor::Device) -> Result<()> {
    let name = model.display().to_string();
    let bytes = lise::fsutil::read_file(model, lise::fsutil::MAX_MODEL_FILE_BYTES)
        .with_context(|| format!("cannot read {name}"))?;
    let loaded = model_file::from_bytes(&bytes, &name, &device)?;
    let manifest = Manifest::read(&patches.join("manifest.json"))?;
    if manifest.out_px as usize != loaded.meta.network.input_px {
        bail!(
            "{name} reads {} px inputs but the patches in {} are {} px",
            loaded.meta.network.input_px,
            patches.display(),
            manifest.out_px
        );
    }
    let net = loaded.net.with_output_scale(1.0);
    let (mut raw, mut labels) = (Vec::new(), Vec::new());
    for &split in how.splits() {
        let set = PatchSet::load(&manifest, patches, split)?;
        raw.extend(predict(&net, &set, &device));
        labels.extend(set.labels.iter().map(|&l| f64::from(l)));
    }
    if raw.is_empty() {
        bail!("{} has no {} patches to calibrate on", patches.display(), how.photos_named());
    }
    let factor = calibration_factor(&raw, &labels)
        .with_context(|| format!("no usable prediction of the {} patches", how.photos_named()))?;
    if !(0.5..=2.0).contains(&factor) {
        let (way, times) = if factor > 1.0 { ("low", factor) } else { ("high", 1.0 / factor) };
        bail!(
            "{name} reads the {} patches of {} {times:.3}× too {way} (the median of label / prediction): \
             a calibration corrects up to 2×, so this model has not learnt these photos' scales; train it on them",
            how.photos_named(),
            patches.display()
        );
    }
    let mut meta = loaded.meta;
    let was = meta.output_scale;
    meta.output_scale = factor;
    let net = net.with_output_scale(factor);
    let truths: Vec<(PathBuf, f64)> = manifest
        .photos
        .iter()
        .filter(|p| how.splits().contains(&p.split))
        .map(|p| (photo_path(how.photos_from.as_deref(), &p.path), p.px_per_mm))
        .collect();
    meta.reliability = fit_reliability(how, &truths, &net, &meta, device.clone())?;
    let rewritten = model_file::replace_meta(&bytes, &name, &meta)?;
    lise::fsutil::write_atomically(model, &rewritten).with_context(|| format!("cannot write {name}"))?;
    println!(
        "{name}: output scale {was:.4} → {factor:.4}; on {} {} patches the bias is {:+.2} % → {:+.2} %, MAPE {:.2} % → {:.2} %",
        raw.len(),
        how.photos_named(),
        bias(&raw, &labels, 1.0),
        bias(&raw, &labels, factor),
        mape(&raw, &labels, 1.0),
        mape(&raw, &labels, factor)
    );
    Ok(())
}

/// The reliability of `net`'s photo estimates on `photos`, each against
/// its marker's scale; `None` (said on stderr) when too few photos could
/// be estimated.
fn fit_reliability(
    how: &Calibration,
    photos: &[(PathBuf, f64)],
    net: &lise::model::ScaleNet,
    meta: &model_file::ModelMeta,
    device: burn::tensor::Device,
) -> Result<Option<Reliability>> {
    let options = how.estimate.options(how.photo_patches, meta);
    let mut predictor = NetPredictor::new(net, meta.network.input_px as u32, device);
    let detector = DetectorConfig::default();
    let mut outcomes = Vec::new();
    for (path, truth) in photos {
        match estimate_photo(path, &[], &options, &detector, true, &mut predictor) {
            Ok((e, _)) => outcomes.push(Outcome::of(&e, *truth)),
            Err(e) => eprintln!("lise: {} (left out of the interval's calibration)", crate::report::once(e.as_ref())),
        }
    }
    let Some(reliability) = Reliability::fit(&outcomes, COVERAGE) else {
        eprintln!(
            "lise: only {} {} photos could be estimated, too few to calibrate the interval; estimates will \
             say so",
            outcomes.len(),
            how.photos_named()
        );
        return Ok(None);
    };
    let errors: Vec<f64> = outcomes.iter().map(|o| 100.0 * (o.estimate / o.truth - 1.0).abs()).collect();
    println!(
        "interval: fitted on {} {} photos ({} patches each, mean error {:.2} %): the truth lies within \
         ×exp({:+.2}…{:+.2} · s/√n) of an estimate {:.0} % of the time",
        reliability.photos,
        how.photos_named(),
        options.patches,
        errors.iter().sum::<f64>() / errors.len().max(1) as f64,
        reliability.lower,
        reliability.upper,
        100.0 * reliability.coverage
    );
    Ok(Some(reliability))
}

fn bias(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l) / l).sum::<f64>() / n
}

fn mape(predicted: &[f64], labels: &[f64], factor: f64) -> f64 {
    let n = predicted.len().max(1) as f64;
    predicted.iter().zip(labels).map(|(p, l)| 100.0 * (p * factor - l).abs() / l).sum::<f64>() / n
}
