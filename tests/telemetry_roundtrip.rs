//! End to end in one process: publisher -> Zenoh (TCP loopback) -> recorder -> MCAP + RRD, read
//! back with the mcap crate; plus crash salvage, full disk, malformed messages and no
//! overwrite, without the network.

use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ipm::models::ModelKind;
use ipm::params::Params;
use ipm::run::{run_case, Observer, Sample};
use ipm::strategy::StrategySet;
use ipm::telemetry::mcap_sink::McapSink;
use ipm::telemetry::protobuf::decode_flat;
use ipm::telemetry::recorder::{Ingest, RecorderConfig};
use ipm::telemetry::recover::recover_mcap;
use ipm::telemetry::sink::{Sink, Sinks};
use ipm::telemetry::{
    format, model_signals, Publisher, PublisherConfig, Recorder, Role, StateBatch,
    TelemetrySession, ZenohOptions,
};
use ipm_viewer::RrdSink;
use zenoh::Wait;

struct Collect(Vec<Sample>);
impl Observer for Collect {
    fn on_sample(&mut self, s: &Sample) {
        self.0.push(*s);
    }
}

fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind a loopback port");
    l.local_addr().expect("local address").port()
}

const ANKLE: StrategySet = StrategySet {
    ankle: true,
    hip: false,
    height: false,
};

fn reference() -> Vec<Sample> {
    let mut c = Collect(Vec::new());
    run_case(ModelKind::Lipm, &Params::default(), ANKLE, 0.0, 0.1, &mut c).expect("runs");
    c.0
}

/// (topic, message, log_time, publish_time) of every message in an MCAP file; protobuf state
/// messages become `{"time": .., "<signal>": ..}` with the signal names of the channel.
fn read_mcap(path: &PathBuf) -> Vec<(String, serde_json::Value, u64, u64)> {
    let bytes = std::fs::read(path).expect("read mcap");
    mcap::MessageStream::new(&bytes)
        .expect("an MCAP file")
        .map(|m| {
            let m = m.expect("a message");
            let value = if m.channel.topic.ends_with("/state") {
                let names: Vec<String> =
                    serde_json::from_str(&m.channel.metadata["signals"]).expect("signal names");
                let values = decode_flat(&m.data).expect("a flat protobuf message");
                assert_eq!(values.len(), names.len() + 1, "time + one field per signal");
                let mut obj = serde_json::Map::new();
                obj.insert("time".into(), values[0].into());
                for (n, v) in names.iter().zip(&values[1..]) {
                    obj.insert(n.clone(), (*v).into());
                }
                serde_json::Value::Object(obj)
            } else if m.channel.message_encoding == "protobuf" {
                // The events' foxglove.Log twin (checked by the Python tests).
                serde_json::Value::Null
            } else {
                serde_json::from_slice(&m.data).expect("json")
            };
            (m.channel.topic.clone(), value, m.log_time, m.publish_time)
        })
        .collect()
}

/// The samples of one unit: the messages of its state channel `topic`, in order.
fn samples_of(
    msgs: &[(String, serde_json::Value, u64, u64)],
    topic: &str,
) -> Vec<serde_json::Value> {
    msgs.iter()
        .filter(|m| m.0 == topic)
        .map(|(_, v, log, publish)| {
            assert_eq!(log, publish, "log_time = publish_time");
            v.clone()
        })
        .collect()
}

