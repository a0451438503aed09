//! The photo's scale read from its surface texture by the model: the button
//! that starts it, its progress, and the result with its spread, the
//! backend that ran it and, beside a marker, how far apart the two are.

use super::state::{Texture, format_sig};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct TextureReadoutProps {
    pub texture: Texture,
    /// The marker's scale of the same photo, px/mm, when it has one.
    pub marker_px_per_mm: Option<f64>,
    pub on_estimate: Callback<()>,
    pub on_cancel: Callback<u32>,
}

#[component]
pub fn TextureReadout(props: &TextureReadoutProps) -> Html {
    let start = props.on_estimate.reform(|_: MouseEvent| ());
    let body = match &props.texture {
        Texture::NotRun => html! {
            <p class="detail">{"Reads the scale from the surface itself, with the bundled demo model (trained on synthetic concrete, asphalt and masonry, not on your structure)."}</p>
        },
        Texture::Running { id, done, total } => {
            let id = *id;
            let cancel = props.on_cancel.reform(move |_: MouseEvent| id);
            html! {
                <div class="texture-progress" role="status" aria-live="polite">
                    <progress aria-label="Estimating the scale from the texture" max={total.max(&1).to_string()} value={done.to_string()}></progress>
                    <span data-testid="estimate-progress">{if *total == 0 { "Starting the model…".to_string() } else { format!("{done} of {total} patches") }}</span>
                    <button type="button" class="button small" onclick={cancel}>{"Cancel"}</button>
                </div>
            }
        }
        Texture::Done { id, estimate: e } => {
            let against_marker = props.marker_px_per_mm.map(|m| (e.px_per_mm / m - 1.0) * 100.0);
            html! {
                <>
                    <p class="scale">
                        <output data-testid="texture-value" data-run={id.to_string()} aria-live="polite">{format_sig(e.px_per_mm, 4)}{" px/mm"}</output>
                    </p>
                    <p class="source">
                        {"from the texture, "}
                        <span data-testid="texture-range">{format!("{}–{} px/mm", format_sig(e.p25, 3), format_sig(e.p75, 3))}</span>
                        {" (middle half of the patches)"}
                    </p>
                    if let Some(pct) = against_marker {
                        <p class="detail" data-testid="texture-vs-marker">{format!("{pct:+.1} % from the marker's scale")}</p>
                    }
                    <p class="timing">
                        {format!("{} patches in {} s on ", e.patches, format_sig(e.ms / 1000.0, 2))}
                        <span data-testid="backend-name">{if e.backend == "webgpu" { "WebGPU" } else { "the CPU" }}</span>
                    </p>
                    if let Some(why) = &e.fallback {
                        <p class="detail" data-testid="backend-fallback">{format!("Not on the GPU: {why}.")}</p>
                    }
                </>
            }
        }
        Texture::Failed(message) => html! {
            <p class="warning" role="alert" data-testid="estimate-error">{message.clone()}</p>
        },
    };
    let running = matches!(props.texture, Texture::Running { .. });
    html! {
        <section class="card readout" aria-labelledby="texture-heading">
            <h2 id="texture-heading">{"Scale from texture"}</h2>
            {body}
            if !running {
                <button type="button" class="button primary" data-testid="estimate-button" onclick={start}>
                    {if matches!(props.texture, Texture::NotRun) { "Estimate from texture" } else { "Estimate again" }}
                </button>
            }
        </section>
    }
}
