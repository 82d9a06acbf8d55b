"""Zenoh beyond one machine, run on one: network namespaces stand in for hosts.

Three namespaces made for this run (unique names, removed at the end, also on failure):

    publisher (P) 10.231.0.2/30 --veth-- 10.231.0.1/30 router (R) 10.231.0.5/30 --veth-- 10.231.0.6/30 recorder (C)

No namespace has a default route or a link to the host; P and C have no route to each other,
so every byte between them passes through the Zenoh router in R (the router does not forward
IP: it relays Zenoh messages). Nothing here can leave the namespaces. The router is the
`eclipse-zenoh` Python package in router mode (there is no zenohd here, and `ipm` has no router
command); `ipm study --publish` runs in P, `ipm record` in C, and an fmpy-hosted FMU with
`telemetry.endpoint` pointed at the router in P.

Two set-ups, both in docs/telemetry.md ("Two machines through a router"):

- `zenohd`: the router exactly as the documented `zenohd --no-multicast-scouting -l ...`
  (Zenoh's default router config). Zenoh 1.10 puts every peer connected to a router into one
  region and expects peers of a region to connect to each other, so two `ipm` peers that only
  connect to the router never see each other. The recorder is therefore a Zenoh *client* of
  the router (`--zenoh-config` with `mode: "client"`); the publishers stay peers.
- `regions`: the router gives each interface its own subregion (`gateway.south` filtered by
  interface), and then `ipm`'s own defaults (peers, only `--connect`) work on both sides.

Checks: the recording made through the router is complete and identical, message for message,
to a loopback recording of the same study, and an FMU's samples arrive complete and equal to
what `fmi2GetReal` returned. With the publisher's link throttled, every sample still arrives
or the loss is reported: a publisher keeps its session open until a recorder confirms what it
wrote (the recorder's `received` queryable); through a router the tail used to be lost while the
study reported it sent. Skipped, with the reason, where namespaces cannot be made (not root, no
`ip`, `ip netns add` or veth pairs refused). About 25 s, most of it packaging the FMUs.
"""

import json
import os
import re
import secrets
import select
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import time

import pytest

import telemetry_helpers as th

pytestmark = pytest.mark.skipif(th.telemetry_skip_reason() is not None, reason=str(th.telemetry_skip_reason()))

HERE = os.path.dirname(os.path.abspath(__file__))
PREFIX = "ipmtest"  # namespaces are PREFIX-<pytest pid>-<random>-<role>
ROUTER_P, PUB = "10.231.0.1", "10.231.0.2"  # router <-> publisher link, 10.231.0.0/30
ROUTER_C, REC = "10.231.0.5", "10.231.0.6"  # router <-> recorder link, 10.231.0.4/30
PORTS = {"zenohd": 7447, "regions": 7448}
# Through a router, what a publisher had queued when it closed its session was lost, while it
# reported every sample sent; an FMU whose host calls fmi2Terminate right after the last step
# (as fmpy's simulate_fmu does) lost its whole stream so about 1 run in 10-40. The publisher now
# waits for a recorder's confirmation before it closes, so the FMU test terminates at once by
# default; IPM_NETNS_LINGER=1 waits that long before fmi2Terminate.
LINGER = float(os.environ.get("IPM_NETNS_LINGER", "0"))
# What a publisher adds to its report when a recorder confirmed every sample (absent when the
# recorder stopped before it was asked: --samples N ends it at the last one).
CONFIRMED = "(; all confirmed by a recorder)?"
STEP_TIMEOUT = 60.0  # the bound of any one wait in this module (each normally takes 1-3 s)
DT = 1e-3

# Two models, two pushes each at x0 = 0 (one recovered, one fallen): four units, 1988 samples.
STUDY = ["--models", "lipm,lippfm", "--strategies", "ankle", "--x0-min", "0", "--x0-max", "0", "--x0-step", "0.02",
         "--xdot0-min", "0.1", "--xdot0-max", "0.5", "--xdot0-step", "0.4", "--quiet", "--record-runs", "grid"]

# The router: a Zenoh session in router mode from a JSON config; ends on SIGTERM.
ROUTER = textwrap.dedent(
    """
    import signal, sys, threading
    import zenoh

    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    session = zenoh.open(zenoh.Config.from_json5(sys.argv[1]))
    print("ready", flush=True)
    done.wait()
    session.close()
    """
)

