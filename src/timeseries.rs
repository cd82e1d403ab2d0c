//! Time-series CSV files: the project's one column reader ([`parse_table`]) behind road inputs
//! (`qcar simulate`), recordings (`qcar diagnose`), spectra and study inputs, and trajectories
//! written by `qcar simulate`. Errors name the file, the line and the column; nothing is written
//! unless the whole output is ready.

use std::path::Path;

use crate::model::{InputSeries, Inputs, Outputs, Trajectory};

#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CsvError(pub String);

/// Reads a road file: columns `time` and `road_height` (required), `road_velocity` and
/// `actuator_force` (optional, 0 if absent); other columns are ignored. Leading `# key: value`
/// comment lines are skipped. Time must be finite and strictly increasing.
pub fn read_inputs(path: &Path) -> Result<InputSeries, CsvError> {
    let text = read_text(path)?;
    parse_inputs(&text, &path.display().to_string())
}

/// [`read_inputs`] on text already in memory; `origin` names it in errors.
pub fn parse_inputs(text: &str, origin: &str) -> Result<InputSeries, CsvError> {
    let table = parse_table(
        text,
        origin,
        &["road_height"],
        &["road_velocity", "actuator_force"],
        Sampling::Increasing,
    )?;
    let optional = |i: usize, k: usize| table.optional[i].as_ref().map_or(0.0, |c| c[k]);
    let inputs = (0..table.time.len())
        .map(|k| {
            let inputs = Inputs {
                road_height: table.required[0][k],
                road_velocity: optional(0, k),
                actuator_force: optional(1, k),
            };
            // The model refuses an input beyond its declared range too, but without the line.
            crate::variables::check_inputs(&inputs)
                .map(|()| inputs)
                .map_err(|e| CsvError(format!("{origin}:{}: {e}", table.lines[k])))
        })
        .collect::<Result<_, _>>()?;
    Ok(InputSeries {
        time: table.time,
        inputs,
    })
}

/// Largest relative deviation of a time step from the median step for "uniform sampling"
/// (diagnosis.md: relative jitter below 1e-6).
pub const UNIFORM_TOLERANCE: f64 = 1e-6;
/// The largest magnitude a value of a time series may have. No recording or road in SI units
/// comes near it, and a value beyond it would overflow the sums of squares every fit, rms and
/// spectrum takes (f64's largest is 1.8e308: 1e100 squared over 10^8 samples is 1e208).
pub const MAX_MAGNITUDE: f64 = 1e100;
/// Largest rounding of the printed times, relative to the step, allowed for on top of it.
const MAX_ROUNDING: f64 = 0.01;

/// Columns read from a time-series CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Sample times \[s\].
    pub time: Vec<f64>,
    /// The requested columns, in the order asked for.
    pub values: Vec<Vec<f64>>,
    /// `(n - 1) / (t_last - t_first)` \[Hz\].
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
    let text = read_text(path)?;
    parse_columns(&text, &path.display().to_string(), names)
}

/// [`read_columns`] on text in memory; `origin` names it in errors.
pub fn parse_columns(text: &str, origin: &str, names: &[&str]) -> Result<Columns, CsvError> {
    let table = parse_table(text, origin, names, &[], Sampling::Uniform)?;
    Ok(Columns {
        time: table.time,
        values: table.required,
        rate_hz: table.rate_hz,
        comments: table.comments,
    })
}

/// What the `time` column must satisfy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// Strictly increasing.
    Increasing,
    /// Strictly increasing with a constant step (within [`UNIFORM_TOLERANCE`] beyond the
    /// printed precision of the times).
    Uniform,
}

/// A time-series CSV as read by [`parse_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Sample times \[s\].
    pub time: Vec<f64>,
    /// The required columns, in the order asked for.
    pub required: Vec<Vec<f64>>,
    /// The optional columns, in the order asked for; `None` where the file has no such column.
    pub optional: Vec<Option<Vec<f64>>>,
    /// `(n - 1) / (t_last - t_first)` \[Hz\].
    pub rate_hz: f64,
    /// The `# key: value` comment lines before the header.
    pub comments: Vec<(String, String)>,
    /// The 1-based file line of the header and of each row.
    pub header_line: u64,
    pub lines: Vec<u64>,
}

/// Most characters of a file's text quoted in an error message (see [`quote`]).
pub const QUOTE_LIMIT: usize = 80;

