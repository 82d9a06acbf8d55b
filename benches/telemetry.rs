//! Telemetry throughput and overhead (a measurement, not a timed test).
//!
//! Prints: raw Zenoh pub/sub messages per second between two sessions over TCP loopback; end
//! to end samples per second (Publisher -> Zenoh -> Recorder -> MCAP + RRD on disk, and MCAP
//! only); and the cost per step the Publisher adds to a 1 kHz (dt = 1 ms) simulation, CPU-bound
//! and as a share of the 1 ms real-time budget.
//! Run: `cargo bench --features telemetry --bench telemetry` (env IPM_BENCH_SAMPLES, default 2e6).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ipm::model::{BalanceModel, Input, ModelKind};
use ipm::params::Params;
use ipm::run::{Control, NoObserver, Observer, Sample, Simulator};
use ipm::strategy::StrategySet;
use ipm::telemetry::mcap_sink::McapSink;
use ipm::telemetry::recorder::RecorderConfig;
use ipm::telemetry::rrd_sink::RrdSink;
use ipm::telemetry::sink::Sinks;
use ipm::telemetry::{
    model_signals, Publisher, PublisherConfig, Recorder, Role, TelemetrySession, ZenohOptions,
};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(17447)
}

fn raw_zenoh(n: u64) -> f64 {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let sub_s = TelemetrySession::open(&ZenohOptions::listen_on(ep.clone()), Role::Recorder)
        .expect("listener");
    let pub_s =
        TelemetrySession::open(&ZenohOptions::connect_to(ep), Role::Publisher).expect("peer");
    let count = Arc::new(AtomicU64::new(0));
    let c = Arc::clone(&count);
    let _sub = sub_s
        .zenoh()
        .declare_subscriber("bench/raw")
        .callback(move |_| {
            c.fetch_add(1, Ordering::Relaxed);
        })
        .wait()
        .expect("subscriber");
    let p = pub_s
        .zenoh()
        .declare_publisher("bench/raw")
        .congestion_control(CongestionControl::Block)
        .wait()
        .expect("publisher");
    while !p.matching_status().wait().is_ok_and(|m| m.matching()) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let payload = vec![b'x'; 251];
    let start = Instant::now();
    for _ in 0..n {
        let _ = p.put(payload.clone()).wait();
    }
    while count.load(Ordering::Relaxed) < n && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(1));
    }
    n as f64 / start.elapsed().as_secs_f64()
}

fn end_to_end(n: u64, rrd: bool) -> (f64, u64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("b.mcap")).expect("mcap"),
    ));
    if rrd {
        sinks.push(Box::new(
            RrdSink::create(&dir.path().join("b.rrd"), "bench").expect("rrd"),
        ));
    }
    let mut cfg = RecorderConfig::new("ipm/**");
    cfg.zenoh = ZenohOptions::listen_on(ep.clone());
    let rec = Recorder::start(&cfg, sinks).expect("recorder");
    let h = std::thread::spawn(move || rec.run(&AtomicBool::new(false), Some(n)));
    let mut pc = PublisherConfig::new("bench", "lipm");
    pc.zenoh = ZenohOptions::connect_to(ep);
    pc.wait_for_subscriber = Duration::from_secs(10);
    pc.queue_len = 4096;
    pc.close_timeout = Duration::from_secs(120);
    let signals: Vec<_> = model_signals(ModelKind::Lipm)
        .into_iter()
        .map(|(s, _)| s)
        .collect();
    let mut values = vec![0.0; signals.len()];
    let mut p = Publisher::open(pc, signals, serde_json::json!({})).expect("publisher");
    let start = Instant::now();
    for i in 0..n {
        let t = i as f64 * 1e-3;
        for (k, v) in values.iter_mut().enumerate() {
            *v = (t * (k + 1) as f64).sin();
        }
        p.push(t, &values);
    }
    let stats = p.close();
    let recorded = match h.join() {
        Ok(Ok((s, files))) => {
            let bytes: u64 = files
                .iter()
                .filter_map(|f| std::fs::metadata(f).ok())
                .map(|m| m.len())
                .sum();
            eprintln!("  recorded {} samples, {bytes} bytes on disk", s.samples);
            s.samples
        }
        other => {
            eprintln!("  recorder failed: {:?}", other.map(|r| r.map(|x| x.0)));
            0
        }
    };
    eprintln!("  publisher: {stats:?}");
    (
        recorded as f64 / start.elapsed().as_secs_f64(),
        stats.samples_dropped,
    )
}

