//! # ipm-viewer: what a person sees of an ipm run
//!
//! The core library (`ipm::telemetry`) owns the stream and the MCAP files; this crate decides
//! what the Rerun viewer shows:
//! - [`rrd`]: [`RrdSink`], the Rerun recording (.rrd file or a running viewer) of the recorder's
//!   batches and events, with the 3D scene of every unit ([`scene3d`]);
//! - [`blueprint`]: the viewer's layout of that recording, a tab per unit;
//! - [`figures`]: the study's maps and summary chart as a recording of images;
//! - [`ids`]: the application id and timeline every recording shares;
//! - [`view`]: `ipm view`, which opens a recording (or a live stream) in the Rerun viewer.

pub mod blueprint;
pub mod figures;
pub mod ids;
pub mod rrd;
pub mod scene3d;
pub mod view;

pub use rrd::{RrdSink, DEFAULT_VIEWER_URL};
