//! The photo's scale read from its surface texture by the model: the button
//! that starts it, its progress, and the result with its spread, the
//! backend that ran it, beside a marker how far apart the two are, and a
//! histogram of the patches' estimates with their median and middle half.

use crate::app::protocol::TextureEstimate;
use crate::app::state::{Texture, TextureTilt};
use crate::measure::format_sig;
use crate::view::histogram::{Histogram, histogram};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct TextureReadoutProps {
    pub texture: Texture,
    /// The marker's scale of the same photo, px/mm, when it has one.
    pub marker_px_per_mm: Option<f64>,
    /// The scale field across the photo, when the patches show a tilt.
    pub tilt: Option<TextureTilt>,
    /// The model already started for this photo: its backend, and how long
    /// starting it took (`None`: it was started for an earlier photo).
    pub engine: Option<(AttrValue, Option<f64>)>,
    pub on_estimate: Callback<()>,
    pub on_cancel: Callback<u32>,
}

#[component]
pub fn TextureReadout(props: &TextureReadoutProps) -> Html {
    let start = props.on_estimate.reform(|_: MouseEvent| ());
    let body = match &props.texture {
        Texture::NotRun => html! {
            <p class="detail">{"Reads the scale from the surface itself, with the bundled demo model (trained on 15 photographed and many synthetic surfaces, not on yours: on surfaces it has not seen it is off by about 20–35 %; a model trained on your structure does far better)."}</p>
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
            // Beside a marker, the texture's reading where the marker lies.
            let at_marker = props.tilt.and_then(|t| t.at_marker).unwrap_or(e.px_per_mm);
            let against_marker = props.marker_px_per_mm.map(|m| (at_marker / m - 1.0) * 100.0);
            html! {
                <>
                    <p class="scale">
                        <output data-testid="texture-value" data-run={id.to_string()} data-value={e.px_per_mm.to_string()} aria-live="polite">{format_sig(e.px_per_mm, 4)}{" px/mm"}</output>
                    </p>
                    <p class="source">
                        {"from the texture, "}
                        <span data-testid="texture-range">{format!("{}–{} px/mm", format_sig(e.p25, 3), format_sig(e.p75, 3))}</span>
                        {" (middle half of the patches)"}
                    </p>
                    if let Some(m) = &e.model {
                        <p class="detail" data-testid="texture-model">{format!("Read by {}.", m.name)}</p>
                    }
                    if let Some(c) = &e.correction {
                        <p class="detail" data-testid="texture-correction">
                            {format!("{}: the model read {} px/mm.", capitalised(&c.describe()), format_sig(e.px_per_mm / c.factor, 4))}
                        </p>
                    }
                    if let (Some([lo, hi]), Some(coverage)) = (e.interval, e.coverage) {
                        <p class="detail" data-testid="texture-interval">
                            {format!(
                                "{:.0} % interval: {}–{} px/mm (the truth lay in such an interval for {:.0} % of the model's validation photos)",
                                100.0 * coverage,
                                format_sig(lo, 3),
                                format_sig(hi, 3),
                                100.0 * coverage
                            )}
                        </p>
                    }
                    if !e.warnings.is_empty() {
                        <ul class="warnings" data-testid="texture-warnings">
                            { for e.warnings.iter().map(|w| html! { <li>{w.clone()}</li> }) }
                        </ul>
                    }
                    if let Some(t) = props.tilt {
                        <p class="detail" data-testid="texture-tilt">
                            {format!(
                                "The patches show the surface at a tilt: from {} to {} px/mm across the photo. Each ROI is measured at the scale where it lies.",
                                format_sig(t.lowest, 3),
                                format_sig(t.highest, 3)
                            )}
                        </p>
                    }
                    if let Some(pct) = against_marker {
                        <p class="detail" data-testid="texture-vs-marker">
                            {format!("{pct:+.1} % from the marker's scale")}
                            {if props.tilt.is_some_and(|t| t.at_marker.is_some()) { " (read where the marker lies)" } else { "" }}
                        </p>
                    }
                    { patch_histogram(e) }
                    <p class="timing" data-ms={format!("{:.1}", e.ms)}>
                        {format!("{} patches in {} s on ", e.patches, format_sig(e.ms / 1000.0, 2))}
                        <span data-testid="backend-name">{if e.backend == "webgpu" { "WebGPU" } else { "the CPU" }}</span>
                        if e.workers > 1 {
                            <span data-testid="estimate-workers" data-workers={e.workers.to_string()}>
                                {format!(", {} workers", e.workers)}
                            </span>
                        }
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
    let engine_backend = props.engine.as_ref().map(|(backend, _)| backend.clone());
    let engine_ms = props.engine.as_ref().and_then(|(_, ms)| *ms).map(|ms| AttrValue::from(format!("{ms:.0}")));
    html! {
        <section class="card readout" aria-labelledby="texture-heading">
            <h2 id="texture-heading">{"Scale from texture"}</h2>
            {body}
            if !running {
                <button type="button" class="button primary" data-testid="estimate-button" onclick={start}
                    data-engine={engine_backend} data-engine-ms={engine_ms}>
                    {if matches!(props.texture, Texture::NotRun) { "Estimate from texture" } else { "Estimate again" }}
                </button>
            }
        </section>
    }
}

fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map(|c| c.to_uppercase().chain(chars).collect()).unwrap_or_default()
}

/// The chart's drawing box, in SVG user units (it scales to the card).
const CHART_W: f64 = 280.0;
const CHART_H: f64 = 72.0;
/// Room under the bars for the axis labels.
const AXIS_H: f64 = 14.0;

/// The per-patch estimates as a bar chart: the middle half shaded, the
/// median as a line, the least and greatest value under the axis.
fn patch_histogram(e: &TextureEstimate) -> Html {
    let values: Vec<f64> = e.per_patch.iter().map(|p| p[3]).collect();
    let Some(h) = histogram(&values) else { return html! {} };
    let label = histogram_summary(e, &h, values.len());
    let bars_h = CHART_H - AXIS_H;
    let tallest = h.counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let bin_w = CHART_W / h.counts.len() as f64;
    let bars = h.counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(i, &c)| {
        let bar_h = bars_h * c as f64 / tallest;
        html! {
            <rect class="bar" x={fmt(i as f64 * bin_w + 1.0)} y={fmt(bars_h - bar_h)}
                width={fmt(bin_w - 2.0)} height={fmt(bar_h)} />
        }
    });
    let x = |v: f64| h.position(v) * CHART_W;
    let (q1, q3, median) = (x(e.p25), x(e.p75), x(e.px_per_mm));
    html! {
        <figure class="patch-histogram">
            <svg data-testid="patch-histogram" data-counts={h.counts_text()} role="img" aria-label={label.clone()}
                viewBox={format!("0 0 {CHART_W} {CHART_H}")} preserveAspectRatio="none">
                <title>{label}</title>
                <rect class="middle-half" x={fmt(q1)} y="0" width={fmt((q3 - q1).max(1.0))} height={fmt(bars_h)} />
                { for bars }
                <line class="median" x1={fmt(median)} x2={fmt(median)} y1="0" y2={fmt(bars_h)} />
                <line class="axis" x1="0" x2={fmt(CHART_W)} y1={fmt(bars_h)} y2={fmt(bars_h)} />
                <text x="0" y={fmt(CHART_H - 2.0)} text-anchor="start">{format_sig(h.lo, 3)}</text>
                <text x={fmt(CHART_W)} y={fmt(CHART_H - 2.0)} text-anchor="end">{format!("{} px/mm", format_sig(h.hi, 3))}</text>
            </svg>
            <figcaption class="detail">{"Patch estimates: the line is the median, the shaded band the middle half."}</figcaption>
        </figure>
    }
}

/// What the chart shows, in words, for screen readers.
fn histogram_summary(e: &TextureEstimate, h: &Histogram, n: usize) -> String {
    format!(
        "Histogram of {n} patch estimates in {} bins from {} to {} px/mm; median {} px/mm, middle half {}–{} px/mm",
        h.counts.len(),
        format_sig(h.lo, 3),
        format_sig(h.hi, 3),
        format_sig(e.px_per_mm, 4),
        format_sig(e.p25, 3),
        format_sig(e.p75, 3)
    )
}

fn fmt(v: f64) -> String {
    format!("{v:.2}")
}