#[test]
fn every_published_sample_reaches_mcap_with_the_simulations_values() {
    let dir = tempfile::tempdir().expect("tempdir");
    let expected = reference();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");

    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("run.mcap")).expect("mcap"),
    ));
    sinks.push(Box::new(
        RrdSink::create(&dir.path().join("run.rrd"), "t1").expect("rrd"),
    ));
    let mut cfg = RecorderConfig::new("ipm/t1/**");
    cfg.zenoh = ZenohOptions::listen_on(endpoint.clone());
    let recorder = Recorder::start(&cfg, sinks).expect("recorder starts");
    let n = expected.len() as u64;
    let handle = std::thread::spawn(move || {
        let stop = AtomicBool::new(false);
        recorder.run(&stop, Some(n))
    });

    let mut pc = PublisherConfig::new("t1", "lipm");
    pc.zenoh = ZenohOptions::connect_to(endpoint);
    pc.batch_len = 100;
    pc.wait_for_subscriber = Duration::from_secs(10);
    let signals = model_signals(ModelKind::Lipm);
    let mut p = Publisher::open(
        pc,
        signals,
        serde_json::json!({"model": "lipm", "xdot0": 0.1}),
    )
    .expect("publisher starts");
    run_case(ModelKind::Lipm, &Params::default(), ANKLE, 0.0, 0.1, &mut p).expect("runs");
    let stats = p.close();
    assert!(stats.subscriber_matched);
    assert_eq!(stats.samples, n);
    assert_eq!(stats.samples_sent, n, "{stats:?}");
    assert_eq!(stats.samples_dropped, 0);
    assert_eq!(stats.events_dropped, 0, "{stats:?}");
    assert!(stats.events_sent >= 1, "{stats:?}");

    let (rstats, files) = handle.join().expect("recorder thread").expect("recording");
    assert_eq!(rstats.samples, n);
    assert_eq!(
        rstats.malformed + rstats.foreign + rstats.missing_messages,
        0
    );
    assert_eq!(files.len(), 2);
    assert!(std::fs::metadata(&files[1]).expect("rrd").len() > 0);

    let msgs = read_mcap(&files[0]);
    let topics: std::collections::BTreeSet<&str> = msgs
        .iter()
        .map(|m| m.0.as_str())
        .filter(|t| t.starts_with("ipm/t1/lipm/state"))
        .collect();
    // One state channel, one message per sample.
    assert_eq!(
        topics.into_iter().collect::<Vec<_>>(),
        ["ipm/t1/lipm/state"]
    );
    let states = samples_of(&msgs, "ipm/t1/lipm/state");
    assert_eq!(states.len(), expected.len());
    for (v, s) in states.iter().zip(&expected) {
        assert_eq!(v["time"].as_f64(), Some(s.time));
        assert_eq!(v["com.x"].as_f64(), Some(s.outputs.x));
        assert_eq!(v["com.xd"].as_f64(), Some(s.outputs.xd));
        assert_eq!(v["cp"].as_f64(), Some(s.outputs.cp));
        assert_eq!(v["applied.cop"].as_f64(), Some(s.input.cop));
    }
    let events: Vec<_> = msgs.iter().filter(|m| m.0 == "ipm/t1/lipm/event").collect();
    assert!(
        events.iter().any(|e| e.1["kind"] == "recovered"),
        "{events:?}"
    );
}

