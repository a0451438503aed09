//! The card that keeps the inspections safe beyond this browser: what the
//! browser holds and whether it keeps it for good (with a button to ask),
//! a backup of them all to download or share, and a backup to restore,
//! here or on another device. Shown on a first visit too (that is where a
//! backup from another device comes in), once the page above it is settled.

use super::Store;
use super::transfer::{StorageState, ask_persistent, backup_file, can_share, restore, share, storage_state};
use crate::app::download::download_blob;
use crate::app::page::fold::Fold;
use std::rc::Rc;
use yew::prelude::*;

#[derive(Properties)]
pub struct BackupPanelProps {
    pub store: Rc<Store>,
    /// How many inspections are kept (the storage figures are read again
    /// when it changes).
    pub count: usize,
    /// After a restore: the ids whose version on the device was replaced.
    pub on_restored: Callback<Vec<String>>,
}

impl PartialEq for BackupPanelProps {
    fn eq(&self, other: &Self) -> bool {
        Rc::ptr_eq(&self.store, &other.store) && self.count == other.count && self.on_restored == other.on_restored
    }
}

/// The last thing done, for the status line.
#[derive(Clone, PartialEq)]
enum Status {
    None,
    Busy(String),
    Done(String),
    Failed(String),
}

#[component]
pub fn BackupPanel(props: &BackupPanelProps) -> Html {
    let status = use_state(|| Status::None);
    let storage = use_state(|| None::<StorageState>);
    // A backup made for sharing, kept until it is shared or replaced.
    let shareable = use_state(|| None::<web_sys::File>);
    {
        let storage = storage.clone();
        use_effect_with((props.count, (*status).clone()), move |_| {
            wasm_bindgen_futures::spawn_local(async move { storage.set(Some(storage_state().await)) });
        });
    }
    let busy = matches!(*status, Status::Busy(_));
    let on_backup = {
        let (store, status, shareable) = (props.store.clone(), status.clone(), shareable.clone());
        Callback::from(move |_: MouseEvent| {
            status.set(Status::Busy("Writing the backup…".into()));
            let (store, status, shareable) = (store.clone(), status.clone(), shareable.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match backup_file(&store).await {
                    Ok((file, n)) => {
                        download_blob(&file.name(), &file);
                        let what = format!("{n} inspection{} with their photos", if n == 1 { "" } else { "s" });
                        status.set(Status::Done(format!("Backup “{}” downloaded: {what}.", file.name())));
                        shareable.set(can_share(&file).then_some(file));
                    }
                    Err(e) => status.set(Status::Failed(format!("The backup could not be made: {e}."))),
                }
            });
        })
    };
    let on_share = {
        let (status, shareable) = (status.clone(), shareable.clone());
        Callback::from(move |_: MouseEvent| {
            let Some(file) = (*shareable).clone() else { return };
            let status = status.clone();
            wasm_bindgen_futures::spawn_local(async move {
                match share(&file).await {
                    Ok(true) => status.set(Status::Done(format!("Backup “{}” shared.", file.name()))),
                    Ok(false) => {}
                    Err(e) => status.set(Status::Failed(format!("The backup could not be shared: {e}."))),
                }
            });
        })
    };
    let on_restore = {
        let (store, status, on_restored) = (props.store.clone(), status.clone(), props.on_restored.clone());
        Callback::from(move |e: Event| {
            let Some(input) = e.target_dyn_into::<web_sys::HtmlInputElement>() else { return };
            let Some(file) = input.files().and_then(|f| f.get(0)) else { return };
            // The same file chosen again must fire again.
            input.set_value("");
            status.set(Status::Busy(format!("Reading “{}”…", file.name())));
            let (store, status, on_restored) = (store.clone(), status.clone(), on_restored.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match restore(&store, &file).await {
                    Ok((outcome, replaced)) => {
                        status.set(Status::Done(format!("Restored from “{}”: {}.", file.name(), outcome.describe())));
                        on_restored.emit(replaced);
                    }
                    Err(e) => {
                        status.set(Status::Failed(format!("{e}. Nothing was changed.")));
                        on_restored.emit(Vec::new());
                    }
                }
            });
        })
    };
    // The new status line reads the storage figures again (the effect above).
    let on_persist = {
        let status = status.clone();
        Callback::from(move |_: MouseEvent| {
            let status = status.clone();
            wasm_bindgen_futures::spawn_local(async move {
                match ask_persistent().await {
                    Ok(true) => status.set(Status::Done("The browser keeps the inspections for good now.".into())),
                    Ok(false) => status.set(Status::Done(
                        "The browser did not grant it (browsers grant it to installed or often used apps): keep backups."
                            .into(),
                    )),
                    Err(e) => status.set(Status::Failed(format!("The browser could not be asked: {e}."))),
                }
            });
        })
    };
    let kept_for_good = storage.as_ref().and_then(|s| s.persisted) == Some(true);
    let (line, class) = match &*status {
        Status::None => (String::new(), "detail"),
        Status::Busy(s) | Status::Done(s) => (s.clone(), "detail"),
        Status::Failed(s) => (s.clone(), "detail error-text"),
    };
    html! {
        <Fold class="backup" heading_id="backup-heading" title="Backup" testid="backup-panel">
            <div class="exports">
                if !kept_for_good {
                    <button type="button" class="button small" data-testid="storage-persist" onclick={on_persist}>
                        {"Keep them for good"}
                    </button>
                }
                <button type="button" class="button small" data-testid="backup-export" disabled={busy || props.count == 0}
                    onclick={on_backup}>{format!("Download a backup ({})", props.count)}</button>
                if shareable.is_some() {
                    <button type="button" class="button small" data-testid="backup-share" onclick={on_share}>
                        {"Share the backup"}
                    </button>
                }
                <label class={classes!("button", "small", busy.then_some("disabled"))}>
                    {"Restore a backup…"}
                    <input type="file" class="visually-hidden" accept=".tar,application/x-tar" data-testid="backup-input"
                        disabled={busy} onchange={on_restore} />
                </label>
            </div>
            <p class={class} role="status" data-testid="backup-status">{line}</p>
            <p class="detail">
                {"A backup holds every inspection with its photo, in one .tar file. Restoring adds what is new, leaves what is the same, and where one inspection was changed on both sides keeps both versions."}
            </p>
            // Last: its text arrives late and moves nothing below it.
            <p class="detail" data-testid="storage-status">
                {storage.as_ref().map(|s| format!("On this device: {}.", s.describe())).unwrap_or_default()}
            </p>
        </Fold>
    }
}
