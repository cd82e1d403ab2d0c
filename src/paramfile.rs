//! Parameter files (docs/reference/formats.md, "Parameter files"): a flat JSON object of FMI
//! parameter names to numbers (Booleans as 0/1 or true/false), or the name of a built-in set. Names
//! not given keep their `plausible` defaults; an unknown name is an error. The file must be UTF-8
//! (a leading byte-order mark is allowed); errors are one line and quote at most
//! [`crate::timeseries::QUOTE_LIMIT`] characters of the file.

use std::path::Path;

use serde_json::{Map, Value};

use crate::model::{params::PARAMETER_SETS, Params};
use crate::timeseries::{decode_utf8, format_number, quote};
use crate::variables::{by_name, parameters, set_parameter};

#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Not UTF-8 text: `path:LINE: invalid UTF-8 ...`.
    #[error("{0}")]
    Encoding(String),
}

/// Parses parameter-file text. `origin` names the file in error messages.
pub fn parse(text: &str, origin: &str) -> Result<Params, ParamFileError> {
    let invalid = |message: String| ParamFileError::Invalid {
        path: origin.to_string(),
        message,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let value: Value = serde_json::from_str(text).map_err(|e| {
        invalid(format!(
            "not valid JSON at line {}, column {}: {e}",
            e.line(),
            e.column()
        ))
    })?;
    match value {
        Value::String(name) => named_set(&name).map_err(invalid),
        Value::Object(map) => from_object(&map).map_err(invalid),
        _ => Err(invalid(
            "expected a JSON object of parameter names to numbers, or a set name".into(),
        )),
    }
}

fn named_set(name: &str) -> Result<Params, String> {
    Params::named(name).ok_or_else(|| {
        format!(
            "unknown parameter set {} (built-in sets: {})",
            quote(name),
            PARAMETER_SETS.join(", ")
        )
    })
}

fn from_object(map: &Map<String, Value>) -> Result<Params, String> {
    let mut params = Params::plausible();
    for (name, value) in map {
        let shown = quote(name);
        if by_name(name).is_none() {
            return Err(format!("{shown}: unknown parameter"));
        }
        let number = match value {
            Value::Number(n) => n.as_f64().filter(|v| v.is_finite()).ok_or_else(|| {
                format!("{shown}: {} is not a finite number", quote(&n.to_string()))
            })?,
            Value::Bool(b) => f64::from(u8::from(*b)),
            other => {
                return Err(format!(
                    "{shown}: expected a number, got {}",
                    quote(&excerpt(other))
                ))
            }
        };
        set_parameter(&mut params, name, number)
            .map_err(|e| format!("{shown}: {}", compact_numbers(&e)))?;
    }
    params
        .validate()
        .map_err(|e| compact_numbers(&e.to_string()))?;
    Ok(params)
}

/// `message` with every decimal number longer than 24 characters in exponent form: the model's
/// messages print values in full (`1e300` as 301 digits, `-2e-300` with 300 zeros).
fn compact_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut run = String::new();
    let flush = |run: &mut String, out: &mut String| {
        match run.parse::<f64>() {
            Ok(v) if run.len() > 24 => out.push_str(&format_number(v)),
            _ => out.push_str(run),
        }
        run.clear();
    };
    for c in message.chars() {
        if c.is_ascii_digit() || c == '.' || (c == '-' && run.is_empty()) {
            run.push(c);
        } else {
            flush(&mut run, &mut out);
            out.push(c);
        }
    }
    flush(&mut run, &mut out);
    out
}

