//! One row of training metrics per epoch, and `metrics.csv`, the file a
//! training run appends them to and the loss plot is drawn from.

use super::EvaluateError;
use super::csv_file::{Row, parse_rows, read_rows, write_rows};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The columns of `metrics.csv`, in the order they are written.
pub const COLUMNS: [&str; 5] = ["epoch", "train_mape", "validation_mape", "learning_rate", "seconds"];

/// How one epoch of training went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    /// Counted from 1.
    pub epoch: usize,
    /// Mean absolute percentage error over the epoch's training batches (%).
    pub train_mape: f64,
    /// Mean absolute percentage error on the validation set after the epoch (%).
    pub validation_mape: f64,
    pub learning_rate: f64,
    /// Wall time of the epoch.
    pub seconds: f64,
}

impl EpochMetrics {
    /// Why this row is not a plausible record of an epoch, if it is not.
    pub fn check(&self) -> Result<(), String> {
        let named = [
            ("train_mape", self.train_mape),
            ("validation_mape", self.validation_mape),
            ("learning_rate", self.learning_rate),
            ("seconds", self.seconds),
        ];
        match named.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            Some((name, v)) => Err(format!("{name} {v} is not a non-negative number")),
            None => Ok(()),
        }
    }
}

/// Reads a `metrics.csv` file (header: [`COLUMNS`], in any order).
pub fn read_metrics(path: &Path) -> Result<Vec<EpochMetrics>, EvaluateError> {
    read_rows(path, &COLUMNS, parse_row)
}

/// Reads metrics CSV from any reader; `name` is the file named in errors.
pub fn parse_metrics(input: impl std::io::Read, name: &Path) -> Result<Vec<EpochMetrics>, EvaluateError> {
    parse_rows(input, name, &COLUMNS, parse_row)
}

/// Writes `metrics` as a `metrics.csv` file, atomically (a run rewrites it
/// after every epoch, and may be interrupted).
pub fn write_metrics(path: &Path, metrics: &[EpochMetrics]) -> Result<(), EvaluateError> {
    write_rows(path, &COLUMNS, metrics)
}

fn parse_row(row: &Row) -> Result<EpochMetrics, String> {
    let metrics = EpochMetrics {
        epoch: row.whole("epoch")?,
        train_mape: row.number("train_mape")?,
        validation_mape: row.number("validation_mape")?,
        learning_rate: row.number("learning_rate")?,
        seconds: row.number("seconds")?,
    };
    metrics.check()?;
    Ok(metrics)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_survive_a_round_trip_through_the_file() {
        let metrics = vec![
            EpochMetrics { epoch: 1, train_mape: 48.25, validation_mape: 51.0, learning_rate: 1e-3, seconds: 61.5 },
            EpochMetrics {
                epoch: 2,
                train_mape: 20.1,
                validation_mape: 0.1 + 0.2,
                learning_rate: 9.5e-4,
                seconds: 60.0,
            },
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.csv");
        write_metrics(&path, &metrics).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("epoch,train_mape,validation_mape,learning_rate,seconds\n"), "{text}");
        assert_eq!(read_metrics(&path).unwrap(), metrics);
    }

    #[test]
    fn a_bad_epoch_or_value_is_named_with_its_line() {
        let name = Path::new("metrics.csv");
        let csv = "epoch,train_mape,validation_mape,learning_rate,seconds\n1,5,6,0.001,3\n2.5,5,6,0.001,3\n";
        let err = parse_metrics(csv.as_bytes(), name).unwrap_err().to_string();
        assert!(err.contains("metrics.csv, line 3") && err.contains("epoch `2.5`"), "{err}");
        let csv = "epoch,train_mape,validation_mape,learning_rate,seconds\n1,5,-6,0.001,3\n";
        let err = parse_metrics(csv.as_bytes(), name).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("validation_mape -6"), "{err}");
    }
}
