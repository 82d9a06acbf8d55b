//! `ipm cosim`: a co-simulation of FMUs connected by a connection file, its result CSV and its
//! recordings.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use clap::Args;

use ipm::telemetry::direct::record_cosim_csv;
use ipm::telemetry::keys;
use ipm_fmu::cosim::{CosimError, StreamWiring, SystemSpec};

use crate::outputs::{default_run, stop_flag, OutputArgs};
use crate::CliResult;

/// `ipm cosim` arguments.
#[derive(Args)]
pub struct CosimArgs {
    /// The connection file.
    system: PathBuf,
    /// Result CSV.
    #[arg(long, default_value = "out/cosim/results.csv")]
    out: PathBuf,
    #[command(flatten)]
    telemetry: CosimTelemetryArgs,
}

/// Runs `ipm cosim`.
pub fn run(args: &CosimArgs) -> CliResult {
    cosim_command(&args.system, &args.out, &args.telemetry)
}

/// `ipm cosim` with its recordings: SIGINT/SIGTERM end the run cleanly, and the rows of a run
/// cut short (failure or signal) are recorded like a finished run's before the error is given.
fn cosim_command(system: &Path, out: &Path, telemetry: &CosimTelemetryArgs) -> CliResult {
    let stream = telemetry.stream()?;
    let stop = stop_flag()?;
    let res = run_cosim(system, out, stream, Some(&stop));
    let kept = |e: &(dyn Error + 'static)| {
        e.downcast_ref::<CosimError>()
            .and_then(|e| e.kept())
            .is_some()
    };
    match &res {
        Ok(()) => after_cosim(telemetry, out)?,
        Err(e) if kept(e.as_ref()) => {
            if let Err(r) = after_cosim(telemetry, out) {
                eprintln!("error: recording the rows kept: {r}");
            }
        }
        Err(_) => {}
    }
    res
}

fn run_cosim(
    system: &Path,
    out: &Path,
    stream: Option<StreamWiring>,
    stop: Option<&AtomicBool>,
) -> CliResult {
    let mut spec = SystemSpec::read(system)?;
    spec.stream = stream;
    // The FMUs are extracted below the system's temporary folder (TMPDIR) and removed at the end.
    let res = ipm_fmu::cosim::run_system_with(&spec, out, &std::env::temp_dir(), stop)?;
    println!(
        "cosim: {} steps to t = {} s, {} columns in {}{}",
        res.steps,
        res.end_time,
        res.columns.len(),
        res.csv.display(),
        res.stopped_by
            .map_or(String::new(), |s| format!(" (stopped by {s})"))
    );
    Ok(())
}

/// Telemetry flags of `ipm cosim`.
#[derive(Args, Debug, Clone, Default)]
pub struct CosimTelemetryArgs {
    /// Recordings of every communication point.
    #[command(flatten)]
    pub out: OutputArgs,
    /// Run id in keys and files (default: `cosim-<unix time>`).
    #[arg(long = "run", value_name = "ID")]
    pub run: Option<String>,
    /// Stream live while running: every FMU with ipm's telemetry parameters publishes each
    /// step (`telemetry.enabled`, its instance name as unit) to --publish-to.
    #[arg(long)]
    pub publish: bool,
    /// Where the FMUs publish (an `ipm record` listening there).
    #[arg(
        long,
        value_name = "ENDPOINT",
        default_value = "tcp/127.0.0.1:7447",
        requires = "publish"
    )]
    pub publish_to: String,
}

impl CosimTelemetryArgs {
    /// The wiring `--publish` asks for (`None` without it); checks the run id.
    pub fn stream(&self) -> Result<Option<StreamWiring>, Box<dyn Error>> {
        if !self.publish {
            return Ok(None);
        }
        let run = self.run.clone().unwrap_or_else(|| default_run("cosim"));
        keys::check_chunk("run id", &run)?;
        Ok(Some(StreamWiring {
            endpoint: self.publish_to.clone(),
            run,
        }))
    }
}

/// Records a co-simulation's result CSV (of a finished run, or the rows a run cut short kept).
pub fn after_cosim(args: &CosimTelemetryArgs, csv: &Path) -> CliResult {
    if !args.out.any() {
        return Ok(());
    }
    let run = args.run.clone().unwrap_or_else(|| default_run("cosim"));
    keys::check_chunk("run id", &run)?;
    let mut sinks = args.out.sinks(&run)?;
    let recorded = record_cosim_csv(csv, &run, &mut sinks);
    let files = sinks.finish_all();
    let samples = recorded?;
    for f in files? {
        println!(
            "cosim: recorded {samples} communication points into {}",
            f.display()
        );
    }
    Ok(())
}
