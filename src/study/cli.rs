//! The `qcar study-report` command-line arguments (the subcommand itself lives in `src/main.rs`).

use std::path::PathBuf;

use super::report::{self, StudyOptions};

/// The study's report: reads the runs directory written by `scripts/study.py` (manifest.json,
/// road and run CSVs) and writes report.md, report.html, figures/, tables/ and spectra/ into
/// the output directory.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyReportArgs {
    /// Runs directory holding manifest.json.
    #[arg(long, value_name = "DIR", default_value = "out/study/runs")]
    pub runs: PathBuf,
    /// Output directory (report.md, report.html, figures/, tables/, spectra/ are replaced;
    /// anything else in it is left alone).
    #[arg(long, value_name = "DIR", default_value = "out/study")]
    pub out: PathBuf,
    /// Worker threads for reading and analysing the runs.
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub threads: usize,
}

impl StudyReportArgs {
    /// Writes the report and prints a short summary.
    pub fn run(self) -> anyhow::Result<()> {
        let summary = report::run(&StudyOptions {
            runs_dir: self.runs,
            out_dir: self.out,
            threads: self.threads.max(1),
        })?;
        for (claim, label) in &summary.verdicts {
            println!("  {:<13} {claim}", label.text());
        }
        println!(
            "study-report: wrote {} ({} files, {} runs without data) in {:.1} s",
            summary.report.display(),
            summary.files,
            summary.failed_runs,
            summary.seconds
        );
        Ok(())
    }
}
