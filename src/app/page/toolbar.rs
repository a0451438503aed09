//! The tools above the photo: select mode and one toggle button per shape
//! and for the reference line, delete, undo, redo, the zoom (fit, −, the
//! level, +), and what to do next with the tool in use. Each button is an
//! icon and its name; a phone's bar shows the icons only and keeps the names
//! for screen readers (and as the buttons' tooltips), as every screen does
//! for the commands whose icons say enough (delete, fit, undo, redo).

use super::icons::{Icon, icon};
use crate::app::state::{Action, Drawing, NAVIGATE_HINT, SELECT_HINT, Tool};
use crate::view::Viewport;
use yew::prelude::*;

/// How much one press of + or − zooms.
pub const ZOOM_STEP: f64 = 1.5;

#[derive(Properties, PartialEq)]
pub struct ToolbarProps {
    pub drawing: Drawing,
    pub view: Viewport,
    pub on_action: Callback<Action>,
}

#[component]
pub fn Toolbar(props: &ToolbarProps) -> Html {
    let active = props.drawing.tool;
    let act = |action: Action| props.on_action.reform(move |_: MouseEvent| action.clone());
    let buttons = Tool::ALL.iter().map(|&tool| {
        let (key, shortcut) = tool.key();
        let pressed = active == Some(tool);
        let onclick = act(Action::Tool(if pressed { None } else { Some(tool) }));
        html! {
            <button type="button" class={classes!("button", "small", pressed.then_some("primary"))}
                aria-pressed={pressed.to_string()} aria-keyshortcuts={shortcut.to_uppercase()}
                title={format!("{} ({})", tool.label(), shortcut.to_uppercase())}
                data-testid={format!("tool-{key}")} {onclick}>
                {icon(Icon::Tool(tool))}<span class="label">{tool.label()}</span><kbd>{shortcut.to_uppercase()}</kbd>
            </button>
        }
    });
    let selecting = active.is_none();
    let drafting = !props.drawing.draft.is_empty();
    html! {
        <div class="toolbar" role="toolbar" aria-label="Drawing tools">
            <button type="button" class={classes!("button", "small", selecting.then_some("primary"))}
                aria-pressed={selecting.to_string()} aria-keyshortcuts="V" title={SELECT_HINT}
                data-testid="tool-select" onclick={act(Action::Tool(None))}>
                {icon(Icon::Select)}<span class="label">{"Select"}</span><kbd>{"V"}</kbd>
            </button>
            { for buttons }
            <button type="button" class="button small icon-only" disabled={props.drawing.selected.is_none()}
                aria-keyshortcuts="Delete" title="Delete the selected shape (Delete)" data-testid="delete-roi"
                onclick={act(Action::DeleteSelected)}>{icon(Icon::Delete)}<span class="label">{"Delete"}</span></button>
            <span class="toolbar-gap"></span>
            <span class="zoom" role="group" aria-label="Zoom">
                <button type="button" class="button small icon-only" aria-keyshortcuts="0" title="Show the whole photo (0)"
                    data-testid="zoom-fit" onclick={act(Action::FitView)}>{icon(Icon::Fit)}<span class="label">{"Fit"}</span></button>
                <button type="button" class="button small" aria-label="Zoom out" aria-keyshortcuts="-" title="Zoom out (−)"
                    data-testid="zoom-out" onclick={act(Action::ZoomBy(1.0 / ZOOM_STEP))}>{"−"}</button>
                <output class="zoom-level" data-testid="zoom-level" aria-live="polite" aria-label="Zoom level">
                    {props.view.percent()}
                </output>
                <button type="button" class="button small" aria-label="Zoom in" aria-keyshortcuts="+" title="Zoom in (+)"
                    data-testid="zoom-in" onclick={act(Action::ZoomBy(ZOOM_STEP))}>{"+"}</button>
            </span>
            <button type="button" class="button small icon-only" disabled={!props.drawing.can_undo()} aria-keyshortcuts="Control+Z"
                title="Undo (Ctrl+Z)" data-testid="undo" onclick={act(Action::Undo)}>
                {icon(Icon::Undo)}<span class="label">{"Undo"}</span>
            </button>
            <button type="button" class="button small icon-only" disabled={!props.drawing.can_redo()} aria-keyshortcuts="Control+Shift+Z"
                title="Redo (Ctrl+Shift+Z)" data-testid="redo" onclick={act(Action::Redo)}>
                {icon(Icon::Redo)}<span class="label">{"Redo"}</span>
            </button>
            if let Some(tool) = active {
                <p class="hint" role="status" data-testid="tool-hint">
                    {tool.hint()}{" "}{NAVIGATE_HINT}
                    if drafting && matches!(tool, Tool::Polyline | Tool::Polygon) {
                        {" "}
                        <button type="button" class="button small" data-testid="finish-shape"
                            onclick={act(Action::Finish)}>{"Finish"}</button>
                    }
                </p>
            } else if props.drawing.selected.is_some() {
                <p class="hint" role="status" data-testid="tool-hint">{SELECT_HINT}</p>
            }
        </div>
    }
}
