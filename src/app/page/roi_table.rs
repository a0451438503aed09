//! The measurements: which scale they use (marker, texture or reference
//! line, always named), each ROI's physical size with the range the scale
//! allows and, for widths, the crack grade; a results table as ImageJ's,
//! exported as CSV; what each ROI is (its defect type, name and note, see
//! `defect_editor`); the whole inspection exported as JSON and as an
//! annotated PNG.

use super::defect_editor::DefectEditor;
use super::defect_history::Kept;
use super::report::Report;
use crate::app::download::{download, download_blob, file_name};
use crate::app::inspections::defect::Defect;
use crate::app::inspections::record::ScaleChoice;
use crate::app::state::{Action, AppState};
use crate::measure::{REFERENCE_OBJECTS, format_sig, reference_object, reference_object_of};
use crate::measure::{ResultRow, results_csv};
use wasm_bindgen::JsCast;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct RoiTableProps {
    pub state: UseReducerHandle<AppState>,
    /// The shown photo's file and preview, which the annotated PNG is drawn from.
    pub photo_file: Option<web_sys::File>,
    pub preview: Option<web_sys::ImageBitmap>,
    /// The kept inspections, for the report's histories.
    pub kept: Kept,
    pub on_choose: Callback<ScaleChoice>,
    pub on_reference_mm: Callback<String>,
    pub on_delete: Callback<usize>,
    /// A row clicked: its ROI is selected on the photo.
    pub on_select: Callback<usize>,
}

