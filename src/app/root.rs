//! The app: one screen with the photo controls, the photo with its markers,
//! and the scale they give.

use super::analyser::{Analyser, Reply};
use super::analysis::now_ms;
use super::error_banner::ErrorBanner;
use super::marker_size::MarkerSize;
use super::photo_picker::PhotoPicker;
use super::photo_view::PhotoView;
use super::progress::Progress;
use super::scale_readout::ScaleReadout;
use super::state::{Action, AppState};
use super::texture_readout::TextureReadout;
use crate::marker::MarkerScale;
use super::storage;
use web_sys::File;
use yew::prelude::*;

#[component]
pub fn App() -> Html {
    let state = use_reducer(|| AppState::new(storage::load_marker_mm()));
    let next_id = use_mut_ref(|| 1u32);
    let analyser = {
        let dispatcher = state.dispatcher();
        use_memo((), move |_| {
            Analyser::new(Callback::from(move |reply: Reply| {
                dispatcher.dispatch(match reply {
                    Reply::Progress(id, stage) => Action::Progress { id, stage },
                    Reply::Done(id, analysis, preview) => Action::Done {
                        id,
                        analysis,
                        preview,
                    },
                    Reply::Failed(id, message) => Action::Failed { id, message },
                    Reply::EstimateProgress(id, done, total) => Action::EstimateProgress { id, done, total },
                    Reply::EstimateDone(id, estimate) => Action::EstimateDone { id, estimate },
                    Reply::EstimateFailed(id, message) => Action::EstimateFailed { id, message },
                })
            }))
        })
    };

    let on_file = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        let next_id = next_id.clone();
        Callback::from(move |file: File| {
            let id = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            dispatcher.dispatch(Action::Started {
                id,
                name: file.name(),
                at_ms: now_ms(),
            });
            analyser.submit(id, file);
        })
    };
    let on_estimate = {
        let dispatcher = state.dispatcher();
        let analyser = analyser.clone();
        let next_id = next_id;
        let photo_id = state.photo_id;
        Callback::from(move |()| {
            let id = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            dispatcher.dispatch(Action::EstimateStarted { id });
            analyser.estimate(id, photo_id);
        })
    };
    let on_cancel = {
        let analyser = analyser.clone();
        Callback::from(move |id: u32| analyser.cancel_estimate(id))
    };
    let marker_px_per_mm = state.photo.as_ref().and_then(|p| {
        p.primary_marker().map(|i| MarkerScale::from_corners(&p.analysis.markers[i].corners, state.marker_mm).px_per_mm)
    });
    let on_marker_mm = Callback::from(state.dispatcher()).reform(Action::MarkerMmInput);
    let on_dismiss = Callback::from(state.dispatcher()).reform(|_: ()| Action::DismissError);

    html! {
        <>
            <header class="bar">
                <h1>{"LISE"}<span class="tagline">{"scale from a marker"}</span></h1>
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
                        <PhotoView photo={photo.clone()} primary={photo.primary_marker()} />
                        <div class="readouts">
                            <ScaleReadout photo={photo.clone()} marker_mm={state.marker_mm} />
                            <TextureReadout texture={state.texture.clone()} {marker_px_per_mm} {on_estimate} {on_cancel} />
                        </div>
                    </div>
                } else {
                    <section class="card intro">
                        <h2>{"Start with a photo"}</h2>
                        <p>{"Photograph the surface with a printed ArUco or AprilTag marker on it, or choose a photo you took earlier. The marker is found in the photo and gives its scale in pixels per millimetre."}</p>
                        <p>{"Everything runs in this browser: the photo is not uploaded anywhere."}</p>
                    </section>
                }
            </main>
        </>
    }
}
