//! One scale prediction per test patch, and `predictions.csv`, the file a
//! model's predictions are kept in between predicting and reporting.

use super::EvaluateError;
use super::csv_file::{Row, parse_rows, read_rows, write_rows};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The columns of `predictions.csv`, in the order they are written.
pub const COLUMNS: [&str; 4] = ["photo", "scene", "true_px_per_mm", "predicted_px_per_mm"];

/// What the model said about one patch, beside the truth from the marker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatchPrediction {
    /// The photo the patch was cut from; its patches are aggregated by this.
    pub photo: String,
    /// The photo's scene (its sub-folder).
    pub scene: String,
    /// The patch's label: the photo's scale from its marker.
    pub true_px_per_mm: f64,
    pub predicted_px_per_mm: f64,
}

impl PatchPrediction {
    /// Why this prediction cannot be scored, if it cannot: a percentage
    /// error needs a positive truth, and both numbers must be finite.
    pub fn check(&self) -> Result<(), String> {
        if self.photo.trim().is_empty() {
            return Err("the photo is not named".into());
        }
        if !(self.true_px_per_mm.is_finite() && self.true_px_per_mm > 0.0) {
            return Err(format!("true_px_per_mm {} is not a positive number", self.true_px_per_mm));
        }
        if !self.predicted_px_per_mm.is_finite() {
            return Err(format!("predicted_px_per_mm {} is not a finite number", self.predicted_px_per_mm));
        }
        Ok(())
    }
}

/// Reads a `predictions.csv` file (header: [`COLUMNS`], in any order).
pub fn read_predictions(path: &Path) -> Result<Vec<PatchPrediction>, EvaluateError> {
    read_rows(path, &COLUMNS, parse_row)
}

/// Reads predictions CSV from any reader; `name` is the file named in errors.
pub fn parse_predictions(input: impl std::io::Read, name: &Path) -> Result<Vec<PatchPrediction>, EvaluateError> {
    parse_rows(input, name, &COLUMNS, parse_row)
}

/// Writes `predictions` as a `predictions.csv` file, atomically.
pub fn write_predictions(path: &Path, predictions: &[PatchPrediction]) -> Result<(), EvaluateError> {
    write_rows(path, &COLUMNS, predictions)
}

fn parse_row(row: &Row) -> Result<PatchPrediction, String> {
    let prediction = PatchPrediction {
        photo: row.text("photo").to_string(),
        scene: row.text("scene").to_string(),
        true_px_per_mm: row.number("true_px_per_mm")?,
        predicted_px_per_mm: row.number("predicted_px_per_mm")?,
    };
    prediction.check()?;
    Ok(prediction)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn name() -> &'static Path {
        Path::new("run/predictions.csv")
    }

    #[test]
    fn predictions_survive_a_round_trip_through_the_file() {
        let predictions = vec![
            PatchPrediction {
                photo: "bridge/IMG_0001.JPG".into(),
                scene: "bridge".into(),
                true_px_per_mm: 1.0 + 2.0 / 3.0,
                predicted_px_per_mm: 2.9,
            },
            PatchPrediction {
                photo: "wall, north/b.jpg".into(),
                scene: "wall, north".into(),
                true_px_per_mm: 1e-3,
                predicted_px_per_mm: 0.0,
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("predictions.csv");
        write_predictions(&path, &predictions).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("photo,scene,true_px_per_mm,predicted_px_per_mm\n"), "{text}");
        assert_eq!(read_predictions(&path).unwrap(), predictions);
    }

    #[test]
    fn an_empty_list_still_writes_the_header() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("predictions.csv");
        write_predictions(&path, &[]).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap().trim(), COLUMNS.join(","));
        assert!(read_predictions(&path).unwrap().is_empty());
    }

    #[test]
    fn columns_are_found_by_name_in_any_order() {
        let csv = "scene,predicted_px_per_mm,extra,photo,true_px_per_mm\ns,2.5,x,s/a.jpg,2\n";
        let got = parse_predictions(csv.as_bytes(), name()).unwrap();
        assert_eq!(got[0].photo, "s/a.jpg");
        assert_eq!((got[0].true_px_per_mm, got[0].predicted_px_per_mm), (2.0, 2.5));
    }

    #[test]
    fn a_bad_line_is_named_with_the_file_and_the_reason() {
        let csv = "photo,scene,true_px_per_mm,predicted_px_per_mm\ns/a.jpg,s,2,2.1\ns/b.jpg,s,two,2.1\n";
        let err = parse_predictions(csv.as_bytes(), name()).unwrap_err().to_string();
        assert!(err.contains("run/predictions.csv, line 3"), "{err}");
        assert!(err.contains("true_px_per_mm `two`"), "{err}");
    }

    #[test]
    fn a_truth_that_cannot_be_divided_by_is_refused() {
        for bad in ["0", "-2", "NaN", "inf"] {
            let csv = format!("photo,scene,true_px_per_mm,predicted_px_per_mm\ns/a.jpg,s,{bad},2.1\n");
            let err = parse_predictions(csv.as_bytes(), name()).unwrap_err().to_string();
            assert!(err.contains("line 2") && err.contains("true_px_per_mm"), "{bad}: {err}");
        }
    }

    #[test]
    fn a_missing_column_is_named() {
        let csv = "photo,scene,true_px_per_mm\ns/a.jpg,s,2\n";
        let err = parse_predictions(csv.as_bytes(), name()).unwrap_err().to_string();
        assert!(err.contains("run/predictions.csv") && err.contains("`predicted_px_per_mm`"), "{err}");
    }

    #[test]
    fn a_missing_file_is_named() {
        let err = read_predictions(Path::new("/nonexistent/predictions.csv")).unwrap_err().to_string();
        assert!(err.contains("cannot read /nonexistent/predictions.csv"), "{err}");
    }
}
