//! `manifest.json` of a study runs directory (written by `scripts/study.py`): what was simulated,
//! on which roads, with which parameters, into which files.
//!
//! ```json
//! {"seed": 1, "speed_mps": 30.0, "road_class": "A",
//!  "roads": {"short": {"file": "road_short.csv", "duration_s": 10.24, "rate_hz": 100.0},
//!            "long": {...}, "mileage": {...}},
//!  "runs": [{"id": "plausible_g1_short", "set": "plausible", "group": 1, "record": "short",
//!            "params": {"degradation.k1": 1.0, ...}, "file": "plausible_g1_short.csv"}, ...],
//!  "mileage_runs": [{"km": 0.0, "k": [1.0, 1.0, 1.0], "set": "plausible",
//!                    "file": "mileage_0.csv"}, ...]}
//! ```
//!
//! `runs` must hold exactly one run per set (`plausible`, `paper-table1`, `linear-copy`), group
//! (1, 2) and record (`short`, `long`). A run the simulator could not finish (the printed Table 1
//! injects energy and may diverge) carries `"failure": {"time_s": T, "message": "..."}` (its
//! file, if any, holds the samples up to the failure) or `"error": "message"`; the report shows
//! it as failed, without spectra, instead of stopping. A run's `warnings` (the FMU's log
//! messages) are listed in the report. `params` is the full start-value object
//! given to the FMU (FMI names) and is read with [`crate::paramfile`], so unknown names are
//! errors. `mileage_runs` may be empty; a mileage run without `params` is its `set` with the
//! degradation factors `k`.
//!
//! Optional keys for the report's header: `fmu` (the FMU file), `fmu_version`, `fmi_version`,
//! `fmpy_version`, `simulation_s` (or `elapsed_s`: simulation wall time) and `command` (how it
//! was run). Other keys (e.g. a run's `samples`) are ignored.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::{Map, Value};

use super::StudyError;
use crate::model::Params;

/// The parameter sets of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize)]
pub enum ParamSet {
    #[serde(rename = "plausible")]
    Plausible,
    #[serde(rename = "paper-table1")]
    PaperTable1,
    /// `plausible` made linear (seed-findings.md): tells estimator bias from nonlinearity.
    #[serde(rename = "linear-copy")]
    LinearCopy,
}

impl ParamSet {
    /// Every set, in report order.
    pub const ALL: [ParamSet; 3] = [Self::Plausible, Self::PaperTable1, Self::LinearCopy];

    /// The manifest's name of the set.
    pub fn name(self) -> &'static str {
        match self {
            Self::Plausible => "plausible",
            Self::PaperTable1 => "paper-table1",
            Self::LinearCopy => "linear-copy",
        }
    }
}

/// The two record lengths.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Record {
    /// The paper's record: 1024 points at 0.01 s.
    Short,
    /// The long record (at least 100 averages).
    Long,
}

impl Record {
    /// Both records, in report order.
    pub const ALL: [Record; 2] = [Self::Short, Self::Long];

    /// The manifest's name of the record.
    pub fn name(self) -> &'static str {
        match self {
            Self::Short => "short",
            Self::Long => "long",
        }
    }
}

/// One road file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RoadEntry {
    /// File name, relative to the runs directory.
    pub file: String,
    /// Record length \[s\].
    pub duration_s: f64,
    /// Sampling rate \[Hz\].
    pub rate_hz: f64,
}

/// The roads of the study.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Roads {
    pub short: RoadEntry,
    pub long: RoadEntry,
    #[serde(default)]
    pub mileage: Option<RoadEntry>,
}

impl Roads {
    /// The road of a record.
    pub fn of(&self, record: Record) -> &RoadEntry {
        match record {
            Record::Short => &self.short,
            Record::Long => &self.long,
        }
    }
}

/// Where and why a simulation stopped.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Failure {
    pub time_s: f64,
    pub message: String,
}

/// One simulation of the parameter study.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RunEntry {
    pub id: String,
    pub set: ParamSet,
    pub group: u8,
    pub record: Record,
    /// The FMU start values (FMI names to numbers).
    pub params: Map<String, Value>,
    #[serde(default)]
    pub file: Option<String>,
    /// Why the simulation did not finish, if it did not.
    #[serde(default)]
    pub error: Option<String>,
    #[serde(default)]
    pub failure: Option<Failure>,
    /// The FMU's warnings during the run.
    #[serde(default)]
    pub warnings: Vec<String>,
}

impl RunEntry {
    /// Why the run has no usable record, if it has none.
    pub fn failed(&self) -> Option<String> {
        failure_text(&self.error, &self.failure)
    }
}