/// The order a subscriber sees: a unit's events arrive before the batch holding the sample at
/// their time, so a recorder that stops at the last sample (`--samples N`) has them all.
#[test]
fn events_arrive_before_the_sample_at_their_time() {
    let expected = reference();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let session = TelemetrySession::open(&ZenohOptions::listen_on(&endpoint), Role::Recorder)
        .expect("a listening session");
    // ("state", last time in the batch) or ("event", its time), in arrival order.
    let seen: Arc<Mutex<Vec<(&'static str, f64)>>> = Arc::default();
    let sink = Arc::clone(&seen);
    let _sub = session
        .zenoh()
        .declare_subscriber("ipm/order/**")
        .callback(move |s| {
            let got = match format::decode(&s.payload().to_bytes()) {
                Ok(format::Message::State(b)) => b.time.last().map(|t| ("state", *t)),
                Ok(format::Message::Event(e)) => Some(("event", e.time)),
                _ => None,
            };
            if let Some(g) = got {
                seen.lock().unwrap_or_else(|e| e.into_inner()).push(g);
            }
        })
        .wait()
        .expect("a subscriber");
    let mut pc = PublisherConfig::new("order", "lipm");
    pc.zenoh = ZenohOptions::connect_to(endpoint);
    pc.batch_len = 100;
    pc.wait_for_subscriber = Duration::from_secs(10);
    let mut p = Publisher::open(pc, model_signals(ModelKind::Lipm), serde_json::json!({}))
        .expect("publisher starts");
    run_case(ModelKind::Lipm, &Params::default(), ANKLE, 0.0, 0.1, &mut p).expect("runs");
    let stats = p.close();
    assert_eq!(stats.samples_sent, expected.len() as u64, "{stats:?}");
    let last = expected.last().expect("samples").time;
    let end = std::time::Instant::now() + Duration::from_secs(10);
    let got = loop {
        let g = sink.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let complete = g.contains(&("state", last)) && g.iter().any(|m| m.0 == "event");
        if complete || std::time::Instant::now() > end {
            break g;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let events: Vec<usize> = (0..got.len()).filter(|&i| got[i].0 == "event").collect();
    assert!(!events.is_empty(), "a recovered event: {got:?}");
    for i in events {
        let t = got[i].1;
        let holder = got
            .iter()
            .position(|m| m.0 == "state" && m.1 >= t)
            .expect("a batch holds the sample at the event's time");
        assert!(
            i < holder,
            "event at {t} s arrived after its sample: {got:?}"
        );
    }
}

fn batch(seq: u64, n: usize) -> StateBatch {
    let signals = vec![
        format::Signal::new("com.x", "m"),
        format::Signal::new("cp", "m"),
    ];
    StateBatch {
        run: "r".into(),
        unit: "u".into(),
        seq,
        signals,
        time: (0..n)
            .map(|i| (seq as usize * n + i) as f64 * 1e-3)
            .collect(),
        values: vec![(0..n).map(|i| i as f64).collect(), vec![0.5; n]],
    }
}

#[test]
fn a_killed_recording_keeps_its_checkpointed_chunks_and_recovers() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("killed.mcap");
    let mut sink = McapSink::create(&path).expect("mcap");
    for seq in 0..20 {
        sink.state(&batch(seq, 1000)).expect("write");
    }
    sink.checkpoint().expect("checkpoint");
    sink.state(&batch(20, 1000)).expect("write");
    // As after SIGKILL: no finish, buffers never flushed.
    std::mem::forget(sink);

    let out = dir.path().join("fixed.mcap");
    let r = recover_mcap(&path, &out).expect("recovers");
    // One message per sample.
    assert_eq!(r.messages, 20_000, "{r:?}");
    assert!(r.metadata >= 1);
    let msgs = read_mcap(&r.path);
    assert_eq!(samples_of(&msgs, "ipm/r/u/state").len(), 20_000);
    // The salvaged file is complete: it has a summary.
    let bytes = std::fs::read(&r.path).expect("read");
    assert!(mcap::Summary::read(&bytes).expect("summary").is_some());
}

/// A writer that runs out of space after `room` bytes, like a full disk.
struct FullDisk {
    inner: Arc<Mutex<Cursor<Vec<u8>>>>,
    room: u64,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut c = self.inner.lock().expect("lock");
        if c.position() + buf.len() as u64 > self.room {
            return Err(std::io::Error::from_raw_os_error(28));
        }
        c.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.lock().expect("lock").seek(pos)
    }
}

#[test]
fn a_full_disk_ends_with_a_clear_error_and_a_salvageable_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bytes = Arc::new(Mutex::new(Cursor::new(Vec::new())));
    let disk = FullDisk {
        inner: Arc::clone(&bytes),
        room: 400_000,
    };
    let mut sink = McapSink::from_writer(disk, "disk.mcap".into()).expect("mcap");
    let mut err = None;
    for seq in 0..1000 {
        if let Err(e) = sink.state(&batch(seq, 1000)) {
            err = Some(e);
            break;
        }
    }
    let err = err.expect("the disk fills up").to_string();
    assert!(
        err.contains("disk.mcap") && err.contains("--recover"),
        "{err}"
    );
    assert!(sink.finish().is_err(), "finish reports the failure too");
    drop(sink);
    // What reached the disk before the error is an MCAP prefix that salvages.
    let path = dir.path().join("full.mcap");
    std::fs::write(&path, bytes.lock().expect("lock").get_ref()).expect("write");
    let r = recover_mcap(&path, &dir.path().join("full-fixed.mcap")).expect("recovers");
    assert!(r.messages > 0, "{r:?}");
    assert_eq!(read_mcap(&r.path).len() as u64, r.messages);
}

