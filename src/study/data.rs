//! Reading the time-series CSVs of a runs directory: a `time` column and named signal columns,
//! after optional `# key: value` comment lines (kept, e.g. a road's `f_min_hz`). The rules are
//! those of `qcar spectra` ([`crate::spectral::report`]): every value used is a finite number,
//! `time` increases uniformly (each step within [`UNIFORM_TOLERANCE`] of the median step).
//! Errors are one line naming the file, the line and the column.

use std::path::Path;

use super::StudyError;
use crate::spectral::report::UNIFORM_TOLERANCE;

/// The columns read from one file.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Sample times [s].
    pub time: Vec<f64>,
    /// The requested columns, in the order asked for.
    pub values: Vec<Vec<f64>>,
    /// `(n - 1) / (t_last - t_first)` [Hz].
    pub rate_hz: f64,
    /// The `# key: value` comment lines before the header.
    pub comments: Vec<(String, String)>,
}

impl Columns {
    /// The value of a `# key: value` comment.
    pub fn comment(&self, key: &str) -> Option<&str> {
        self.comments
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Reads `time` and `names` from the CSV at `path`.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Columns, StudyError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| StudyError::Input(format!("{origin}: cannot read: {e}")))?;
    parse_columns(&text, &origin, names)
}

/// [`read_columns`] on text in memory; `origin` names it in errors.
pub fn parse_columns(text: &str, origin: &str, names: &[&str]) -> Result<Columns, StudyError> {
    let err = |line: u64, m: String| StudyError::Input(format!("{origin}:{line}: {m}"));
    let mut offset = 0;
    let mut comments = Vec::new();
    for line in text.split_inclusive('\n') {
        let Some(comment) = line.trim_start().strip_prefix('#') else {
            break;
        };
        offset += line.len();
        if let Some((k, v)) = comment.split_once(':') {
            comments.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let skipped = text[..offset].matches('\n').count() as u64;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(&text.as_bytes()[offset..]);
    let headers = reader
        .headers()
        .map_err(|e| err(skipped + 1, format!("bad header: {e}")))?
        .clone();
    let mut columns = Vec::with_capacity(names.len() + 1);
    for name in std::iter::once(&"time").chain(names) {
        let col = headers.iter().position(|h| h == *name).ok_or_else(|| {
            err(
                skipped + 1,
                format!(
                    "missing column '{name}' (header: {})",
                    headers.iter().collect::<Vec<_>>().join(",")
                ),
            )
        })?;
        columns.push(col);
    }
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut lines = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader.read_record(&mut record).map_err(|e| {
            let line = e.position().map_or(0, |p| p.line()) + skipped;
            match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => err(line, format!("expected {expected_len} fields, found {len}")),
                _ => err(line, e.to_string()),
            }
        })?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line()) + skipped;
        for (out, &col) in data.iter_mut().zip(&columns) {
            let field = record.get(col).unwrap_or("");
            let v: f64 = field.parse().map_err(|_| {
                err(
                    line,
                    format!("column '{}': '{field}' is not a number", &headers[col]),
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    line,
                    format!("column '{}': {field} is not finite", &headers[col]),
                ));
            }
            out.push(v);
        }
        lines.push(line);
    }
    let time = data.remove(0);
    let n = time.len();
    if n < 2 {
        return Err(StudyError::Input(format!(
            "{origin}: needs at least two samples, found {n}"
        )));
    }
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    let middle = steps.len() / 2;
    let typical = *steps.select_nth_unstable_by(middle, f64::total_cmp).1;
    if typical <= 0.0 {
        return Err(err(lines[1], "column 'time' does not increase".into()));
    }
    for k in 1..n {
        let step = time[k] - time[k - 1];
        if (step - typical).abs() > UNIFORM_TOLERANCE * typical {
            return Err(err(
                lines[k],
                format!(
                    "column 'time': step {step} differs from the typical step {typical} \
                     (spectra need a constant rate)"
                ),
            ));
        }
    }
    Ok(Columns {
        rate_hz: (n - 1) as f64 / (time[n - 1] - time[0]),
        time,
        values: data,
        comments,
    })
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
        assert!(e("time,a\n0,1\n0.1\n").contains("expected 2 fields"));
    }
}
