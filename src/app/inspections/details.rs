//! The open inspection's own fields: its name, the structure and the
//! element or location on it, its date and time, and the device's position
//! if the inspector adds it. The structure field offers the structures
//! already on this device, so that one bridge is spelt one way.

use super::position::current_position;
use super::site::{MAX_LOCATION_CHARS, MAX_STRUCTURE_CHARS, Site, SiteEdit};
use crate::app::page::fold::Fold;
use crate::app::photo_analysis::local_date_time;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct InspectionDetailsProps {
    pub name: AttrValue,
    pub site: Site,
    pub created_ms: f64,
    /// The structures known on this device, for the structure field.
    pub known_structures: Vec<String>,
    pub on_rename: Callback<String>,
    pub on_site: Callback<SiteEdit>,
}

/// Where the position request stands.
#[derive(Clone, PartialEq)]
enum Locating {
    Idle,
    Asking,
    Failed(String),
}

#[component]
pub fn InspectionDetails(props: &InspectionDetailsProps) -> Html {
    let locating = use_state(|| Locating::Idle);
    let text = |e: InputEvent| e.target_dyn_into::<web_sys::HtmlInputElement>().map(|i| i.value()).unwrap_or_default();
    let on_name = props.on_rename.reform(text);
    let on_structure = props.on_site.reform(move |e| SiteEdit::Structure(text(e)));
    let on_location = props.on_site.reform(move |e| SiteEdit::Location(text(e)));
    let add_position = {
        let (locating, on_site) = (locating.clone(), props.on_site.clone());
        Callback::from(move |_: MouseEvent| {
            locating.set(Locating::Asking);
            let (locating, on_site) = (locating.clone(), on_site.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match current_position().await {
                    Ok(p) => {
                        on_site.emit(SiteEdit::Position(Some(p)));
                        locating.set(Locating::Idle);
                    }
                    Err(why) => locating.set(Locating::Failed(why)),
                }
            });
        })
    };
    let remove_position = props.on_site.reform(|_: MouseEvent| SiteEdit::Position(None));
    let position = match (&props.site.position, &*locating) {
        (_, Locating::Asking) => {
            html! { <span data-testid="site-position" aria-live="polite">{"Asking the device…"}</span> }
        }
        (Some(p), _) => html! {
            <>
                <span data-testid="site-position">
                    {format!("{} (the device's, {})", p.describe(), local_date_time(p.at_ms))}
                </span>
                <button type="button" class="button small" data-testid="site-position-remove" onclick={remove_position}>
                    {"Remove position"}
                </button>
            </>
        },
        (None, _) => html! {
            <button type="button" class="button small" data-testid="site-position-add" onclick={add_position}
                title="Asks this device where it is, once; nothing is sent anywhere">
                {"Add position"}
            </button>
        },
    };
    html! {
        <Fold class="details" heading_id="details-heading" title="This inspection" testid="inspection-details">
            <label class="field">
                {"Name"}
                <input type="text" data-testid="inspection-name" value={props.name.clone()} oninput={on_name} />
            </label>
            <label class="field">
                {"Structure"}
                <input type="text" data-testid="site-structure" list="known-structures" autocomplete="off"
                    maxlength={MAX_STRUCTURE_CHARS.to_string()} placeholder="e.g. Bridge A12"
                    value={props.site.structure.clone()} oninput={on_structure} />
            </label>
            <datalist id="known-structures">
                { for props.known_structures.iter().map(|s| html! { <option value={s.clone()} /> }) }
            </datalist>
            <label class="field">
                {"Element or location"}
                <input type="text" data-testid="site-location" maxlength={MAX_LOCATION_CHARS.to_string()}
                    placeholder="e.g. Pier 3, north face" value={props.site.location.clone()} oninput={on_location} />
            </label>
            <p class="detail" data-testid="inspection-date">{format!("Made {}", local_date_time(props.created_ms))}</p>
            <div class="position" role="group" aria-label="Position">
                { position }
                if let Locating::Failed(why) = &*locating {
                    <span class="detail warn" role="status" data-testid="site-position-error">
                        {format!("No position: {why}.")}
                    </span>
                }
            </div>
        </Fold>
    }
}
