//! The app's side of keeping inspections: opens the store, reopens the
//! inspection that was open on the last visit, saves the open one a moment
//! after each change, and opens, renames and deletes from the list.
//!
//! Saving is debounced (`SAVE_AFTER_MS` after the last change) so that a
//! burst of clicks is one write; a change still waiting is written at once
//! when another inspection takes its place or the page is hidden, so
//! switching inspections or leaving the app loses nothing. A failed save is
//! shown and loses nothing in memory: the next change tries again.

use super::analyser::Analyser;
use super::analysis::now_ms;
use super::inspection::{Inspection, Summary};
use super::inspection_store::{InspectionStore, Store, last_open, remember_open};
use super::state::{Action, AppState};
use gloo_timers::callback::Timeout;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::closure::Closure;
use web_sys::Blob;
use yew::prelude::*;

/// How long after the last change the open inspection is written.
pub const SAVE_AFTER_MS: u32 = 500;

/// What the page needs to show and work the list.
pub struct Kept {
    pub items: Vec<Summary>,
    pub memory_only: Option<AttrValue>,
    pub on_open: Callback<String>,
    pub on_delete: Callback<String>,
    pub on_rename: Callback<String>,
}

/// A save waiting for its moment: the record and, for a new inspection,
/// its photo.
type Pending = Option<(Inspection, Option<Blob>)>;

/// Keeps the open inspection on the device, and the list up to date.
/// `user_chose` is set once the user picked a photo: then the last visit's
/// inspection, still loading, no longer replaces it.
#[hook]
pub fn use_kept_inspections(
    state: &UseReducerHandle<AppState>,
    analyser: Rc<Analyser>,
    next_id: Rc<RefCell<u32>>,
    user_chose: Rc<Cell<bool>>,
) -> Kept {
    let store = use_state(|| None::<Rc<Store>>);
    // The [`content`] of the record as the store holds it: set when one is
    // written or reopened, so a reopened inspection nobody changed is not
    // written again with a new "updated" time.
    let written = use_mut_ref(|| None::<Inspection>);
    // Only a list that differs redraws the app (a first visit reads an empty one).
    let items = use_state_eq(Vec::<Summary>::new);
    let open_job = {
        let (dispatcher, analyser, next_id, written) = (state.dispatcher(), analyser, next_id, written.clone());
        Rc::new(move |record: Inspection, photo: Blob| {
            *written.borrow_mut() = Some(content(&record));
            let job = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            // Remembered now, not at its next save: a reload before then
            // must bring back this one, not the one open before.
            remember_open(Some(&record.id));
            let file = web_sys::File::new_with_blob_sequence(&js_sys::Array::of1(&photo), &record.photo.name);
            dispatcher.dispatch(Action::Reopen { job, record: Rc::new(record), photo, at_ms: now_ms() });
            match file {
                Ok(file) => analyser.submit(job, file),
                Err(e) => dispatcher.dispatch(Action::Failed { id: job, message: super::analysis::describe(&e) }),
            }
        })
    };
    {
        let (store, items, dispatcher, open_job) = (store.clone(), items.clone(), state.dispatcher(), open_job.clone());
        use_effect_with((), move |_| {
            wasm_bindgen_futures::spawn_local(async move {
                let opened = Rc::new(Store::open().await);
                store.set(Some(opened.clone()));
                refresh(&opened, &items, &dispatcher).await;
                let Some(id) = last_open() else { return };
                match opened.load(&id).await {
                    Ok(Some((record, photo))) if !user_chose.get() => open_job(record, photo),
                    Ok(Some(_)) => {}
                    Ok(None) => remember_open(None),
                    Err(e) => dispatcher.dispatch(Action::ShowError(format!("The last inspection could not be reopened: {e}."))),
                }
            });
        });
    }
    use_autosave(state, store.as_ref().cloned(), items.clone(), written);

    let open_id = state.inspection.as_ref().map(|c| c.id.clone());
    let on_open = {
        let (store, dispatcher, open_id) = (store.clone(), state.dispatcher(), open_id.clone());
        Callback::from(move |id: String| {
            let Some(store) = (*store).clone() else { return };
            if open_id.as_deref() == Some(id.as_str()) {
                return;
            }
            let (dispatcher, open_job) = (dispatcher.clone(), open_job.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match store.load(&id).await {
                    Ok(Some((record, photo))) => open_job(record, photo),
                    Ok(None) => dispatcher.dispatch(Action::ShowError("That inspection is no longer on this device.".into())),
                    Err(e) => dispatcher.dispatch(Action::ShowError(format!("The inspection could not be opened: {e}."))),
                }
            });
        })
    };
    let on_delete = {
        let (store, items, dispatcher) = (store.clone(), items.clone(), state.dispatcher());
        Callback::from(move |id: String| {
            let Some(store) = (*store).clone() else { return };
            if open_id.as_deref() == Some(id.as_str()) {
                dispatcher.dispatch(Action::CloseInspection);
                remember_open(None);
            }
            let (items, dispatcher) = (items.clone(), dispatcher.clone());
            wasm_bindgen_futures::spawn_local(async move {
                if let Err(e) = store.delete(&id).await {
                    dispatcher.dispatch(Action::ShowError(format!("The inspection could not be deleted: {e}.")));
                }
                refresh(&store, &items, &dispatcher).await;
            });
        })
    };
    Kept {
        items: (*items).clone(),
        memory_only: store.as_ref().and_then(|s| s.memory_only.clone()).map(AttrValue::from),
        on_open,
        on_delete,
        on_rename: Callback::from(state.dispatcher()).reform(Action::RenameInspection),
    }
}