# An FMU in P: LIPPFM streaming to the router; prints what fmi2GetReal returned at each sample
# time (hex floats: exact), the FMU's telemetry report at fmi2Terminate and anything it logged
# above fmi2OK. It waits `linger` seconds between the last step and fmi2Terminate (see LINGER).
FMU_HOST = textwrap.dedent(
    """
    import json, sys, time
    sys.path.insert(0, sys.argv[1])
    from fmu_support import RECORDER, instantiate, slave, vr
    from fmpy import read_model_description

    folder, endpoint, run, steps, h = sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5]), float(sys.argv[6])
    linger = float(sys.argv[7])
    md = read_model_description(folder)
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    refs = [vr(md, n) for n in outputs]
    s = instantiate(slave(folder, md, "plant"), logging_on=True)
    s.setBoolean([vr(md, "telemetry.enabled")], [True])
    s.setString([vr(md, "telemetry.endpoint"), vr(md, "telemetry.run")], [endpoint, run])
    s.setReal([vr(md, "telemetry.wait"), vr(md, "init.xd0")], [20.0, 0.25])
    s.setupExperiment(startTime=0.0, stopTime=steps * h)
    s.enterInitializationMode()
    s.exitInitializationMode()
    rows = [[0.0, *s.getReal(refs)]]
    for k in range(steps):
        t = k * h
        s.doStep(t, h)
        rows.append([t + h, *s.getReal(refs)])
    time.sleep(linger)
    s.terminate()
    s.freeInstance()
    report = [t for _, _, t in RECORDER.messages if t and t.startswith("fmi2Terminate: telemetry")]
    warnings = [(st, t) for st, _, t in RECORDER.messages if st != 0]
    print(json.dumps({"outputs": outputs, "rows": [[v.hex() for v in r] for r in rows], "report": report,
                      "warnings": warnings}))
    """
)


def sh(args, timeout=10.0, check=True):
    r = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    if check and r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({r.returncode}): {r.stderr.strip()}")
    return r


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def netns_pids(name):
    r = sh(["ip", "netns", "pids", name], check=False)
    return [int(p) for p in r.stdout.split()] if r.returncode == 0 else []


def remove_stale_namespaces():
    """Namespaces of an earlier run of this module whose pytest died before its cleanup and
    which hold no process (a namespace with processes is left alone)."""
    r = sh(["ip", "netns", "list"], check=False)
    for line in r.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        m = re.fullmatch(rf"{PREFIX}-(\d+)-[0-9a-f]+-\w+", name)
        if m and int(m.group(1)) != os.getpid() and not pid_alive(int(m.group(1))) and not netns_pids(name):
            sh(["ip", "netns", "del", name], check=False)


class Namespaces:
    """The namespaces of this run and every process started in them; close() stops the
    processes by PID and deletes the namespaces, bounded in time, and may be called twice."""

    def __init__(self):
        tag = f"{PREFIX}-{os.getpid()}-{secrets.token_hex(3)}"
        self.names = {role: f"{tag}-{role}" for role in ("router", "pub", "rec")}
        self.created = []
        self.procs = []

    def create(self):
        for name in self.names.values():
            sh(["ip", "netns", "add", name])
            self.created.append(name)
            sh(["ip", "-n", name, "link", "set", "lo", "up"])
        r, p, c = (self.names[k] for k in ("router", "pub", "rec"))
        # veth pairs made inside the namespaces: no interface ever exists on the host.
        for here, addr_here, there, addr_there, iface in ((r, ROUTER_P, p, PUB, "to-pub"), (r, ROUTER_C, c, REC, "to-rec")):
            sh(["ip", "-n", here, "link", "add", iface, "type", "veth", "peer", "name", "eth0", "netns", there])
            sh(["ip", "-n", here, "addr", "add", f"{addr_here}/30", "dev", iface])
            sh(["ip", "-n", there, "addr", "add", f"{addr_there}/30", "dev", "eth0"])
            sh(["ip", "-n", here, "link", "set", iface, "up"])
            sh(["ip", "-n", there, "link", "set", "eth0", "up"])

    def popen(self, role, args, stderr=subprocess.PIPE):
        """Starts `args` in namespace `role` (`ip netns exec` execs it: the PID is the command's)."""
        proc = subprocess.Popen(["ip", "netns", "exec", self.names[role], *map(str, args)], stdout=subprocess.PIPE,
                                stderr=stderr, text=True)
        self.procs.append(proc)
        return proc

    def run(self, role, args, timeout=STEP_TIMEOUT):
        proc = self.popen(role, args)
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            code, out, err = th.stop(proc, signal.SIGKILL, timeout=10)
            raise AssertionError(f"{' '.join(map(str, args))} did not end in {timeout} s:\n{out}\n{err}")
        return proc.returncode, out, err

    def close(self):
        for proc in self.procs:
            if proc.poll() is None:
                th.stop(proc, signal.SIGTERM, timeout=5)
        for name in self.created:
            for pid in netns_pids(name):  # only processes of this run can be in its namespaces
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + 5
        while any(netns_pids(n) for n in self.created) and time.monotonic() < end:
            time.sleep(0.05)
        for name in list(self.created):
            sh(["ip", "netns", "del", name], check=False)
            self.created.remove(name)


