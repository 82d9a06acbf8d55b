//! `ipm record`: subscribe on Zenoh and write MCAP and/or Rerun files until stopped; or salvage
//! an MCAP file cut short by a crash.

use std::path::PathBuf;

use clap::Args;

use ipm::telemetry::recorder::{Recorder, RecorderConfig};
use ipm::telemetry::recover::{default_output, recover_mcap};

use crate::outputs::{stop_flag, OutputArgs, ZenohArgs};
use crate::CliResult;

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

/// Runs `ipm record`.
pub fn run(args: &RecordArgs) -> CliResult {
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
