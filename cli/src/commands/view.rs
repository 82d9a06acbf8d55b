//! `ipm view`: a recording or the live stream in the Rerun viewer (native window or web).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use clap::Args;

use ipm::telemetry::recorder::{Recorder, RecorderConfig};
use ipm::telemetry::sink::Sinks;
use ipm_viewer::view::{watch, Source, ViewOptions, Viewer};
use ipm_viewer::RrdSink;

use crate::outputs::{stop_flag, ZenohArgs};
use crate::CliResult;

/// `ipm view` arguments.
#[derive(Args)]
pub struct ViewArgs {
    /// The recording to open: one of our .rrd files, or an .mcap file (opened through Rerun's
    /// MCAP support).
    #[arg(required_unless_present = "live", conflicts_with = "live")]
    file: Option<PathBuf>,
    /// Instead of a file: subscribe to this key expression on Zenoh and show samples as they
    /// arrive (`ipm study --publish`, `ipm cosim --publish`, FMUs with `telemetry.enabled`).
    #[arg(long, value_name = "KEYEXPR", num_args = 0..=1, default_missing_value = "ipm/**")]
    live: Option<String>,
    /// Serve Rerun's web viewer and print its URL instead of opening a window.
    #[arg(long)]
    web: bool,
    /// Address the viewer's servers bind (loopback unless you widen it on purpose).
    #[arg(long, default_value = "127.0.0.1")]
    bind: String,
    /// Port of the viewer's gRPC server (what `--live` and `--rerun-connect` send to).
    #[arg(long, default_value_t = 9876)]
    port: u16,
    /// Port of the web viewer's HTTP server (with --web).
    #[arg(long, default_value_t = 9090)]
    web_port: u16,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `ipm view`.
pub fn run(args: &ViewArgs) -> CliResult {
    let viewer = Viewer::find()?;
    let options = ViewOptions {
        web: args.web,
        bind: args.bind.clone(),
        port: args.port,
        web_port: args.web_port,
    };
    let source = match (&args.file, &args.live) {
        (Some(file), _) => Source::File(file.clone()),
        (None, _) => Source::Live,
    };
    // Ctrl-C, SIGTERM or SIGHUP end the viewer we started too: it never outlives the command.
    let stop = stop_flag()?;
    let mut child = viewer.spawn(&source, &options)?;
    if args.web {
        println!("view: {}", options.web_url());
    }
    let Some(key_expr) = &args.live else {
        let watcher = watch(child, Arc::new(AtomicBool::new(false)), stop);
        return watcher
            .join()
            .map_err(|_| "watching the Rerun viewer failed".into());
    };
    // Live: our recorder with the viewer as its one sink, until Ctrl-C or the viewer closes.
    let listening = viewer.wait_until_listening(&mut child, &options, Duration::from_secs(30));
    // Closing the viewer window ends the session too; the session's end (or a failure to
    // start it) closes the viewer.
    // The viewer ends after the recorder has sent it everything (not on the signal itself).
    let end = Arc::new(AtomicBool::new(false));
    let watcher = watch(child, Arc::clone(&stop), Arc::clone(&end));
    let ran = listening
        .map_err(|e| e.into())
        .and_then(|()| live(args, key_expr, &options.grpc_url(), &stop));
    end.store(true, Ordering::SeqCst);
    let _ = watcher.join();
    ran
}

/// Forwards the Zenoh stream under `key_expr` to the viewer at `url` until `stop` is raised.
fn live(args: &ViewArgs, key_expr: &str, url: &str, stop: &AtomicBool) -> CliResult {
    let mut sinks = Sinks::new();
    sinks.push(Box::new(RrdSink::connect(url, key_expr)?));
    let mut cfg = RecorderConfig::new(key_expr);
    cfg.zenoh = args.zenoh.options();
    let rec = Recorder::start(&cfg, sinks)?;
    eprintln!("view: showing `{key_expr}` live in the viewer at {url} (Ctrl-C to stop)");
    let (stats, _) = rec.run(stop, None)?;
    println!(
        "view: {} samples, {} events shown; skipped {} malformed and {} foreign messages",
        stats.samples, stats.events, stats.malformed, stats.foreign
    );
    Ok(())
}
