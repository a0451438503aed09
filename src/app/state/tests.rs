//! The state and its reducer, natively: photos answered and failed, the
//! drawing tools with undo and redo, the scales, and the inspection record
//! the state makes and restores.

use super::{Action, AppState, PhotoResult, parse_mm};
use crate::app::inspections::record::PendingPhoto;
use crate::app::inspections::site::SiteEdit;
use crate::app::protocol::{Analysis, FoundMarker, Stage};
use crate::geometry::Point;
use crate::measure::format_sig;
use std::rc::Rc;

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

/// The state after `actions`, from a fresh one.
fn after(actions: Vec<Action>) -> Rc<AppState> {
    actions.into_iter().fold(Rc::new(AppState::new(50.0)), |s, a| s.apply(a))
}

#[test]
fn a_failed_file_keeps_the_earlier_photo_and_stale_answers_are_ignored() {
    let s = Rc::new(AppState::new(94.0));
    let s = s.apply(Action::Started { id: 1, name: "a.jpg".into(), at_ms: 0.0 });
    let s = s.apply(Action::Progress { id: 1, stage: Stage::Detecting });
    assert_eq!(s.job.as_ref().unwrap().stage, Stage::Detecting);
    let s = s.apply(Action::Done { id: 1, analysis: analysis(vec![marker(7, 94.0, 1.0)]) });
    assert!(s.job.is_none());
    assert_eq!(s.photo.as_ref().unwrap().name, "a.jpg");

    let s = s.apply(Action::Started { id: 2, name: "notes.txt".into(), at_ms: 0.0 });
    // An answer for another job changes nothing.
    let s = s.apply(Action::Failed { id: 1, message: "late".into() });
    assert!(s.error.is_none() && s.job.is_some());
    let s = s.apply(Action::Failed { id: 2, message: "not an image.".into() });
    let error = s.error.clone().unwrap();
    assert!(error.contains("notes.txt") && error.contains("not an image") && !error.contains(".."), "{error}");
    assert_eq!(s.photo.as_ref().unwrap().name, "a.jpg", "earlier photo kept");

    let s = s.apply(Action::Started { id: 3, name: "b.jpg".into(), at_ms: 0.0 });
    let s = s.apply(Action::Done { id: 3, analysis: analysis(vec![]) });
    assert!(s.error.is_none(), "a good photo clears the error");
    assert_eq!(s.photo.as_ref().unwrap().name, "b.jpg");
}

#[test]
fn marker_size_entry() {
    assert_eq!(parse_mm("94"), Some(94.0));
    assert_eq!(parse_mm(" 47,5 "), Some(47.5));
    assert_eq!(parse_mm("0"), None);
    assert_eq!(parse_mm("abc"), None);
    assert_eq!(parse_mm("5000"), None);
    let s = Rc::new(AppState::new(94.0));
    let s = s.apply(Action::MarkerMmInput("47".into()));
    assert_eq!(s.marker_mm, 47.0);
    let s = s.apply(Action::MarkerMmInput("4x".into()));
    assert_eq!(s.marker_mm, 47.0, "an invalid entry keeps the last valid size");
    assert!(!s.marker_mm_valid());
}

#[test]
fn the_surest_then_largest_marker_gives_the_scale() {
    let photo = |markers| PhotoResult { name: "p".into(), analysis: analysis(markers) };
    assert_eq!(photo(vec![]).primary_marker(), None);
    assert_eq!(photo(vec![marker(1, 50.0, 0.8), marker(2, 40.0, 1.0)]).primary_marker(), Some(1));
    assert_eq!(photo(vec![marker(1, 50.0, 1.0), marker(2, 80.0, 1.0)]).primary_marker(), Some(1));
    assert_eq!(format_sig(2.86051, 5), "2.8605");
    assert_eq!(format_sig(12.3456, 5), "12.346");
    assert_eq!(format_sig(0.34958, 3), "0.350");
}