/// `value` as JSON text (a string without its quotes), for [`quote`].
fn excerpt(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Loads `--params`/`--baseline`: a built-in set name, or a JSON parameter file.
pub fn load(arg: &str) -> Result<Params, ParamFileError> {
    if let Some(params) = Params::named(arg) {
        return Ok(params);
    }
    let path = Path::new(arg);
    let bytes = std::fs::read(path).map_err(|source| ParamFileError::Io {
        path: arg.to_string(),
        source,
    })?;
    let text = decode_utf8(&bytes, arg).map_err(|e| ParamFileError::Encoding(e.0))?;
    parse(text, arg)
}

/// Writes every parameter of `params` as a flat JSON object, in variable-table order, so that
/// the file can be given to the FMU as start values or read back by [`parse`].
pub fn to_json(params: &Params) -> String {
    let mut map = Map::new();
    for (v, p) in parameters() {
        let value = p.get(params);
        let json = match v.ty {
            crate::variables::VarType::Real => Value::from(value),
            _ => Value::from(value as i64),
        };
        map.insert(v.name.to_string(), json);
    }
    serde_json::to_string_pretty(&Value::Object(map)).expect("a map of numbers serializes")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_overrides_and_booleans() {
        let p = parse(
            r#"{"tire.c3": 160000, "degradation.k2": 0.9, "tire.lift_off": true}"#,
            "t",
        )
        .unwrap();
        assert_eq!(p.c3, 160000.0);
        assert_eq!(p.k2, 0.9);
        assert!(p.tire_lift_off);
        assert_eq!(p.m2, Params::plausible().m2);
        assert_eq!(
            parse(r#""paper-table1""#, "t").unwrap(),
            Params::paper_table1()
        );
    }

    #[test]
    fn errors_name_the_file_and_the_parameter() {
        let e = parse(r#"{"tire.c33": 1}"#, "base.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("base.json") && e.contains("tire.c33"), "{e}");
        let e = parse(r#"{"m1": "heavy"}"#, "b.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("m1"), "{e}");
        let e = parse(r#"{"m1": -3}"#, "b.json").unwrap_err().to_string();
        assert!(e.contains("m1"), "{e}");
        let e = parse("{", "b.json").unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        assert!(parse(r#"{"time": 1}"#, "b.json").is_err());
    }

    #[test]
    fn byte_order_mark_encoding_and_long_text() {
        let p = parse("\u{feff}{\"m1\": 30}", "b.json").unwrap();
        assert_eq!(p.m1, 30.0);
        let long = "x".repeat(5_000_000);
        for text in [
            format!(r#"{{"{long}": 1}}"#),
            format!(r#"{{"m1": "{long}"}}"#),
            format!(r#""{long}""#),
            format!(r#"{{"m1": [{}1]}}"#, "1,".repeat(1_000_000)),
        ] {
            let e = parse(&text, "b.json").unwrap_err().to_string();
            assert!(
                e.len() < 200 && e.contains('…'),
                "{}",
                &e[..e.len().min(300)]
            );
        }
        // The model's messages print values in full: shortened here.
        let e = parse(r#"{"m2": -2e-300}"#, "b.json")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "b.json: non-physical parameters: m2 = -2e-300 kg is below its declared minimum 0.01 kg"
        );
        let e = parse(r#"{"tire.lift_off": 1e300}"#, "b.json")
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("must be 0 or 1, got 1e300"), "{e}");
        let e = parse(r#"{"m1": 1e400}"#, "b.json").unwrap_err().to_string();
        assert!(e.starts_with("b.json: not valid JSON at line 1"), "{e}");
        let dir = std::env::temp_dir().join(format!("qcar-pf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.json");
        std::fs::write(&path, b"{\n  \"m1\": 30,\n  \"m\xe92\": 1\n}\n").unwrap();
        let e = load(path.to_str().unwrap()).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}:3: invalid UTF-8 at byte 5", path.display())),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn json_round_trip_keeps_every_parameter() {
        let p = Params {
            tire_lift_off: true,
            friction_force: 42.0,
            ..Params::paper_table1()
        };
        assert_eq!(parse(&to_json(&p), "t").unwrap(), p);
        // Found by tests/fuzz_inputs.rs: serde_json's default float parser reads this back 1 ulp
        // off; the float_roundtrip feature reads every written number exactly.
        let p = Params {
            x5: 8.207855531985122e-181,
            ..Params::plausible()
        };
        assert_eq!(
            parse(&to_json(&p), "t").unwrap().x5.to_bits(),
            p.x5.to_bits()
        );
    }
}