/// Text from an input file as it is quoted in an error message: between single quotes, control
/// characters escaped (`\n`, `\u{1b}`) so the message stays one line, and at most
/// [`QUOTE_LIMIT`] characters of it; a longer text is cut with an ellipsis and its length given,
/// `'1111…' (5000000 characters)`.
pub fn quote(text: &str) -> String {
    let mut out = String::from("'");
    let mut used = 0;
    let mut shown = 0;
    for c in text.chars() {
        let piece: String = if c.is_control() {
            c.escape_default().collect()
        } else {
            c.to_string()
        };
        let width = piece.chars().count();
        if used + width > QUOTE_LIMIT {
            break;
        }
        used += width;
        shown += 1;
        out.push_str(&piece);
    }
    let total = text.chars().count();
    if shown < total {
        out.push_str(&format!("…' ({total} characters)"));
    } else {
        out.push('\'');
    }
    out
}

/// Reads a text file that must be UTF-8: an unreadable file or invalid UTF-8 is a one-line
/// error naming the file and, for invalid UTF-8, the line and the byte of the line
/// (`origin:LINE: invalid UTF-8 ...`).
pub fn read_text(path: &Path) -> Result<String, CsvError> {
    let origin = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CsvError(format!("{origin}: cannot read: {e}")))?;
    String::from_utf8(bytes).map_err(|e| utf8_error(e.as_bytes(), e.utf8_error(), &origin))
}

/// `bytes` as text, or the error of [`read_text`] for its first invalid UTF-8 sequence.
pub fn decode_utf8<'a>(bytes: &'a [u8], origin: &str) -> Result<&'a str, CsvError> {
    std::str::from_utf8(bytes).map_err(|e| utf8_error(bytes, e, origin))
}

fn utf8_error(bytes: &[u8], e: std::str::Utf8Error, origin: &str) -> CsvError {
    let at = e.valid_up_to();
    let before = &bytes[..at];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    let len = e.error_len().unwrap_or(bytes.len() - at).clamp(1, 4);
    let sequence: Vec<String> = bytes[at..at + len]
        .iter()
        .map(|b| format!("0x{b:02x}"))
        .collect();
    CsvError(format!(
        "{origin}:{line}: invalid UTF-8 at byte {} of the line ({}{}): the file must be UTF-8 text",
        at - line_start + 1,
        sequence.join(" "),
        if e.error_len().is_none() {
            ", cut off at the end of the file"
        } else {
            ""
        }
    ))
}

