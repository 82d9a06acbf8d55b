//! The `ipm` command: one small function per subcommand over library calls.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use tracing::info;

use ipm::models::ModelKind;
use ipm::params::{Params, PARAMS};
use ipm::strategy::StrategySet;
use ipm::study::{self, Axis, Grid, StudyConfig};

#[derive(Parser)]
#[command(
    name = "ipm",
    version,
    about = "Inverted-pendulum balance models, push-recovery study and FMUs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Everything: every FMU into OUT/fmu, the study into OUT/study (with its edge runs recorded
    /// to MCAP and Rerun), the walking co-simulation example into OUT/cosim.
    All {
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        study: StudyArgs,
    },
    /// Run the push-recovery study (every model and strategy set over the paper's grid).
    Study {
        /// Output folder.
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
        #[command(flatten)]
        study: StudyArgs,
        #[cfg(feature = "telemetry")]
        #[command(flatten)]
        telemetry: ipm::telemetry::cli::StudyTelemetryArgs,
    },
    /// Build the FMU library and package one .fmu per balance model.
    Fmu {
        /// Output folder.
        #[arg(long, default_value = "out/fmu")]
        out: PathBuf,
    },
    /// Run a co-simulation of FMUs connected by a connection file (see `ipm::cosim::connections`).
    Cosim {
        /// The connection file.
        system: PathBuf,
        /// Result CSV.
        #[arg(long, default_value = "out/cosim/results.csv")]
        out: PathBuf,
        #[cfg(feature = "telemetry")]
        #[command(flatten)]
        telemetry: ipm::telemetry::cli::CosimTelemetryArgs,
    },
    /// Record telemetry from Zenoh into MCAP and Rerun files (or salvage a crashed MCAP).
    #[cfg(feature = "telemetry")]
    Record(ipm::telemetry::cli::RecordArgs),
    /// List every parameter with its default, range and meaning.
    Params,
}

#[derive(Args, Clone)]
struct StudyArgs {
    /// Models to run (comma separated; the default lists every model).
    #[arg(
        long,
        value_delimiter = ',',
        default_values_t = ModelKind::ALL.map(|k| k.name().to_string())
    )]
    models: Vec<String>,
    /// Strategy sets (comma separated, e.g. ankle,ankle+hip); default: every set each model has.
    #[arg(long, value_delimiter = ',')]
    strategies: Vec<String>,
    /// Smallest initial COM position, m.
    #[arg(long, default_value_t = -0.2, allow_hyphen_values = true)]
    x0_min: f64,
    /// Largest initial COM position, m.
    #[arg(long, default_value_t = 0.2, allow_hyphen_values = true)]
    x0_max: f64,
    /// Step of the initial COM position, m.
    #[arg(long, default_value_t = 0.02, allow_hyphen_values = true)]
    x0_step: f64,
    /// Smallest initial COM velocity, m/s.
    #[arg(long, default_value_t = -0.5, allow_hyphen_values = true)]
    xdot0_min: f64,
    /// Largest initial COM velocity, m/s.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    xdot0_max: f64,
    /// Step of the initial COM velocity, m/s.
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    xdot0_step: f64,
    /// Parameter override NAME=VALUE (repeatable; names as in `ipm params`, group prefix optional).
    #[arg(
        long = "param",
        short = 'p',
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    params: Vec<String>,
    /// Shortcut for --param robot.zc=VALUE (COM height, m).
    #[arg(long, allow_hyphen_values = true)]
    zc: Option<f64>,
    /// Shortcut for --param robot.foot_length=VALUE (m).
    #[arg(long, allow_hyphen_values = true)]
    foot_length: Option<f64>,
    /// Shortcut for --param limits.tau_max=VALUE (N m).
    #[arg(long, allow_hyphen_values = true)]
    tau_max: Option<f64>,
    /// Bisection bracket for the largest recoverable velocity, m/s.
    #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
    tolerance: f64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

type CliResult = Result<(), Box<dyn std::error::Error>>;

/// The study's progress as a bar on stderr (drawn only when stderr is a terminal).
struct Bar(indicatif::ProgressBar);

impl Bar {
    fn new(show: bool) -> Self {
        if !show {
            return Bar(indicatif::ProgressBar::hidden());
        }
        let bar = indicatif::ProgressBar::new(0);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} study [{bar:40}] {pos}/{len} runs ({eta} left)",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Bar(bar)
    }
}

