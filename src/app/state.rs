//! The app's state and the one reducer that changes it.

use super::inspections::record::{
    Current, FORMAT, Inspection, PhotoInfo, Reopening, ScaleChoice, UsedScale, VERSION, default_name, new_id,
};
use super::protocol::{Analysis, Stage, TextureEstimate};
use super::storage::{self, valid_marker_mm};
use crate::geometry::Point;
use crate::marker::MarkerScale;
use crate::measure::ScaleField;
use crate::measure::{Perspective, ResultRow, Roi, Scale, ScaleSource, measure};
use crate::view::{Target, Viewport, hit};
use std::rc::Rc;
use web_sys::{Blob, ImageBitmap};
use yew::Reducible;

/// A photo that was decoded and searched, with what was found.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoResult {
    pub name: String,
    pub analysis: Analysis,
    /// What the page draws; `None` if the browser could make no bitmap.
    pub preview: Option<ImageBitmap>,
}

/// The photo being analysed now.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub id: u32,
    pub name: String,
    pub stage: Stage,
    pub started_ms: f64,
}

/// The texture estimate of the photo shown.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Texture {
    #[default]
    NotRun,
    Running {
        id: u32,
        done: usize,
        total: usize,
    },
    Done {
        id: u32,
        estimate: Rc<TextureEstimate>,
    },
    Failed(String),
}

/// The drawing tools: the five ROI shapes and the reference line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tool {
    Line,
    Polyline,
    Polygon,
    Rect,
    Width,
    Reference,
}

impl Tool {
    pub const ALL: [Tool; 6] = [Tool::Line, Tool::Polyline, Tool::Polygon, Tool::Rect, Tool::Width, Tool::Reference];

    /// The `data-testid` key and the keyboard shortcut.
    pub fn key(self) -> (&'static str, &'static str) {
        match self {
            Tool::Line => ("line", "l"),
            Tool::Polyline => ("polyline", "p"),
            Tool::Polygon => ("polygon", "g"),
            Tool::Rect => ("rect", "r"),
            Tool::Width => ("width", "w"),
            Tool::Reference => ("reference", "s"),
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Tool::Line => "Line",
            Tool::Polyline => "Crack length",
            Tool::Polygon => "Area",
            Tool::Rect => "Rectangle",
            Tool::Width => "Crack width",
            Tool::Reference => "Reference length",
        }
    }

    /// Two-point shapes end at their second point; paths end when finished.
    fn two_points(self) -> bool {
        !matches!(self, Tool::Polyline | Tool::Polygon)
    }

    fn min_points(self) -> usize {
        if self == Tool::Polygon { 3 } else { 2 }
    }

    /// What the user is told while drawing with it.
    pub fn hint(self) -> &'static str {
        match self {
            Tool::Polyline => "Click along the crack; double-click or press Enter to finish, Escape to cancel.",
            Tool::Polygon => "Click around the area; double-click or press Enter to close it, Escape to cancel.",
            Tool::Width => "Click the two edges of the crack, straight across it.",
            Tool::Reference => "Click both ends of something of known length, then type its length.",
            _ => "Click two points.",
        }
    }
}

/// The shapes as undo and redo keep them.
type Snapshot = (Vec<Roi>, Option<(Point, Point)>);

/// What the user is told in select mode, the mode with no drawing tool.
pub const SELECT_HINT: &str = "Click a shape to select it, drag its points to move them, Delete removes it. \
    Drag the photo to pan; wheel, pinch or + and − to zoom.";

/// How to move around the photo while a drawing tool is in use.
pub const NAVIGATE_HINT: &str = "Wheel or pinch to zoom; drag with the middle button or two fingers to pan.";

/// The shapes drawn on the photo, with their history for undo and redo.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Drawing {
    pub rois: Vec<Roi>,
    pub reference: Option<(Point, Point)>,
    /// The drawing tool in use; `None`: select mode.
    pub tool: Option<Tool>,
    /// The points of the shape being drawn.
    pub draft: Vec<Point>,
    /// The shape selected in select mode (highlighted, its vertices movable).
    pub selected: Option<Target>,
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    /// The shapes as they were when the vertex being dragged was grabbed:
    /// the whole drag becomes one undo step when it ends.
    drag_from: Option<Snapshot>,
}

impl Drawing {
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    fn snapshot(&self) -> Snapshot {
        (self.rois.clone(), self.reference)
    }

    fn remember(&mut self) {
        self.undo.push(self.snapshot());
        self.redo.clear();
    }

