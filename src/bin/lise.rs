//! `lise`, the engineer's command-line face: label photo surveys by their
//! markers, generate synthetic scenes, cut patch datasets, train and
//! evaluate the scale estimator, and estimate photos' scales with it. Each
//! subcommand lives in its own file under `src/bin/lise/`.

#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/average.rs"]
mod average;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/calibrate.rs"]
mod calibrate;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/detect.rs"]
mod detect;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/estimate.rs"]
mod estimate;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/evaluate.rs"]
mod evaluate;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/label.rs"]
mod label;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/patches.rs"]
mod patches;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/ranges.rs"]
mod ranges;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/report.rs"]
mod report;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/synth.rs"]
mod synth;
#[cfg(not(target_arch = "wasm32"))]
#[path = "lise/train.rs"]
mod train;

#[cfg(not(target_arch = "wasm32"))]
mod cli {
    use super::{average, calibrate, detect, estimate, evaluate, label, patches, synth, train};
    use clap::{Parser, Subcommand};

    /// Scale estimation and measurement for visual inspection.
    #[derive(Parser)]
    #[command(name = "lise", version, about, long_about = None)]
    pub struct Cli {
        #[command(subcommand)]
        pub command: Command,
    }

    #[derive(Subcommand)]
    #[allow(clippy::large_enum_variant, reason = "parsed once per run: boxing the larger arguments would save nothing")]
    pub enum Command {
        /// Find ArUco/AprilTag markers in images.
        Detect(detect::Args),
        /// Label a photo survey (one folder per scene) with each photo's scale from its marker.
        Label(label::Args),
        /// Cut a labelled survey into a patch dataset: balanced by scale, split by scene.
        Patches(patches::Args),
        /// Generate synthetic survey scenes with exact ground truth.
        Synth(synth::Args),
        /// Train the scale estimator on a patch dataset (resumable).
        Train(train::Args),
        /// Calibrate a model on its dataset's validation split: its output scale and its estimates' interval.
        Calibrate(calibrate::Args),
        /// One model whose weights are the mean of several fine-tuned from the same start (a model soup).
        Average(average::Args),
        /// Accuracy of a model on the held-out scenes: the thesis's table and plots.
        Evaluate(evaluate::Args),
        /// Estimate each photo's scale (px/mm) from its texture with a model.
        Estimate(estimate::Args),
    }

    pub fn run(command: Command) -> anyhow::Result<()> {
        match command {
            Command::Detect(args) => detect::run(args),
            Command::Label(args) => label::run(args),
            Command::Patches(args) => patches::run(args),
            Command::Synth(args) => synth::run(args),
            Command::Train(args) => train::run(args),
            Command::Calibrate(args) => calibrate::run(args),
            Command::Average(args) => average::run(args),
            Command::Evaluate(args) => evaluate::run(args),
            Command::Estimate(args) => estimate::run(args),
        }
    }

    #[cfg(test)]
    mod tests {
        use clap::CommandFactory;

        /// Every subcommand's flags are well formed (no two share a name), which
        /// clap only checks when a command is parsed.
        #[test]
        fn the_command_line_is_well_formed() {
            super::Cli::command().debug_assert();
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    use clap::Parser;
    let reporting = std::env::var_os("LISE_REPORT_PEAK_MEMORY").is_some();
    let result = match cli::Cli::try_parse() {
        Ok(cli) => cli::run(cli.command),
        Err(usage) => {
            if reporting {
                report_peak_memory();
            }
            usage.exit()
        }
    };
    if reporting {
        report_peak_memory();
    }
    if let Err(err) = result {
        eprintln!("lise: error: {}", report::once(err.as_ref()));
        std::process::exit(1);
    }
}

/// With `LISE_REPORT_PEAK_MEMORY` set, the process's peak resident memory
/// (Linux's VmHWM) on stderr at its end, for the tests that hold it to a
/// ceiling: a parent cannot measure it, since a child's recorded peak
/// includes the parent's memory from before the child's exec.
#[cfg(not(target_arch = "wasm32"))]
fn report_peak_memory() {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    if let Some(kb) = status.lines().find_map(|l| l.strip_prefix("VmHWM:")) {
        eprintln!("lise: peak memory {} kB", kb.trim().trim_end_matches("kB").trim());
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {}
