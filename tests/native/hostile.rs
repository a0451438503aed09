//! Hostile and broken inputs to the command line, each refused by name and
//! reason without hanging, and within a memory ceiling measured on the
//! process itself (its peak resident size, as Linux counts it).
//!
//! The ceiling for a photo is what `photo.rs` states: the file's bytes, the
//! decoded image (at most 320 MB) and twice its gray plane, plus 64 MB for
//! the program;
//! an input refused before decoding stays under 100 MB.

use image::{GrayImage, ImageEncoder, Luma};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DEMO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/static/models/demo.lise");
const PHOTO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/estimate/photo.png");
/// What a refusal before any decoding may take, in MB.
const REFUSAL_MB: f64 = 100.0;

struct Outcome {
    success: bool,
    stderr: String,
    peak_mb: f64,
}

/// Runs `lise` with `args`, failing the test if it has not ended after 120 s
/// (a FIFO read like a file would block forever). The peak is what the
/// process reports of itself (`LISE_REPORT_PEAK_MEMORY`).
fn run(dir: &Path, args: &[&str]) -> Outcome {
    let log = dir.join("stderr.txt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lise"))
        .args(args)
        .env("LISE_REPORT_PEAK_MEMORY", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("lise {args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = std::fs::read_to_string(&log).unwrap();
    let peak_kb: f64 = stderr
        .lines()
        .find_map(|l| l.strip_prefix("lise: peak memory "))
        .and_then(|l| l.trim_end_matches(" kB").parse().ok())
        .unwrap_or_else(|| panic!("lise {args:?} reported no peak memory: {stderr}"));
    Outcome { success: status.success(), stderr, peak_mb: peak_kb / 1e3 }
}

/// Expects a refusal naming `reason`, under `max_mb`.
fn refused(dir: &Path, args: &[&str], reason: &str, max_mb: f64) {
    let o = run(dir, args);
    assert!(!o.success, "lise {args:?} succeeded");
    assert!(o.stderr.contains(reason), "lise {args:?} does not say {reason:?}: {}", o.stderr);
    assert!(o.peak_mb <= max_mb, "lise {args:?} peaked at {:.0} MB (ceiling {max_mb} MB)", o.peak_mb);
    eprintln!("refused in {:>4.0} MB: {}", o.peak_mb, args.join(" "));
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn textured_jpeg(width: u32, height: u32) -> Vec<u8> {
    let img = GrayImage::from_fn(width, height, |x, y| Luma([((x * 7) ^ (y * 3) ^ (x * y / 5)) as u8]));
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90).encode_image(&img).unwrap();
    out
}

/// A PNG whose header, checksum mended, claims `width` × `height` of 16-bit RGBA.
fn deep_png_header(width: u32, height: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&[0; 8], 1, 1, image::ExtendedColorType::Rgba16)
        .unwrap();
    bytes[16..20].copy_from_slice(&width.to_be_bytes());
    bytes[20..24].copy_from_slice(&height.to_be_bytes());
    let crc = crc32fast::hash(&bytes[12..29]);
    bytes[29..33].copy_from_slice(&crc.to_be_bytes());
    bytes
}

/// An 8-bit RGBA PNG of one colour, `width` × `height`.
fn flat_rgba_png(path: &Path, width: u32, height: u32) {
    let raw: Vec<u8> = [128u8, 120, 110, 255].repeat((width * height) as usize);
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    image::codecs::png::PngEncoder::new_with_quality(
        file,
        image::codecs::png::CompressionType::Default,
        image::codecs::png::FilterType::NoFilter,
    )
    .write_image(&raw, width, height, image::ExtendedColorType::Rgba8)
    .unwrap();
}

#[test]
fn files_that_are_no_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fifo = d.join("photo.jpg");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let fifo = fifo.to_str().unwrap();
    refused(d, &["detect", fifo], "a FIFO (named pipe), not a regular file", REFUSAL_MB);
    refused(d, &["estimate", "--model", DEMO, fifo], "a FIFO (named pipe), not a regular file", REFUSAL_MB);
    refused(d, &["estimate", "--model", fifo, PHOTO], "a FIFO (named pipe), not a regular file", REFUSAL_MB);
    refused(d, &["detect", "/dev/zero"], "a device, not a regular file", REFUSAL_MB);
    refused(d, &["estimate", "--model", "/dev/zero", PHOTO], "a device, not a regular file", REFUSAL_MB);
    refused(d, &["detect", d.to_str().unwrap()], "a directory, not a regular file", REFUSAL_MB);
}

#[test]
fn oversized_and_padded_model_files_are_refused_before_they_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sparse = d.join("sparse.lise");
    std::fs::File::create(&sparse).unwrap().set_len(4 << 30).unwrap();
    refused(d, &["estimate", "--model", sparse.to_str().unwrap(), PHOTO], "more than the 134 MB", REFUSAL_MB);
    let mut padded = std::fs::read(DEMO).unwrap();
    padded.extend(std::iter::repeat_n(0u8, 4 << 20));
    let padded = write(d, "padded.lise", &padded);
    refused(
        d,
        &["estimate", "--model", padded.to_str().unwrap(), PHOTO],
        "bytes long where its header declares",
        REFUSAL_MB,
    );
    let mut flipped = std::fs::read(DEMO).unwrap();
    let at = flipped.len() - 100_000;
    flipped[at..at + 64].iter_mut().for_each(|b| *b ^= 0xA5);
    let flipped = write(d, "flipped.lise", &flipped);
    refused(d, &["estimate", "--model", flipped.to_str().unwrap(), PHOTO], "do not match their checksum", REFUSAL_MB);
}

