//! The inspections kept on this device, grouped by structure, newest first:
//! each with its name, location, date, number of ROIs and scale, to reopen
//! or delete. Deleting asks first, in the page, so that one slip of a
//! finger loses nothing. On a first visit, with nothing kept, it shows
//! nothing.

use super::record::Summary;
use super::site::by_structure;
use crate::app::page::fold::Fold;
use crate::app::photo_analysis::local_date_time;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct InspectionListProps {
    pub items: Vec<Summary>,
    /// The id of the inspection shown now, if any.
    pub open: Option<String>,
    pub on_open: Callback<String>,
    pub on_delete: Callback<String>,
    /// Why inspections are not kept after this visit, if they are not.
    pub memory_only: Option<AttrValue>,
}

#[component]
pub fn InspectionList(props: &InspectionListProps) -> Html {
    // The inspection whose delete button was pressed: it asks to confirm.
    let confirming = use_state(|| None::<String>);
    let open_id = props.open.clone();
    let item = |item: &Summary| {
        let id = item.id.clone();
        let is_open = open_id.as_deref() == Some(id.as_str());
        let asking = confirming.as_deref() == Some(id.as_str());
        let open = props.on_open.reform({
            let id = id.clone();
            move |_: MouseEvent| id.clone()
        });
        let ask = {
            let (confirming, id) = (confirming.clone(), id.clone());
            Callback::from(move |_: MouseEvent| confirming.set(Some(id.clone())))
        };
        let keep = {
            let confirming = confirming.clone();
            Callback::from(move |_: MouseEvent| confirming.set(None))
        };
        let delete = {
            let (confirming, on_delete, id) = (confirming.clone(), props.on_delete.clone(), id.clone());
            Callback::from(move |_: MouseEvent| {
                confirming.set(None);
                on_delete.emit(id.clone());
            })
        };
        html! {
            <li class={classes!("inspection", is_open.then_some("open"))} data-testid="inspection-item" data-id={id.clone()}
                data-updated={item.updated_ms.to_string()}>
                <div class="inspection-text">
                    <strong data-testid="inspection-item-name">{&item.name}</strong>
                    if !item.location.trim().is_empty() {
                        <span class="detail" data-testid="inspection-item-location">{item.location.trim()}</span>
                    }
                    <span class="detail">
                        {format!("{} · {} ROI{} · {}", local_date_time(item.created_ms), item.roi_count,
                            if item.roi_count == 1 { "" } else { "s" },
                            item.scale.as_deref().unwrap_or("no scale"))}
                    </span>
                </div>
                if asking {
                    <div class="confirm" role="group" aria-label={format!("Delete {}?", item.name)}>
                        <span>{"Delete it and its photo from this device?"}</span>
                        <button type="button" class="button small danger" data-testid="inspection-confirm-delete" onclick={delete}>{"Delete"}</button>
                        <button type="button" class="button small" data-testid="inspection-keep" onclick={keep}>{"Keep"}</button>
                    </div>
                } else {
                    <div class="inspection-actions">
                        <button type="button" class="button small" data-testid="inspection-open" disabled={is_open}
                            aria-label={format!("Open {}", item.name)} onclick={open}>
                            {if is_open { "Open now" } else { "Open" }}
                        </button>
                        <button type="button" class="button small" data-testid="inspection-delete"
                            aria-label={format!("Delete {}", item.name)} onclick={ask}>{"Delete"}</button>
                    </div>
                }
            </li>
        }
    };
    let groups = by_structure(&props.items).into_iter().map(|group| {
        let heading = if group.structure.is_empty() { "No structure given".to_string() } else { group.structure };
        html! {
            <li class="structure" data-testid="structure-group" data-structure={heading.clone()}>
                <h3 data-testid="structure-name">
                    {heading}
                    <span class="detail">{format!(" · {}", group.items.len())}</span>
                </h3>
                <ul class="inspection-list">{ for group.items.into_iter().map(item) }</ul>
            </li>
        }
    });
    if props.items.is_empty() && props.open.is_none() && props.memory_only.is_none() {
        // Nothing kept and nothing open (a first visit): no card, so that
        // none appears and then moves while the page starts.
        return html! {};
    }
    html! {
        <Fold class="inspections" heading_id="inspections-heading" title="Inspections on this device">
            if let Some(why) = &props.memory_only {
                <p class="detail" data-testid="inspections-memory-only">
                    {format!("Inspections are kept for this visit only: {why}. Export what you need.")}
                </p>
            }
            if props.items.is_empty() {
                <p class="detail">{"Each photo you measure is kept here, with what you drew on it."}</p>
            }
            <ul class="structure-list" data-testid="inspection-list">{ for groups }</ul>
        </Fold>
    }
}
