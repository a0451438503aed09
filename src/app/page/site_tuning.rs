//! Tuning the texture model to the open inspection's structure: the same
//! examples the calibration cuts, read by the model up to its last layer in
//! the worker (one photo at a time, each photo's features kept on the
//! device as they come, so a reload resumes where it stopped), then the last
//! layer fitted on them and checked on each photo left out in turn
//! ([`crate::tune`]). A tuning that earns its use is kept on the
//! device as a model file of its own, used for that structure's estimates,
//! named in each, and exportable; any other leaves the model as it was.

use super::defect_history::Kept;
use super::fold::Fold;
use super::site_calibration::structure_sets;
use crate::app::inspections::Store;
use crate::app::inspections::site::structure_key;
use crate::app::inspections::store::{InspectionStore, KeptExamples};
use crate::app::model_cache::tuned_path;
use crate::app::model_store::app_url;
use crate::app::protocol::{Ask, ModelInfo};
use crate::app::storage::{self, KeptTuning};
use crate::app::worker_client::Analyser;
use crate::tune::{PhotoFeatures, TuneSpec, TuneSummary};
use std::cell::Cell;
use std::rc::Rc;
use wasm_bindgen::JsValue;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct SiteTuningProps {
    /// The open inspection's structure, as named.
    pub structure: AttrValue,
    pub kept: Kept,
    /// The model in use (the one tuned from); `None` while its description loads.
    pub model: Option<ModelInfo>,
    pub analyser: Rc<Analyser>,
    /// The tuned model to estimate this structure with from now on (`None`:
    /// the model in use, as it is).
    pub on_tuned: Callback<Option<ModelInfo>>,
}

/// Where a tuning is.
#[derive(Debug, Clone, PartialEq)]
enum Status {
    Idle,
    Cutting { photo: usize, photos: usize },
    Reading { photo: usize, photos: usize, kept: usize },
    Fitting { done: usize, total: usize },
    Failed(String),
    Cancelled,
    Undone,
}

/// Everything a tuning run reports to.
#[derive(Clone)]
struct Run {
    status: UseStateHandle<Status>,
    kept_tuning: UseStateHandle<Option<KeptTuning>>,
    /// Photos whose features were kept from before, in the last run.
    reused: UseStateHandle<Option<usize>>,
    on_tuned: Callback<Option<ModelInfo>>,
    cancelled: Rc<Cell<bool>>,
    store: Rc<Store>,
    ids: Vec<String>,
    structure: String,
    model: ModelInfo,
    analyser: Rc<Analyser>,
}