#[test]
fn two_point_tools_end_at_their_second_point_and_paths_when_finished() {
    use crate::app::state::Tool;
    use crate::measure::Roi;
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

#[test]
fn undo_redo_and_escape_work_as_in_an_editor() {
    use crate::app::state::Tool;
    let p = Point::new;
    let line = vec![Action::Tool(Some(Tool::Width)), Action::Point(p(1.0, 1.0)), Action::Point(p(2.0, 1.0))];
    let s = after([line.clone(), vec![Action::Undo]].concat());
    assert!(s.drawing.rois.is_empty() && s.drawing.can_redo());
    let s = s.apply(Action::Redo);
    assert_eq!(s.drawing.rois.len(), 1);
    assert!(!s.drawing.can_redo());
    // Escape drops the shape being drawn, then, pressed again, the tool.
    let s = s.apply(Action::Point(p(5.0, 5.0))).apply(Action::Escape);
    assert!(s.drawing.draft.is_empty() && s.drawing.tool.is_some());
    let s = s.apply(Action::Escape);
    assert_eq!(s.drawing.tool, None);
    // Deleting is undoable too.
    let s = s.apply(Action::DeleteRoi(0));
    assert!(s.drawing.rois.is_empty());
    assert_eq!(s.apply(Action::Undo).drawing.rois.len(), 1);
}

#[test]
fn on_a_tilted_photo_the_marker_measures_each_roi_on_the_surface_where_it_lies() {
    use crate::app::state::Tool;
    use crate::geometry::Homography;
    // Surface mm → photo px: 4 px/mm at the marker, foreshortened to the right.
    let h = Homography([4.0, 0.0, 40.0, 0.0, 4.0, 40.0, 1e-3, 0.0, 1.0]);
    let on_photo = |x: f64, y: f64| h.apply(Point::new(x, y));
    let mut m = marker(3, 0.0, 1.0);
    m.corners = [on_photo(0.0, 0.0), on_photo(50.0, 0.0), on_photo(50.0, 50.0), on_photo(0.0, 50.0)];
    let s = after(vec![
        Action::Started { id: 1, name: "tilted.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 1, analysis: analysis(vec![m]) },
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

#[test]
fn the_reference_line_gives_a_scale_once_its_length_is_typed() {
    use crate::app::inspections::record::ScaleChoice;
    use crate::app::state::Tool;
    let p = Point::new;
    let s =
        after(vec![Action::Tool(Some(Tool::Reference)), Action::Point(p(0.0, 0.0)), Action::Point(p(300.0, 400.0))]);
    assert!(s.drawing.rois.is_empty(), "a reference line is not an ROI");
    assert_eq!(s.reference_scale(), None);
    let s = s.apply(Action::ReferenceMm("250".into()));
    let (choice, scale) = s.scale().unwrap();
    assert_eq!(choice, ScaleChoice::Reference);
    assert!((scale.px_per_mm - 2.0).abs() < 1e-12, "{}", scale.px_per_mm);
    assert!(s.apply(Action::ReferenceMm("zero".into())).scale().is_none());
}

/// A photo of 640 × 480 shown, with a line drawn and the tool put down.
fn with_a_line() -> Vec<Action> {
    use crate::app::state::Tool;
    vec![
        Action::Started { id: 1, name: "a.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 1, analysis: analysis(vec![]) },
        Action::Tool(Some(Tool::Line)),
        Action::Point(Point::new(10.0, 10.0)),
        Action::Point(Point::new(110.0, 10.0)),
        Action::Tool(None),
    ]
}

#[test]
fn shapes_are_selected_only_in_select_mode_and_only_if_they_exist() {
    use crate::app::state::Tool;
    use crate::view::Target;
    let s = after(with_a_line());
    let s = s.clone().apply(Action::Select(Some(Target::Roi(0))));
    assert_eq!(s.drawing.selected, Some(Target::Roi(0)));
    assert_eq!(
        s.clone().apply(Action::Select(Some(Target::Roi(3)))).drawing.selected,
        Some(Target::Roi(0)),
        "no such ROI"
    );
    assert_eq!(
        s.clone().apply(Action::Select(Some(Target::Reference))).drawing.selected,
        Some(Target::Roi(0)),
        "no reference line"
    );
    assert_eq!(s.clone().apply(Action::Escape).drawing.selected, None, "Escape clears it");
    // Picking a drawing tool clears it, and drawing tools select nothing.
    let s = s.clone().apply(Action::Tool(Some(Tool::Polyline)));
    assert_eq!(s.drawing.selected, None);
    assert_eq!(s.clone().apply(Action::Select(Some(Target::Roi(0)))).drawing.selected, None);
}

#[test]
fn a_table_row_selects_its_shape_even_while_a_tool_is_in_hand_but_not_mid_shape() {
    use crate::app::state::Tool;
    use crate::view::Target;
    let mut actions = with_a_line();
    actions.pop(); // the line tool stays in hand
    let s = after(actions);
    assert_eq!(s.drawing.tool, Some(Tool::Line));
    let picked = s.clone().apply(Action::SelectRow(0));
    assert_eq!((picked.drawing.tool, picked.drawing.selected), (None, Some(Target::Roi(0))));
    assert_eq!(s.clone().apply(Action::SelectRow(1)).drawing, s.drawing, "no such row");
    let drawing = s.apply(Action::Point(Point::new(300.0, 300.0)));
    let kept = drawing.clone().apply(Action::SelectRow(0));
    assert_eq!(kept.drawing, drawing.drawing, "the half-drawn line is not lost");
}

#[test]
fn a_vertex_drag_is_one_undo_step() {
    use crate::measure::Roi;
    use crate::view::Target;
    let p = Point::new;
    let s = after(with_a_line()).apply(Action::Select(Some(Target::Roi(0))));
    let drag = |s: Rc<AppState>| {
        [p(120.0, 12.0), p(140.0, 20.0), p(160.0, 30.0)]
            .into_iter()
            .fold(s, |s, to| s.clone().apply(Action::MoveVertex { target: Target::Roi(0), vertex: 1, to }))
            .apply(Action::EndMove)
    };
    let moved = drag(s.clone());
    assert_eq!(moved.drawing.rois, vec![Roi::Line { a: p(10.0, 10.0), b: p(160.0, 30.0) }]);
    let undone = moved.clone().apply(Action::Undo);
    assert_eq!(
        undone.drawing.rois,
        vec![Roi::Line { a: p(10.0, 10.0), b: p(110.0, 10.0) }],
        "the whole drag undone at once"
    );
    assert_eq!(undone.clone().apply(Action::Redo).drawing.rois, moved.drawing.rois);
    // The line's own undo step is still there below the drag's.
    assert!(undone.clone().apply(Action::Undo).drawing.rois.is_empty());
    // A grab without a move leaves no undo step.
    let still =
        s.apply(Action::MoveVertex { target: Target::Roi(0), vertex: 1, to: p(110.0, 10.0) }).apply(Action::EndMove);
    assert!(still.clone().apply(Action::Undo).drawing.rois.is_empty(), "undo goes straight to before the line");
    // The reference line's ends move the same way, and change its scale.
    let s = after(vec![
        Action::Tool(Some(crate::app::state::Tool::Reference)),
        Action::Point(p(0.0, 0.0)),
        Action::Point(p(100.0, 0.0)),
        Action::Tool(None),
        Action::ReferenceMm("50".into()),
    ]);
    assert!((s.reference_scale().unwrap().px_per_mm - 2.0).abs() < 1e-12);
    let s =
        s.apply(Action::MoveVertex { target: Target::Reference, vertex: 1, to: p(200.0, 0.0) }).apply(Action::EndMove);
    assert!((s.reference_scale().unwrap().px_per_mm - 4.0).abs() < 1e-12);
    assert!((s.clone().apply(Action::Undo).reference_scale().unwrap().px_per_mm - 2.0).abs() < 1e-12);
}

#[test]
fn the_selected_shape_is_deleted_in_one_undoable_step() {
    use crate::view::Target;
    let s = after(with_a_line());
    // Nothing selected: nothing deleted.
    assert_eq!(s.clone().apply(Action::DeleteSelected).drawing.rois.len(), 1);
    let s = s.clone().apply(Action::Select(Some(Target::Roi(0)))).apply(Action::DeleteSelected);
    assert!(s.drawing.rois.is_empty() && s.drawing.selected.is_none());
    let back = s.clone().apply(Action::Undo);
    assert_eq!(back.drawing.rois.len(), 1);
    assert!(back.clone().apply(Action::Redo).drawing.rois.is_empty());
    // Undo past a selected ROI's creation drops the selection with it.
    let s = after(with_a_line()).apply(Action::Select(Some(Target::Roi(0)))).apply(Action::Undo);
    assert!(s.drawing.rois.is_empty() && s.drawing.selected.is_none());
}

#[test]
fn zoom_and_pan_stay_out_of_the_undo_history_and_reset_with_a_new_photo() {
    use crate::view::Viewport;
    let s = after(with_a_line()).apply(Action::ZoomBy(4.0));
    assert_eq!(s.view.zoom, 4.0);
    let (corner, size) = s.view.visible((640.0, 480.0));
    assert_eq!((corner.x + size.x / 2.0, corner.y + size.y / 2.0), (320.0, 240.0), "zoomed about the middle");
    let s = s.clone().apply(Action::View(Viewport { zoom: 8.0, origin: Point::new(1e6, -5.0) }));
    assert_eq!(s.view, Viewport { zoom: 8.0, origin: Point::new(560.0, 0.0) }, "kept within the photo");
    let undone = s.clone().apply(Action::Undo);
    assert!(undone.drawing.rois.is_empty());
    assert_eq!(undone.view, s.view, "undo leaves the view alone");
    assert_eq!(s.clone().apply(Action::FitView).view, Viewport::FIT);
    let s = s
        .apply(Action::Started { id: 2, name: "b.jpg".into(), at_ms: 0.0 })
        .apply(Action::Done { id: 2, analysis: analysis(vec![]) });
    assert_eq!(s.view, Viewport::FIT);
    // Without a photo there is nothing to zoom.
    assert_eq!(after(vec![Action::ZoomBy(2.0)]).view, Viewport::FIT);
}

/// A photo chosen and analysed (job 1), a line and a reference line drawn,
/// the reference picked as the scale.
fn measured_inspection() -> Rc<AppState> {
    use crate::app::inspections::record::ScaleChoice;
    use crate::app::state::Tool;
    let p = Point::new;
    after(vec![
        Action::Started { id: 1, name: "wall.jpg".into(), at_ms: 1_700_000_000_000.0 },
        Action::PhotoFile(PendingPhoto {
            job: 1,
            bytes: 17,
            mime: "image/jpeg".into(),
            local_time: "2023-11-14 22:13".into(),
        }),
        Action::Done { id: 1, analysis: analysis(vec![marker(7, 94.0, 1.0)]) },
        Action::Tool(Some(Tool::Line)),
        Action::Point(p(10.0, 10.0)),
        Action::Point(p(310.0, 410.0)),
        Action::Tool(Some(Tool::Reference)),
        Action::Point(p(0.0, 0.0)),
        Action::Point(p(0.0, 200.0)),
        Action::ReferenceMm("100".into()),
        Action::ChooseScale(ScaleChoice::Reference),
        Action::EditSite(SiteEdit::Structure("Bridge A12".into())),
        Action::EditSite(SiteEdit::Location("Pier 3, north face".into())),
    ])
}

#[test]
fn each_shape_keeps_its_description_through_undo_delete_and_reopening() {
    use crate::app::inspections::defect::{Defect, DefectEdit, DefectKind};
    use crate::app::state::Tool;
    let p = Point::new;
    let edit = |index, edit| Action::EditDefect { index, edit };
    let s = measured_inspection().apply(Action::Tool(Some(Tool::Width)));
    let s = s.apply(Action::Point(p(50.0, 50.0))).apply(Action::Point(p(54.0, 50.0))).apply(Action::Tool(None));
    let kinds: Vec<_> = s.drawing.defects.iter().map(|d| d.kind).collect();
    assert_eq!(kinds, vec![None, Some(DefectKind::Crack)], "a width gauge measures a crack; a line, whatever it is");

    // Typing a name is one undo step, whatever its length; the type another.
    let typed = ["S", "Sp", "Spall 1"].into_iter().fold(s.clone(), |s, t| s.apply(edit(0, DefectEdit::Name(t.into()))));
    let typed = typed.apply(edit(0, DefectEdit::Kind(Some(DefectKind::Spall))));
    let typed = typed.apply(edit(0, DefectEdit::Note("under the drain, wet".into())));
    let spall = Defect { kind: Some(DefectKind::Spall), name: "Spall 1".into(), note: "under the drain, wet".into() };
    assert_eq!(typed.drawing.defects[0], spall);
    let row = typed.measurements().remove(0).unwrap();
    assert_eq!(
        (row.name.as_str(), row.defect.as_str(), row.note.as_str()),
        ("Spall 1", "spall", "under the drain, wet")
    );
    let back = typed.clone().apply(Action::Undo);
    assert_eq!(back.drawing.defects[0].note, "", "the note undone alone");
    let back = back.apply(Action::Undo).apply(Action::Undo);
    assert_eq!(back.drawing.defects[0], Defect::default(), "then the type, then the whole name");
    assert_eq!(back.drawing.rois.len(), 2, "the shapes stay");
    assert_eq!(typed.clone().apply(edit(7, DefectEdit::Name("x".into()))).drawing, typed.drawing, "no such ROI");

    // Deleting a shape takes its description along; undo brings both back.
    let deleted = typed.clone().apply(Action::DeleteRoi(0));
    assert_eq!(deleted.drawing.defects.len(), 1);
    assert_eq!(deleted.drawing.defects[0].kind, Some(DefectKind::Crack));
    assert_eq!(deleted.apply(Action::Undo).drawing.defects[0], spall);

    // Kept in the record, and restored from it.
    let record = Rc::new(typed.inspection_record(42.0).unwrap());
    assert_eq!(record.defects.len(), 2);
    assert_eq!(record.results[0].defect, "spall");
    let fresh = after(vec![Action::Reopen { job: 9, record: record.clone(), at_ms: 0.0 }]);
    let reopened = fresh.apply(Action::Done { id: 9, analysis: analysis(vec![marker(7, 94.0, 1.0)]) });
    assert_eq!(reopened.drawing.defects, record.defects);
    // A record from before descriptions: each shape gets an empty one.
    let mut old = (*record).clone();
    old.defects.clear();
    let fresh = after(vec![Action::Reopen { job: 9, record: Rc::new(old), at_ms: 0.0 }]);
    let reopened = fresh.apply(Action::Done { id: 9, analysis: analysis(vec![]) });
    assert_eq!(reopened.drawing.defects, vec![Defect::default(); 2]);
}

#[test]
fn a_new_photo_becomes_an_inspection_named_after_it() {
    let s = measured_inspection();
    let current = s.inspection.as_ref().expect("an inspection");
    assert_eq!(current.name, "wall 2023-11-14 22:13", "the photo's stem and when it was chosen");
    assert!(!current.photo_kept);
    assert_eq!(current.created_ms, 1_700_000_000_000.0);
    // A photo without its file handed in is not kept (nothing to reopen).
    let s = after(vec![
        Action::Started { id: 2, name: "x.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 2, analysis: analysis(vec![]) },
    ]);
    assert!(s.inspection.is_none());
}

#[test]
fn an_inspection_round_trips_through_its_json_with_the_documented_fields() {
    use crate::app::inspections::record::{FORMAT, Inspection, VERSION};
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
        "site",
        "marker_mm",
        "analysis",
        "rois",
        "defects",
        "reference",
        "reference_mm_text",
        "scale_choice",
        "texture",
        "scale",
        "results",
    ] {
        assert!(v.get(field).is_some(), "field {field} missing: {v}");
    }
    assert_eq!(v["site"]["structure"], "Bridge A12");
    assert_eq!(v["site"]["location"], "Pier 3, north face");
    assert!(v["site"]["position"].is_null());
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

    let newer = record.to_json().replace("\"version\":1", "\"version\":2");
    assert!(Inspection::from_json(&newer).unwrap_err().contains("newer"));
    let other = record.to_json().replace(FORMAT, "something-else");
    assert!(Inspection::from_json(&other).is_err());
}

#[test]
fn a_reopened_inspection_is_restored_when_its_photo_is_analysed_again() {
    use crate::app::state::Texture;
    let s = measured_inspection();
    // With a texture estimate too, which must come back without a rerun.
    let s = s
        .apply(Action::EstimateStarted { id: 5 })
        .apply(Action::EstimateDone { id: 5, estimate: Box::new(texture_estimate()) });
    let record = Rc::new(s.inspection_record(42.0).unwrap());

    // A fresh page: reopen it, the photo analysed again under job 9.
    let fresh = after(vec![Action::Reopen { job: 9, record: record.clone(), at_ms: 0.0 }]);
    assert_eq!(fresh.job.as_ref().map(|j| j.id), Some(9), "the photo is being analysed");
    let late = fresh.clone().apply(Action::Done { id: 8, analysis: analysis(vec![]) });
    assert!(late.inspection.is_none(), "an answer for another job restores nothing");
    let back = fresh.apply(Action::Done { id: 9, analysis: analysis(vec![marker(7, 94.0, 1.0)]) });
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

#[test]
fn closing_the_open_inspection_leaves_an_empty_app_and_renaming_is_kept() {
    let s = measured_inspection().apply(Action::RenameInspection("North pier, crack 3".into()));
    assert_eq!(s.inspection_record(0.0).unwrap().name, "North pier, crack 3");
    let s = s.apply(Action::CloseInspection);
    assert!(s.photo.is_none() && s.inspection.is_none() && s.drawing.rois.is_empty() && s.drawing.reference.is_none());
    assert!(s.inspection_record(0.0).is_none());
    let s = s.apply(Action::ShowError("quota".into()));
    assert_eq!(s.error.as_deref(), Some("quota"));
}

#[test]
fn the_site_is_kept_with_the_inspection_and_the_next_photo_is_of_the_same_structure() {
    use crate::app::inspections::site::Position;
    let s = measured_inspection();
    let at = Position::checked(46.5, 6.6, 8.0, 1.0).unwrap();
    let s = s.apply(Action::EditSite(SiteEdit::Position(Some(at))));
    let record = s.inspection_record(0.0).unwrap();
    assert_eq!(record.site.structure, "Bridge A12");
    assert_eq!(record.site.position, Some(at));
    let summary = record.summary();
    assert_eq!((summary.structure.as_str(), summary.location.as_str()), ("Bridge A12", "Pier 3, north face"));

    let next = s
        .clone()
        .apply(Action::Started { id: 2, name: "next.jpg".into(), at_ms: 1_700_000_100_000.0 })
        .apply(Action::PhotoFile(PendingPhoto { job: 2, bytes: 9, mime: "image/jpeg".into(), local_time: "t".into() }))
        .apply(Action::Done { id: 2, analysis: analysis(vec![]) });
    let site = &next.inspection.as_ref().unwrap().site;
    assert_eq!(site.structure, "Bridge A12", "the structure carries over");
    assert!(site.location.is_empty() && site.position.is_none(), "the element and the position do not: {site:?}");

    let closed = next.apply(Action::CloseInspection).apply(Action::EditSite(SiteEdit::Location("x".into())));
    assert!(closed.inspection.is_none(), "no inspection, nothing edited");
}

/// A texture estimate of 50 patches around 3 px/mm, as the worker sends it.
fn texture_estimate() -> crate::app::protocol::TextureEstimate {
    crate::app::protocol::TextureEstimate {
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
        workers: 2,
        ms: 12.0,
        model: None,
        correction: None,
    }
}

#[test]
fn a_texture_estimate_keeps_the_name_of_the_model_that_made_it() {
    use crate::app::inspections::record::ScaleChoice;
    use crate::app::protocol::ModelInfo;
    let model = |name: &str| ModelInfo {
        name: name.into(),
        url: format!("blob:{name}"),
        imported: true,
        summary: "MobileNetV2".into(),
        accuracy: "4.8 % on 9 held-out photos.".into(),
    };
    let s = measured_inspection().apply(Action::Model(model("pier-3.lise")));
    let s = s
        .apply(Action::EstimateStarted { id: 5 })
        .apply(Action::EstimateDone { id: 5, estimate: Box::new(texture_estimate()) });
    // Another model chosen afterwards does not rename the estimate made before.
    let s = s.apply(Action::Model(model("deck.lise"))).apply(Action::ChooseScale(ScaleChoice::Texture));
    let record = s.inspection_record(42.0).unwrap();
    let used = record.texture.as_ref().and_then(|t| t.model.as_ref()).expect("the estimate names its model");
    assert_eq!((used.name.as_str(), used.accuracy.as_str()), ("pier-3.lise", "4.8 % on 9 held-out photos."));
    let footer = s.png_footer(1.0);
    assert!(footer[0].contains("of the model “pier-3.lise” from 50 patches"), "{footer:?}");
    let json = serde_json::to_value(&record).unwrap();
    assert_eq!(json["scale"]["source"]["model"], "pier-3.lise", "{}", json["scale"]);
    // An estimate kept before models were named reads back without one.
    let mut old = json["texture"].clone();
    old.as_object_mut().unwrap().remove("model");
    let old: crate::app::protocol::TextureEstimate = serde_json::from_value(old).unwrap();
    assert_eq!(old.model, None);
}

/// A model as the worker describes it, at `blob:<name>`; imported unless it is the demo model.
fn model(name: &str) -> crate::app::protocol::ModelInfo {
    crate::app::protocol::ModelInfo {
        name: name.into(),
        url: format!("blob:{name}"),
        imported: name != "demo.lise",
        summary: String::new(),
        accuracy: String::new(),
    }
}

/// Bridge A12's correction of the demo model: ×0.8, earned on 4 photos.
fn demo_correction() -> crate::app::protocol::AppliedCorrection {
    crate::app::protocol::AppliedCorrection {
        factor: 0.8,
        structure: "Bridge A12".into(),
        model: "demo.lise".into(),
        photos: 4,
        error_before: 25.0,
        error_after: 3.0,
    }
}

#[test]
fn a_structure_correction_applies_to_its_models_estimates_and_is_undone_whole() {
    use crate::app::inspections::record::ScaleChoice;
    use crate::app::protocol::AppliedCorrection;
    use crate::app::state::Texture;
    let correction = demo_correction();
    let s = measured_inspection()
        .apply(Action::Model(model("demo.lise")))
        .apply(Action::Correction(Some(correction.clone())));
    let s = s
        .apply(Action::EstimateStarted { id: 5 })
        .apply(Action::EstimateDone { id: 5, estimate: Box::new(texture_estimate()) });
    let Texture::Done { estimate, .. } = &s.texture else { panic!("no estimate") };
    assert!((estimate.px_per_mm - 2.4).abs() < 1e-12 && (estimate.per_patch[0][3] - 3.2).abs() < 1e-12, "{estimate:?}");
    assert_eq!(estimate.interval.map(|[lo, _]| (lo * 1e9).round() / 1e9), Some(2.24));
    let s = s.apply(Action::ChooseScale(ScaleChoice::Texture));
    let footer = s.png_footer(1.0);
    assert!(footer[0].contains("corrected ×0.800 for “Bridge A12” (4 photos)"), "{footer:?}");
    let record = s.inspection_record(1.0).unwrap();
    assert_eq!(record.texture.as_ref().and_then(|t| t.correction.as_ref()), Some(&correction), "kept in the record");
    // Undone: the estimate is the model's own again.
    let undone = s.apply(Action::Correction(None));
    let Texture::Done { estimate, .. } = &undone.texture else { panic!("no estimate") };
    assert!(estimate.correction.is_none() && (estimate.px_per_mm - 3.0).abs() < 1e-12, "{estimate:?}");
    assert!((estimate.p75 - 3.2).abs() < 1e-12);
    // A correction fitted for another model is not applied to this one's estimate.
    let other = AppliedCorrection { model: "pier-3.lise".into(), ..correction };
    let s = undone.apply(Action::Correction(Some(other)));
    let Texture::Done { estimate, .. } = &s.texture else { panic!("no estimate") };
    assert!(estimate.correction.is_none() && (estimate.px_per_mm - 3.0).abs() < 1e-12, "{estimate:?}");
}

#[test]
fn a_structures_tuned_model_reads_its_estimates_names_them_and_takes_no_correction_on_top() {
    use crate::app::state::Texture;
    let correction = demo_correction();
    let s = measured_inspection()
        .apply(Action::Model(model("demo.lise")))
        .apply(Action::Correction(Some(correction)))
        .apply(Action::Tuned(Some(model("demo-Bridge-A12.lise"))));
    assert_eq!(s.estimate_model().map(|m| m.url.as_str()), Some("blob:demo-Bridge-A12.lise"));
    assert_eq!(s.model.as_ref().map(|m| m.name.as_str()), Some("demo.lise"), "the model in use stays");
    let s = s
        .apply(Action::EstimateStarted { id: 6 })
        .apply(Action::EstimateDone { id: 6, estimate: Box::new(texture_estimate()) });
    let Texture::Done { estimate, .. } = &s.texture else { panic!("no estimate") };
    assert_eq!(estimate.model.as_ref().map(|m| m.name.as_str()), Some("demo-Bridge-A12.lise"));
    assert!(estimate.correction.is_none() && (estimate.px_per_mm - 3.0).abs() < 1e-12, "{estimate:?}");
    // Set aside: estimates come from the model in use again.
    let s = s.apply(Action::Tuned(None));
    assert_eq!(s.estimate_model().map(|m| m.name.as_str()), Some("demo.lise"));
}

#[test]
fn the_png_footer_names_the_scale_its_source_and_any_downscaling() {
    let s = measured_inspection();
    let lines = s.png_footer(1.0);
    assert_eq!(lines[0], "Scale 2.000 px/mm from the reference line of 100 mm", "{lines:?}");
    assert!(lines[1].contains("640 × 480 px"), "{lines:?}");
    assert_eq!(lines[2], "Bridge A12 · Pier 3, north face", "{lines:?}");
    assert_eq!(lines.len(), 3, "no note at full size");
    let smaller = s.png_footer(0.5);
    assert!(smaller[3].contains("50 %"), "{smaller:?}");
    assert!(AppState::new(94.0).png_footer(1.0)[0].starts_with("No scale"));
}

/// The browser tests of the stores keep this record (`tests/fixtures/inspection.json`):
/// it must stay what the state makes. `LISE_WRITE_FIXTURES=1` rewrites it.
#[test]
fn the_committed_example_record_is_what_the_state_makes() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/inspection.json");
    let made = measured_inspection().inspection_record(5.0).unwrap();
    if std::env::var_os("LISE_WRITE_FIXTURES").is_some() {
        std::fs::write(path, made.to_json_pretty() + "\n").unwrap();
    }
    let kept = std::fs::read_to_string(path).expect("tests/fixtures/inspection.json");
    assert_eq!(crate::app::inspections::record::Inspection::from_json(&kept).unwrap(), made);
}

#[test]
fn a_started_model_counts_only_for_the_photo_shown_and_the_model_its_estimates_use() {
    use crate::app::protocol::EngineReady;
    let ready =
        |photo, model: &str| EngineReady { photo, model: model.into(), backend: "cpu".into(), started_ms: Some(120.0) };
    let s = after(vec![
        Action::Model(model("demo.lise")),
        Action::Started { id: 4, name: "a.jpg".into(), at_ms: 0.0 },
        Action::Done { id: 4, analysis: analysis(vec![]) },
    ]);
    assert!(s.engine_ready("blob:demo.lise").is_none(), "nothing started yet");
    let s = s.apply(Action::EngineReady(ready(4, "blob:demo.lise")));
    assert_eq!(s.engine_ready("blob:demo.lise").and_then(|e| e.started_ms), Some(120.0));
    assert!(s.engine_ready("blob:demo-Bridge-A12.lise").is_none(), "another model's estimates wait for theirs");
    // The next photo: what was started for the one before does not count.
    let s = s
        .apply(Action::Started { id: 5, name: "b.jpg".into(), at_ms: 0.0 })
        .apply(Action::Done { id: 5, analysis: analysis(vec![]) });
    assert!(s.engine_ready("blob:demo.lise").is_none());
    let s = s.apply(Action::EngineReady(EngineReady { started_ms: None, ..ready(5, "blob:demo.lise") }));
    assert!(s.engine_ready("blob:demo.lise").is_some_and(|e| e.started_ms.is_none()), "found started");
}
