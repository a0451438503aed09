//! The analysis worker's side: the same wasm module as the page, started by
//! `www/worker.js` inside a dedicated worker, where `main` finds no window and
//! calls [`serve`] instead of rendering the app.

use super::analysis::{self, now_ms};
use super::protocol::Stage;
use js_sys::{Array, Object, Reflect};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{Blob, DedicatedWorkerGlobalScope, MessageEvent};

/// Answers every `{ id, file }` message with progress and then a result.
pub fn serve(scope: DedicatedWorkerGlobalScope) {
    let reply_scope = scope.clone();
    let handler = Closure::<dyn FnMut(MessageEvent)>::new(move |event: MessageEvent| {
        let data = event.data();
        let id = Reflect::get(&data, &"id".into())
            .ok()
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0) as u32;
        let file = Reflect::get(&data, &"file".into())
            .ok()
            .and_then(|v| v.dyn_into::<Blob>().ok());
        let scope = reply_scope.clone();
        wasm_bindgen_futures::spawn_local(async move {
            match file {
                Some(file) => run(&scope, id, &file).await,
                None => post(&scope, id, "failed", "the page sent no file", None),
            }
        });
    });
    scope.set_onmessage(Some(handler.as_ref().unchecked_ref()));
    handler.forget();
}

async fn run(scope: &DedicatedWorkerGlobalScope, id: u32, file: &Blob) {
    post(scope, id, "progress", Stage::Reading.name(), None);
    let bytes = match analysis::read_bytes(file).await {
        Ok(b) => b,
        Err(message) => return post(scope, id, "failed", &message, None),
    };
    post(scope, id, "progress", Stage::Decoding.name(), None);
    let t0 = now_ms();
    let decoded = analysis::decode(&bytes);
    drop(bytes);
    let gray = match decoded {
        Ok(g) => g,
        Err(message) => return post(scope, id, "failed", &message, None),
    };
    let t1 = now_ms();
    post(scope, id, "progress", Stage::Detecting.name(), None);
    let markers = analysis::find_markers(&gray);
    let t2 = now_ms();
    let result = analysis::analysis(&gray, markers, t1 - t0, t2 - t1, "worker");
    let preview = analysis::make_preview(file, &gray).await;
    drop(gray);
    match serde_json::to_string(&result) {
        Ok(json) => post(scope, id, "done", &json, preview.as_ref()),
        Err(e) => post(scope, id, "failed", &e.to_string(), None),
    }
}

fn post(
    scope: &DedicatedWorkerGlobalScope,
    id: u32,
    kind: &str,
    text: &str,
    bitmap: Option<&web_sys::ImageBitmap>,
) {
    let msg = Object::new();
    let _ = Reflect::set(&msg, &"id".into(), &JsValue::from(id));
    let _ = Reflect::set(&msg, &"kind".into(), &JsValue::from_str(kind));
    let _ = Reflect::set(&msg, &"text".into(), &JsValue::from_str(text));
    let sent = match bitmap {
        Some(b) => {
            let _ = Reflect::set(&msg, &"bitmap".into(), b.as_ref());
            scope.post_message_with_transfer(&msg, &Array::of1(b.as_ref())).or_else(|e| {
                // The result matters more than the preview: send it without.
                web_sys::console::error_2(&"lise worker: preview not sent".into(), &e);
                let _ = Reflect::delete_property(&msg, &"bitmap".into());
                scope.post_message(&msg)
            })
        }
        None => scope.post_message(&msg),
    };
    if let Err(e) = sent {
        web_sys::console::error_2(&"lise worker: reply not sent".into(), &e);
        // Without some reply the page would wait for ever.
        let failed = Object::new();
        let _ = Reflect::set(&failed, &"id".into(), &JsValue::from(id));
        let _ = Reflect::set(&failed, &"kind".into(), &JsValue::from_str("failed"));
        let _ = Reflect::set(&failed, &"text".into(), &JsValue::from_str("the analysis could not send its result back to the page"));
        let _ = scope.post_message(&failed);
    }
}
