//! The web app's own logic in headless Chromium: the state reducer, the scale
//! readout's choice of marker, and the preview the page draws.
//!
//! `CHROMEDRIVER=/usr/bin/chromedriver cargo test --target wasm32-unknown-unknown --test wasm_app`

#![cfg(target_arch = "wasm32")]

use lise::app::analysis::{PREVIEW_MAX_SIDE, make_preview, preview_size};
use lise::app::protocol::{Analysis, FoundMarker, Stage};
use lise::app::state::{Action, AppState, PhotoResult, format_sig, parse_mm};
use lise::geometry::Point;
use lise::synth::{ImageFormat, SceneSpec, encode, render};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;
use yew::Reducible;

wasm_bindgen_test_configure!(run_in_browser);

fn analysis(markers: Vec<FoundMarker>) -> Analysis {
    Analysis {
        width: 640,
        height: 480,
        markers,
        decode_ms: 1.0,
        detect_ms: 2.0,
        ran_in: "worker".into(),
    }
}

fn marker(id: u32, side: f64, quality: f64) -> FoundMarker {
    FoundMarker {
        id,
        dictionary: "ARUCO_ORIGINAL".into(),
        corners: [
            Point::new(0.0, 0.0),
            Point::new(side, 0.0),
            Point::new(side, side),
            Point::new(0.0, side),
        ],
        quality,
        corrected_bits: 0,
    }
}

#[wasm_bindgen_test]
fn a_failed_file_keeps_the_earlier_photo_and_stale_answers_are_ignored() {
    let s = Rc::new(AppState::new(94.0));
    let s = s.reduce(Action::Started {
        id: 1,
        name: "a.jpg".into(),
        at_ms: 0.0,
    });
    let s = s.reduce(Action::Progress {
        id: 1,
        stage: Stage::Detecting,
    });
    assert_eq!(s.job.as_ref().unwrap().stage, Stage::Detecting);
    let s = s.reduce(Action::Done {
        id: 1,
        analysis: analysis(vec![marker(7, 94.0, 1.0)]),
        preview: None,
    });
    assert!(s.job.is_none());
    assert_eq!(s.photo.as_ref().unwrap().name, "a.jpg");

    let s = s.reduce(Action::Started {
        id: 2,
        name: "notes.txt".into(),
        at_ms: 0.0,
    });
    // An answer for another job changes nothing.
    let s = s.reduce(Action::Failed {
        id: 1,
        message: "late".into(),
    });
    assert!(s.error.is_none() && s.job.is_some());
    let s = s.reduce(Action::Failed {
        id: 2,
        message: "not an image.".into(),
    });
    let error = s.error.clone().unwrap();
    assert!(
        error.contains("notes.txt") && error.contains("not an image") && !error.contains(".."),
        "{error}"
    );
    assert_eq!(
        s.photo.as_ref().unwrap().name,
        "a.jpg",
        "earlier photo kept"
    );

    let s = s.reduce(Action::Started {
        id: 3,
        name: "b.jpg".into(),
        at_ms: 0.0,
    });
    let s = s.reduce(Action::Done {
        id: 3,
        analysis: analysis(vec![]),
        preview: None,
    });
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
    assert_eq!(
        s.marker_mm, 47.0,
        "an invalid entry keeps the last valid size"
    );
    assert!(!s.marker_mm_valid());
    assert_eq!(lise::app::storage::load_marker_mm(), 47.0, "remembered");
    let _ = s.reduce(Action::MarkerMmInput("94".into()));
}

#[wasm_bindgen_test]
fn the_surest_then_largest_marker_gives_the_scale() {
    let photo = |markers| PhotoResult {
        name: "p".into(),
        analysis: analysis(markers),
        preview: None,
    };
    assert_eq!(photo(vec![]).primary_marker(), None);
    assert_eq!(
        photo(vec![marker(1, 50.0, 0.8), marker(2, 40.0, 1.0)]).primary_marker(),
        Some(1)
    );
    assert_eq!(
        photo(vec![marker(1, 50.0, 1.0), marker(2, 80.0, 1.0)]).primary_marker(),
        Some(1)
    );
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
    let spec = SceneSpec {
        width: 2400,
        height: 1600,
        ..SceneSpec::default()
    };
    let image = render(&spec).unwrap().image;
    for format in [ImageFormat::Jpeg, ImageFormat::Png] {
        let bytes = encode(&image, format, 90).unwrap();
        let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes.as_slice()));
        let blob = web_sys::Blob::new_with_u8_array_sequence(&parts).unwrap();
        let gray = lise::photo::decode_gray(&bytes).unwrap();
        let bitmap = make_preview(blob.unchecked_ref(), &gray)
            .await
            .expect("a preview");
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
fn the_reference_line_gives_a_scale_once_its_length_is_typed() {
    use lise::app::state::{ScaleChoice, Tool};
    let p = Point::new;
    let s = after(vec![Action::Tool(Some(Tool::Reference)), Action::Point(p(0.0, 0.0)), Action::Point(p(300.0, 400.0))]);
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
    assert_eq!(s.clone().reduce(Action::Select(Some(Target::Roi(3)))).drawing.selected, Some(Target::Roi(0)), "no such ROI");
    assert_eq!(s.clone().reduce(Action::Select(Some(Target::Reference))).drawing.selected, Some(Target::Roi(0)), "no reference line");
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
    assert_eq!(undone.drawing.rois, vec![Roi::Line { a: p(10.0, 10.0), b: p(110.0, 10.0) }], "the whole drag undone at once");
    assert_eq!(undone.clone().reduce(Action::Redo).drawing.rois, moved.drawing.rois);
    // The line's own undo step is still there below the drag's.
    assert!(undone.clone().reduce(Action::Undo).drawing.rois.is_empty());
    // A grab without a move leaves no undo step.
    let still = s
        .reduce(Action::MoveVertex { target: Target::Roi(0), vertex: 1, to: p(110.0, 10.0) })
        .reduce(Action::EndMove);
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
    let s = s
        .reduce(Action::Started { id: 2, name: "b.jpg".into(), at_ms: 0.0 })
        .reduce(Action::Done { id: 2, analysis: analysis(vec![]), preview: None });
    assert_eq!(s.view, Viewport::FIT);
    // Without a photo there is nothing to zoom.
    assert_eq!(after(vec![Action::ZoomBy(2.0)]).view, Viewport::FIT);
}
