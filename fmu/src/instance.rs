//! One FMU instance in safe Rust: identity, logger, the run state and the FMU states it handed
//! out, with one method per FMI operation. The C boundary ([`crate::exports`]) turns pointers
//! into slices and checks the life-cycle state before calling these; nothing here sees a raw
//! pointer except as an opaque number.
//!
//! Every instance owns all of its data: there is no global or thread-local state, so instances
//! of one or several models may live and step in parallel on any threads.
//!
//! The `telemetry.*` parameters are the instance's, not the unit's: like the logger settings
//! they are wiring, so FMU states neither capture nor restore them (`fmi2Reset` returns them
//! to their start values). With `telemetry.enabled` an instance streams its Real outputs (see
//! [`crate::telemetry`]): one sample when initialisation ends and one after every step that
//! completes, at the instance's time then. After `fmi2SetFMUstate` the stream simply goes on
//! with the restored times (a recorder sees time jump back).
//!
//! Reads never move the run (FMI 2.0 section 4.2.4: results depend on the values set, not on
//! the order of calls). In Initialization Mode the unit is built once, at
//! `fmi2ExitInitializationMode`, from the values set; outputs read before that, and outputs
//! read between steps while set inputs still wait to reach the unit (direct feedthrough), are
//! computed on a scratch copy (see [`Instance::prepare_outputs`]).

use std::ffi::{c_char, CString};
use std::path::PathBuf;

use ipm::telemetry::{EventKind, PublisherStats};
use ipm::unit::telemetry::{telemetry_field, telemetry_name, TelemetryField, TelemetrySettings};
use ipm::unit::{StepEnd, UnitKind, VarType};

use crate::any_unit::AnyUnit;
use crate::envelope;
use crate::logger::{c_text, Category, Level, Logger};
use crate::machine::Machine;
use crate::resource::resource_dir;
use crate::snapshot::{RunState, Snapshots};
use crate::telemetry::{OpenError, Stream};
use crate::types::{
    Fmi2CallbackLogger, Fmi2ComponentEnvironment, Fmi2Type, FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE,
};

/// Marks a live instance (checked on every call, cleared at free).
pub const INSTANCE_TAG: u64 = u64::from_le_bytes(*b"IPMFMU20");

/// How a call that did not fail ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// `fmi2OK`.
    Ok,
    /// `fmi2Discard` (already logged by the operation).
    Discard,
}

pub use crate::failure::Failure;

/// Shorthand for a [`Failure`] with a formatted message.
macro_rules! fail {
    ($($arg:tt)*) => { Failure(format!($($arg)*)) };
}

/// The result of an FMI operation.
pub type CallOutcome = Result<Status, Failure>;

/// What `fmi2Instantiate` received, as Rust values.
pub struct InstantiateArgs<'a> {
    /// `instanceName`.
    pub name: &'a str,
    /// `fmuType`.
    pub fmu_type: Fmi2Type,
    /// `fmuGUID`.
    pub guid: &'a str,
    /// `fmuResourceLocation`, if not NULL.
    pub resources: Option<&'a str>,
    /// The logger callback.
    pub logger: Fmi2CallbackLogger,
    /// The importer's environment pointer for the logger.
    pub environment: Fmi2ComponentEnvironment,
    /// `loggingOn`.
    pub logging_on: bool,
}

/// One FMU instance.
pub struct Instance {
    /// [`INSTANCE_TAG`] while alive; first, so the boundary can check it cheaply.
    tag: u64,
    kind: UnitKind,
    guid_hash: [u8; 32],
    logger: Logger,
    resources: Option<PathBuf>,
    run: RunState,
    /// The run right after instantiation, for `fmi2Reset`.
    pristine: RunState,
    /// Buffers behind the last `fmi2GetString` results.
    strings: Vec<CString>,
    snapshots: Snapshots,
    /// `instanceName`.
    name: String,
    /// The GUID the importer passed.
    guid: String,
    /// The `telemetry.*` parameters (not part of FMU states).
    telemetry: TelemetrySettings,
    /// The open stream, from the end of initialisation to terminate, reset or free.
    stream: Option<Stream>,
    /// A copy of the unit that answers output reads the unit itself must not compute (see
    /// [`Instance::prepare_outputs`]). A cache, not part of the run: FMU states and
    /// `fmi2Reset` leave it out and mark it stale.
    scratch: AnyUnit,
    /// What `scratch` holds.
    scratch_is: Scratch,
}

