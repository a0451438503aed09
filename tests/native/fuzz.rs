//! A seeded mutation fuzzer for every reader of outside input: the photo
//! decoder, the model file loader, a checkpoint's state and a run's
//! settings, the labels CSV, the patch manifest and the app's inspection
//! import. Each starts from real files made here (a textured JPEG, PNGs, a
//! model file, the JSON and CSV the program writes), mutates them (bit
//! flips, bytes set to edge values, cuts, insertions, duplicated and spliced
//! runs, length fields set to extremes) and feeds the results to the
//! reader, which must answer `Ok` or `Err` — never panic — within a bound.
//! An input that gives an error message not seen before joins the corpus,
//! so later mutations explore from it (a crude stand-in for coverage).
//!
//! CI runs `FUZZ_EXECS` executions per target (default 20000, seed
//! `FUZZ_SEED`, default 1): under a minute. `scripts/fuzz.sh` runs longer.
//! A crash or hang writes its input to `target/fuzz-failures/` and fails;
//! each such input becomes a regression test next to its reader.

use burn::tensor::Device;
use image::{GrayImage, ImageEncoder, Luma, RgbaImage};
use lise::dataset::{DatasetConfig, LabelRow, Manifest, PatchSizeRule, parse_labels, plan_dataset};
use lise::geometry::Point;
use lise::model::ScaleNetConfig;
use lise::model_file::{self, ModelMeta};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

/// One reader under test: its name, its seed inputs and what it does with
/// bytes (the error's text, or `None` for success).
struct Target {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    run: Reader,
}

/// A reader of bytes: the error's text, or `None` for success.
type Reader = Box<dyn Fn(&[u8]) -> Option<String>>;

/// An input that runs longer than this counts as a hang: the readers
/// answer in milliseconds, and a reader stuck in a loop never does.
const HANG: Duration = Duration::from_secs(20);

fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

#[test]
fn no_reader_panics_or_hangs_on_mutated_input() {
    let execs = env_number("FUZZ_EXECS", 20_000);
    let seed = env_number("FUZZ_SEED", 1);
    // Panics are the finding here, not noise: keep their messages short.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut failures = Vec::new();
    for target in targets() {
        let report = fuzz(&target, execs, seed);
        eprintln!(
            "fuzz {:<14} {} executions, corpus {} (from {} seeds), {} distinct outcomes, slowest {:.0} ms, crashes {}, hangs {}",
            target.name,
            report.execs,
            report.corpus,
            target.seeds.len(),
            report.outcomes,
            report.slowest.as_secs_f64() * 1e3,
            report.crashes.len(),
            report.hangs.len()
        );
        failures.extend(report.crashes.iter().map(|c| format!("{}: crash on {}", target.name, c)));
        failures.extend(report.hangs.iter().map(|h| format!("{}: hang on {}", target.name, h)));
    }
    std::panic::set_hook(hook);
    assert!(failures.is_empty(), "{failures:#?}");
}

struct Report {
    execs: u64,
    corpus: usize,
    outcomes: usize,
    slowest: Duration,
    crashes: Vec<String>,
    hangs: Vec<String>,
}

fn fuzz(target: &Target, execs: u64, seed: u64) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ fnv(target.name));
    let mut corpus = target.seeds.clone();
    let mut outcomes = BTreeSet::new();
    let mut report = Report { execs, corpus: 0, outcomes: 0, slowest: Duration::ZERO, crashes: vec![], hangs: vec![] };
    for seed_input in &target.seeds {
        if let Some(Some(e)) = run_once(target, seed_input, &mut report) {
            outcomes.insert(e);
        }
    }
    for n in 0..execs {
        let parent = &corpus[rng.random_range(0..corpus.len())];
        let other = &corpus[rng.random_range(0..corpus.len())];
        let input = mutate(parent, other, &mut rng);
        if let Some(Some(e)) = run_once(target, &input, &mut report) {
            // The message's start names the fault; numbers after it vary.
            let kind: String = e.chars().take(60).filter(|c| !c.is_ascii_digit()).collect();
            if outcomes.insert(kind) && corpus.len() < 256 {
                corpus.push(input.clone());
            }
        }
        if report.crashes.len() + report.hangs.len() > 0 && n > 0 {
            save_failure(target.name, n, &input);
        }
        if report.crashes.len() + report.hangs.len() >= 3 {
            break;
        }
    }
    report.corpus = corpus.len();
    report.outcomes = outcomes.len();
    report
}

/// Runs the reader once: `None` when it panicked (recorded as a crash).
fn run_once(target: &Target, input: &[u8], report: &mut Report) -> Option<Option<String>> {
    let started = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| (target.run)(input)));
    let took = started.elapsed();
    report.slowest = report.slowest.max(took);
    if took > HANG {
        report.hangs.push(format!("an input of {} bytes ({:.0} s)", input.len(), took.as_secs_f64()));
    }
    match result {
        Ok(outcome) => Some(outcome),
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            report.crashes.push(format!("an input of {} bytes: {message}", input.len()));
            None
        }
    }
}

