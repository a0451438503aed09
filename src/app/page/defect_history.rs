//! The selected shape's defect over time: every inspection of the same
//! structure where a shape has the same name (see
//! [`crate::app::inspections::history`]), as a small chart and a table per
//! quantity (date, size with range, grade, scale source), and the last
//! change stated with its range.

use crate::app::inspections::Store;
use crate::app::inspections::history::{Point, Series, history};
use crate::app::inspections::record::{Inspection, Summary};
use crate::app::inspections::site::structure_key;
use crate::app::inspections::store::InspectionStore;
use crate::app::photo_analysis::local_date_time;
use crate::app::state::AppState;
use crate::measure::format_sig;
use crate::view::Target;
use std::rc::Rc;
use yew::prelude::*;

/// The inspections kept on the device, where a defect's earlier records are
/// read from.
#[derive(Clone)]
pub struct Kept {
    pub store: Option<Rc<Store>>,
    /// Their summaries: read again when they change.
    pub items: Vec<Summary>,
}

impl PartialEq for Kept {
    fn eq(&self, other: &Self) -> bool {
        let same_store = match (&self.store, &other.store) {
            (Some(a), Some(b)) => Rc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        };
        same_store && self.items == other.items
    }
}

impl Kept {
    /// The ids (and save times, so that a change reads them again) of the
    /// kept inspections of `structure` other than `open_id`.
    fn of_structure(&self, structure: &str, open_id: &str) -> Vec<(String, f64)> {
        self.all_of_structure(structure).filter(|i| i.id != open_id).map(|i| (i.id.clone(), i.updated_ms)).collect()
    }

    /// The kept inspections of `structure` (none for an unnamed one).
    pub fn all_of_structure<'a>(&'a self, structure: &str) -> impl Iterator<Item = &'a Summary> + 'a {
        let key = structure_key(structure);
        self.items.iter().filter(move |i| !key.is_empty() && structure_key(&i.structure) == key)
    }
}

/// The records of `wanted`, as kept; those that cannot be read are left out.
async fn read_records(store: Option<Rc<Store>>, wanted: &[(String, f64)]) -> Vec<Inspection> {
    let Some(store) = store else { return Vec::new() };
    let mut records = Vec::new();
    for (id, _) in wanted {
        if let Ok(Some((record, _))) = store.load(id).await {
            records.push(record);
        }
    }
    records
}

/// Every named defect of the open inspection with its history on the
/// structure, where an earlier inspection has it too: for the report.
pub async fn histories_of(state: &AppState, kept: &Kept) -> Vec<(String, Vec<Series>)> {
    let Some(current) = state.inspection.as_ref() else { return Vec::new() };
    let structure = current.site.structure.clone();
    let wanted = kept.of_structure(&structure, &current.id);
    if wanted.is_empty() {
        return Vec::new();
    }
    let mut records = read_records(kept.store.clone(), &wanted).await;
    records.extend(state.inspection_record(0.0));
    // Each defect once, by the key its history is followed by.
    let mut names: Vec<String> = Vec::new();
    for d in &state.drawing.defects {
        let name = d.name.trim();
        if !name.is_empty() && !names.iter().any(|n| structure_key(n) == structure_key(name)) {
            names.push(name.to_string());
        }
    }
    names
        .into_iter()
        .map(|name| {
            let series: Vec<Series> =
                history(&records, &structure, &name).into_iter().filter(|s| s.points.len() > 1).collect();
            (name, series)
        })
        .filter(|(_, series)| !series.is_empty())
        .collect()
}

#[derive(Properties, PartialEq)]
pub struct DefectHistoryProps {
    pub state: UseReducerHandle<AppState>,
    pub kept: Kept,
}