/// Writes the open inspection `SAVE_AFTER_MS` after its last change.
#[hook]
fn use_autosave(
    state: &UseReducerHandle<AppState>,
    store: Option<Rc<Store>>,
    items: UseStateHandle<Vec<Summary>>,
    written: Rc<RefCell<Option<Inspection>>>,
) {
    let pending = use_mut_ref(Pending::default);
    let timer = use_mut_ref(|| None::<Timeout>);
    // The photo is written once per inspection; then only the record.
    let photo_kept_for = use_mut_ref(|| None::<String>);
    let save = {
        let (store, dispatcher, photo_kept_for, written) = (store.clone(), state.dispatcher(), photo_kept_for.clone(), written.clone());
        Rc::new(move |(mut record, photo): (Inspection, Option<Blob>)| {
            let Some(store) = store.clone() else { return };
            let (dispatcher, items, photo_kept_for, written) = (dispatcher.clone(), items.clone(), photo_kept_for.clone(), written.clone());
            let unstamped = content(&record);
            record.updated_ms = now_ms();
            wasm_bindgen_futures::spawn_local(async move {
                let photo = photo.filter(|_| photo_kept_for.borrow().as_deref() != Some(record.id.as_str()));
                match store.save(&record, photo.as_ref()).await {
                    Ok(()) => {
                        *written.borrow_mut() = Some(unstamped);
                        *photo_kept_for.borrow_mut() = Some(record.id.clone());
                        remember_open(Some(&record.id));
                        refresh(&store, &items, &dispatcher).await;
                    }
                    Err(e) => dispatcher.dispatch(Action::ShowError(format!(
                        "This inspection could not be kept on the device ({e}). Nothing is lost while the page stays open; export it to keep a copy."
                    ))),
                }
            });
        })
    };
    // The record as it would be written, less its time stamp: a change of
    // it is a change worth saving.
    let record = state.inspection_record(0.0);
    let photo = state.inspection.as_ref().filter(|c| !c.photo_kept).map(|c| c.photo.clone());
    {
        let (pending, timer, save) = (pending.clone(), timer.clone(), save.clone());
        use_effect_with((record, store.is_some()), move |(record, ready)| {
            let waiting_other = pending.borrow().as_ref().is_some_and(|(p, _)| record.as_ref().is_none_or(|r| r.id != p.id));
            if waiting_other && let Some(p) = pending.borrow_mut().take() {
                save(p);
            }
            let unchanged = record.as_ref().map(content) == *written.borrow();
            if let (Some(record), true, false) = (record.clone(), *ready, unchanged) {
                *pending.borrow_mut() = Some((record, photo));
                let (pending, save) = (pending.clone(), save.clone());
                *timer.borrow_mut() = Some(Timeout::new(SAVE_AFTER_MS, move || {
                    if let Some(p) = pending.borrow_mut().take() {
                        save(p);
                    }
                }));
            }
        });
    }
    use_flush_when_hidden(pending, save);
}

/// Writes a waiting save at once when the page is hidden or left (a phone
/// switching apps may never come back to run the timer).
#[hook]
fn use_flush_when_hidden(pending: Rc<RefCell<Pending>>, save: Rc<dyn Fn((Inspection, Option<Blob>))>) {
    let save_ref = use_mut_ref(|| save.clone());
    *save_ref.borrow_mut() = save;
    use_effect_with((), move |_| {
        let flush = Closure::<dyn Fn()>::new(move || {
            if let Some(p) = pending.borrow_mut().take() {
                (save_ref.borrow())(p);
            }
        });
        let window = web_sys::window();
        let document = window.as_ref().and_then(|w| w.document());
        if let Some(d) = &document {
            let _ = d.add_event_listener_with_callback("visibilitychange", flush.as_ref().unchecked_ref());
        }
        if let Some(w) = &window {
            let _ = w.add_event_listener_with_callback("pagehide", flush.as_ref().unchecked_ref());
        }
        move || {
            if let Some(d) = &document {
                let _ = d.remove_event_listener_with_callback("visibilitychange", flush.as_ref().unchecked_ref());
            }
            if let Some(w) = &window {
                let _ = w.remove_event_listener_with_callback("pagehide", flush.as_ref().unchecked_ref());
            }
        }
    });
}

/// What a save would change: the record less its time stamp and the times
/// the photo's analysis took (they differ each time it is analysed again).
fn content(record: &Inspection) -> Inspection {
    let mut r = record.clone();
    r.updated_ms = 0.0;
    r.analysis.decode_ms = 0.0;
    r.analysis.detect_ms = 0.0;
    r
}

/// Reads the list again; a failure is shown, the old list stays.
async fn refresh(store: &Store, items: &UseStateHandle<Vec<Summary>>, dispatcher: &UseReducerDispatcher<AppState>) {
    match store.list().await {
        Ok(list) => items.set(list),
        Err(e) => dispatcher.dispatch(Action::ShowError(format!("The kept inspections could not be listed: {e}."))),
    }
}
