//! The tool bar's icons: line drawings on a 24 px grid, in the text's colour,
//! hidden from assistive technology (each button's name is its text, which
//! a phone hides visually and keeps for screen readers).

use crate::app::state::Tool;
use yew::prelude::*;

/// What an icon shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Icon {
    Select,
    Tool(Tool),
    Delete,
    Fit,
    Undo,
    Redo,
}

impl Icon {
    /// The strokes, as SVG path data on a 24 × 24 grid.
    fn path(self) -> &'static str {
        match self {
            // An arrow pointer.
            Icon::Select => "M6 3.5v15l4.2-4 2.8 6.2 2.6-1.2-2.8-6.1H18.5z",
            // A straight segment with its two end points.
            Icon::Tool(Tool::Line) => {
                "M5 19 19 5M3.5 19a1.5 1.5 0 1 0 3 0 1.5 1.5 0 1 0-3 0M17.5 5a1.5 1.5 0 1 0 3 0 1.5 1.5 0 1 0-3 0"
            }
            // A crack's zigzag path.
            Icon::Tool(Tool::Polyline) => "M3 17l4.5-6 3.5 4 4-8.5 6 3.5",
            // A closed outline.
            Icon::Tool(Tool::Polygon) => "M4.5 9 11 4l8.5 4.5-2.5 11H7.5z",
            Icon::Tool(Tool::Rect) => "M4 6.5h16v11H4z",
            // Two crack edges and the span measured across them.
            Icon::Tool(Tool::Width) => "M5 3.5v17M19 3.5v17M8 12h8M10 9.8 8 12l2 2.2M14 9.8l2 2.2-2 2.2",
            // A ruler with its ticks.
            Icon::Tool(Tool::Reference) => "M2.8 15.7 15.7 2.8l5.5 5.5L8.3 21.2zM6.5 12l2 2M9.5 9l2 2M12.5 6l2 2",
            // A bin with its lid.
            Icon::Delete => "M4.5 7h15M9.5 7V4.5h5V7M6.5 7l1 13h9l1-13M10 10.5v6M14 10.5v6",
            // Four corners: the whole photo.
            Icon::Fit => "M4 9V4h5M15 4h5v5M20 15v5h-5M9 20H4v-5",
            Icon::Undo => "M8 4.5 3.5 9 8 13.5M3.5 9H14a5.5 5.5 0 0 1 0 11h-3",
            Icon::Redo => "M16 4.5 20.5 9 16 13.5M20.5 9H10a5.5 5.5 0 0 0 0 11h3",
        }
    }
}

/// The icon, drawn at the tool bar's size.
pub fn icon(which: Icon) -> Html {
    html! {
        <svg class="icon stroke" viewBox="0 0 24 24" aria-hidden="true" focusable="false">
            <path d={which.path()}></path>
        </svg>
    }
}