/// The text of a failure: the error, else where and why the simulation stopped.
fn failure_text(error: &Option<String>, failure: &Option<Failure>) -> Option<String> {
    error.clone().or_else(|| {
        failure
            .as_ref()
            .map(|f| format!("stopped at t = {:.2} s: {}", f.time_s, f.message))
    })
}

/// One simulation of the mileage sweep.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct MileageEntry {
    pub km: f64,
    /// Degradation factors k1 (spring), k2 (damper), k3 (tire).
    pub k: [f64; 3],
    pub set: ParamSet,
    #[serde(default)]
    pub params: Option<Map<String, Value>>,
    #[serde(default)]
    pub file: Option<String>,
    #[serde(default)]
    pub error: Option<String>,
    #[serde(default)]
    pub failure: Option<Failure>,
}

impl MileageEntry {
    /// Why the run has no usable record, if it has none.
    pub fn failed(&self) -> Option<String> {
        failure_text(&self.error, &self.failure)
    }
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Manifest {
    pub seed: u64,
    pub speed_mps: f64,
    pub road_class: String,
    pub roads: Roads,
    pub runs: Vec<RunEntry>,
    #[serde(default)]
    pub mileage_runs: Vec<MileageEntry>,
    #[serde(default)]
    pub fmu: Option<String>,
    #[serde(default)]
    pub fmu_version: Option<String>,
    #[serde(default)]
    pub fmi_version: Option<String>,
    #[serde(default)]
    pub fmpy_version: Option<String>,
    #[serde(default, alias = "simulation_s")]
    pub elapsed_s: Option<f64>,
    #[serde(default)]
    pub command: Option<String>,
}

/// The manifest with every run's parameters parsed, runs in canonical order
/// (set, group, record).
#[derive(Debug, Clone)]
pub struct Study {
    /// The runs directory.
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// The 12 runs with their parameters, in [`ParamSet::ALL`] x group x [`Record::ALL`] order.
    pub runs: Vec<(RunEntry, Params)>,
    /// The mileage runs with their parameters, by increasing km.
    pub mileage: Vec<(MileageEntry, Params)>,
}

impl Study {
    /// The run of a set, group and record.
    pub fn run(&self, set: ParamSet, group: u8, record: Record) -> &(RunEntry, Params) {
        self.runs
            .iter()
            .find(|(r, _)| r.set == set && r.group == group && r.record == record)
            .expect("validated: every combination is present")
    }

    /// The path of a file of the runs directory.
    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }
}

/// Reads and checks `DIR/manifest.json`.
pub fn load(dir: &Path) -> Result<Study, StudyError> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| StudyError::Input(format!("{}: cannot read: {e}", path.display())))?;
    parse(&text, dir, &path.display().to_string())
}

