//! A card that folds away on a phone: below the photo, the panels the
//! inspector needs now and then (the model, the inspection's details, the
//! list, the backup) show only their title until it is tapped, so that the
//! photo, its scale and its shapes come first. On a wider screen the card is
//! always open and the toggle is not there (the style sheet decides which, so
//! the first view that `index.html` shows before the app starts folds alike).

use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct FoldProps {
    /// The card's own class, after `card` (e.g. `model`).
    pub class: Classes,
    /// The heading's id, which names the card (`aria-labelledby`).
    pub heading_id: AttrValue,
    pub title: AttrValue,
    #[prop_or_default]
    pub testid: Option<AttrValue>,
    #[prop_or_default]
    pub children: Html,
}

#[component]
pub fn Fold(props: &FoldProps) -> Html {
    let open = use_state(|| false);
    let body_id = format!("{}-body", props.heading_id);
    let toggle = {
        let open = open.clone();
        Callback::from(move |_: MouseEvent| open.set(!*open))
    };
    html! {
        <section class={classes!("card", props.class.clone(), "fold", open.then_some("open"))}
            aria-labelledby={props.heading_id.clone()} data-testid={props.testid.clone()}>
            <h2 id={props.heading_id.clone()}>
                {props.title.clone()}
                <button type="button" class="fold-toggle" aria-expanded={open.to_string()} aria-controls={body_id.clone()}
                    aria-label={props.title.clone()} onclick={toggle}>
                    <svg class="icon stroke" viewBox="0 0 24 24" aria-hidden="true" focusable="false">
                        <path d="M6 9.5l6 6 6-6"></path>
                    </svg>
                </button>
            </h2>
            <div class="fold-body" id={body_id}>{props.children.clone()}</div>
        </section>
    }
}
