//! Reading `labels.csv` as `lise label` writes it (columns of
//! [`CSV_HEADER`](crate::survey::CSV_HEADER)) into [`LabelRow`]s.
//!
//! Rows of every status are read, so the ones that are not `ok` can be
//! reported; only `ok` rows must carry a scale and the marker's corners, and
//! a damaged `ok` row is an error naming its line rather than a photo
//! silently dropped.

use super::DatasetError;
use crate::geometry::Point;
use crate::survey::LabelStatus;
use std::path::Path;

/// One photo's row of `labels.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelRow {
    /// The photo's path as `lise label` wrote it.
    pub path: String,
    pub scene: String,
    pub width: u32,
    pub height: u32,
    /// The photo's scale from its marker (for `ok` rows).
    pub px_per_mm: Option<f64>,
    /// The marker's corners in OpenCV order (for rows with a single marker).
    pub corners: Option<[Point; 4]>,
    pub status: LabelStatus,
    pub reason: String,
}

impl LabelRow {
    /// An `ok` row, as a test or another labeller would build one.
    pub fn labelled(path: &str, scene: &str, width: u32, height: u32, px_per_mm: f64, corners: [Point; 4]) -> LabelRow {
        LabelRow {
            path: path.into(),
            scene: scene.into(),
            width,
            height,
            px_per_mm: Some(px_per_mm),
            corners: Some(corners),
            status: LabelStatus::Ok,
            reason: String::new(),
        }
    }
}

/// Every status `lise label` writes, for parsing by its display name.
const STATUSES: [LabelStatus; 5] = [
    LabelStatus::Ok,
    LabelStatus::NoMarker,
    LabelStatus::SeveralMarkers,
    LabelStatus::Implausible,
    LabelStatus::Unreadable,
];

/// The columns this reader needs; others are ignored.
const NEEDED: [&str; 14] = [
    "path",
    "scene",
    "width",
    "height",
    "px_per_mm",
    "tl_x",
    "tl_y",
    "tr_x",
    "tr_y",
    "br_x",
    "br_y",
    "bl_x",
    "bl_y",
    "status",
];

/// Reads a `labels.csv` file.
pub fn read_labels(path: &Path) -> Result<Vec<LabelRow>, DatasetError> {
    let file = crate::fsutil::read_file(path, crate::fsutil::MAX_TEXT_FILE_BYTES)
        .map(std::io::Cursor::new)
        .map_err(|source| DatasetError::Read { path: path.into(), source })?;
    parse_labels(file, path)
}

/// Reads labels CSV from any reader; `name` is the file named in errors.
pub fn parse_labels(input: impl std::io::Read, name: &Path) -> Result<Vec<LabelRow>, DatasetError> {
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(input);
    let headers = reader.headers().map_err(|e| labels_error(name, e.to_string()))?.clone();
    let column = |c: &str| headers.iter().position(|h| h == c);
    let mut at = [0usize; NEEDED.len()];
    for (slot, c) in at.iter_mut().zip(NEEDED) {
        *slot = column(c)
            .ok_or_else(|| labels_error(name, format!("no `{c}` column: not a labels file written by `lise label`")))?;
    }
    let reason_at = column("reason");
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| labels_error(name, e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: usize| record.get(at[k]).unwrap_or("").trim();
        let row = parse_row(&field, reason_at.and_then(|i| record.get(i)).unwrap_or(""))
            .map_err(|reason| DatasetError::BadRow { file: name.into(), line, photo: field(0).to_string(), reason })?;
        rows.push(row);
    }
    Ok(rows)
}

fn labels_error(name: &Path, reason: String) -> DatasetError {
    DatasetError::Labels { path: name.into(), reason }
}

/// One record, given its fields in the order of [`NEEDED`].
fn parse_row<'r>(field: &impl Fn(usize) -> &'r str, reason: &str) -> Result<LabelRow, String> {
    let status_text = field(13);
    let status = STATUSES
        .into_iter()
        .find(|s| s.to_string() == status_text)
        .ok_or_else(|| format!("unknown status `{status_text}`"))?;
    let ok = status == LabelStatus::Ok;
    let number = |k: usize| -> Result<Option<f64>, String> {
        let text = field(k);
        if text.is_empty() {
            return Ok(None);
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ if ok => Err(format!("`{}` is not a number in column {}", text, NEEDED[k])),
            _ => Ok(None),
        }
    };
    let size = |k: usize| -> Result<u32, String> {
        match field(k).parse::<u32>() {
            Ok(v) => Ok(v),
            Err(_) if ok => Err(format!("`{}` is not a pixel count in column {}", field(k), NEEDED[k])),
            Err(_) => Ok(0),
        }
    };
    let coords: Vec<Option<f64>> = (5..13).map(number).collect::<Result<_, _>>()?;
    let corners = coords.iter().all(Option::is_some).then(|| {
        let c: Vec<f64> = coords.iter().map(|v| v.unwrap_or_default()).collect();
        std::array::from_fn(|i| Point::new(c[2 * i], c[2 * i + 1]))
    });
    let row = LabelRow {
        path: field(0).to_string(),
        scene: field(1).to_string(),
        width: size(2)?,
        height: size(3)?,
        px_per_mm: number(4)?,
        corners,
        status,
        reason: reason.to_string(),
    };
    if ok {
        check_labelled(&row)?;
    }
    Ok(row)
}