/// [`load`] on text in memory; `origin` names the file in errors.
pub fn parse(text: &str, dir: &Path, origin: &str) -> Result<Study, StudyError> {
    let err = |message: String| StudyError::Input(format!("{origin}: {message}"));
    let manifest: Manifest = serde_json::from_str(text).map_err(|e| {
        err(format!(
            "not a valid manifest at line {}, column {}: {e}",
            e.line(),
            e.column()
        ))
    })?;
    if !(manifest.speed_mps.is_finite() && manifest.speed_mps > 0.0) {
        return Err(err(format!(
            "speed_mps = {} must be > 0",
            manifest.speed_mps
        )));
    }
    single_char(&manifest.road_class)
        .filter(|c| crate::road::class_gd0(*c).is_some())
        .ok_or_else(|| {
            err(format!(
                "road_class '{}' is not an ISO 8608 class A to H",
                manifest.road_class
            ))
        })?;
    let mut roads = vec![
        ("short", &manifest.roads.short),
        ("long", &manifest.roads.long),
    ];
    if let Some(m) = &manifest.roads.mileage {
        roads.push(("mileage", m));
    }
    for (name, road) in roads {
        check_file_name(&road.file).map_err(|m| err(format!("roads.{name}.file: {m}")))?;
        for (key, v) in [("duration_s", road.duration_s), ("rate_hz", road.rate_hz)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(format!("roads.{name}.{key} = {v} must be > 0")));
            }
        }
    }
    let mut runs = Vec::new();
    for entry in &manifest.runs {
        let which = format!("run '{}'", entry.id);
        check_file_name(&entry.id).map_err(|m| err(format!("{which}: id {m}")))?;
        if !(entry.group == 1 || entry.group == 2) {
            return Err(err(format!(
                "{which}: group {} (expected 1 or 2)",
                entry.group
            )));
        }
        check_outcome(&entry.file, &entry.failed()).map_err(|m| err(format!("{which}: {m}")))?;
        if runs
            .iter()
            .any(|(r, _): &(RunEntry, Params)| r.id == entry.id)
        {
            return Err(err(format!("{which}: the id appears twice")));
        }
        if runs.iter().any(|(r, _): &(RunEntry, Params)| {
            (r.set, r.group, r.record) == (entry.set, entry.group, entry.record)
        }) {
            return Err(err(format!(
                "{which}: a second run of set {}, group {}, record {}",
                entry.set.name(),
                entry.group,
                entry.record.name()
            )));
        }
        let params = parse_params(&entry.params).map_err(|m| err(format!("{which}: {m}")))?;
        runs.push((entry.clone(), params));
    }
    for set in ParamSet::ALL {
        for group in [1, 2] {
            for record in Record::ALL {
                if !runs
                    .iter()
                    .any(|(r, _)| (r.set, r.group, r.record) == (set, group, record))
                {
                    return Err(err(format!(
                        "no run of set {}, group {group}, record {}",
                        set.name(),
                        record.name()
                    )));
                }
            }
        }
    }
    runs.sort_by_key(|(r, _)| (r.set, r.group, r.record));
    let mut mileage = Vec::new();
    if !manifest.mileage_runs.is_empty() && manifest.roads.mileage.is_none() {
        return Err(err("mileage_runs given but no roads.mileage".into()));
    }
    for entry in &manifest.mileage_runs {
        let which = format!("mileage run at {} km", entry.km);
        if !(entry.km.is_finite() && entry.km >= 0.0) {
            return Err(err(format!("{which}: km must be >= 0")));
        }
        check_outcome(&entry.file, &entry.failed()).map_err(|m| err(format!("{which}: {m}")))?;
        let params = match &entry.params {
            Some(map) => parse_params(map),
            None => {
                let mut p = Params::named(entry.set.name()).ok_or_else(|| {
                    format!(
                        "set '{}' has no built-in values; give params",
                        entry.set.name()
                    )
                });
                if let Ok(p) = &mut p {
                    [p.k1, p.k2, p.k3] = entry.k;
                }
                p.and_then(|p| p.validate().map(|_| p).map_err(|e| e.to_string()))
            }
        }
        .map_err(|m| err(format!("{which}: {m}")))?;
        if mileage
            .iter()
            .any(|(m, _): &(MileageEntry, Params)| m.km == entry.km)
        {
            return Err(err(format!("{which}: the mileage appears twice")));
        }
        mileage.push((entry.clone(), params));
    }
    mileage.sort_by(|a, b| a.0.km.total_cmp(&b.0.km));
    Ok(Study {
        dir: dir.to_path_buf(),
        manifest,
        runs,
        mileage,
    })
}

fn single_char(s: &str) -> Option<char> {
    let mut chars = s.chars();
    match (chars.next(), chars.next()) {
        (Some(c), None) => Some(c),
        _ => None,
    }
}

/// A plain file name inside the runs directory (no directories, nothing hidden).
fn check_file_name(name: &str) -> Result<(), String> {
    let plain = !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\'])
        && name.chars().all(|c| !c.is_control());
    if plain {
        Ok(())
    } else {
        Err(format!("'{name}' is not a plain file name"))
    }
}

fn check_outcome(file: &Option<String>, error: &Option<String>) -> Result<(), String> {
    match (file, error) {
        (_, Some(_)) => Ok(()),
        (Some(f), None) => check_file_name(f).map_err(|m| format!("file {m}")),
        (None, None) => Err("neither a file nor an error".into()),
    }
}

