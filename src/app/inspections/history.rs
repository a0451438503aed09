//! The same defect over time. A defect is the same one in two inspections
//! when they are of the same structure and its shapes carry the same name
//! ("C-7" on "Bridge A12"; names and structures compared as
//! [`structure_key`] does, ignoring case and spacing): naming a crack as it
//! was named last year links it to last year's. Its history is one series
//! per quantity (length, width, area), a point per inspection, each with
//! the range its scale allows; a change between two points is stated with
//! its own range, so that a change within the measurements' ranges is not
//! reported as growth. Plain Rust, on every target.

use super::record::Inspection;
use super::site::structure_key;
use crate::measure::{RoiKind, Unit};

/// What a series measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Quantity {
    Length,
    Width,
    Area,
}

impl Quantity {
    pub fn of(kind: RoiKind) -> Quantity {
        match kind {
            RoiKind::Line | RoiKind::Polyline => Quantity::Length,
            RoiKind::Width => Quantity::Width,
            RoiKind::Polygon | RoiKind::Rect => Quantity::Area,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Quantity::Length => "length",
            Quantity::Width => "width",
            Quantity::Area => "area",
        }
    }
}

/// One inspection's measurement of the defect.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub inspection_id: String,
    pub inspection_name: String,
    /// When the inspection was made, ms since 1970.
    pub at_ms: f64,
    pub value: f64,
    pub low: f64,
    pub high: f64,
    pub unit: Unit,
    pub grade: Option<String>,
    /// Where its scale came from ("marker ARUCO_ORIGINAL #7").
    pub scale: String,
}

/// One quantity's points, oldest first.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub quantity: Quantity,
    pub points: Vec<Point>,
}

impl Series {
    /// The change from the one before the last to the last point.
    pub fn last_change(&self) -> Option<Change> {
        match self.points.as_slice() {
            [.., a, b] => Some(Change::between(a, b)),
            _ => None,
        }
    }
}

/// The history of defect `name` on `structure` in `records` (the open
/// inspection's among them): in each record, the first measured shape of
/// each quantity that carries the name. Empty without a name or structure.
pub fn history(records: &[Inspection], structure: &str, name: &str) -> Vec<Series> {
    let (structure, name) = (structure_key(structure), structure_key(name));
    if structure.is_empty() || name.is_empty() {
        return Vec::new();
    }
    let mut series: Vec<Series> = Vec::new();
    let mut of_structure: Vec<&Inspection> =
        records.iter().filter(|r| structure_key(&r.site.structure) == structure).collect();
    of_structure.sort_by(|a, b| a.created_ms.total_cmp(&b.created_ms).then_with(|| a.id.cmp(&b.id)));
    for record in of_structure {
        let scale = record.scale.as_ref().map(|s| s.scale.source.to_string()).unwrap_or_default();
        let mut seen = Vec::new();
        for row in record.results.iter().filter(|r| structure_key(&r.name) == name) {
            let quantity = Quantity::of(row.kind);
            if seen.contains(&quantity) {
                continue;
            }
            seen.push(quantity);
            let point = Point {
                inspection_id: record.id.clone(),
                inspection_name: record.name.clone(),
                at_ms: record.created_ms,
                value: row.value,
                low: row.low,
                high: row.high,
                unit: row.unit,
                grade: row.grade.clone(),
                scale: scale.clone(),
            };
            match series.iter_mut().find(|s| s.quantity == quantity) {
                Some(s) => s.points.push(point),
                None => series.push(Series { quantity, points: vec![point] }),
            }
        }
    }
    series.sort_by_key(|s| s.quantity);
    series
}

/// The change from `a` to `b`, with the range both measurements allow: from
/// `b`'s lowest less `a`'s highest to `b`'s highest less `a`'s lowest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub delta: f64,
    pub low: f64,
    pub high: f64,
    pub unit: Unit,
}

impl Change {
    pub fn between(a: &Point, b: &Point) -> Change {
        Change { delta: b.value - a.value, low: b.low - a.high, high: b.high - a.low, unit: b.unit }
    }

    /// Whether the measurements show a change at all: their ranges do not
    /// overlap.
    pub fn is_shown(&self) -> bool {
        self.low > 0.0 || self.high < 0.0
    }

    /// "width +0.12 mm (−0.05…+0.30): within the measurements' ranges".
    pub fn describe(&self, quantity: Quantity) -> String {
        let decimals = decimals(self.delta.abs().max(self.low.abs()).max(self.high.abs()));
        let verdict = match (self.is_shown(), self.delta > 0.0) {
            (false, _) => "within the measurements' ranges: no change they can show",
            (true, true) => "grown beyond the measurements' ranges",
            (true, false) => "smaller beyond the measurements' ranges",
        };
        format!(
            "{} {} {} ({}…{}): {verdict}",
            quantity.label(),
            signed(self.delta, decimals),
            self.unit.symbol(),
            signed(self.low, decimals),
            signed(self.high, decimals)
        )
    }
}

