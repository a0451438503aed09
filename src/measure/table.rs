//! The results table, one row per measured ROI as in ImageJ's Results
//! window, and its CSV export (RFC 4180).

use serde::{Deserialize, Serialize};

use super::{Measurement, RoiKind, Unit};

/// One measured ROI, ready for the table on screen and for export.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Position in the table, from 1 as ImageJ counts.
    pub index: usize,
    /// The inspector's name for the ROI; may be empty.
    pub name: String,
    pub kind: RoiKind,
    /// The size in `unit`, unrounded, with its range.
    pub value: f64,
    pub low: f64,
    pub high: f64,
    pub unit: Unit,
    /// The outline's length in mm with its range, for polygons and rectangles.
    pub perimeter_mm: Option<f64>,
    pub perimeter_low_mm: Option<f64>,
    pub perimeter_high_mm: Option<f64>,
    /// The crack grade as shown ("II", or "II (I–II)" when the range
    /// straddles a boundary), for width gauges.
    pub grade: Option<String>,
    /// The scale the ROI was measured at (on a tilted photo, where it lies).
    /// Rows stored before it was recorded read back as 0.
    #[serde(default)]
    pub px_per_mm: f64,
    /// The size as the app shows it, e.g. "142 mm (128–156 mm)".
    pub shown: String,
    /// What the ROI is, as a defect type's key ("crack", "spall", …); may be empty.
    #[serde(default)]
    pub defect: String,
    /// The inspector's note on it; may be empty.
    #[serde(default)]
    pub note: String,
}

impl ResultRow {
    pub fn new(index: usize, name: impl Into<String>, m: &Measurement) -> ResultRow {
        ResultRow {
            index,
            name: name.into(),
            kind: m.kind,
            value: m.value_mm,
            low: m.low_mm,
            high: m.high_mm,
            unit: m.unit,
            perimeter_mm: m.perimeter.map(|p| p.0),
            perimeter_low_mm: m.perimeter.map(|p| p.1),
            perimeter_high_mm: m.perimeter.map(|p| p.2),
            grade: m.grade_text(),
            px_per_mm: m.px_per_mm,
            shown: m.value_text(),
            defect: String::new(),
            note: String::new(),
        }
    }

    /// The row's fields in [`RESULTS_HEADER`] order, unquoted.
    fn fields(&self) -> [String; RESULTS_HEADER.len()] {
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        [
            self.index.to_string(),
            self.name.clone(),
            self.defect.clone(),
            self.kind.key().to_string(),
            self.value.to_string(),
            self.low.to_string(),
            self.high.to_string(),
            self.unit.symbol().to_string(),
            opt(self.perimeter_mm),
            opt(self.perimeter_low_mm),
            opt(self.perimeter_high_mm),
            self.grade.clone().unwrap_or_default(),
            if self.px_per_mm > 0.0 { self.px_per_mm.to_string() } else { String::new() },
            self.shown.clone(),
            self.note.clone(),
        ]
    }
}

/// The CSV header, in the order of [`ResultRow`]'s fields.
pub const RESULTS_HEADER: [&str; 15] = [
    "index",
    "name",
    "defect",
    "kind",
    "value",
    "low",
    "high",
    "unit",
    "perimeter_mm",
    "perimeter_low_mm",
    "perimeter_high_mm",
    "grade",
    "px_per_mm",
    "shown",
    "note",
];

/// The table as CSV text: a header line, then one record per row, each
/// ended by CRLF as RFC 4180 asks. Numbers are written in full (the
/// shortest text that reads back to the same value), so a spreadsheet gets
/// what was measured and the `shown` column what was displayed. Empty
/// fields stand for "does not apply" (no perimeter for a line, no grade but
/// for a width).
pub fn results_csv(rows: &[ResultRow]) -> String {
    let mut out = String::new();
    push_record(&mut out, RESULTS_HEADER.iter().copied());
    for row in rows {
        let fields = row.fields();
        push_record(&mut out, fields.iter().map(String::as_str));
    }
    out
}

fn push_record<'a>(out: &mut String, fields: impl Iterator<Item = &'a str>) {
    for (i, field) in fields.enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_field(out, field);
    }
    out.push_str("\r\n");
}

/// A field as RFC 4180 writes it: in double quotes, with inner quotes
/// doubled, when it holds a comma, a quote or a line break; as is otherwise.
fn push_field(out: &mut String, field: &str) {
    if field.contains([',', '"', '\r', '\n']) {
        out.push('"');
        out.push_str(&field.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(field);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;
    use crate::measure::{Roi, Scale, ScaleSource, measure};

    fn scale() -> Scale {
        Scale::with_range(
            10.0,
            8.0,
            12.5,
            ScaleSource::Texture { patches: 50, backend: "cpu".into(), model: None, corrected: None },
        )
        .unwrap()
    }

    #[test]
    fn fields_are_quoted_only_when_they_must_be() {
        let quoted = |s: &str| {
            let mut out = String::new();
            push_field(&mut out, s);
            out
        };
        assert_eq!(quoted("plain text"), "plain text");
        assert_eq!(quoted("a, b"), "\"a, b\"");
        assert_eq!(quoted("the \"north\" crack"), "\"the \"\"north\"\" crack\"");
        assert_eq!(quoted("two\nlines"), "\"two\nlines\"");
        assert_eq!(quoted("cr\rlf"), "\"cr\rlf\"");
        assert_eq!(quoted(""), "");
    }

    #[test]
    fn csv_has_a_header_and_one_record_per_row() {
        let width = measure(&Roi::Width { a: Point::new(0.0, 0.0), b: Point::new(0.0, 2.0) }, &scale()).unwrap();
        let square = Roi::Polygon {
            points: vec![
                Point::new(0.0, 0.0),
                Point::new(100.0, 0.0),
                Point::new(100.0, 100.0),
                Point::new(0.0, 100.0),
            ],
        };
        let area = measure(&square, &scale()).unwrap();
        let crack = ResultRow {
            defect: "crack".into(),
            note: "along the joint, 2 m".into(),
            ..ResultRow::new(1, "crack, \"north\"", &width)
        };
        let rows = [crack, ResultRow::new(2, "", &area)];
        let csv = results_csv(&rows);
        let lines: Vec<&str> = csv.split("\r\n").collect();
        assert_eq!(lines.len(), 4, "{csv:?}");
        assert_eq!(lines[0], RESULTS_HEADER.join(","));
        assert_eq!(lines[3], "", "every record ends with CRLF");
        assert_eq!(
            lines[1],
            "1,\"crack, \"\"north\"\"\",crack,width,0.2,0.16,0.25,mm,,,,I (I–II),10,0.20 mm (0.16–0.25 mm),\"along the joint, 2 m\""
        );
        assert_eq!(lines[2], "2,,,polygon,100,64,156.25,mm²,40,32,50,,10,100 mm² (60–160 mm²),");
    }

    #[test]
    fn rows_round_trip_through_json() {
        let line = measure(&Roi::Line { a: Point::new(0.0, 0.0), b: Point::new(30.0, 40.0) }, &scale()).unwrap();
        let row = ResultRow::new(1, "joint", &line);
        let back: ResultRow = serde_json::from_str(&serde_json::to_string(&row).unwrap()).unwrap();
        assert_eq!(back, row);
    }
}
