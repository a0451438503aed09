//! The photo's scale read off the marker(s) found in it.

use crate::app::state::{PhotoResult, format_mm};
use crate::geometry::Point;
use crate::marker::{MarkerScale, SurfaceScale};
use crate::measure::format_sig;
use std::rc::Rc;
use yew::prelude::*;

/// Above this opposite-side ratio the camera was clearly tilted, and one
/// px/mm figure holds only near the marker.
const TILT_WARNING_RATIO: f64 = 1.05;

#[derive(Properties, PartialEq)]
pub struct ScaleReadoutProps {
    pub photo: Rc<PhotoResult>,
    pub marker_mm: f64,
}

#[component]
pub fn ScaleReadout(props: &ScaleReadoutProps) -> Html {
    let photo = &props.photo;
    let markers = &photo.analysis.markers;
    let info = html! {
        <p class="timing" data-testid="analysis-info" data-ran-in={photo.analysis.ran_in.clone()}>
            {format!(
                "{} × {} px · decoded in {} s, markers found in {} s (in the background)",
                photo.analysis.width,
                photo.analysis.height,
                format_sig(photo.analysis.decode_ms / 1000.0, 2),
                format_sig(photo.analysis.detect_ms / 1000.0, 2),
            )}
        </p>
    };
    let Some(primary) = photo.primary_marker() else {
        return html! {
            <section class="card readout" aria-labelledby="scale-heading">
                <h2 id="scale-heading">{"Scale"}</h2>
                <p class="none" data-testid="no-marker">
                    {"No marker found in this photo. Make sure the whole marker, with its white margin, is in the picture, flat and in focus."}
                </p>
                {info}
            </section>
        };
    };
    let m = &markers[primary];
    let scale = MarkerScale::from_corners(&m.corners, props.marker_mm);
    let tilt_pct = (scale.opposite_side_ratio - 1.0) * 100.0;
    let (w, h) = (f64::from(photo.analysis.width), f64::from(photo.analysis.height));
    let across = SurfaceScale::from_marker(&m.corners, props.marker_mm).and_then(|plane| {
        let at: Option<Vec<f64>> = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .iter()
            .map(|&(x, y)| plane.px_per_mm_at(Point::new(x, y)))
            .collect();
        let at = at?;
        Some((at.iter().copied().fold(f64::INFINITY, f64::min), at.iter().copied().fold(0.0, f64::max)))
    });
    html! {
        <section class="card readout" aria-labelledby="scale-heading">
            <h2 id="scale-heading">{"Scale"}</h2>
            <p class="scale">
                <output data-testid="scale-value" aria-live="polite">
                    {format_sig(scale.px_per_mm, 5)}{" px/mm"}
                </output>
            </p>
            <p class="source">
                {"from "}
                <span data-testid="scale-source">{format!("marker {} #{}", m.dictionary, m.id)}</span>
                {format!(" of {} mm", format_mm(props.marker_mm))}
            </p>
            <p class="detail">
                {format!("1 px = {} mm", format_sig(1.0 / scale.px_per_mm, 3))}
                {" · "}
                {format!("opposite sides differ by {:.1} %", tilt_pct)}
            </p>
            if scale.opposite_side_ratio > TILT_WARNING_RATIO {
                <p class="warning" role="note" data-testid="tilt-note">
                    {"The marker is seen at an angle, so the scale changes across the photo"}
                    {match across {
                        Some((lo, hi)) => format!(
                            " (from {} to {} px/mm at its corners, by the marker's perspective)",
                            format_sig(lo, 3),
                            format_sig(hi, 3)
                        ),
                        None => String::new(),
                    }}
                    {". Each ROI is measured at the scale where it lies; the farther from the marker, the wider its range. Hold the camera square to the surface for the surest figures."}
                </p>
            }
            if markers.len() > 1 {
                <p class="warning" role="note">
                    {format!("{} markers found; the scale above comes from the surest read. Use one marker per photo for labelling.", markers.len())}
                </p>
                <table class="markers">
                    <caption>{"Markers in this photo"}</caption>
                    <thead>
                        <tr><th scope="col">{"Marker"}</th><th scope="col">{"px/mm"}</th><th scope="col">{"Read quality"}</th></tr>
                    </thead>
                    <tbody>
                        { for markers.iter().enumerate().map(|(i, m)| {
                            let s = MarkerScale::from_corners(&m.corners, props.marker_mm);
                            html! {
                                <tr class={classes!((i == primary).then_some("primary"))} data-testid="marker-row">
                                    <td>{format!("{} #{}", m.dictionary, m.id)}</td>
                                    <td>{format_sig(s.px_per_mm, 5)}</td>
                                    <td>{format!("{:.0} %", m.quality * 100.0)}</td>
                                </tr>
                            }
                        }) }
                    </tbody>
                </table>
            }
            {info}
        </section>
    }
}
