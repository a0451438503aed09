//! The app: one screen with the photo controls, the photo with its markers,
//! and the scale they give.

use super::defect_history::{DefectHistory, Kept};
use super::error_banner::ErrorBanner;
use super::marker_size::MarkerSize;
use super::model_panel::ModelPanel;
use super::photo_picker::PhotoPicker;
use super::photo_view::PhotoView;
use super::progress::Progress;
use super::roi_table::RoiTable;
use super::scale_readout::ScaleReadout;
use super::site_calibration::SiteCalibration;
use super::site_tuning::SiteTuning;
use super::texture_readout::TextureReadout;
use super::toolbar::{Toolbar, ZOOM_STEP};
use crate::app::inspections::backup_panel::BackupPanel;
use crate::app::inspections::details::InspectionDetails;
use crate::app::inspections::keeper::use_kept_inspections;
use crate::app::inspections::list::InspectionList;
use crate::app::inspections::record::PendingPhoto;
use crate::app::inspections::site::known_structures;
use crate::app::model_store::{self, BUNDLED_MODEL, BUNDLED_NAME};
use crate::app::photo_analysis::{local_date_time, now_ms};
use crate::app::photo_objects::{PhotoObjects, SharedPhotoObjects};
use crate::app::state::{Action, AppState, Texture, Tool, parse_mm};
use crate::app::storage;
use crate::app::worker_client::{Analyser, Reply};
use wasm_bindgen::JsCast;
use web_sys::File;
use yew::prelude::*;