#[component]
pub fn RoiTable(props: &RoiTableProps) -> Html {
    let s = &props.state;
    let scale = s.scale();
    let choices = [
        (ScaleChoice::Marker, "Marker", s.marker_scale()),
        (ScaleChoice::Texture, "Texture", s.texture_scale()),
        (ScaleChoice::Reference, "Reference line", s.reference_scale()),
    ];
    let in_use = scale.as_ref().map(|(c, _)| *c);
    let radios = choices.iter().map(|(choice, label, available)| {
        let choice = *choice;
        let onchange = props.on_choose.reform(move |_: Event| choice);
        let text = match available {
            Some(sc) => format!("{label}: {} px/mm", format_sig(sc.px_per_mm, 4)),
            None => format!("{label}: none"),
        };
        html! {
            <label class="choice">
                <input type="radio" name="scale-choice" checked={in_use == Some(choice)} disabled={available.is_none()}
                    data-testid={format!("scale-choice-{}", label.split(' ').next().unwrap_or(label).to_lowercase())} {onchange} />
                {text}
            </label>
        }
    });
    let on_reference_mm = props.on_reference_mm.reform(|e: InputEvent| {
        e.target_dyn_into::<web_sys::HtmlInputElement>().map(|i| i.value()).unwrap_or_default()
    });
    // Picking an object types its length; "typed length" leaves the field as it is.
    let on_reference_preset = {
        let on_reference_mm = props.on_reference_mm.clone();
        Callback::from(move |e: Event| {
            let key = e.target_dyn_into::<web_sys::HtmlSelectElement>().map(|s| s.value()).unwrap_or_default();
            if let Some(object) = reference_object(&key) {
                on_reference_mm.emit(object.mm_text.to_string());
            }
        })
    };
    let preset = reference_object_of(&s.reference_mm_text);
    let rows: Vec<Result<ResultRow, String>> = s.measurements();
    let measured: Vec<ResultRow> = rows.iter().filter_map(|r| r.as_ref().ok().cloned()).collect();
    let export = {
        let csv = results_csv(&measured);
        let name = s.photo.as_ref().map(|p| p.name.clone()).unwrap_or_default();
        move |_: MouseEvent| download(&format!("{}-measurements.csv", stem(&name)), &csv, "text/csv")
    };
    html! {
        <section class="card measurements" aria-labelledby="measure-heading">
            <h2 id="measure-heading">{"Measurements"}</h2>
            <fieldset class="scale-choice">
                <legend>{"Scale used"}</legend>
                { for radios }
                if s.drawing.reference.is_some() {
                    <label class="field">
                        {"Reference object"}
                        <select data-testid="reference-preset" onchange={on_reference_preset}>
                            <option value="" selected={preset.is_none()}>{"Typed length (ruler, tape, …)"}</option>
                            { for REFERENCE_OBJECTS.iter().map(|o| html! {
                                <option value={o.key} selected={preset.is_some_and(|p| p.key == o.key)}>
                                    {format!("{}: {} mm ({})", o.label, o.mm_text, o.source)}
                                </option>
                            }) }
                        </select>
                    </label>
                    <label class="field">
                        {"Reference length, mm"}
                        <input type="text" inputmode="decimal" data-testid="reference-mm-input"
                            value={s.reference_mm_text.clone()} oninput={on_reference_mm} />
                    </label>
                }
            </fieldset>
            <p class="source" data-testid="measure-scale-source">
                {match &scale {
                    Some((_, sc)) if sc.perspective.is_some() => format!(
                        "Sizes from the {} ({} px/mm where it was read). The photo shows the surface at a tilt, so each ROI is measured at the scale where it lies.",
                        sc.source,
                        format_sig(sc.px_per_mm, 4)
                    ),
                    Some((_, sc)) => format!("Sizes from the {} ({} px/mm)", sc.source, format_sig(sc.px_per_mm, 4)),
                    None => "No scale yet: a marker, a texture estimate or a reference line gives one.".into(),
                }}
            </p>
            if s.drawing.rois.is_empty() {
                <p class="detail">{"Draw on the photo with the drawing tools: a line, a crack's length, an area, a rectangle or a crack's width."}</p>
            } else {
                <div class="rois-wrap"><table class="rois" data-testid="roi-table">
                    <thead><tr>
                        <th scope="col">{"#"}</th><th scope="col">{"Shape"}</th><th scope="col">{"Defect"}</th><th scope="col">{"Size"}</th>
                        <th scope="col">{"Perimeter / grade"}</th><th scope="col">{"At px/mm"}</th>
                        <th scope="col"><span class="visually-hidden">{"Delete"}</span></th>
                    </tr></thead>
                    <tbody>
                        { for s.drawing.rois.iter().zip(&rows).enumerate().map(|(i, (roi, row))| {
                            let delete = props.on_delete.reform(move |e: MouseEvent| {
                                e.stop_propagation();
                                i
                            });
                            let select = props.on_select.reform(move |_: MouseEvent| i);
                            // A row is reached with Tab and selected with Enter or Space, as by a click.
                            let select_by_key = {
                                let on_select = props.on_select.clone();
                                Callback::from(move |e: KeyboardEvent| {
                                    // Not a key meant for the row's Delete button.
                                    let on_row = e.target().and_then(|t| t.dyn_into::<web_sys::Element>().ok()).is_some_and(|el| el.tag_name() == "TR");
                                    if on_row && matches!(e.key().as_str(), "Enter" | " ") {
                                        e.prevent_default();
                                        on_select.emit(i);
                                    }
                                })
                            };
                            let selected = s.drawing.selected == Some(crate::view::Target::Roi(i));
                            let value = row.as_ref().map(|r| r.value.to_string()).unwrap_or_default();
                            let (at_scale, at_text) = match row {
                                Ok(r) => (r.px_per_mm.to_string(), format_sig(r.px_per_mm, 4)),
                                Err(_) => (String::new(), String::new()),
                            };
                            let (size, extra) = match row {
                                Ok(r) => (r.shown.clone(), r.grade.clone().map(|g| format!("grade {g}")).or_else(|| {
                                    r.perimeter_mm.map(|p| crate::measure::format_length(p, r.perimeter_low_mm.unwrap_or(p), r.perimeter_high_mm.unwrap_or(p)))
                                }).unwrap_or_default()),
                                Err(e) => (e.clone(), String::new()),
                            };
                            html! {
                                <tr data-testid="roi-row" class={classes!(selected.then_some("selected"))}
                                    data-selected={selected.to_string()} tabindex="0" onclick={select} onkeydown={select_by_key}>
                                    <td>{i + 1}</td><td>{roi.kind().name()}</td>
                                    <td data-testid="roi-defect">{defect_text(s.drawing.defects.get(i))}</td>
                                    <td data-testid="roi-size" data-value={value}>{size}</td><td>{extra}</td>
                                    <td data-testid="roi-scale" data-value={at_scale}>{at_text}</td>
                                    <td><button type="button" class="button small" aria-label={format!("Delete ROI {}", i + 1)}
                                        onclick={delete}>{"×"}</button></td>
                                </tr>
                            }
                        }) }
                    </tbody>
                </table></div>
                if let Some(crate::view::Target::Roi(i)) = s.drawing.selected {
                    <DefectEditor state={props.state.clone()} index={i} />
                } else {
                    <p class="detail">{"Select a row or a shape to say what it is: its defect type, a name and a note."}</p>
                }
                <button type="button" class="button" data-testid="export-csv" disabled={measured.is_empty()} onclick={export}>
                    {"Export CSV"}
                </button>
            }
            <ExportButtons state={props.state.clone()} photo_file={props.photo_file.clone()} preview={props.preview.clone()}
                kept={props.kept.clone()} />
        </section>
    }
}

