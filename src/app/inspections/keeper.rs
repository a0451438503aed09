//! The app's side of keeping inspections: opens the store, reopens the
//! inspection that was open on the last visit, saves the open one as soon
//! as it changes, and opens, renames and deletes from the list.
//!
//! Each change is written at once, one write at a time (see
//! [`use_autosave`]), so a crash or a closed tab loses at most the write
//! under way. A failed save is shown and loses nothing in memory: the next
//! change tries again.

use super::Store;
use super::record::{Inspection, Summary};
use super::store::InspectionStore;
use crate::app::photo_analysis::now_ms;
use crate::app::photo_objects::SharedPhotoObjects;
use crate::app::state::{Action, AppState};
use crate::app::storage::{last_open, remember_open};
use crate::app::worker_client::Analyser;
use std::cell::{Cell, RefCell};
use std::rc::Rc;
use web_sys::Blob;
use yew::prelude::*;

/// What the page needs to show and work the list.
pub struct Kept {
    /// The store, once open.
    pub store: Option<Rc<Store>>,
    pub items: Vec<Summary>,
    pub memory_only: Option<AttrValue>,
    pub on_open: Callback<String>,
    pub on_delete: Callback<String>,
    pub on_rename: Callback<String>,
    /// A backup was restored: the ids whose device version it replaced.
    pub on_restored: Callback<Vec<String>>,
}