/// The project's one CSV column reader. An optional UTF-8 byte-order mark, leading `#` comment
/// lines (`# key: value` kept as metadata), one header row, then rows of numbers, lines ending
/// in `\n` or `\r\n`; blank (or whitespace-only) lines are skipped and other columns ignored. Every row must have exactly
/// the header's number of fields. A last row without a line end is accepted when complete, and
/// refused as cut off when its last field is shorter than every earlier value of that field
/// (`0.1234` cut to `0.12`). `time` and every `required` column must be
/// present once; every value read must be a finite number; `time` must satisfy `sampling`.
/// Errors are one line, `origin:LINE: column 'NAME': ...`, quoting at most [`QUOTE_LIMIT`]
/// characters of the file.
pub fn parse_table(
    text: &str,
    origin: &str,
    required: &[&str],
    optional: &[&str],
    sampling: Sampling,
) -> Result<Table, CsvError> {
    let err = |line: u64, m: String| CsvError(format!("{origin}:{line}: {m}"));
    // A byte-order mark is an encoding signature, not part of the first name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // A lone carriage return would end a row for the CSV parser but not a line for the line
    // numbers (nor for the comment lines): line ends are \n or \r\n (a final \r is one).
    let bytes = text.as_bytes();
    if let Some(p) =
        (0..bytes.len().saturating_sub(1)).find(|&p| bytes[p] == b'\r' && bytes[p + 1] != b'\n')
    {
        let line = text[..p].matches('\n').count() as u64 + 1;
        let start = text[..p].rfind('\n').map_or(0, |s| s + 1);
        return Err(err(
            line,
            format!(
                "a carriage return without a line feed at byte {} of the line: line ends must \
                 be \\n or \\r\\n",
                p - start + 1
            ),
        ));
    }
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
    // Line numbers come from the byte offsets: the CSV parser's own line count lags behind
    // after \r\n line ends.
    let mut line_of = LineCounter::new(text);
    // The last line, when it has no line end and holds more than blanks.
    let cut_line = (!text.ends_with(['\n', '\r'])).then(|| {
        let start = text.rfind(['\n', '\r']).map_or(0, |p| p + 1);
        (start, text.matches('\n').count() as u64 + 1)
    });
    let cut_line = cut_line.filter(|(start, _)| !text[*start..].trim().is_empty());
    let cut_off = |line: u64| {
        err(
            line,
            "the last line has no line end and its last field is shorter than every earlier \
             one: the file looks cut off mid-line (end the line with a newline if it is complete)"
                .into(),
        )
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(&text.as_bytes()[offset..]);
    let headers = reader
        .headers()
        .map_err(|e| {
            let at = e.position().map_or(0, |p| p.byte() as usize);
            err(
                LineCounter::new(text).line(offset + at),
                format!("bad header: {}", quote(&e.to_string())),
            )
        })?
        .clone();
    let byte_of = |p: Option<&csv::Position>| offset + p.map_or(0, |p| p.byte() as usize);
    let (_, header_line) = line_of.start(byte_of(headers.position()));
    let position = |name: &str| -> Result<Option<usize>, CsvError> {
        let mut found = headers.iter().enumerate().filter(|(_, h)| *h == name);
        let first = found.next().map(|(i, _)| i);
        if let Some((again, _)) = found.next() {
            return Err(err(
                header_line,
                format!(
                    "column {}: appears more than once in the header (fields {} and {})",
                    quote(name),
                    first.unwrap_or(0) + 1,
                    again + 1
                ),
            ));
        }
        Ok(first)
    };
    let mut columns = Vec::with_capacity(1 + required.len() + optional.len());
    for name in std::iter::once(&"time").chain(required) {
        columns.push(position(name)?.ok_or_else(|| {
            err(
                header_line,
                format!(
                    "missing column {} (header: {})",
                    quote(name),
                    quote(&headers.iter().collect::<Vec<_>>().join(","))
                ),
            )
        })?);
    }
    let present = optional
        .iter()
        .map(|n| position(n))
        .collect::<Result<Vec<Option<usize>>, CsvError>>()?;
    columns.extend(present.iter().flatten());

    let mut data: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut lines = Vec::new();
    let mut printed = Vec::new();
    let mut record = csv::StringRecord::new();
    let mut shortest_last = usize::MAX;
    let mut accepted_cut = false;
    loop {
        let more = reader.read_record(&mut record).map_err(|e| {
            let line = LineCounter::new(text).line(byte_of(e.position()));
            err(line, quote(&e.to_string()))
        })?;
        if !more {
            break;
        }
        let (start, line) = line_of.start(byte_of(record.position()));
        let unterminated = cut_line.is_some_and(|(cut_start, _)| start >= cut_start);
        if record.len() == 1 && record[0].is_empty() && headers.len() > 1 {
            continue; // a line of blanks
        }
        if record.len() != headers.len() {
            let n = headers.len();
            if unterminated && record.len() < n {
                return Err(err(
                    line,
                    format!(
                        "the last line has no line end and {} of the header's {n} fields: the \
                         file looks cut off mid-line",
                        record.len()
                    ),
                ));
            }
            let message = if record.len() < n {
                format!(
                    "column {}: missing value ({} fields, the header has {n})",
                    quote(&headers[record.len()]),
                    record.len()
                )
            } else {
                format!(
                    "field {}: extra value {} ({} fields, the header has {n})",
                    n + 1,
                    quote(&record[n]),
                    record.len()
                )
            };
            return Err(err(line, message));
        }
        // A last line without a line end is common (many tools write none) and accepted when
        // complete; one whose last field is shorter than every earlier value of that field was
        // most likely cut off inside it (`0.1234` cut to `0.12`) and is refused.
        let last = record[headers.len() - 1].len();
        if unterminated {
            if last < shortest_last {
                return Err(cut_off(line));
            }
            accepted_cut = true;
        }
        shortest_last = shortest_last.min(last);
        for (out, &col) in data.iter_mut().zip(&columns) {
            let field = &record[col];
            let name = quote(&headers[col]);
            let v: f64 = field.parse().map_err(|_| {
                err(
                    line,
                    format!("column {name}: {} is not a number", quote(field)),
                )
            })?;
            if let Some(why) = refusal(v) {
                return Err(err(line, format!("column {name}: {} {why}", quote(field))));
            }
            out.push(v);
        }
        let t = data[0][data[0].len() - 1];
        if let [.., previous, _] = data[0][..] {
            if t <= previous {
                return Err(err(
                    line,
                    format!(
                        "column 'time': {} does not increase (previous {})",
                        format_number(t),
                        format_number(previous)
                    ),
                ));
            }
        }
        if sampling == Sampling::Uniform {
            printed.push(PrintedNumber::of(&record[columns[0]]));
        }
        lines.push(line);
    }
    if let Some((_, cut)) = cut_line.filter(|(_, line)| *line > header_line && !accepted_cut) {
        // a last row that began on an earlier line (a quoted line break)
        return Err(cut_off(cut));
    }
    let time = data.remove(0);
    let n = time.len();
    if n < 2 {
        return Err(err(
            lines.last().copied().unwrap_or(header_line),
            format!("column 'time': needs at least two samples, found {n}"),
        ));
    }
    let resolution = match sampling {
        // only the uniform-time check needs how the times were printed
        Sampling::Uniform => Some(PrintedNumber::resolutions(&printed, &time)),
        Sampling::Increasing => None,
    };
    let rate_hz = time_axis(&time, resolution.as_deref())
        .map_err(|(k, m)| err(lines[k], format!("column 'time': {m}")))?;
    let required_count = required.len();
    let mut rest = data.into_iter();
    let required_values: Vec<Vec<f64>> = rest.by_ref().take(required_count).collect();
    let optional_values = present
        .iter()
        .map(|p| p.and_then(|_| rest.next()))
        .collect();
    Ok(Table {
        rate_hz,
        time,
        required: required_values,
        optional: optional_values,
        comments,
        header_line,
        lines,
    })
}

/// The sampling rate `(n - 1) / (t_last - t_first)` of at least two strictly increasing times,
/// and, with `resolution` (the rounding each time may carry), the check that every step is within
/// [`UNIFORM_TOLERANCE`] of the median step beyond that rounding. An error gives the index of the
/// sample at fault and the message (without the column's name).
fn time_axis(time: &[f64], resolution: Option<&[f64]>) -> Result<f64, (usize, String)> {
    let n = time.len();
    let span = time[n - 1] - time[0];
    let rate_hz = (n - 1) as f64 / span;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err((
            n - 1,
            format!(
                "{n} samples over {} s give no finite sampling rate ({} Hz)",
                format_number(span),
                format_number(rate_hz)
            ),
        ));
    }
    if let Some(resolution) = resolution {
        // The median step is the nominal one, so an odd step is reported at its own line; the
        // tolerance allows for the rounding of the printed times.
        let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
        let middle = steps.len() / 2;
        let typical = *steps.select_nth_unstable_by(middle, f64::total_cmp).1;
        for k in 1..n {
            let step = time[k] - time[k - 1];
            let deviation = (step - typical).abs();
            // Rounding slack at most 1 % of the step: coarser times are no time axis.
            let rounding = (resolution[k] + resolution[k - 1]).min(MAX_ROUNDING * typical);
            if deviation > UNIFORM_TOLERANCE * typical + rounding {
                return Err((
                    k,
                    format!(
                        "non-uniform sampling: step {} s differs from the typical (median) step {} s (relative jitter {:.1e}, limit {UNIFORM_TOLERANCE:e})",
                        format_number(step),
                        format_number(typical),
                        deviation / typical
                    ),
                ));
            }
        }
    }
    Ok(rate_hz)
}

