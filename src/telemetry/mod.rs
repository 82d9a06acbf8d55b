//! Telemetry (features `telemetry-publish`: the Zenoh publisher; `telemetry`: also the
//! recorder and the files): run-loop samples streamed over Zenoh and recorded to MCAP
//! and Rerun files.
//!
//! - [`format`](mod@format): the versioned stream format (binary state batches; events and run parameters in JSON).
//! - [`keys`]: the key space `ipm/<run>/<unit>/{state,event,params}`.
//! - [`session`]: Zenoh sessions with loopback-only, scouting-off defaults.
//! - [`publisher`]: [`Publisher`], an [`crate::run::Observer`] that never blocks or fails the
//!   simulation.
//! - [`recorder`]: subscribes and writes [`sink::Sink`]s until stopped; [`mcap_sink`] is the
//!   MCAP file ([`foxglove_msgs`]: Foxglove's scene and log messages; [`scene`]: what it and
//!   the Rerun recording of the `ipm-viewer` crate draw in 3D); [`recover`] salvages an MCAP
//!   cut short by a crash; [`mcap_replay`] reads one of our MCAP files back into a sink.
//! - [`direct`]: recording without Zenoh (the study's chosen runs, a co-simulation's results);
//!   [`walking_run`]: a push-recovery run of the walking engine.
//!
//! This module owns everything that knows Zenoh or MCAP (Rerun: `ipm-viewer`); the run loop
//! stays unaware.
//! The format and the set-up are described for users in `docs/telemetry.md`.

#[cfg(feature = "telemetry")]
pub mod direct;
pub mod format;
#[cfg(feature = "telemetry")]
pub mod foxglove_msgs;
pub mod keys;
#[cfg(feature = "telemetry")]
pub mod mcap_replay;
#[cfg(feature = "telemetry")]
pub mod mcap_sink;
#[cfg(feature = "telemetry")]
pub mod mcap_writer;
#[cfg(feature = "telemetry")]
pub mod protobuf;
pub mod publisher;
#[cfg(feature = "telemetry")]
pub mod recorder;
#[cfg(feature = "telemetry")]
pub mod recover;
pub mod rows;
#[cfg(feature = "telemetry")]
pub mod scene;
pub mod session;
pub mod signals;
#[cfg(feature = "telemetry")]
pub mod sink;
#[cfg(feature = "telemetry")]
pub mod walking_run;

use std::path::PathBuf;

pub use format::{Event, EventKind, Message, RunParams, Signal, StateBatch};
pub use publisher::{Publisher, PublisherConfig, PublisherStats};
#[cfg(feature = "telemetry")]
pub use recorder::{Recorder, RecorderStats};
pub use session::{Role, TelemetrySession, ZenohOptions};
pub use signals::model_signals;

/// Why telemetry could not start, write or finish.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// Zenoh refused (config, open, declare).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// An endpoint that does not parse.
    #[error("bad zenoh endpoint `{endpoint}`: {reason}")]
    Endpoint {
        /// The endpoint given.
        endpoint: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A run id or unit name that cannot be a key chunk.
    #[error(transparent)]
    Key(#[from] keys::KeyError),
    /// A file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Writing or reading an MCAP file failed.
    #[error("MCAP {path}: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// Writing a Rerun file failed.
    #[error("Rerun {path}: {message}")]
    Rerun {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// A run being recorded directly failed.
    #[error("{0}")]
    Run(String),
    /// Bad input for direct recording (a co-simulation CSV).
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Versions written into every file and parameter announcement.
pub fn software() -> serde_json::Value {
    serde_json::json!({
        "ipm": env!("CARGO_PKG_VERSION"),
        "format": format!("{}/{}", format::FORMAT, format::VERSION),
        "zenoh": "1.10.2",
        "mcap": "0.26",
        "rerun": "0.36.3",
    })
}