#[component]
pub fn SiteTuning(props: &SiteTuningProps) -> Html {
    let structure = props.structure.to_string();
    let model_url = props.model.as_ref().map(|m| m.url.clone()).unwrap_or_default();
    let status = use_state(|| Status::Idle);
    let kept_tuning = use_state(|| None::<KeptTuning>);
    let reused = use_state(|| None::<usize>);
    let cancelled = use_memo((), |_| Cell::new(false));
    let run = {
        let ids: Vec<String> = props.kept.all_of_structure(&structure).map(|i| i.id.clone()).collect();
        match (props.kept.store.clone(), props.model.clone()) {
            (Some(store), Some(model)) => Some(Run {
                status: status.clone(),
                kept_tuning: kept_tuning.clone(),
                reused: reused.clone(),
                on_tuned: props.on_tuned.clone(),
                cancelled: cancelled.clone(),
                store,
                ids,
                structure: structure.clone(),
                model,
                analyser: props.analyser.clone(),
            }),
            _ => None,
        }
    };
    {
        // The structure's tuning of this model, as kept, is in force; one
        // under way when the page was left resumes.
        let (kept_tuning, on_tuned, status) = (kept_tuning.clone(), props.on_tuned.clone(), status.clone());
        let run = run.clone();
        let photos_known = props.kept.items.len();
        use_effect_with((structure_key(&structure), model_url.clone(), photos_known > 0), move |(key, url, listed)| {
            let found = if key.is_empty() || url.is_empty() { None } else { storage::tuning(key, url) };
            on_tuned.emit(found.as_ref().and_then(|k| k.model.clone()));
            kept_tuning.set(found);
            status.set(Status::Idle);
            let under_way = storage::tuning_under_way()
                .is_some_and(|(s, u)| !key.is_empty() && structure_key(&s) == *key && u == *url);
            if under_way
                && *listed
                && let Some(run) = run
            {
                start(run);
            }
        });
    }
    let photos = props.kept.all_of_structure(&structure).count();
    let busy = matches!(*status, Status::Cutting { .. } | Status::Reading { .. } | Status::Fitting { .. });
    let on_tune = {
        let run = run.clone();
        Callback::from(move |_: MouseEvent| {
            if let Some(run) = run.clone() {
                start(run);
            }
        })
    };
    let on_cancel = {
        let cancelled = cancelled.clone();
        Callback::from(move |_: MouseEvent| cancelled.set(true))
    };
    let on_undo = {
        let (status, kept_tuning, on_tuned) = (status.clone(), kept_tuning.clone(), props.on_tuned.clone());
        let (structure, url) = (structure.clone(), model_url.clone());
        Callback::from(move |_: MouseEvent| {
            storage::keep_tuning(&structure, &url, None);
            kept_tuning.set(None);
            on_tuned.emit(None);
            status.set(Status::Undone);
        })
    };
    let tuned_model = kept_tuning.as_ref().and_then(|k| k.model.clone());
    let on_export = {
        let status = status.clone();
        let tuned_model = tuned_model.clone();
        Callback::from(move |_: MouseEvent| {
            let (Some(model), status) = (tuned_model.clone(), status.clone()) else { return };
            wasm_bindgen_futures::spawn_local(async move {
                match crate::app::model_cache::cached_bytes(&model.url).await {
                    Some(bytes) => export(&model.name, &bytes),
                    None => status.set(Status::Failed("the tuned model is no longer kept on this device".into())),
                }
            });
        })
    };
    let status_line = match &*status {
        Status::Idle => None,
        Status::Cutting { photo, photos } => Some(format!("Cutting examples from photo {photo} of {photos}…")),
        Status::Reading { photo, photos, kept } => Some(format!(
            "Reading the examples of photo {photo} of {photos} with the model{}…",
            if *kept > 0 { format!(" ({kept} read before, kept)") } else { String::new() }
        )),
        Status::Fitting { done, total } => Some(format!("Fitting the last layer: {done} of {total} fits…")),
        Status::Failed(why) => Some(format!("Not tuned: {why}")),
        Status::Cancelled => Some("Tuning cancelled: the model in use is unchanged.".to_string()),
        Status::Undone => {
            Some("Tuned model set aside: texture estimates of this structure use the model as it is.".to_string())
        }
    };
    let progress = match &*status {
        Status::Reading { photo, photos, .. } => Some((*photo as f64 - 1.0) / (*photos as f64 + 1.0)),
        Status::Fitting { done, total } => {
            let photos = total.saturating_sub(1) as f64;
            Some((photos + *done as f64 / (*total).max(1) as f64) / (photos + 1.0))
        }
        _ => None,
    };
    html! {
        <Fold class="tuning" heading_id="tuning-heading" title="Tune the model to this structure" testid="tuning">
            if structure_key(&structure).is_empty() {
                <p class="detail">{"Name the structure in the inspection's details to tune the model to it."}</p>
            } else {
                <p class="detail" data-testid="tuning-photos">
                    {format!("Trains the model's last layer on the examples of the {photos} {} of “{structure}”, and uses it for this structure only if it reads each photo, left out in turn, better.",
                        if photos == 1 { "inspection" } else { "inspections" })}
                </p>
                <div class="picker">
                    <button type="button" class="button small" data-testid="tune" disabled={busy || run.is_none()}
                        onclick={on_tune}>{"Tune the model"}</button>
                    if busy {
                        <button type="button" class="button small" data-testid="tune-cancel" onclick={on_cancel}>{"Cancel"}</button>
                    }
                    if tuned_model.is_some() && !busy {
                        <button type="button" class="button small" data-testid="tune-export" onclick={on_export}>{"Export the tuned model"}</button>
                        <button type="button" class="button small" data-testid="tune-undo" onclick={on_undo}>{"Stop using it"}</button>
                    }
                </div>
            }
            if let Some(share) = progress {
                <progress data-testid="tune-progress" max="1" value={share.to_string()} />
            }
            if let Some(line) = status_line {
                <p class="detail" role="status" data-testid="tune-status">{line}</p>
            }
            if let Some(k) = &*kept_tuning {
                <p class="source" data-testid="tune-result" data-used={k.model.is_some().to_string()}
                    data-photos={k.summary.photos.to_string()} data-error-before={k.summary.error_before.to_string()}
                    data-error-after={k.summary.error_after.map(|e| e.to_string()).unwrap_or_default()}
                    data-reused={reused.map(|r| r.to_string()).unwrap_or_default()}
                    data-model={k.model.as_ref().map(|m| m.name.clone()).unwrap_or_default()}>
                    {k.summary.sentence()}
                </p>
                if !k.left_out.is_empty() {
                    <ul class="detail" data-testid="tune-left-out">
                        { for k.left_out.iter().map(|l| html! { <li>{l.clone()}</li> }) }
                    </ul>
                }
            }
        </Fold>
    }
}

/// Starts `run`, remembered as under way until it ends, so that a reload
/// resumes it.
fn start(run: Run) {
    run.cancelled.set(false);
    storage::mark_tuning_under_way(Some((&run.structure, &run.model.url)));
    wasm_bindgen_futures::spawn_local(async move {
        let result = tune(&run).await;
        storage::mark_tuning_under_way(None);
        match result {
            Ok(Some(tuning)) => {
                if !storage::keep_tuning(&run.structure, &run.model.url, Some(&tuning)) {
                    web_sys::console::warn_1(&"lise: the tuning could not be kept for later visits".into());
                }
                run.on_tuned.emit(tuning.model.clone());
                run.kept_tuning.set(Some(tuning));
                run.status.set(Status::Idle);
            }
            Ok(None) => run.status.set(Status::Cancelled),
            Err(message) => run.status.set(Status::Failed(message)),
        }
    });
}