/// Every value of the array `name` a finite number within [`MAX_MAGNITUDE`], as every value a
/// file's column holds must be: the error names the first sample that is not,
/// `x[17]: NaN is not finite`.
pub fn check_values(name: &str, values: &[f64]) -> Result<(), CsvError> {
    // One branch-free pass (NaN fails the comparison too); the messages only if a value fails.
    if values
        .iter()
        .fold(true, |ok, v| ok & (v.abs() <= MAX_MAGNITUDE))
    {
        return Ok(());
    }
    for (k, &v) in values.iter().enumerate() {
        if let Some(why) = refusal(v) {
            return Err(CsvError(format!("{name}[{k}]: {} {why}", format_number(v))));
        }
    }
    Ok(())
}

/// Why a value no column may hold is refused (not finite, or beyond [`MAX_MAGNITUDE`]), the
/// one rule of files and arrays; `None` for a value it may hold.
fn refusal(v: f64) -> Option<String> {
    if !v.is_finite() {
        Some("is not finite".to_string())
    } else if v.abs() > MAX_MAGNITUDE {
        Some(format!(
            "is beyond ±{MAX_MAGNITUDE:e}, which no recording holds"
        ))
    } else {
        None
    }
}

/// The in-memory counterpart of [`parse_table`]'s checks, for arrays handed over by a caller
/// (the Python module) instead of a file: `time` and every named column of the same length, at
/// least two samples, every value finite and within [`MAX_MAGNITUDE`], `time` strictly
/// increasing and, for [`Sampling::Uniform`], uniform as full-precision times of a file must be.
/// Errors are one line naming the array and the sample, `road_height[17]: NaN is not finite`.
/// Returns the sampling rate `(n - 1) / (t_last - t_first)`.
pub fn check_arrays(
    time: &[f64],
    columns: &[(&str, &[f64])],
    sampling: Sampling,
) -> Result<f64, CsvError> {
    let n = time.len();
    if let Some((name, values)) = columns.iter().find(|(_, v)| v.len() != n) {
        return Err(CsvError(format!(
            "{name} has {} samples, time has {n}: every array needs one value per time",
            values.len()
        )));
    }
    if n < 2 {
        return Err(CsvError(format!(
            "time: needs at least two samples, found {n}"
        )));
    }
    for (name, values) in std::iter::once(("time", time)).chain(columns.iter().copied()) {
        check_values(name, values)?;
    }
    if let Some(k) = (1..n).find(|&k| time[k] <= time[k - 1]) {
        return Err(CsvError(format!(
            "time[{k}]: {} does not increase (previous {})",
            format_number(time[k]),
            format_number(time[k - 1])
        )));
    }
    let exact = vec![0.0; n];
    let resolution = (sampling == Sampling::Uniform).then_some(&exact[..]);
    time_axis(time, resolution).map_err(|(k, m)| CsvError(format!("time[{k}]: {m}")))
}

