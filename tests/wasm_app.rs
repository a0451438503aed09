//! What of the web app needs a browser, in headless Chromium: the preview
//! the browser makes of a photo, the inspection stores (memory and
//! IndexedDB) and the annotated PNG. The state, its reducer and the sizes
//! the page draws at are plain Rust, tested natively (src/app/state/tests.rs,
//! src/view/sizes.rs).
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --no-default-features --features ui --test wasm_app`

#![cfg(target_arch = "wasm32")]

use lise::app::inspections::record::{Inspection, PendingPhoto};
use lise::app::photo_analysis::make_preview;
use lise::app::protocol::Analysis;
use lise::app::state::{Action, AppState, Tool};
use lise::geometry::Point;
use lise::synth::{ImageFormat, SceneSpec, encode, render};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

/// A record with a line measured by a reference line, as the state makes it
/// (src/app/state/tests.rs keeps it so).
fn example_record() -> Inspection {
    Inspection::from_json(include_str!("fixtures/inspection.json")).unwrap()
}

#[wasm_bindgen_test]
async fn the_browser_makes_a_preview_of_the_photo_in_display_size() {
    let spec = SceneSpec { width: 2400, height: 1600, ..SceneSpec::default() };
    let image = render(&spec).unwrap().image;
    for format in [ImageFormat::Jpeg, ImageFormat::Png] {
        let bytes = encode(&image, format, 90).unwrap();
        let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes.as_slice()));
        let blob = web_sys::Blob::new_with_u8_array_sequence(&parts).unwrap();
        let gray = lise::photo::decode_gray(&bytes).unwrap();
        let bitmap = make_preview(blob.unchecked_ref(), &gray).await.expect("a preview");
        assert_eq!((bitmap.width(), bitmap.height()), (2048, 1365));
        bitmap.close();
    }
}

/// A blob standing for a photo file.
fn photo_blob(bytes: &[u8]) -> web_sys::Blob {
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    web_sys::Blob::new_with_u8_array_sequence(&parts).unwrap()
}

#[wasm_bindgen_test]
async fn the_memory_store_keeps_lists_newest_first_and_deletes() {
    use lise::app::inspections::store::{InspectionStore, MemoryStore};
    let store = MemoryStore::default();
    let mut first = example_record();
    first.id = "a".into();
    first.created_ms = 1.0;
    let mut second = first.clone();
    second.id = "b".into();
    second.created_ms = 2.0;
    second.rois.clear();
    store.save(&first, Some(&photo_blob(b"first photo"))).await.unwrap();
    store.save(&second, Some(&photo_blob(b"second"))).await.unwrap();
    // A later save without a photo keeps the photo.
    first.name = "renamed".into();
    store.save(&first, None).await.unwrap();
    let list = store.list().await.unwrap();
    assert_eq!(list.iter().map(|i| i.id.as_str()).collect::<Vec<_>>(), ["b", "a"], "newest first");
    assert_eq!((list[1].name.as_str(), list[1].roi_count), ("renamed", 1));
    assert!(list[1].scale.as_deref().unwrap().contains("reference line of 100 mm"), "{:?}", list[1].scale);
    let (loaded, photo) = store.load("a").await.unwrap().unwrap();
    assert_eq!(loaded, first);
    assert_eq!(photo.size(), 11.0);
    store.delete("a").await.unwrap();
    assert!(store.load("a").await.unwrap().is_none());
    assert_eq!(store.list().await.unwrap().len(), 1);
    // A failing store reports it, and keeps what it had.
    *store.fail_with.borrow_mut() = Some("the quota is used up".into());
    assert_eq!(store.save(&first, None).await.unwrap_err(), "the quota is used up");
    *store.fail_with.borrow_mut() = None;
    assert_eq!(store.list().await.unwrap().len(), 1);
}

#[wasm_bindgen_test]
async fn the_annotated_png_is_the_photo_with_its_rois_drawn() {
    let spec = SceneSpec { width: 400, height: 300, ..SceneSpec::default() };
    let bytes = encode(&render(&spec).unwrap().image, ImageFormat::Png, 90).unwrap();
    let p = Point::new;
    let analysis =
        Analysis { width: 400, height: 300, markers: vec![], decode_ms: 1.0, detect_ms: 2.0, ran_in: "worker".into() };
    let file = PendingPhoto { job: 1, bytes: bytes.len() as u64, mime: "image/png".into(), local_time: String::new() };
    let s = [
        Action::Started { id: 1, name: "scene.png".into(), at_ms: 0.0 },
        Action::PhotoFile(file),
        Action::Done { id: 1, analysis },
        Action::Tool(Some(Tool::Line)),
        Action::Point(p(20.0, 150.0)),
        Action::Point(p(380.0, 150.0)),
    ]
    .into_iter()
    .fold(Rc::new(AppState::new(50.0)), |s, a| s.apply(a));
    let png = lise::app::page::annotate::annotated_png(&s, &photo_blob(&bytes), None).await.expect("a PNG");
    assert_eq!(png.type_(), "image/png");
    let window = web_sys::window().unwrap();
    let bitmap: web_sys::ImageBitmap =
        wasm_bindgen_futures::JsFuture::from(window.create_image_bitmap_with_blob(&png).unwrap())
            .await
            .unwrap()
            .unchecked_into();
    assert_eq!((bitmap.width(), bitmap.height()), (400, 300));
    // The line is drawn in the ROI colour (amber: much more red than blue).
    let canvas: web_sys::HtmlCanvasElement =
        window.document().unwrap().create_element("canvas").unwrap().unchecked_into();
    canvas.set_width(400);
    canvas.set_height(300);
    let ctx: web_sys::CanvasRenderingContext2d = canvas.get_context("2d").unwrap().unwrap().unchecked_into();
    ctx.draw_image_with_image_bitmap(&bitmap, 0.0, 0.0).unwrap();
    let px = ctx.get_image_data(200.0, 150.0, 1.0, 1.0).unwrap().data();
    assert!(px[0] > 200 && px[2] < 80, "pixel on the line: {:?}", &px[..]);
}

#[wasm_bindgen_test]
async fn indexeddb_keeps_the_record_and_its_photo_blob_and_forgets_them_on_delete() {
    use lise::app::inspections::idb::IdbStore;
    use lise::app::inspections::store::InspectionStore;
    let store = IdbStore::open().await.expect("IndexedDB in headless Chromium");
    let mut record = example_record();
    record.id = format!("idb-test-{}", js_sys::Date::now());
    store.save(&record, Some(&photo_blob(b"the photo's bytes"))).await.unwrap();
    record.name = "renamed".into();
    store.save(&record, None).await.unwrap();
    let listed = store.list().await.unwrap();
    assert!(listed.iter().any(|s| s.id == record.id && s.name == "renamed" && s.roi_count == 1), "{listed:?}");
    let (loaded, photo) = store.load(&record.id).await.unwrap().expect("kept");
    assert_eq!(loaded, record);
    let bytes = lise::app::photo_analysis::read_bytes(&photo).await.unwrap();
    assert_eq!(bytes, b"the photo's bytes", "the photo kept without a rewrite");
    store.delete(&record.id).await.unwrap();
    assert!(store.load(&record.id).await.unwrap().is_none());
    assert!(!store.list().await.unwrap().iter().any(|s| s.id == record.id));
}