/// The parameters of a start-value object, read as a parameter file.
fn parse_params(map: &Map<String, Value>) -> Result<Params, String> {
    let text = Value::Object(map.clone()).to_string();
    crate::paramfile::parse(&text, "params").map_err(|e| e.to_string())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use serde_json::json;

    /// A complete manifest as JSON (files need not exist for parsing).
    pub fn manifest_json() -> Value {
        let mut runs = Vec::new();
        for set in ParamSet::ALL {
            for group in [1, 2] {
                for record in Record::ALL {
                    let id = format!("{}_g{group}_{}", set.name(), record.name());
                    let k = if group == 1 {
                        [1.0, 1.0, 1.0]
                    } else {
                        crate::model::params::GROUP2_FACTORS
                    };
                    runs.push(json!({
                        "id": id, "set": set.name(), "group": group, "record": record.name(),
                        "params": {"degradation.k1": k[0], "degradation.k2": k[1],
                                   "degradation.k3": k[2]},
                        "file": format!("{id}.csv"),
                    }));
                }
            }
        }
        json!({
            "seed": 1, "speed_mps": 30.0, "road_class": "A",
            "roads": {
                "short": {"file": "road_short.csv", "duration_s": 10.24, "rate_hz": 100.0},
                "long": {"file": "road_long.csv", "duration_s": 1024.0, "rate_hz": 100.0},
                "mileage": {"file": "road_mileage.csv", "duration_s": 204.8, "rate_hz": 100.0}
            },
            "runs": runs,
            "mileage_runs": [
                {"km": 100000.0, "k": [0.975, 0.915, 0.85], "set": "plausible", "file": "m1.csv"},
                {"km": 0.0, "k": [1.0, 1.0, 1.0], "set": "plausible", "file": "m0.csv"}
            ]
        })
    }

    fn parse_value(v: &Value) -> Result<Study, String> {
        parse(&v.to_string(), Path::new("runs"), "runs/manifest.json").map_err(|e| e.to_string())
    }

    #[test]
    fn parses_a_complete_manifest_in_canonical_order() {
        let mut v = manifest_json();
        v["runs"].as_array_mut().unwrap().reverse();
        let s = parse_value(&v).unwrap();
        assert_eq!(s.runs.len(), 12);
        assert_eq!(s.runs[0].0.id, "plausible_g1_short");
        assert_eq!(s.runs[11].0.id, "linear-copy_g2_long");
        let (run, p) = s.run(ParamSet::Plausible, 2, Record::Long);
        assert_eq!(run.id, "plausible_g2_long");
        assert_eq!(p.k3, 0.70);
        assert_eq!(s.mileage[0].0.km, 0.0);
        assert_eq!(s.mileage[1].1.k2, 0.915);
        assert_eq!(s.path("a.csv"), Path::new("runs/a.csv"));
    }

    #[test]
    fn errors_are_one_line_and_name_the_file_and_the_run() {
        let check = |v: Value, needle: &str| {
            let e = parse_value(&v).unwrap_err();
            assert!(
                e.starts_with("runs/manifest.json: ") && e.contains(needle),
                "{e}"
            );
            assert_eq!(e.lines().count(), 1, "{e}");
        };
        check(json!({"seed": 1}), "not a valid manifest");
        let mut v = manifest_json();
        v["runs"].as_array_mut().unwrap().remove(3);
        check(v, "no run of set plausible, group 2, record long");
        let mut v = manifest_json();
        v["runs"][0]["params"]["tire.c33"] = json!(1.0);
        check(v, "run 'plausible_g1_short': params: 'tire.c33'");
        let mut v = manifest_json();
        v["runs"][1]["group"] = json!(3);
        check(v, "group 3");
        let mut v = manifest_json();
        v["runs"][2]["file"] = json!("../x.csv");
        check(v, "not a plain file name");
        let mut v = manifest_json();
        v["runs"][2]["file"] = Value::Null;
        check(v, "neither a file nor an error");
        let mut v = manifest_json();
        v["runs"][1]["record"] = json!("short");
        check(v, "a second run of set plausible, group 1, record short");
        let mut v = manifest_json();
        v["road_class"] = json!("Z");
        check(v, "road_class 'Z'");
        let mut v = manifest_json();
        v["roads"]["long"]["rate_hz"] = json!(0.0);
        check(v, "roads.long.rate_hz");
        let mut v = manifest_json();
        v["runs"][0]["set"] = json!("plausable");
        check(v, "unknown variant");
    }

    #[test]
    fn a_failure_object_and_the_simulation_time_are_read() {
        let mut v = manifest_json();
        v["runs"][6]["failure"] = json!({"time_s": 372.29, "message": "diverged"});
        v["runs"][6]["warnings"] = json!(["cubic tanh used beyond |u| = 1"]);
        v["runs"][6]["samples"] = json!(37229);
        v["simulation_s"] = json!(12.5);
        let s = parse_value(&v).unwrap();
        assert_eq!(s.manifest.elapsed_s, Some(12.5));
        let (run, _) = s.run(ParamSet::PaperTable1, 2, Record::Short);
        assert_eq!(
            run.failed().as_deref(),
            Some("stopped at t = 372.29 s: diverged")
        );
        assert_eq!(run.warnings.len(), 1);
    }

    #[test]
    fn a_failed_run_needs_no_file() {
        let mut v = manifest_json();
        v["runs"][5]["file"] = Value::Null;
        v["runs"][5]["error"] = json!("diverged at t = 372 s");
        let s = parse_value(&v).unwrap();
        assert!(s.runs.iter().any(|(r, _)| r.error.is_some()));
    }
}
