//! What is drawn on the photo: the drawing tools, the shapes with their
//! undo and redo history, the shape being drawn and the one selected. Plain
//! Rust, changed only through the reducer ([`super::AppState::apply`]).

use crate::app::inspections::defect::{Defect, DefectEdit, DefectKind};
use crate::geometry::Point;
use crate::measure::Roi;
use crate::view::{Target, hit};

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

/// The shapes, their descriptions and the reference line, as undo and redo keep them.
type Snapshot = (Vec<Roi>, Vec<Defect>, Option<(Point, Point)>);

/// What the user is told in select mode, the mode with no drawing tool.
pub const SELECT_HINT: &str = "Click a shape to select it, drag its points to move them, Delete removes it. \
    Drag the photo to pan; wheel, pinch or + and − to zoom.";

/// How to move around the photo while a drawing tool is in use.
pub const NAVIGATE_HINT: &str = "Wheel or pinch to zoom; drag with the middle button or two fingers to pan.";

/// The shapes drawn on the photo, with their history for undo and redo.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Drawing {
    pub rois: Vec<Roi>,
    /// What each ROI is (type, name, note): one per ROI, in the same order.
    pub defects: Vec<Defect>,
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
    /// The description field last typed in: more typing there joins its undo step.
    last_edit: Option<(usize, DefectEdit)>,
}

impl Drawing {
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    fn snapshot(&self) -> Snapshot {
        (self.rois.clone(), self.defects.clone(), self.reference)
    }

    pub(super) fn remember(&mut self) {
        self.undo.push(self.snapshot());
        self.redo.clear();
        self.last_edit = None;
    }

    /// Removes ROI `i` with its description, as one undo step.
    pub(super) fn remove_roi(&mut self, i: usize) {
        if i < self.rois.len() {
            self.remember();
            self.rois.remove(i);
            if i < self.defects.len() {
                self.defects.remove(i);
            }
        }
    }

    /// Changes ROI `i`'s description; typing on in the same field is the
    /// same undo step.
    pub(super) fn edit_defect(&mut self, i: usize, edit: DefectEdit) {
        if i >= self.rois.len() {
            return;
        }
        let same_step = self.last_edit.as_ref().is_some_and(|(j, last)| *j == i && last.same_field(&edit));
        if !same_step {
            self.remember();
        }
        self.last_edit = Some((i, edit.clone()));
        self.defects = Defect::one_per_shape(std::mem::take(&mut self.defects), self.rois.len());
        self.defects[i].apply(edit);
    }

    /// Whether `target` names a shape that is there.
    pub(super) fn exists(&self, target: Target) -> bool {
        hit::target_vertices(&self.rois, self.reference, target).is_some()
    }

    /// Puts vertex `vertex` of `target` at `to`; the first move of a drag
    /// remembers the shapes as they were.
    pub(super) fn move_vertex(&mut self, target: Target, vertex: usize, to: Point) {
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
    pub(super) fn end_move(&mut self) {
        if let Some(before) = self.drag_from.take()
            && before != self.snapshot()
        {
            self.undo.push(before);
            self.redo.clear();
            self.last_edit = None;
        }
    }

    /// Removes the selected shape (an ROI or the reference line).
    pub(super) fn delete_selected(&mut self) {
        match self.selected.take() {
            Some(Target::Roi(i)) if i < self.rois.len() => self.remove_roi(i),
            Some(Target::Reference) if self.reference.is_some() => {
                self.remember();
                self.reference = None;
            }
            _ => {}
        }
    }

    pub(super) fn add_point(&mut self, p: Point) {
        let Some(tool) = self.tool else { return };
        if self.draft.last() == Some(&p) {
            return;
        }
        self.draft.push(p);
        if tool.two_points() && self.draft.len() == 2 {
            self.finish();
        }
    }

    pub(super) fn finish(&mut self) {
        let Some(tool) = self.tool else { return };
        let points = std::mem::take(&mut self.draft);
        if points.len() < tool.min_points() {
            return;
        }
        self.remember();
        let (a, b) = (points[0], points[points.len() - 1]);
        let roi = match tool {
            Tool::Line => Roi::Line { a, b },
            Tool::Rect => Roi::Rect { a, b },
            Tool::Width => Roi::Width { a, b },
            Tool::Polyline => Roi::Polyline { points },
            Tool::Polygon => Roi::Polygon { points },
            Tool::Reference => {
                self.reference = Some((a, b));
                return;
            }
        };
        // The crack tools draw cracks; what the other shapes are, the inspector says.
        let kind = matches!(tool, Tool::Width | Tool::Polyline).then_some(DefectKind::Crack);
        self.defects = Defect::one_per_shape(std::mem::take(&mut self.defects), self.rois.len());
        self.rois.push(roi);
        self.defects.push(Defect { kind, ..Defect::default() });
    }

    pub(super) fn step(&mut self, back: bool) {
        let (from, to) = if back { (&mut self.undo, &mut self.redo) } else { (&mut self.redo, &mut self.undo) };
        if let Some((rois, defects, reference)) = from.pop() {
            to.push((
                std::mem::replace(&mut self.rois, rois),
                std::mem::replace(&mut self.defects, defects),
                std::mem::replace(&mut self.reference, reference),
            ));
        }
        self.last_edit = None;
        self.draft.clear();
        self.drag_from = None;
        self.selected = self.selected.filter(|&t| self.exists(t));
    }
}
