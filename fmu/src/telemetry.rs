//! Streaming an instance's outputs over Zenoh (`telemetry.enabled = true`): one
//! [`ipm::telemetry::Publisher`] per instance, with its own session, opened at
//! `fmi2ExitInitializationMode` and closed at `fmi2Terminate`, `fmi2Reset` or
//! `fmi2FreeInstance`.
//!
//! The columns are the unit's Real outputs (names and units from its variable table), in table
//! order, for every unit alike. A sample holds exactly what `fmi2GetReal` returns at that
//! instant. Pushing only appends to the publisher's buffers (a small allocation once per batch
//! of 1000 samples); a sender thread owns the network, and when its queue is full samples are
//! dropped and counted, never waited for. Zenoh's runtime threads outlive the instance; the
//! library is linked NODELETE (`build.rs`), so a host's `dlclose` leaves them valid code.

use std::time::Duration;

use ipm::telemetry::signals::OutputEvents;
use ipm::telemetry::{
    EventKind, Publisher, PublisherConfig, PublisherStats, Signal, TelemetryError, ZenohOptions,
};
use ipm::unit::telemetry::TelemetrySettings;
use ipm::unit::VarType;
use serde_json::Value;

use crate::any_unit::AnyUnit;
use crate::json::number;
use crate::logger::Level;

/// How long closing waits for queued samples to go out before it gives up (and counts them
/// as dropped): bounds `fmi2Terminate`, `fmi2Reset` and `fmi2FreeInstance`.
pub const CLOSE_TIMEOUT: Duration = Duration::from_secs(2);

/// An open stream: the publisher and the buffers one sample is read into.
pub struct Stream {
    publisher: Publisher,
    vrs: Vec<u32>,
    values: Vec<f64>,
    /// `ipm/<run>/<unit>`, for messages.
    prefix: String,
    /// The unit's `steps.done` (Integer) and `strategy` (String) outputs, if it has them.
    steps_vr: Option<u32>,
    strategy_vr: Option<u32>,
    /// Their changes are `step_placed` and `strategy_switch` events.
    events: OutputEvents,
}

/// The unit's `steps.done` and `strategy` outputs now (`None` where it has none).
fn engine_outputs(
    unit: &AnyUnit,
    steps: Option<u32>,
    strategy: Option<u32>,
) -> (Option<i32>, Option<&str>) {
    (
        steps.and_then(|vr| unit.get_integer(vr).ok()),
        strategy.and_then(|vr| unit.get_string(vr).ok()),
    )
}

/// Why a stream did not open.
pub enum OpenError {
    /// A setting Zenoh refused: the instance call fails with this message.
    Setting(String),
    /// Zenoh could not start: the simulation goes on without telemetry (logged as a warning).
    Unavailable(String),
}

impl Stream {
    /// Opens the stream of `unit` as the settings say; `instance` and `guid` identify the FMU
    /// in the announced parameters.
    pub fn open(
        settings: &TelemetrySettings,
        instance: &str,
        guid: &str,
        unit: &AnyUnit,
    ) -> Result<Stream, OpenError> {
        let unit_name = settings.unit_name(instance);
        let mut config = PublisherConfig::new(settings.run.clone(), unit_name.clone());
        config.zenoh = ZenohOptions::connect_to(settings.endpoint.clone());
        config.wait_for_subscriber = Duration::from_secs_f64(settings.wait);
        config.close_timeout = CLOSE_TIMEOUT;
        let outputs = unit.real_outputs();
        let signals: Vec<Signal> = outputs
            .iter()
            .map(|(_, name, symbol)| Signal {
                name: name.clone(),
                si_unit: (*symbol).to_string(),
            })
            .collect();
        let vrs: Vec<u32> = outputs.iter().map(|(vr, ..)| *vr).collect();
        let mut params = unit.parameter_values();
        params.insert("telemetry.enabled".into(), Value::Bool(settings.enabled));
        params.insert(
            "telemetry.endpoint".into(),
            Value::String(settings.endpoint.clone()),
        );
        params.insert("telemetry.run".into(), Value::String(settings.run.clone()));
        params.insert("telemetry.unit".into(), Value::String(unit_name.clone()));
        params.insert("telemetry.wait".into(), number(settings.wait));
        params.insert("fmi.instance_name".into(), Value::String(instance.into()));
        params.insert("fmi.guid".into(), Value::String(guid.into()));
        params.insert(
            "fmi.model_identifier".into(),
            Value::String(unit.kind().identifier().into()),
        );
        let publisher =
            Publisher::open(config, signals, Value::Object(params)).map_err(|e| match e {
                TelemetryError::Endpoint { endpoint, reason } => OpenError::Setting(format!(
                    "`telemetry.endpoint` = \"{endpoint}\" is invalid: {reason}"
                )),
                TelemetryError::Key(k) => {
                    OpenError::Setting(format!("`telemetry.run`/`telemetry.unit`: {k}"))
                }
                other => OpenError::Unavailable(other.to_string()),
            })?;
        // Engines report their recovery strategy and footsteps as outputs; their changes are
        // the events a recording wants (the first value is the baseline, not an event).
        let steps_vr = unit.output_vr("steps.done", VarType::Integer);
        let strategy_vr = unit.output_vr("strategy", VarType::String);
        let (steps, strategy) = engine_outputs(unit, steps_vr, strategy_vr);
        Ok(Stream {
            publisher,
            steps_vr,
            strategy_vr,
            events: OutputEvents::new(steps, strategy),
            values: vec![0.0; vrs.len()],
            vrs,
            prefix: format!("ipm/{}/{unit_name}", settings.run),
        })
    }