fn save_failure(target: &str, n: u64, input: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let _ = std::fs::write(dir.join(format!("{target}-{n}.bin")), input);
}

fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100000001b3))
}

/// One to four mutations of `parent` (with `other` to splice from).
fn mutate(parent: &[u8], other: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    const EDGES: [u8; 8] = [0x00, 0x01, 0x7F, 0x80, 0xFE, 0xFF, b'9', b'-'];
    let mut out = parent.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        if out.is_empty() {
            out.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..out.len());
        match rng.random_range(0..8) {
            0 => out[at] ^= 1 << rng.random_range(0..8),
            1 => out[at] = EDGES[rng.random_range(0..EDGES.len())],
            2 => out.truncate(at),
            3 => {
                let end = (at + rng.random_range(1..=64)).min(out.len());
                out.drain(at..end);
            }
            4 => {
                let junk: Vec<u8> = (0..rng.random_range(1..=32)).map(|_| rng.random()).collect();
                out.splice(at..at, junk);
            }
            5 => {
                let end = (at + rng.random_range(1..=256)).min(out.len());
                let run = out[at..end].to_vec();
                out.splice(at..at, run);
            }
            6 if !other.is_empty() => {
                let from = rng.random_range(0..other.len());
                let end = (from + rng.random_range(1..=512)).min(other.len());
                let keep = out.len().min(at + 1);
                out.truncate(keep);
                out.extend_from_slice(&other[from..end]);
            }
            _ => {
                // A length or size field set to an extreme.
                let value: u32 = [0, 1, 0x7FFF_FFFF, 0xFFFF_FFFF, 65535, 1 << 30][rng.random_range(0..6)];
                for (k, b) in value.to_be_bytes().iter().enumerate() {
                    if let Some(slot) = out.get_mut(at + k) {
                        *slot = *b;
                    }
                }
            }
        }
    }
    out
}

fn targets() -> Vec<Target> {
    vec![
        photo_target(),
        model_target(),
        resealed_model_target(),
        checkpoint_target(),
        labels_target(),
        manifest_target(),
        inspection_target(),
    ]
}

fn photo_target() -> Target {
    let textured = GrayImage::from_fn(96, 64, |x, y| Luma([((x * 7) ^ (y * 3) ^ (x * y / 5)) as u8]));
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85).encode_image(&textured).unwrap();
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(textured.as_raw(), 96, 64, image::ExtendedColorType::L8)
        .unwrap();
    let rgba = RgbaImage::from_fn(40, 30, |x, y| image::Rgba([x as u8 * 6, y as u8 * 8, 90, 255]));
    let mut png_rgba = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png_rgba)
        .write_image(rgba.as_raw(), 40, 30, image::ExtendedColorType::Rgba8)
        .unwrap();
    Target {
        name: "photo",
        seeds: vec![jpeg, png, png_rgba],
        run: Box::new(|b| lise::photo::decode_gray(b).err().map(|e| e.to_string())),
    }
}

fn model_target() -> Target {
    let network = ScaleNetConfig::new().with_width(0.25).with_input_px(32).with_head_width(8);
    let net = network.init(&Device::flex()).with_output_bias(4.0);
    let meta = ModelMeta::new(network, 120.0, [2.0, 10.0], "fuzz seed");
    let full = model_file::to_bytes(&net, &meta).unwrap();
    let half = model_file::to_bytes(&net, &ModelMeta { half_precision: true, ..meta }).unwrap();
    Target {
        name: "model file",
        seeds: vec![full, half],
        run: Box::new(|b| model_file::from_bytes(b, "fuzz.lise", &Device::flex()).err().map(|e| e.to_string())),
    }
}

/// The checksum stops nearly every mutation of a model file at the door.
/// Here each mutant is sealed again with its own checksum (as a forger
/// would), so the checks behind it — types, shapes, metadata, the network
/// built from them — meet the damage.
fn resealed_model_target() -> Target {
    let seeds = model_target().seeds;
    Target {
        name: "model resealed",
        seeds,
        run: Box::new(|b| {
            let sealed = match reseal(b) {
                Ok(sealed) => sealed,
                Err(e) => return Some(e),
            };
            model_file::from_bytes(&sealed, "fuzz.lise", &Device::flex()).err().map(|e| e.to_string())
        }),
    }
}

