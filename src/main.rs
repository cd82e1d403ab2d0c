//! `qcar`: the project's command-line tool, a thin layer over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use qcar::control::{self, ClosedLoop, Coupling, Skyhook};
use qcar::road::{RoadEvent, RoadSpec};
use qcar::{model, modes, paramfile, ride, timeseries};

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
        /// Output CSV: time and every output of the model (and actuator_force with --controller).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        control: ControlArgs,
    },
    /// Generate an ISO 8608 road (random-phase multisine) as a time signal at a given speed.
    Road(RoadArgs),
    /// Linearize about the static equilibrium: modes, damping, mode shapes, A B C D matrices.
    Modes {
        /// Parameter file or built-in set name.
        #[arg(long, default_value = "plausible")]
        params: String,
        /// Also write the result as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Ride metrics of a run CSV (time, body_accel, susp_travel, tire_force): ISO 2631-1 Wk rms,
    /// VDV, crest factor, rms stroke, dynamic tire load, lift-off share, modes; JSON on stdout.
    Metrics {
        /// Run CSV, as written by `qcar simulate` or an FMU run.
        run: PathBuf,
        /// The parameters the run was made with (file or set name), for the static load and modes.
        #[arg(long, default_value = "plausible")]
        params: String,
    },
    /// Spectral analysis of a time series (docs/guide/spectra.md).
    Spectra(qcar::spectral::cli::SpectraArgs),
    /// Diagnose a recording against the model: where they disagree, which physics is missing, an improved model (docs/guide/diagnose.md).
    Diagnose(qcar::diagnosis::cli::DiagnoseArgs),
    /// The study's report from a runs directory: report.md/html, figures, tables, spectra.
    StudyReport(qcar::study::cli::StudyReportArgs),
}

