//! `ipm view`: a recording or the live stream in the Rerun viewer (native window or web).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use clap::Args;

use ipm::telemetry::mcap_replay::{McapFile, Replayed};
use ipm::telemetry::recorder::{Recorder, RecorderConfig};
use ipm::telemetry::sink::Sink;
use ipm::telemetry::sink::Sinks;
use ipm_viewer::view::{watch, Source, ViewOptions, Viewer};
use ipm_viewer::RrdSink;

use crate::outputs::{stop_flag, ZenohArgs};
use crate::CliResult;

/// `ipm view` arguments.
#[derive(Args)]
pub struct ViewArgs {
    /// The recording to open: one of our .rrd files, one of our .mcap files (read back into a
    /// Rerun recording with the same layout, plots and 3D scene), or the robot's .urdf.
    #[arg(required_unless_present = "live", conflicts_with = "live")]
    file: Option<PathBuf>,
    /// Write the recording the viewer would show (an .mcap FILE read back, the robot's URDF
    /// loaded in) to this .rrd file instead of opening the viewer.
    #[arg(long, value_name = "RRD", conflicts_with = "live")]
    save: Option<PathBuf>,
    /// The walking robot's URDF to load into the recording with Rerun's URDF loader (default:
    /// `robot.urdf` beside the recording, when there is one).
    #[arg(long, value_name = "URDF", conflicts_with = "live")]
    urdf: Option<PathBuf>,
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
    // Ctrl-C, SIGTERM or SIGHUP: the conversion finishes, its folder is removed, and a viewer
    // started ends too (it never outlives the command).
    let stop = stop_flag()?;
    let Some(file) = &args.file else {
        return show(&Viewer::find()?, args, &Source::Live, stop);
    };
    let is = |ext: &str| file.extension().is_some_and(|e| e == ext);
    if args.save.is_some() && !(is("mcap") || is("rrd")) {
        return Err("--save writes what an .mcap or .rrd FILE shows; give one".into());
    }
    // What is made to show the file lives in a fresh folder of its own, removed at the end.
    let dir = tempfile::Builder::new()
        .prefix("ipm-view-")
        .tempdir()
        .map_err(|e| format!("a temporary folder: {e}"))?;
    prepare_and_show(args, file, dir.path(), stop)
}

/// The recording of `file` (an .mcap read back, or the .rrd itself) with the robot's URDF
/// loaded into it when there is one, then shown (or saved with `--save`).
fn prepare_and_show(args: &ViewArgs, file: &Path, dir: &Path, stop: Arc<AtomicBool>) -> CliResult {
    let mut rrd = file.to_path_buf();
    if file.extension().is_some_and(|e| e == "mcap") {
        let stem = file.file_stem().unwrap_or_default().to_string_lossy();
        let (written, read) = mcap_to_rrd(file, &dir.join(format!("{stem}.rrd")))?;
        rrd = written;
        if read.units == 0 && read.samples == 0 && read.events == 0 {
            // Not one of ours: Rerun's own MCAP loader knows more kinds of MCAP than we do.
            if args.save.is_some() {
                return Err(format!(
                    "{}: holds no ipm recording ({} messages of other channels); open it with `ipm view` alone for Rerun's own MCAP loader",
                    file.display(),
                    read.skipped
                )
                .into());
            }
            eprintln!(
                "view: {} is not an ipm recording: opened with Rerun's MCAP loader",
                file.display()
            );
            rrd = file.to_path_buf();
        }
    }
    let is_rrd = rrd.extension().is_some_and(|e| e == "rrd");
    // The walking robot's URDF written beside the recording (`ipm all`: out/walking/robot.urdf).
    let urdf = args.urdf.clone().or_else(|| {
        let beside = file.with_file_name("robot.urdf");
        (is_rrd && beside.is_file()).then_some(beside)
    });
    // The viewer's own command line loads a URDF; a plain --save needs no viewer.
    let mut viewer = None;
    if let Some(urdf) = urdf.filter(|_| is_rrd) {
        let found = Viewer::find()?;
        rrd = found.with_urdf(&rrd, &urdf, dir)?;
        eprintln!(
            "view: the robot of {} loaded by Rerun's URDF loader",
            urdf.display()
        );
        viewer = Some(found);
    }
    if stop.load(Ordering::SeqCst) {
        return Err("interrupted".into());
    }
    if let Some(save) = &args.save {
        let (out, saved) = ipm::telemetry::sink::create_new_file(save)?;
        drop(out);
        std::fs::copy(&rrd, &saved).map_err(|e| format!("{}: {e}", saved.display()))?;
        println!("view: wrote {}", saved.display());
        return Ok(());
    }
    let viewer = match viewer {
        Some(v) => v,
        None => Viewer::find()?,
    };
    show(&viewer, args, &Source::File(rrd), stop)
}

/// Reads one of our MCAP files into a Rerun recording at `rrd` (a numbered free name if it
/// exists); returns the file written and what was read.
fn mcap_to_rrd(mcap: &Path, rrd: &Path) -> Result<(PathBuf, Replayed), Box<dyn std::error::Error>> {
    let stem = mcap.file_stem().unwrap_or_default().to_string_lossy();
    let file = McapFile::open(mcap)?;
    let mut sink = RrdSink::create(rrd, &stem)?;
    let read = file.replay(&mut sink);
    // Whatever was read is written, even when reading stopped on a damaged message.
    let written = sink.finish()?;
    let read = read?;
    eprintln!(
        "view: {} -> {}: {} units, {} samples, {} events ({} other messages skipped)",
        mcap.display(),
        written.display(),
        read.units,
        read.samples,
        read.events,
        read.skipped
    );
    if let Some(why) = &read.stopped_at {
        eprintln!(
            "view: {} reads only up to a damaged or unknown message; showing what came before ({why})",
            mcap.display()
        );
    }
    Ok((written, read))
}

/// Opens `source` in the viewer (or, live, forwards the Zenoh stream to it) until it closes or
/// `stop` is raised.
fn show(viewer: &Viewer, args: &ViewArgs, source: &Source, stop: Arc<AtomicBool>) -> CliResult {
    let options = ViewOptions {
        web: args.web,
        bind: args.bind.clone(),
        port: args.port,
        web_port: args.web_port,
    };
    let mut child = viewer.spawn(source, &options)?;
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
