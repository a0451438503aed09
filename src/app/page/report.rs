//! A report of the inspection shown, to hand over: its name, structure,
//! element, date and position; the annotated photo; the scale with its range
//! and how it was found (the marker, the texture model with its measured
//! error, or a reference length); and every measured shape with its defect
//! type, name, size with range, grade and note, and, for each named defect
//! that an earlier inspection of the structure has too, its history (the
//! change with its range, a chart and a table). It opens over the page, as
//! a child of the document's body, and prints on its own (the print
//! stylesheet hides the body's other children), so the browser's "Save as
//! PDF" makes the PDF.

use super::annotate::annotated_png;
use super::defect_history::{Kept, histories_of, series_view};
use crate::app::inspections::defect::DefectKind;
use crate::app::inspections::history::Series;
use crate::app::inspections::record::ScaleChoice;
use crate::app::photo_analysis::{local_date_time, now_ms};
use crate::app::state::{AppState, Texture, format_mm};
use crate::measure::{ResultRow, format_sig};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct ReportProps {
    pub state: UseReducerHandle<AppState>,
    pub photo_file: Option<web_sys::File>,
    pub preview: Option<web_sys::ImageBitmap>,
    pub kept: Kept,
}

/// Each named defect's history, by its name.
type Histories = Vec<(String, Vec<Series>)>;

/// The report being made or shown.
#[derive(Clone, PartialEq)]
enum Shown {
    Closed,
    Making,
    /// The annotated photo's object URL, and the defects' histories.
    Open(String, std::rc::Rc<Histories>),
    Failed(String),
}

#[component]
pub fn Report(props: &ReportProps) -> Html {
    let shown = use_state(|| Shown::Closed);
    let on_open = {
        let (shown, state, file, preview, kept) =
            (shown.clone(), props.state.clone(), props.photo_file.clone(), props.preview.clone(), props.kept.clone());
        Callback::from(move |_: MouseEvent| {
            let Some(file) = file.clone() else { return };
            shown.set(Shown::Making);
            let (shown, state, preview, kept) = (shown.clone(), state.clone(), preview.clone(), kept.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let histories = std::rc::Rc::new(histories_of(&state, &kept).await);
                match annotated_png(&state, &file, preview.as_ref()).await {
                    Ok(blob) => match web_sys::Url::create_object_url_with_blob(&blob) {
                        Ok(url) => shown.set(Shown::Open(url, histories)),
                        Err(_) => shown.set(Shown::Failed("the photo could not be shown".into())),
                    },
                    Err(e) => shown.set(Shown::Failed(e)),
                }
            });
        })
    };
    let on_close = {
        let shown = shown.clone();
        Callback::from(move |_: MouseEvent| {
            if let Shown::Open(url, _) = &*shown {
                let _ = web_sys::Url::revoke_object_url(url);
            }
            shown.set(Shown::Closed)
        })
    };
    let on_print = Callback::from(|_: MouseEvent| {
        if let Some(w) = web_sys::window() {
            let _ = w.print();
        }
    });
    let button = html! {
        <button type="button" class="button" data-testid="report-open" disabled={props.photo_file.is_none() || *shown == Shown::Making}
            onclick={on_open}>{if *shown == Shown::Making { "Making the report…" } else { "Report" }}</button>
    };
    match &*shown {
        Shown::Open(url, histories) => {
            let report = html! {
                <article class="report" data-testid="report" aria-label="Report">
                    <div class="report-actions">
                        <button type="button" class="button small primary" data-testid="report-print" onclick={on_print}>
                            {"Print or save as PDF"}
                        </button>
                        <button type="button" class="button small" data-testid="report-close" onclick={on_close}>{"Close"}</button>
                    </div>
                    { report_body(&props.state, url, histories) }
                </article>
            };
            // A child of <body>, so that print shows it alone (the print
            // stylesheet hides the body's other children).
            let body = web_sys::window().and_then(|w| w.document()).and_then(|d| d.body());
            html! {
                <>
                    { button }
                    { match body { Some(b) => create_portal(report, b.into()), None => report } }
                </>
            }
        }
        Shown::Failed(why) => html! {
            <>{ button }<p class="detail error-text" role="status">{format!("The report could not be made: {why}.")}</p></>
        },
        _ => button,
    }
}

