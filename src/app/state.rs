//! The app's state and the one reducer that changes it.

use super::protocol::{Analysis, Stage, TextureEstimate};
use super::storage::{self, valid_marker_mm};
use std::rc::Rc;
use web_sys::ImageBitmap;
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
    Running { id: u32, done: usize, total: usize },
    Done { id: u32, estimate: Rc<TextureEstimate> },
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
    pub error: Option<String>,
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
            error: None,
        }
    }

    pub fn marker_mm_valid(&self) -> bool {
        parse_mm(&self.marker_mm_text).is_some()
    }
}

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
    EstimateStarted { id: u32 },
    EstimateProgress { id: u32, done: usize, total: usize },
    EstimateDone { id: u32, estimate: TextureEstimate },
    EstimateFailed { id: u32, message: String },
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
                s.job = Some(Job {
                    id,
                    name,
                    stage: Stage::Reading,
                    started_ms: at_ms,
                });
            }
            Action::Progress { id, stage } => match s.job.as_mut() {
                Some(job) if job.id == id => job.stage = stage,
                _ => return self,
            },
            Action::Done {
                id,
                analysis,
                preview,
            } => {
                let Some(job) = s.job.take_if(|j| j.id == id) else {
                    return self;
                };
                if let Some(old) = s.photo.as_ref().and_then(|p| p.preview.as_ref()) {
                    old.close();
                }
                s.photo = Some(Rc::new(PhotoResult {
                    name: job.name,
                    analysis,
                    preview,
                }));
                s.photo_id = id;
                s.texture = Texture::NotRun;
                s.error = None;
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
        }
        Rc::new(s)
    }
}

/// A marker side typed by the user, if it is a sensible one. Accepts a comma
/// as the decimal separator.
pub fn parse_mm(text: &str) -> Option<f64> {
    text.trim()
        .replace(',', ".")
        .parse::<f64>()
        .ok()
        .filter(|v| valid_marker_mm(*v))
}

pub fn format_mm(mm: f64) -> String {
    let s = format!("{mm:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl PhotoResult {
    /// The marker the scale is read from when there are several: the surest
    /// read, then the largest in the photo.
    pub fn primary_marker(&self) -> Option<usize> {
        let markers = &self.analysis.markers;
        (0..markers.len()).max_by(|&a, &b| {
            let (ma, mb) = (&markers[a], &markers[b]);
            ma.quality.total_cmp(&mb.quality).then(
                crate::geometry::perimeter(&ma.corners)
                    .total_cmp(&crate::geometry::perimeter(&mb.corners)),
            )
        })
    }
}

/// `v` with `digits` significant digits (at least none after the point).
pub fn format_sig(v: f64, digits: i32) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    let decimals = (digits - 1 - magnitude).max(0) as usize;
    format!("{v:.decimals$}")
}
