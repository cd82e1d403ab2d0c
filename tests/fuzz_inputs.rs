//! Fuzzing the two input readers every command goes through, the CSV reader
//! ([`qcar::timeseries::parse_table`], behind `decode_utf8`, as `read_text` reads a file) and the
//! parameter-file parser ([`qcar::paramfile::parse`]), with property tests: valid texts are
//! mutated (random bytes, truncations, duplicated or removed separators, huge and tiny numbers,
//! `NaN` and `inf` text, long fields, byte-order marks, invalid UTF-8, quotes, line breaks) and
//! each result must hold:
//!
//! - no panic (proptest reports a panic as a failure, with the smallest input it found);
//! - an error is exactly one line, at most [`MAX_ERROR`] characters, and starts with the file
//!   name (CSV: `fuzz.csv:LINE:` with a line of the text);
//! - accepted CSV has consistent shapes: every column as long as `time`, every value finite,
//!   `time` strictly increasing, a finite positive rate, one line number per row;
//! - an accepted parameter file gives valid parameters that survive a JSON round trip.
//!
//! The unmutated texts must be accepted with exactly the values written, so a reader that
//! refused everything would fail here too.
//!
//! `cargo test` runs 256 cases per property (proptest's default). A longer campaign:
//!
//! ```text
//! PROPTEST_CASES=100000 cargo test --release --test fuzz_inputs fuzz_
//! ```

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::Config;
use qcar::model::Params;
use qcar::paramfile;
use qcar::timeseries::{decode_utf8, parse_table, Sampling, Table};

/// The longest error line allowed (the quoted excerpt is at most 80 characters of the file).
const MAX_ERROR: usize = 300;
const CSV_ORIGIN: &str = "fuzz.csv";
const JSON_ORIGIN: &str = "fuzz.json";

fn config() -> Config {
    // PROPTEST_CASES (default 256) sets the number of cases; no regression files in the tree:
    // a failure prints the minimal input.
    Config {
        failure_persistence: None,
        ..Config::default()
    }
}

/// Texts that stress a number parser or a line splitter.
const SPECIAL: &[&str] = &[
    "1.7976931348623157e308",
    "-1.7976931348623157e308",
    "1.8e308",
    "1e400",
    "1e-400",
    "5e-324",
    "2.2250738585072014e-308",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1.2e",
    "-3.5e-0",
    "",
    " ",
    "\"",
    "\"1,2\"",
    "\"1\n2\"",
    "0x10",
    "1_000",
    "+1",
    ".5",
    "1.",
    "#",
    "\u{feff}",
    "é",
    "\r",
    "\n",
    "\r\n",
    ",",
    "\t",
    "true",
    "null",
    "{",
    "}",
    "[1,2]",
    ":",
];

/// One change to a text's bytes.
#[derive(Debug, Clone)]
enum Mutation {
    /// Random bytes inserted.
    Insert(Index, Vec<u8>),
    /// The text cut at a position.
    Truncate(Index),
    /// A byte deleted or a range of bytes deleted.
    Delete(Index, usize),
    /// A separator (`,` `:` or a line end) doubled.
    DuplicateSeparator(Index),
    /// A separator removed.
    RemoveSeparator(Index),
    /// A field (text between separators) replaced.
    ReplaceField(Index, String),
    /// A byte-order mark in front.
    Bom,
    /// An invalid UTF-8 sequence inserted.
    InvalidUtf8(Index, Vec<u8>),
    /// One byte replaced.
    SetByte(Index, u8),
}

fn field_text() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(SPECIAL).prop_map(str::to_string),
        2 => (1usize..1000, prop::sample::select(&['9', 'x', '.', 'é'][..]))
            .prop_map(|(n, c)| std::iter::repeat_n(c, n).collect()),
        2 => any::<f64>().prop_map(|v| v.to_string()),
        1 => "[ -~]{0,12}",
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<(Index, Vec<u8>)>().prop_map(|(i, b)| Mutation::Insert(i, b)),
        any::<Index>().prop_map(Mutation::Truncate),
        (any::<Index>(), 1usize..20).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<Index>().prop_map(Mutation::DuplicateSeparator),
        any::<Index>().prop_map(Mutation::RemoveSeparator),
        (any::<Index>(), field_text()).prop_map(|(i, t)| Mutation::ReplaceField(i, t)),
        Just(Mutation::Bom),
        (
            any::<Index>(),
            prop::sample::select(vec![
                vec![0xff],
                vec![0xfe, 0xff],
                vec![0xc3],
                vec![0xe2, 0x82],
                vec![0xed, 0xa0, 0x80],
                vec![0xf8, 0x88, 0x80, 0x80, 0x80],
                vec![0x80],
            ])
        )
            .prop_map(|(i, b)| Mutation::InvalidUtf8(i, b)),
        any::<(Index, u8)>().prop_map(|(i, b)| Mutation::SetByte(i, b)),
    ]
}

