//! Time-series CSV files: road inputs read by `qcar simulate` and trajectories written by it.
//! Errors name the file, the line and the column; nothing is written unless the whole output is
//! ready.

use std::path::Path;

use crate::model::{InputSeries, Inputs, Outputs, Trajectory};

#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CsvError(pub String);

/// Reads a road file: columns `time` and `road_height` (required), `road_velocity` and
/// `actuator_force` (optional, 0 if absent); other columns are ignored. Leading `# key: value`
/// comment lines are skipped. Time must be finite and strictly increasing.
pub fn read_inputs(path: &Path) -> Result<InputSeries, CsvError> {
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| CsvError(format!("{name}: cannot read: {e}")))?;
    parse_inputs(&text, &name)
}

/// [`read_inputs`] on text already in memory; `origin` names it in errors.
pub fn parse_inputs(text: &str, origin: &str) -> Result<InputSeries, CsvError> {
    let comment_lines = text
        .lines()
        .take_while(|l| l.trim_start().starts_with('#'))
        .count();
    let body: String = text
        .lines()
        .skip(comment_lines)
        .map(|l| format!("{l}\n"))
        .collect();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(body.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| CsvError(format!("{origin}: bad header: {e}")))?
        .clone();
    let column = |name: &str| headers.iter().position(|h| h == name);
    let required = |name: &str| {
        column(name).ok_or_else(|| {
            CsvError(format!(
                "{origin}:{}: missing required column '{name}' (header: {})",
                comment_lines + 1,
                headers.iter().collect::<Vec<_>>().join(",")
            ))
        })
    };
    let (t_col, q_col) = (required("time")?, required("road_height")?);
    let (v_col, f_col) = (column("road_velocity"), column("actuator_force"));

    let mut series = InputSeries::default();
    for (i, record) in reader.records().enumerate() {
        let line = comment_lines + 2 + i;
        let record = record.map_err(|e| CsvError(format!("{origin}:{line}: {e}")))?;
        let number = |col: usize| -> Result<f64, CsvError> {
            let field = record.get(col).unwrap_or("");
            let value: f64 = field.parse().map_err(|_| {
                CsvError(format!(
                    "{origin}:{line}: column '{}': '{field}' is not a number",
                    &headers[col]
                ))
            })?;
            if value.is_finite() {
                Ok(value)
            } else {
                Err(CsvError(format!(
                    "{origin}:{line}: column '{}': {field} is not finite",
                    &headers[col]
                )))
            }
        };
        let t = number(t_col)?;
        if let Some(&previous) = series.time.last() {
            if t <= previous {
                return Err(CsvError(format!(
                    "{origin}:{line}: column 'time': {t} does not increase (previous {previous})"
                )));
            }
        }
        series.time.push(t);
        series.inputs.push(Inputs {
            road_height: number(q_col)?,
            road_velocity: v_col.map(number).transpose()?.unwrap_or(0.0),
            actuator_force: f_col.map(number).transpose()?.unwrap_or(0.0),
        });
    }
    if series.time.len() < 2 {
        return Err(CsvError(format!(
            "{origin}: needs at least two samples, found {}",
            series.time.len()
        )));
    }
    Ok(series)
}

/// Largest relative deviation of a time step from the median step for "uniform sampling"
/// (diagnosis.md: relative jitter below 1e-6).
pub const UNIFORM_TOLERANCE: f64 = 1e-6;

/// Columns read from a time-series CSV.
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

/// Reads `time` and the columns `names` from a uniformly sampled CSV (`# key: value` comment
/// lines first, then a header; other columns ignored). Every value used must be a finite number
/// and `time` must increase with each step within [`UNIFORM_TOLERANCE`] of the median step.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Columns, CsvError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CsvError(format!("{origin}: cannot read: {e}")))?;
    parse_columns(&text, &origin, names)
}

