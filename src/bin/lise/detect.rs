//! `lise detect`: markers in each image, as JSON lines or a table.

use crate::ranges::within;
use anyhow::{Context, Result, bail};
use lise::marker::{DetectorConfig, Dictionary, detect};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Images to search (JPEG or PNG).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Dictionary to search, as OpenCV names it without `DICT_` (e.g.
    /// ARUCO_ORIGINAL, 4X4_50, 5X5_100, APRILTAG_36h11); repeat for several.
    /// Default: ARUCO_ORIGINAL and the 1000-id 4×4 to 7×7 sets and APRILTAG_36h11.
    #[arg(long = "dictionary", short = 'd', value_name = "D")]
    pub dictionaries: Vec<String>,
    /// One JSON object per line per image instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Smallest marker side in pixels to search for (4–10000).
    #[arg(long, default_value_t = 16.0, value_name = "PX", value_parser = within(4.0, 10_000.0))]
    pub min_side: f64,
    /// Skip sub-pixel corner refinement.
    #[arg(long)]
    pub no_refine: bool,
}

/// Resolves dictionary names, naming the unknown one and the known ones.
pub fn detector_config(names: &[String], min_side: f64, refine: bool) -> Result<DetectorConfig> {
    let mut cfg = if names.is_empty() {
        DetectorConfig::default()
    } else {
        let dicts = names
            .iter()
            .map(|n| {
                Dictionary::by_name(n)
                    .with_context(|| format!("unknown dictionary '{n}'; known: {}", Dictionary::names().join(", ")))
            })
            .collect::<Result<Vec<_>>>()?;
        DetectorConfig::with_dictionaries(dicts)
    };
    if !(min_side.is_finite() && min_side >= 4.0) {
        bail!("--min-side must be at least 4 px, got {min_side}");
    }
    cfg.min_marker_side_px = min_side;
    cfg.refine_corners = refine;
    Ok(cfg)
}

pub fn run(args: Args) -> Result<()> {
    let cfg = detector_config(&args.dictionaries, args.min_side, !args.no_refine)?;
    refuse_names_that_are_not_utf8(&args.images)?;
    let mut failures = 0;
    // Start the worker threads now, so the first image's time is its own.
    rayon::broadcast(|_| ());
    let path_width = args.images.iter().map(|p| p.display().to_string().chars().count()).max().unwrap_or(5).max(5);
    if !args.json {
        println!(
            "{:<path_width$} {:>11} {:>16} {:>5} {:>7} {:>6}  corners (TL TR BR BL)",
            "image", "size", "dictionary", "id", "quality", "ms"
        );
    }
    for path in &args.images {
        let gray = match lise::fsutil::read_file(path, lise::fsutil::MAX_PHOTO_FILE_BYTES)
            .with_context(|| format!("cannot read {}", path.display()))
            .and_then(|b| lise::photo::decode_gray(&b).with_context(|| format!("{}", path.display())))
        {
            Ok(g) => g,
            Err(e) => {
                eprintln!("lise: {}", crate::report::once(e.as_ref()));
                failures += 1;
                continue;
            }
        };
        let start = Instant::now();
        let found = detect(&gray, &cfg);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if args.json {
            let detections: Vec<serde_json::Value> = found
                .iter()
                .map(|d| serde_json::json!({"id": d.id, "dictionary": d.dictionary, "corners": d.corners.map(|p| p.to_array())}))
                .collect();
            let line = serde_json::json!({
                "image": path.display().to_string(), "width": gray.width(), "height": gray.height(),
                "detections": detections, "ms": (ms * 1000.0).round() / 1000.0,
            });
            println!("{line}");
        } else {
            let size = format!("{}×{}", gray.width(), gray.height());
            if found.is_empty() {
                println!("{:<path_width$} {:>11} {:>16} {:>5} {:>7} {:>6.1}", path.display(), size, "-", "-", "-", ms);
            }
            for d in &found {
                let corners: Vec<String> = d.corners.iter().map(|p| format!("({:.2},{:.2})", p.x, p.y)).collect();
                println!(
                    "{:<path_width$} {:>11} {:>16} {:>5} {:>7.2} {:>6.1}  {}",
                    path.display(),
                    size,
                    d.dictionary,
                    d.id,
                    d.quality,
                    ms,
                    corners.join(" ")
                );
            }
        }
    }
    if failures > 0 {
        bail!("{failures} of {} images could not be read", args.images.len());
    }
    Ok(())
}

/// Output names each photo by its path as text (`--json` above all), so a
/// path that is not UTF-8 would be written wrong: it is refused, by name,
/// before any work.
pub fn refuse_names_that_are_not_utf8(paths: &[PathBuf]) -> Result<()> {
    let bad: Vec<PathBuf> = paths.iter().filter(|p| p.to_str().is_none()).cloned().collect();
    refuse_names(&bad, "photo paths", "the output names photos as UTF-8 text")
}

/// Fails, listing `names`, unless there are none.
pub fn refuse_names(names: &[PathBuf], what: &str, why: &str) -> Result<()> {
    if names.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = names.iter().map(|p| format!("  {}", p.display())).collect();
    bail!("{} {what} are not UTF-8 ({why}); rename them and run again:\n{}", names.len(), list.join("\n"))
}
