//! The web app's own logic in headless Chromium: the state reducer, the scale
//! readout's choice of marker, and the preview the page draws.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test wasm_app`

#![cfg(target_arch = "wasm32")]

use lise::app::photo_analysis::{PREVIEW_MAX_SIDE, make_preview, preview_size};
use lise::app::protocol::{Analysis, FoundMarker, Stage};
use lise::app::state::{Action, AppState, PhotoResult, parse_mm};
use lise::geometry::Point;
use lise::measure::format_sig;
use lise::synth::{ImageFormat, SceneSpec, encode, render};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;
use yew::Reducible;

wasm_bindgen_test_configure!(run_in_browser);

fn analysis(markers: Vec<FoundMarker>) -> Analysis {
    Analysis { width: 640, height: 480, markers, decode_ms: 1.0, detect_ms: 2.0, ran_in: "worker".into() }
}

fn marker(id: u32, side: f64, quality: f64) -> FoundMarker {
    FoundMarker {
        id,
        dictionary: "ARUCO_ORIGINAL".into(),
        corners: [Point::new(0.0, 0.0), Point::new(side, 0.0), Point::new(side, side), Point::new(0.0, side)],
        quality,
        corrected_bits: 0,
    }
}

#[wasm_bindgen_test]
fn a_failed_file_keeps_the_earlier_photo_and_stale_answers_are_ignored() {
    let s = Rc::new(AppState::new(94.0));
    let s = s.reduce(Action::Started { id: 1, name: "a.jpg".into(), at_ms: 0.0 });
    let s = s.reduce(Action::Progress { id: 1, stage: Stage::Detecting });
    assert_eq!(s.job.as_ref().unwrap().stage, Stage::Detecting);
    let s = s.reduce(Action::Done { id: 1, analysis: analysis(vec![marker(7, 94.0, 1.0)]), preview: None });
    assert!(s.job.is_none());
    assert_eq!(s.photo.as_ref().unwrap().name, "a.jpg");

    let s = s.reduce(Action::Started { id: 2, name: "notes.txt".into(), at_ms: 0.0 });
    // An answer for another job changes nothing.
    let s = s.reduce(Action::Failed { id: 1, message: "late".into() });
    assert!(s.error.is_none() && s.job.is_some());
    let s = s.reduce(Action::Failed { id: 2, message: "not an image.".into() });
    let error = s.error.clone().unwrap();
    assert!(error.contains("notes.txt") && error.contains("not an image") && !error.contains(".."), "{error}");
    assert_eq!(s.photo.as_ref().unwrap().name, "a.jpg", "earlier photo kept");

    let s = s.reduce(Action::Started { id: 3, name: "b.jpg".into(), at_ms: 0.0 });
    let s = s.reduce(Action::Done { id: 3, analysis: analysis(vec![]), preview: None });
    assert!(s.error.is_none(), "a good photo clears the error");
    assert_eq!(s.photo.as_ref().unwrap().name, "b.jpg");
}

#[wasm_bindgen_test]
fn marker_size_entry() {
    assert_eq!(parse_mm("94"), Some(94.0));
    assert_eq!(parse_mm(" 47,5 "), Some(47.5));
    assert_eq!(parse_mm("0"), None);
    assert_eq!(parse_mm("abc"), None);
    assert_eq!(parse_mm("5000"), None);
    let s = Rc::new(AppState::new(94.0));
    let s = s.reduce(Action::MarkerMmInput("47".into()));
    assert_eq!(s.marker_mm, 47.0);
    let s = s.reduce(Action::MarkerMmInput("4x".into()));
    assert_eq!(s.marker_mm, 47.0, "an invalid entry keeps the last valid size");
    assert!(!s.marker_mm_valid());
    assert_eq!(lise::app::storage::load_marker_mm(), 47.0, "remembered");
    let _ = s.reduce(Action::MarkerMmInput("94".into()));
}

