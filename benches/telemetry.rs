//! Telemetry throughput and overhead (a measurement, not a timed test).
//!
//! Prints: raw Zenoh pub/sub messages per second between two sessions over TCP loopback; end
//! to end samples per second (Publisher -> Zenoh -> Recorder -> MCAP + RRD on disk, and MCAP
//! only; and each file sink alone); and the cost per step the Publisher adds to a 1 kHz
//! (dt = 1 ms) simulation: paced to real time with the recorder running, and CPU-bound with a
//! subscriber that only counts and with the full recorder on the same cores. The simulation
//! lines alternate without and with, five rounds each, and give medians: busy wall time, and
//! the simulation thread's own CPU time (Linux's schedstat), which time it spends preempted by
//! the other threads does not count in.
//! Run: `cargo bench --workspace --bench telemetry` (env IPM_BENCH_SAMPLES, default 2e6;
//! IPM_BENCH_PART = `zenoh`, `sinks`, `end-to-end` or `simulation` runs that part alone, e.g.
//! under a profiler).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ipm::model::Input;
use ipm::models::ModelKind;
use ipm::params::Params;
use ipm::run::{Control, Observer, Sample, Simulator};
use ipm::strategy::StrategySet;
use ipm::telemetry::mcap_sink::McapSink;
use ipm::telemetry::recorder::RecorderConfig;
use ipm::telemetry::rows::{Destination, RowBlock, UnitStream};
use ipm::telemetry::sink::{Sink, Sinks};
use ipm::telemetry::{
    model_signals, Publisher, PublisherConfig, Recorder, Role, TelemetrySession, ZenohOptions,
};
use ipm::telemetry::{Event, Signal, StateBatch};
use ipm_viewer::RrdSink;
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

/// Rows of the synthetic samples: full-precision doubles (as a simulation's are), computed
/// before timing so the benchmark measures telemetry, not `sin`. Long enough that zstd's
/// window never sees a repeat.
const TABLE_ROWS: usize = 1 << 16;

fn sample_table(signals: usize) -> Vec<Vec<f64>> {
    (0..TABLE_ROWS)
        .map(|i| {
            let t = i as f64 * 1e-3;
            (0..signals).map(|k| (t * (k + 1) as f64).sin()).collect()
        })
        .collect()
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
    let signals = model_signals(ModelKind::Lipm);
    let table = sample_table(signals.len());
    let mut p = Publisher::open(pc, signals, serde_json::json!({})).expect("publisher");
    let start = Instant::now();
    for i in 0..n {
        let t = i as f64 * 1e-3;
        p.push(t, &table[i as usize % TABLE_ROWS]);
    }
    let stats = p.close();
    // The publisher closes once the recorder has confirmed every sample written; the recorder
    // then keeps answering receipts for a while (its RECEIVED_LINGER, 0.3 s) and finishes its
    // files, which is not throughput: the clock stops here.
    let elapsed = start.elapsed();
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
    let confirmed = stats.samples_confirmed.unwrap_or(0).min(recorded);
    (
        confirmed as f64 / elapsed.as_secs_f64(),
        stats.samples_dropped,
    )
}

/// One sink alone, fed batches in-process: what each file costs per sample. Without `pendulum`
/// `com.z` is renamed, so the same columns are written but no 3D pose is drawn.
fn sink_only(n: u64, which: &str, pendulum: bool) -> f64 {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut sink: Box<dyn Sink> = match which {
        "mcap" => Box::new(McapSink::create(&dir.path().join("s.mcap")).expect("mcap")),
        _ => Box::new(RrdSink::create(&dir.path().join("s.rrd"), "bench").expect("rrd")),
    };
    let mut signals = model_signals(ModelKind::Lipm);
    if !pendulum {
        for s in signals.iter_mut().filter(|s| s.name == "com.z") {
            s.name = "com.height".into();
        }
    }
    let batch_len = 1000;
    let table = sample_table(signals.len());
    let start = Instant::now();
    let mut seq = 0;
    let mut i = 0u64;
    while i < n {
        let time: Vec<f64> = (0..batch_len).map(|k| (i + k) as f64 * 1e-3).collect();
        let values = (0..signals.len())
            .map(|c| {
                (i..i + batch_len)
                    .map(|r| table[r as usize % TABLE_ROWS][c])
                    .collect()
            })
            .collect();
        let b = StateBatch {
            run: "bench".into(),
            unit: "lipm".into(),
            seq,
            signals: signals.clone(),
            time,
            values,
        };
        sink.state(&b).expect("state");
        seq += 1;
        i += batch_len;
    }
    sink.finish().expect("finish");
    n as f64 / start.elapsed().as_secs_f64()
}