#[test]
fn malformed_and_foreign_messages_are_counted_and_skipped() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("m.mcap")).expect("mcap"),
    ));
    let mut ingest = Ingest::new(sinks);
    ingest
        .handle("ipm/r/u/state", b"\xff not json")
        .expect("no sink error");
    ingest.handle("elsewhere/x", b"{}").expect("no sink error");
    ingest
        .handle("ipm/r/u/state", br#"{"format":"other","version":1}"#)
        .expect("no sink error");
    // A valid batch under the wrong key (unit `v`): rejected, not filed under `v`.
    ingest
        .handle("ipm/r/v/state", &format::encode_state(&batch(0, 5)))
        .expect("no sink error");
    ingest
        .handle("ipm/r/u/state", &format::encode_state(&batch(0, 5)))
        .expect("written");
    ingest
        .handle("ipm/r/u/state", &format::encode_state(&batch(3, 5)))
        .expect("written");
    let s = ingest.stats().clone();
    assert_eq!((s.malformed, s.foreign), (3, 1), "{s:?}");
    assert_eq!(s.samples, 10);
    assert_eq!(s.missing_messages, 2, "seq 1 and 2 never came");
    let files = ingest.finish().expect("finish");
    let msgs = read_mcap(&files[0]);
    assert_eq!(samples_of(&msgs, "ipm/r/u/state").len(), 10);
    assert!(msgs.iter().all(|m| m.0.starts_with("ipm/r/u/")));
}

#[test]
fn a_second_recording_never_overwrites_the_first() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("same.mcap");
    std::fs::write(&path, b"keep me").expect("write");
    let mut a = McapSink::create(&path).expect("mcap");
    assert_ne!(a.path(), path.as_path());
    assert_eq!(
        a.path().file_name().and_then(|n| n.to_str()),
        Some("same-1.mcap")
    );
    a.finish().expect("finish");
    assert_eq!(std::fs::read(&path).expect("read"), b"keep me");
}

#[test]
fn publisher_is_send() {
    fn send<T: Send>() {}
    send::<Publisher>();
}

/// A deterministic xorshift generator: the fuzz cases are the same on every run.
struct Fuzz(u64);

impl Fuzz {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// What a hostile or broken peer sends, built from valid messages: cut short at any length,
/// bytes flipped, random bytes spliced in, length and count fields set huge, pure noise, deep
/// or huge JSON, under valid, mismatched and odd keys.
fn hostile_case(fuzz: &mut Fuzz, valid: &[Vec<u8>]) -> (String, Vec<u8>) {
    let base = &valid[fuzz.below(valid.len())];
    let mut bytes = base.clone();
    match fuzz.below(8) {
        0 => bytes.truncate(fuzz.below(base.len())),
        1 => {
            for _ in 0..1 + fuzz.below(8) {
                let i = fuzz.below(bytes.len());
                bytes[i] ^= 1 << fuzz.below(8);
            }
        }
        2 => {
            let at = fuzz.below(bytes.len());
            let noise: Vec<u8> = (0..fuzz.below(64)).map(|_| fuzz.next() as u8).collect();
            bytes.splice(at..at, noise);
        }
        3 => {
            // A u32/u64 field in the binary header claiming billions of samples or signals.
            let at = fuzz.below(bytes.len().min(64).saturating_sub(8)) & !3;
            bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        }
        4 => bytes = (0..fuzz.below(4096)).map(|_| fuzz.next() as u8).collect(),
        5 => bytes = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)).into_bytes(),
        6 => {
            bytes = format!(
                r#"{{"format":"ipm-telemetry","version":2,"type":"params","run":"h","unit":"x","signals":[],"params":{{"k":"{}"}}}}"#,
                "A".repeat(fuzz.below(1 << 20))
            )
            .into_bytes()
        }
        _ => {}
    }
    let key = match fuzz.below(4) {
        0 => "ipm/r/u/state".to_string(),
        1 => "ipm/h/x/event".to_string(),
        2 => format!("ipm/{}/{}/params", "é".repeat(fuzz.below(40)), fuzz.next()),
        _ => "ipm/r/u".to_string(),
    };
    (key, bytes)
}

