//! Rerun recording (.rrd): scalar time series on the `sim_time` timeline, events as text
//! logs, the pendulum as simple 3D primitives.
//!
//! Entities (application id `ipm`): `/plots/<run>/<unit>/<group>` one Scalars entity per
//! signal group (as in the MCAP channels: `com.x`, `com.xd` in `com`; signals without a dot in
//! `main`), one series per signal named by a static SeriesLines (`x`, `xd`), sent column-wise
//! with `send_columns`, one call per group and batch (a row per entity carries its own id and
//! time, so grouping costs a third of one entity per signal); `/events/<run>/<unit>` TextLog (fallen at WARN level); `/params/<run>/<unit>` a
//! static TextDocument with the parameters as JSON; and, where the unit has `com.x` and
//! `com.z`, `/world/<run>/<unit>/leg` (line strip ankle -> COM), `/world/<run>/<unit>/com`
//! (point) and `/world/<run>/<unit>/ground` (CoP and capture point on the ground, z = 0),
//! thinned to one pose per 10 ms of simulation time ([`ipm::telemetry::scene`]). Frame: x forward,
//! z up, y = 0 (sagittal).
//!
//! The file (or viewer) also gets the layout of [`crate::blueprint`], a tab per unit, sent
//! again at a checkpoint or at the end whenever units were added since.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::Duration;

use re_sdk::blueprint::BlueprintActivation;
use re_sdk::log::TimeColumn;
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::archetypes::{Scalars, SeriesLines, TextDocument, TextLog};
use re_sdk_types::components::TextLogLevel;

use crate::blueprint::{recording_layout, UnitView, MAX_UNIT_TABS};
use crate::scene3d;
use ipm::telemetry::format::{signal_groups, Event, EventKind, RunParams, StateBatch};
use ipm::telemetry::scene::{follow_frame, pose_rows, Shape, UnitScene};
use ipm::telemetry::sink::{create_new_file, FileIdentity, Sink};
use ipm::telemetry::TelemetryError;

pub use crate::ids::{APPLICATION_ID, TIMELINE};
/// Rows per plot chunk (at 1 kHz: 8 s of simulation; a checkpoint sends fewer).
const ROWS_PER_CHUNK: usize = 8192;

/// Writes telemetry into a Rerun .rrd file.
pub struct RrdSink {
    rec: Option<RecordingStream>,
    path: PathBuf,
    /// Per (run, unit) with a 3D scene: the simulation time of its last pose and its drawing.
    scenes: HashMap<(String, String), (f64, UnitScene)>,
    /// Per (run, unit): its announced parameters, until its scene starts.
    announced: HashMap<(String, String), RunParams>,
    /// Plot entities whose series names are logged.
    named: HashSet<String>,
    /// Rows per (run, unit) not yet sent: Rerun pays per chunk (schema, ids), so rows are
    /// sent in chunks of [`ROWS_PER_CHUNK`], and at every checkpoint.
    pending: HashMap<(String, String), StateBatch>,
    /// Streaming to a viewer (no file): checkpoints do not wait for the network.
    live: bool,
    /// The units seen, in order of first appearance: the layout's tabs.
    units: Vec<UnitView>,
    /// How many of `units` the last layout sent covers.
    laid_out: usize,
    /// The robot unit whose link frames this recording holds (the first one).
    frames_owner: Option<(String, String)>,
    /// The file created, checked again at the finish (a file removed meanwhile is an error).
    identity: Option<FileIdentity>,
}

/// Where a live Rerun viewer listens by default (`rerun` started on this machine).
pub const DEFAULT_VIEWER_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

impl RrdSink {
    /// Creates the file at `path`, or at a numbered free name if it exists (never overwrites).
    /// `recording` names the recording (a run id, or a label for several runs).
    pub fn create(path: &Path, recording: &str) -> Result<Self, TelemetryError> {
        // Reserve the name atomically; Rerun's file sink then writes into the empty file.
        let (file, path) = create_new_file(path)?;
        let identity = FileIdentity::of(&file);
        drop(file);
        let rec = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(recording)
            .save(&path)
            .map_err(|e| TelemetryError::Rerun {
                path: path.clone(),
                message: e.to_string(),
            })?;
        Ok(Self {
            rec: Some(rec),
            path,
            scenes: HashMap::new(),
            announced: HashMap::new(),
            named: HashSet::new(),
            pending: HashMap::new(),
            live: false,
            units: Vec::new(),
            laid_out: 0,
            frames_owner: None,
            identity,
        })
    }

