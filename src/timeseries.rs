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
