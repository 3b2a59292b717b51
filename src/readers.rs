//! Files the analyses read: labels CSVs and labelled sets. Parsing and checking their contents are
//! pure functions in [`crate::analysis`] (over text and tables); only the reading is here, so
//! analysis stays free of I/O.

use crate::analysis::classify::LabelledSet;
use crate::analysis::labels::{parse_labels, LabelRow, LabelsError};
use crate::table::Table;
use std::path::Path;

/// A labels CSV file ([`parse_labels`] says what it holds).
pub fn read_labels(path: &Path) -> Result<Vec<LabelRow>, LabelsError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| LabelsError::Io {
        path: p.clone(),
        message: e.to_string(),
    })?;
    parse_labels(&text, &p)
}

/// The labelled set under `dir` (episodes.parquet and labels.csv).
pub fn read_labelled_set(dir: &Path) -> Result<LabelledSet, LabelsError> {
    let table = Table::read_parquet(&dir.join("episodes.parquet"))?;
    let labels = read_labels(&dir.join("labels.csv"))?;
    LabelledSet::from_parts(&table, &labels, &dir.display().to_string())
}
