//! Writes a model file of a given shape with untrained weights, for timing
//! the estimator where only the shape matters (bench/pool_bench.mjs at the
//! thesis's 299² width 1, which no bundled model has).
//!
//! `cargo run --release --example bench_model -- WIDTH INPUT_PX PATCH_PX OUT.lise`

use burn::module::Module;
use burn::tensor::Device;
use lise::model::ScaleNetConfig;
use lise::model_file::{self, ModelMeta};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [width, input_px, patch_px, out] = args.as_slice() else {
        anyhow::bail!("usage: bench_model WIDTH INPUT_PX PATCH_PX OUT.lise");
    };
    let network = ScaleNetConfig::new().with_width(width.parse()?).with_input_px(input_px.parse()?);
    let meta = ModelMeta::new(network.clone(), patch_px.parse()?, [1.0, 10.0], "untrained weights, for timing");
    // Outputs near 3 px/mm, inside the range above, so that no estimate is refused.
    let net = network.init(&Device::flex()).with_output_bias(3.0).valid();
    model_file::write(std::path::Path::new(out), &net, &meta)?;
    println!("{out}: {}", meta.summary());
    Ok(())
}