fn report_body(s: &AppState, photo_url: &str, histories: &Histories) -> Html {
    let Some(current) = s.inspection.as_ref() else { return html! {} };
    let site = current.site.describe();
    let position = current
        .site
        .position
        .map(|p| format!("Position {} (the device's, {})", p.describe(), local_date_time(p.at_ms)));
    let rows: Vec<ResultRow> = s.measurements().into_iter().filter_map(Result::ok).collect();
    html! {
        <>
            <header class="report-head">
                <h2>{&current.name}</h2>
                if !site.is_empty() { <p data-testid="report-site">{site}</p> }
                <p>{format!("Inspected {} · report of {}", local_date_time(current.created_ms), local_date_time(now_ms()))}</p>
                if let Some(p) = position { <p>{p}</p> }
            </header>
            <img class="report-photo" src={photo_url.to_string()} alt={format!("{} with its measured shapes", current.name)} />
            <section>
                <h3>{"Scale"}</h3>
                <p data-testid="report-scale">{scale_account(s)}</p>
            </section>
            <section>
                <h3>{format!("Defects and measurements ({})", rows.len())}</h3>
                if rows.is_empty() {
                    <p>{"Nothing measured."}</p>
                } else {
                    <table class="report-table" data-testid="report-table">
                        <thead><tr>
                            <th scope="col">{"#"}</th><th scope="col">{"Defect"}</th><th scope="col">{"Shape"}</th>
                            <th scope="col">{"Size (range)"}</th><th scope="col">{"Grade / perimeter"}</th><th scope="col">{"Note"}</th>
                        </tr></thead>
                        <tbody>{ for rows.iter().map(report_row) }</tbody>
                    </table>
                }
            </section>
            if !histories.is_empty() {
                <section class="report-history" data-testid="report-history">
                    <h3>{format!("Over time, on {}", current.site.structure.trim())}</h3>
                    { for histories.iter().map(|(name, series)| html! {
                        <div class="history" data-testid="report-defect-history" data-name={name.clone()}>
                            <h4>{name.clone()}</h4>
                            { for series.iter().map(series_view) }
                        </div>
                    }) }
                </section>
            }
            <footer class="detail">{"Measured with LISE, on the device; sizes hold within the ranges shown."}</footer>
        </>
    }
}

fn report_row(r: &ResultRow) -> Html {
    let kind = DefectKind::from_key(&r.defect).map(|k| k.label()).unwrap_or("—");
    let defect = if r.name.is_empty() { kind.to_string() } else { format!("{kind} · {}", r.name) };
    let unit = r.unit.symbol();
    let size = format!("{} {unit} ({}–{})", format_sig(r.value, 4), format_sig(r.low, 4), format_sig(r.high, 4));
    let extra = match (&r.grade, r.perimeter_mm) {
        (Some(g), _) => g.clone(),
        (None, Some(p)) => format!("perimeter {} mm", format_sig(p, 4)),
        _ => String::new(),
    };
    html! {
        <tr data-testid="report-row">
            <td>{r.index}</td><td>{defect}</td><td>{r.kind.name()}</td><td>{size}</td><td>{extra}</td><td>{&r.note}</td>
        </tr>
    }
}

/// The scale and how it was found, in words.
fn scale_account(s: &AppState) -> String {
    let Some((choice, scale)) = s.scale() else { return "No scale: sizes are not known.".into() };
    let value = if scale.low == scale.high {
        format!("{} px/mm", format_sig(scale.px_per_mm, 4))
    } else {
        format!("{} px/mm ({}–{})", format_sig(scale.px_per_mm, 4), format_sig(scale.low, 4), format_sig(scale.high, 4))
    };
    let how = match choice {
        ScaleChoice::Marker => format!("from the {}, of {} mm", scale.source, format_mm(s.marker_mm)),
        ScaleChoice::Texture => {
            // The model kept with the estimate: a reopened inspection may
            // have been measured with another than the one loaded now.
            let Texture::Done { estimate, .. } = &s.texture else { return format!("{value}, from the texture.") };
            let patches = format!("the median of {} patches", estimate.patches);
            match &estimate.model {
                Some(m) => format!(
                    "estimated from the surface's texture by the model “{}”, {patches}. Its measured error: {}",
                    m.name,
                    m.accuracy.trim_end_matches('.')
                ),
                None => format!("estimated from the surface's texture, {patches}, by a model whose name was not kept"),
            }
        }
        ScaleChoice::Reference => format!("from the {}", scale.source),
    };
    format!("{value}, {how}.")
}