/// What [`Instance::scratch`] holds for the run as it is now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scratch {
    /// Nothing valid: anything may have changed since it was made.
    Stale,
    /// The unit as [`AnyUnit::initialize`] builds it from the values set so far
    /// (Initialization Mode).
    Built,
    /// The unit with the inputs set since the last step applied ([`AnyUnit::refresh`]).
    Refreshed,
}

/// Whether `h` is a communication step: positive and finite.
fn valid_step(h: f64) -> bool {
    h.is_finite() && h > 0.0
}

/// The tolerance on the communication point: abs 1e-12 plus rel 1e-9 (FMPy's container uses
/// the same), so master-side rounding of `t_n = t0 + n h` is accepted and real gaps are not.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 + 1e-9 * a.abs().max(b.abs())
}

impl Instance {
    /// Creates an instance, or says why not (the caller logs it and returns NULL).
    pub fn new(args: &InstantiateArgs<'_>) -> Result<Box<Instance>, String> {
        if args.name.is_empty() {
            return Err("fmi2Instantiate: instanceName is empty".into());
        }
        if args.fmu_type != FMI2_CO_SIMULATION {
            let what = if args.fmu_type == FMI2_MODEL_EXCHANGE {
                "ModelExchange"
            } else {
                "an unknown interface"
            };
            return Err(format!(
                "fmi2Instantiate: fmuType {} ({what}) requested, but this FMU supports Co-Simulation only",
                args.fmu_type
            ));
        }
        let Some(kind) = crate::package::unit_for_guid(args.guid) else {
            return Err(format!(
                "fmi2Instantiate: GUID \"{}\" matches none of the units of this binary ({}): the modelDescription.xml and the binary come from different builds",
                args.guid,
                UnitKind::ALL.map(|k| k.identifier()).join(", ")
            ));
        };
        let logger = Logger::new(args.logger, args.environment, args.name, args.logging_on);
        let run = RunState::new(AnyUnit::new(kind));
        let scratch = run.unit.clone();
        let instance = Box::new(Instance {
            tag: INSTANCE_TAG,
            kind,
            guid_hash: envelope::guid_hash(args.guid),
            logger,
            resources: resource_dir(args.resources),
            pristine: run.clone(),
            run,
            strings: Vec::new(),
            snapshots: Snapshots::default(),
            name: args.name.to_string(),
            guid: args.guid.to_string(),
            telemetry: TelemetrySettings::default(),
            stream: None,
            scratch,
            scratch_is: Scratch::Stale,
        });
        if instance.logger.wants(Level::Trace) {
            instance.logger.log(
                Level::Trace,
                &format!(
                    "fmi2Instantiate: {} instance \"{}\", resources {:?}",
                    kind.identifier(),
                    args.name,
                    instance.resources
                ),
            );
        }
        Ok(instance)
    }

    /// Whether the tag says this is a live instance.
    pub fn is_live(&self) -> bool {
        self.tag == INSTANCE_TAG
    }

    /// Clears the tag just before the instance is freed.
    pub fn retire(&mut self) {
        self.tag = 0;
    }

    /// The life-cycle state.
    pub fn machine(&self) -> Machine {
        self.run.machine
    }

    /// Moves to the error state after a failed call (Fatal stays Fatal).
    pub fn enter_error(&mut self) {
        if self.run.machine != Machine::Fatal {
            self.run.machine = Machine::Error;
        }
    }

    /// Moves to the fatal state after an internal failure.
    pub fn enter_fatal(&mut self) {
        self.run.machine = Machine::Fatal;
    }

    /// Sends a message through the importer's logger if its category is on.
    pub fn log(&self, level: Level, message: &str) {
        self.logger.log(level, message);
    }

    /// Whether a message of `level` would be delivered.
    pub fn wants(&self, level: Level) -> bool {
        self.logger.wants(level)
    }