/// The road inputs of arrays (the in-memory counterpart of [`parse_inputs`]): `road_height`
/// required, `road_velocity` and `actuator_force` 0 when not given, checked as
/// [`check_arrays`] checks them (strictly increasing time) and each sample within the inputs'
/// declared ranges, as a road file's rows are. Errors name the array or the sample.
pub fn inputs_from_arrays(
    time: &[f64],
    road_height: &[f64],
    road_velocity: Option<&[f64]>,
    actuator_force: Option<&[f64]>,
) -> Result<InputSeries, CsvError> {
    let mut columns = vec![("road_height", road_height)];
    columns.extend(road_velocity.map(|v| ("road_velocity", v)));
    columns.extend(actuator_force.map(|v| ("actuator_force", v)));
    check_arrays(time, &columns, Sampling::Increasing)?;
    let inputs: Vec<Inputs> = (0..time.len())
        .map(|k| Inputs {
            road_height: road_height[k],
            road_velocity: road_velocity.map_or(0.0, |v| v[k]),
            actuator_force: actuator_force.map_or(0.0, |v| v[k]),
        })
        .collect();
    if let Some((k, e)) = crate::model::first_refused_input(&inputs) {
        return Err(CsvError(format!("sample {k}: {e}")));
    }
    Ok(InputSeries {
        time: time.to_vec(),
        inputs,
    })
}

/// 1-based line numbers of byte offsets met in increasing order (each newline counted once).
struct LineCounter<'a> {
    text: &'a str,
    counted_to: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            text,
            counted_to: 0,
            line: 1,
        }
    }

    /// The start of the record the CSV parser places at `byte` (it may point at the line end
    /// before it) and its line.
    fn start(&mut self, byte: usize) -> (usize, u64) {
        let bytes = self.text.as_bytes();
        let mut start = byte.min(bytes.len());
        while start < bytes.len() && matches!(bytes[start], b'\r' | b'\n') {
            start += 1;
        }
        let from = self.counted_to.min(start);
        self.line += bytes[from..start].iter().filter(|&&b| b == b'\n').count() as u64;
        self.counted_to = self.counted_to.max(start);
        (start, self.line)
    }

    /// The line of `byte` (counting from the start of the text).
    fn line(mut self, byte: usize) -> u64 {
        self.start(byte).1
    }
}

/// How a number was printed: decimals after the point, significant digits, integer text.
#[derive(Debug, Clone, Copy)]
struct PrintedNumber {
    decimals: usize,
    digits: usize,
    integer: bool,
}

impl PrintedNumber {
    fn of(field: &str) -> Self {
        let mantissa = field.split(['e', 'E']).next().unwrap_or("");
        Self {
            decimals: mantissa.split_once('.').map_or(0, |(_, d)| d.len()),
            digits: mantissa
                .chars()
                .filter(char::is_ascii_digit)
                .skip_while(|&c| c == '0')
                .count(),
            integer: !field.contains(['.', 'e', 'E']),
        }
    }