    /// The output references and the buffer one sample is read into.
    pub fn buffers(&mut self) -> (&[u32], &mut [f64]) {
        (&self.vrs, &mut self.values)
    }

    /// Pushes the sample in the buffer at `time` (never blocks).
    pub fn push(&mut self, time: f64) {
        self.publisher.push(time, &self.values);
    }

    /// Sends `step_placed` and `strategy_switch` events for what changed in `unit` since the
    /// last call (never blocks; units without those outputs send none).
    pub fn watch(&mut self, time: f64, unit: &AnyUnit) {
        let (steps, strategy) = engine_outputs(unit, self.steps_vr, self.strategy_vr);
        for (kind, detail) in self.events.detect(steps, strategy) {
            self.publisher.event(time, kind, &detail);
        }
    }

    /// Sends an event (never blocks).
    pub fn event(&mut self, time: f64, kind: EventKind, detail: &str) {
        self.publisher.event(time, kind, detail);
    }

    /// `ipm/<run>/<unit>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// How many signals a sample has.
    pub fn width(&self) -> usize {
        self.vrs.len()
    }

    /// Whether a recorder subscribed within `telemetry.wait`.
    pub fn matched(&self) -> bool {
        self.publisher.stats().subscriber_matched
    }

    /// Closes the stream (bounded by [`CLOSE_TIMEOUT`]) and says what it did: the level and
    /// text of the report line.
    pub fn close(self) -> (PublisherStats, Level, String) {
        let prefix = self.prefix;
        let stats = self.publisher.close();
        let (level, text) = report(&prefix, &stats);
        (stats, level, text)
    }
}

