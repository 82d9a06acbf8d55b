//! `ipm study`: the push-recovery study over a grid, its files, and the chosen runs recorded
//! or published.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use tracing::info;

use ipm::models::ModelKind;
use ipm::params::Params;
use ipm::strategy::StrategySet;
use ipm::study::{self, Axis, Grid, StudyConfig};
use ipm::telemetry::direct::{publish_study, record_study, RunSelection};
use ipm::telemetry::{keys, PublisherConfig, Role, TelemetrySession};

use crate::outputs::{default_run, OutputArgs, ZenohArgs};
use crate::CliResult;

/// `ipm study` arguments.
#[derive(Args)]
pub struct StudyCommand {
    /// Output folder.
    #[arg(long, default_value = "out/study")]
    out: PathBuf,
    #[command(flatten)]
    study: StudyArgs,
    #[command(flatten)]
    telemetry: StudyTelemetryArgs,
}

/// Runs `ipm study`.
pub fn run(args: &StudyCommand) -> CliResult {
    let res = run_study(&args.out, &args.study)?;
    after_study(&args.telemetry, &res)
}

/// The study's grid, models, strategy sets and parameters (shared with `ipm all`).
#[derive(Args, Clone)]
pub struct StudyArgs {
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

impl StudyArgs {
    /// The study these arguments describe, checked (models, sets, parameters, grid).
    pub fn config(&self) -> Result<StudyConfig, Box<dyn Error>> {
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

/// Runs the study of `args` and writes its files into `out`.
pub fn run_study(out: &Path, args: &StudyArgs) -> Result<study::StudyResults, Box<dyn Error>> {
    let cfg = args.config()?;
    study::output::check_writable(out)?;
    let start = Instant::now();
    let res = study::run_study_with(&cfg, &crate::progress::Bar::new(!args.quiet))?;
    info!(
        runs = res.cases.len(),
        seconds = start.elapsed().as_secs_f64(),
        "study ran"
    );
    let files = study::output::write_study(out, &res)?;
    let figures = ipm_viewer::figures::write_figures(&out.join("figures.rrd"), &files)?;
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
        files.len() + usize::from(figures.is_some()),
        out.display()
    );
    Ok(res)
}

/// Which study runs `--record-*` and `--publish` cover.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RunsArg {
    /// The bisection's last recovered and first fallen run of every (model, strategy set).
    #[default]
    Edges,
    /// Every grid run.
    Grid,
}

/// Telemetry flags of `ipm study`.
#[derive(Args, Debug, Clone, Default)]
pub struct StudyTelemetryArgs {
    /// Recordings of the chosen runs (--record-runs).
    #[command(flatten)]
    pub out: OutputArgs,
    /// Which runs to record or publish.
    #[arg(long, value_enum, default_value_t = RunsArg::Edges)]
    pub record_runs: RunsArg,
    /// Publish the chosen runs over Zenoh (`ipm/<run>/<unit>/...`).
    #[arg(long)]
    pub publish: bool,
    /// Run id in keys and files (default: `study-<unix time>`).
    #[arg(long, value_name = "ID")]
    pub run: Option<String>,
    /// With --publish: wait up to this long (s) for a subscriber before each unit.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 2.0,
        value_parser = wait_seconds,
        allow_hyphen_values = true
    )]
    pub wait_subscriber: f64,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// `--wait-subscriber`: a number of seconds in [0, 3600] (NaN, infinities and negatives are
/// refused, not clamped).
fn wait_seconds(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    wait_duration(v).map(|_| v)
}

fn wait_duration(seconds: f64) -> Result<Duration, String> {
    if (0.0..=3600.0).contains(&seconds) {
        Ok(Duration::from_secs_f64(seconds))
    } else {
        Err(format!(
            "--wait-subscriber {seconds} s is not in [0, 3600] s"
        ))
    }
}

/// Records and/or publishes the chosen runs of a finished study.
pub fn after_study(args: &StudyTelemetryArgs, res: &study::StudyResults) -> CliResult {
    let run = args.run.clone().unwrap_or_else(|| default_run("study"));
    keys::check_chunk("run id", &run)?;
    let selection = match args.record_runs {
        RunsArg::Edges => RunSelection::Edges,
        RunsArg::Grid => RunSelection::Grid,
    };
    let mut sinks = args.out.sinks(&run)?;
    if !sinks.is_empty() {
        let recorded = record_study(res, selection, &run, &mut sinks);
        let files = sinks.finish_all();
        let samples = recorded?;
        for f in files? {
            println!(
                "study: recorded {samples} samples of run {run} into {}",
                f.display()
            );
        }
    }
    if args.publish {
        let session = TelemetrySession::open(&args.zenoh.options(), Role::Publisher)?;
        let mut cfg = PublisherConfig::new(run.clone(), "unit");
        cfg.wait_for_subscriber = wait_duration(args.wait_subscriber)?;
        let stats = publish_study(res, selection, &session, &cfg);
        session.close();
        let stats = stats?;
        println!(
            "study: published run {run}: {} samples sent, {} dropped, {} events{}{}",
            stats.samples_sent,
            stats.samples_dropped,
            stats.events_sent,
            if stats.subscriber_matched {
                ""
            } else {
                " (no subscriber matched)"
            },
            stats.confirmation()
        );
    }
    Ok(())
}