    /// Streams to a running Rerun viewer at `url` (e.g. [`DEFAULT_VIEWER_URL`]) instead of a
    /// file. The viewer may start later or go away: data is sent when it is there, and the
    /// recording of the other sinks never waits for it.
    pub fn connect(url: &str, recording: &str) -> Result<Self, TelemetryError> {
        let rec = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(recording)
            .connect_grpc_opts(url)
            .map_err(|e| TelemetryError::Rerun {
                path: PathBuf::from(url),
                message: format!("connecting to a Rerun viewer: {e}"),
            })?;
        Ok(Self {
            rec: Some(rec),
            path: PathBuf::from(url),
            scenes: HashMap::new(),
            announced: HashMap::new(),
            named: HashSet::new(),
            pending: HashMap::new(),
            live: true,
            units: Vec::new(),
            laid_out: 0,
            frames_owner: None,
            identity: None,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn rec(&self) -> Result<&RecordingStream, TelemetryError> {
        self.rec
            .as_ref()
            .ok_or_else(|| self.err("the file is already finished"))
    }

    fn err(&self, message: impl ToString) -> TelemetryError {
        TelemetryError::Rerun {
            path: self.path.clone(),
            message: message.to_string(),
        }
    }

    /// Notes a unit's first batch for the layout.
    fn note_unit(&mut self, b: &StateBatch) {
        if self
            .units
            .iter()
            .any(|u| u.run == b.run && u.unit == b.unit)
        {
            return;
        }
        let has = |name: &str| b.signals.iter().any(|s| s.name == name);
        self.units.push(UnitView {
            run: b.run.clone(),
            unit: b.unit.clone(),
            groups: signal_groups(&b.signals)
                .into_iter()
                .map(|(g, _)| g.to_string())
                .collect(),
            world: has("com.x") && has("com.z"),
            // A walking robot (it streams both feet): the camera follows it.
            follow: (has("foot.left.x") && has("foot.right.x"))
                .then(|| follow_frame(&b.run, &b.unit)),
        });
    }

    /// Sends the layout if units were added since the last one (the viewer shows the last).
    fn send_layout(&mut self) -> Result<(), TelemetryError> {
        let before = std::mem::replace(&mut self.laid_out, self.units.len());
        if self.units.len() == before || before > MAX_UNIT_TABS {
            // Nothing new, or Rerun's automatic layout is already active.
            return Ok(());
        }
        recording_layout(&self.units)
            .send(self.rec()?, BlueprintActivation::default())
            .map_err(|e| self.err(format!("sending the viewer layout: {e}")))
    }

    /// Sends one unit's pending rows.
    fn flush_unit(&mut self, k: &(String, String)) -> Result<(), TelemetryError> {
        match self.pending.remove(k) {
            Some(b) => self.send(&b),
            None => Ok(()),
        }
    }

    /// Sends every unit's pending rows.
    fn flush_pending(&mut self) -> Result<(), TelemetryError> {
        let keys: Vec<_> = self.pending.keys().cloned().collect();
        let mut first = Ok(());
        for k in keys {
            if let Err(e) = self.flush_unit(&k) {
                if first.is_ok() {
                    first = Err(e);
                }
            }
        }
        first
    }

    /// Sends a batch: one `send_columns` per signal group, then the 3D poses.
    fn send(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        {
            // A handle (an Arc): the loop also updates `self.named`.
            let rec = self.rec()?.clone();
            let index = [TimeColumn::new_duration_secs(
                TIMELINE,
                b.time.iter().copied(),
            )];
            for (group, fields) in signal_groups(&b.signals) {
                let entity = format!("plots/{}/{}/{group}", b.run, b.unit);
                if !self.named.contains(&entity) {
                    let names: Vec<&str> = fields.iter().map(|(f, _)| *f).collect();
                    rec.log_static(entity.clone(), &SeriesLines::new().with_names(names))
                        .map_err(|e| self.err(e))?;
                }
                let flat: Vec<f64> = (0..b.len())
                    .flat_map(|r| fields.iter().map(move |(_, c)| b.values[*c][r]))
                    .collect();
                let cols = Scalars::update_fields()
                    .with_scalars(flat)
                    .columns(std::iter::repeat_n(fields.len(), b.len()))
                    .map_err(|e| self.err(e))?;
                rec.send_columns(entity.clone(), index.clone(), cols)
                    .map_err(|e| self.err(e))?;
                self.named.insert(entity);
            }
        }
        self.send_world(b)
    }

    fn send_world(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        let k = (b.run.clone(), b.unit.clone());
        let base = format!("world/{}/{}", b.run, b.unit);
        if !self.scenes.contains_key(&k) {
            // The announcement is only needed to start the drawing.
            let announced = self.announced.remove(&k);
            let Some(drawing) = UnitScene::new(b, announced.as_ref()) else {
                return Ok(());
            };
            let rec = self.rec()?;
            scene3d::log_fixed(rec, &base, &drawing.fixed_shapes()).map_err(|e| self.err(e))?;
            self.scenes.insert(k.clone(), (f64::NEG_INFINITY, drawing));
        }
        let Some((last, drawing)) = self.scenes.get_mut(&k) else {
            return Ok(());
        };
        let rows = pose_rows(&b.time, last);
        if rows.is_empty() {
            return Ok(());
        }
        let times: Vec<f64> = rows.iter().map(|&r| b.time[r]).collect();
        let mut poses: Vec<_> = rows.iter().map(|&r| drawing.shapes(b, r)).collect();
        // Link frames are named as the URDF's links: one robot of a recording owns them (two
        // would log the same relation on two entities); every robot keeps its follow frame.
        let has_frames = poses
            .first()
            .is_some_and(|p| p.iter().any(|s| matches!(s, Shape::Frames(..))));
        if has_frames && self.frames_owner.get_or_insert_with(|| k.clone()) != &k {
            let follow = follow_frame(&b.run, &b.unit);
            for pose in &mut poses {
                for shape in pose.iter_mut() {
                    if let Shape::Frames(_, frames) = shape {
                        frames.retain(|f| f.child == follow);
                    }
                }
            }
        }
        let rec = self.rec()?;
        scene3d::send_poses(rec, &base, &times, &poses).map_err(|e| self.err(e))
    }
}

impl Sink for RrdSink {
    fn params(&mut self, p: &RunParams) -> Result<(), TelemetryError> {
        self.announced
            .insert((p.run.clone(), p.unit.clone()), p.clone());
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "run": p.run, "unit": p.unit, "params": p.params, "signals": p.signals, "software": p.software,
        }))
        .unwrap_or_default();
        self.rec()?
            .log_static(
                format!("params/{}/{}", p.run, p.unit),
                &TextDocument::new(text),
            )
            .map_err(|e| self.err(e))
    }