/// Keeps the open inspection on the device, and the list up to date.
/// `user_chose` is set once the user picked a photo: then the last visit's
/// inspection, still loading, no longer replaces it. A reopened photo's
/// file goes into `objects` under its analysis id, as a chosen one does.
#[hook]
pub fn use_kept_inspections(
    state: &UseReducerHandle<AppState>,
    analyser: Rc<Analyser>,
    next_id: Rc<RefCell<u32>>,
    user_chose: Rc<Cell<bool>>,
    objects: SharedPhotoObjects,
) -> Kept {
    let store = use_state(|| None::<Rc<Store>>);
    // The [`Inspection::content`] of the record as the store holds it: set when one is
    // written or reopened, so a reopened inspection nobody changed is not
    // written again with a new "updated" time.
    let written = use_mut_ref(|| None::<Inspection>);
    // Only a list that differs redraws the app (a first visit reads an empty one).
    let items = use_state_eq(Vec::<Summary>::new);
    let open_job = {
        let (dispatcher, analyser, next_id, written, objects) =
            (state.dispatcher(), analyser, next_id, written.clone(), objects.clone());
        Rc::new(move |record: Inspection, photo: Blob| {
            *written.borrow_mut() = Some(record.content());
            let job = {
                let mut n = next_id.borrow_mut();
                *n += 1;
                *n
            };
            // Remembered now, not at its next save: a reload before then
            // must bring back this one, not the one open before.
            remember_open(Some(&record.id));
            let file = web_sys::File::new_with_blob_sequence(&js_sys::Array::of1(&photo), &record.photo.name);
            dispatcher.dispatch(Action::Reopen { job, record: Rc::new(record), at_ms: now_ms() });
            match file {
                Ok(file) => {
                    objects.borrow_mut().add_file(job, file.clone());
                    analyser.submit(job, file)
                }
                Err(e) => {
                    dispatcher.dispatch(Action::Failed { id: job, message: crate::app::photo_analysis::describe(&e) })
                }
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
                    Err(e) => dispatcher
                        .dispatch(Action::ShowError(format!("The last inspection could not be reopened: {e}."))),
                }
            });
        });
    }
    use_autosave(state, store.as_ref().cloned(), items.clone(), written, objects);

    let open_id = state.inspection.as_ref().map(|c| c.id.clone());
    let on_open = {
        let (store, dispatcher, open_id, open_job) =
            (store.clone(), state.dispatcher(), open_id.clone(), open_job.clone());
        Callback::from(move |id: String| {
            let Some(store) = (*store).clone() else { return };
            if open_id.as_deref() == Some(id.as_str()) {
                return;
            }
            let (dispatcher, open_job) = (dispatcher.clone(), open_job.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match store.load(&id).await {
                    Ok(Some((record, photo))) => open_job(record, photo),
                    Ok(None) => {
                        dispatcher.dispatch(Action::ShowError("That inspection is no longer on this device.".into()))
                    }
                    Err(e) => {
                        dispatcher.dispatch(Action::ShowError(format!("The inspection could not be opened: {e}.")))
                    }
                }
            });
        })
    };
    let on_restored = {
        let (store, items, dispatcher, open_job, open_id) =
            (store.clone(), items.clone(), state.dispatcher(), open_job.clone(), open_id.clone());
        Callback::from(move |replaced: Vec<String>| {
            let Some(store) = (*store).clone() else { return };
            let (items, dispatcher, open_job) = (items.clone(), dispatcher.clone(), open_job.clone());
            // The open inspection, replaced by a newer version, is opened
            // again: otherwise its next save would put the older one back.
            let reopen = open_id.clone().filter(|id| replaced.contains(id));
            wasm_bindgen_futures::spawn_local(async move {
                refresh(&store, &items, &dispatcher).await;
                let Some(id) = reopen else { return };
                match store.load(&id).await {
                    Ok(Some((record, photo))) => open_job(record, photo),
                    Ok(None) => {}
                    Err(e) => dispatcher
                        .dispatch(Action::ShowError(format!("The restored inspection could not be reopened: {e}."))),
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
        store: (*store).clone(),
        items: (*items).clone(),
        memory_only: store.as_ref().and_then(|s| s.memory_only.clone()).map(AttrValue::from),
        on_open,
        on_delete,
        on_rename: Callback::from(state.dispatcher()).reform(Action::RenameInspection),
        on_restored,
    }
}

/// Writes the open inspection as soon as it changes. One write runs at a
/// time: changes made meanwhile wait, the latest of each inspection only,
/// and are written when it ends, so a burst of changes (a vertex dragged)
/// costs one write per round trip to the store, not one per change.
#[hook]
fn use_autosave(
    state: &UseReducerHandle<AppState>,
    store: Option<Rc<Store>>,
    items: UseStateHandle<Vec<Summary>>,
    written: Rc<RefCell<Option<Inspection>>>,
    objects: SharedPhotoObjects,
) {
    let queue = use_mut_ref(SaveQueue::default);
    // The record as it would be written, less its time stamp: a change of
    // it is a change worth saving.
    let record = state.inspection_record(0.0);
    let photo = state
        .inspection
        .as_ref()
        .filter(|c| !c.photo_kept)
        .and_then(|_| objects.borrow().file(state.photo_id))
        .map(Blob::from);
    let writer = Writer { queue, store, items, dispatcher: state.dispatcher(), written };
    use_effect_with((record, writer.store.is_some()), move |(record, _ready)| {
        if let Some(record) = record.clone().filter(|r| Some(r.content()) != *writer.written.borrow()) {
            writer.queue.borrow_mut().wait(record, photo);
        }
        writer.write_next();
    });
}

/// Records waiting to be written, the latest of each inspection, oldest
/// change first.
#[derive(Default)]
struct SaveQueue {
    waiting: Vec<(Inspection, Option<Blob>)>,
    writing: bool,
    /// The photo is written once per inspection; then only the record.
    photo_kept_for: Option<String>,
}

impl SaveQueue {
    fn wait(&mut self, record: Inspection, photo: Option<Blob>) {
        match self.waiting.iter_mut().find(|(r, _)| r.id == record.id) {
            Some(slot) => *slot = (record, photo.or(slot.1.take())),
            None => self.waiting.push((record, photo)),
        }
    }
}

/// What a write needs, cloned into each one.
#[derive(Clone)]
struct Writer {
    queue: Rc<RefCell<SaveQueue>>,
    store: Option<Rc<Store>>,
    items: UseStateHandle<Vec<Summary>>,
    dispatcher: UseReducerDispatcher<AppState>,
    written: Rc<RefCell<Option<Inspection>>>,
}

impl Writer {
    /// Writes the oldest waiting record, unless a write is under way (then
    /// that one's end starts the next) or the store is not open yet.
    fn write_next(&self) {
        let Some(store) = self.store.clone() else { return };
        let (mut record, photo) = {
            let mut q = self.queue.borrow_mut();
            if q.writing || q.waiting.is_empty() {
                return;
            }
            q.writing = true;
            let (record, photo) = q.waiting.remove(0);
            let photo = photo.filter(|_| q.photo_kept_for.as_deref() != Some(record.id.as_str()));
            (record, photo)
        };
        let this = self.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let unstamped = record.content();
            record.updated_ms = now_ms();
            let result = store.save(&record, photo.as_ref()).await;
            let more = {
                let mut q = this.queue.borrow_mut();
                q.writing = false;
                if result.is_ok() {
                    q.photo_kept_for = Some(record.id.clone());
                }
                !q.waiting.is_empty()
            };
            match result {
                Ok(()) => {
                    *this.written.borrow_mut() = Some(unstamped);
                    remember_open(Some(&record.id));
                    // The list is read again once the burst is written.
                    if !more {
                        refresh(&store, &this.items, &this.dispatcher).await;
                    }
                }
                Err(e) => this.dispatcher.dispatch(Action::ShowError(format!(
                    "This inspection could not be kept on the device ({e}). Nothing is lost while the page stays open; export it to keep a copy."
                ))),
            }
            this.write_next();
        });
    }
}

/// Reads the list again; a failure is shown, the old list stays.
async fn refresh(store: &Store, items: &UseStateHandle<Vec<Summary>>, dispatcher: &UseReducerDispatcher<AppState>) {
    match store.list().await {
        Ok(list) => items.set(list),
        Err(e) => dispatcher.dispatch(Action::ShowError(format!("The kept inspections could not be listed: {e}."))),
    }
}
