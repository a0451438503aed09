//! A problem with the last file, shown until dismissed or the next photo works.

use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct ErrorBannerProps {
    pub message: AttrValue,
    pub on_dismiss: Callback<()>,
    /// Whether an earlier photo's results are still shown below.
    pub kept_earlier: bool,
}

#[component]
pub fn ErrorBanner(props: &ErrorBannerProps) -> Html {
    let onclick = props.on_dismiss.reform(|_: MouseEvent| ());
    html! {
        <div class="error" role="alert">
            <p data-testid="error-message">
                {props.message.clone()}
                if props.kept_earlier {
                    {" The earlier photo and its results are kept."}
                }
            </p>
            <button type="button" class="button small" {onclick}>{"Dismiss"}</button>
        </div>
    }
}