/// The calling thread's CPU time so far in ns, from Linux's `/proc/thread-self/schedstat`
/// (its first field), so that time the thread spends preempted is not counted; 0 elsewhere.
/// The kernel brings the field up to date only at a tick (4 ms here) or a switch: yielding
/// first makes it exact.
fn thread_cpu_ns() -> u64 {
    std::thread::yield_now();
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// How often the calling thread was preempted so far (Linux's involuntary context switches).
fn thread_preemptions() -> u64 {
    std::fs::read_to_string("/proc/thread-self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("nonvoluntary_ctxt_switches:"))?
                .trim()
                .parse()
                .ok()
        })
        .unwrap_or(0)
}

/// Per step of a [`sim_loop`], in s.
#[derive(Clone, Copy)]
struct PerStep {
    /// Busy wall time (simulation + observer, without the sleeps).
    busy: f64,
    /// The simulation thread's own CPU time.
    cpu: f64,
    /// Times the simulation thread was preempted (a fraction: per step).
    preempted: f64,
}

/// A 1 kHz (dt = 1 ms) ELIPPFM simulation with all strategies; `pace` sleeps to real time.
fn sim_loop(steps: u64, obs: &mut dyn Observer, pace: bool) -> PerStep {
    let set = StrategySet {
        ankle: true,
        hip: true,
        height: true,
    };
    let p = Params::default();
    let mut sim = Simulator::new(ModelKind::Elippfm, p, Control::Strategy(set), 0.0, 0.2, 0.0)
        .expect("simulator");
    let start = Instant::now();
    let cpu_start = thread_cpu_ns();
    let pre = thread_preemptions();
    let mut busy = Duration::ZERO;
    for i in 0..steps {
        let t0 = Instant::now();
        // A push every second keeps the controller busy.
        let push = if i % 1000 < 100 { 20.0 } else { 0.0 };
        let _ = sim.set_external(Input {
            push,
            ..Input::default()
        });
        obs.on_sample_of(&sim);
        sim.advance(p.dt);
        if pace {
            busy += t0.elapsed();
            let next = start + Duration::from_millis(i + 1);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
    }
    let cpu = (thread_cpu_ns() - cpu_start) as f64 * 1e-9;
    if !pace {
        busy = start.elapsed();
    }
    PerStep {
        busy: busy.as_secs_f64() / steps as f64,
        cpu: cpu / steps as f64,
        preempted: (thread_preemptions() - pre) as f64 / steps as f64,
    }
}

/// A recorder in this process writing MCAP + RRD (or, with `files` false, only counting what
/// arrives); returns its endpoint, stop flag and thread.
type RecorderThread = std::thread::JoinHandle<
    Result<
        (ipm::telemetry::RecorderStats, Vec<std::path::PathBuf>),
        ipm::telemetry::TelemetryError,
    >,
>;

fn recorder(dir: &std::path::Path, files: bool) -> (String, Arc<AtomicBool>, RecorderThread) {
    let ep = format!("tcp/127.0.0.1:{}", free_port());
    let mut sinks = Sinks::new();
    if files {
        sinks.push(Box::new(
            McapSink::create(&dir.join("s.mcap")).expect("mcap"),
        ));
        sinks.push(Box::new(
            RrdSink::create(&dir.join("s.rrd"), "slow").expect("rrd"),
        ));
    }
    let mut cfg = RecorderConfig::new("ipm/**");
    cfg.zenoh = ZenohOptions::listen_on(ep.clone());
    let rec = Recorder::start(&cfg, sinks).expect("recorder");
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = Arc::clone(&stop);
    (ep, stop, std::thread::spawn(move || rec.run(&s2, None)))
}

/// [`sim_loop`] with `a` and with `b` in turn, `ROUNDS` times `steps / ROUNDS` steps each, so
/// that the machine's drift (large on this shared 2-core machine) hits both alike; the medians.
fn alternate(
    steps: u64,
    a: &mut dyn Observer,
    b: &mut dyn Observer,
    pace: bool,
) -> (PerStep, PerStep) {
    const ROUNDS: usize = 5;
    let each = (steps / ROUNDS as u64).max(1);
    let (mut ra, mut rb) = (Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        ra.push(sim_loop(each, a, pace));
        rb.push(sim_loop(each, b, pace));
    }
    let median = |r: &[PerStep]| {
        let mid = |f: fn(&PerStep) -> f64| {
            let mut v: Vec<f64> = r.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        PerStep {
            busy: mid(|p| p.busy),
            cpu: mid(|p| p.cpu),
            preempted: mid(|p| p.preempted),
        }
    };
    (median(&ra), median(&rb))
}

/// Per step without and with a publisher; (without, with, dropped, recorded).
fn with_publisher(steps: u64, pace: bool, files: bool) -> (PerStep, PerStep, u64, u64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let (ep, stop, h) = recorder(dir.path(), files);
    let mut pc = PublisherConfig::new("slow", "elippfm");
    pc.zenoh = ZenohOptions::connect_to(ep);
    pc.wait_for_subscriber = Duration::from_secs(10);
    let signals = model_signals(ModelKind::Elippfm);
    let mut p = Publisher::open(pc, signals, serde_json::json!({})).expect("publisher");
    let (base, with) = alternate(steps, &mut Discard(Sample::EMPTY), &mut p, pace);
    let stats = p.close();
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::SeqCst);
    let recorded = match h.join() {
        Ok(Ok((s, _))) => s.samples,
        _ => 0,
    };
    (base, with, stats.samples_dropped, recorded)
}

/// The baseline: looks at every sample (so the outputs are computed) and does nothing.
/// The sample is made where it stays, as the publisher makes it in its block.
struct Discard(Sample);

impl Observer for Discard {
    fn on_sample(&mut self, s: &Sample) {
        std::hint::black_box(s);
    }
    fn on_sample_of(&mut self, sim: &Simulator) {
        sim.sample_into(&mut self.0);
        std::hint::black_box(&self.0);
    }
}

/// The publisher's own work on the simulation thread (its stream: the events a sample implies,
/// the sample made in its block, the blocks), the blocks dropped here instead of queued: with
/// `columns`, also made into the format's columns on this thread (the publisher's sender thread
/// does that).
struct BufferOnly {
    stream: UnitStream,
    to: Blocks,
}

impl BufferOnly {
    /// An ELIPPFM-sized stream of `signals` in blocks of 1000, its blocks going `to`.
    fn new(signals: &[Signal], to: Blocks) -> Self {
        Self {
            stream: UnitStream::new("b", "u", signals.to_vec(), 1000),
            to,
        }
    }
}

/// What the bench does with each block a stream hands over.
enum Blocks {
    Dropped,
    /// Made into the format's columns on this thread, then dropped.
    MadeIntoColumns,
    /// Sent to a reader thread (a full queue drops them).
    SentTo(std::sync::mpsc::SyncSender<RowBlock>),
}

impl Destination for Blocks {
    fn rows(&mut self, block: RowBlock) {
        match self {
            Blocks::Dropped => drop(std::hint::black_box(block)),
            Blocks::MadeIntoColumns => drop(std::hint::black_box(block.into_batch())),
            Blocks::SentTo(tx) => {
                let _ = tx.try_send(block);
            }
        }
    }
    fn event(&mut self, event: Event) {
        drop(std::hint::black_box(event));
    }
}

impl Observer for BufferOnly {
    fn on_sample(&mut self, s: &Sample) {
        self.stream.sample(s, &mut self.to);
    }
    fn on_sample_of(&mut self, sim: &Simulator) {
        self.stream.sample_of(sim, &mut self.to);
    }
}

/// Two times per step, in s, as the lines print them: `220 ns/step without, 240 with: +20
/// ns/step = 9.1 %`.
fn versus(without: f64, with: f64) -> String {
    format!(
        "{:.0} ns/step without, {:.0} with: +{:.0} ns/step = {:.1} %",
        without * 1e9,
        with * 1e9,
        (with - without) * 1e9,
        (with / without - 1.0) * 100.0,
    )
}

/// The publisher's stream with its blocks read on another thread, as its sender thread reads
/// them, without Zenoh: what the simulation thread pays for another core reading the memory it
/// wrote. Returns the samples read (a full queue drops blocks).
fn read_on_another_thread(steps: u64, signals: &[Signal]) -> (PerStep, PerStep, usize) {
    let (tx, rx) = std::sync::mpsc::sync_channel::<RowBlock>(256);
    let reader = std::thread::spawn(move || {
        rx.into_iter()
            .map(|block| std::hint::black_box(block.into_batch()).time.len())
            .sum::<usize>()
    });
    let mut buffer = BufferOnly::new(signals, Blocks::SentTo(tx));
    let (base, with) = alternate(steps, &mut Discard(Sample::EMPTY), &mut buffer, false);
    drop(buffer);
    (base, with, reader.join().unwrap_or(0))
}

fn slowdown(steps: u64, paced_steps: u64) {
    let signals = model_signals(ModelKind::Elippfm);
    // The simulation thread's own CPU time (what the publisher's design keeps it to) next to
    // the busy wall time (which also counts the time it is preempted by the other threads).
    let cpu = |base: PerStep, with: PerStep| {
        format!(
            "the simulation thread's own CPU time {} (preempted {:.2} and {:.2} times per 1000 steps)",
            versus(base.cpu, with.cpu),
            base.preempted * 1e3,
            with.preempted * 1e3,
        )
    };
    for (blocks, what) in [
        (
            Blocks::Dropped,
            "handed over in blocks, as the publisher's simulation thread does",
        ),
        (
            Blocks::MadeIntoColumns,
            "also made into columns on the same thread",
        ),
    ] {
        let mut buffer = BufferOnly::new(&signals, blocks);
        let (base, with) = alternate(steps, &mut Discard(Sample::EMPTY), &mut buffer, false);
        println!(
            "same simulation CPU-bound, samples only buffered (no network), {what}: {}; {}",
            versus(base.busy, with.busy),
            cpu(base, with),
        );
    }
    let (base, with, read) = read_on_another_thread(steps, &signals);
    println!(
        "same simulation CPU-bound, blocks made into columns on a reader thread (no network; {read} samples read): {}; {}",
        versus(base.busy, with.busy),
        cpu(base, with),
    );
    let (base, with, dropped, recorded) = with_publisher(paced_steps, true, true);
    println!(
        "1 kHz simulation in real time (ELIPPFM, {paced_steps} steps of 1 ms) with the recorder writing MCAP + RRD in this process: busy {:.0} ns/step without, {:.0} ns/step with the publisher: +{:.0} ns = {:.4} % of the 1 ms step; recorded {recorded} of {paced_steps} samples, dropped {dropped}",
        base.busy * 1e9,
        with.busy * 1e9,
        (with.busy - base.busy) * 1e9,
        (with.busy - base.busy) / 1e-3 * 100.0,
    );
    let (base, with, dropped, _) = with_publisher(steps, false, false);
    println!(
        "same simulation CPU-bound, the subscriber only counting: {}; {}; dropped {dropped}",
        versus(base.busy, with.busy),
        cpu(base, with),
    );
    let (base, with, dropped, recorded) = with_publisher(steps, false, true);
    println!(
        "same simulation CPU-bound, the recorder writing MCAP + RRD on the same 2 cores: {}; {}; recorded {recorded}, dropped {dropped} (the publisher drops rather than slow the simulation when the recorder falls behind)",
        versus(base.busy, with.busy),
        cpu(base, with),
    );
}

const PARTS: [&str; 4] = ["zenoh", "sinks", "end-to-end", "simulation"];

fn main() {
    let n: u64 = std::env::var("IPM_BENCH_SAMPLES")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .map_or(2_000_000, |v| v as u64);
    // `cargo bench` passes `--bench`; anything else (`cargo test --benches`), or criterion's
    // `--test` beside it (`cargo bench -- --test`, as tests/run.sh runs every bench), smoke-runs.
    let args: Vec<String> = std::env::args().collect();
    let n = if args.iter().any(|a| a == "--bench") && !args.iter().any(|a| a == "--test") {
        n
    } else {
        20_000
    };
    let part = std::env::var("IPM_BENCH_PART").unwrap_or_default();
    if !part.is_empty() && !PARTS.contains(&part.as_str()) {
        eprintln!("IPM_BENCH_PART={part}: not a part ({})", PARTS.join(", "));
        std::process::exit(2);
    }
    let run = |name: &str| {
        debug_assert!(PARTS.contains(&name), "{name} is not in PARTS");
        part.is_empty() || part == name
    };
    if run("zenoh") {
        println!(
            "raw zenoh pub/sub, 251-byte messages, two sessions over TCP loopback: {:.0} msg/s",
            raw_zenoh(n)
        );
    }
    for which in ["mcap", "rrd"].into_iter().filter(|_| run("sinks")) {
        // Alternating, so drift of the machine hits both alike.
        let (with, without) = (sink_only(n, which, true), sink_only(n, which, false));
        println!(
            "{which} sink alone, in-process batches of 1000: {with:.0} samples/s; without the 3D pendulum {without:.0} ({:.2}x)",
            without / with
        );
    }
    if run("end-to-end") {
        let (rate, dropped) = end_to_end(n, true);
        println!("end to end publisher -> zenoh -> recorder -> MCAP + RRD: {rate:.0} samples/s (16 signals each), dropped {dropped}");
        let (rate, dropped) = end_to_end(n, false);
        println!("end to end publisher -> zenoh -> recorder -> MCAP only: {rate:.0} samples/s, dropped {dropped}");
    }
    if run("simulation") {
        slowdown(n.min(1_000_000), if n >= 1_000_000 { 3000 } else { 300 });
    }
}