fn is_separator(b: u8) -> bool {
    matches!(b, b',' | b':' | b'\n' | b'\r')
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let at = |i: &Index, len: usize| if len == 0 { 0 } else { i.index(len + 1) };
    match m {
        Mutation::Insert(i, b) | Mutation::InvalidUtf8(i, b) => {
            let p = at(i, bytes.len());
            bytes.splice(p..p, b.iter().copied());
        }
        Mutation::Truncate(i) => bytes.truncate(at(i, bytes.len())),
        Mutation::Delete(i, n) => {
            let p = at(i, bytes.len());
            bytes.drain(p..(p + n).min(bytes.len()));
        }
        Mutation::DuplicateSeparator(i) | Mutation::RemoveSeparator(i) => {
            let seps: Vec<usize> = (0..bytes.len())
                .filter(|&k| is_separator(bytes[k]))
                .collect();
            if let Some(&p) = seps.get(at(i, seps.len()).min(seps.len().saturating_sub(1))) {
                if matches!(m, Mutation::DuplicateSeparator(_)) {
                    bytes.insert(p, bytes[p]);
                } else {
                    bytes.remove(p);
                }
            }
        }
        Mutation::ReplaceField(i, text) => {
            let mut bounds = vec![0];
            bounds.extend(
                (0..bytes.len())
                    .filter(|&k| is_separator(bytes[k]))
                    .map(|k| k + 1),
            );
            let k = i.index(bounds.len());
            let start = bounds[k];
            let end = (start..bytes.len())
                .find(|&j| is_separator(bytes[j]))
                .unwrap_or(bytes.len());
            bytes.splice(start..end, text.bytes());
        }
        Mutation::Bom => bytes.splice(0..0, "\u{feff}".bytes()).for_each(drop),
        Mutation::SetByte(i, b) => {
            if !bytes.is_empty() {
                let p = i.index(bytes.len());
                bytes[p] = *b;
            }
        }
    }
}

/// A valid CSV as the tools write it, and its values: comment lines, a header with the columns
/// read (`time`, `road_height`, optional `body_accel`) and one that is not, uniform times.
#[derive(Debug, Clone)]
struct Csv {
    text: String,
    time: Vec<f64>,
    road: Vec<f64>,
    body: Vec<f64>,
}

fn csv() -> impl Strategy<Value = Csv> {
    (
        prop::collection::vec((-1e3f64..1e3, -50f64..50.0, any::<u16>()), 2..40),
        prop::sample::select(vec![0.01, 0.001, 1.0 / 300.0, 1.0, 1e-6]),
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(rows, step, comments, crlf, fixed)| {
            let end = if crlf { "\r\n" } else { "\n" };
            let mut text = String::new();
            if comments {
                text.push_str(&format!("# generator: fuzz{end}# speed_mps: 30{end}"));
            }
            text.push_str(&format!("time,road_height,x,body_accel{end}"));
            let mut c = Csv {
                text: String::new(),
                time: vec![],
                road: vec![],
                body: vec![],
            };
            for (k, (road, body, x)) in rows.into_iter().enumerate() {
                let t = k as f64 * step;
                // fixed-point times (rounded) or shortest round-trip ones
                let t_text = if fixed {
                    format!("{t:.9}")
                } else {
                    t.to_string()
                };
                text.push_str(&format!("{t_text},{road},{x},{body}{end}"));
                c.time.push(t_text.parse().unwrap());
                c.road.push(road);
                c.body.push(body);
            }
            c.text = text;
            c
        })
}

fn parse_csv(text: &str, sampling: Sampling) -> Result<Table, qcar::timeseries::CsvError> {
    parse_table(
        text,
        CSV_ORIGIN,
        &["road_height"],
        &["body_accel", "wheel_accel"],
        sampling,
    )
}

/// One line, short, naming the file (and for CSV a line of the text).
fn check_error(message: &str, origin: &str, lines: usize) -> Result<(), TestCaseError> {
    let shown = || message.chars().take(400).collect::<String>();
    prop_assert!(
        !message.contains(['\n', '\r']),
        "an error of more than one line: {:?}",
        shown()
    );
    prop_assert!(
        message.chars().count() <= MAX_ERROR,
        "an error of {} characters: {}",
        message.chars().count(),
        shown()
    );
    prop_assert!(
        message.starts_with(origin),
        "an error not naming the file: {}",
        shown()
    );
    if origin == CSV_ORIGIN {
        let rest = &message[origin.len()..];
        if let Some(line) = rest.strip_prefix(':') {
            let digits: String = line.chars().take_while(char::is_ascii_digit).collect();
            if !digits.is_empty() {
                let line: usize = digits.parse().unwrap();
                prop_assert!(
                    (1..=lines + 1).contains(&line),
                    "line {line} of a text of {lines} lines: {}",
                    shown()
                );
            }
        }
    }
    Ok(())
}