/// The structure's examples read by the model (features kept from before
/// used again), the last layer fitted, and the tuned model kept on the
/// device when it earned its use; `None` when cancelled.
async fn tune(run: &Run) -> Result<Option<KeptTuning>, String> {
    let cutting = reporter(&run.status, |(photo, photos)| Status::Cutting { photo, photos });
    let (sets, left_out) =
        structure_sets(&run.store, &run.ids, &run.structure, &run.model, &run.analyser, &cutting).await?;
    let tag = format!("{}\n{}", run.model.url, TuneSpec::default().features_tag());
    let (mut features, rows, mut kept) = (Vec::<PhotoFeatures>::new(), js_sys::Array::new(), 0);
    let photos = sets.len();
    for (i, (id, mut set)) in sets.into_iter().enumerate() {
        if run.cancelled.get() {
            return Ok(None);
        }
        run.status.set(Status::Reading { photo: i + 1, photos, kept });
        let reusable = run.store.load_features(&id).await?.filter(|k| k.model == tag);
        if let Some(k) = reusable
            && let Ok(f) = serde_json::from_str::<PhotoFeatures>(&k.json)
        {
            features.push(f);
            rows.push(&js_sys::Uint8Array::from(k.pixels.as_slice()));
            kept += 1;
            continue;
        }
        let pixels = js_sys::Uint8Array::from(std::mem::take(&mut set.examples.pixels).as_slice());
        let fields = [
            ("model", JsValue::from_str(&run.model.url)),
            ("set", serde_json::to_string(&set).map_err(|e| e.to_string())?.into()),
            ("pixels", pixels.into()),
        ];
        let answer = run.analyser.ask(Ask::Features, &fields, None).await?;
        let bytes = answer.bytes.ok_or("the worker sent the features without their rows")?;
        let f: PhotoFeatures =
            serde_json::from_str(&answer.text).map_err(|e| format!("the worker sent unreadable features ({e})"))?;
        run.store
            .save_features(&id, &KeptExamples { model: tag.clone(), json: answer.text, pixels: bytes.clone() })
            .await?;
        features.push(f);
        rows.push(&js_sys::Uint8Array::from(bytes.as_slice()));
    }
    run.reused.set(Some(kept));
    if run.cancelled.get() {
        return Ok(None);
    }
    run.status.set(Status::Fitting { done: 0, total: features.len() + 1 });
    let progress = reporter(&run.status, |(done, total)| Status::Fitting { done, total });
    let fields = [
        ("model", JsValue::from_str(&run.model.url)),
        ("name", JsValue::from_str(&run.model.name)),
        ("structure", JsValue::from_str(&run.structure)),
        ("features", serde_json::to_string(&features).map_err(|e| e.to_string())?.into()),
        ("rows", rows.into()),
    ];
    let answer = run.analyser.ask(Ask::Tune, &fields, Some(progress)).await?;
    if run.cancelled.get() {
        return Ok(None);
    }
    let summary: TuneSummary =
        serde_json::from_str(&answer.text).map_err(|e| format!("the tuning answered nonsense ({e})"))?;
    let model = match answer.bytes {
        Some(bytes) if summary.is_used() => Some(keep_tuned(run, &bytes).await?),
        _ => None,
    };
    Ok(Some(KeptTuning { structure: run.structure.clone(), summary, model, left_out }))
}

/// Keeps the tuned model file `bytes` on the device (checked in full by the
/// worker, as an import is), replacing the structure's tuned model before.
async fn keep_tuned(run: &Run, bytes: &[u8]) -> Result<ModelInfo, String> {
    let url = app_url(&tuned_path(&structure_key(&run.structure), bytes));
    let name = tuned_name(&run.model.name, &run.structure);
    let fields = [
        ("model", JsValue::from_str(&url)),
        ("name", JsValue::from_str(&name)),
        ("bytes", js_sys::Uint8Array::from(bytes).into()),
    ];
    let answer = run.analyser.ask(Ask::ModelImport, &fields, None).await?;
    serde_json::from_str(&answer.text).map_err(|e| format!("the worker described the tuned model wrongly ({e})"))
}

/// A callback that sets `status` to what `f` makes of each value.
fn reporter<T: 'static>(status: &UseStateHandle<Status>, f: impl Fn(T) -> Status + 'static) -> Callback<T> {
    let status = status.clone();
    Callback::from(move |v| status.set(f(v)))
}

/// "demo-Car-park-B.lise" for demo.lise tuned to “Car park B”.
fn tuned_name(model: &str, structure: &str) -> String {
    let stem = model.strip_suffix(".lise").unwrap_or(model);
    crate::app::download::file_name(&format!("{stem}-{structure}.lise"))
}

/// Saves the tuned model file through the browser's download.
fn export(name: &str, bytes: &[u8]) {
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("application/octet-stream");
    if let Ok(blob) = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options) {
        crate::app::download::download_blob(name, &blob);
    }
}
