//! Recordings (`../shared/spec/diagnosis.md`, "Recording file"): `# key: value` comment lines, one
//! header row, then numbers. Required columns `time`, `road_height`, `body_accel`; optional
//! measured channels `wheel_accel`, `susp_travel`, `body_pos`, `wheel_pos` and the input
//! `actuator_force`. Every error is one line naming the file, the line and the column.

use std::path::Path;

use super::DiagnosisError;

/// Lowest accepted sampling rate [Hz].
pub const MIN_RATE_HZ: f64 = 50.0;
/// Shortest accepted recording [s].
pub const MIN_DURATION_S: f64 = 20.0;
/// Largest accepted relative deviation of a sampling interval from the nominal one.
pub const MAX_JITTER: f64 = 1e-6;

/// A measured output channel of the recording, named as in diagnosis.md and model.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    BodyAccel,
    WheelAccel,
    SuspTravel,
    BodyPos,
    WheelPos,
}

impl Channel {
    /// Every channel, in the order they are reported.
    pub const ALL: [Channel; 5] = [
        Channel::BodyAccel,
        Channel::WheelAccel,
        Channel::SuspTravel,
        Channel::BodyPos,
        Channel::WheelPos,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Channel::BodyAccel => "body_accel",
            Channel::WheelAccel => "wheel_accel",
            Channel::SuspTravel => "susp_travel",
            Channel::BodyPos => "body_pos",
            Channel::WheelPos => "wheel_pos",
        }
    }

    /// Acceleration channels carry a sensor bias that is removed (diagnosis.md).
    pub fn is_acceleration(self) -> bool {
        matches!(self, Channel::BodyAccel | Channel::WheelAccel)
    }
}

/// A validated recording: uniform time axis, the road, the actuator force and the measured
/// channels (body_accel always first).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file as given on the command line (for messages and diagnosis.json).
    pub file: String,
    /// `# key: value` metadata, in file order.
    pub metadata: Vec<(String, String)>,
    pub time: Vec<f64>,
    pub road_height: Vec<f64>,
    /// `actuator_force`, zeros if the column is absent.
    pub actuator_force: Vec<f64>,
    /// Measured output channels present in the file, in [`Channel::ALL`] order.
    pub channels: Vec<(Channel, Vec<f64>)>,
    /// Sampling rate [Hz] from the nominal interval.
    pub rate_hz: f64,
}

impl Recording {
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Nominal sampling interval [s].
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    pub fn channel(&self, c: Channel) -> Option<&[f64]> {
        self.channels
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, v)| v.as_slice())
    }

    pub fn duration(&self) -> f64 {
        self.time[self.len() - 1] - self.time[0]
    }
}

/// Reads and validates a recording file.
pub fn read(path: &Path) -> Result<Recording, DiagnosisError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| DiagnosisError::Input(format!("{name}: cannot read: {e}")))?;
    parse(&text, &name)
}

