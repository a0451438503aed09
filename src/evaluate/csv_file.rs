//! Reading and writing the module's small CSV files, with errors that name
//! the file, the line and the column.

use super::{EvaluateError, write_atomically};
use serde::Serialize;
use std::path::Path;

/// Where each needed column sits in the file's header.
struct Columns {
    at: Vec<(&'static str, usize)>,
}

impl Columns {
    /// Finds every needed column by name; others are ignored, in any order.
    fn find(headers: &csv::StringRecord, needed: &[&'static str]) -> Result<Columns, String> {
        let mut at = Vec::with_capacity(needed.len());
        for &name in needed {
            let index = headers
                .iter()
                .position(|h| h.trim() == name)
                .ok_or_else(|| format!("no `{name}` column (the header must name {})", needed.join(",")))?;
            at.push((name, index));
        }
        Ok(Columns { at })
    }

    fn index(&self, name: &str) -> usize {
        self.at.iter().find(|(n, _)| *n == name).map(|&(_, i)| i).expect("a column asked for is a needed column")
    }
}

/// One record, its fields looked up by column name.
pub(super) struct Row<'r> {
    record: &'r csv::StringRecord,
    columns: &'r Columns,
}

impl Row<'_> {
    /// The trimmed text of a column (empty when the record is short).
    pub(super) fn text(&self, name: &str) -> &str {
        self.record.get(self.columns.index(name)).unwrap_or("").trim()
    }

    /// A column holding a finite number.
    pub(super) fn number(&self, name: &str) -> Result<f64, String> {
        let text = self.text(name);
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(format!("{name} `{text}` is not a finite number")),
        }
    }

    /// A column holding a whole number.
    pub(super) fn whole(&self, name: &str) -> Result<usize, String> {
        let text = self.text(name);
        text.parse::<usize>().map_err(|_| format!("{name} `{text}` is not a whole number"))
    }
}

/// Reads a CSV file whose header names at least `needed`, one value of `T`
/// per record.
pub(super) fn read_rows<T>(
    path: &Path,
    needed: &[&'static str],
    parse: impl Fn(&Row) -> Result<T, String>,
) -> Result<Vec<T>, EvaluateError> {
    let file = crate::fsutil::read_file(path, crate::fsutil::MAX_TEXT_FILE_BYTES)
        .map(std::io::Cursor::new)
        .map_err(|source| EvaluateError::Read { path: path.into(), source })?;
    parse_rows(file, path, needed, parse)
}

/// As [`read_rows`], from any reader; `name` is the file named in errors.
pub(super) fn parse_rows<T>(
    input: impl std::io::Read,
    name: &Path,
    needed: &[&'static str],
    parse: impl Fn(&Row) -> Result<T, String>,
) -> Result<Vec<T>, EvaluateError> {
    let whole_file = |reason: String| EvaluateError::Csv { path: name.into(), reason };
    let mut reader = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(input);
    let headers = reader.headers().map_err(|e| whole_file(e.to_string()))?.clone();
    let columns = Columns::find(&headers, needed).map_err(whole_file)?;
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| whole_file(e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let row = parse(&Row { record: &record, columns: &columns }).map_err(|reason| EvaluateError::BadRow {
            path: name.into(),
            line,
            reason,
        })?;
        rows.push(row);
    }
    Ok(rows)
}

/// Writes `rows` under the header `columns` (which must be the fields of
/// `T`, in order), so even an empty list gives a readable file.
pub(super) fn write_rows<T: Serialize>(path: &Path, columns: &[&str], rows: &[T]) -> Result<(), EvaluateError> {
    let failed = |e: csv::Error| EvaluateError::Csv { path: path.into(), reason: e.to_string() };
    let mut writer = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    writer.write_record(columns).map_err(failed)?;
    for row in rows {
        writer.serialize(row).map_err(failed)?;
    }
    let bytes = writer.into_inner().map_err(|e| failed(e.into_error().into()))?;
    write_atomically(path, &bytes)
}
