//! The app's state and the one reducer that changes it, in plain Rust: it
//! builds and is tested on every target. Browser objects (a photo's file,
//! its preview bitmap) never enter it; the page keeps them by the photo's
//! analysis id ([`AppState::photo_id`]), and what touches the browser
//! (localStorage, closing a bitmap) happens on the page's side, in its
//! event handlers and effects.

mod drawing;
#[cfg(test)]
mod tests;

pub use drawing::{Drawing, NAVIGATE_HINT, SELECT_HINT, Tool};

use super::inspections::defect::{Defect, DefectEdit};
use super::inspections::record::{
    Current, FORMAT, Inspection, PendingPhoto, PhotoInfo, Reopening, ScaleChoice, UsedScale, VERSION, default_name,
    new_id,
};
use super::inspections::site::{Site, SiteEdit};
use super::protocol::{Analysis, AppliedCorrection, EngineReady, ModelInfo, Stage, TextureEstimate, UsedModel};
use crate::geometry::Point;
use crate::marker::MarkerScale;
use crate::measure::ScaleField;
use crate::measure::{Perspective, ResultRow, Scale, ScaleSource, format_sig, measure};
use crate::view::{Target, Viewport};
use std::rc::Rc;

/// A photo that was decoded and searched, with what was found. The page
/// keeps its file and preview bitmap under [`AppState::photo_id`].
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoResult {
    pub name: String,
    pub analysis: Analysis,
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
    pub model: Option<ModelInfo>,
    pub error: Option<String>,
    /// The inspection shown, kept on the device ([`super::inspections`]).
    pub inspection: Option<Current>,
    /// The file of a photo job, which becomes a new inspection's photo.
    pub pending_photo: Option<PendingPhoto>,
    /// An inspection whose photo is being analysed again, to be restored.
    pub reopening: Option<Reopening>,
    /// The open inspection's structure's correction for the model in use,
    /// applied to its texture estimates.
    pub correction: Option<AppliedCorrection>,
    /// The open inspection's structure's tuned model, when it has one for
    /// the model in use: texture estimates use it instead.
    pub tuned: Option<ModelInfo>,
    /// The model the worker started last, ahead of an estimate.
    pub engine: Option<EngineReady>,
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
            correction: None,
            tuned: None,
            engine: None,
        }
    }

    /// The worker's started model, if it is the one the shown photo's next
    /// estimate uses (`model_url`: its absolute URL).
    pub fn engine_ready(&self, model_url: &str) -> Option<&EngineReady> {
        self.engine.as_ref().filter(|e| self.photo.is_some() && e.photo == self.photo_id && e.model == model_url)
    }

    /// The model texture estimates use now: the structure's tuned model if
    /// there is one, else the model in use.
    pub fn estimate_model(&self) -> Option<&ModelInfo> {
        self.tuned.as_ref().or(self.model.as_ref())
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
        estimate: Box<TextureEstimate>,
    },
    EstimateFailed {
        id: u32,
        message: String,
    },
    /// The correction of the open inspection's structure for the model in
    /// use (`None`: there is none, or it was undone); the texture estimate
    /// shown is corrected or restored at once.
    Correction(Option<AppliedCorrection>),
    /// The tuned model of the open inspection's structure (`None`: none,
    /// or it was set aside): later texture estimates use it.
    Tuned(Option<ModelInfo>),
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
    /// A change to what ROI `index` is: its type, name or note.
    EditDefect {
        index: usize,
        edit: DefectEdit,
    },
    /// Selects a shape (`None`: nothing); only in select mode.
    Select(Option<Target>),
    /// A row of the results table picked: its ROI selected, in select mode
    /// (the drawing tool is put down), unless a shape is being drawn, which
    /// the click must not lose.
    SelectRow(usize),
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
    /// The model to estimate with was started in the worker for a photo.
    EngineReady(EngineReady),
    /// The model to estimate with from now on.
    Model(ModelInfo),
    /// Back to the bundled model, whose description follows.
    UseBundled,
    /// An imported file that is no model: the message; the model in use stays.
    ModelRefused {
        name: String,
        message: String,
    },
    /// The file of a photo job (which the page keeps), to become the new
    /// inspection's photo.
    PhotoFile(PendingPhoto),
    /// A kept inspection is opened: its photo (which the page keeps) goes
    /// to analysis job `job`.
    Reopen {
        job: u32,
        record: Rc<Inspection>,
        at_ms: f64,
    },
    RenameInspection(String),
    /// The open inspection's structure, location or position changes.
    EditSite(SiteEdit),
    /// Leaves the inspection shown (it was deleted): an empty app.
    CloseInspection,
    /// A problem to show that loses nothing (storage, export).
    ShowError(String),
    /// The bundled model could not be read: why.
    ModelUnavailable(String),
}