fn check_table(t: &Table) -> Result<(), TestCaseError> {
    let n = t.time.len();
    prop_assert!(n >= 2);
    prop_assert_eq!(t.required.len(), 1);
    prop_assert_eq!(t.optional.len(), 2);
    let columns = t.required.iter().chain(t.optional.iter().flatten());
    for column in columns {
        prop_assert_eq!(column.len(), n, "a column shorter or longer than time");
        prop_assert!(column.iter().all(|v| v.is_finite()), "a non-finite value");
        prop_assert!(
            column
                .iter()
                .all(|v| v.abs() <= qcar::timeseries::MAX_MAGNITUDE),
            "a value beyond the largest magnitude"
        );
    }
    prop_assert!(t.time.iter().all(|v| v.is_finite()));
    prop_assert!(
        t.time.windows(2).all(|w| w[0] < w[1]),
        "time not strictly increasing"
    );
    prop_assert!(
        t.rate_hz.is_finite() && t.rate_hz > 0.0,
        "rate {}",
        t.rate_hz
    );
    prop_assert_eq!(t.lines.len(), n);
    prop_assert!(t.header_line < t.lines[0]);
    prop_assert!(t.lines.windows(2).all(|w| w[0] < w[1]));
    Ok(())
}

fn check_csv_bytes(bytes: &[u8]) -> Result<(), TestCaseError> {
    let lines = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
    let text = match decode_utf8(bytes, CSV_ORIGIN) {
        Ok(text) => text,
        Err(e) => {
            prop_assert!(std::str::from_utf8(bytes).is_err());
            prop_assert!(e.0.contains("invalid UTF-8"));
            return check_error(&e.0, CSV_ORIGIN, lines);
        }
    };
    for sampling in [Sampling::Increasing, Sampling::Uniform] {
        match parse_csv(text, sampling) {
            Ok(table) => check_table(&table)?,
            Err(e) => check_error(&e.0, CSV_ORIGIN, lines)?,
        }
    }
    Ok(())
}

fn check_params_bytes(bytes: &[u8]) -> Result<(), TestCaseError> {
    let text = match decode_utf8(bytes, JSON_ORIGIN) {
        Ok(text) => text,
        Err(e) => return check_error(&e.0, JSON_ORIGIN, 0),
    };
    match paramfile::parse(text, JSON_ORIGIN) {
        Ok(params) => {
            prop_assert!(params.validate().is_ok());
            let again = paramfile::parse(&paramfile::to_json(&params), JSON_ORIGIN);
            prop_assert_eq!(again.ok(), Some(params));
        }
        Err(e) => check_error(&e.to_string(), JSON_ORIGIN, 0)?,
    }
    Ok(())
}

/// A parameter file: some parameters of a built-in set, as the tools write them (pretty or
/// compact), or a set name.
fn params_text() -> impl Strategy<Value = (String, Params)> {
    (
        prop::sample::select(vec!["plausible", "paper-table1"]),
        prop::collection::vec(any::<bool>(), 40),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(set, keep, pretty, as_name)| {
            let params = Params::named(set).unwrap();
            if as_name {
                return (format!("\"{set}\""), params);
            }
            let full: serde_json::Value =
                serde_json::from_str(&paramfile::to_json(&params)).unwrap();
            let mut map = serde_json::Map::new();
            for (i, (k, v)) in full.as_object().unwrap().iter().enumerate() {
                // the set's own values where kept, the defaults elsewhere: keep every value of
                // a non-default set
                if keep[i % keep.len()] || set != "plausible" {
                    map.insert(k.clone(), v.clone());
                }
            }
            let value = serde_json::Value::Object(map);
            let text = if pretty {
                serde_json::to_string_pretty(&value).unwrap() + "\n"
            } else {
                value.to_string()
            };
            (text, params)
        })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn fuzz_valid_csv_is_read_exactly(c in csv(), bom in any::<bool>()) {
        let text = if bom { format!("\u{feff}{}", c.text) } else { c.text.clone() };
        for sampling in [Sampling::Increasing, Sampling::Uniform] {
            let t = parse_csv(&text, sampling).map_err(|e| TestCaseError::fail(e.0))?;
            prop_assert_eq!(&t.time, &c.time);
            prop_assert_eq!(&t.required[0], &c.road);
            prop_assert_eq!(t.optional[0].as_ref(), Some(&c.body));
            prop_assert_eq!(t.optional[1].as_ref(), None);
        }
    }

    #[test]
    fn fuzz_mutated_csv_is_refused_in_one_line_or_read_consistently(
        c in csv(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let mut bytes = c.text.into_bytes();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check_csv_bytes(&bytes)?;
    }

    #[test]
    fn fuzz_random_bytes_as_csv(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_csv_bytes(&bytes)?;
        let mut with_header = b"time,road_height\n".to_vec();
        with_header.extend(&bytes);
        check_csv_bytes(&with_header)?;
    }

    #[test]
    fn fuzz_valid_parameter_files_are_read_exactly((text, params) in params_text(), bom in any::<bool>()) {
        let text = if bom { format!("\u{feff}{text}") } else { text };
        let got = paramfile::parse(&text, JSON_ORIGIN).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(got, params);
    }

    #[test]
    fn fuzz_mutated_parameter_files_are_refused_in_one_line_or_valid(
        (text, _) in params_text(),
        mutations in prop::collection::vec(mutation(), 1..6),
    ) {
        let mut bytes = text.into_bytes();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        check_params_bytes(&bytes)?;
    }

    #[test]
    fn fuzz_random_bytes_as_parameter_file(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        check_params_bytes(&bytes)?;
    }
}