#[wasm_bindgen_test]
fn the_surest_then_largest_marker_gives_the_scale() {
    let photo = |markers| PhotoResult { name: "p".into(), analysis: analysis(markers), preview: None };
    assert_eq!(photo(vec![]).primary_marker(), None);
    assert_eq!(photo(vec![marker(1, 50.0, 0.8), marker(2, 40.0, 1.0)]).primary_marker(), Some(1));
    assert_eq!(photo(vec![marker(1, 50.0, 1.0), marker(2, 80.0, 1.0)]).primary_marker(), Some(1));
    assert_eq!(format_sig(2.86051, 5), "2.8605");
    assert_eq!(format_sig(12.3456, 5), "12.346");
    assert_eq!(format_sig(0.34958, 3), "0.350");
}

#[wasm_bindgen_test]
fn preview_sizes_keep_the_shape() {
    assert_eq!(preview_size(640, 480), (640, 480));
    assert_eq!(preview_size(5472, 3648), (PREVIEW_MAX_SIDE, 1365));
    assert_eq!(preview_size(3648, 5472), (1365, PREVIEW_MAX_SIDE));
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

/// The state after `actions`, from a fresh one.
fn after(actions: Vec<Action>) -> Rc<AppState> {
    actions.into_iter().fold(Rc::new(AppState::new(50.0)), |s, a| s.reduce(a))
}

#[wasm_bindgen_test]
fn two_point_tools_end_at_their_second_point_and_paths_when_finished() {
    use lise::app::state::Tool;
    use lise::measure::Roi;
    let p = Point::new;
    let s = after(vec![Action::Tool(Some(Tool::Line)), Action::Point(p(1.0, 1.0)), Action::Point(p(4.0, 5.0))]);
    assert_eq!(s.drawing.rois, vec![Roi::Line { a: p(1.0, 1.0), b: p(4.0, 5.0) }]);
    assert!(s.drawing.draft.is_empty() && s.drawing.tool == Some(Tool::Line));

    let path = vec![Action::Tool(Some(Tool::Polygon)), Action::Point(p(0.0, 0.0)), Action::Point(p(10.0, 0.0))];
    // Two points make no polygon: finishing keeps nothing.
    let s = after([path.clone(), vec![Action::Finish]].concat());
    assert!(s.drawing.rois.is_empty());
    // A repeated click (a double-click's second press) adds no point.
    let s = after([path, vec![Action::Point(p(10.0, 10.0)), Action::Point(p(10.0, 10.0)), Action::Finish]].concat());
    assert_eq!(s.drawing.rois, vec![Roi::Polygon { points: vec![p(0.0, 0.0), p(10.0, 0.0), p(10.0, 10.0)] }]);
}

#[wasm_bindgen_test]
fn undo_redo_and_escape_work_as_in_an_editor() {
    use lise::app::state::Tool;
    let p = Point::new;
    let line = vec![Action::Tool(Some(Tool::Width)), Action::Point(p(1.0, 1.0)), Action::Point(p(2.0, 1.0))];
    let s = after([line.clone(), vec![Action::Undo]].concat());
    assert!(s.drawing.rois.is_empty() && s.drawing.can_redo());
    let s = s.reduce(Action::Redo);
    assert_eq!(s.drawing.rois.len(), 1);
    assert!(!s.drawing.can_redo());
    // Escape drops the shape being drawn, then, pressed again, the tool.
    let s = s.reduce(Action::Point(p(5.0, 5.0))).reduce(Action::Escape);
    assert!(s.drawing.draft.is_empty() && s.drawing.tool.is_some());
    let s = s.reduce(Action::Escape);
    assert_eq!(s.drawing.tool, None);
    // Deleting is undoable too.
    let s = s.reduce(Action::DeleteRoi(0));
    assert!(s.drawing.rois.is_empty());
    assert_eq!(s.reduce(Action::Undo).drawing.rois.len(), 1);
}

#[wasm_bindgen_test]
fn on_a_tilted_photo_the_marker_measures_each_roi_on_the_surface_where_it_lies() {
    use lise::app::state::Tool;
    use lise::geometry::Homography;
    // Surface mm → photo px: 4 px/mm at the marker, foreshortened to the right.
    let h = Homography([4.0, 0.0, 40.0, 0.0, 4.0, 40.0, 1e-3, 0.0, 1.0]);
    let on_photo = |x: f64, y: f64| h.apply(Point::new(x, y));
    let mut m = marker(3, 0.0, 1.0);
    m.corners = [on_photo(0.0, 0.0), on_photo(50.0, 0.0), on_photo(50.0, 50.0), on_photo(0.0, 50.0)];
    let s = after(vec![
        Action::Started { id: 1, name: "tilted.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 1, analysis: analysis(vec![m]), preview: None },
        // 40 mm of the surface, two marker sides to the right of it.
        Action::Tool(Some(Tool::Line)),
        Action::Point(on_photo(100.0, 10.0)),
        Action::Point(on_photo(140.0, 10.0)),
    ]);
    let (_, scale) = s.scale().unwrap();
    assert!(scale.perspective.is_some(), "{scale:?}");
    let row = s.measurements().remove(0).unwrap();
    assert!((row.value - 40.0).abs() < 1e-6, "{} mm", row.value);
    assert!(row.low < row.value && row.value < row.high, "{row:?}");
    assert!(
        row.px_per_mm < 0.9 * scale.px_per_mm,
        "measured at {} px/mm, the marker's {}",
        row.px_per_mm,
        scale.px_per_mm
    );
}

#[wasm_bindgen_test]
fn the_reference_line_gives_a_scale_once_its_length_is_typed() {
    use lise::app::inspections::record::ScaleChoice;
    use lise::app::state::Tool;
    let p = Point::new;
    let s =
        after(vec![Action::Tool(Some(Tool::Reference)), Action::Point(p(0.0, 0.0)), Action::Point(p(300.0, 400.0))]);
    assert!(s.drawing.rois.is_empty(), "a reference line is not an ROI");
    assert_eq!(s.reference_scale(), None);
    let s = s.reduce(Action::ReferenceMm("250".into()));
    let (choice, scale) = s.scale().unwrap();
    assert_eq!(choice, ScaleChoice::Reference);
    assert!((scale.px_per_mm - 2.0).abs() < 1e-12, "{}", scale.px_per_mm);
    assert!(s.reduce(Action::ReferenceMm("zero".into())).scale().is_none());
}

/// A photo of 640 × 480 shown, with a line drawn and the tool put down.
fn with_a_line() -> Vec<Action> {
    use lise::app::state::Tool;
    vec![
        Action::Started { id: 1, name: "a.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 1, analysis: analysis(vec![]), preview: None },
        Action::Tool(Some(Tool::Line)),
        Action::Point(Point::new(10.0, 10.0)),
        Action::Point(Point::new(110.0, 10.0)),
        Action::Tool(None),
    ]
}

#[wasm_bindgen_test]
fn shapes_are_selected_only_in_select_mode_and_only_if_they_exist() {
    use lise::app::state::Tool;
    use lise::view::Target;
    let s = after(with_a_line());
    let s = s.clone().reduce(Action::Select(Some(Target::Roi(0))));
    assert_eq!(s.drawing.selected, Some(Target::Roi(0)));
    assert_eq!(
        s.clone().reduce(Action::Select(Some(Target::Roi(3)))).drawing.selected,
        Some(Target::Roi(0)),
        "no such ROI"
    );
    assert_eq!(
        s.clone().reduce(Action::Select(Some(Target::Reference))).drawing.selected,
        Some(Target::Roi(0)),
        "no reference line"
    );
    assert_eq!(s.clone().reduce(Action::Escape).drawing.selected, None, "Escape clears it");
    // Picking a drawing tool clears it, and drawing tools select nothing.
    let s = s.clone().reduce(Action::Tool(Some(Tool::Polyline)));
    assert_eq!(s.drawing.selected, None);
    assert_eq!(s.clone().reduce(Action::Select(Some(Target::Roi(0)))).drawing.selected, None);
}

#[wasm_bindgen_test]
fn a_vertex_drag_is_one_undo_step() {
    use lise::measure::Roi;
    use lise::view::Target;
    let p = Point::new;
    let s = after(with_a_line()).reduce(Action::Select(Some(Target::Roi(0))));
    let drag = |s: Rc<AppState>| {
        [p(120.0, 12.0), p(140.0, 20.0), p(160.0, 30.0)]
            .into_iter()
            .fold(s, |s, to| s.clone().reduce(Action::MoveVertex { target: Target::Roi(0), vertex: 1, to }))
            .reduce(Action::EndMove)
    };
    let moved = drag(s.clone());
    assert_eq!(moved.drawing.rois, vec![Roi::Line { a: p(10.0, 10.0), b: p(160.0, 30.0) }]);
    let undone = moved.clone().reduce(Action::Undo);
    assert_eq!(
        undone.drawing.rois,
        vec![Roi::Line { a: p(10.0, 10.0), b: p(110.0, 10.0) }],
        "the whole drag undone at once"
    );
    assert_eq!(undone.clone().reduce(Action::Redo).drawing.rois, moved.drawing.rois);
    // The line's own undo step is still there below the drag's.
    assert!(undone.clone().reduce(Action::Undo).drawing.rois.is_empty());
    // A grab without a move leaves no undo step.
    let still =
        s.reduce(Action::MoveVertex { target: Target::Roi(0), vertex: 1, to: p(110.0, 10.0) }).reduce(Action::EndMove);
    assert!(still.clone().reduce(Action::Undo).drawing.rois.is_empty(), "undo goes straight to before the line");
    // The reference line's ends move the same way, and change its scale.
    let s = after(vec![
        Action::Tool(Some(lise::app::state::Tool::Reference)),
        Action::Point(p(0.0, 0.0)),
        Action::Point(p(100.0, 0.0)),
        Action::Tool(None),
        Action::ReferenceMm("50".into()),
    ]);
    assert!((s.reference_scale().unwrap().px_per_mm - 2.0).abs() < 1e-12);
    let s = s
        .reduce(Action::MoveVertex { target: Target::Reference, vertex: 1, to: p(200.0, 0.0) })
        .reduce(Action::EndMove);
    assert!((s.reference_scale().unwrap().px_per_mm - 4.0).abs() < 1e-12);
    assert!((s.clone().reduce(Action::Undo).reference_scale().unwrap().px_per_mm - 2.0).abs() < 1e-12);
}

#[wasm_bindgen_test]
fn the_selected_shape_is_deleted_in_one_undoable_step() {
    use lise::view::Target;
    let s = after(with_a_line());
    // Nothing selected: nothing deleted.
    assert_eq!(s.clone().reduce(Action::DeleteSelected).drawing.rois.len(), 1);
    let s = s.clone().reduce(Action::Select(Some(Target::Roi(0)))).reduce(Action::DeleteSelected);
    assert!(s.drawing.rois.is_empty() && s.drawing.selected.is_none());
    let back = s.clone().reduce(Action::Undo);
    assert_eq!(back.drawing.rois.len(), 1);
    assert!(back.clone().reduce(Action::Redo).drawing.rois.is_empty());
    // Undo past a selected ROI's creation drops the selection with it.
    let s = after(with_a_line()).reduce(Action::Select(Some(Target::Roi(0)))).reduce(Action::Undo);
    assert!(s.drawing.rois.is_empty() && s.drawing.selected.is_none());
}

#[wasm_bindgen_test]
fn zoom_and_pan_stay_out_of_the_undo_history_and_reset_with_a_new_photo() {
    use lise::view::Viewport;
    let s = after(with_a_line()).reduce(Action::ZoomBy(4.0));
    assert_eq!(s.view.zoom, 4.0);
    let (corner, size) = s.view.visible((640.0, 480.0));
    assert_eq!((corner.x + size.x / 2.0, corner.y + size.y / 2.0), (320.0, 240.0), "zoomed about the middle");
    let s = s.clone().reduce(Action::View(Viewport { zoom: 8.0, origin: Point::new(1e6, -5.0) }));
    assert_eq!(s.view, Viewport { zoom: 8.0, origin: Point::new(560.0, 0.0) }, "kept within the photo");
    let undone = s.clone().reduce(Action::Undo);
    assert!(undone.drawing.rois.is_empty());
    assert_eq!(undone.view, s.view, "undo leaves the view alone");
    assert_eq!(s.clone().reduce(Action::FitView).view, Viewport::FIT);
    let s = s.reduce(Action::Started { id: 2, name: "b.jpg".into(), at_ms: 0.0 }).reduce(Action::Done {
        id: 2,
        analysis: analysis(vec![]),
        preview: None,
    });
    assert_eq!(s.view, Viewport::FIT);
    // Without a photo there is nothing to zoom.
    assert_eq!(after(vec![Action::ZoomBy(2.0)]).view, Viewport::FIT);
}

// ---------------------------------------------------------------- inspections

/// A blob standing for a photo file.
fn photo_blob(bytes: &[u8]) -> web_sys::Blob {
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    web_sys::Blob::new_with_u8_array_sequence(&parts).unwrap()
}

/// A photo chosen and analysed (job 1), a line and a reference line drawn,
/// the reference picked as the scale.
fn measured_inspection() -> Rc<AppState> {
    use lise::app::inspections::record::ScaleChoice;
    use lise::app::state::Tool;
    let p = Point::new;
    after(vec![
        Action::Started { id: 1, name: "wall.jpg".into(), at_ms: 1_700_000_000_000.0 },
        Action::PhotoFile { id: 1, file: photo_blob(b"not really a jpeg") },
        Action::Done { id: 1, analysis: analysis(vec![marker(7, 94.0, 1.0)]), preview: None },
        Action::Tool(Some(Tool::Line)),
        Action::Point(p(10.0, 10.0)),
        Action::Point(p(310.0, 410.0)),
        Action::Tool(Some(Tool::Reference)),
        Action::Point(p(0.0, 0.0)),
        Action::Point(p(0.0, 200.0)),
        Action::ReferenceMm("100".into()),
        Action::ChooseScale(ScaleChoice::Reference),
    ])
}

#[wasm_bindgen_test]
fn a_new_photo_becomes_an_inspection_named_after_it() {
    let s = measured_inspection();
    let current = s.inspection.as_ref().expect("an inspection");
    assert!(current.name.starts_with("wall 20"), "{}", current.name);
    assert!(!current.photo_kept);
    assert_eq!(current.created_ms, 1_700_000_000_000.0);
    // A photo without its file handed in is not kept (nothing to reopen).
    let s = after(vec![
        Action::Started { id: 2, name: "x.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 2, analysis: analysis(vec![]), preview: None },
    ]);
    assert!(s.inspection.is_none());
}

#[wasm_bindgen_test]
fn an_inspection_round_trips_through_its_json_with_the_documented_fields() {
    use lise::app::inspections::record::{FORMAT, Inspection, VERSION};
    let s = measured_inspection();
    let record = s.inspection_record(1_700_000_001_000.0).unwrap();
    assert_eq!(record.results.len(), 1);
    assert!((record.results[0].value - 250.0).abs() < 1e-9, "500 px at 2 px/mm: {}", record.results[0].value);
    let back = Inspection::from_json(&record.to_json_pretty()).unwrap();
    assert_eq!(back, record);

    let v: serde_json::Value = serde_json::from_str(&record.to_json()).unwrap();
    assert_eq!(v["format"], FORMAT);
    assert_eq!(v["version"], VERSION);
    for field in [
        "id",
        "name",
        "created_ms",
        "updated_ms",
        "marker_mm",
        "analysis",
        "rois",
        "reference",
        "reference_mm_text",
        "scale_choice",
        "texture",
        "scale",
        "results",
    ] {
        assert!(v.get(field).is_some(), "field {field} missing: {v}");
    }
    assert_eq!(v["photo"]["name"], "wall.jpg");
    assert_eq!(v["photo"]["width"], 640);
    assert_eq!(v["photo"]["bytes"], 17);
    assert!(v["photo"].get("type").is_some());
    assert_eq!(v["rois"][0]["kind"], "line");
    assert_eq!(v["rois"][0]["b"]["x"], 310.0);
    assert_eq!(v["reference"][1]["y"], 200.0);
    assert_eq!(v["scale_choice"], "reference");
    assert_eq!(v["scale"]["choice"], "reference");
    assert_eq!(v["scale"]["px_per_mm"], 2.0);
    assert_eq!(v["scale"]["source"]["kind"], "reference");
    assert_eq!(v["analysis"]["markers"][0]["id"], 7);
    assert_eq!(v["results"][0]["unit"], "millimetre");
    assert!(v["texture"].is_null());
    // The photo's bytes are never in it.
    assert!(!record.to_json().contains("not really"));

    let newer = record.to_json().replace("\"version\":1", "\"version\":2");
    assert!(Inspection::from_json(&newer).unwrap_err().contains("newer"));
    let other = record.to_json().replace(FORMAT, "something-else");
    assert!(Inspection::from_json(&other).is_err());
}

#[wasm_bindgen_test]
fn a_reopened_inspection_is_restored_when_its_photo_is_analysed_again() {
    use lise::app::protocol::TextureEstimate;
    use lise::app::state::Texture;
    let s = measured_inspection();
    // With a texture estimate too, which must come back without a rerun.
    let s = s.reduce(Action::EstimateStarted { id: 5 }).reduce(Action::EstimateDone {
        id: 5,
        estimate: TextureEstimate {
            px_per_mm: 3.0,
            mean: 3.1,
            p25: 2.9,
            p75: 3.2,
            patches: 50,
            interval: Some([2.8, 3.3]),
            coverage: Some(0.8),
            warnings: vec!["a warning".into()],
            per_patch: vec![[1.0, 2.0, 3.0, 4.0]],
            backend: "cpu".into(),
            fallback: None,
            ms: 12.0,
        },
    });
    let record = Rc::new(s.inspection_record(42.0).unwrap());

    // A fresh page: reopen it, the photo analysed again under job 9.
    let fresh = after(vec![Action::Reopen {
        job: 9,
        record: record.clone(),
        photo: photo_blob(b"not really a jpeg"),
        at_ms: 0.0,
    }]);
    assert_eq!(fresh.job.as_ref().map(|j| j.id), Some(9), "the photo is being analysed");
    let late = fresh.clone().reduce(Action::Done { id: 8, analysis: analysis(vec![]), preview: None });
    assert!(late.inspection.is_none(), "an answer for another job restores nothing");
    let back = fresh.reduce(Action::Done { id: 9, analysis: analysis(vec![marker(7, 94.0, 1.0)]), preview: None });
    let current = back.inspection.as_ref().unwrap();
    assert_eq!(current.id, record.id);
    assert!(current.photo_kept);
    assert_eq!(back.drawing.rois, record.rois);
    assert_eq!(back.drawing.reference, s.drawing.reference);
    assert_eq!(back.scale_choice, s.scale_choice);
    assert!(matches!(&back.texture, Texture::Done { estimate, .. } if estimate.px_per_mm == 3.0));
    let again = back.inspection_record(42.0).unwrap();
    assert_eq!(again, *record, "the same record comes out of the restored state");
}

#[wasm_bindgen_test]
fn closing_the_open_inspection_leaves_an_empty_app_and_renaming_is_kept() {
    let s = measured_inspection().reduce(Action::RenameInspection("North pier, crack 3".into()));
    assert_eq!(s.inspection_record(0.0).unwrap().name, "North pier, crack 3");
    let s = s.reduce(Action::CloseInspection);
    assert!(s.photo.is_none() && s.inspection.is_none() && s.drawing.rois.is_empty() && s.drawing.reference.is_none());
    assert!(s.inspection_record(0.0).is_none());
    let s = s.reduce(Action::ShowError("quota".into()));
    assert_eq!(s.error.as_deref(), Some("quota"));
}

#[wasm_bindgen_test]
async fn the_memory_store_keeps_lists_newest_first_and_deletes() {
    use lise::app::inspections::store::{InspectionStore, MemoryStore};
    let store = MemoryStore::default();
    let mut first = measured_inspection().inspection_record(5.0).unwrap();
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
fn the_annotated_png_keeps_the_photo_size_within_the_canvas_limits() {
    use lise::app::page::annotate::{MAX_AREA, MAX_SIDE, canvas_size};
    assert_eq!(canvas_size(5472, 3648), (5472, 3648, 1.0));
    let (w, h, k) = canvas_size(20_000, 10_000);
    assert!(w <= MAX_SIDE && k < 1.0 && (f64::from(h) - 10_000.0 * k).abs() < 1.0, "{w}×{h} at {k}");
    let (w, h, _) = canvas_size(16_000, 16_000);
    assert!(u64::from(w) * u64::from(h) <= MAX_AREA && w == h, "{w}×{h}");
}

#[wasm_bindgen_test]
async fn the_annotated_png_is_the_photo_with_its_rois_drawn() {
    use lise::app::state::Tool;
    let spec = SceneSpec { width: 400, height: 300, ..SceneSpec::default() };
    let bytes = encode(&render(&spec).unwrap().image, ImageFormat::Png, 90).unwrap();
    let p = Point::new;
    let mut a = analysis(vec![]);
    (a.width, a.height) = (400, 300);
    let s = after(vec![
        Action::Started { id: 1, name: "scene.png".into(), at_ms: 0.0 },
        Action::PhotoFile { id: 1, file: photo_blob(&bytes) },
        Action::Done { id: 1, analysis: a, preview: None },
        Action::Tool(Some(Tool::Line)),
        Action::Point(p(20.0, 150.0)),
        Action::Point(p(380.0, 150.0)),
    ]);
    let png = lise::app::page::annotate::annotated_png(&s).await.expect("a PNG");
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
fn the_png_footer_names_the_scale_its_source_and_any_downscaling() {
    use lise::app::page::annotate::footer_lines;
    let s = measured_inspection();
    let lines = footer_lines(&s, 1.0);
    assert_eq!(lines[0], "Scale 2.000 px/mm from the reference line of 100 mm", "{lines:?}");
    assert!(lines[1].contains("640 × 480 px"), "{lines:?}");
    assert_eq!(lines.len(), 2, "no note at full size");
    let smaller = footer_lines(&s, 0.5);
    assert!(smaller[2].contains("50 %"), "{smaller:?}");
    assert!(footer_lines(&AppState::new(94.0), 1.0)[0].starts_with("No scale"));
}

#[wasm_bindgen_test]
async fn indexeddb_keeps_the_record_and_its_photo_blob_and_forgets_them_on_delete() {
    use lise::app::inspections::idb::IdbStore;
    use lise::app::inspections::store::InspectionStore;
    let store = IdbStore::open().await.expect("IndexedDB in headless Chromium");
    let mut record = measured_inspection().inspection_record(5.0).unwrap();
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