    /// Whether `target` names a shape that is there.
    fn exists(&self, target: Target) -> bool {
        hit::target_vertices(&self.rois, self.reference, target).is_some()
    }

    /// Puts vertex `vertex` of `target` at `to`; the first move of a drag
    /// remembers the shapes as they were.
    fn move_vertex(&mut self, target: Target, vertex: usize, to: Point) {
        if !self.exists(target) {
            return;
        }
        if self.drag_from.is_none() {
            self.drag_from = Some(self.snapshot());
        }
        match target {
            Target::Roi(i) => self.rois[i] = hit::with_vertex(&self.rois[i], vertex, to),
            Target::Reference => {
                if let Some((a, b)) = &mut self.reference {
                    match vertex {
                        0 => *a = to,
                        1 => *b = to,
                        _ => {}
                    }
                }
            }
        }
    }

    /// Ends a vertex drag: one undo step, if anything moved.
    fn end_move(&mut self) {
        if let Some(before) = self.drag_from.take()
            && before != self.snapshot()
        {
            self.undo.push(before);
            self.redo.clear();
        }
    }

    /// Removes the selected shape (an ROI or the reference line).
    fn delete_selected(&mut self) {
        match self.selected.take() {
            Some(Target::Roi(i)) if i < self.rois.len() => {
                self.remember();
                self.rois.remove(i);
            }
            Some(Target::Reference) if self.reference.is_some() => {
                self.remember();
                self.reference = None;
            }
            _ => {}
        }
    }

    fn add_point(&mut self, p: Point) {
        let Some(tool) = self.tool else { return };
        if self.draft.last() == Some(&p) {
            return;
        }
        self.draft.push(p);
        if tool.two_points() && self.draft.len() == 2 {
            self.finish();
        }
    }

    fn finish(&mut self) {
        let Some(tool) = self.tool else { return };
        let points = std::mem::take(&mut self.draft);
        if points.len() < tool.min_points() {
            return;
        }
        self.remember();
        let (a, b) = (points[0], points[points.len() - 1]);
        match tool {
            Tool::Line => self.rois.push(Roi::Line { a, b }),
            Tool::Rect => self.rois.push(Roi::Rect { a, b }),
            Tool::Width => self.rois.push(Roi::Width { a, b }),
            Tool::Polyline => self.rois.push(Roi::Polyline { points }),
            Tool::Polygon => self.rois.push(Roi::Polygon { points }),
            Tool::Reference => self.reference = Some((a, b)),
        }
    }

