//! Which model the texture estimate uses, what it was trained on and how
//! well it did on its held-out photos, and importing another one.

use super::fold::Fold;
use crate::app::model_store::ModelChoice;
use web_sys::{File, HtmlInputElement};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct ModelPanelProps {
    /// `None` while the bundled model's description loads.
    pub model: Option<ModelChoice>,
    pub on_import: Callback<File>,
    pub on_bundled: Callback<()>,
}

#[component]
pub fn ModelPanel(props: &ModelPanelProps) -> Html {
    let onchange = {
        let on_import = props.on_import.clone();
        Callback::from(move |e: Event| {
            let input: HtmlInputElement = e.target_unchecked_into();
            if let Some(file) = input.files().and_then(|f| f.get(0)) {
                on_import.emit(file);
            }
            input.set_value("");
        })
    };
    // The same three paragraphs while the description loads and after:
    // their text changes in place, so the description, which arrives after
    // the worker has read the model, is not a new paint (the page's Largest
    // Contentful Paint counts each element at its first paint only).
    let (name, summary, accuracy) = match &props.model {
        None => (
            "Bundled demo model".to_string(),
            "Loading the bundled model…".to_string(),
            "Its accuracy on held-out photos follows.".to_string(),
        ),
        Some(m) => (
            if m.imported { format!("Imported model “{}”", m.name) } else { "Bundled demo model".into() },
            m.summary.clone(),
            m.accuracy.clone(),
        ),
    };
    let about = html! {
        <>
            <p class="source" data-testid="model-name">{name}</p>
            <p class="detail" data-testid="model-meta" data-loaded={props.model.is_some().to_string()}>{summary}</p>
            <p class="detail">{accuracy}</p>
        </>
    };
    let imported = props.model.as_ref().is_some_and(|m| m.imported);
    html! {
        <Fold class="model" heading_id="model-heading" title="Texture model">
            // The buttons before the description, which arrives later and
            // so moves nothing.
            <div class="picker">
                <label class="button small" for="model-input">{"Import a model file"}</label>
                <input id="model-input" class="visually-hidden" type="file" accept=".lise,application/octet-stream"
                    data-testid="model-import" {onchange} />
                if imported {
                    <button type="button" class="button small" data-testid="model-bundled"
                        onclick={props.on_bundled.reform(|_: MouseEvent| ())}>{"Use the bundled model"}</button>
                }
            </div>
            {about}
        </Fold>
    }
}
