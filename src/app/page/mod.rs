//! The page's Yew function components, one per file: [`root::App`] holds the
//! state (one reducer, [`crate::app::state`]) and lays out the rest: the
//! photo view and its tool bar, the scale and texture readouts, the results
//! table with the selected defect's history ([`defect_history`]), the
//! calibration to the structure ([`site_calibration`]), the model panel, the photo picker, progress and errors; the
//! annotated PNG export ([`annotate`]) and the printable report
//! ([`report`]).

pub mod annotate;
pub mod defect_editor;
pub mod defect_history;
pub mod error_banner;
pub mod fold;
pub mod icons;
pub mod marker_size;
pub mod model_panel;
pub mod photo_picker;
pub mod photo_view;
pub mod progress;
pub mod report;
pub mod roi_table;
pub mod root;
pub mod scale_readout;
pub mod site_calibration;
pub mod site_tuning;
pub mod texture_readout;
pub mod toolbar;

use crate::app::state::{Action, AppState};
use std::rc::Rc;

/// Yew's reducer is the state's own [`AppState::apply`].
impl yew::Reducible for AppState {
    type Action = Action;

    fn reduce(self: Rc<Self>, action: Action) -> Rc<Self> {
        self.apply(action)
    }
}