#[component]
pub fn DefectHistory(props: &DefectHistoryProps) -> Html {
    let s = &props.state;
    let current = s.inspection.as_ref();
    let structure = current.map(|c| c.site.structure.clone()).unwrap_or_default();
    let open_id = current.map(|c| c.id.clone()).unwrap_or_default();
    let name = match s.drawing.selected {
        Some(Target::Roi(i)) => s.drawing.defects.get(i).map(|d| d.name.clone()).unwrap_or_default(),
        _ => String::new(),
    };
    // The other inspections of this structure, as kept; read only while a
    // named shape is selected: nothing to follow otherwise.
    let others = use_state(Vec::<Inspection>::new);
    {
        let others = others.clone();
        let store = props.kept.store.clone();
        let wanted = if name.trim().is_empty() { Vec::new() } else { props.kept.of_structure(&structure, &open_id) };
        use_effect_with(wanted, move |wanted| {
            let (wanted, others) = (wanted.clone(), others.clone());
            wasm_bindgen_futures::spawn_local(async move { others.set(read_records(store, &wanted).await) });
        });
    }
    if name.trim().is_empty() {
        return html! {};
    }
    if structure_key(&structure).is_empty() {
        return html! {
            <p class="detail" data-testid="defect-history-hint">
                {format!("Give this inspection a structure to follow {} over time.", name.trim())}
            </p>
        };
    }
    let mut records = (*others).clone();
    records.extend(s.inspection_record(0.0));
    let series = history(&records, &structure, &name);
    let earlier = series.iter().any(|s| s.points.len() > 1);
    html! {
        <section class="card history" aria-labelledby="history-heading" data-testid="defect-history">
            <h2 id="history-heading">{format!("{} on {} over time", name.trim(), structure.trim())}</h2>
            if !earlier {
                <p class="detail">
                    {format!("No earlier inspection of {} has a shape named {}: name a defect as it was named before to follow it.", structure.trim(), name.trim())}
                </p>
            }
            { for series.iter().map(series_view) }
        </section>
    }
}

/// One quantity's history: its change, its chart and its table.
pub fn series_view(series: &Series) -> Html {
    let unit = series.points.first().map_or("", |p| p.unit.symbol());
    let change = series.last_change().map(|c| c.describe(series.quantity));
    html! {
        <div class="series" data-testid="history-series" data-quantity={series.quantity.label()}>
            <h3>{format!("{} ({unit})", capitalised(series.quantity.label()))}</h3>
            if let Some(change) = change {
                <p data-testid="history-change">{capitalised(&change)}</p>
            }
            if series.points.len() > 1 { { chart(series) } }
            <table class="history-table">
                <thead><tr>
                    <th scope="col">{"Date"}</th><th scope="col">{"Size (range)"}</th><th scope="col">{"Grade"}</th>
                    <th scope="col">{"Scale from"}</th>
                </tr></thead>
                <tbody>{ for series.points.iter().map(|p| point_row(p, unit)) }</tbody>
            </table>
        </div>
    }
}

fn point_row(p: &Point, unit: &str) -> Html {
    html! {
        <tr data-testid="history-row" title={p.inspection_name.clone()}>
            <td>{local_date_time(p.at_ms)}</td>
            <td>{format!("{} {unit} ({}–{})", format_sig(p.value, 3), format_sig(p.low, 3), format_sig(p.high, 3))}</td>
            <td>{p.grade.clone().unwrap_or_default()}</td>
            <td>{&p.scale}</td>
        </tr>
    }
}

/// The values with their ranges as bars, one column per inspection, oldest
/// left; the table beside it holds the same figures for screen readers.
fn chart(series: &Series) -> Html {
    const W: f64 = 280.0;
    const H: f64 = 90.0;
    const PAD: f64 = 10.0;
    let lo = series.points.iter().map(|p| p.low).fold(f64::INFINITY, f64::min);
    let hi = series.points.iter().map(|p| p.high).fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(hi.abs() * 1e-3).max(1e-9);
    let n = series.points.len();
    let x = |i: usize| PAD + (W - 2.0 * PAD) * i as f64 / (n - 1).max(1) as f64;
    let y = |v: f64| H - PAD - (H - 2.0 * PAD) * (v - lo) / span;
    let line: Vec<String> =
        series.points.iter().enumerate().map(|(i, p)| format!("{:.1},{:.1}", x(i), y(p.value))).collect();
    html! {
        <svg class="history-chart" viewBox={format!("0 0 {W} {H}")} aria-hidden="true">
            <polyline class="trend" points={line.join(" ")} />
            { for series.points.iter().enumerate().map(|(i, p)| html! {
                <g>
                    <line class="range" x1={format!("{:.1}", x(i))} x2={format!("{:.1}", x(i))}
                        y1={format!("{:.1}", y(p.low))} y2={format!("{:.1}", y(p.high))} />
                    <circle class="value" cx={format!("{:.1}", x(i))} cy={format!("{:.1}", y(p.value))} r="3" />
                </g>
            }) }
        </svg>
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}
