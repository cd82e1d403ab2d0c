//! `qcar study-report`: reads a runs directory, measures everything, and writes `report.md`,
//! `report.html`, `figures/*.png`, `tables/*.csv|json` and `spectra/<run id>/spectra.json|csv`
//! into the output directory, all or nothing ([`super::output`]).
//!
//! The report's text quotes numbers only from the tables (the header's run times excepted), and
//! names the file beside every table.

use std::path::PathBuf;
use std::time::Instant;

use super::analysis::{self, Results, INPUT, OUTPUT};
use super::manifest::{self, ParamSet, Record};
use super::measure::{self, key, Measurements};
use super::resonance;
use super::tables::{col, Cell, Format, Table};
use super::verdicts::{self, Label, Verdict};
use super::{bendat, figures, output, ride, road, StudyError};

/// What `qcar study-report` does.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyOptions {
    /// The runs directory (with `manifest.json`).
    pub runs_dir: PathBuf,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Worker threads for reading and analysing the runs.
    pub threads: usize,
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySummary {
    pub files: usize,
    pub report: PathBuf,
    pub verdicts: Vec<(String, Label)>,
    pub failed_runs: usize,
    pub seconds: f64,
}

/// Runs the whole report step.
pub fn run(opts: &StudyOptions) -> Result<StudySummary, StudyError> {
    let start = Instant::now();
    let study = manifest::load(&opts.runs_dir)?;
    let results = analysis::analyse_study(study, opts.threads)?;
    let modes = resonance::mode_rows(&results);
    let wear = resonance::wear_rows(&modes);
    let measurements = measure::measure(&results, &modes, &wear);
    let verdicts = verdicts::verdicts(&measurements);
    let measured = measure::measured_for_errors(&results, &modes);
    let tables = Tables {
        measured,
        setup: setup_table(&results),
        verdicts: verdicts::verdict_table(&verdicts),
        road: road::road_table(&results),
        resonances: resonance::resonance_table(&modes),
        wear: resonance::wear_table(&wear),
        attribution: resonance::attribution_table(
            &results.run(ParamSet::Plausible, 1, Record::Long).params,
            &results.road,
        ),
        seed_check: measure::seed_check_table(&measurements, &wear),
        errors: bendat::error_table(&measured),
        comfort: ride::comfort_table(&results),
        mileage: ride::mileage_table(&results),
        measurements: measurements.table(),
    };
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for t in tables.all() {
        files.push((format!("tables/{}.csv", t.name), t.to_csv().into_bytes()));
        files.push((format!("tables/{}.json", t.name), t.to_json().into_bytes()));
    }
    for run in &results.runs {
        if let Ok(a) = &run.outcome {
            let dir = format!("spectra/{}", run.entry.id);
            files.push((
                format!("{dir}/spectra.json"),
                a.spectra.to_json(INPUT, OUTPUT).into_bytes(),
            ));
            files.push((
                format!("{dir}/spectra.csv"),
                a.spectra.to_csv().into_bytes(),
            ));
        }
    }
    files.extend(figures::figures(&results)?);
    let seconds = start.elapsed().as_secs_f64();
    let markdown = markdown(&results, &tables, &measurements, &verdicts, seconds);
    files.push(("report.html".into(), html(&markdown).into_bytes()));
    files.push(("report.md".into(), markdown.into_bytes()));
    output::write_tree(&opts.out_dir, &files)?;
    Ok(StudySummary {
        files: files.len(),
        report: opts.out_dir.join("report.md"),
        verdicts: verdicts
            .iter()
            .map(|v| (v.claim.to_string(), v.label))
            .collect(),
        failed_runs: results.runs.iter().filter(|r| r.outcome.is_err()).count()
            + results
                .mileage
                .iter()
                .filter(|r| r.outcome.is_err())
                .count(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Every table of the report.
struct Tables {
    /// The measured inputs of the error table.
    measured: bendat::Measured,
    setup: Table,
    verdicts: Table,
    road: Table,
    resonances: Table,
    wear: Table,
    attribution: Table,
    seed_check: Table,
    errors: Table,
    comfort: Table,
    mileage: Table,
    measurements: Table,
}

impl Tables {
    fn all(&self) -> [&Table; 11] {
        [
            &self.setup,
            &self.verdicts,
            &self.road,
            &self.resonances,
            &self.wear,
            &self.attribution,
            &self.seed_check,
            &self.errors,
            &self.comfort,
            &self.mileage,
            &self.measurements,
        ]
    }
}

/// `tables/setup`: what was run (no times: the tables are deterministic).
fn setup_table(results: &Results) -> Table {
    let m = &results.study.manifest;
    let mut t = Table::new(
        "setup",
        "What was run",
        vec![
            col("item", "item", "", Format::Int),
            col("value", "value", "", Format::Auto),
            col("unit", "unit", "", Format::Int),
        ],
    );
    let text = |v: &Option<String>| match v {
        Some(s) => Cell::text(s),
        None => Cell::Missing("not recorded in the manifest".into()),
    };
    let mut rows: Vec<(String, Cell, &str)> = vec![
        ("FMU".into(), text(&m.fmu), ""),
        ("FMU model version".into(), text(&m.fmu_version), ""),
        ("FMI version".into(), text(&m.fmi_version), ""),
        ("fmpy version".into(), text(&m.fmpy_version), ""),
        (
            "qcar version (this report)".into(),
            Cell::text(crate::variables::MODEL_VERSION),
            "",
        ),
        ("road seed".into(), Cell::Num(m.seed as f64), ""),
        ("ISO 8608 road class".into(), Cell::text(&m.road_class), ""),
        ("speed".into(), Cell::Num(m.speed_mps), "m/s"),
    ];
    for record in Record::ALL {
        let road = m.roads.of(record);
        let s = analysis::settings(record);
        let n = (road.duration_s * road.rate_hz).round() as usize;
        let r = record.name();
        rows.push((
            format!("{r} record: duration"),
            Cell::Num(road.duration_s),
            "s",
        ));
        rows.push((
            format!("{r} record: sampling rate"),
            Cell::Num(road.rate_hz),
            "Hz",
        ));
        rows.push((format!("{r} record: points"), Cell::Num(n as f64), ""));
        rows.push((
            format!("{r} record: nperseg (Hann, periodic)"),
            Cell::Num(s.nperseg as f64),
            "",
        ));
        rows.push((format!("{r} record: overlap"), Cell::Num(s.overlap), ""));
        rows.push((
            format!("{r} record: averages nd"),
            Cell::Num(s.segments(n) as f64),
            "",
        ));
    }
    if let Some(road) = &m.roads.mileage {
        rows.push((
            "mileage road: duration".into(),
            Cell::Num(road.duration_s),
            "s",
        ));
    }
    rows.push((
        "cross-correlation lags, each side".into(),
        Cell::Num(analysis::MAX_LAG_S),
        "s",
    ));
    rows.push((
        "runs of the parameter study".into(),
        Cell::Num(results.runs.len() as f64),
        "",
    ));
    rows.push((
        "runs that did not finish".into(),
        Cell::Num(results.runs.iter().filter(|r| r.outcome.is_err()).count() as f64),
        "",
    ));
    rows.push((
        "mileage runs".into(),
        Cell::Num(results.mileage.len() as f64),
        "",
    ));
    for (item, value, unit) in rows {
        t.push(vec![Cell::text(item), value, Cell::text(unit)]);
    }
    t
}

/// A table in the report with its file named.
fn table_block(t: &Table) -> String {
    format!(
        "{}\n*Table: {} — `tables/{}.csv` (also `tables/{}.json`).*\n\n",
        t.to_markdown(),
        t.title,
        t.name,
        t.name
    )
}

fn figure(name: &str, caption: &str) -> String {
    format!("![{caption}](figures/{name})\n\n*Figure `figures/{name}`: {caption}*\n\n")
}

fn fx(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "n/a".into(), |v| format!("{v:.decimals$}"))
}

fn markdown(
    results: &Results,
    t: &Tables,
    m: &Measurements,
    verdicts: &[Verdict],
    seconds: f64,
) -> String {
    let man = &results.study.manifest;
    let mut s = String::new();
    s.push_str("# The paper's study, re-run: a quarter car new and after 200 000 km\n\n");
    s.push_str(&format!(
        "The seed paper (the quarter-car study this project re-runs; `docs/model.md` of the repository) simulates a quarter car with the parameters of \
         its Table 1 before (group 1) and after 200 000 km of wear (group 2, k = 0.95 spring, \
         0.83 damper, 0.70 tire), driven over a good road at 30 m/s, and reads coherence, \
         cross-correlation and transfer function from one record of 1024 points. This report \
         repeats that analysis with the project's FMU, for the paper's record and for a record \
         {} times longer, and checks each claim against the numbers.\n\n",
        fx(
            Some(man.roads.long.duration_s / man.roads.short.duration_s),
            0
        )
    ));
    s.push_str("## What was run\n\n");
    let or_unknown = |v: &Option<String>| v.clone().unwrap_or_else(|| "not recorded".into());
    s.push_str(&format!(
        "- FMU {} (model version {}, FMI {}), driven by fmpy {} in co-simulation: road height \
         and velocity as inputs, one communication step per road sample, the parameter sets as \
         start values.\n",
        or_unknown(&man.fmu),
        or_unknown(&man.fmu_version),
        or_unknown(&man.fmi_version),
        or_unknown(&man.fmpy_version)
    ));
    s.push_str(&format!(
        "- Road: ISO 8608 class {} random-phase multisine at {} m/s, seed {}; the short record is \
         the paper's {} points at 0.01 s, the long record {} points. Each record is one period \
         of its own multisine.\n",
        man.road_class,
        man.speed_mps,
        man.seed,
        (man.roads.short.duration_s * man.roads.short.rate_hz).round(),
        (man.roads.long.duration_s * man.roads.long.rate_hz).round()
    ));
    s.push_str(
        "- Parameter sets: `plausible` (the project's reading of Table 1, model.md), \
         `paper-table1` (Table 1 exactly as printed) and `linear-copy` (plausible made linear \
         about its static equilibrium: the mean damper slope in both directions, no quadratic \
         or position damper terms, spring and tire at their tangent stiffness), each as group 1 \
         and group 2.\n",
    );
    s.push_str(&format!(
        "- Spectra of road height → body acceleration: Welch, periodic Hann window, overlap 0.5; \
         256-point segments for the short record (the paper-like setting), 1024-point segments \
         for the long record. Comfort after ISO 2631-1 (Wk). Linearizations as `qcar modes`.\n\
         - Time: simulation {} (from the manifest); this report {seconds:.1} s.\n\n",
        man.elapsed_s
            .map_or_else(|| "not recorded".to_string(), |e| format!("{e:.1} s"))
    ));
    s.push_str(
        "To reproduce: `bash scripts/study.sh` (the README's main-job command); the report step \
         alone: `qcar study-report --runs out/study/runs --out out/study`. For a given seed every \
         table, figure and spectrum is the same bit for bit; only the times above change.\n\n",
    );
    s.push_str(&table_block(&t.setup));
    let failed: Vec<String> = results
        .runs
        .iter()
        .filter_map(|r| {
            r.outcome
                .as_ref()
                .err()
                .map(|e| format!("- `{}`: {e}\n", r.entry.id))
        })
        .collect();
    if !failed.is_empty() {
        s.push_str(
            "Runs the simulator could not finish (they are left out of the figures and marked \
             in the tables; a record cut short by a divergence is not analysed):\n\n",
        );
        s.extend(failed);
        s.push('\n');
    }
    let warned: Vec<String> = results
        .runs
        .iter()
        .flat_map(|r| {
            r.entry
                .warnings
                .iter()
                .map(move |w| format!("- `{}`: {w}\n", r.entry.id))
        })
        .collect();
    if !warned.is_empty() {
        s.push_str("Warnings the FMU logged:\n\n");
        s.extend(warned);
        s.push('\n');
    }

    s.push_str("## 1. Verdicts\n\n");
    let count = |l: Label| verdicts.iter().filter(|v| v.label == l).count();
    s.push_str(&format!(
        "Of {} claims, {} are confirmed, {} contradicted and {} not testable with this model. \
         Each verdict is a rule over the measured numbers (`src/study/verdicts.rs`, thresholds \
         written there); the numbers it quotes are in `tables/measurements.csv` (section 7).\n\n",
        verdicts.len(),
        count(Label::Confirmed),
        count(Label::Contradicted),
        count(Label::NotTestable)
    ));
    s.push_str(&table_block(&t.verdicts));

    s.push_str("## 2. The road (the paper's Figure 2)\n\n");
    s.push_str(&figure(
        "road.png",
        "the short road in time (top) and the PSD of the long road against the ISO 8608 line \
         Gq(f) = Gd(f/v)/v (bottom, log-log, m²/Hz)",
    ));
    s.push_str(&table_block(&t.road));

    s.push_str(
        "## 3. Road height → body acceleration (the paper's Figures 4 to 7)\n\n\
         Every figure has one panel per set (rows: plausible, paper-table1) and record (columns: \
         the paper's short record, the long record), group 1 in blue, group 2 in red. Each \
         run's spectra are in `spectra/<run id>/spectra.json` and `.csv` (the `qcar spectra` \
         format).\n\n",
    );
    s.push_str("### 3.1 Ordinary coherence (Figure 4)\n\n");
    s.push_str(&figure(
        "coherence.png",
        "ordinary coherence; dashed: the linear copy of plausible, which has no nonlinearity at \
         all",
    ));
    s.push_str(&format!(
        "In the short record the coherence of the model dips to {} near {} Hz, and so does the \
         linear copy ({} at {} Hz): with {} averages of 256 points and bins {} Hz apart the \
         estimate is biased where the response and the steep road spectrum change by a large \
         factor within one bin, so the dip says nothing about nonlinearity. In the long \
         record the dip is gone ({} in 0.5-5 Hz); what remains is the model's own nonlinearity \
         above 10 Hz (minimum {} against {} for the linear copy).\n\n",
        fx(m.get(key::COH_SHORT_MODEL), 3),
        fx(m.get(key::COH_SHORT_MODEL_HZ), 2),
        fx(m.get(key::COH_SHORT_LINEAR), 3),
        fx(m.get(key::COH_SHORT_LINEAR_HZ), 2),
        fx(m.get(key::ND_SHORT), 0),
        fx(m.get(key::BIN_SHORT), 2),
        fx(m.get(key::COH_LONG_MODEL_LF), 3),
        fx(m.get(key::COH_LONG_MODEL_HF), 3),
        fx(m.get(key::COH_LONG_LINEAR_HF), 3),
    ));
    s.push_str("### 3.2 Cross-correlation (Figure 5)\n\n");
    s.push_str(&figure(
        "xcorr.png",
        "normalized cross-correlation of road height and body acceleration (biased estimate)",
    ));
    s.push_str(&format!(
        "The road is a periodic multisine, so the correlation's decay says nothing about \
         stationarity; in the short record the biased estimator's factor 1 - τ/T also scales it \
         by {} at {} s. Table 1 as printed, nearly undamped, rings on instead of decaying.\n\n",
        fx(m.get(key::TAPER_SHORT), 2),
        analysis::MAX_LAG_S
    ));
    s.push_str("### 3.3 Transfer function |H| (Figure 6)\n\n");
    s.push_str(&figure(
        "transfer.png",
        "|H1| = |Gxy|/Gxx (solid, shaded ±1σ Bendat and Piersol random error), |H2| = \
         Gyy/|Gxy| (dashed), the linearization's |H| (thin black / grey) and the peaks the peak \
         rule accepts (circles)",
    ));
    s.push_str(&format!(
        "H1 ≤ H2 everywhere; they part where the coherence drops. The linearization's mode is \
         not where |H| of the acceleration peaks: plausible's body mode is {} Hz (|λ|/2π) while \
         |H1| peaks at {} Hz, because the acceleration response carries ω² and the base \
         excitation a numerator (section 4).\n\n",
        fx(m.get(key::BODY_MODE_HZ), 2),
        fx(m.get(key::BODY_PEAK_HZ), 2),
    ));
    s.push_str("### 3.4 Phase (Figure 7)\n\n");
    s.push_str(&figure(
        "phase.png",
        "phase of H1, unwrapped from the lowest bin",
    ));
    s.push_str("### 3.5 PSD of the body acceleration\n\n");
    s.push_str(&figure(
        "psd_body_accel.png",
        "PSD of the body acceleration",
    ));
    s.push_str("### 3.6 Time histories\n\n");
    s.push_str(&figure(
        "time_histories.png",
        &format!(
            "body acceleration, suspension travel (positive in rebound) and tire force, {}-{} s \
             of the short record",
            analysis::TRACE_WINDOW_S.0,
            analysis::TRACE_WINDOW_S.1
        ),
    ));

    s.push_str("## 4. Resonances and how wear moves them\n\n");
    s.push_str(
        "Peaks of |H1| by the spectral library's rule (local maximum with a prominence of at \
         least 3 dB, still so after the random error is taken off; half-power bandwidth Br; \
         damping estimate ζ ≈ Br/2f), next to the linearization about the static equilibrium: \
         its modal frequency |λ|/2π and damping ratio -Re λ/|λ|, and the peak of its |H|. The \
         modal frequency sits below the acceleration-FRF peak; the half-power estimate of ζ is \
         that of a single-mode displacement response and reads high for the acceleration of a \
         base-excited mode. A mode whose peak the rule does not accept is *not resolved*; the \
         band-maximum columns then give the largest |H1| within a factor 1.4 of the mode, which \
         is not a peak estimate.\n\n",
    );
    s.push_str(&table_block(&t.resonances));
    s.push_str(&format!(
        "Group 1 → group 2 on the same basis (two resolved peaks, else two band maxima). The \
         one-sigma column is the random error of both |H1| estimates; the long record's \
         frequency changes are quantized to its {} Hz bins, the linearization's are not.\n\n",
        fx(m.get(key::BIN_LONG), 4)
    ));
    s.push_str(&table_block(&t.wear));
    s.push_str(
        "Which wear does what, by the linearization of plausible, one element at a time, with \
         the ISO 2631-1 weighted rms body acceleration each linearization gives on the study's \
         ISO 8608 road (a_w² = ∫ |Wk H|² Gq df):\n\n",
    );
    s.push_str(&table_block(&t.attribution));
    s.push_str("Against the seed findings, what the paper's printed parameters give when measured (`docs/model.md`):\n\n");
    s.push_str(&table_block(&t.seed_check));

    s.push_str("## 5. Statistical errors (Bendat and Piersol)\n\n");
    s.push_str(&format!(
        "The paper quotes a bias error of 0.003 and random errors of 0.10 (one signal) and 0.118 \
         (two signals) \"for the signal of 1024 points with the sample of increment 0.01, number \
         of averaging 256\". One record of 1024 points cannot give 256 averages: that needs \
         segments of {} points. The table recomputes the figures for each reading: random error \
         of a PSD 1/√nd, of a cross-spectrum magnitude 1/(|γ|√nd), bias at a resonance \
         (1/3)(Be/Br)² with Be = 1/T of a segment for a rectangular window or 1.5·rate/nperseg \
         for Hann; the overlap-corrected column accounts for the correlation of 50 % overlapped \
         Hann segments (Welch 1967). Measured here: the long record's body peak has Br = {} Hz \
         and coherence {}.\n\n",
        fx(m.get(key::BP_LITERAL_NPERSEG), 0),
        fx(t.measured.br_long_hz, 3),
        fx(t.measured.gamma2_long, 3),
    ));
    s.push_str(&table_block(&t.errors));
    s.push_str(&format!(
        "So: 0.10 is 1/√100 = {} and 0.118 is 1/(√0.72·√100) = {}, both for 100 averages; 0.003 \
         is the bias (1/3)(Be/Br)² = {} with a rectangular window's bandwidth 1/10.24 s over a \
         1.03 Hz half-power band (Hann's bandwidth gives {}). All three belong to 100 blocks of \
         1024 points, 102 400 samples, not to the 1024-point record the paper analyses, whose \
         PSD random error is {} ({} with the overlap correction).\n\n",
        fx(m.get(key::BP_100_PSD), 3),
        fx(m.get(key::BP_100_CSD), 3),
        fx(m.get(key::BP_100_BIAS_RECT), 4),
        fx(m.get(key::BP_100_BIAS_HANN), 4),
        fx(m.get(key::PSD_ERR_SHORT), 3),
        fx(m.get(key::PSD_ERR_SHORT_EFF), 3),
    ));

    s.push_str("## 6. Ride comfort (ISO 2631-1)\n\n");
    s.push_str(
        "Frequency-weighted (Wk) rms body acceleration a_w, vibration dose value and crest \
         factor of the whole record, with the wording of ISO 2631-1 Annex C (its bands overlap; \
         every band that holds the value is named). VDV grows with the exposure time, so \
         compare it within one record length only.\n\n",
    );
    s.push_str(&table_block(&t.comfort));
    let crest = results
        .runs
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok().map(|a| a.comfort.crest_factor))
        .chain(
            results
                .mileage
                .iter()
                .filter_map(|r| r.outcome.as_ref().ok().map(|a| a.comfort.crest_factor)),
        )
        .fold(f64::NAN, f64::max);
    s.push_str(&format!(
        "The largest crest factor of all runs is {}: {} ISO 2631-1's limit of 9 for the basic \
         evaluation by a_w{}.\n\n",
        fx(Some(crest), 2),
        if crest <= 9.0 { "within" } else { "beyond" },
        if crest <= 9.0 {
            ""
        } else {
            ", so the VDV is the figure to use where it is exceeded"
        }
    ));
    if !results.mileage.is_empty() {
        s.push_str(&format!(
            "Against mileage, plausible on the mileage road ({} s), the wear law of model.md \
             (k_i falls linearly to the group 2 factors at 200 000 km):\n\n",
            man.roads.mileage.as_ref().map_or(0.0, |r| r.duration_s)
        ));
        s.push_str(&figure(
            "mileage.png",
            "a_w, rms suspension travel, rms dynamic tire load and the body mode against mileage",
        ));
        s.push_str(&table_block(&t.mileage));
    } else {
        s.push_str("The manifest holds no mileage runs.\n\n");
    }

    s.push_str("## 7. The measurements behind the verdicts\n\n");
    s.push_str(&table_block(&t.measurements));
    s
}

/// `report.md` rendered as a standalone HTML page.
fn html(markdown: &str) -> String {
    use pulldown_cmark::{html, Options, Parser};
    let mut body = String::new();
    html::push_html(&mut body, Parser::new_ext(markdown, Options::ENABLE_TABLES));
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>Quarter-car study report</title>\n<style>\n\
         body {{ font-family: sans-serif; max-width: 1700px; margin: 2em auto; padding: 0 1em; \
         line-height: 1.45; }}\n\
         table {{ border-collapse: collapse; margin: 1em 0; font-size: 0.85em; display: block; \
         overflow-x: auto; }}\n\
         th, td {{ border: 1px solid #bbb; padding: 0.25em 0.5em; vertical-align: top; }}\n\
         th {{ background: #eef; }}\n\
         img {{ max-width: 100%; }}\n\
         code {{ background: #f4f4f4; }}\n\
         </style>\n</head>\n<body>\n{body}</body>\n</html>\n"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{params::GROUP2_FACTORS, simulate, InputSeries, Inputs, Outputs, Params};
    use crate::road::RoadSpec;
    use crate::timeseries::format_number;
    use serde_json::{json, Value};
    use std::path::Path;

    fn road(duration: f64) -> (RoadSpec, crate::road::Road) {
        let spec = RoadSpec {
            duration,
            ..RoadSpec::default()
        };
        let road = spec.generate().unwrap();
        (spec, road)
    }

    fn run_csv(params: &Params, road: &crate::road::Road) -> String {
        let series = InputSeries {
            time: road.time.clone(),
            inputs: road
                .height
                .iter()
                .zip(&road.velocity)
                .map(|(&q, &v)| Inputs {
                    road_height: q,
                    road_velocity: v,
                    actuator_force: 0.0,
                })
                .collect(),
        };
        let t = simulate(params, &series).unwrap();
        let mut out = String::from("time,road_height,road_velocity");
        for name in Outputs::NAMES {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for (k, o) in t.outputs.iter().enumerate() {
            out.push_str(&format!(
                "{},{},{}",
                format_number(t.time[k]),
                format_number(road.height[k]),
                format_number(road.velocity[k])
            ));
            for v in o.values() {
                out.push(',');
                out.push_str(&format_number(v));
            }
            out.push('\n');
        }
        out
    }

    fn linear_copy() -> Params {
        let p = Params::plausible();
        let d0 = crate::model::static_equilibrium(&p).unwrap().d0;
        Params {
            x2: 2100.0,
            x3: 2100.0,
            x4: 0.0,
            x6: 0.0,
            c2: 0.0,
            c3: p.c3 + 2.0 * p.c4 * d0 + 3.0 * p.c5 * d0 * d0,
            c4: 0.0,
            c5: 0.0,
            ..p
        }
    }

    /// A small but complete runs directory: the paper's short record, a 4096-point "long"
    /// record, three mileage runs, and one run marked as failed.
    fn synthetic_runs(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        let records = [("short", 10.24), ("long", 40.96), ("mileage", 10.24)];
        let mut roads = serde_json::Map::new();
        let mut sampled = Vec::new();
        for (name, duration) in records {
            let (spec, r) = road(duration);
            let file = format!("road_{name}.csv");
            std::fs::write(dir.join(&file), r.to_csv(&spec)).unwrap();
            roads.insert(
                name.into(),
                json!({"file": file, "duration_s": duration, "rate_hz": 100.0}),
            );
            sampled.push(r);
        }
        let sets = [
            ("plausible", Params::plausible()),
            ("paper-table1", Params::paper_table1()),
            ("linear-copy", linear_copy()),
        ];
        let mut runs = Vec::new();
        for (set, base) in &sets {
            for group in [1u8, 2] {
                let k = if group == 1 { [1.0; 3] } else { GROUP2_FACTORS };
                let p = Params {
                    k1: k[0],
                    k2: k[1],
                    k3: k[2],
                    ..base.clone()
                };
                let params: Value = serde_json::from_str(&crate::paramfile::to_json(&p)).unwrap();
                for (i, record) in ["short", "long"].iter().enumerate() {
                    let id = format!("{}_g{group}_{record}", set.replace('-', "_"));
                    let mut entry = json!({"id": id, "set": set, "group": group,
                                           "record": record, "params": params});
                    if *set == "paper-table1" && group == 1 && *record == "long" {
                        entry["error"] = json!("diverged at t = 30 s (test)");
                    } else {
                        let file = format!("{id}.csv");
                        std::fs::write(dir.join(&file), run_csv(&p, &sampled[i])).unwrap();
                        entry["file"] = json!(file);
                    }
                    runs.push(entry);
                }
            }
        }
        let mut mileage = Vec::new();
        for km in [0.0, 100_000.0, 200_000.0] {
            let k = crate::model::wear_factors(km).unwrap();
            let p = Params {
                k1: k[0],
                k2: k[1],
                k3: k[2],
                ..Params::plausible()
            };
            let file = format!("mileage_{km}.csv");
            std::fs::write(dir.join(&file), run_csv(&p, &sampled[2])).unwrap();
            mileage.push(json!({"km": km, "k": k, "set": "plausible", "file": file}));
        }
        let manifest = json!({"seed": 1, "speed_mps": 30.0, "road_class": "A", "roads": roads,
                              "runs": runs, "mileage_runs": mileage, "fmpy_version": "test",
                              "elapsed_s": 1.5});
        std::fs::write(dir.join("manifest.json"), manifest.to_string()).unwrap();
    }

    fn read_tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    let name = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                    out.push((name, std::fs::read(&p).unwrap()));
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn writes_a_complete_deterministic_report_from_a_small_runs_dir() {
        let root = std::env::temp_dir().join(format!("qcar-study-report-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let runs = root.join("out/runs");
        synthetic_runs(&runs);
        let out = root.join("out");
        let opts = StudyOptions {
            runs_dir: runs.clone(),
            out_dir: out.clone(),
            threads: 2,
        };
        let summary = run(&opts).unwrap();
        assert_eq!(summary.failed_runs, 1);
        assert_eq!(summary.verdicts.len(), 19);
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for needle in [
            "## 1. Verdicts",
            "`tables/verdicts.csv`",
            "`tables/resonances.csv`",
            "`tables/errors.csv`",
            "`tables/comfort.csv`",
            "`tables/mileage.csv`",
            "figures/coherence.png",
            "paper_table1_g1_long`: diverged at t = 30 s (test)",
            "bash scripts/study.sh",
        ] {
            assert!(md.contains(needle), "report.md lacks {needle}");
        }
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        assert!(html.contains("<table>") && html.contains("<img src=\"figures/road.png\""));
        for name in [
            "road",
            "coherence",
            "xcorr",
            "transfer",
            "phase",
            "psd_body_accel",
            "time_histories",
            "mileage",
        ] {
            let png = std::fs::read(out.join(format!("figures/{name}.png"))).unwrap();
            assert_eq!(&png[..4], b"\x89PNG", "{name}");
        }
        // Every finished run has its spectra; the failed one has none.
        let spectra: Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("spectra/plausible_g1_long/spectra.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(spectra["averages"], 7);
        assert!(!out.join("spectra/paper_table1_g1_long").exists());
        let resonances = std::fs::read_to_string(out.join("tables/resonances.csv")).unwrap();
        assert!(
            resonances.contains("paper-table1,1,long,body,,"),
            "{resonances}"
        );
        // The runs directory inside the output directory is left alone, nothing is staged.
        assert!(runs.join("manifest.json").exists());
        assert!(std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with('.')));

        // Deterministic: a second run writes the same bytes, the header's times aside.
        let first: Vec<_> = read_tree(&out)
            .into_iter()
            .filter(|(n, _)| !n.starts_with("runs") && !n.starts_with("report."))
            .collect();
        run(&opts).unwrap();
        let second: Vec<_> = read_tree(&out)
            .into_iter()
            .filter(|(n, _)| !n.starts_with("runs") && !n.starts_with("report."))
            .collect();
        assert_eq!(first.len(), second.len());
        for (a, b) in first.iter().zip(&second) {
            assert!(a == b, "{} differs between runs", a.0);
        }

        let before = std::fs::read(out.join("report.md")).unwrap();
        // A broken run file: one-line error naming the file, old report untouched.
        let broken = runs.join("plausible_g2_short.csv");
        std::fs::write(&broken, "time,road_height\n0,0\n0.01,0\n").unwrap();
        let e = run(&opts).unwrap_err().to_string();
        assert!(
            e.contains("plausible_g2_short.csv") && e.contains("missing column 'body_accel'"),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1);
        assert_eq!(std::fs::read(out.join("report.md")).unwrap(), before);
        // A missing runs directory: error, no output directory created.
        let nowhere = StudyOptions {
            runs_dir: root.join("none"),
            out_dir: root.join("never"),
            threads: 1,
        };
        let e = run(&nowhere).unwrap_err().to_string();
        assert!(
            e.contains("manifest.json") && e.contains("cannot read"),
            "{e}"
        );
        assert!(!root.join("never").exists());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