impl AppState {
    /// The state after `action`: this one itself when the action changes
    /// nothing (a stale answer, a move with no photo), so that nothing
    /// redraws for it.
    pub fn apply(self: Rc<Self>, action: Action) -> Rc<Self> {
        let mut s = (*self).clone();
        match action {
            Action::MarkerMmInput(text) => {
                if let Some(mm) = parse_mm(&text) {
                    s.marker_mm = mm;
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
            Action::Done { id, analysis } => {
                let Some(job) = s.job.take_if(|j| j.id == id) else {
                    return self;
                };
                s.photo = Some(Rc::new(PhotoResult { name: job.name, analysis }));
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
            Action::EstimateDone { id, mut estimate } => match s.texture {
                Texture::Running { id: running, .. } if running == id => {
                    estimate.model = estimate.model.or_else(|| s.estimate_model().map(UsedModel::from));
                    let estimate = match s.correction.clone() {
                        Some(c) if estimate.model.as_ref().is_some_and(|m| m.name == c.model) => estimate.corrected(c),
                        _ => *estimate,
                    };
                    s.texture = Texture::Done { id, estimate: Rc::new(estimate) }
                }
                _ => return self,
            },
            Action::Correction(correction) => {
                if s.correction == correction {
                    return self;
                }
                if let Texture::Done { id, estimate } = &s.texture {
                    let raw = (**estimate).clone().uncorrected();
                    let estimate = match &correction {
                        Some(c) if raw.model.as_ref().is_some_and(|m| m.name == c.model) => raw.corrected(c.clone()),
                        _ => raw,
                    };
                    s.texture = Texture::Done { id: *id, estimate: Rc::new(estimate) };
                }
                s.correction = correction;
            }
            Action::Tuned(tuned) => {
                if s.tuned == tuned {
                    return self;
                }
                s.tuned = tuned;
            }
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
                s.drawing.remove_roi(i);
                s.drawing.selected = None;
            }
            Action::DeleteRoi(_) => return self,
            Action::EditDefect { index, edit } if index < s.drawing.rois.len() => s.drawing.edit_defect(index, edit),
            Action::EditDefect { .. } => return self,
            Action::Select(target) => {
                if s.drawing.tool.is_some() || target.is_some_and(|t| !s.drawing.exists(t)) {
                    return self;
                }
                s.drawing.selected = target;
            }
            Action::SelectRow(i) => {
                if !s.drawing.draft.is_empty() || !s.drawing.exists(Target::Roi(i)) {
                    return self;
                }
                s.drawing.tool = None;
                s.drawing.selected = Some(Target::Roi(i));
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
            Action::EngineReady(ready) => s.engine = Some(ready),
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
            | Action::EditSite(_)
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

/// Printed markers from 1 mm to 2 m make sense.
pub fn valid_marker_mm(mm: f64) -> bool {
    mm.is_finite() && (1.0..=2000.0).contains(&mm)
}

/// A marker side typed by the user, if it is a sensible one. Accepts a comma
/// as the decimal separator.
pub fn parse_mm(text: &str) -> Option<f64> {
    crate::measure::parse_mm(text).filter(|v| valid_marker_mm(*v))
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
        let source = ScaleSource::Texture {
            patches: e.patches as u32,
            backend: e.backend.clone(),
            model: e.model.as_ref().map(|m| m.name.clone()),
            corrected: e.correction.as_ref().map(AppliedCorrection::describe),
        };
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
        let mm = crate::measure::parse_mm(&self.reference_mm_text)?;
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
        crate::site::primary_marker(self.analysis.markers.iter().map(|m| (m.quality, &m.corners)))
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
                Some((_, sc)) => {
                    let defect = self.drawing.defects.get(i).cloned().unwrap_or_default();
                    let row = measure(roi, sc).map(|m| ResultRow::new(i + 1, defect.name.as_str(), &m));
                    row.map(|row| ResultRow { defect: defect.kind_key().into(), note: defect.note, ..row })
                        .map_err(|e| e.to_string())
                }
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
            site: current.site.clone(),
            photo: PhotoInfo {
                name: photo.name.clone(),
                width: a.width,
                height: a.height,
                bytes: current.photo_bytes,
                mime: current.photo_mime.clone(),
            },
            marker_mm: self.marker_mm,
            analysis: a.clone(),
            rois: self.drawing.rois.clone(),
            defects: Defect::one_per_shape(self.drawing.defects.clone(), self.drawing.rois.len()),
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

    /// The annotated PNG's footer, one entry per line: the scale with its
    /// source (its range only where it has one: a marker's is exact), the
    /// photo, and a note when it is drawn at `k` < 1 of its size.
    pub fn png_footer(&self, k: f64) -> Vec<String> {
        let scale = match self.scale() {
            Some((_, s)) if s.low == s.high => {
                format!("Scale {} px/mm from the {}", format_sig(s.px_per_mm, 4), s.source)
            }
            Some((_, s)) => format!(
                "Scale {} px/mm ({}–{}) from the {}",
                format_sig(s.px_per_mm, 4),
                format_sig(s.low, 4),
                format_sig(s.high, 4),
                s.source
            ),
            None => "No scale: sizes are not known".into(),
        };
        let mut lines = vec![scale];
        if let Some(p) = &self.photo {
            let name = self.inspection.as_ref().map_or(p.name.as_str(), |c| c.name.as_str());
            lines.push(format!("{name} · {} × {} px · LISE", p.analysis.width, p.analysis.height));
            if let Some(site) = self.inspection.as_ref().map(|c| c.site.describe()).filter(|d| !d.is_empty()) {
                lines.push(site);
            }
        }
        if k < 1.0 {
            lines.push(format!("Drawn at {:.0} % of the photo's size: the browser's canvas limit", k * 100.0));
        }
        lines
    }
}

/// The reducer's part for inspections: a photo file handed in, an
/// inspection reopened, renamed or closed, a storage problem.
fn reduce_inspection(s: &mut AppState, action: Action) {
    match action {
        Action::PhotoFile(file) => s.pending_photo = Some(file),
        Action::Reopen { job, record, at_ms } => {
            s.job = Some(Job { id: job, name: record.photo.name.clone(), stage: Stage::Reading, started_ms: at_ms });
            s.reopening = Some(Reopening { job, record });
        }
        Action::RenameInspection(name) => {
            if let Some(c) = s.inspection.as_mut() {
                c.name = name;
            }
        }
        Action::EditSite(edit) => {
            if let Some(c) = s.inspection.as_mut() {
                c.site.apply(edit);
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
    let pending = s.pending_photo.take_if(|p| p.job == job);
    if let Some(r) = s.reopening.take_if(|r| r.job == job) {
        restore(s, &r.record);
        s.inspection = Some(Current {
            id: r.record.id.clone(),
            name: r.record.name.clone(),
            created_ms: r.record.created_ms,
            site: r.record.site.clone(),
            photo_bytes: r.record.photo.bytes,
            photo_mime: r.record.photo.mime.clone(),
            photo_kept: true,
        });
        return;
    }
    let name = s.photo.as_ref().map(|p| p.name.clone()).unwrap_or_default();
    // The next photo is most likely of the same structure; not of the same
    // element, and the device has moved.
    let structure = s.inspection.as_ref().map(|c| c.site.structure.clone()).unwrap_or_default();
    s.inspection = pending.map(|file| Current {
        id: new_id(started_ms, job),
        name: default_name(&name, &file.local_time),
        created_ms: started_ms,
        site: Site { structure, ..Site::default() },
        photo_bytes: file.bytes,
        photo_mime: file.mime,
        photo_kept: false,
    });
}

/// Puts back what was drawn, typed and estimated; the markers come from the
/// new analysis of the same photo, so they are not taken from the record.
fn restore(s: &mut AppState, r: &Inspection) {
    s.drawing = Drawing::default();
    s.drawing.rois = r.rois.clone();
    s.drawing.defects = Defect::one_per_shape(r.defects.clone(), r.rois.len());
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
    s.photo = None;
    s.inspection = None;
    s.reopening = None;
    s.texture = Texture::NotRun;
    s.drawing = Drawing::default();
    s.reference_mm_text.clear();
    s.scale_choice = None;
}