/// `qcar simulate --controller skyhook`: the SkyhookController's law closing the loop through
/// `actuator_force`, sampled every control step as a co-simulation master does (src/control.rs).
#[derive(clap::Args)]
struct ControlArgs {
    /// Close the loop with this controller (skyhook: actuator_force = clamp(-c_sky*body_vel +
    /// c_ground*wheel_vel, -force_max, force_max), the SkyhookController FMU's law).
    #[arg(long, value_enum)]
    controller: Option<ControllerKind>,
    /// Skyhook damping [N s/m], the FMU's c_sky [default: 2500].
    #[arg(long, allow_negative_numbers = true)]
    c_sky: Option<f64>,
    /// Groundhook damping [N s/m], the FMU's c_ground [default: 0].
    #[arg(long, allow_negative_numbers = true)]
    c_ground: Option<f64>,
    /// Actuator force limit [N], the FMU's force.max [default: 2000].
    #[arg(long, allow_negative_numbers = true)]
    force_max: Option<f64>,
    /// How controller and car exchange values: gauss-seidel (the force over a control step is
    /// the law of the outputs at its start) or jacobi (of the outputs one control step earlier,
    /// as FMUs stepped in parallel see them) [default: gauss-seidel].
    #[arg(long, value_enum)]
    coupling: Option<CouplingKind>,
    /// Control steps per road interval: the controller samples the car this many times per road
    /// sample (a finer step approaches the continuous closed loop) [default: 1].
    #[arg(long)]
    control_substeps: Option<usize>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ControllerKind {
    Skyhook,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum CouplingKind {
    GaussSeidel,
    Jacobi,
}

impl ControlArgs {
    /// The closed loop asked for, if any; bad values (or controller options without
    /// `--controller`) are refused before anything runs.
    fn closed_loop(&self) -> anyhow::Result<Option<ClosedLoop>> {
        let Some(ControllerKind::Skyhook) = self.controller else {
            let given = [
                ("--c-sky", self.c_sky.is_some()),
                ("--c-ground", self.c_ground.is_some()),
                ("--force-max", self.force_max.is_some()),
                ("--coupling", self.coupling.is_some()),
                ("--control-substeps", self.control_substeps.is_some()),
            ];
            if let Some((name, _)) = given.iter().find(|(_, given)| *given) {
                anyhow::bail!("{name} needs --controller skyhook");
            }
            return Ok(None);
        };
        let d = Skyhook::DEFAULT;
        let law = Skyhook {
            c_sky: self.c_sky.unwrap_or(d.c_sky),
            c_ground: self.c_ground.unwrap_or(d.c_ground),
            force_max: self.force_max.unwrap_or(d.force_max),
        };
        law.validate().map_err(anyhow::Error::msg)?;
        let substeps = self.control_substeps.unwrap_or(1);
        if !(1..=qcar::control::MAX_CONTROL_SUBSTEPS).contains(&substeps) {
            anyhow::bail!(
                "--control-substeps must be from 1 to {}, got {substeps}",
                qcar::control::MAX_CONTROL_SUBSTEPS
            );
        }
        Ok(Some(ClosedLoop {
            law,
            coupling: match self.coupling.unwrap_or(CouplingKind::GaussSeidel) {
                CouplingKind::GaussSeidel => Coupling::GaussSeidel,
                CouplingKind::Jacobi => Coupling::Jacobi,
            },
            substeps,
        }))
    }
}

#[derive(clap::Args)]
struct RoadArgs {
    /// ISO 8608 class, A (very good) to H (very poor); geometric-mean Gd(n0), waviness 2.
    #[arg(long, default_value = "A")]
    class: char,
    /// Vehicle speed [m/s].
    #[arg(long, default_value_t = 30.0)]
    speed: f64,
    /// Record length [s]; the lines are spaced 1/duration so the road is periodic over it.
    #[arg(long, default_value_t = 10.24)]
    duration: f64,
    /// Sampling rate [Hz].
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
    /// Seed of the random phases.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Lowest line frequency [Hz].
    #[arg(long, default_value_t = 0.1)]
    f_min: f64,
    /// Highest line frequency [Hz] (lines stay strictly below Nyquist).
    #[arg(long, default_value_t = 50.0)]
    f_max: f64,
    /// Fade-in time from 0 [s] (half-cosine ramp).
    #[arg(long, default_value_t = 1.0)]
    fade: f64,
    /// A raised-cosine bump HEIGHT,LENGTH,POSITION in metres (repeatable).
    #[arg(long, value_parser = parse_event)]
    bump: Vec<RoadEvent>,
    /// A raised-cosine pothole DEPTH,LENGTH,POSITION in metres (repeatable; depth > 0).
    #[arg(long, value_parser = parse_event)]
    pothole: Vec<RoadEvent>,
    /// Output CSV (time, road_height, road_velocity).
    #[arg(long)]
    out: PathBuf,
}

fn parse_event(text: &str) -> Result<RoadEvent, String> {
    let parts: Vec<f64> = text
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
        })
        .collect::<Result<_, _>>()?;
    match parts[..] {
        [height, length, position] => Ok(RoadEvent {
            height,
            length,
            position,
        }),
        _ => Err(format!("expected HEIGHT,LENGTH,POSITION, got '{text}'")),
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate {
            params,
            road,
            out,
            control,
        } => {
            let closed_loop = control.closed_loop()?;
            let params = paramfile::load(&params)?;
            let series = timeseries::read_inputs(&road)?;
            let text = match closed_loop {
                None => {
                    let trajectory = model::simulate(&params, &series)
                        .with_context(|| format!("simulating {}", road.display()))?;
                    timeseries::trajectory_csv(&trajectory)
                }
                Some(closed_loop) => {
                    let run = control::simulate(&params, &series, &closed_loop)
                        .with_context(|| format!("simulating {}", road.display()))?;
                    control::csv(&run)
                }
            };
            timeseries::write_atomically(&out, &text)?;
        }
        Command::Road(args) => {
            let spec = RoadSpec {
                class: args.class,
                speed: args.speed,
                duration: args.duration,
                rate: args.rate,
                seed: args.seed,
                f_min: args.f_min,
                f_max: args.f_max,
                fade: args.fade,
                events: RoadEvent::bumps_and_potholes(&args.bump, &args.pothole),
            };
            let road = spec.generate()?;
            timeseries::write_atomically(&args.out, &road.to_csv(&spec))?;
        }
        Command::Modes { params, json } => {
            let params = paramfile::load(&params)?;
            let text = modes::modes_text(&params)?;
            if let Some(path) = json {
                let value = modes::modes_json(&params)?;
                timeseries::write_atomically(
                    &path,
                    &format!("{}\n", serde_json::to_string_pretty(&value)?),
                )?;
            }
            print!("{text}");
        }
        Command::Metrics { run, params } => {
            let params = paramfile::load(&params)?;
            let c = timeseries::read_columns(&run, &ride::RUN_COLUMNS)?;
            let m =
                ride::ride_metrics(&params, c.rate_hz, &c.values[0], &c.values[1], &c.values[2])?;
            println!("{}", serde_json::to_string_pretty(&m.to_json())?);
        }
        Command::Spectra(args) => args.run()?,
        Command::Diagnose(args) => args.run()?,
        Command::StudyReport(args) => args.run()?,
    }
    Ok(())
}

/// `qcar diagnose` simulates the model hundreds of times, each run into fresh vectors of a few
/// megabytes. glibc hands such blocks back to the system when they are freed and the next run
/// faults in zeroed pages again: a tenth of a diagnosis's time. Freed memory stays in the
/// process instead (blocks up to 32 MiB from the heap, no trimming below 1 GiB free).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() {
    // SAFETY: mallopt only sets allocator parameters; it is called before any other thread runs.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() {}

fn main() -> ExitCode {
    keep_freed_memory();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // Usage errors in one line, as every other error: clap's first line names the argument.
            let text = e.to_string();
            eprintln!(
                "qcar: {}",
                text.lines().next().unwrap_or("error: invalid arguments")
            );
            return ExitCode::from(2);
        }
        Err(e) => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("qcar: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