/// A ROI's type and name as the table shows them: "Crack · C-7"; "" when neither is set.
fn defect_text(defect: Option<&Defect>) -> String {
    let Some(d) = defect else { return String::new() };
    let kind = d.kind.map(|k| k.label());
    let name = Some(d.name.trim()).filter(|n| !n.is_empty());
    [kind, name].into_iter().flatten().collect::<Vec<_>>().join(" · ")
}

/// The inspection as JSON, and the photo with its ROIs and sizes as PNG.
#[component]
fn ExportButtons(props: &ExportButtonsProps) -> Html {
    let s = &props.state;
    let base = s.inspection.as_ref().map(|c| c.name.clone()).unwrap_or_default();
    let json = {
        let (s, base) = (s.clone(), base.clone());
        move |_: MouseEvent| match s.inspection_record(crate::app::photo_analysis::now_ms()) {
            Some(record) => {
                download(&format!("{}.json", file_name(&base)), &record.to_json_pretty(), "application/json")
            }
            None => s.dispatch(Action::ShowError("There is no inspection to export yet.".into())),
        }
    };
    let png = {
        let (s, file, preview) = (s.clone(), props.photo_file.clone(), props.preview.clone());
        move |_: MouseEvent| {
            let (s, base, file, preview) = (s.clone(), base.clone(), file.clone(), preview.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let made = match &file {
                    Some(file) => super::annotate::annotated_png(&s, file, preview.as_ref()).await,
                    None => Err("the photo's file is no longer at hand".into()),
                };
                match made {
                    Ok(blob) => download_blob(&format!("{}.png", file_name(&base)), &blob),
                    Err(e) => s.dispatch(Action::ShowError(format!("The annotated PNG could not be made: {e}."))),
                }
            });
        }
    };
    let ready = s.inspection.is_some();
    html! {
        <div class="exports">
            <button type="button" class="button" data-testid="export-json" disabled={!ready} onclick={json}>{"Export JSON"}</button>
            <button type="button" class="button" data-testid="export-png" disabled={!ready} onclick={png}>{"Export annotated PNG"}</button>
            <Report state={props.state.clone()} photo_file={props.photo_file.clone()} preview={props.preview.clone()}
                kept={props.kept.clone()} />
        </div>
    }
}

#[derive(Properties, PartialEq)]
struct ExportButtonsProps {
    state: UseReducerHandle<AppState>,
    photo_file: Option<web_sys::File>,
    preview: Option<web_sys::ImageBitmap>,
    kept: Kept,
}

/// The name less its extension.
fn stem(name: &str) -> &str {
    name.rsplit_once('.').map_or(name, |(s, _)| s)
}