@pytest.fixture(scope="module")
def netns(request):
    if os.geteuid() != 0:
        pytest.skip(f"network namespaces need root (running as uid {os.geteuid()})")
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (Debian package iproute2) to create network namespaces")
    remove_stale_namespaces()
    ns = Namespaces()
    request.addfinalizer(ns.close)  # runs even if the set-up below fails
    try:
        ns.create()
    except (RuntimeError, subprocess.TimeoutExpired) as e:
        ns.close()
        pytest.skip(f"cannot create network namespaces with veth pairs here: {e}")
    return ns


def router_config(kind):
    """`zenohd`: what `zenohd --no-multicast-scouting -l tcp/A:7447 -l tcp/B:7447` runs;
    `regions`: the same with one south subregion per interface."""
    port = PORTS[kind]
    conf = {"mode": "router", "listen": {"endpoints": [f"tcp/{ROUTER_P}:{port}", f"tcp/{ROUTER_C}:{port}"]},
            "connect": {"endpoints": []}, "scouting": {"multicast": {"enabled": False}}}
    if kind == "regions":
        conf["scouting"]["gossip"] = {"enabled": False}
        conf["gateway"] = {"south": [{"filters": [{"interfaces": [i]}]} for i in ("to-pub", "to-rec")]}
    return conf


@pytest.fixture(scope="module")
def routers(netns, tmp_path_factory):
    """Both routers running in the router namespace, and the namespaces checked: no default
    route anywhere, no route between publisher and recorder."""
    for role, name in netns.names.items():
        assert sh(["ip", "-n", name, "route", "show", "default"]).stdout.strip() == "", f"{role} has a default route"
        links = sh(["ip", "-n", name, "-o", "link", "show"]).stdout
        assert len(links.splitlines()) == (3 if role == "router" else 2), links  # lo + its veth ends
    code, _out, err = netns.run("pub", [sys.executable, "-c", textwrap.dedent(f"""
        import socket
        s = socket.socket()
        s.settimeout(2)
        try:
            s.connect(("{REC}", {PORTS['zenohd']}))
        except OSError as e:
            raise SystemExit(e.errno)
        """)], timeout=20)
    assert code != 0, "the publisher namespace reaches the recorder directly"
    d = tmp_path_factory.mktemp("router")
    (d / "router.py").write_text(ROUTER)
    for kind in PORTS:
        with open(d / f"{kind}.log", "w") as log:  # a file: a full pipe would stall the router
            proc = netns.popen("router", [sys.executable, d / "router.py", json.dumps(router_config(kind))], stderr=log)
        ready, _, _ = select.select([proc.stdout], [], [], STEP_TIMEOUT)
        line = proc.stdout.readline() if ready else ""
        if line.strip() != "ready":
            th.stop(proc, timeout=5)
            raise AssertionError(f"router {kind} did not start: {line!r}\n{(d / f'{kind}.log').read_text()}")
    return PORTS


def zenoh_flags(kind, tmp_path, connect):
    """The recorder's Zenoh flags in set-up `kind`."""
    if kind == "zenohd":
        client = tmp_path / "client.json5"
        client.write_text('{mode: "client", scouting: {multicast: {enabled: false}, gossip: {enabled: false}}}\n')
        return ["--zenoh-config", client, "--connect", connect]
    return ["--connect", connect]


