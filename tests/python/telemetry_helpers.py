"""Helpers for the telemetry tests: find an `ipm` built with telemetry, free loopback ports,
a Zenoh listener that collects ipm messages, MCAP readers, bounded process control.

Also meant for the FMU telemetry test (an fmpy-hosted FMU publishing to `zenoh_listener`).
Everything stays on 127.0.0.1; every process started here is stopped by PID.
"""

import contextlib
import json
import os
import pathlib
import signal
import socket
import subprocess
import threading
import time

REPO = pathlib.Path(os.environ.get("IPM_REPO", pathlib.Path(__file__).resolve().parents[2]))


def ipm_binary():
    """The ipm binary to test: $IPM_BIN, else target/release/ipm of the repo."""
    env = os.environ.get("IPM_BIN")
    if env:
        return pathlib.Path(env)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "ipm"


def telemetry_skip_reason():
    """None if the ipm binary has `ipm record`, else why the telemetry tests are skipped."""
    exe = ipm_binary()
    if not exe.exists():
        return f"{exe} does not exist (build it: cargo build --release --features telemetry)"
    r = subprocess.run([str(exe), "record", "--help"], capture_output=True, timeout=30)
    if r.returncode != 0:
        return f"{exe} was built without the `telemetry` feature (cargo build --release --features telemetry)"
    return None


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port, timeout=20.0):
    """Waits until something accepts TCP connections on 127.0.0.1:port."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.2):
            return True
        time.sleep(0.05)
    return False


def zenoh_config(listen=None, connect=None):
    """A loopback-only peer config: multicast and gossip scouting off."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps(listen or []))
    conf.insert_json5("connect/endpoints", json.dumps(connect or []))
    return conf


@contextlib.contextmanager
def zenoh_listener(port, key="ipm/**"):
    """A Zenoh peer listening on tcp/127.0.0.1:port; yields a list filled with (key, message)
    of every decoded sample on `key` (the list grows while the block runs)."""
    import zenoh

    got = []
    lock = threading.Lock()

    def on_sample(s):
        msg = json.loads(bytes(s.payload.to_bytes()))
        with lock:
            got.append((str(s.key_expr), msg))

    session = zenoh.open(zenoh_config(listen=[f"tcp/127.0.0.1:{port}"]))
    try:
        sub = session.declare_subscriber(key, on_sample)
        try:
            yield got
        finally:
            sub.undeclare()
    finally:
        session.close()


def start(args, **kw):
    """Starts `ipm ARGS` with captured output."""
    return subprocess.Popen(
        [str(ipm_binary()), *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def stop(proc, sig=signal.SIGTERM, timeout=30.0):
    """Sends `sig` to the process by PID and waits (bounded); kills it if it hangs."""
    if proc.poll() is None:
        os.kill(proc.pid, sig)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=10)
    return proc.returncode, out, err


def run_ipm(args, timeout=300):
    r = subprocess.run([str(ipm_binary()), *map(str, args)], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"ipm {' '.join(map(str, args))} failed:\n{r.stdout}\n{r.stderr}"
    return r


def mcap_messages(path, seeking=True):
    """[(topic, json, log_time, publish_time)] of an MCAP file; seeking=False reads a file
    without summary (cut short by a crash)."""
    from mcap.reader import NonSeekingReader, make_reader

    with open(path, "rb") as f:
        if seeking:
            it = make_reader(f).iter_messages()
        else:
            it = NonSeekingReader(f, validate_crcs=False).iter_messages(log_time_order=False)
        out = []
        try:
            for _schema, channel, message in it:
                out.append((channel.topic, json.loads(message.data), message.log_time, message.publish_time))
        except Exception:  # a truncated tail ends the scan; what came before counts
            if seeking:
                raise
        return out


def mcap_metadata(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [(m.name, dict(m.metadata)) for m in make_reader(f).iter_metadata()]