    /// The rounding each printed value may carry (half a unit in its last place, at least a few
    /// ulps). Integer text is exact. Fixed-point text (every value with the same decimals) is
    /// rounded to that decimal; otherwise (shortest round-trip or %g output) to the most
    /// significant digits any value of the column shows.
    fn resolutions(printed: &[Self], values: &[f64]) -> Vec<f64> {
        let ulps = |v: f64| 4.0 * f64::EPSILON * v.abs();
        let (min_dec, max_dec) = printed.iter().fold((usize::MAX, 0), |(lo, hi), p| {
            (lo.min(p.decimals), hi.max(p.decimals))
        });
        let digits = printed.iter().map(|p| p.digits).max().unwrap_or(0);
        let fixed = min_dec == max_dec && max_dec > 0;
        let integers = printed.iter().all(|p| p.integer);
        values
            .iter()
            .map(|&v| {
                let half_unit = if integers {
                    0.0
                } else if fixed {
                    0.5 * 10f64.powi(-(max_dec as i32))
                } else if v == 0.0 || digits == 0 {
                    0.0
                } else {
                    let exponent = v.abs().log10().floor() as i32;
                    0.5 * 10f64.powi(exponent - digits as i32 + 1)
                };
                half_unit.max(ulps(v))
            })
            .collect()
    }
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
    fn arrays_are_checked_as_a_files_columns_naming_the_sample() {
        let t = [0.0, 0.01, 0.02, 0.03];
        let s = inputs_from_arrays(&t, &[0.0, 0.001, 0.002, 0.0], None, Some(&[1.0; 4])).unwrap();
        assert_eq!(s.time, t);
        assert_eq!(
            (s.inputs[2].road_height, s.inputs[2].road_velocity),
            (0.002, 0.0)
        );
        assert_eq!(s.inputs[3].actuator_force, 1.0);
        let e = |r: Result<InputSeries, CsvError>| r.unwrap_err().0;
        let nan = [0.0, f64::NAN, 0.0, 0.0];
        assert_eq!(
            e(inputs_from_arrays(&t, &nan, None, None)),
            "road_height[1]: NaN is not finite"
        );
        assert!(e(inputs_from_arrays(&t, &[0.0; 3], None, None))
            .starts_with("road_height has 3 samples, time has 4"));
        assert!(e(inputs_from_arrays(
            &[0.0, 0.01, 0.01, 0.02],
            &[0.0; 4],
            None,
            None
        ))
        .starts_with("time[2]: 0.01 does not increase (previous 0.01)"));
        let far = [0.0, 2.0 * crate::variables::MAX_ROAD_HEIGHT, 0.0, 0.0];
        assert!(e(inputs_from_arrays(&t, &far, None, None)).starts_with("sample 1: "));
        assert!(e(inputs_from_arrays(&[0.0], &[0.0], None, None)).contains("at least two"));
        // Uniform sampling for the metrics: full-precision times within 1e-6 of the median step.
        let uneven = [0.0, 0.01, 0.02, 0.0301];
        assert!(check_arrays(&uneven, &[], Sampling::Increasing).is_ok());
        let e = check_arrays(&uneven, &[], Sampling::Uniform).unwrap_err().0;
        assert!(e.starts_with("time[3]: non-uniform sampling"), "{e}");
        assert_eq!(
            check_arrays(&t, &[], Sampling::Uniform).unwrap(),
            3.0 / 0.03
        );
    }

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
    fn an_input_beyond_its_declared_range_is_refused_at_its_line() {
        let max = crate::variables::MAX_ROAD_HEIGHT;
        let text = format!(
            "# speed_mps: 30\ntime,road_height\n0,0\n0.01,{}\n",
            2.0 * max
        );
        let e = parse_inputs(&text, "r.csv").unwrap_err().0;
        assert!(e.starts_with("r.csv:4: road_height"), "{e}");
        assert!(parse_inputs(
            &format!("time,road_height\n0,{max}\n0.01,-{max}\n"),
            "r.csv"
        )
        .is_ok());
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
    fn the_time_axis_allows_for_printed_rounding_only() {
        // 300 Hz printed with 6 decimals: steps of 0.003333 and 0.003334 are one rate.
        let mut text = String::from("time,a\n");
        for k in 0..50 {
            text.push_str(&format!("{:.6},1\n", k as f64 / 300.0));
        }
        let c = parse_columns(&text, "r.csv", &["a"]).unwrap();
        assert!((c.rate_hz - 300.0).abs() < 1e-3);
        // Full-precision times carry no rounding: a relative jitter of 1e-5 is refused.
        let mut text = String::from("time,a\n");
        for k in 0..50 {
            let t = k as f64 / 300.0 + if k == 20 { 3e-8 } else { 0.0 };
            text.push_str(&format!("{t},1\n"));
        }
        let e = parse_columns(&text, "r.csv", &["a"]).unwrap_err().0;
        assert!(e.starts_with("r.csv:22: column 'time': non-uniform"), "{e}");
        // Integer times are exact.
        let e = parse_columns("time,a\n0,1\n1,1\n2,1\n4,1\n", "r.csv", &["a"])
            .unwrap_err()
            .0;
        assert!(e.starts_with("r.csv:5: column 'time'"), "{e}");
    }

    #[test]
    fn optional_columns_are_read_where_present() {
        let text = "time,b,a\n0,1,2\n0.5,3,4\n";
        let t = parse_table(
            text,
            "r.csv",
            &["a"],
            &["x", "b", "y"],
            Sampling::Increasing,
        )
        .unwrap();
        assert_eq!(t.required, vec![vec![2.0, 4.0]]);
        assert_eq!(t.optional, vec![None, Some(vec![1.0, 3.0]), None]);
        assert_eq!((t.header_line, t.lines.clone()), (1, vec![2, 3]));
        let e = parse_table(
            "time,b,a\n0,1,2\n0.5,x,4\n",
            "r.csv",
            &["a"],
            &["b"],
            Sampling::Increasing,
        )
        .unwrap_err()
        .0;
        assert!(
            e.starts_with("r.csv:3: column 'b': 'x' is not a number"),
            "{e}"
        );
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

    fn columns_error(text: &str) -> String {
        parse_columns(text, "r.csv", &["a"]).unwrap_err().0
    }

    #[test]
    fn every_row_has_the_header_field_count() {
        // An extra or a missing field is refused even where no column read is affected.
        let e = columns_error("time,a,b\n0,1,2\n0.5,1,2,3\n1,1,2\n");
        assert_eq!(
            e,
            "r.csv:3: field 4: extra value '3' (4 fields, the header has 3)"
        );
        let e = columns_error("time,a,b\n0,1,2\n0.5,1\n1,1,2\n");
        assert_eq!(
            e,
            "r.csv:3: column 'b': missing value (2 fields, the header has 3)"
        );
        // Line numbers hold with \r\n line ends and blank lines.
        let e = columns_error("# c\r\ntime,a\r\n\r\n0,1\r\n0.5,x\r\n");
        assert!(e.starts_with("r.csv:5: column 'a'"), "{e}");
        let t = parse_table(
            "time,a\r\n0,1\r\n\r\n0.5,2\r\n",
            "r",
            &["a"],
            &[],
            Sampling::Increasing,
        );
        assert_eq!(t.unwrap().lines, vec![2, 4]);
        // Blank and whitespace-only lines are no rows.
        let c = parse_columns("time,a,b\n0,1,2\n\n   \n0.5,1,2\n", "r.csv", &["a"]).unwrap();
        assert_eq!(c.time, vec![0.0, 0.5]);
    }

    #[test]
    fn a_last_line_cut_off_is_refused_and_a_complete_one_accepted() {
        // "0.1234" cut to "0.12": the field count is complete, the number shorter than any before.
        let e = columns_error("# c\ntime,a\n0,1.0000\n0.5,2.0000\n1,0.12");
        assert!(
            e.starts_with("r.csv:5: the last line has no line end"),
            "{e}"
        );
        // A cut that leaves fewer fields.
        let e = columns_error("time,a,b\n0,1,2\n0.5,1,2\n1,1");
        assert!(
            e.starts_with("r.csv:4: the last line has no line end and 2 of the header's 3 fields"),
            "{e}"
        );
        // A complete last line without a line end, as many tools write it.
        assert_eq!(
            parse_columns("time,a\n0,1\n0.5,2\n1,3", "r.csv", &["a"])
                .unwrap()
                .values[0],
            vec![1.0, 2.0, 3.0]
        );
        // Trailing blanks after the last line end, CRLF line ends: complete.
        for text in ["time,a\n0,1\n0.5,2\n  ", "time,a\r\n0,1\r\n0.5,2\r\n"] {
            assert_eq!(
                parse_columns(text, "r.csv", &["a"]).unwrap().time,
                vec![0.0, 0.5]
            );
        }
        // Lone carriage returns are no line ends (they would shift the line numbers).
        let e = columns_error("time,a\n0,1\r0.5,2\n");
        assert!(
            e.starts_with("r.csv:2: a carriage return without a line feed at byte 4"),
            "{e}"
        );
        assert!(parse_columns("time,a\r\n0,1\r\n0.5,2\r", "r.csv", &["a"]).is_ok());
        // A cut header is a missing column.
        let e = columns_error("time,");
        assert!(e.starts_with("r.csv:1: missing column 'a'"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_name() {
        let c = parse_columns("\u{feff}time,a\n0,1\n0.5,2\n", "r.csv", &["a"]).unwrap();
        assert_eq!(c.values, vec![vec![1.0, 2.0]]);
        let c = parse_columns("\u{feff}# k: v\ntime,a\n0,1\n0.5,2\n", "r.csv", &["a"]).unwrap();
        assert_eq!(c.comment("k"), Some("v"));
    }

    #[test]
    fn long_fields_are_quoted_in_part_and_control_characters_escaped() {
        let long = "7".repeat(5_000_000);
        let e = columns_error(&format!("time,a\n0,1\n0.5,x{long}\n"));
        assert!(e.len() < 200, "{} characters", e.len());
        assert!(
            e.starts_with(&format!(
                "r.csv:3: column 'a': 'x{}…' (5000001 characters)",
                &long[..79]
            )),
            "{e}"
        );
        assert_eq!(quote("a\nb"), "'a\\nb'");
        assert_eq!(quote(&"é".repeat(80)), format!("'{}'", "é".repeat(80)));
        assert_eq!(
            quote(&"é".repeat(81)),
            format!("'{}…' (81 characters)", "é".repeat(80))
        );
        // A quoted field with a line break does not break the message.
        let e = columns_error("time,a\n0,1\n0.5,\"1\n2\"\n");
        assert_eq!(e.lines().count(), 1, "{e}");
        // The header quoted in a missing-column message is cut as well.
        let e = parse_columns(&format!("time,{long}\n0,1\n"), "r.csv", &["a"])
            .unwrap_err()
            .0;
        assert!(e.len() < 200, "{e}");
    }

    #[test]
    fn invalid_utf8_is_reported_at_its_line() {
        let e = decode_utf8(b"time,a\n0,1\n0.5,\xff2\n", "r.csv")
            .unwrap_err()
            .0;
        assert_eq!(
            e,
            "r.csv:3: invalid UTF-8 at byte 5 of the line (0xff): the file must be UTF-8 text"
        );
        let e = decode_utf8(b"time,a\n0,\xc3", "r.csv").unwrap_err().0;
        assert!(
            e.starts_with("r.csv:2: invalid UTF-8 at byte 3") && e.contains("cut off"),
            "{e}"
        );
        assert_eq!(
            decode_utf8("time,é\n".as_bytes(), "r.csv").unwrap(),
            "time,é\n"
        );
        let dir = std::env::temp_dir().join(format!("qcar-ts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.csv");
        std::fs::write(&path, b"time,a\n\x80\n").unwrap();
        let e = read_text(&path).unwrap_err().0;
        assert!(
            e.starts_with(&format!("{}:2: invalid UTF-8", path.display())),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn columns_read_must_be_unique_and_the_rate_finite() {
        let e = columns_error("time,a,time\n0,1,0\n0.5,2,0.5\n");
        assert_eq!(
            e,
            "r.csv:1: column 'time': appears more than once in the header (fields 1 and 3)"
        );
        // Another column may repeat.
        assert!(parse_columns("time,a,b,b\n0,1,2,2\n1,1,2,2\n", "r.csv", &["a"]).is_ok());
        // Times whose difference overflowed are refused as values first ...
        let e = parse_inputs("time,road_height\n-1.7e308,0\n1.7e308,0\n", "r.csv")
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("r.csv:2: column 'time'") && e.contains("beyond"),
            "{e}"
        );
        // ... and a step too small for its rate to be a number is refused by the rate.
        let e = parse_inputs("time,road_height\n0,0\n1e-320,0\n", "r.csv")
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("r.csv:3: column 'time'") && e.contains("sampling rate"),
            "{e}"
        );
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