#[component]
pub fn App() -> Html {
    let state = use_reducer(|| AppState::new(storage::load_marker_mm()));
    let next_id = use_mut_ref(|| 1u32);
    // The files and previews of the photos in play, by analysis id: the
    // shown photo's file is read again at full resolution for a deep zoom.
    let objects: SharedPhotoObjects = use_mut_ref(PhotoObjects::default);
    let analyser = {
        let dispatcher = state.dispatcher();
        let objects = objects.clone();
        use_memo((), move |_| {
            Analyser::new(Callback::from(move |reply: Reply| {
                dispatcher.dispatch(match reply {
                    Reply::Progress(id, stage) => Action::Progress { id, stage },
                    Reply::Done(id, analysis, preview) => {
                        if let Some(preview) = preview {
                            objects.borrow_mut().set_preview(id, preview);
                        }
                        Action::Done { id, analysis }
                    }
                    Reply::Failed(id, message) => Action::Failed { id, message },
                    Reply::EstimateProgress(id, done, total) => Action::EstimateProgress { id, done, total },
                    Reply::EstimateDone(id, estimate) => Action::EstimateDone { id, estimate: Box::new(estimate) },
                    Reply::EstimateFailed(id, message) => Action::EstimateFailed { id, message },
                    Reply::Model(model) => {
                        model_store::remember(&model);
                        Action::Model(model)
                    }
                    Reply::ModelFailed { imported: false, message, .. } => Action::ModelUnavailable(message),
                    Reply::ModelFailed { name, url, message, .. } => {
                        if model_store::remembered().is_some_and(|(kept, _)| kept == url) {
                            // The model chosen on an earlier visit is gone:
                            // not a refused import, so not its message.
                            model_store::forget();
                            let message = message.trim().trim_end_matches('.');
                            Action::ShowError(format!(
                                "The imported model “{name}” could not be read from this device ({message}); the bundled model is used."
                            ))
                        } else {
                            Action::ModelRefused { name, message }
                        }
                    }
                })
            }))
        })
    };

    // Set once a photo is chosen: the last visit's inspection, if it is
    // still loading, then stays closed.
    let user_chose = use_memo((), |_| std::cell::Cell::new(false));
    let kept = use_kept_inspections(&state, analyser.clone(), next_id.clone(), user_chose.clone(), objects.clone());
    let on_file = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        let next_id = next_id.clone();
        let objects = objects.clone();
        Callback::from(move |file: File| {
            user_chose.set(true);
            let id = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            objects.borrow_mut().add_file(id, file.clone());
            let at_ms = now_ms();
            dispatcher.dispatch(Action::Started { id, name: file.name(), at_ms });
            dispatcher.dispatch(Action::PhotoFile(PendingPhoto {
                job: id,
                bytes: file.size() as u64,
                mime: file.type_(),
                local_time: local_date_time(at_ms),
            }));
            analyser.submit(id, file);
        })
    };
    let shown = state.photo.is_some().then_some(state.photo_id);
    {
        // A new photo shown, or none: the previews of the others are closed.
        let objects = objects.clone();
        use_effect_with(shown, move |shown| objects.borrow_mut().show(*shown));
    }
    // The absolute URL of the model the texture estimates use: the bundled
    // one until a model is described. Resolved once per model, not on every
    // render: resolving it against the page's base costs more than the rest
    // of a render.
    let estimate_url = use_memo(state.estimate_model().map(|m| m.url.clone()), |url| {
        url.clone().unwrap_or_else(|| model_store::app_url(BUNDLED_MODEL))
    });
    let on_estimate = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        let photo_id = state.photo_id;
        let model_url = (*estimate_url).clone();
        Callback::from(move |()| {
            let id = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            dispatcher.dispatch(Action::EstimateStarted { id });
            analyser.estimate(id, photo_id, model_url.clone());
        })
    };
    {
        // The model started as soon as a photo is shown (and again when the
        // structure's model changes), so that the button finds it ready.
        let shown_photo = state.photo.is_some().then_some(state.photo_id);
        let analyser = analyser.clone();
        let dispatcher = state.dispatcher();
        use_effect_with((shown_photo, (*estimate_url).clone()), move |(photo, url)| {
            if let Some(photo) = *photo {
                let url = url.clone();
                wasm_bindgen_futures::spawn_local(async move {
                    // A failed start is reported by the estimate that needs it.
                    if let Ok(ready) = analyser.warm(photo, &url).await {
                        dispatcher.dispatch(Action::EngineReady(ready));
                    }
                });
            }
        });
    }
    let engine = state.engine_ready(&estimate_url).map(|e| (AttrValue::from(e.backend.clone()), e.started_ms));
    let on_cancel = {
        let analyser = analyser.clone();
        Callback::from(move |id: u32| analyser.cancel_estimate(id))
    };
    let marker_px_per_mm = state.marker_scale().map(|s| s.px_per_mm);
    let tilt = state.texture_tilt();
    use_keyboard_shortcuts(state.dispatcher());
    {
        // The worker describes the bundled model, then the imported model the
        // user chose on an earlier visit, if any. In a task of its own after
        // the first render: starting the worker there would lengthen the
        // page's first long task. (Waiting for the page to be idle as well
        // was measured: no better for Lighthouse's blocking time, BENCHMARKS.md.)
        let analyser = analyser.clone();
        use_effect_with((), move |_| {
            gloo_timers::callback::Timeout::new(0, move || {
                describe_bundled_model(&analyser);
                if let Some((url, name)) = model_store::remembered() {
                    analyser.describe_model(&url, &name, true);
                }
            })
            .forget();
        });
    }
    let on_import = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        Callback::from(move |file: File| {
            let (dispatcher, analyser) = (dispatcher.clone(), analyser.clone());
            wasm_bindgen_futures::spawn_local(async move {
                let name = file.name();
                match crate::app::photo_analysis::read_bytes(&file).await {
                    Ok(bytes) => analyser.import_model(&name, &bytes),
                    Err(message) => dispatcher.dispatch(Action::ModelRefused { name, message }),
                }
            });
        })
    };
    let on_bundled = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        Callback::from(move |()| {
            model_store::forget();
            dispatcher.dispatch(Action::UseBundled);
            describe_bundled_model(&analyser);
        })
    };
    let on_action = Callback::from(state.dispatcher());
    let on_choose = Callback::from(state.dispatcher()).reform(Action::ChooseScale);
    let on_reference_mm = Callback::from(state.dispatcher()).reform(Action::ReferenceMm);
    let on_delete = Callback::from(state.dispatcher()).reform(Action::DeleteRoi);
    let on_select = Callback::from(state.dispatcher()).reform(Action::SelectRow);
    let on_site = Callback::from(state.dispatcher()).reform(Action::EditSite);
    let texture_done = match &state.texture {
        Texture::Done { estimate, .. } => Some(estimate.clone()),
        _ => None,
    };
    let (source, preview) = match shown {
        Some(id) => (objects.borrow().file(id), objects.borrow().preview(id)),
        None => (None, None),
    };
    let on_marker_mm = {
        let dispatcher = state.dispatcher();
        Callback::from(move |text: String| {
            // Kept for the next visit, as typed: a reopened inspection's
            // marker side is not the user's new default.
            if let Some(mm) = parse_mm(&text) {
                storage::save_marker_mm(mm);
            }
            dispatcher.dispatch(Action::MarkerMmInput(text));
        })
    };
    let on_dismiss = Callback::from(state.dispatcher()).reform(|_: ()| Action::DismissError);
    let history_kept = Kept { store: kept.store.clone(), items: kept.items.clone() };
    let on_correction = Callback::from(state.dispatcher()).reform(Action::Correction);
    let on_tuned = Callback::from(state.dispatcher()).reform(Action::Tuned);

    html! {
        <>
            <header class="bar">
                <h1>{"LISE"}<span class="tagline">{"scale and size from a photo"}</span></h1>
            </header>
            <main id="main">
                <section class="card controls" aria-label="Photo and marker">
                    <PhotoPicker {on_file} />
                    <MarkerSize
                        text={AttrValue::from(state.marker_mm_text.clone())}
                        valid={state.marker_mm_valid()}
                        in_use_mm={state.marker_mm}
                        on_input={on_marker_mm}
                    />
                </section>
                <Progress job={state.job.clone()} />
                if let Some(message) = &state.error {
                    <ErrorBanner
                        message={AttrValue::from(message.clone())}
                        kept_earlier={state.photo.is_some()}
                        {on_dismiss}
                    />
                }
                if let Some(photo) = &state.photo {
                    <div class="results">
                        <div class="workspace">
                            <Toolbar drawing={state.drawing.clone()} view={state.view} on_action={on_action.clone()} />
                            <PhotoView photo={photo.clone()} preview={preview.clone()} primary={photo.primary_marker()}
                                drawing={state.drawing.clone()} view={state.view} texture={texture_done}
                                source={source.clone()} {on_action} />
                        </div>
                        <div class="readouts">
                            <ScaleReadout photo={photo.clone()} marker_mm={state.marker_mm} />
                            <TextureReadout texture={state.texture.clone()} {marker_px_per_mm} {tilt} {engine} {on_estimate} {on_cancel} />
                            <RoiTable state={state.clone()} photo_file={source} {preview} kept={history_kept.clone()} {on_choose} {on_reference_mm}
                                {on_delete} {on_select} />
                            <DefectHistory state={state.clone()} kept={history_kept.clone()} />
                            if let Some(current) = &state.inspection {
                                <InspectionDetails name={AttrValue::from(current.name.clone())} site={current.site.clone()}
                                    created_ms={current.created_ms} known_structures={known_structures(&kept.items)}
                                    on_rename={kept.on_rename.clone()} on_site={on_site} />
                                <SiteCalibration structure={AttrValue::from(current.site.structure.clone())}
                                    kept={history_kept.clone()} model={state.model.clone()} analyser={analyser.clone()}
                                    {on_correction} />
                                <SiteTuning structure={AttrValue::from(current.site.structure.clone())}
                                    kept={history_kept.clone()} model={state.model.clone()} analyser={analyser.clone()}
                                    {on_tuned} />
                            }
                        </div>
                    </div>
                } else {
                    <section class="card intro">
                        <h2>{"Start with a photo"}</h2>
                        <p>{"Photograph the surface with a printed ArUco or AprilTag marker on it, or choose a photo you took earlier. The marker is found in the photo and gives its scale in pixels per millimetre."}</p>
                        <p>{"Everything runs in this browser: the photo is not uploaded anywhere."}</p>
                    </section>
                }
                // Below the photo, so that its text arriving late never moves it.
                <ModelPanel model={state.model.clone()} {on_import} {on_bundled} />
                // At the very foot, after the model card: the list arriving late
                // moves nothing, neither the photo nor the page's first view.
                <InspectionList items={kept.items.clone()} open={state.inspection.as_ref().map(|c| c.id.clone())}
                    on_open={kept.on_open} on_delete={kept.on_delete} memory_only={kept.memory_only} />
                // Once the model card above has its text (or something else
                // moved the page already): appearing in the first view and
                // then moving down would be a layout shift.
                if let Some(store) = kept.store.clone().filter(|_| backup_may_show(&state, &kept.items)) {
                    <BackupPanel {store} count={kept.items.len()} on_restored={kept.on_restored.clone()} />
                }
            </main>
        </>
    }
}

