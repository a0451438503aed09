//! What the selected ROI is: its defect type, the inspector's name for it
//! and a note, edited where the table is; each change is an undoable step
//! of the drawing and is kept with the inspection at once.

use crate::app::inspections::defect::{DefectEdit, DefectKind, MAX_NAME_CHARS, MAX_NOTE_CHARS};
use crate::app::state::{Action, AppState};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct DefectEditorProps {
    pub state: UseReducerHandle<AppState>,
    /// The ROI described, from 0.
    pub index: usize,
}

#[component]
pub fn DefectEditor(props: &DefectEditorProps) -> Html {
    let index = props.index;
    let defect = props.state.drawing.defects.get(index).cloned().unwrap_or_default();
    let edit = |make: fn(String) -> DefectEdit| {
        let state = props.state.clone();
        Callback::from(move |value: String| state.dispatch(Action::EditDefect { index, edit: make(value) }))
    };
    let on_kind = edit(|key| DefectEdit::Kind(DefectKind::from_key(&key)))
        .reform(|e: Event| e.target_dyn_into::<web_sys::HtmlSelectElement>().map(|s| s.value()).unwrap_or_default());
    let on_name = edit(DefectEdit::Name).reform(|e: InputEvent| {
        e.target_dyn_into::<web_sys::HtmlInputElement>().map(|i| i.value()).unwrap_or_default()
    });
    let on_note = edit(DefectEdit::Note).reform(|e: InputEvent| {
        e.target_dyn_into::<web_sys::HtmlTextAreaElement>().map(|t| t.value()).unwrap_or_default()
    });
    html! {
        <fieldset class="defect" data-testid="defect-editor">
            <legend>{format!("ROI {}: what it is", index + 1)}</legend>
            <label class="field">
                {"Defect type"}
                <select data-testid="defect-type" onchange={on_kind}>
                    <option value="" selected={defect.kind.is_none()}>{"Not set"}</option>
                    { for DefectKind::ALL.into_iter().map(|k| html! {
                        <option value={k.key()} selected={defect.kind == Some(k)}>{k.label()}</option>
                    }) }
                </select>
            </label>
            <label class="field">
                {"Name"}
                <input type="text" data-testid="defect-name" maxlength={MAX_NAME_CHARS.to_string()}
                    placeholder="e.g. C-7" value={defect.name} oninput={on_name} />
            </label>
            <label class="field">
                {"Note"}
                <textarea data-testid="defect-note" rows="3" maxlength={MAX_NOTE_CHARS.to_string()}
                    value={defect.note} oninput={on_note} />
            </label>
        </fieldset>
    }
}