#[test]
fn photos_that_lie_about_their_content_are_refused_within_the_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let whole = textured_jpeg(800, 600);
    let mut cut = whole[..whole.len() / 2].to_vec();
    cut.extend_from_slice(&[0xFF, 0xD9]);
    let cut = write(d, "cut.jpg", &cut);
    refused(d, &["detect", cut.to_str().unwrap()], "cut short", REFUSAL_MB);
    let mut promising = whole.clone();
    let sof = promising.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
    promising[sof + 5..sof + 9].copy_from_slice(&[0x1F, 0x40, 0x1F, 0x40]);
    let promising = write(d, "promising.jpg", &promising);
    // 8000 × 8000 declared: the decoder's plane is allocated, then refused.
    refused(d, &["detect", promising.to_str().unwrap()], "cut short", 64.0 + 3.0 * 64.0);
    let deep = write(d, "deep.png", &deep_png_header(8900, 8900));
    refused(d, &["detect", deep.to_str().unwrap()], "634 MB (Rgba16), more than the 320 MB allowed", REFUSAL_MB);
    let mut iccp = deep_png_header(64, 64);
    let mut chunk = (1u32 << 30).to_be_bytes().to_vec();
    chunk.extend_from_slice(b"iCCP");
    iccp.splice(33..33, chunk);
    let iccp = write(d, "iccp.png", &iccp);
    refused(d, &["detect", iccp.to_str().unwrap()], "its iCCP chunk holds 1.1 GB", REFUSAL_MB);
}

#[test]
fn the_largest_kind_of_photo_accepted_stays_within_the_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let (width, height) = (8000u32, 5000u32); // 40 MP of 8-bit RGBA: 160 MB decoded
    let path = dir.path().join("large.png");
    flat_rgba_png(&path, width, height);
    let o = run(dir.path(), &["detect", path.to_str().unwrap()]);
    assert!(o.success, "{}", o.stderr);
    let pixels_mb = f64::from(width) * f64::from(height) / 1e6;
    let file_mb = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
    let ceiling = file_mb + 4.0 * pixels_mb + 2.0 * pixels_mb + 64.0;
    eprintln!("40 MP RGBA PNG decoded and searched in {:.0} MB (ceiling {ceiling:.0} MB)", o.peak_mb);
    assert!(o.peak_mb <= ceiling, "peak {:.0} MB over the ceiling {ceiling:.0} MB", o.peak_mb);
}

#[test]
fn numbers_beyond_their_range_are_refused_when_parsed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    let out = out.to_str().unwrap();
    refused(d, &["label", out, "--marker-mm", "1e308"], "1e308 is outside 1–10000", REFUSAL_MB);
    refused(d, &["patches", "--out-px", "100000"], "100000 is outside 32–1024", REFUSAL_MB);
    refused(d, &["patches", "--train-per-bin", "100000000", "--manifest-only"], "is outside 1–20000", REFUSAL_MB);
    refused(d, &["estimate", "--model", DEMO, "--patches", "1000000", PHOTO], "is outside 1–1000", REFUSAL_MB);
    refused(d, &["synth", out, "--blur-px", "1e300"], "blur (px) must lie within 0–50, got 1e300", REFUSAL_MB);
    refused(d, &["synth", out, "--blur-px", "1e6"], "blur (px) must lie within 0–50", REFUSAL_MB);
}

#[test]
fn a_labels_file_that_cannot_be_written_is_refused_before_any_photo_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = d.join("survey/s");
    std::fs::create_dir_all(&scene).unwrap();
    std::fs::write(scene.join("a.jpg"), textured_jpeg(64, 64)).unwrap();
    let survey = d.join("survey");
    let survey = survey.to_str().unwrap();
    let missing = d.join("missing/labels.csv");
    refused(
        d,
        &["label", survey, "--marker-mm", "94", "--out", missing.to_str().unwrap()],
        "does not exist",
        REFUSAL_MB,
    );
    refused(d, &["label", survey, "--marker-mm", "94", "--out", d.to_str().unwrap()], "is a directory", REFUSAL_MB);
    assert_eq!(std::fs::read_dir(d).unwrap().count(), 2, "something was left behind"); // survey/ and stderr.txt
}

#[test]
fn photo_names_that_are_not_utf8_are_refused_up_front_by_name() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = d.join("survey/s");
    std::fs::create_dir_all(&scene).unwrap();
    std::fs::write(scene.join("a.jpg"), textured_jpeg(64, 64)).unwrap();
    std::fs::write(scene.join(std::ffi::OsStr::from_bytes(b"caf\xe9.jpg")), textured_jpeg(64, 64)).unwrap();
    let labels = d.join("labels.csv");
    let survey = d.join("survey");
    refused(
        d,
        &["label", survey.to_str().unwrap(), "--marker-mm", "94", "--out", labels.to_str().unwrap()],
        "names are not UTF-8",
        REFUSAL_MB,
    );
    assert!(!labels.exists(), "half a labels file was written");
    let latin1 = std::ffi::OsString::from(std::ffi::OsStr::from_bytes(b"caf\xe9.jpg"));
    for command in ["detect", "estimate"] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_lise"));
        cmd.arg(command);
        if command == "estimate" {
            cmd.args(["--json", "--model", DEMO]);
        }
        let out = cmd.arg(scene.join("a.jpg")).arg(scene.join(&latin1)).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains("1 photo paths are not UTF-8"), "{command}: {stderr}");
        assert!(out.stdout.is_empty(), "{command} worked on some photos first");
    }
}