/// What an `ok` row must have for patches to be cut from its photo.
pub(super) fn check_labelled(row: &LabelRow) -> Result<(), String> {
    if row.path.is_empty() {
        return Err("the photo's path is empty".into());
    }
    if row.scene.is_empty() {
        return Err("the photo belongs to no scene (empty scene)".into());
    }
    if row.width == 0 || row.height == 0 {
        return Err(format!("the photo's size is {}×{} px", row.width, row.height));
    }
    match row.px_per_mm {
        Some(s) if s.is_finite() && s > 0.0 => {}
        Some(s) => return Err(format!("status ok but the scale is {s} px/mm")),
        None => return Err("status ok but px_per_mm is empty".into()),
    }
    match row.corners {
        Some(c) if c.iter().all(|p| p.x.is_finite() && p.y.is_finite()) => Ok(()),
        _ => Err("status ok but the marker's corners are missing".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::CSV_HEADER;

    fn csv_text(rows: &[&str]) -> String {
        let mut s = CSV_HEADER.join(",");
        for r in rows {
            s.push('\n');
            s.push_str(r);
        }
        s.push('\n');
        s
    }

    const OK_ROW: &str = "photos/a/1.jpg,a,4000,3000,4.200000,ARUCO_ORIGINAL,7,10.000,20.000,400.000,20.000,400.000,410.000,10.000,410.000,1.0100,0.950,ok,";

    #[test]
    fn reads_ok_rows_and_keeps_the_others_with_their_reasons() {
        let text = csv_text(&[
            OK_ROW,
            "photos/a/2.jpg,a,4000,3000,,,,,,,,,,,,,,no_marker,no marker of the searched dictionaries was found",
            "photos/b/3.jpg,b,0,0,,,,,,,,,,,,,,unreadable,\"not an image, sadly\"",
        ]);
        let rows = parse_labels(text.as_bytes(), Path::new("labels.csv")).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].status, LabelStatus::Ok);
        assert_eq!(rows[0].px_per_mm, Some(4.2));
        assert_eq!(rows[0].corners.unwrap()[2], Point::new(400.0, 410.0));
        assert_eq!((rows[0].width, rows[0].height), (4000, 3000));
        assert_eq!(rows[1].status, LabelStatus::NoMarker);
        assert!(rows[1].corners.is_none());
        assert_eq!(rows[2].reason, "not an image, sadly");
    }

    #[test]
    fn a_damaged_ok_row_is_an_error_naming_its_line() {
        let bad = OK_ROW.replace("4.200000", "");
        let text = csv_text(&[OK_ROW, &bad]);
        let err = parse_labels(text.as_bytes(), Path::new("survey/labels.csv")).unwrap_err();
        assert_eq!(err.to_string(), "survey/labels.csv, line 3 (photos/a/1.jpg): status ok but px_per_mm is empty");
        let text = csv_text(&[&OK_ROW.replace(",ok,", ",great,")]);
        let err = parse_labels(text.as_bytes(), Path::new("labels.csv")).unwrap_err();
        assert!(err.to_string().contains("unknown status `great`"), "{err}");
    }

    #[test]
    fn a_file_without_the_columns_is_refused() {
        let err = parse_labels("name,size\na,1\n".as_bytes(), Path::new("other.csv")).unwrap_err();
        assert_eq!(err.to_string(), "other.csv: no `path` column: not a labels file written by `lise label`");
    }

    #[test]
    fn the_rows_the_labeller_writes_read_back() {
        use crate::marker::{Detection, MarkerScale};
        use crate::survey::{Label, SurveyPhoto};
        let corners = [Point::new(5.0, 5.0), Point::new(105.0, 5.0), Point::new(105.0, 105.0), Point::new(5.0, 105.0)];
        let label = Label {
            photo: SurveyPhoto { path: "s/x.png".into(), scene: "s".into() },
            width: 640,
            height: 480,
            status: LabelStatus::Ok,
            reason: String::new(),
            marker: Some(Detection { id: 1, dictionary: "4X4_50", corners, quality: 1.0, corrected_bits: 0 }),
            scale: Some(MarkerScale::from_corners(&corners, 50.0)),
        };
        let mut out = Vec::new();
        {
            let mut w = csv::Writer::from_writer(&mut out);
            w.write_record(CSV_HEADER).unwrap();
            w.write_record(label.csv_record()).unwrap();
        }
        let rows = parse_labels(out.as_slice(), Path::new("labels.csv")).unwrap();
        assert_eq!(rows, [LabelRow::labelled("s/x.png", "s", 640, 480, 2.0, corners)]);
    }
}
