//! Taking a photo with the camera (phones) or choosing an image file.

use web_sys::{File, HtmlInputElement};
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct PhotoPickerProps {
    /// Called with the chosen file.
    pub on_file: Callback<File>,
}

#[component]
pub fn PhotoPicker(props: &PhotoPickerProps) -> Html {
    let onchange = {
        let on_file = props.on_file.clone();
        Callback::from(move |e: Event| {
            let input: HtmlInputElement = e.target_unchecked_into();
            if let Some(file) = input.files().and_then(|files| files.get(0)) {
                on_file.emit(file);
            }
            // Choosing the same file again must fire `change` again.
            input.set_value("");
        })
    };
    html! {
        <div class="picker" role="group" aria-label="Photo">
            <label class="button primary" for="photo-input">
                <svg class="icon" viewBox="0 0 24 24" aria-hidden="true">
                    <path d="M9 4 7.2 6H4a2 2 0 0 0-2 2v10a2 2 0 0 0 2 2h16a2 2 0 0 0 2-2V8a2 2 0 0 0-2-2h-3.2L15 4H9zm3 4.5a4.5 4.5 0 1 1 0 9 4.5 4.5 0 0 1 0-9zm0 2a2.5 2.5 0 1 0 0 5 2.5 2.5 0 0 0 0-5z"/>
                </svg>
                {"Take photo"}
            </label>
            <input
                id="photo-input"
                class="visually-hidden"
                type="file"
                accept="image/*"
                capture="environment"
                data-testid="photo-input"
                onchange={onchange.clone()}
            />
            <label class="button" for="file-input">
                <svg class="icon" viewBox="0 0 24 24" aria-hidden="true">
                    <path d="M4 4h6l2 2h8a2 2 0 0 1 2 2v10a2 2 0 0 1-2 2H4a2 2 0 0 1-2-2V6a2 2 0 0 1 2-2zm0 4v10h16V8H4z"/>
                </svg>
                {"Choose file"}
            </label>
            <input
                id="file-input"
                class="visually-hidden"
                type="file"
                accept="image/*"
                data-testid="file-input"
                {onchange}
            />
        </div>
    }
}
