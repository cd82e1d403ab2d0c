//! The paper's study as a report (`qcar study-report`): the runs directory that
//! `scripts/study.py` writes (the FMU driven by fmpy) is read, analysed with the spectral and
//! comfort libraries, and written as `report.md` / `report.html` with figures, tables and
//! per-run spectra.
//!
//! The pipeline, one module per step:
//! - [`manifest`]: what was run (`manifest.json`), checked;
//! - [`data`]: the time-series CSVs;
//! - [`analysis`]: per run the spectra road height -> body acceleration, comfort and rms values;
//!   the road's PSD; the mileage sweep; [`linear`]: each set's modes and linear |H|;
//! - [`resonance`], [`bendat`], [`ride`], [`road`]: the tables of resonances and wear, of the
//!   statistical errors, of comfort and of the road ([`tables`] is the table type: CSV, JSON and
//!   Markdown from the same cells);
//! - [`measure`]: the numbers the verdicts use; [`verdicts`]: the paper's claims, one rule each;
//! - [`plot`], [`figures`]: the PNG figures; [`report`]: the Markdown and HTML, written all or
//!   nothing by [`output`]; [`cli`]: the arguments.

pub mod analysis;
pub mod bendat;
pub mod cli;
pub mod data;
pub mod figures;
pub mod linear;
pub mod manifest;
pub mod measure;
pub mod output;
pub mod plot;
pub mod report;
pub mod resonance;
pub mod ride;
pub mod road;
pub mod tables;
pub mod verdicts;

pub use report::{run, StudyOptions, StudySummary};

/// What can go wrong. Each message is one line and names the file.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A bad runs directory: manifest, road or run file.
    #[error("{0}")]
    Input(String),
    /// Rendering or writing the report failed (the output directory was left as it was).
    #[error("{0}")]
    Output(String),
}