/// `bytes` with the weights checksum of the tensors they hold, or why they
/// are no burnpack file at all (the error text, as the reader's outcome).
fn reseal(bytes: &[u8]) -> Result<Vec<u8>, String> {
    use burn::store::burn_pack::{Reader, Writer};
    let reader = Reader::from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes.to_vec())).map_err(|e| e.to_string())?;
    let mut metadata = reader.metadata().clone();
    let tensors = reader.into_tensors().map_err(|e| e.to_string())?;
    metadata.insert(model_file::CHECKSUM_KEY.into(), model_file::weights_checksum(&tensors)?);
    let mut writer = Writer::new(tensors);
    for (key, value) in &metadata {
        writer = writer.with_metadata(key, value);
    }
    Ok(writer.into_bytes().map_err(|e| e.to_string())?.to_vec())
}

fn checkpoint_target() -> Target {
    let state =
        lise::train::checkpoint::RunState { epochs_done: 3, steps: 120, best: Some((2, 14.5)), ..Default::default() };
    let network = ScaleNetConfig::new().with_width(0.35).with_input_px(64);
    let settings = lise::train::TrainConfig::new("patches/manifest.json".into(), "patches".into(), network);
    Target {
        name: "checkpoint",
        seeds: vec![serde_json::to_vec_pretty(&state).unwrap(), serde_json::to_vec_pretty(&settings).unwrap()],
        run: Box::new(|b| {
            let state = serde_json::from_slice::<lise::train::checkpoint::RunState>(b).err();
            let settings = serde_json::from_slice::<lise::train::TrainConfig>(b).map(|c| c.validate().is_ok());
            state.map(|e| format!("{e} / {settings:?}"))
        }),
    }
}

/// Labelled rows of three scenes, as `lise label` writes them.
fn label_rows() -> Vec<LabelRow> {
    (0..6)
        .map(|i| {
            let (x, y) = (40.0 + i as f64 * 5.0, 50.0);
            let corners =
                [Point::new(x, y), Point::new(x + 80.0, y), Point::new(x + 80.0, y + 80.0), Point::new(x, y + 80.0)];
            LabelRow::labelled(
                &format!("s{}/img_{i}.jpg", i % 3),
                &format!("s{}", i % 3),
                800,
                600,
                2.0 + i as f64,
                corners,
            )
        })
        .collect()
}

fn labels_target() -> Target {
    let mut csv = lise::survey::CSV_HEADER.join(",");
    csv.push('\n');
    for (i, row) in label_rows().iter().enumerate() {
        let c = row.corners.unwrap();
        csv.push_str(&format!(
            "{},{},800,600,{:.6},ARUCO_ORIGINAL,{i},{},{},{},{},{},{},{},{},1.01,0.95,ok,\n",
            row.path,
            row.scene,
            row.px_per_mm.unwrap(),
            c[0].x,
            c[0].y,
            c[1].x,
            c[1].y,
            c[2].x,
            c[2].y,
            c[3].x,
            c[3].y
        ));
    }
    csv.push_str("s0/bad.jpg,s0,0,0,,,,,,,,,,,,,,no_marker,no marker of the searched dictionaries was found\n");
    Target {
        name: "labels CSV",
        seeds: vec![csv.into_bytes()],
        run: Box::new(|b| parse_labels(b, Path::new("labels.csv")).err().map(|e| e.to_string())),
    }
}

fn manifest_target() -> Target {
    let cfg = DatasetConfig {
        patch_size: PatchSizeRule::Fixed { px: 100.0 },
        out_px: 32,
        train_patches_per_bin: 3,
        validation_patches_per_bin: 2,
        test_patches_per_photo: 2,
        ..DatasetConfig::default()
    };
    let manifest = plan_dataset(&label_rows(), &cfg).unwrap();
    Target {
        name: "manifest",
        seeds: vec![serde_json::to_vec(&manifest).unwrap()],
        run: Box::new(|b| Manifest::from_json(b, Path::new("manifest.json")).err().map(|e| e.to_string())),
    }
}

fn inspection_target() -> Target {
    let fixture = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/inspection.json")).unwrap();
    Target {
        name: "inspection",
        seeds: vec![fixture],
        run: Box::new(|b| match std::str::from_utf8(b) {
            Ok(text) => lise::app::inspections::record::Inspection::from_json(text).err(),
            Err(e) => Some(format!("not UTF-8: {e}")),
        }),
    }
}

/// The mutator itself must reach every kind of change, or the fuzzer tests less than it says.
#[test]
fn mutations_change_inputs_in_every_way() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let parent: Vec<u8> = (0..200u8).collect();
    let (mut shorter, mut longer, mut same_length_changed) = (0, 0, 0);
    for _ in 0..500 {
        let child = mutate(&parent, b"other input", &mut rng);
        match child.len().cmp(&parent.len()) {
            std::cmp::Ordering::Less => shorter += 1,
            std::cmp::Ordering::Greater => longer += 1,
            std::cmp::Ordering::Equal if child != parent => same_length_changed += 1,
            _ => {}
        }
    }
    assert!(shorter > 50 && longer > 50 && same_length_changed > 20, "{shorter} {longer} {same_length_changed}");
    let _ = rng.next_u32();
}