    /// `fmi2SetDebugLogging`: switches the named categories, or all when none are named.
    pub fn set_debug_logging(&mut self, on: bool, names: &[&[u8]]) -> CallOutcome {
        let mut categories = Vec::with_capacity(names.len());
        for name in names {
            let category = Category::from_name(name).ok_or_else(|| {
                fail!(
                    "unknown log category \"{}\"; declared: {}",
                    String::from_utf8_lossy(name),
                    crate::package::LOG_CATEGORIES
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            categories.push(category);
        }
        self.logger.set(on, &categories);
        Ok(Status::Ok)
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> CallOutcome {
        if !start.is_finite() {
            return Err(fail!("startTime = {start} is not a finite number"));
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop >= start) {
                return Err(fail!(
                    "stopTime = {stop} must be a finite number not before startTime = {start}"
                ));
            }
        }
        // The fixed-step integrator does not use the tolerance, so an odd value (some masters
        // pass 0) is kept as "undefined" rather than failing the experiment.
        let tolerance = tolerance.filter(|t| t.is_finite() && *t > 0.0);
        self.scratch_is = Scratch::Stale;
        self.run.start_time = start;
        self.run.time = start;
        self.run.stop_time = stop;
        self.run.tolerance = tolerance;
        self.run.dirty = true;
        self.trace(|| {
            format!(
                "fmi2SetupExperiment: start {start} s, stop {stop:?} s, tolerance {tolerance:?}"
            )
        });
        Ok(Status::Ok)
    }

    fn trace(&self, message: impl FnOnce() -> String) {
        if self.logger.wants(Level::Trace) {
            self.logger.log(Level::Trace, &message());
        }
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> CallOutcome {
        self.scratch_is = Scratch::Stale;
        self.run.machine = Machine::InitializationMode;
        self.run.dirty = true;
        self.trace(|| "fmi2EnterInitializationMode".into());
        Ok(Status::Ok)
    }

    /// Before variables of type `t` are read: whether the read must use the scratch copy
    /// (then made current) instead of the unit.
    ///
    /// Building a unit or sending it inputs consumes state the run depends on: edge detectors
    /// (`command.start` is a rising edge, true by default), walking commands and their clamp
    /// counts, queued commands. A master may read outputs in Initialization Mode and between
    /// steps as often as it likes, in any order with its writes (connecting masters do, to
    /// solve initial and algebraic loops), so a read must never do either on the unit itself:
    /// - in Initialization Mode the outputs are those of the unit built from the values set so
    ///   far, on a copy; the unit is built once, at `fmi2ExitInitializationMode`, so the run is
    ///   a pure function of the final values, as if nothing had been read;
    /// - between steps, outputs that depend on inputs set since the last step (direct
    ///   feedthrough) are computed on a copy with them applied; the unit applies the inputs as
    ///   they are at `fmi2DoStep`.
    ///
    /// Copying the unit rather than undoing what a build or refresh changed keeps this true for
    /// every unit, whatever memory it has or will have.
    fn prepare_outputs(&mut self, t: VarType, vrs: &[u32]) -> Result<bool, Failure> {
        // The phase first: it is two comparisons, the outputs' lookup one per reference.
        let want = if self.run.machine == Machine::InitializationMode {
            Scratch::Built
        } else if self.run.unit.is_initialized() && self.run.unit.has_pending_inputs() {
            Scratch::Refreshed
        } else {
            return Ok(false);
        };
        if !vrs.iter().any(|vr| self.run.unit.is_output(t, *vr)) {
            return Ok(false);
        }
        if self.scratch_is != want {
            self.scratch_is = Scratch::Stale;
            self.scratch.clone_from_unit(&self.run.unit);
            match want {
                Scratch::Built => self.scratch.initialize(self.run.start_time)?,
                _ => self.scratch.refresh()?,
            }
            self.scratch_is = want;
        }
        Ok(true)
    }

    /// The unit reads come from: the scratch copy if [`Instance::prepare_outputs`] said so.
    fn reader(&self, scratch: bool) -> &AnyUnit {
        if scratch {
            &self.scratch
        } else {
            &self.run.unit
        }
    }

    /// `fmi2ExitInitializationMode`: builds the simulator from the values set (the only build
    /// of the run), so every output is consistent.
    pub fn exit_initialization_mode(&mut self) -> CallOutcome {
        if self.scratch_is == Scratch::Built {
            // Outputs were read since the last write: the scratch copy is exactly the unit
            // built from the values set now; take it instead of building the same again.
            std::mem::swap(&mut self.run.unit, &mut self.scratch);
        } else {
            self.run.unit.initialize(self.run.start_time)?;
        }
        self.scratch_is = Scratch::Stale;
        self.run.dirty = false;
        self.run.machine = Machine::StepComplete;
        self.run.time = self.run.start_time;
        self.run.terminated = false;
        self.trace(|| {
            format!(
                "fmi2ExitInitializationMode: {} ready at t = {} s",
                self.kind, self.run.time
            )
        });
        self.start_telemetry()?;
        Ok(Status::Ok)
    }

    /// Opens the stream if `telemetry.enabled` (closing one left from an earlier
    /// initialisation) and sends the first sample. A setting Zenoh refuses fails the call; a
    /// Zenoh that cannot start is a warning and the run goes on without telemetry.
    fn start_telemetry(&mut self) -> Result<(), Failure> {
        self.stop_telemetry("fmi2ExitInitializationMode");
        if !self.telemetry.enabled {
            return Ok(());
        }
        match Stream::open(&self.telemetry, &self.name, &self.guid, &self.run.unit) {
            Ok(stream) => {
                if self.logger.wants(Level::Info) {
                    self.logger.log(
                        Level::Info,
                        &format!(
                            "telemetry: streaming {} outputs on {}/state to {}",
                            stream.width(),
                            stream.prefix(),
                            self.telemetry.endpoint
                        ),
                    );
                }
                if !stream.matched() {
                    self.logger.log(
                        Level::Warning,
                        &format!(
                            "telemetry: no recorder subscribed to {}/state at {} within telemetry.wait = {} s; streaming anyway (samples put before one subscribes are lost)",
                            stream.prefix(),
                            self.telemetry.endpoint,
                            self.telemetry.wait
                        ),
                    );
                }
                self.stream = Some(stream);
                self.publish_sample();
                Ok(())
            }
            Err(OpenError::Setting(message)) => Err(Failure(format!("telemetry: {message}"))),
            Err(OpenError::Unavailable(message)) => {
                self.logger.log(
                    Level::Warning,
                    &format!(
                        "telemetry: cannot start ({message}); the simulation goes on without it"
                    ),
                );
                Ok(())
            }
        }
    }

    /// Reads every Real output as `fmi2GetReal` would and pushes them at the current time.
    /// Allocation-free except once per batch; a failed read (none is expected) skips the sample.
    #[inline]
    fn publish_sample(&mut self) {
        if self.stream.is_none() {
            // Without telemetry: nothing to move out and back.
            return;
        }
        self.stream_sample();
    }

    /// [`Instance::publish_sample`] with a stream open (out of line: the step inlines only the
    /// check above).
    fn stream_sample(&mut self) {
        let Some(mut stream) = self.stream.take() else {
            return;
        };
        // Events first, as the Publisher does: the stream holds them before their sample.
        stream.watch(self.run.time, &self.run.unit);
        let (vrs, values) = stream.buffers();
        if self.get_real(vrs, values).is_ok() {
            stream.push(self.run.time);
        }
        self.stream = Some(stream);
    }

    /// Closes the stream, if one is open, logs what it sent and dropped (bounded by
    /// [`crate::telemetry::CLOSE_TIMEOUT`]) and returns the counts. `call` names the FMI
    /// function for the message.
    pub fn stop_telemetry(&mut self, call: &str) -> Option<PublisherStats> {
        let stream = self.stream.take()?;
        let (stats, level, text) = stream.close();
        self.logger.log(level, &format!("{call}: {text}"));
        Some(stats)
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> CallOutcome {
        self.run.machine = Machine::Terminated;
        self.trace(|| format!("fmi2Terminate at t = {} s", self.run.time));
        self.stop_telemetry("fmi2Terminate");
        Ok(Status::Ok)
    }

    /// `fmi2Reset`: back to the state right after instantiation (telemetry closed and off).
    pub fn reset(&mut self) -> CallOutcome {
        self.stop_telemetry("fmi2Reset");
        self.telemetry = TelemetrySettings::default();
        self.scratch_is = Scratch::Stale;
        self.run.clone_from(&self.pristine);
        self.trace(|| "fmi2Reset: start values restored".into());
        Ok(Status::Ok)
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> CallOutcome {
        let scratch = self.prepare_outputs(VarType::Real, vrs)?;
        let unit = self.reader(scratch);
        // The unit's own references in one batch; it refuses `telemetry.*` ones, which the
        // instance holds, so only then (or for an unknown one) go reference by reference.
        if unit.get_reals(vrs, out).is_ok() {
            return Ok(Status::Ok);
        }
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            match telemetry_field(VarType::Real, *vr) {
                Some(f) => *slot = self.telemetry.get_real(f),
                None => unit.get_reals(std::slice::from_ref(vr), std::slice::from_mut(slot))?,
            }
        }
        Ok(Status::Ok)
    }

    /// Refuses a `telemetry.*` write after initialisation (they are fixed parameters).
    fn telemetry_settable(&self, field: TelemetryField) -> Result<(), Failure> {
        if self.run.machine.initialized() {
            return Err(fail!(
                "variable `{}` cannot be set after initialisation (it is fixed)",
                telemetry_name(field)
            ));
        }
        Ok(())
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> CallOutcome {
        let scratch = self.prepare_outputs(VarType::Integer, vrs)?;
        let unit = self.reader(scratch);
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = unit.get_integer(*vr)?;
        }
        Ok(Status::Ok)
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> CallOutcome {
        let scratch = self.prepare_outputs(VarType::Boolean, vrs)?;
        let unit = self.reader(scratch);
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = i32::from(match telemetry_field(VarType::Boolean, *vr) {
                Some(f) => self.telemetry.get_boolean(f),
                None => unit.get_boolean(*vr)?,
            });
        }
        Ok(Status::Ok)
    }

    /// `fmi2GetString`: the pointers stay valid until the next call on this instance.
    pub fn get_string(&mut self, vrs: &[u32], out: &mut [*const c_char]) -> CallOutcome {
        let scratch = self.prepare_outputs(VarType::String, vrs)?;
        self.strings.clear();
        // The fields, not `reader`: `strings` is written while the unit is borrowed.
        let unit = if scratch {
            &self.scratch
        } else {
            &self.run.unit
        };
        for vr in vrs {
            let text = match telemetry_field(VarType::String, *vr) {
                Some(f) => c_text(self.telemetry.get_string(f)),
                None => c_text(unit.get_string(*vr)?),
            };
            self.strings.push(text);
        }
        for (slot, text) in out.iter_mut().zip(&self.strings) {
            *slot = text.as_ptr();
        }
        Ok(Status::Ok)
    }

    fn after_set(&mut self) {
        // Any write may change what the scratch copy computed.
        self.scratch_is = Scratch::Stale;
        // Any change before the end of initialisation may change the initial outputs.
        if !self.run.machine.initialized() {
            self.run.dirty = true;
        }
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> CallOutcome {
        let initialized = self.run.machine.initialized();
        for (vr, v) in vrs.iter().zip(values) {
            match telemetry_field(VarType::Real, *vr) {
                Some(f) => {
                    self.telemetry_settable(f)?;
                    self.telemetry
                        .set_real(f, *v)
                        .map_err(|e| Failure(e.to_string()))?;
                }
                None => {
                    self.after_set();
                    self.run.unit.set_real(*vr, *v, initialized)?;
                }
            }
        }
        Ok(Status::Ok)
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> CallOutcome {
        let initialized = self.run.machine.initialized();
        for (vr, v) in vrs.iter().zip(values) {
            // Before the write: a failed write may have changed part of the batch.
            self.after_set();
            self.run.unit.set_integer(*vr, *v, initialized)?;
        }
        Ok(Status::Ok)
    }

    /// `fmi2SetBoolean`: any non-zero `fmi2Boolean` is true.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> CallOutcome {
        let initialized = self.run.machine.initialized();
        for (vr, v) in vrs.iter().zip(values) {
            match telemetry_field(VarType::Boolean, *vr) {
                Some(f) => {
                    self.telemetry_settable(f)?;
                    self.telemetry.set_boolean(f, *v != 0);
                }
                None => {
                    self.after_set();
                    self.run.unit.set_boolean(*vr, *v != 0, initialized)?;
                }
            }
        }
        Ok(Status::Ok)
    }

    /// `fmi2SetString` (the texts are copied).
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> CallOutcome {
        let initialized = self.run.machine.initialized();
        for (vr, v) in vrs.iter().zip(values) {
            match telemetry_field(VarType::String, *vr) {
                Some(f) => {
                    self.telemetry_settable(f)?;
                    self.telemetry
                        .set_string(f, v)
                        .map_err(|e| Failure(e.to_string()))?;
                }
                None => {
                    self.after_set();
                    self.run.unit.set_string(*vr, v, initialized)?;
                }
            }
        }
        Ok(Status::Ok)
    }

    /// `fmi2DoStep`: advances the unit exactly over `[t, t + h]`. A fall with `stop_on_fall`,
    /// or a state that is no longer finite, ends the step at the instant of the fall with
    /// `fmi2Discard`. Allocation-free unless it logs.
    pub fn do_step(&mut self, t: f64, h: f64) -> CallOutcome {
        if !valid_step(h) {
            return Err(fail!(
                "communication step size h = {h} s must be a positive finite number"
            ));
        }
        let expected = self.run.time;
        if !t.is_finite() || !close(t, expected) {
            return Err(fail!(
                "currentCommunicationPoint = {t} s does not match the FMU's time {expected} s"
            ));
        }
        let end = t + h;
        if let Some(stop) = self.run.stop_time {
            if end > stop && !close(end, stop) {
                return Err(fail!(
                    "a step from {t} s by {h} s to {end} s passes the stop time {stop} s"
                ));
            }
        }
        if self.scratch_is == Scratch::Refreshed {
            // The scratch copy is the unit with the inputs as they are now applied: what the
            // step would do first. Take it (no copy, no allocation).
            std::mem::swap(&mut self.run.unit, &mut self.scratch);
        }
        self.scratch_is = Scratch::Stale;
        let report = self.run.unit.do_step(h)?;
        if let StepEnd::Ended {
            elapsed,
            fall_time,
            reason,
            earlier,
        } = report.end
        {
            let reached = t + elapsed;
            self.run.time = reached;
            self.run.terminated = true;
            self.run.machine = Machine::StepFailed;
            let message = if earlier {
                format!(
                    "fmi2DoStep: the robot fell at {fall_time} s ({reason}) before this step; stop_on_fall ends the run (fmi2Terminated, last successful time {t} s)"
                )
            } else {
                format!(
                    "fmi2DoStep: the robot fell at {reached} s ({reason}); stop_on_fall ends the run: fmi2Discard, fmi2Terminated true, fmi2LastSuccessfulTime {reached} s"
                )
            };
            self.logger.log(Level::Discard, &message);
            if let Some(stream) = self.stream.as_mut() {
                stream.event(fall_time, EventKind::Fallen, reason);
            }
            return Ok(Status::Discard);
        }
        if let Some(stream) = self.stream.as_mut() {
            if let Some((time, reason)) = report.fell {
                stream.event(time, EventKind::Fallen, reason);
            }
            if let Some(time) = report.recovered {
                stream.event(time, EventKind::Recovered, "");
            }
        }
        if self.logger.wants(Level::Event) {
            if let Some((time, reason)) = report.fell {
                self.logger.log(
                    Level::Event,
                    &format!("the robot fell at {time} s ({reason})"),
                );
            }
            if let Some(time) = report.recovered {
                self.logger.log(
                    Level::Event,
                    &format!("the robot recovered (static balance) at {time} s"),
                );
            }
        }
        self.run.time = end;
        self.publish_sample();
        Ok(Status::Ok)
    }

    /// `fmi2LastSuccessfulTime`: the end of the last completed step, or the fall instant.
    pub fn last_successful_time(&self) -> f64 {
        self.run.time
    }

    /// `fmi2Terminated`: whether the model asked to end the run.
    pub fn terminated(&self) -> bool {
        self.run.terminated
    }

    /// `fmi2GetFMUstate`: a new state (`handle == 0`) or an overwrite of an existing one.
    pub fn get_fmu_state(&mut self, handle: usize) -> Result<usize, Failure> {
        if handle == 0 {
            return Ok(self.snapshots.add(self.run.clone()));
        }
        let snapshot = self
            .snapshots
            .get_mut(handle)
            .ok_or_else(|| unknown_state(handle))?;
        snapshot.run.clone_from(&self.run);
        Ok(handle)
    }

    /// `fmi2SetFMUstate`: restores the run (life-cycle state, clocks, configuration,
    /// inputs, simulator), not the identity or the logger settings.
    pub fn set_fmu_state(&mut self, handle: usize) -> CallOutcome {
        let snapshot = self
            .snapshots
            .get(handle)
            .ok_or_else(|| unknown_state(handle))?;
        self.scratch_is = Scratch::Stale;
        self.run.clone_from(&snapshot.run);
        Ok(Status::Ok)
    }

    /// `fmi2FreeFMUstate` (`handle == 0` is a no-op).
    pub fn free_fmu_state(&mut self, handle: usize) -> CallOutcome {
        if handle == 0 || self.snapshots.remove(handle) {
            Ok(Status::Ok)
        } else {
            Err(unknown_state(handle))
        }
    }

    /// The serialized bytes of a state (`fmi2SerializedFMUstateSize`, `fmi2SerializeFMUstate`).
    pub fn serialize(&self, handle: usize) -> Result<Vec<u8>, Failure> {
        let snapshot = self
            .snapshots
            .get(handle)
            .ok_or_else(|| unknown_state(handle))?;
        Ok(envelope::encode(&snapshot.run, &self.guid_hash))
    }

    /// `fmi2DeSerializeFMUstate`: validates `bytes` and stores them in a new state
    /// (`handle == 0`) or over an existing one.
    pub fn deserialize(&mut self, bytes: &[u8], handle: usize) -> Result<usize, Failure> {
        let run = envelope::decode(bytes, &self.guid_hash, &self.pristine.unit)
            .map_err(|e| Failure(e.to_string()))?;
        if handle == 0 {
            return Ok(self.snapshots.add(run));
        }
        let snapshot = self
            .snapshots
            .get_mut(handle)
            .ok_or_else(|| unknown_state(handle))?;
        snapshot.run = run;
        Ok(handle)
    }

    /// The value references of the unit's Real outputs (the telemetry columns).
    #[cfg(test)]
    pub fn real_output_vrs(&self) -> Vec<u32> {
        self.run
            .unit
            .real_outputs()
            .into_iter()
            .map(|(vr, ..)| vr)
            .collect()
    }

    /// How many FMU states this instance holds.
    #[cfg(test)]
    pub fn live_states(&self) -> usize {
        self.snapshots.len()
    }

    /// The value reference of the model unit's Real variable `name`.
    #[cfg(test)]
    pub fn real_vr(&self, name: &str) -> Option<u32> {
        self.model_vr(name, VarType::Real)
    }

    /// The value reference of the model unit's variable of type `t` named `name`.
    #[cfg(test)]
    pub fn model_vr(&self, name: &str, t: VarType) -> Option<u32> {
        match &self.run.unit {
            AnyUnit::Model(u) => ipm::unit::vr_named(u.variables(), t, name),
            AnyUnit::Engine(_) => None,
        }
    }
}

fn unknown_state(handle: usize) -> Failure {
    fail!("FMU state {handle:#x} was not made by this instance or has been freed")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ipm::models::ModelKind;

    /// A co-simulation instance of `kind` named `name`, without logger (tests only).
    pub(crate) fn instance(kind: UnitKind, name: &str) -> Box<Instance> {
        let guid = crate::package::guid(kind);
        let args = InstantiateArgs {
            name,
            fmu_type: FMI2_CO_SIMULATION,
            guid: &guid,
            resources: None,
            logger: None,
            environment: std::ptr::null_mut(),
            logging_on: false,
        };
        Instance::new(&args).unwrap_or_else(|e| panic!("{e}"))
    }

    fn lipm() -> Box<Instance> {
        instance(ModelKind::Lipm.into(), "t")
    }

    fn started() -> Box<Instance> {
        let mut i = lipm();
        i.setup_experiment(None, 0.0, Some(5.0)).ok();
        i.enter_initialization_mode().ok();
        i.exit_initialization_mode().ok();
        i
    }

    #[test]
    fn wrong_guid_or_type_is_refused_with_a_reason() {
        let guid = crate::package::guid(ModelKind::Lipm);
        let mut args = InstantiateArgs {
            name: "t",
            fmu_type: FMI2_MODEL_EXCHANGE,
            guid: &guid,
            resources: None,
            logger: None,
            environment: std::ptr::null_mut(),
            logging_on: false,
        };
        assert!(Instance::new(&args)
            .err()
            .unwrap_or_default()
            .contains("Co-Simulation only"));
        args.fmu_type = FMI2_CO_SIMULATION;
        args.guid = "{nope}";
        assert!(Instance::new(&args)
            .err()
            .unwrap_or_default()
            .contains("GUID"));
        args.guid = &guid;
        args.name = "";
        assert!(Instance::new(&args).is_err());
    }

    #[test]
    fn step_checks_time_size_and_stop() {
        let mut i = started();
        assert!(i.do_step(0.0, 0.0).is_err());
        assert!(i.do_step(0.0, f64::NAN).is_err());
        assert!(i.do_step(0.1, 0.001).is_err());
        assert_eq!(i.do_step(0.0, 0.001), Ok(Status::Ok));
        assert_eq!(i.do_step(0.001 + 1e-15, 0.001), Ok(Status::Ok));
        assert!(i.do_step(0.002, 10.0).is_err());
    }

    #[test]
    fn fall_with_stop_on_fall_discards_at_the_fall_instant() {
        let mut i = lipm();
        i.set_boolean(&[0], &[7]).ok();
        let xd0 = i.real_vr("init.xd0").unwrap_or(0);
        assert_eq!(i.set_real(&[xd0], &[0.4]), Ok(Status::Ok));
        i.enter_initialization_mode().ok();
        i.exit_initialization_mode().ok();
        // The capture point starts beyond the foot: fallen at once, the first step discards.
        assert_eq!(i.do_step(0.0, 0.1), Ok(Status::Discard));
        assert!(i.terminated());
        assert_eq!(i.machine(), Machine::StepFailed);
        assert_eq!(i.last_successful_time(), 0.0);
    }

    #[test]
    fn fall_inside_a_step_reports_its_time() {
        let mut i = lipm();
        i.set_boolean(&[0], &[1]).ok();
        let xd0 = i.real_vr("init.xd0").unwrap_or(0);
        i.set_real(&[xd0], &[0.0]).ok();
        // A steady 30 N push needs a CoP beyond the foot: the robot stands, then falls.
        let push = i.real_vr("input.push").unwrap_or(0);
        assert_eq!(i.set_real(&[push], &[30.0]), Ok(Status::Ok));
        i.enter_initialization_mode().ok();
        i.exit_initialization_mode().ok();
        assert_eq!(i.do_step(0.0, 1.0), Ok(Status::Discard));
        let t = i.last_successful_time();
        assert!(t > 0.0 && t < 1.0, "{t}");
        let fallen = i.model_vr("fallen", VarType::Boolean);
        let mut out = [0];
        i.get_boolean(&[fallen.unwrap_or(0)], &mut out).ok();
        assert_eq!(out, [1]);
    }

    #[test]
    fn states_round_trip_and_foreign_handles_fail() {
        let mut i = started();
        let h = i.get_fmu_state(0).unwrap_or(0);
        i.do_step(0.0, 0.5).ok();
        assert!(i.set_fmu_state(h).is_ok());
        assert_eq!(i.run.time, 0.0);
        assert!(i.set_fmu_state(h + 1).is_err());
        let bytes = i.serialize(h).unwrap_or_default();
        let h2 = i.deserialize(&bytes, 0).unwrap_or(0);
        assert_eq!(i.serialize(h2).unwrap_or_default(), bytes);
        assert!(i.free_fmu_state(h).is_ok() && i.free_fmu_state(h).is_err());
        assert_eq!(i.live_states(), 1);
    }

    #[test]
    fn unknown_category_is_refused() {
        let mut i = lipm();
        assert!(i.set_debug_logging(true, &[b"logEvents"]).is_ok());
        assert!(i
            .set_debug_logging(true, &[b"logWhatever"])
            .unwrap_err()
            .0
            .contains("logWhatever"));
    }
}