/// 20,000 hostile messages interleaved with a valid unit's batches: nothing panics, every one
/// is counted (recorded, malformed or foreign), and the valid unit's samples are all in the file
/// with their values.
#[test]
fn hostile_messages_never_stop_a_recording_or_lose_a_valid_sample() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("fuzz.mcap")).expect("mcap"),
    ));
    let mut ingest = Ingest::new(sinks);
    let mut hostile_batch = batch(0, 7);
    hostile_batch.run = "h".into();
    hostile_batch.unit = "x".into();
    let event = ipm::telemetry::Event {
        run: "h".into(),
        unit: "x".into(),
        seq: 0,
        time: 0.1,
        kind: ipm::telemetry::EventKind::Fallen,
        detail: "fuzz".into(),
    };
    let valid = vec![
        format::encode_state(&hostile_batch),
        format::encode_event(&event),
        format::encode_state(&batch(0, 3)),
    ];
    let mut fuzz = Fuzz(0x9e37_79b9_7f4a_7c15);
    let (mut sent, mut good) = (0u64, 0u64);
    for i in 0..20_000 {
        let (key, payload) = hostile_case(&mut fuzz, &valid);
        ingest.handle(&key, &payload).expect("no sink error");
        sent += 1;
        if i % 200 == 0 {
            // The valid unit `v`, one batch every 200 hostile messages.
            let mut b = batch(good, 10);
            b.unit = "v".into();
            ingest
                .handle("ipm/r/v/state", &format::encode_state(&b))
                .expect("written");
            sent += 1;
            good += 1;
        }
    }
    let s = ingest.stats().clone();
    assert_eq!(s.messages, sent);
    assert!(s.malformed > 10_000 && s.foreign > 0, "{s:?}");
    let files = ingest.finish().expect("finish");
    let msgs = read_mcap(&files[0]);
    let v = samples_of(&msgs, "ipm/r/v/state");
    assert_eq!(
        v.len() as u64,
        good * 10,
        "every valid sample is in the file"
    );
    for (k, sample) in v.iter().enumerate() {
        assert_eq!(
            sample["com.x"],
            serde_json::json!((k % 10) as f64),
            "sample {k}"
        );
    }
}

/// A hostile peer on the same router-less loopback network floods the recorder's key space with
/// 3,000 mutated messages while a real publisher streams a run: the recording survives, counts
/// them, and holds the publisher's run complete and bit-exact.
#[test]
fn a_hostile_zenoh_peer_cannot_spoil_a_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    let expected = reference();
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("run.mcap")).expect("mcap"),
    ));
    let mut cfg = RecorderConfig::new("ipm/**");
    cfg.zenoh = ZenohOptions::listen_on(endpoint.clone());
    let recorder = Recorder::start(&cfg, sinks).expect("recorder starts");
    let stop = Arc::new(AtomicBool::new(false));
    let handle = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || recorder.run(&stop, None))
    };

    let hostile = {
        let endpoint = endpoint.clone();
        std::thread::spawn(move || {
            // A plain Zenoh peer, not ours: it sends whatever it likes.
            let config = ZenohOptions::connect_to(endpoint)
                .config(Role::Publisher)
                .expect("config");
            let session = zenoh::open(config).wait().expect("hostile session");
            let mut b = batch(0, 7);
            b.run = "h".into();
            let valid = vec![format::encode_state(&b), format::encode_state(&batch(0, 3))];
            let mut fuzz = Fuzz(0x2545_f491_4f6c_dd1d);
            for _ in 0..3_000 {
                let (key, payload) = hostile_case(&mut fuzz, &valid);
                // Keys Zenoh itself refuses are the peer's problem, not the recorder's.
                let _ = session.put(key.as_str(), payload).wait();
            }
        })
    };
    let mut pc = PublisherConfig::new("t2", "lipm");
    pc.zenoh = ZenohOptions::connect_to(endpoint);
    pc.batch_len = 100;
    pc.wait_for_subscriber = Duration::from_secs(10);
    let mut p = Publisher::open(
        pc,
        model_signals(ModelKind::Lipm),
        serde_json::json!({"model": "lipm"}),
    )
    .expect("publisher starts");
    run_case(ModelKind::Lipm, &Params::default(), ANKLE, 0.0, 0.1, &mut p).expect("runs");
    let stats = p.close();
    hostile.join().expect("hostile peer");
    assert_eq!(stats.samples_dropped, 0, "{stats:?}");
    assert_eq!(stats.unconfirmed(), 0, "{stats:?}");
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let (rstats, files) = handle.join().expect("recorder thread").expect("recording");
    // Zenoh may drop some of a flood (its default congestion control): most arrive.
    assert!(rstats.malformed + rstats.foreign > 500, "{rstats:?}");
    let msgs = read_mcap(&files[0]);
    let states = samples_of(&msgs, "ipm/t2/lipm/state");
    assert_eq!(states.len(), expected.len());
    for (v, s) in states.iter().zip(&expected) {
        assert_eq!(v["time"].as_f64(), Some(s.time));
        assert_eq!(v["com.x"].as_f64(), Some(s.outputs.x));
    }
}
