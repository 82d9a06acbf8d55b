//! `ipm cosim`: a co-simulation of FMUs connected by a connection file, its result CSV and its
//! recordings.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use clap::Args;

use ipm::telemetry::keys;
use ipm_fmu::cosim::{run_system_recorded, Recording, StreamWiring, SystemSpec};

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
/// cut short (failure or signal) stay recorded like a finished run's.
fn cosim_command(system: &Path, out: &Path, telemetry: &CosimTelemetryArgs) -> CliResult {
    let run = telemetry.run_id()?;
    let stop = stop_flag()?;
    let mut spec = SystemSpec::read(system)?;
    spec.stream = telemetry.stream(&run);
    run_and_record(&spec, out, &telemetry.out, &run, Some(&stop))
}

/// Runs `spec` with its result CSV at `csv`, recording every communication point as it steps
/// into the files `recordings` names (run id `run`); prints what was written. A run that failed
/// before its first communication point leaves no recording behind.
pub fn run_and_record(
    spec: &SystemSpec,
    csv: &Path,
    recordings: &OutputArgs,
    run: &str,
    stop: Option<&AtomicBool>,
) -> CliResult {
    let mut sinks = if recordings.any() {
        Some(recordings.sinks(run)?)
    } else {
        None
    };
    let mut recording = sinks.as_mut().map(|s| Recording::new(s, run));
    // The FMUs are extracted below the system's temporary folder (TMPDIR) and removed at the end.
    let res = run_system_recorded(spec, csv, &std::env::temp_dir(), stop, recording.as_mut());
    let (samples, failed) = recording.map_or((0, None), Recording::finish);
    if let Some(mut sinks) = sinks {
        let files = sinks.finish_all();
        if samples == 0 {
            // Nothing was recorded: no empty files left behind.
            for f in files.iter().flatten() {
                let _ = std::fs::remove_file(f);
            }
        } else {
            for f in files? {
                println!(
                    "cosim: recorded {samples} communication points into {}",
                    f.display()
                );
            }
        }
        if let Some(e) = failed {
            eprintln!("error: the recording stopped at {samples} communication points: {e}");
        }
    }
    let res = res?;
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
    /// The run id (`--run`, else `cosim-<unix time>`), checked.
    pub fn run_id(&self) -> Result<String, Box<dyn Error>> {
        let run = self.run.clone().unwrap_or_else(|| default_run("cosim"));
        keys::check_chunk("run id", &run)?;
        Ok(run)
    }

    /// The wiring `--publish` asks for (`None` without it).
    pub fn stream(&self, run: &str) -> Option<StreamWiring> {
        self.publish.then(|| StreamWiring {
            endpoint: self.publish_to.clone(),
            run: run.to_string(),
        })
    }
}
