//! The drawing tools above the photo: one toggle button per shape and for
//! the reference line, undo, redo, and what to do next with the tool in use.

use super::state::{Drawing, Tool};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct ToolbarProps {
    pub drawing: Drawing,
    pub on_tool: Callback<Option<Tool>>,
    pub on_finish: Callback<()>,
    pub on_undo: Callback<()>,
    pub on_redo: Callback<()>,
}

#[component]
pub fn Toolbar(props: &ToolbarProps) -> Html {
    let active = props.drawing.tool;
    let buttons = Tool::ALL.iter().map(|&tool| {
        let (key, shortcut) = tool.key();
        let pressed = active == Some(tool);
        let onclick = props.on_tool.reform(move |_: MouseEvent| if pressed { None } else { Some(tool) });
        html! {
            <button type="button" class={classes!("button", "small", pressed.then_some("primary"))}
                aria-pressed={pressed.to_string()} aria-keyshortcuts={shortcut.to_uppercase()}
                data-testid={format!("tool-{key}")} {onclick}>
                {tool.label()}<kbd>{shortcut.to_uppercase()}</kbd>
            </button>
        }
    });
    let drafting = !props.drawing.draft.is_empty();
    html! {
        <div class="toolbar" role="toolbar" aria-label="Drawing tools">
            { for buttons }
            <span class="toolbar-gap"></span>
            <button type="button" class="button small" disabled={!props.drawing.can_undo()} aria-keyshortcuts="Control+Z"
                data-testid="undo" onclick={props.on_undo.reform(|_: MouseEvent| ())}>{"Undo"}</button>
            <button type="button" class="button small" disabled={!props.drawing.can_redo()} aria-keyshortcuts="Control+Shift+Z"
                data-testid="redo" onclick={props.on_redo.reform(|_: MouseEvent| ())}>{"Redo"}</button>
            if let Some(tool) = active {
                <p class="hint" role="status" data-testid="tool-hint">
                    {tool.hint()}
                    if drafting && matches!(tool, Tool::Polyline | Tool::Polygon) {
                        {" "}
                        <button type="button" class="button small" data-testid="finish-shape"
                            onclick={props.on_finish.reform(|_: MouseEvent| ())}>{"Finish"}</button>
                    }
                </p>
            }
        </div>
    }
}
