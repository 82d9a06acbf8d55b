//! The flags shared by every command that records or streams: where recordings go
//! ([`OutputArgs`]), the Zenoh endpoints ([`ZenohArgs`]), and the signal flag that lets a long
//! command finish its files ([`stop_flag`]).

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

use clap::Args;

use ipm::telemetry::mcap_sink::McapSink;
use ipm::telemetry::sink::Sinks;
use ipm::telemetry::ZenohOptions;
use ipm_viewer::{RrdSink, DEFAULT_VIEWER_URL};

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
    /// rerun+http://127.0.0.1:9876/proxy; start it with `ipm view --live` or `rerun`).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_VIEWER_URL)]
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

    /// The main job's recordings in `dir` as `<stem>.mcap` and `<stem>.rrd`: regenerated like
    /// its other outputs, so an old one is replaced (the sinks never overwrite, so it is
    /// removed first).
    pub fn fresh_files(dir: &Path, stem: &str) -> Result<Self, Box<dyn Error>> {
        Ok(OutputArgs {
            mcap: Some(fresh(dir.join(format!("{stem}.mcap")))?),
            rrd: Some(fresh(dir.join(format!("{stem}.rrd")))?),
            rerun_connect: None,
        })
    }
}

fn fresh(path: PathBuf) -> Result<PathBuf, Box<dyn Error>> {
    match std::fs::remove_file(&path) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("cannot replace {}: {e}", path.display()).into()),
    }
    Ok(path)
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

/// A run id from the clock: `<prefix>-<unix seconds>`.
pub fn default_run(prefix: &str) -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{prefix}-{secs}")
}
