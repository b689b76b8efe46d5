//! The one-line errors of identification: bad data names its row and
//! column, a bad option its name, a fit that cannot run says why.

/// Why an identification could not run. Every message is one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// Something wrong in the recording, at a row (1-based, counting the
    /// header as row 1, as a spreadsheet shows it) and/or a column.
    #[error("{origin}: {}{message}", where_(.row, .column))]
    Data {
        /// The file (or "data").
        origin: String,
        /// The row, 1-based with the header as row 1.
        row: Option<usize>,
        /// The column's name in the header.
        column: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A bad option (column map, unit, window, model, parameter name …).
    #[error("{0}")]
    Option(String),
    /// The fit could not be computed (e.g. the model diverges on the data).
    #[error("{0}")]
    Fit(String),
}

fn where_(row: &Option<usize>, column: &Option<String>) -> String {
    match (row, column) {
        (Some(r), Some(c)) => format!("row {r}, column `{c}`: "),
        (Some(r), None) => format!("row {r}: "),
        (None, Some(c)) => format!("column `{c}`: "),
        (None, None) => String::new(),
    }
}

impl IdentifyError {
    /// A data error at `row` (1-based with the header as row 1) and `column`.
    pub fn data(origin: &str, row: Option<usize>, column: Option<&str>, message: impl Into<String>) -> Self {
        IdentifyError::Data {
            origin: origin.to_string(),
            row,
            column: column.map(str::to_string),
            message: one_line(message.into()),
        }
    }
}

/// Joins the lines of a message into one.
pub(crate) fn one_line(s: String) -> String {
    if s.contains('\n') {
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_errors_name_row_and_column_on_one_line() {
        let e = IdentifyError::data("rec.csv", Some(7), Some("gap_mm"), "not a number:\n `x`");
        assert_eq!(e.to_string(), "rec.csv: row 7, column `gap_mm`: not a number: `x`");
        let e = IdentifyError::data("rec.csv", None, Some("coil_v"), "missing");
        assert_eq!(e.to_string(), "rec.csv: column `coil_v`: missing");
        let e = IdentifyError::data("rec.csv", Some(3), None, "3 fields, the header has 4");
        assert_eq!(e.to_string(), "rec.csv: row 3: 3 fields, the header has 4");
        assert!(!IdentifyError::data("d", None, None, "a\nb").to_string().contains('\n'));
    }
}