    fn step(&mut self, back: bool) {
        let (from, to) = if back { (&mut self.undo, &mut self.redo) } else { (&mut self.redo, &mut self.undo) };
        if let Some((rois, reference)) = from.pop() {
            to.push((std::mem::replace(&mut self.rois, rois), std::mem::replace(&mut self.reference, reference)));
        }
        self.draft.clear();
        self.drag_from = None;
        self.selected = self.selected.filter(|&t| self.exists(t));
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct AppState {
    /// The marker's printed side, mm (the last valid entry).
    pub marker_mm: f64,
    /// What the marker-size field holds, valid or not.
    pub marker_mm_text: String,
    pub job: Option<Job>,
    /// The last photo analysed successfully; kept when a later file fails.
    pub photo: Option<Rc<PhotoResult>>,
    /// The id the shown photo was analysed under (the worker keeps it by it).
    pub photo_id: u32,
    pub texture: Texture,
    pub drawing: Drawing,
    /// Zoom and pan of the photo: not part of the drawing, so never undone.
    pub view: Viewport,
    /// What the reference-length field holds, mm.
    pub reference_mm_text: String,
    /// The scale the user picked; `None`: the best there is.
    pub scale_choice: Option<ScaleChoice>,
    /// The model texture estimates use; `None` until its description loads.
    pub model: Option<super::model_store::ModelChoice>,
    pub error: Option<String>,
    /// The inspection shown, kept on the device ([`super::inspections`]).
    pub inspection: Option<Current>,
    /// The file of photo job `.0`, which becomes a new inspection's photo.
    pub pending_photo: Option<(u32, web_sys::Blob)>,
    /// An inspection whose photo is being analysed again, to be restored.
    pub reopening: Option<Reopening>,
}

impl AppState {
    pub fn new(marker_mm: f64) -> AppState {
        AppState {
            marker_mm,
            marker_mm_text: format_mm(marker_mm),
            job: None,
            photo: None,
            photo_id: 0,
            texture: Texture::NotRun,
            drawing: Drawing::default(),
            view: Viewport::FIT,
            reference_mm_text: String::new(),
            scale_choice: None,
            model: None,
            error: None,
            inspection: None,
            pending_photo: None,
            reopening: None,
        }
    }

    pub fn marker_mm_valid(&self) -> bool {
        parse_mm(&self.marker_mm_text).is_some()
    }

    /// The shown photo's size in pixels, as the viewport works in it.
    pub fn photo_size(&self) -> Option<(f64, f64)> {
        let a = &self.photo.as_ref()?.analysis;
        Some((f64::from(a.width), f64::from(a.height)))
    }
}

#[derive(Clone)]
pub enum Action {
    /// The user typed in the marker-size field.
    MarkerMmInput(String),
    /// A photo was chosen and handed to the analysis with this id.
    Started {
        id: u32,
        name: String,
        at_ms: f64,
    },
    Progress {
        id: u32,
        stage: Stage,
    },
    Done {
        id: u32,
        analysis: Analysis,
        preview: Option<ImageBitmap>,
    },
    Failed {
        id: u32,
        message: String,
    },
    DismissError,
    EstimateStarted {
        id: u32,
    },
    EstimateProgress {
        id: u32,
        done: usize,
        total: usize,
    },
    EstimateDone {
        id: u32,
        estimate: TextureEstimate,
    },
    EstimateFailed {
        id: u32,
        message: String,
    },
    /// Picks a drawing tool (`None`: stop drawing); drops an unfinished shape.
    Tool(Option<Tool>),
    /// A point clicked on the photo, in photo pixels.
    Point(Point),
    /// Ends the polyline or polygon being drawn.
    Finish,
    /// Drops the shape being drawn, or else stops drawing.
    Escape,
    Undo,
    Redo,
    DeleteRoi(usize),
    /// Selects a shape (`None`: nothing); only in select mode.
    Select(Option<Target>),
    /// A vertex of a shape dragged to a photo point; the drag's moves make
    /// one undo step when [`Action::EndMove`] comes.
    MoveVertex {
        target: Target,
        vertex: usize,
        to: Point,
    },
    EndMove,
    /// Removes the selected shape.
    DeleteSelected,
    /// A new zoom and pan (kept within the photo).
    View(Viewport),
    /// Zooms by this factor about the middle of what is shown.
    ZoomBy(f64),
    /// The whole photo again.
    FitView,
    ReferenceMm(String),
    ChooseScale(ScaleChoice),
    /// The model to estimate with from now on.
    Model(super::model_store::ModelChoice),
    /// Back to the bundled model, whose description follows.
    UseBundled,
    /// An imported file that is no model: the message; the model in use stays.
    ModelRefused {
        name: String,
        message: String,
    },
    /// The file of photo job `id`, kept as the new inspection's photo.
    PhotoFile {
        id: u32,
        file: web_sys::Blob,
    },
    /// A kept inspection is opened: its photo goes to analysis job `job`.
    Reopen {
        job: u32,
        record: Rc<Inspection>,
        photo: web_sys::Blob,
        at_ms: f64,
    },
    RenameInspection(String),
    /// Leaves the inspection shown (it was deleted): an empty app.
    CloseInspection,
    /// A problem to show that loses nothing (storage, export).
    ShowError(String),
    /// The bundled model could not be read: why.
    ModelUnavailable(String),
}

impl Reducible for AppState {
    type Action = Action;

    fn reduce(self: Rc<Self>, action: Action) -> Rc<Self> {
        let mut s = (*self).clone();
        match action {
            Action::MarkerMmInput(text) => {
                if let Some(mm) = parse_mm(&text) {
                    s.marker_mm = mm;
                    storage::save_marker_mm(mm);
                }
                s.marker_mm_text = text;
            }
            Action::Started { id, name, at_ms } => {
                s.job = Some(Job { id, name, stage: Stage::Reading, started_ms: at_ms });
            }
            Action::Progress { id, stage } => match s.job.as_mut() {
                Some(job) if job.id == id => job.stage = stage,
                _ => return self,
            },
            Action::Done { id, analysis, preview } => {
                let Some(job) = s.job.take_if(|j| j.id == id) else {
                    return self;
                };
                if let Some(old) = s.photo.as_ref().and_then(|p| p.preview.as_ref()) {
                    old.close();
                }
                s.photo = Some(Rc::new(PhotoResult { name: job.name, analysis, preview }));
                s.photo_id = id;
                s.texture = Texture::NotRun;
                s.drawing = Drawing::default();
                s.view = Viewport::FIT;
                s.scale_choice = None;
                s.error = None;
                on_photo_shown(&mut s, id, job.started_ms);
            }
            Action::Failed { id, message } => {
                let Some(job) = s.job.take_if(|j| j.id == id) else {
                    return self;
                };
                let message = message.trim().trim_end_matches('.');
                s.error = Some(format!("“{}” could not be used: {message}.", job.name));
            }
            Action::DismissError => s.error = None,
            Action::EstimateStarted { id } => s.texture = Texture::Running { id, done: 0, total: 0 },
            Action::EstimateProgress { id, done, total } => match &mut s.texture {
                Texture::Running { id: running, done: d, total: t } if *running == id => (*d, *t) = (done, total),
                _ => return self,
            },
            Action::EstimateDone { id, estimate } => match s.texture {
                Texture::Running { id: running, .. } if running == id => {
                    s.texture = Texture::Done { id, estimate: Rc::new(estimate) }
                }
                _ => return self,
            },
            Action::EstimateFailed { id, message } => match s.texture {
                Texture::Running { id: running, .. } if running == id => s.texture = Texture::Failed(message),
                _ => return self,
            },
            Action::Tool(tool) => {
                s.drawing.draft.clear();
                s.drawing.tool = tool;
                s.drawing.selected = None;
            }
            Action::Point(p) => s.drawing.add_point(p),
            Action::Finish => s.drawing.finish(),
            Action::Escape => {
                if !s.drawing.draft.is_empty() {
                    s.drawing.draft.clear();
                } else if s.drawing.tool.is_some() {
                    s.drawing.tool = None;
                } else {
                    s.drawing.selected = None;
                }
            }
            Action::Undo => s.drawing.step(true),
            Action::Redo => s.drawing.step(false),
            Action::DeleteRoi(i) if i < s.drawing.rois.len() => {
                s.drawing.remember();
                s.drawing.rois.remove(i);
                s.drawing.selected = None;
            }
            Action::DeleteRoi(_) => return self,
            Action::Select(target) => {
                if s.drawing.tool.is_some() || target.is_some_and(|t| !s.drawing.exists(t)) {
                    return self;
                }
                s.drawing.selected = target;
            }
            Action::MoveVertex { target, vertex, to } => s.drawing.move_vertex(target, vertex, to),
            Action::EndMove => s.drawing.end_move(),
            Action::DeleteSelected => s.drawing.delete_selected(),
            Action::View(view) => match s.photo_size() {
                Some(size) => s.view = view.clamped(size),
                None => return self,
            },
            Action::ZoomBy(factor) => match s.photo_size() {
                Some(size) => s.view = s.view.zoomed(factor, size),
                None => return self,
            },
            Action::FitView => s.view = Viewport::FIT,
            Action::ReferenceMm(text) => s.reference_mm_text = text,
            Action::ChooseScale(choice) => s.scale_choice = Some(choice),
            Action::Model(model) if !model.imported && s.model.as_ref().is_some_and(|m| m.imported) => {
                // The bundled model's description, arriving after the
                // imported model the user chose: that one stays.
                return self;
            }
            Action::UseBundled => s.model = None,
            Action::Model(model) => {
                if model.imported {
                    // A good import replaces the message of a refused one.
                    s.error = None;
                }
                s.model = Some(model);
            }
            Action::ModelRefused { name, message } => {
                let message = message.trim().trim_end_matches('.');
                s.error =
                    Some(format!("“{name}” was not imported as a model: {message}. The model in use is unchanged."));
            }
            a @ (Action::PhotoFile { .. }
            | Action::Reopen { .. }
            | Action::RenameInspection(_)
            | Action::CloseInspection
            | Action::ShowError(_)) => reduce_inspection(&mut s, a),
            Action::ModelUnavailable(message) => {
                let message = message.trim().trim_end_matches('.');
                s.error = Some(format!(
                    "The texture model could not be read: {message}. Marker and reference scales still work."
                ));
            }
        }
        Rc::new(s)
    }
}

/// A marker side typed by the user, if it is a sensible one. Accepts a comma
/// as the decimal separator.
pub fn parse_mm(text: &str) -> Option<f64> {
    text.trim().replace(',', ".").parse::<f64>().ok().filter(|v| valid_marker_mm(*v))
}

pub fn format_mm(mm: f64) -> String {
    let s = format!("{mm:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The texture's scale field across a tilted photo, for the readout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureTilt {
    /// The least and greatest px/mm at the photo's corners.
    pub lowest: f64,
    pub highest: f64,
    /// The field's px/mm at the marker's centre, when there is a marker.
    pub at_marker: Option<f64>,
}

impl AppState {
    /// The marker's scale of the shown photo, if it has a marker, with the
    /// plane its corners fix, so that ROIs are measured where they lie.
    pub fn marker_scale(&self) -> Option<Scale> {
        let photo = self.photo.as_ref()?;
        let m = &photo.analysis.markers[photo.primary_marker()?];
        let px_per_mm = MarkerScale::from_corners(&m.corners, self.marker_mm).px_per_mm;
        let scale = Scale::exact(px_per_mm, ScaleSource::Marker { dictionary: m.dictionary.clone(), id: m.id }).ok()?;
        Some(scale.with_perspective(Perspective::Marker { corners: m.corners, side_mm: self.marker_mm }))
    }

    /// The texture estimate as a scale, its range the middle half of the
    /// patches; with the tilt its patches show, when they show one.
    pub fn texture_scale(&self) -> Option<Scale> {
        let Texture::Done { estimate: e, .. } = &self.texture else { return None };
        let source = ScaleSource::Texture { patches: e.patches as u32, backend: e.backend.clone() };
        let scale = Scale::with_range(e.px_per_mm, e.p25.min(e.px_per_mm), e.p75.max(e.px_per_mm), source).ok()?;
        let analysis = &self.photo.as_ref()?.analysis;
        let points: Vec<(Point, f64)> = e.per_patch.iter().map(|p| (Point::new(p[0], p[1]), p[3])).collect();
        Some(match ScaleField::tilt_shown(&points, analysis.width, analysis.height) {
            Some(field) => scale.with_perspective(Perspective::Texture { field }),
            None => scale,
        })
    }

    /// How the texture estimate's scale changes across a tilted photo, when
    /// its patches show a tilt.
    pub fn texture_tilt(&self) -> Option<TextureTilt> {
        let Some(Perspective::Texture { field }) = self.texture_scale()?.perspective else { return None };
        let analysis = &self.photo.as_ref()?.analysis;
        let (lowest, highest) = field.range_over(analysis.width, analysis.height);
        let photo = self.photo.as_ref()?;
        let at_marker = photo
            .primary_marker()
            .map(|i| field.px_per_mm_at(crate::geometry::mean_point(&analysis.markers[i].corners)));
        Some(TextureTilt { lowest, highest, at_marker })
    }

    /// The reference line's scale, once it is drawn and its length typed.
    pub fn reference_scale(&self) -> Option<Scale> {
        let (a, b) = self.drawing.reference?;
        let mm = self.reference_mm_text.trim().replace(',', ".").parse::<f64>().ok()?;
        Scale::from_reference(a, b, mm).ok()
    }

    /// The scale measurements use: the one picked, else the marker's, the
    /// reference's, the texture's, in that order of trust.
    pub fn scale(&self) -> Option<(ScaleChoice, Scale)> {
        let of = |c: ScaleChoice| match c {
            ScaleChoice::Marker => self.marker_scale(),
            ScaleChoice::Texture => self.texture_scale(),
            ScaleChoice::Reference => self.reference_scale(),
        };
        let order = [ScaleChoice::Marker, ScaleChoice::Reference, ScaleChoice::Texture];
        self.scale_choice.into_iter().chain(order).find_map(|c| of(c).map(|s| (c, s)))
    }
}

impl PhotoResult {
    /// The marker the scale is read from when there are several: the surest
    /// read, then the largest in the photo.
    pub fn primary_marker(&self) -> Option<usize> {
        let markers = &self.analysis.markers;
        (0..markers.len()).max_by(|&a, &b| {
            let (ma, mb) = (&markers[a], &markers[b]);
            ma.quality
                .total_cmp(&mb.quality)
                .then(crate::geometry::perimeter(&ma.corners).total_cmp(&crate::geometry::perimeter(&mb.corners)))
        })
    }
}

impl AppState {
    /// Each ROI's result row under the scale in use, or why it has none.
    pub fn measurements(&self) -> Vec<Result<ResultRow, String>> {
        let scale = self.scale();
        self.drawing
            .rois
            .iter()
            .enumerate()
            .map(|(i, roi)| match &scale {
                Some((_, sc)) => measure(roi, sc).map(|m| ResultRow::new(i + 1, "", &m)).map_err(|e| e.to_string()),
                None => Err("no scale yet".into()),
            })
            .collect()
    }

    /// The open inspection as a record, stamped `updated_ms`; `None` while
    /// no photo is shown.
    pub fn inspection_record(&self, updated_ms: f64) -> Option<Inspection> {
        let current = self.inspection.as_ref()?;
        let photo = self.photo.as_ref()?;
        let a = &photo.analysis;
        Some(Inspection {
            format: FORMAT.into(),
            version: VERSION,
            id: current.id.clone(),
            name: current.name.clone(),
            created_ms: current.created_ms,
            updated_ms,
            photo: PhotoInfo {
                name: photo.name.clone(),
                width: a.width,
                height: a.height,
                bytes: current.photo.size() as u64,
                mime: current.photo.type_(),
            },
            marker_mm: self.marker_mm,
            analysis: a.clone(),
            rois: self.drawing.rois.clone(),
            reference: self.drawing.reference.map(|(a, b)| [a, b]),
            reference_mm_text: self.reference_mm_text.clone(),
            scale_choice: self.scale_choice,
            texture: match &self.texture {
                Texture::Done { estimate, .. } => Some((**estimate).clone()),
                _ => None,
            },
            scale: self.scale().map(|(choice, scale)| UsedScale { choice, scale }),
            results: self.measurements().into_iter().filter_map(Result::ok).collect(),
        })
    }
}

/// The reducer's part for inspections: a photo file handed in, an
/// inspection reopened, renamed or closed, a storage problem.
fn reduce_inspection(s: &mut AppState, action: Action) {
    match action {
        Action::PhotoFile { id, file } => s.pending_photo = Some((id, file)),
        Action::Reopen { job, record, photo, at_ms } => {
            s.job = Some(Job { id: job, name: record.photo.name.clone(), stage: Stage::Reading, started_ms: at_ms });
            s.reopening = Some(Reopening { job, record, photo });
        }
        Action::RenameInspection(name) => {
            if let Some(c) = s.inspection.as_mut() {
                c.name = name;
            }
        }
        Action::CloseInspection => close(s),
        Action::ShowError(message) => s.error = Some(message),
        _ => {}
    }
}

/// After photo `job` was analysed and shown: it is the inspection being
/// reopened, restored as it was kept, or a new one.
fn on_photo_shown(s: &mut AppState, job: u32, started_ms: f64) {
    let pending = s.pending_photo.take_if(|(id, _)| *id == job).map(|(_, f)| f);
    if let Some(r) = s.reopening.take_if(|r| r.job == job) {
        restore(s, &r.record);
        s.inspection = Some(Current {
            id: r.record.id.clone(),
            name: r.record.name.clone(),
            created_ms: r.record.created_ms,
            photo: r.photo,
            photo_kept: true,
        });
        return;
    }
    let name = s.photo.as_ref().map(|p| p.name.clone()).unwrap_or_default();
    s.inspection = pending.map(|photo| Current {
        id: new_id(started_ms, job),
        name: default_name(&name, started_ms),
        created_ms: started_ms,
        photo,
        photo_kept: false,
    });
}

/// Puts back what was drawn, typed and estimated; the markers come from the
/// new analysis of the same photo, so they are not taken from the record.
fn restore(s: &mut AppState, r: &Inspection) {
    s.drawing = Drawing::default();
    s.drawing.rois = r.rois.clone();
    s.drawing.reference = r.reference.map(|[a, b]| (a, b));
    s.reference_mm_text = r.reference_mm_text.clone();
    s.scale_choice = r.scale_choice;
    if valid_marker_mm(r.marker_mm) {
        s.marker_mm = r.marker_mm;
        s.marker_mm_text = format_mm(r.marker_mm);
    }
    s.texture = match &r.texture {
        Some(e) => Texture::Done { id: 0, estimate: Rc::new(e.clone()) },
        None => Texture::NotRun,
    };
}

/// Back to an empty app, as on a first visit.
fn close(s: &mut AppState) {
    if let Some(old) = s.photo.as_ref().and_then(|p| p.preview.as_ref()) {
        old.close();
    }
    s.photo = None;
    s.inspection = None;
    s.reopening = None;
    s.texture = Texture::NotRun;
    s.drawing = Drawing::default();
    s.reference_mm_text.clear();
    s.scale_choice = None;
}

/// The photo shown and the file it came from, while an inspection is open
/// (what the annotated PNG is drawn from).
pub fn photo_of(s: &AppState) -> Option<(&Rc<PhotoResult>, &Blob)> {
    Some((s.photo.as_ref()?, &s.inspection.as_ref()?.photo))
}