/// Decimals enough for two or three significant figures of sizes up to
/// `largest`.
fn decimals(largest: f64) -> usize {
    match largest {
        x if x < 10.0 => 2,
        x if x < 100.0 => 1,
        _ => 0,
    }
}

/// "+0.12", "−0.05" (a minus sign, not a hyphen), "±0.00" for zero.
fn signed(x: f64, decimals: usize) -> String {
    let text = format!("{:.*}", decimals, x.abs());
    if text.chars().all(|c| c == '0' || c == '.') {
        return format!("±{text}");
    }
    format!("{}{text}", if x < 0.0 { '−' } else { '+' })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::ResultRow;

    fn record(id: &str, structure: &str, created_ms: f64, rows: &[(&str, RoiKind, f64, f64, f64)]) -> Inspection {
        let mut r = Inspection::from_json(include_str!("../../../tests/fixtures/inspection.json")).unwrap();
        r.id = id.into();
        r.name = format!("inspection {id}");
        r.site.structure = structure.into();
        r.created_ms = created_ms;
        let template = r.results[0].clone();
        r.results = rows
            .iter()
            .map(|&(name, kind, value, low, high)| ResultRow {
                name: name.into(),
                kind,
                value,
                low,
                high,
                unit: if Quantity::of(kind) == Quantity::Area { Unit::SquareMillimetre } else { Unit::Millimetre },
                ..template.clone()
            })
            .collect();
        r
    }

    #[test]
    fn a_defect_is_followed_by_name_within_its_structure_oldest_first() {
        let records = [
            record(
                "c",
                "Bridge A12",
                3.0,
                &[("c-7", RoiKind::Polyline, 130.0, 128.0, 132.0), ("C-7", RoiKind::Width, 0.62, 0.55, 0.70)],
            ),
            record(
                "a",
                "bridge  a12",
                1.0,
                &[("C-7", RoiKind::Polyline, 120.0, 118.0, 122.0), ("C-7", RoiKind::Width, 0.40, 0.35, 0.45)],
            ),
            record("b", "Wall 3", 2.0, &[("C-7", RoiKind::Polyline, 999.0, 990.0, 1000.0)]),
            record(
                "d",
                "Bridge A12",
                4.0,
                &[("C-8", RoiKind::Polyline, 50.0, 49.0, 51.0), ("C-7", RoiKind::Line, 1.0, 1.0, 1.0)],
            ),
        ];
        let h = history(&records, "Bridge A12", " c-7 ");
        assert_eq!(h.iter().map(|s| s.quantity).collect::<Vec<_>>(), [Quantity::Length, Quantity::Width]);
        let ids = |s: &Series| s.points.iter().map(|p| p.inspection_id.clone()).collect::<Vec<_>>();
        assert_eq!(ids(&h[0]), ["a", "c", "d"], "another structure's C-7 is another crack");
        assert_eq!(ids(&h[1]), ["a", "c"]);
        assert!(history(&records, "", "C-7").is_empty() && history(&records, "Bridge A12", "").is_empty());
    }

    #[test]
    fn a_change_is_stated_with_its_range_and_growth_only_beyond_it() {
        let records = [
            record("a", "B", 1.0, &[("C-7", RoiKind::Width, 0.40, 0.35, 0.45)]),
            record("b", "B", 2.0, &[("C-7", RoiKind::Width, 0.52, 0.40, 0.60)]),
            record("c", "B", 3.0, &[("C-7", RoiKind::Width, 0.90, 0.80, 1.00)]),
        ];
        let width = &history(&records, "B", "C-7")[0];
        let within = Change::between(&width.points[0], &width.points[1]);
        assert_eq!(
            within.describe(Quantity::Width),
            "width +0.12 mm (−0.05…+0.25): within the measurements' ranges: no change they can show"
        );
        assert!(!within.is_shown());
        let grown = width.last_change().unwrap();
        assert!(grown.is_shown());
        assert_eq!(
            grown.describe(Quantity::Width),
            "width +0.38 mm (+0.20…+0.60): grown beyond the measurements' ranges"
        );
        let back = Change::between(&width.points[2], &width.points[0]);
        assert!(back.describe(Quantity::Width).contains("−0.50 mm (−0.65…−0.35): smaller"));
        assert_eq!(signed(0.0001, 2), "±0.00");
        let one = Series { quantity: Quantity::Width, points: width.points[..1].to_vec() };
        assert!(one.last_change().is_none());
    }
}