def finish(proc, what, timeout=STEP_TIMEOUT, context=""):
    """Waits (bounded) for a process that ends by itself; stops it by PID if it does not."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        code, out, err = th.stop(proc, signal.SIGTERM, timeout=10)
        raise AssertionError(f"{what} did not end within {timeout} s (exit {code} after SIGTERM):\n{out}\n{err}\n{context}")
    assert proc.returncode == 0, f"{what} failed ({proc.returncode}):\n{out}\n{err}"
    return out, err


def expected_samples(study_dir):
    import csv

    with open(study_dir / "runs.csv") as f:
        return sum(round(float(r["time_s"]) / DT) + 1 for r in csv.DictReader(f))


def recording(path):
    """Everything an MCAP holds that does not depend on where it was made: per channel its
    schema, encoding and metadata and its messages (log and publish time, bytes) in order,
    and the metadata records."""
    from mcap.reader import make_reader

    channels = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            entry = channels.setdefault(channel.topic, {
                "schema": (schema.name, schema.encoding, schema.data) if schema else None,
                "encoding": channel.message_encoding, "metadata": dict(channel.metadata), "messages": []})
            entry["messages"].append((message.log_time, message.publish_time, message.data))
    return channels, th.mcap_metadata(path)


def bits(samples):
    """{(run, unit): [sample]} with every value as its IEEE bytes (NaN compares equal)."""
    return {k: [{n: struct.pack("<d", v) for n, v in s.items()} for s in rows] for k, rows in samples.items()}


@pytest.fixture(scope="module")
def loopback(tmp_path_factory):
    """The study published and recorded on 127.0.0.1 in this namespace, as the other telemetry
    tests do; also the expected sample count (from a run without Zenoh)."""
    d = tmp_path_factory.mktemp("loopback")
    th.run_ipm(["study", *STUDY, "--out", d / "plain"])
    n = expected_samples(d / "plain")
    port = th.free_port()
    rec = th.start(["record", "ipm/**", "--mcap", d / "run.mcap", "--listen", f"tcp/127.0.0.1:{port}", "--samples", n])
    try:
        assert th.wait_for_port(port), "the loopback recorder does not listen"
        th.run_ipm(["study", *STUDY, "--out", d / "study", "--run", "netns", "--publish",
                    "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "20"], timeout=STEP_TIMEOUT)
        out, _ = finish(rec, "the loopback recorder")
    finally:
        if rec.poll() is None:
            th.stop(rec, timeout=5)
    assert f"record: {n} samples" in out, out
    return d, n


@pytest.mark.parametrize("kind", list(PORTS))
def test_study_recorded_through_the_router_equals_the_loopback_recording(kind, netns, routers, loopback, tmp_path):
    ref_dir, n = loopback
    port = routers[kind]
    mcap = tmp_path / "run.mcap"
    rec = netns.popen("rec", [th.ipm_binary(), "record", "ipm/**", "--mcap", mcap, "--samples", n,
                              *zenoh_flags(kind, tmp_path, f"tcp/{ROUTER_C}:{port}")])
    code, out, err = netns.run("pub", [th.ipm_binary(), "study", *STUDY, "--out", tmp_path / "study", "--run", "netns",
                                       "--publish", "--connect", f"tcp/{ROUTER_P}:{port}", "--wait-subscriber", "20"])
    assert code == 0, f"the study failed ({code}):\n{out}\n{err}"
    assert re.search(rf"published run netns: {n} samples sent, 0 dropped, \d+ events{CONFIRMED}\n", out), out
    rec_out, rec_err = finish(rec, "the recorder (--samples)")
    assert f"record: {n} samples" in rec_out and "skipped 0 malformed and 0 foreign messages; 0 messages missing" in rec_out, rec_out
    assert "reachable from other machines" not in rec_err + err  # connect only: neither listens
    assert (tmp_path / "study" / "runs.csv").read_bytes() == (ref_dir / "study" / "runs.csv").read_bytes()

    samples, ref_samples = th.mcap_samples(mcap), th.mcap_samples(ref_dir / "run.mcap")
    assert sorted(samples) == sorted(ref_samples) and len(samples) == 4, sorted(samples)
    assert sum(map(len, samples.values())) == n
    assert bits(samples) == bits(ref_samples), "samples differ from the loopback recording"
    channels, meta = recording(mcap)
    ref_channels, ref_meta = recording(ref_dir / "run.mcap")
    assert sorted(channels) == sorted(ref_channels)
    for topic, ch in channels.items():
        ref = ref_channels[topic]
        assert {k: v for k, v in ch.items() if k != "messages"} == {k: v for k, v in ref.items() if k != "messages"}, topic
        assert len(ch["messages"]) == len(ref["messages"]), topic
        assert ch["messages"] == ref["messages"], f"{topic}: messages differ"
    events = [t for t in channels if t.endswith("/event")]
    assert len(events) == 4 and all(channels[t]["messages"] for t in events), events
    assert meta == ref_meta


@pytest.mark.parametrize("kind", list(PORTS))
def test_fmu_streams_through_the_router_completely(kind, netns, routers, extracted, tmp_path):
    steps, h = 1000, 0.002
    port = routers[kind]
    run = f"fmu-{kind}"
    mcap = tmp_path / "fmu.mcap"
    rec = netns.popen("rec", [th.ipm_binary(), "record", "ipm/**", "--mcap", mcap, "--samples", steps + 1,
                              *zenoh_flags(kind, tmp_path, f"tcp/{ROUTER_C}:{port}")])
    script = tmp_path / "fmu_host.py"
    script.write_text(FMU_HOST)
    code, out, err = netns.run("pub", [sys.executable, script, HERE, extracted["LIPPFM"], f"tcp/{ROUTER_P}:{port}",
                                       run, steps, h, LINGER])
    assert code == 0, f"the FMU host failed ({code}):\n{out}\n{err}"
    host = json.loads(out.strip().splitlines()[-1])
    rec_out, _ = finish(rec, "the recorder (--samples)", timeout=20,
                        context=f"FMU: {host['report']} {host['warnings']}\n{err}")
    assert f"record: {steps + 1} samples" in rec_out and "0 messages missing" in rec_out, rec_out
    assert host["warnings"] == [], host["warnings"]
    assert len(host["report"]) == 1 and re.fullmatch(
        rf"fmi2Terminate: telemetry ipm/{run}/plant: {steps + 1} samples, {steps + 1} sent, 0 dropped{CONFIRMED}",
        host["report"][0]), host
    got = th.mcap_samples(mcap)
    assert list(got) == [(run, "plant")], list(got)
    rows = [[float.fromhex(v) for v in r] for r in host["rows"]]
    assert len(got[(run, "plant")]) == len(rows) == steps + 1
    for k, (sample, row) in enumerate(zip(got[(run, "plant")], rows)):
        assert struct.pack("<d", sample["time"]) == struct.pack("<d", row[0]), k
        for name, value in zip(host["outputs"], row[1:]):
            assert struct.pack("<d", sample[name]) == struct.pack("<d", value), (k, name)


def test_a_slow_link_loses_no_tail_through_the_router(netns, routers, loopback, tmp_path):
    """The publisher's link throttled to 2 Mbit/s (the study's 1988 samples take about a
    second): every sample must still reach the recorder, or the study must report the loss."""
    if shutil.which("tc") is None:
        pytest.skip("no `tc` (iproute2) to throttle the link")
    _ref, n = loopback
    port = routers["zenohd"]
    tc = ["ip", "netns", "exec", netns.names["pub"], "tc", "qdisc"]
    if sh([*tc, "add", "dev", "eth0", "root", "tbf", "rate", "2mbit", "burst", "16kb", "latency", "2s"],
          check=False).returncode != 0:
        pytest.skip("the tbf queueing discipline is not available")
    try:
        rec = netns.popen("rec", [th.ipm_binary(), "record", "ipm/**", "--mcap", tmp_path / "run.mcap", "--samples", n,
                                  *zenoh_flags("zenohd", tmp_path, f"tcp/{ROUTER_C}:{port}")])
        code, out, err = netns.run("pub", [th.ipm_binary(), "study", *STUDY, "--out", tmp_path / "study", "--run", "slow",
                                           "--publish", "--connect", f"tcp/{ROUTER_P}:{port}", "--wait-subscriber", "20"])
        assert code == 0, err
    finally:
        sh([*tc, "del", "dev", "eth0", "root"], check=False)
    if "not confirmed by a recorder" in out:  # the loss is reported, not called sent
        if rec.poll() is None:
            th.stop(rec, timeout=5)
        return
    assert f"{n} samples sent, 0 dropped" in out, out
    finish(rec, "the recorder (--samples)", timeout=5, context=out)
