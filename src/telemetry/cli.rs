//! Command-line glue for `ipm record` and the `--record-*` / `--publish` flags of `ipm study`
//! and `ipm cosim`: clap argument groups and one function per use, so the `ipm` binary only
//! forwards to them.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use clap::{Args, ValueEnum};

use super::direct::{publish_study, record_cosim_csv, record_study, RunSelection};
use super::mcap_sink::McapSink;
use super::publisher::PublisherConfig;
use super::recorder::{Recorder, RecorderConfig};
use super::recover::{default_output, recover_mcap};
use super::rrd_sink::RrdSink;
use super::session::{Role, TelemetrySession, ZenohOptions};
use super::sink::Sinks;
use crate::study::StudyResults;

type CliResult = Result<(), Box<dyn Error>>;

/// Zenoh endpoints and config file.
#[derive(Args, Debug, Clone, Default)]
pub struct ZenohArgs {
    /// Zenoh JSON5 config file to start from (routers, other transports, access control).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Listen on this endpoint, e.g. tcp/127.0.0.1:7447 (repeatable; replaces the default).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Connect to this endpoint, e.g. tcp/192.168.1.10:7447 (repeatable; replaces the default).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
}

impl ZenohArgs {
    /// As session options.
    pub fn options(&self) -> ZenohOptions {
        ZenohOptions {
            config_file: self.zenoh_config.clone(),
            listen: self.listen.clone(),
            connect: self.connect.clone(),
        }
    }
}

/// Where a command's recordings go: the same flags on `ipm study`, `ipm cosim` and `ipm record`
/// (the earlier `--record-mcap`/`--record-rrd` still work as hidden aliases).
#[derive(Args, Debug, Clone, Default)]
pub struct OutputArgs {
    /// MCAP file to write (for Foxglove, PlotJuggler; a numbered name if it exists).
    #[arg(long, alias = "record-mcap", value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Rerun .rrd file to write (a numbered name if it exists).
    #[arg(long, alias = "record-rrd", value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Also stream to a running Rerun viewer (default URL: the viewer on this machine,
    /// rerun+http://127.0.0.1:9876/proxy; start it with `rerun`).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = super::rrd_sink::DEFAULT_VIEWER_URL)]
    pub rerun_connect: Option<String>,
}

impl OutputArgs {
    /// Whether any recording was asked for.
    pub fn any(&self) -> bool {
        self.mcap.is_some() || self.rrd.is_some() || self.rerun_connect.is_some()
    }

    /// The sinks these flags name; `recording` is the Rerun recording id.
    pub fn sinks(&self, recording: &str) -> Result<Sinks, Box<dyn Error>> {
        let mut sinks = Sinks::new();
        if let Some(p) = &self.mcap {
            sinks.push(Box::new(McapSink::create(p)?));
        }
        if let Some(p) = &self.rrd {
            sinks.push(Box::new(RrdSink::create(p, recording)?));
        }
        if let Some(url) = &self.rerun_connect {
            sinks.push(Box::new(RrdSink::connect(url, recording)?));
        }
        Ok(sinks)
    }
}

/// `ipm record`: subscribe and write MCAP and/or Rerun files until Ctrl-C or SIGTERM.
#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    /// Key expression to record.
    #[arg(default_value = "ipm/**")]
    pub key_expr: String,
    #[command(flatten)]
    pub out: OutputArgs,
    /// Instead of recording: salvage this MCAP file (cut short by a crash) into --output.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["mcap", "rrd", "rerun_connect"])]
    pub recover: Option<PathBuf>,
    /// Output of --recover (default: NAME.recovered.mcap beside the input).
    #[arg(long, short = 'o', value_name = "FILE", requires = "recover")]
    pub output: Option<PathBuf>,
    /// Stop after this many samples (benchmarks, tests).
    #[arg(long, value_name = "N")]
    pub samples: Option<u64>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// A flag raised by SIGINT, SIGTERM or SIGHUP (the process handler; installed once per process),
/// so a long command can finish its files instead of dying mid-write.
pub fn stop_flag() -> Result<Arc<AtomicBool>, Box<dyn Error>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = Arc::clone(&stop);
    // `termination` makes the handler cover SIGTERM and SIGHUP as well as SIGINT.
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))
        .map_err(|e| format!("installing the Ctrl-C/SIGTERM handler: {e}"))?;
    Ok(stop)
}

/// Runs `ipm record`.
pub fn record(args: &RecordArgs) -> CliResult {
    if let Some(input) = &args.recover {
        let out = args.output.clone().unwrap_or_else(|| default_output(input));
        let r = recover_mcap(input, &out)?;
        println!(
            "recover: {} messages and {} metadata records from {} into {}{}",
            r.messages,
            r.metadata,
            input.display(),
            r.path.display(),
            r.stopped_at
                .map_or(String::new(), |s| format!(" (input ends in damage: {s})"))
        );
        return Ok(());
    }
    let sinks = args.out.sinks(&args.key_expr)?;
    if sinks.is_empty() {
        return Err(
            "nothing to record: give --mcap FILE, --rrd FILE and/or --rerun-connect [URL]".into(),
        );
    }
    let stop = stop_flag()?;
    let mut cfg = RecorderConfig::new(&args.key_expr);
    cfg.zenoh = args.zenoh.options();
    let rec = Recorder::start(&cfg, sinks)?;
    eprintln!("record: recording `{}` (Ctrl-C to stop)", args.key_expr);
    let (stats, files) = rec.run(&stop, args.samples)?;
    println!(
        "record: {} samples in {} batches, {} events, {} parameter sets; skipped {} malformed and {} foreign messages; {} messages missing from sequence gaps",
        stats.samples, stats.batches, stats.events, stats.params, stats.malformed, stats.foreign, stats.missing_messages
    );
    for f in files {
        println!("record: wrote {}", f.display());
    }
    Ok(())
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

fn default_run(prefix: &str) -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{prefix}-{secs}")
}

/// Records and/or publishes the chosen runs of a finished study.
pub fn after_study(args: &StudyTelemetryArgs, res: &StudyResults) -> CliResult {
    let run = args.run.clone().unwrap_or_else(|| default_run("study"));
    super::keys::check_chunk("run id", &run)?;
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
            "study: published run {run}: {} samples sent, {} dropped, {} events{}",
            stats.samples_sent,
            stats.samples_dropped,
            stats.events_sent,
            if stats.subscriber_matched {
                ""
            } else {
                " (no subscriber matched)"
            }
        );
    }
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
    pub fn stream(&self) -> Result<Option<crate::cosim::StreamWiring>, Box<dyn Error>> {
        if !self.publish {
            return Ok(None);
        }
        let run = self.run.clone().unwrap_or_else(|| default_run("cosim"));
        super::keys::check_chunk("run id", &run)?;
        Ok(Some(crate::cosim::StreamWiring {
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
    super::keys::check_chunk("run id", &run)?;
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
