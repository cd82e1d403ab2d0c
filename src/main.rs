//! `qcar`: the project's command-line tool, a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use qcar::{model, paramfile, timeseries};

#[derive(Parser)]
#[command(
    name = "qcar",
    version,
    about = "Quarter-car ride model: simulation and analysis"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate the model natively (no FMU): one communication step per road sample, held over it.
    Simulate {
        /// Parameter file (JSON object of FMI names to numbers) or a built-in set: plausible, paper-table1.
        #[arg(long, default_value = "plausible")]
        params: String,
        /// Road CSV with columns time, road_height [, road_velocity, actuator_force].
        #[arg(long)]
        road: PathBuf,
        /// Output CSV: time and every output of the model.
        #[arg(long)]
        out: PathBuf,
    },
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate { params, road, out } => {
            let params = paramfile::load(&params)?;
            let series = timeseries::read_inputs(&road)?;
            let trajectory = model::simulate(&params, &series)
                .with_context(|| format!("simulating {}", road.display()))?;
            timeseries::write_atomically(&out, &timeseries::trajectory_csv(&trajectory))?;
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("qcar: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