fn sim_loop(steps: u64, obs: &mut dyn Observer) -> f64 {
    let set = StrategySet {
        ankle: true,
        hip: true,
        height: true,
    };
    let p = Params::default();
    let mut sim = Simulator::new(ModelKind::Elippfm, p, Control::Strategy(set), 0.0, 0.2, 0.0)
        .expect("simulator");
    let start = Instant::now();
    for i in 0..steps {
        // A push every second keeps the controller busy.
        let push = if i % 1000 < 100 { 20.0 } else { 0.0 };
        let _ = sim.set_external(Input {
            push,
            ..Input::default()
        });
        let input = sim.input_now();
        obs.on_sample(&Sample {
            time: sim.time(),
            outputs: sim.model.outputs(&sim.state, &input),
            input,
            at_rest: sim.monitor.at_rest,
            fallen: sim.monitor.fallen(),
        });
        sim.advance(p.dt);
    }
    start.elapsed().as_secs_f64() / steps as f64
}

fn slowdown(steps: u64) {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let dir = tempfile::tempdir().expect("tempdir");
    let mut sinks = Sinks::new();
    sinks.push(Box::new(
        McapSink::create(&dir.path().join("s.mcap")).expect("mcap"),
    ));
    sinks.push(Box::new(
        RrdSink::create(&dir.path().join("s.rrd"), "slow").expect("rrd"),
    ));
    let mut cfg = RecorderConfig::new("ipm/**");
    cfg.zenoh = ZenohOptions::listen_on(ep.clone());
    let rec = Recorder::start(&cfg, sinks).expect("recorder");
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = Arc::clone(&stop);
    let h = std::thread::spawn(move || rec.run(&s2, None));

    let base = sim_loop(steps, &mut NoObserver);
    let mut pc = PublisherConfig::new("slow", "elippfm");
    pc.zenoh = ZenohOptions::connect_to(ep);
    pc.wait_for_subscriber = Duration::from_secs(10);
    let signals = model_signals(ModelKind::Elippfm)
        .into_iter()
        .map(|(s, _)| s)
        .collect();
    let mut p = Publisher::open(pc, signals, serde_json::json!({})).expect("publisher");
    let with = sim_loop(steps, &mut p);
    let stats = p.close();
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::SeqCst);
    let _ = h.join();
    println!(
        "1 kHz simulation (ELIPPFM, {steps} steps): {:.0} ns/step without, {:.0} ns/step with the publisher: +{:.0} ns/step = {:.1} % CPU-bound, {:.4} % of the 1 ms real-time step; dropped {}",
        base * 1e9,
        with * 1e9,
        (with - base) * 1e9,
        (with / base - 1.0) * 100.0,
        (with - base) / 1e-3 * 100.0,
        stats.samples_dropped
    );
}

fn main() {
    let n: u64 = std::env::var("IPM_BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .map_or(2_000_000, |v| v as u64);
    // `cargo bench` passes `--bench`; anything else (e.g. `cargo test --benches`) only smoke-runs.
    let n = if std::env::args().any(|a| a == "--bench") {
        n
    } else {
        20_000
    };
    println!(
        "raw zenoh pub/sub, 251-byte messages, two sessions over TCP loopback: {:.0} msg/s",
        raw_zenoh(n)
    );
    let (rate, dropped) = end_to_end(n, true);
    println!("end to end publisher -> zenoh -> recorder -> MCAP + RRD: {rate:.0} samples/s (16 signals each), dropped {dropped}");
    let (rate, dropped) = end_to_end(n, false);
    println!("end to end publisher -> zenoh -> recorder -> MCAP only: {rate:.0} samples/s, dropped {dropped}");
    slowdown(n.min(1_000_000));
}
