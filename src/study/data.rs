//! Reading the time-series CSVs of a runs directory: a `time` column and named signal columns,
//! after optional `# key: value` comment lines (kept, e.g. a road's `f_min_hz`), through the
//! project's one column reader ([`crate::timeseries::read_columns`]): every value used is a finite
//! number, `time` increases uniformly. Errors are one line naming the file, the line and the column.

use std::path::Path;

use super::StudyError;
pub use crate::timeseries::Columns;

/// Reads `time` and `names` from the CSV at `path`.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Columns, StudyError> {
    crate::timeseries::read_columns(path, names).map_err(|e| StudyError::Input(e.0))
}

/// [`read_columns`] on text in memory; `origin` names it in errors.
pub fn parse_columns(text: &str, origin: &str, names: &[&str]) -> Result<Columns, StudyError> {
    crate::timeseries::parse_columns(text, origin, names).map_err(|e| StudyError::Input(e.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_requested_columns_and_comments() {
        let text = "# class: A\n# f_min_hz: 0.1\ntime,b,a\n0,1,2\n0.5,3,4\n1,5,6\n";
        let c = parse_columns(text, "r.csv", &["a", "b"]).unwrap();
        assert_eq!(c.time, vec![0.0, 0.5, 1.0]);
        assert_eq!(c.values, vec![vec![2.0, 4.0, 6.0], vec![1.0, 3.0, 5.0]]);
        assert_eq!(c.rate_hz, 2.0);
        assert_eq!(c.comment("f_min_hz"), Some("0.1"));
        assert_eq!(c.comment("speed"), None);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = |text: &str| {
            parse_columns(text, "r.csv", &["a"])
                .unwrap_err()
                .to_string()
        };
        assert!(e("time,b\n0,1\n").starts_with("r.csv:1: missing column 'a'"));
        assert!(e("# x: 1\ntime,a\n0,1\n0.1,z\n").starts_with("r.csv:4: column 'a'"));
        assert!(e("time,a\n0,1\n0.1,inf\n").contains("not finite"));
        assert!(e("time,a\n0,1\n0.1,1\n0.3,1\n0.4,1\n").starts_with("r.csv:4: column 'time'"));
        assert!(e("time,a\n0,1\n").contains("at least two samples"));
        assert!(e("time,a\n0,1\n0.1\n").contains("column 'a': missing value"));
    }
}
