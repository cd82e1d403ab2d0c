//! Parameter files (`../shared/spec/diagnosis.md`, "Baseline parameter file"): a flat JSON object
//! of FMI parameter names to numbers (Booleans as 0/1 or true/false), or the name of a built-in set.
//! Names not given keep their `plausible` defaults; an unknown name is an error.

use std::path::Path;

use serde_json::{Map, Value};

use crate::model::{params::PARAMETER_SETS, Params};
use crate::variables::{parameters, set_parameter};

#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

/// Parses parameter-file text. `origin` names the file in error messages.
pub fn parse(text: &str, origin: &str) -> Result<Params, ParamFileError> {
    let invalid = |message: String| ParamFileError::Invalid {
        path: origin.to_string(),
        message,
    };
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
            "unknown parameter set '{name}' (built-in sets: {})",
            PARAMETER_SETS.join(", ")
        )
    })
}

fn from_object(map: &Map<String, Value>) -> Result<Params, String> {
    let mut params = Params::plausible();
    for (name, value) in map {
        let number = match value {
            Value::Number(n) => n
                .as_f64()
                .ok_or_else(|| format!("'{name}': {n} is not a finite number"))?,
            Value::Bool(b) => f64::from(u8::from(*b)),
            other => return Err(format!("'{name}': expected a number, got {other}")),
        };
        set_parameter(&mut params, name, number).map_err(|e| format!("'{name}': {e}"))?;
    }
    params.validate().map_err(|e| e.to_string())?;
    Ok(params)
}

/// Loads `--params`/`--baseline`: a built-in set name, or a JSON parameter file.
pub fn load(arg: &str) -> Result<Params, ParamFileError> {
    if let Some(params) = Params::named(arg) {
        return Ok(params);
    }
    let path = Path::new(arg);
    let text = std::fs::read_to_string(path).map_err(|source| ParamFileError::Io {
        path: arg.to_string(),
        source,
    })?;
    parse(&text, arg)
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
    fn json_round_trip_keeps_every_parameter() {
        let p = Params {
            tire_lift_off: true,
            friction_force: 42.0,
            ..Params::paper_table1()
        };
        assert_eq!(parse(&to_json(&p), "t").unwrap(), p);
    }
}