/// The report line of a closed stream: info if every sample went out, a warning otherwise.
pub fn report(prefix: &str, s: &PublisherStats) -> (Level, String) {
    let mut text = format!(
        "telemetry {prefix}: {} samples, {} sent, {} dropped",
        s.samples, s.samples_sent, s.samples_dropped
    );
    if s.events_sent + s.events_dropped > 0 {
        text.push_str(&format!(
            "; {} events, {} dropped",
            s.events_sent + s.events_dropped,
            s.events_dropped
        ));
    }
    if s.close_timed_out {
        text.push_str(&format!(
            " (the recorder did not take the rest within {} s)",
            CLOSE_TIMEOUT.as_secs_f64()
        ));
    }
    text.push_str(&s.confirmation());
    if let Some(e) = &s.last_error {
        text.push_str(&format!("; last error: {e}"));
    }
    let level = if s.samples_dropped > 0 || s.events_dropped > 0 || s.unconfirmed() > 0 {
        Level::Warning
    } else {
        Level::Info
    };
    (level, text)
}

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};

    use ipm::models::ModelKind;
    use ipm::telemetry::format::{decode, Message};
    use ipm::telemetry::{Role, TelemetrySession, ZenohOptions};
    use ipm::unit::telemetry::TELEMETRY_VR;
    use ipm::unit::UnitKind;
    use zenoh::Wait;

    use crate::instance::tests::instance;
    use crate::instance::{Instance, Status};

    fn free_port() -> u16 {
        let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
        l.local_addr().expect("local address").port()
    }

    /// Switches telemetry on (before initialisation) towards `endpoint` as run `run`.
    fn enable(i: &mut Instance, endpoint: &str, run: &str, wait: f64) {
        assert_eq!(i.set_boolean(&[TELEMETRY_VR], &[1]), Ok(Status::Ok));
        assert_eq!(
            i.set_string(&[TELEMETRY_VR, TELEMETRY_VR + 1], &[endpoint, run]),
            Ok(Status::Ok)
        );
        assert_eq!(i.set_real(&[TELEMETRY_VR], &[wait]), Ok(Status::Ok));
    }

    fn start(i: &mut Instance) {
        assert_eq!(i.setup_experiment(None, 0.0, None), Ok(Status::Ok));
        assert_eq!(i.enter_initialization_mode(), Ok(Status::Ok));
        assert_eq!(i.exit_initialization_mode(), Ok(Status::Ok));
    }

    /// What an in-process recorder received: (unit, time, values) per sample, in order.
    type Received = Arc<Mutex<Vec<(String, f64, Vec<f64>)>>>;

    fn listen(endpoint: &str, key: &str) -> (TelemetrySession, impl Drop, Received) {
        let session = TelemetrySession::open(&ZenohOptions::listen_on(endpoint), Role::Recorder)
            .expect("a listening session");
        let got: Received = Arc::default();
        let sink = Arc::clone(&got);
        let sub = session
            .zenoh()
            .declare_subscriber(key.to_string())
            .callback(move |s| {
                if let Ok(Message::State(b)) = decode(&s.payload().to_bytes()) {
                    let mut g = sink.lock().unwrap_or_else(|e| e.into_inner());
                    for (k, t) in b.time.iter().enumerate() {
                        let row = b.values.iter().map(|col| col[k]).collect();
                        g.push((b.unit.clone(), *t, row));
                    }
                }
            })
            .wait()
            .expect("a subscriber");
        (session, sub, got)
    }

    fn wait_for(got: &Received, n: usize) -> Vec<(String, f64, Vec<f64>)> {
        let end = Instant::now() + Duration::from_secs(20);
        loop {
            let g = got.lock().unwrap_or_else(|e| e.into_inner()).clone();
            if g.len() >= n || Instant::now() > end {
                return g;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Steps `i` `n` times by `h`, returning (time, every Real output) at the start and after
    /// each step, as a host reads them.
    fn run(i: &mut Instance, n: usize, h: f64) -> Vec<(f64, Vec<f64>)> {
        let vrs: Vec<u32> = i.real_output_vrs();
        let read = |i: &mut Instance, t: f64| {
            let mut out = vec![0.0; vrs.len()];
            assert_eq!(i.get_real(&vrs, &mut out), Ok(Status::Ok));
            (t, out)
        };
        let mut rows = vec![read(i, 0.0)];
        let mut t = 0.0;
        for k in 1..=n {
            assert_eq!(i.do_step(t, h), Ok(Status::Ok));
            t = k as f64 * h;
            rows.push(read(i, i.last_successful_time()));
        }
        rows
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn every_sample_arrives_equal_to_get_real_and_results_do_not_change() {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let (session, sub, got) = listen(&endpoint, "ipm/ut/**");
        let mut expected = Vec::new();
        for (kind, name, steps) in [
            (UnitKind::Model(ModelKind::Lippfm), "plant x", 300),
            (UnitKind::WalkingEngine, "engine", 150),
        ] {
            let mut on = instance(kind, name);
            enable(&mut on, &endpoint, "ut", 5.0);
            start(&mut on);
            let rows = run(&mut on, steps, 0.001);
            let stats = on.stop_telemetry("test").expect("a stream was open");
            assert_eq!(stats.samples, steps as u64 + 1, "{kind}");
            assert_eq!(stats.samples_dropped, 0, "{kind}: {stats:?}");
            assert!(stats.subscriber_matched, "{kind}");
            // The same run without telemetry: bit for bit the same outputs.
            let mut off = instance(kind, name);
            start(&mut off);
            let plain = run(&mut off, steps, 0.001);
            for (a, b) in rows.iter().zip(&plain) {
                assert_eq!(bits(&a.1), bits(&b.1), "{kind} at {}", a.0);
            }
            expected.push((kind, ipm::unit::telemetry::to_key_chunk(name), rows));
        }
        let total: usize = expected.iter().map(|(_, _, r)| r.len()).sum();
        let received = wait_for(&got, total);
        assert_eq!(received.len(), total);
        for (kind, unit, rows) in &expected {
            let mine: Vec<_> = received.iter().filter(|(u, ..)| u == unit).collect();
            assert_eq!(mine.len(), rows.len(), "{kind}");
            for ((_, t, v), (time, want)) in mine.iter().zip(rows) {
                assert_eq!(t.to_bits(), time.to_bits(), "{kind}");
                assert_eq!(bits(v), bits(want), "{kind} at {time}");
            }
        }
        drop(sub);
        session.close();
    }

    #[test]
    fn a_rollback_continues_the_stream_from_the_restored_time() {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let (session, sub, got) = listen(&endpoint, "ipm/rb/**");
        let mut i = instance(ModelKind::Lipm.into(), "lipm");
        enable(&mut i, &endpoint, "rb", 5.0);
        start(&mut i);
        let h = 0.01;
        for k in 0..10 {
            assert_eq!(i.do_step(k as f64 * h, h), Ok(Status::Ok));
        }
        let state = i.get_fmu_state(0).expect("a state");
        for k in 10..20 {
            assert_eq!(i.do_step(k as f64 * h, h), Ok(Status::Ok));
        }
        assert_eq!(i.set_fmu_state(state), Ok(Status::Ok));
        for k in 10..15 {
            assert_eq!(i.do_step(k as f64 * h, h), Ok(Status::Ok));
        }
        let stats = i.stop_telemetry("test").expect("open");
        assert_eq!(stats.samples, 26);
        let received = wait_for(&got, 26);
        let times: Vec<f64> = received.iter().map(|(_, t, _)| *t).collect();
        assert_eq!(times.len(), 26);
        // 0, 0.01 .. 0.2, then back to 0.11 .. 0.15 after the rollback (the instance's time
        // after a step from t by h is t + h).
        assert_eq!(times[20], 19.0 * h + h);
        assert_eq!(times[21], 10.0 * h + h);
        assert_eq!(times[11], times[21]);
        // The replayed samples equal the first pass bit for bit.
        for k in 0..5 {
            assert_eq!(bits(&received[11 + k].2), bits(&received[21 + k].2));
        }
        drop(sub);
        session.close();
    }

    #[test]
    fn nobody_listening_never_fails_or_hangs() {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut i = instance(ModelKind::Lipm.into(), "alone");
        enable(&mut i, &endpoint, "alone", 0.2);
        let t0 = Instant::now();
        start(&mut i);
        let started = t0.elapsed();
        assert!(started < Duration::from_secs(3), "{started:?}");
        for k in 0..2000 {
            assert_eq!(i.do_step(k as f64 * 0.001, 0.001), Ok(Status::Ok));
        }
        let t1 = Instant::now();
        assert_eq!(i.terminate(), Ok(Status::Ok));
        let closed = t1.elapsed();
        assert!(closed < Duration::from_secs(5), "{closed:?}");
        // Terminate closed it; reset and free have nothing left to close.
        assert!(i.stop_telemetry("test").is_none());
        assert_eq!(i.reset(), Ok(Status::Ok));
    }

    #[test]
    fn bad_settings_are_refused_by_name_and_fixed_after_init() {
        let mut i = instance(ModelKind::Lipm.into(), "bad");
        for (vr, value, name) in [
            (TELEMETRY_VR, "udp/127.0.0.1:7447", "telemetry.endpoint"),
            (TELEMETRY_VR, "tcp/127.0.0.1", "telemetry.endpoint"),
            (TELEMETRY_VR + 1, "a/b", "telemetry.run"),
            (TELEMETRY_VR + 2, "x y", "telemetry.unit"),
        ] {
            let e = i.set_string(&[vr], &[value]).expect_err(value).0;
            assert!(e.contains(name) && e.contains(value), "{e}");
        }
        assert!(i.set_real(&[TELEMETRY_VR], &[-1.0]).is_err());
        let mut out = [std::ptr::null(); 3];
        assert!(i
            .get_string(
                &[TELEMETRY_VR, TELEMETRY_VR + 1, TELEMETRY_VR + 2],
                &mut out
            )
            .is_ok());
        enable(&mut i, "tcp/127.0.0.1:1", "r", 0.0);
        let mut b = [0];
        assert!(i.get_boolean(&[TELEMETRY_VR], &mut b).is_ok() && b == [1]);
        assert_eq!(i.reset(), Ok(Status::Ok));
        assert!(i.get_boolean(&[TELEMETRY_VR], &mut b).is_ok() && b == [0]);
        start(&mut i);
        let e = i.set_boolean(&[TELEMETRY_VR], &[1]).expect_err("fixed").0;
        assert!(e.contains("telemetry.enabled") && e.contains("after initialisation"));
        assert!(i.set_string(&[TELEMETRY_VR + 1], &["r2"]).is_err());
    }
}

#[cfg(test)]
mod engine_events {
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};

    use ipm::engine::unit::engine_variables;
    use ipm::telemetry::format::{decode, Message};
    use ipm::telemetry::{EventKind, Role, TelemetrySession, ZenohOptions};
    use ipm::unit::telemetry::TELEMETRY_VR;
    use ipm::unit::UnitKind;
    use zenoh::Wait;

    use crate::instance::tests::instance;
    use crate::instance::{Instance, Status};

    type Events = Arc<Mutex<Vec<(EventKind, String)>>>;

    /// A recorder session on a free loopback port collecting the events of run `run`; a
    /// WalkingEngine instance streaming to it, initialised.
    fn walker_and_listener(
        run: &str,
    ) -> (
        Box<Instance>,
        TelemetrySession,
        zenoh::pubsub::Subscriber<()>,
        Events,
    ) {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a loopback port")
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let session = TelemetrySession::open(&ZenohOptions::listen_on(&endpoint), Role::Recorder)
            .expect("a listening session");
        let got: Events = Arc::default();
        let sink = Arc::clone(&got);
        let sub = session
            .zenoh()
            .declare_subscriber(format!("ipm/{run}/**"))
            .callback(move |s| {
                if let Ok(Message::Event(e)) = decode(&s.payload().to_bytes()) {
                    sink.lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((e.kind, e.detail));
                }
            })
            .wait()
            .expect("a subscriber");
        let mut i = instance(UnitKind::WalkingEngine, "walker");
        assert_eq!(i.set_boolean(&[TELEMETRY_VR], &[1]), Ok(Status::Ok));
        assert_eq!(
            i.set_string(&[TELEMETRY_VR, TELEMETRY_VR + 1], &[&endpoint, run]),
            Ok(Status::Ok)
        );
        assert_eq!(i.setup_experiment(None, 0.0, None), Ok(Status::Ok));
        assert_eq!(i.enter_initialization_mode(), Ok(Status::Ok));
        assert_eq!(i.exit_initialization_mode(), Ok(Status::Ok));
        (i, session, sub, got)
    }

    /// The details of the `kind` events received, once there are `n` (or after 10 s).
    fn details(got: &Events, kind: EventKind, n: usize) -> Vec<String> {
        let end = Instant::now() + Duration::from_secs(10);
        loop {
            let found: Vec<String> = got
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .iter()
                .filter(|(k, _)| *k == kind)
                .map(|(_, d)| d.clone())
                .collect();
            if found.len() >= n || Instant::now() > end {
                return found;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn engine_vr(name: &str) -> u32 {
        engine_variables()
            .into_iter()
            .find(|v| v.name == name)
            .map(|v| v.vr)
            .expect("an engine variable")
    }

    #[test]
    fn a_walking_engine_streams_a_step_placed_event_per_footstep() {
        let (mut i, _session, _sub, got) = walker_and_listener("ev");
        for k in 0..3000 {
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Ok(Status::Ok));
        }
        let mut steps = [0];
        assert_eq!(
            i.get_integer(&[engine_vr("steps.done")], &mut steps),
            Ok(Status::Ok)
        );
        i.stop_telemetry("test");
        assert!(
            steps[0] >= 2,
            "the default command walks: {} steps",
            steps[0]
        );
        let placed = details(&got, EventKind::StepPlaced, steps[0] as usize);
        let expected: Vec<String> = (1..=steps[0]).map(|n| format!("{n} steps done")).collect();
        assert_eq!(placed, expected);
    }

    #[test]
    fn a_pushed_walking_engine_streams_each_strategy_switch() {
        let (mut i, _session, _sub, got) = walker_and_listener("sw");
        let (strategy_vr, push_vr) = (engine_vr("strategy"), engine_vr("push.fx"));
        let strategy = |i: &mut Instance| {
            let mut out = [std::ptr::null()];
            assert_eq!(i.get_string(&[strategy_vr], &mut out), Ok(Status::Ok));
            // SAFETY: fmi2GetString's strings stay valid until the next call on the instance,
            // and the text is copied before that.
            unsafe { std::ffi::CStr::from_ptr(out[0]) }
                .to_string_lossy()
                .into_owned()
        };
        // 4 N s forward while walking: more than ankle and hip recover (engine_push.rs).
        let mut last = strategy(&mut i);
        let mut switches = Vec::new();
        for k in 0..3000 {
            let force = if (1000..1100).contains(&k) { 40.0 } else { 0.0 };
            assert_eq!(i.set_real(&[push_vr], &[force]), Ok(Status::Ok));
            assert_eq!(i.do_step(k as f64 * 1e-3, 1e-3), Ok(Status::Ok));
            let now = strategy(&mut i);
            if now != last {
                switches.push(now.clone());
                last = now;
            }
        }
        i.stop_telemetry("test");
        assert!(
            switches.len() >= 2,
            "the push makes the engine switch strategy and back: {switches:?}"
        );
        assert_eq!(
            details(&got, EventKind::StrategySwitch, switches.len()),
            switches
        );
    }
}