/// [`read`] on text in memory; `origin` names the file in errors.
pub fn parse(text: &str, origin: &str) -> Result<Recording, DiagnosisError> {
    let err = |line: usize, column: &str, message: String| {
        DiagnosisError::Input(format!("{origin}:{line}: column '{column}': {message}"))
    };
    let mut lines = text.lines().enumerate().peekable();
    let mut metadata = Vec::new();
    while let Some((_, l)) = lines.peek() {
        let t = l.trim_start();
        if let Some(rest) = t.strip_prefix('#') {
            if let Some((k, v)) = rest.split_once(':') {
                metadata.push((k.trim().to_string(), v.trim().to_string()));
            }
            lines.next();
        } else if t.is_empty() {
            lines.next();
        } else {
            break;
        }
    }
    let (header_index, header) = lines.next().ok_or_else(|| {
        DiagnosisError::Input(format!("{origin}: no header row (the file holds no data)"))
    })?;
    let header_line = header_index + 1;
    let names: Vec<String> = header
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_string())
        .collect();
    let find = |n: &str| names.iter().position(|h| h == n);
    let required = |n: &str| {
        find(n).ok_or_else(|| {
            err(
                header_line,
                n,
                format!("missing required column (header: {})", names.join(",")),
            )
        })
    };
    let t_col = required("time")?;
    let q_col = required("road_height")?;
    let a_col = required("body_accel")?;
    let f_col = find("actuator_force");
    let optional: Vec<(Channel, usize)> = Channel::ALL[1..]
        .iter()
        .filter_map(|&c| find(c.name()).map(|i| (c, i)))
        .collect();

    let mut time = Vec::new();
    let mut digits = 0;
    let mut decimals = (usize::MAX, 0);
    let mut road = Vec::new();
    let mut force = Vec::new();
    let mut body = Vec::new();
    let mut extra: Vec<Vec<f64>> = vec![Vec::new(); optional.len()];
    let mut last_line = header_line;
    for (index, l) in lines {
        let line = index + 1;
        if l.trim().is_empty() {
            continue;
        }
        last_line = line;
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        let number = |col: usize| -> Result<f64, DiagnosisError> {
            let field = fields.get(col).copied().ok_or_else(|| {
                err(
                    line,
                    &names[col],
                    format!(
                        "missing value ({} fields, header has {})",
                        fields.len(),
                        names.len()
                    ),
                )
            })?;
            let v: f64 = field
                .parse()
                .map_err(|_| err(line, &names[col], format!("'{field}' is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(err(line, &names[col], format!("{field} is not finite")))
            }
        };
        let t = number(t_col)?;
        digits = digits.max(significant_digits(fields[t_col]));
        let d = fields[t_col].split_once('.').map_or(0, |(_, d)| d.len());
        decimals = (decimals.0.min(d), decimals.1.max(d));
        if let Some(&previous) = time.last() {
            if t <= previous {
                return Err(err(
                    line,
                    "time",
                    format!("{t} does not increase (previous {previous})"),
                ));
            }
        }
        time.push(t);
        road.push(number(q_col)?);
        body.push(number(a_col)?);
        force.push(f_col.map(number).transpose()?.unwrap_or(0.0));
        for (values, &(_, col)) in extra.iter_mut().zip(&optional) {
            values.push(number(col)?);
        }
    }
    let n = time.len();
    if n < 2 {
        return Err(err(
            last_line,
            "time",
            format!("needs at least two samples, found {n}"),
        ));
    }
    // Uniform sampling: every interval within MAX_JITTER of the nominal one, beyond the rounding
    // of the printed times.
    let dt = (time[n - 1] - time[0]) / (n - 1) as f64;
    let data_line = |k: usize| data_line_of(text, header_index, k);
    // Fixed-point text (every time with the same number of decimals) is rounded to that
    // decimal; otherwise to the column's significant digits.
    let fixed = decimals.0 == decimals.1 && decimals.1 > 0;
    let resolution: Vec<f64> = time
        .iter()
        .map(|&t| {
            if fixed {
                (0.5 * 10f64.powi(-(decimals.1 as i32))).max(4.0 * f64::EPSILON * t.abs())
            } else {
                print_resolution(t, digits)
            }
        })
        .collect();
    for k in 1..n {
        let interval = time[k] - time[k - 1];
        let deviation = (interval - dt).abs();
        if deviation > MAX_JITTER * dt + resolution[k] + resolution[k - 1] {
            return Err(err(
                data_line(k),
                "time",
                format!(
                    "non-uniform sampling: interval {interval} s differs from the nominal {dt} s (relative jitter {:.1e}, limit {MAX_JITTER:e})",
                    deviation / dt
                ),
            ));
        }
    }
    let rate_hz = 1.0 / dt;
    if rate_hz < MIN_RATE_HZ * (1.0 - 1e-9) {
        return Err(err(
            data_line(1),
            "time",
            format!("sampling rate {rate_hz:.3} Hz is below the minimum {MIN_RATE_HZ} Hz"),
        ));
    }
    let duration = time[n - 1] - time[0];
    if duration < MIN_DURATION_S - 0.5 * dt {
        return Err(err(
            last_line,
            "time",
            format!("recording too short: {duration:.3} s, at least {MIN_DURATION_S} s needed"),
        ));
    }
    let mut channels = vec![(Channel::BodyAccel, body)];
    channels.extend(optional.iter().map(|(c, _)| *c).zip(extra));
    Ok(Recording {
        file: origin.to_string(),
        metadata,
        time,
        road_height: road,
        actuator_force: force,
        channels,
        rate_hz,
    })
}

/// Significant digits printed in a number's text (mantissa digits without leading zeros).
fn significant_digits(field: &str) -> usize {
    let mantissa = field.split(['e', 'E']).next().unwrap_or("");
    mantissa
        .chars()
        .filter(char::is_ascii_digit)
        .skip_while(|&c| c == '0')
        .count()
}

/// Half a unit in the last place of `value` printed with `digits` significant digits (the
/// column's precision: the most digits any of its fields shows), at least a few ulps.
fn print_resolution(value: f64, digits: usize) -> f64 {
    let ulp = 4.0 * f64::EPSILON * value.abs();
    if value == 0.0 || digits == 0 {
        return ulp;
    }
    let exponent = value.abs().log10().floor() as i32;
    (0.5 * 10f64.powi(exponent - digits as i32 + 1)).max(ulp)
}

/// The 1-based file line of data row `k` (0-based), skipping blank lines after the header.
fn data_line_of(text: &str, header_index: usize, k: usize) -> usize {
    text.lines()
        .enumerate()
        .skip(header_index + 1)
        .filter(|(_, l)| !l.trim().is_empty())
        .nth(k)
        .map(|(i, _)| i + 1)
        .unwrap_or(header_index + 2 + k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize, rate: f64) -> String {
        let mut s = String::from("# speed_mps: 30\ntime,road_height,body_accel,wheel_accel,x\n");
        for k in 0..n {
            s.push_str(&format!("{},0.001,0.1,0.2,9\n", k as f64 / rate));
        }
        s
    }

    fn error(text: &str) -> String {
        parse(text, "r.csv").unwrap_err().to_string()
    }

    #[test]
    fn reads_channels_metadata_and_rate() {
        let r = parse(&rows(2001, 100.0), "r.csv").unwrap();
        assert_eq!(r.len(), 2001);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(r.metadata, vec![("speed_mps".into(), "30".into())]);
        let names: Vec<_> = r.channels.iter().map(|(c, _)| c.name()).collect();
        assert_eq!(names, ["body_accel", "wheel_accel"]);
        assert_eq!(r.actuator_force[3], 0.0);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = error("time,road_height\n0,0\n");
        assert!(e.starts_with("r.csv:1: column 'body_accel'"), "{e}");
        let mut t = rows(2001, 100.0);
        t = t.replacen("0.05,0.001,0.1", "0.05,NaN,0.1", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'road_height'") && e.contains("not finite"),
            "{e}"
        );
        let t = rows(2001, 100.0).replacen("0.05,0.001,0.1,0.2", "0.05,0.001,abc,0.2", 1);
        let e = error(&t);
        assert!(e.starts_with("r.csv:8: column 'body_accel'"), "{e}");
        let t = rows(2001, 100.0).replacen("\n0.05,", "\n0.03,", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'time'") && e.contains("increase"),
            "{e}"
        );
        let t = rows(2001, 100.0).replacen("\n0.05,", "\n0.0501,", 1);
        let e = error(&t);
        assert!(
            e.starts_with("r.csv:8: column 'time'") && e.contains("jitter"),
            "{e}"
        );
        let e = error(&rows(1000, 100.0));
        assert!(
            e.starts_with("r.csv:1002: column 'time'") && e.contains("short"),
            "{e}"
        );
        let e = error(&rows(600, 20.0));
        assert!(e.contains("column 'time'") && e.contains("below"), "{e}");
        assert_eq!(e.lines().count(), 1);
    }
}