    fn state(&mut self, b: &StateBatch) -> Result<(), TelemetryError> {
        if b.is_empty() {
            return Ok(());
        }
        self.note_unit(b);
        let k = (b.run.clone(), b.unit.clone());
        if let Some(p) = self.pending.get_mut(&k) {
            if p.signals == b.signals {
                p.time.extend_from_slice(&b.time);
                for (col, add) in p.values.iter_mut().zip(&b.values) {
                    col.extend_from_slice(add);
                }
            } else {
                // Another signal list for the same unit: send what is pending first.
                let old = std::mem::replace(p, b.clone());
                self.send(&old)?;
            }
        } else {
            self.pending.insert(k.clone(), b.clone());
        }
        if self
            .pending
            .get(&k)
            .is_some_and(|p| p.len() >= ROWS_PER_CHUNK)
        {
            self.flush_unit(&k)?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), TelemetryError> {
        let text = if e.detail.is_empty() {
            e.kind.as_str().to_string()
        } else {
            format!("{}: {}", e.kind.as_str(), e.detail)
        };
        let level = if e.kind == EventKind::Fallen {
            TextLogLevel::WARN
        } else {
            TextLogLevel::INFO
        };
        let cols = TextLog::new(text)
            .with_level(level)
            .columns_of_unit_batches()
            .map_err(|err| self.err(err))?;
        self.rec()?
            .send_columns(
                format!("events/{}/{}", e.run, e.unit),
                [TimeColumn::new_duration_secs(TIMELINE, [e.time])],
                cols,
            )
            .map_err(|err| self.err(err))
    }

    fn checkpoint(&mut self) -> Result<(), TelemetryError> {
        self.send_layout()?;
        self.flush_pending()?;
        if self.live {
            return Ok(());
        }
        self.rec()?
            .flush_with_timeout(Duration::from_secs(5))
            .map_err(|e| self.err(e))
    }

    fn finish(&mut self) -> Result<PathBuf, TelemetryError> {
        if self.rec.is_none() {
            return Ok(self.path.clone());
        }
        let pending = self.send_layout().and(self.flush_pending());
        let Some(rec) = self.rec.take() else {
            return Ok(self.path.clone());
        };
        if self.live {
            // A viewer that is not there must not hold up the end of the recording.
            if rec.flush_with_timeout(Duration::from_secs(2)).is_err() {
                tracing::warn!(
                    "the Rerun viewer at {} did not take everything",
                    self.path.display()
                );
            }
            drop(rec);
            return pending.map(|()| self.path.clone());
        }
        let flushed = rec.flush_with_timeout(Duration::from_secs(30));
        // Dropping the stream writes the footer.
        drop(rec);
        pending?;
        flushed.map_err(|e| self.err(e))?;
        if let Some(id) = self.identity {
            id.check(&self.path)?;
        }
        Ok(self.path.clone())
    }
}
