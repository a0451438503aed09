//! Calibrating the texture model to the open inspection's structure: every
//! kept inspection of that structure whose photo shows the marker gives
//! examples (cut once in the worker, then kept with the inspection on the
//! device), the worker reads them with the model in use and fits the
//! structure's correction ([`crate::site`]), and the correction is applied
//! to later texture estimates of the structure only when it read each photo,
//! left out in turn, better than the model did. Undone at a tap.

use super::defect_history::Kept;
use super::fold::Fold;
use crate::app::inspections::Store;
use crate::app::inspections::site::structure_key;
use crate::app::inspections::store::InspectionStore;
use crate::app::protocol::{AppliedCorrection, Ask, CalibrationSet, ModelInfo};
use crate::app::storage::{self, KeptCalibration};
use crate::app::worker_client::{Analyser, backend_setting};
use crate::site::{Correction, PhotoExamples};
use std::rc::Rc;
use wasm_bindgen::JsValue;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct SiteCalibrationProps {
    /// The open inspection's structure, as named.
    pub structure: AttrValue,
    pub kept: Kept,
    /// The model in use; `None` while its description loads.
    pub model: Option<ModelInfo>,
    pub analyser: Rc<Analyser>,
    /// The correction to apply from now on (`None`: the model as it is).
    pub on_correction: Callback<Option<AppliedCorrection>>,
}

/// Where a calibration is.
#[derive(Debug, Clone, PartialEq)]
enum Status {
    Idle,
    Cutting { photo: usize, photos: usize },
    Reading { done: usize, total: usize },
    Failed(String),
    Undone,
}

#[component]
pub fn SiteCalibration(props: &SiteCalibrationProps) -> Html {
    let structure = props.structure.to_string();
    let model_url = props.model.as_ref().map(|m| m.url.clone()).unwrap_or_default();
    let status = use_state(|| Status::Idle);
    let kept_calibration = use_state(|| None::<KeptCalibration>);
    {
        // The structure's calibration for this model, as kept, is in force.
        let (kept_calibration, on_correction, status) =
            (kept_calibration.clone(), props.on_correction.clone(), status.clone());
        let model = props.model.clone();
        use_effect_with((structure_key(&structure), model_url.clone()), move |(key, url)| {
            let found = if key.is_empty() || url.is_empty() { None } else { storage::calibration(key, url) };
            on_correction.emit(found.as_ref().and_then(|k| applied(k, model.as_ref())));
            kept_calibration.set(found);
            status.set(Status::Idle);
        });
    }
    let photos = props.kept.all_of_structure(&structure).count();
    let busy = matches!(*status, Status::Cutting { .. } | Status::Reading { .. });
    let on_calibrate = {
        let (status, kept_calibration, on_correction) =
            (status.clone(), kept_calibration.clone(), props.on_correction.clone());
        let (kept, analyser, model) = (props.kept.clone(), props.analyser.clone(), props.model.clone());
        let structure = structure.clone();
        Callback::from(move |_: MouseEvent| {
            let (Some(store), Some(model)) = (kept.store.clone(), model.clone()) else { return };
            let (status, kept_calibration, on_correction) =
                (status.clone(), kept_calibration.clone(), on_correction.clone());
            let ids: Vec<String> = kept.all_of_structure(&structure).map(|i| i.id.clone()).collect();
            let (analyser, structure) = (analyser.clone(), structure.clone());
            status.set(Status::Cutting { photo: 0, photos: ids.len() });
            wasm_bindgen_futures::spawn_local(async move {
                let report = {
                    let status = status.clone();
                    Callback::from(move |s: Status| status.set(s))
                };
                match calibrate(&store, &ids, &structure, &model, &analyser, report).await {
                    Ok(calibration) => {
                        if !storage::keep_calibration(&structure, &model.url, Some(&calibration)) {
                            web_sys::console::warn_1(
                                &"lise: the calibration could not be kept for later visits".into(),
                            );
                        }
                        on_correction.emit(applied(&calibration, Some(&model)));
                        kept_calibration.set(Some(calibration));
                        status.set(Status::Idle);
                    }
                    Err(message) => status.set(Status::Failed(message)),
                }
            });
        })
    };
    let on_undo = {
        let (status, kept_calibration, on_correction) =
            (status.clone(), kept_calibration.clone(), props.on_correction.clone());
        let (structure, url) = (structure.clone(), model_url.clone());
        Callback::from(move |_: MouseEvent| {
            storage::keep_calibration(&structure, &url, None);
            kept_calibration.set(None);
            on_correction.emit(None);
            status.set(Status::Undone);
        })
    };
    let status_line = match &*status {
        Status::Idle => None,
        Status::Cutting { photo, photos } => Some(format!("Cutting examples from photo {photo} of {photos}…")),
        Status::Reading { done, total } => Some(format!("Reading the examples with the model: {done} of {total}…")),
        Status::Failed(why) => Some(format!("Not calibrated: {why}")),
        Status::Undone => {
            Some("Correction undone: texture estimates of this structure use the model as it is.".to_string())
        }
    };
    html! {
        <Fold class="calibration" heading_id="calibration-heading" title="Calibrate to this structure" testid="calibration">
            if structure_key(&structure).is_empty() {
                <p class="detail" data-testid="calibration-photos">
                    {"Name the structure in the inspection's details: its photos with the marker then tune the texture estimate to it."}
                </p>
            } else {
                <p class="detail" data-testid="calibration-photos">
                    {format!("{photos} {} of “{structure}” kept on this device; each photo with the marker gives up to 50 examples of its texture at a known scale.",
                        if photos == 1 { "inspection" } else { "inspections" })}
                </p>
                <div class="picker">
                    <button type="button" class="button small" data-testid="calibrate" disabled={busy || props.model.is_none() || props.kept.store.is_none()}
                        onclick={on_calibrate}>{"Calibrate to this structure"}</button>
                    if kept_calibration.as_ref().is_some_and(|k| k.correction.is_used()) {
                        <button type="button" class="button small" data-testid="calibration-undo" disabled={busy} onclick={on_undo}>
                            {"Undo the correction"}
                        </button>
                    }
                </div>
            }
            if let Some(line) = status_line {
                <p class="detail" role="status" data-testid="calibration-status">{line}</p>
            }
            if let Some(k) = &*kept_calibration {
                <p class="source" data-testid="calibration-result" data-used={k.correction.is_used().to_string()}
                    data-factor={k.correction.factor.to_string()} data-photos={k.correction.photos.to_string()}>
                    {k.correction.summary()}
                </p>
                if !k.left_out.is_empty() {
                    <ul class="detail" data-testid="calibration-left-out">
                        { for k.left_out.iter().map(|l| html! { <li>{l.clone()}</li> }) }
                    </ul>
                }
            }
        </Fold>
    }
}

