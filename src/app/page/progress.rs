//! What the analysis is doing now.

use crate::app::state::Job;
use yew::prelude::*;

#[derive(Properties, PartialEq)]
pub struct ProgressProps {
    pub job: Option<Job>,
}

#[component]
pub fn Progress(props: &ProgressProps) -> Html {
    // The live region stays in the page so that screen readers announce changes.
    html! {
        <div class="progress" role="status" aria-live="polite" data-testid="status">
            if let Some(job) = &props.job {
                <progress aria-label="Analysing the photo"></progress>
                <span>{format!("{} — {}", job.name, job.stage.label())}</span>
            }
        </div>
    }
}