/// [`read_columns`] on text in memory; `origin` names it in errors.
pub fn parse_columns(text: &str, origin: &str, names: &[&str]) -> Result<Columns, CsvError> {
    let err = |line: u64, m: String| CsvError(format!("{origin}:{line}: {m}"));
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
        return Err(CsvError(format!(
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
                format!("column 'time': step {step} differs from the typical step {typical} (uniform sampling needed)"),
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

/// The trajectory as CSV text: `time` then every output of model.md, shortest round-trip
/// decimal representation (full double precision).
pub fn trajectory_csv(trajectory: &Trajectory) -> String {
    let mut out = String::from("time");
    for name in Outputs::NAMES {
        out.push(',');
        out.push_str(name);
    }
    out.push('\n');
    for (t, o) in trajectory.time.iter().zip(&trajectory.outputs) {
        out.push_str(&format_number(*t));
        for v in o.values() {
            out.push(',');
            out.push_str(&format_number(v));
        }
        out.push('\n');
    }
    out
}

/// Shortest decimal text that parses back to the same `f64`; exponent form for very small or
/// very large magnitudes so a row never grows to hundreds of digits.
pub fn format_number(v: f64) -> String {
    if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// Writes `text` to `path` atomically (temporary file, then rename): no partial output.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), CsvError> {
    let name = path.display();
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, text).map_err(|e| CsvError(format!("{name}: cannot write: {e}")))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CsvError(format!("{name}: cannot write: {e}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_required_and_optional_columns_after_comments() {
        let s = parse_inputs(
            "# speed_mps: 30\ntime,road_height,x\n0,0,9\n0.01,0.002,9\n",
            "r.csv",
        )
        .unwrap();
        assert_eq!(s.time, vec![0.0, 0.01]);
        assert_eq!(s.inputs[1].road_height, 0.002);
        assert_eq!(s.inputs[1].road_velocity, 0.0);
    }

    #[test]
    fn columns_are_read_with_comments_and_uniform_time_checked() {
        let text = "# speed_mps: 30\ntime,a,b\n0,1,2\n0.5,3,4\n1.0,5,6\n";
        let c = parse_columns(text, "r.csv", &["b"]).unwrap();
        assert_eq!(c.values, vec![vec![2.0, 4.0, 6.0]]);
        assert_eq!(c.rate_hz, 2.0);
        assert_eq!(c.comment("speed_mps"), Some("30"));
        let e = parse_columns("time,a\n0,1\n0.5,2\n1.0,3\n1.7,4\n", "r.csv", &["a"])
            .unwrap_err()
            .0;
        assert!(e.starts_with("r.csv:5:") && e.contains("time"), "{e}");
        let e = parse_columns("time,a\n0,1\n0.5,x\n", "r.csv", &["a"])
            .unwrap_err()
            .0;
        assert!(e.starts_with("r.csv:3:") && e.contains("'a'"), "{e}");
        let e = parse_columns("time,a\n0,1\n0.5,2\n", "r.csv", &["c"])
            .unwrap_err()
            .0;
        assert!(e.contains("missing column 'c'"), "{e}");
    }

    #[test]
    fn numbers_round_trip_exactly() {
        for v in [
            0.0,
            -0.0,
            1.0 / 3.0,
            1.4210854715202004e-14,
            -2.5e300,
            2722.2749999999996,
            1e-4,
        ] {
            let text = format_number(v);
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{text}"
            );
            assert!(text.len() < 26, "{text}");
        }
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse_inputs("time,road_height\n0,0\n0.01,abc\n", "r.csv")
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("r.csv:3:") && e.contains("road_height"),
            "{e}"
        );
        let e = parse_inputs("time,road_height\n0,0\n0,0\n", "r.csv")
            .unwrap_err()
            .0;
        assert!(e.contains("r.csv:3") && e.contains("time"), "{e}");
        let e = parse_inputs("time,height\n0,0\n", "r.csv").unwrap_err().0;
        assert!(e.contains("road_height"), "{e}");
        let e = parse_inputs("time,road_height\n0,NaN\n1,0\n", "r.csv")
            .unwrap_err()
            .0;
        assert!(e.contains("r.csv:2"), "{e}");
    }
}