/// The correction `k` puts in force for `model`, if it earned its use.
fn applied(k: &KeptCalibration, model: Option<&ModelInfo>) -> Option<AppliedCorrection> {
    AppliedCorrection::of(&k.correction, &k.structure, &model?.name)
}

/// Cuts (or reads back) the examples of the kept inspections `ids` of
/// `structure` and has the worker fit the correction from them.
async fn calibrate(
    store: &Store,
    ids: &[String],
    structure: &str,
    model: &ModelInfo,
    analyser: &Analyser,
    report: Callback<Status>,
) -> Result<KeptCalibration, String> {
    let cutting = report.reform(|(photo, photos)| Status::Cutting { photo, photos });
    let (sets, left_out) = structure_sets(store, ids, structure, model, analyser, &cutting).await?;
    let pixels = js_sys::Array::new();
    let sets: Vec<CalibrationSet> = sets
        .into_iter()
        .map(|(_, mut set)| {
            pixels.push(&js_sys::Uint8Array::from(std::mem::take(&mut set.examples.pixels).as_slice()));
            set
        })
        .collect();
    let sets_json = serde_json::to_string(&sets).map_err(|e| e.to_string())?;
    let progress = report.reform(|(done, total)| Status::Reading { done, total });
    let fields = [
        ("model", JsValue::from_str(&model.url)),
        ("prefer", backend_setting().into()),
        ("sets", sets_json.into()),
        ("pixels", pixels.into()),
    ];
    let answer = analyser.ask(Ask::Calibrate, &fields, Some(progress)).await?;
    let correction: Correction =
        serde_json::from_str(&answer.text).map_err(|e| format!("the calibration answered nonsense ({e})"))?;
    Ok(KeptCalibration { structure: structure.to_owned(), correction, left_out })
}

/// The examples of the kept inspections `ids` of `structure` for `model`,
/// cut now or read back, each with its inspection's id, the marker side it
/// uses now and its ROIs; and the photos that gave none, each with why.
/// `cutting` hears (photo, photos) before each.
pub(super) async fn structure_sets(
    store: &Store,
    ids: &[String],
    structure: &str,
    model: &ModelInfo,
    analyser: &Analyser,
    cutting: &Callback<(usize, usize)>,
) -> Result<(Vec<(String, CalibrationSet)>, Vec<String>), String> {
    let mut sets = Vec::new();
    let mut left_out = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        cutting.emit((i + 1, ids.len()));
        let Some((record, photo)) = store.load(id).await? else { continue };
        if record.analysis.markers.is_empty() {
            left_out.push(format!("{}: no marker was found on it", record.name));
            continue;
        }
        match examples_of(store, id, &record, photo, model, analyser).await {
            Ok(examples) => sets.push((
                id.clone(),
                CalibrationSet { examples, marker_mm: record.marker_mm, rois: record.rois.clone() },
            )),
            Err(why) => left_out.push(format!("{}: {why}", record.name)),
        }
    }
    if sets.is_empty() {
        let why = if left_out.is_empty() { "none of them is kept yet".to_string() } else { left_out.join("; ") };
        return Err(format!("no photo of “{structure}” gives examples ({why})"));
    }
    Ok((sets, left_out))
}

/// The examples of inspection `id` for `model`: as kept, or cut now from
/// its photo by the worker and kept.
async fn examples_of(
    store: &Store,
    id: &str,
    record: &crate::app::inspections::record::Inspection,
    photo: web_sys::Blob,
    model: &ModelInfo,
    analyser: &Analyser,
) -> Result<PhotoExamples, String> {
    if let Some(kept) = store.load_examples(id).await?.filter(|k| k.model == model.url)
        && let Ok(mut examples) = serde_json::from_str::<PhotoExamples>(&kept.json)
    {
        examples.pixels = kept.pixels;
        if examples.is_whole() {
            return Ok(examples);
        }
    }
    let markers = serde_json::to_string(&record.analysis.markers).map_err(|e| e.to_string())?;
    let fields = [
        ("file", JsValue::from(photo)),
        ("markers", markers.into()),
        ("marker_mm", record.marker_mm.into()),
        ("model", JsValue::from_str(&model.url)),
        ("name", JsValue::from_str(&record.photo.name)),
    ];
    let answer = analyser.ask(Ask::Examples, &fields, None).await?;
    let pixels = answer.bytes.ok_or("the worker sent the examples without their pixels")?;
    store.save_examples(id, &model.url, &answer.text, &pixels).await?;
    let mut examples: PhotoExamples =
        serde_json::from_str(&answer.text).map_err(|e| format!("the worker sent unreadable examples ({e})"))?;
    examples.pixels = pixels;
    Ok(examples)
}