/// Whether the cards above the backup card are settled: the model's
/// description arrived, or an error, a photo or a kept inspection changed
/// the page since its first view.
fn backup_may_show(state: &AppState, items: &[crate::app::inspections::record::Summary]) -> bool {
    state.model.is_some() || state.error.is_some() || state.photo.is_some() || !items.is_empty()
}

/// The drawing tools' keys on the whole page, except while typing in a
/// field: a tool's letter (V for select), Enter to finish, Escape to cancel,
/// Delete or Backspace to remove the selected shape, + − 0 to zoom in, out
/// and to fit, Ctrl+Z and Ctrl+Shift+Z (or Ctrl+Y) to undo and redo.
#[hook]
fn use_keyboard_shortcuts(dispatcher: yew::UseReducerDispatcher<AppState>) {
    use_effect_with((), move |_| {
        let listener = gloo_events_listener(move |e: web_sys::KeyboardEvent| {
            let typing = e
                .target()
                .and_then(|t| t.dyn_into::<web_sys::Element>().ok())
                .is_some_and(|el| matches!(el.tag_name().as_str(), "INPUT" | "TEXTAREA" | "SELECT"));
            if typing || e.alt_key() || e.meta_key() || e.default_prevented() {
                return;
            }
            let key = e.key().to_lowercase();
            let action = match (e.ctrl_key(), key.as_str()) {
                (true, "z") if e.shift_key() => Some(Action::Redo),
                (true, "z") => Some(Action::Undo),
                (true, "y") => Some(Action::Redo),
                (false, "enter") => Some(Action::Finish),
                (false, "escape") => Some(Action::Escape),
                (false, "delete" | "backspace") => Some(Action::DeleteSelected),
                (false, "v") => Some(Action::Tool(None)),
                (false, "+" | "=") => Some(Action::ZoomBy(ZOOM_STEP)),
                (false, "-") => Some(Action::ZoomBy(1.0 / ZOOM_STEP)),
                (false, "0") => Some(Action::FitView),
                (false, k) => Tool::ALL.iter().find(|t| t.key().1 == k).map(|&t| Action::Tool(Some(t))),
                _ => None,
            };
            if let Some(action) = action {
                e.prevent_default();
                dispatcher.dispatch(action);
            }
        });
        move || drop(listener)
    });
}

/// A `keydown` listener on the document, removed when dropped.
fn gloo_events_listener(f: impl FnMut(web_sys::KeyboardEvent) + 'static) -> impl Drop {
    struct Listener(Option<web_sys::Document>, wasm_bindgen::closure::Closure<dyn FnMut(web_sys::KeyboardEvent)>);
    impl Drop for Listener {
        fn drop(&mut self) {
            if let Some(d) = &self.0 {
                let _ = d.remove_event_listener_with_callback("keydown", self.1.as_ref().unchecked_ref());
            }
        }
    }
    let closure = wasm_bindgen::closure::Closure::<dyn FnMut(web_sys::KeyboardEvent)>::new(f);
    let document = web_sys::window().and_then(|w| w.document());
    if let Some(d) = &document {
        let _ = d.add_event_listener_with_callback("keydown", closure.as_ref().unchecked_ref());
    }
    Listener(document, closure)
}

/// Asks the worker what the bundled model is.
fn describe_bundled_model(analyser: &Analyser) {
    analyser.describe_model(&model_store::app_url(BUNDLED_MODEL), BUNDLED_NAME, false);
}
