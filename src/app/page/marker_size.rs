//! The printed marker's side length, which turns its size in pixels into a scale.

use web_sys::HtmlInputElement;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct MarkerSizeProps {
    /// What the field holds.
    pub text: AttrValue,
    /// Whether `text` is a usable size.
    pub valid: bool,
    /// The size in use (the last valid entry), mm.
    pub in_use_mm: f64,
    pub on_input: Callback<String>,
}

#[component]
pub fn MarkerSize(props: &MarkerSizeProps) -> Html {
    let oninput = {
        let on_input = props.on_input.clone();
        Callback::from(move |e: InputEvent| {
            let input: HtmlInputElement = e.target_unchecked_into();
            on_input.emit(input.value());
        })
    };
    html! {
        <div class="field">
            <label for="marker-mm">{"Marker side (mm)"}</label>
            <input
                id="marker-mm"
                type="text"
                inputmode="decimal"
                autocomplete="off"
                spellcheck="false"
                value={props.text.clone()}
                aria-invalid={(!props.valid).to_string()}
                aria-describedby="marker-mm-hint"
                data-testid="marker-mm-input"
                {oninput}
            />
            <p id="marker-mm-hint" class={classes!("hint", (!props.valid).then_some("invalid"))}>
                if props.valid {
                    {"The black square's outer edge, as printed."}
                } else {
                    {format!("Enter a size from 1 to 2000 mm; still using {} mm.", crate::app::state::format_mm(props.in_use_mm))}
                }
            </p>
        </div>
    }
}