impl study::Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
    }
    fn advance(&self) {
        self.0.inc(1);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl StudyArgs {
    fn config(&self) -> Result<StudyConfig, Box<dyn std::error::Error>> {
        let models = self
            .models
            .iter()
            .map(|m| m.parse::<ModelKind>())
            .collect::<Result<Vec<_>, _>>()?;
        let sets = if self.strategies.is_empty() {
            None
        } else {
            Some(
                self.strategies
                    .iter()
                    .map(|s| s.parse::<StrategySet>())
                    .collect::<Result<Vec<_>, _>>()?,
            )
        };
        let mut params = Params::default();
        for o in &self.params {
            params.apply_override(o)?;
        }
        for (name, v) in [
            ("robot.zc", self.zc),
            ("robot.foot_length", self.foot_length),
            ("limits.tau_max", self.tau_max),
        ] {
            if let Some(v) = v {
                params.set(name, v)?;
            }
        }
        params.validate()?;
        let grid = Grid {
            x0: Axis::new("x0", self.x0_min, self.x0_max, self.x0_step)?,
            xd0: Axis::new("xdot0", self.xdot0_min, self.xdot0_max, self.xdot0_step)?,
        };
        let cfg = StudyConfig {
            models,
            sets,
            grid,
            params,
            bisection_tol: self.tolerance,
        };
        cfg.combos()?;
        Ok(cfg)
    }
}

fn run_study(
    out: &Path,
    args: &StudyArgs,
) -> Result<study::StudyResults, Box<dyn std::error::Error>> {
    let cfg = args.config()?;
    study::output::check_writable(out)?;
    let start = Instant::now();
    let res = study::run_study_with(&cfg, &Bar::new(!args.quiet))?;
    info!(
        runs = res.cases.len(),
        seconds = start.elapsed().as_secs_f64(),
        "study ran"
    );
    let files = study::output::write_study(out, &res)?;
    for c in &res.combos {
        info!(
            "{:8} {:18} recovered {:3}/{} v_max(x0=0) {:>8} theory {:.4}",
            c.model.to_string(),
            c.set.to_string(),
            c.recovered,
            c.total,
            c.bisection
                .estimate()
                .map_or("-".into(), |v| format!("{v:.4}")),
            c.bisection.theory
        );
    }
    println!(
        "study: {} runs, {} files in {}",
        res.cases.len(),
        files.len(),
        out.display()
    );
    Ok(res)
}

fn run_fmu(out: &Path) -> CliResult {
    // Checked before the (long) build; the message says what was being written.
    study::output::check_writable(out).map_err(|e| match e {
        study::output::OutputError::Io { path, source } => {
            format!("cannot write the FMUs into {}: {source}", path.display())
        }
        other => other.to_string(),
    })?;
    let files = ipm::fmu_package::build_and_package(out)?;
    for f in &files {
        println!("fmu: {}", f.display());
    }
    Ok(())
}

fn run_cosim(
    system: &Path,
    out: &Path,
    stream: Option<ipm::cosim::StreamWiring>,
    stop: Option<&std::sync::atomic::AtomicBool>,
) -> CliResult {
    let mut spec = ipm::cosim::SystemSpec::read(system)?;
    spec.stream = stream;
    // The FMUs are extracted below the system's temporary folder (TMPDIR) and removed at the end.
    let res = ipm::cosim::run_system_with(&spec, out, &std::env::temp_dir(), stop)?;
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

/// `ipm cosim` with its recordings: SIGINT/SIGTERM end the run cleanly, and the rows of a run
/// cut short (failure or signal) are recorded like a finished run's before the error is given.
#[cfg(feature = "telemetry")]
fn cosim_command(
    system: &Path,
    out: &Path,
    telemetry: &ipm::telemetry::cli::CosimTelemetryArgs,
) -> CliResult {
    let stream = telemetry.stream()?;
    let stop = ipm::telemetry::cli::stop_flag()?;
    let res = run_cosim(system, out, stream, Some(&stop));
    let kept = |e: &(dyn std::error::Error + 'static)| {
        e.downcast_ref::<ipm::cosim::CosimError>()
            .and_then(|e| e.kept())
            .is_some()
    };
    match &res {
        Ok(()) => ipm::telemetry::cli::after_cosim(telemetry, out)?,
        Err(e) if kept(e.as_ref()) => {
            if let Err(r) = ipm::telemetry::cli::after_cosim(telemetry, out) {
                eprintln!("error: recording the rows kept: {r}");
            }
        }
        Err(_) => {}
    }
    res
}

/// The main job's recordings are regenerated like its other outputs: an old one is replaced
/// (the recorders themselves never overwrite, so it is removed first).
#[cfg(feature = "telemetry")]
fn fresh(path: PathBuf) -> Result<Option<PathBuf>, Box<dyn std::error::Error>> {
    match std::fs::remove_file(&path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("cannot replace {}: {e}", path.display()).into()),
    }
    Ok(Some(path))
}

/// Main job: the bisection's edge runs of every (model, set) into OUT/study/edges.{mcap,rrd}.
#[cfg(feature = "telemetry")]
fn record_study_edges(out: &Path, res: &study::StudyResults) -> CliResult {
    let dir = out.join("study");
    let args = ipm::telemetry::cli::StudyTelemetryArgs {
        out: ipm::telemetry::cli::OutputArgs {
            mcap: fresh(dir.join("edges.mcap"))?,
            rrd: fresh(dir.join("edges.rrd"))?,
            rerun_connect: None,
        },
        run: Some("study".into()),
        ..Default::default()
    };
    ipm::telemetry::cli::after_study(&args, res)
}

#[cfg(not(feature = "telemetry"))]
fn record_study_edges(_: &Path, _: &study::StudyResults) -> CliResult {
    Ok(())
}

/// Main job: the shipped walking co-simulation (WalkingEngine.fmu on two LIPPFM.fmu) on the
/// FMUs just packaged into OUT/fmu, results into OUT/cosim.
fn run_walking_example(out: &Path) -> CliResult {
    const SYSTEM: &str = include_str!("../../examples/cosim/walking_lippfm.txt");
    let dir = out.join("cosim");
    let mut spec =
        ipm::cosim::SystemSpec::parse(SYSTEM, &dir, "examples/cosim/walking_lippfm.txt")?;
    for (_, path) in &mut spec.fmus {
        if let Some(name) = path.file_name() {
            *path = out.join("fmu").join(name);
        }
    }
    let csv = dir.join("walking_lippfm.csv");
    let res = ipm::cosim::run_system(&spec, &csv, &std::env::temp_dir())?;
    println!(
        "cosim: {} steps of the walking example in {}",
        res.steps,
        res.csv.display()
    );
    #[cfg(feature = "telemetry")]
    {
        let args = ipm::telemetry::cli::CosimTelemetryArgs {
            out: ipm::telemetry::cli::OutputArgs {
                mcap: fresh(dir.join("walking_lippfm.mcap"))?,
                rrd: fresh(dir.join("walking_lippfm.rrd"))?,
                rerun_connect: None,
            },
            run: Some("walking".into()),
            publish: false,
            publish_to: String::new(),
        };
        ipm::telemetry::cli::after_cosim(&args, &csv)?;
    }
    Ok(())
}

fn list_params() -> CliResult {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let written = (|| -> std::io::Result<()> {
        writeln!(
            out,
            "{:28} {:>10} {:8} {:>22}  meaning",
            "name", "default", "unit", "range"
        )?;
        for s in PARAMS {
            let low = match s.lower {
                ipm::params::Lower::Inclusive => "[",
                ipm::params::Lower::Exclusive => "(",
            };
            writeln!(
                out,
                "{:28} {:>10} {:8} {:>22}  {}",
                s.name,
                s.default,
                s.unit,
                format!("{low}{}, {}]", s.min, s.max),
                s.description
            )?;
        }
        out.flush()
    })();
    match written {
        // A reader that stopped early (`ipm params | head`) is not an error.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn main() -> ExitCode {
    // Colour only on a terminal, and never with NO_COLOR set (https://no-color.org).
    let colour = std::io::IsTerminal::is_terminal(&std::io::stderr())
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::All { out, study } => {
            // Validate the study arguments before the (long) FMU build.
            match study.config() {
                Err(e) => Err(e),
                Ok(_) => run_fmu(&out.join("fmu"))
                    .and_then(|_| run_study(&out.join("study"), study))
                    .and_then(|res| record_study_edges(out, &res))
                    .and_then(|_| run_walking_example(out)),
            }
        }
        Command::Study {
            out,
            study,
            #[cfg(feature = "telemetry")]
            telemetry,
        } => {
            let res = run_study(out, study);
            #[cfg(feature = "telemetry")]
            let res = res.and_then(|r| ipm::telemetry::cli::after_study(telemetry, &r).map(|_| r));
            res.map(|_| ())
        }
        Command::Fmu { out } => run_fmu(out),
        Command::Cosim {
            system,
            out,
            #[cfg(feature = "telemetry")]
            telemetry,
        } => {
            #[cfg(feature = "telemetry")]
            let res = cosim_command(system, out, telemetry);
            #[cfg(not(feature = "telemetry"))]
            let res = run_cosim(system, out, None, None);
            res
        }
        #[cfg(feature = "telemetry")]
        Command::Record(args) => ipm::telemetry::cli::record(args),
        Command::Params => list_params(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
