"""Helpers for the telemetry tests: find an `ipm` built with telemetry, free loopback ports,
a Zenoh listener that collects ipm messages, MCAP readers, bounded process control.

Also meant for the FMU telemetry test (an fmpy-hosted FMU publishing to `zenoh_listener`).
Everything stays on 127.0.0.1; every process started here is stopped by PID.
"""

import array
import contextlib
import json
import os
import pathlib
import signal
import socket
import struct
import subprocess
import sys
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
        return f"{exe} does not exist (build it: cargo build --release)"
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
        msg = decode_payload(s.payload.to_bytes())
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


def start_listening(make_args, tries=5):
    """Starts `ipm ARGS` where `make_args(port)` listens on 127.0.0.1:port, with a port free
    now; returns (process, port). A port found free may be taken before the process binds it
    (another process's listener or outgoing connection: a viewer beside the test opens its
    own), so a start that ends with "Address already in use" is tried again on another port."""
    for _ in range(tries):
        port = free_port()
        proc = start(make_args(port))
        end = time.monotonic() + 20.0
        while proc.poll() is None and time.monotonic() < end:
            if wait_for_port(port, 0.2):
                time.sleep(0.3)  # a listener of another process answers too: still running?
                if proc.poll() is None:
                    return proc, port
        code, stdout, stderr = stop(proc)
        if "Address already in use" not in stderr:
            raise AssertionError(f"ipm {make_args(port)} did not listen on {port} (exit {code}): {stderr}")
    raise AssertionError(f"no free port for ipm {make_args(port)} in {tries} tries")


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


def decode_payload(payload):
    """An ipm-telemetry message (format version 2) as a dict, with the standard library only.

    State batches are binary: b"IPMS", u16 version, u16 0, u32 header length H, H bytes of
    JSON header, zero padding to a multiple of 8, then (1 + signals) * samples little-endian
    doubles (the times, then each signal's column). They decode to the header plus "time"
    and "values" (one list per signal). Events and parameters are JSON objects."""
    payload = bytes(payload)
    if payload[:4] != b"IPMS":
        return json.loads(payload)
    version, _, hlen = struct.unpack_from("<HHI", payload, 4)
    head = json.loads(payload[12:12 + hlen])
    assert head["version"] == version
    start = (12 + hlen + 7) // 8 * 8
    cols = array.array("d")
    cols.frombytes(payload[start:])
    if sys.byteorder == "big":
        cols.byteswap()
    n = head["samples"]
    assert len(cols) == n * (1 + len(head["signals"])), "length matches the header"
    head["time"] = list(cols[:n])
    head["values"] = [list(cols[(i + 1) * n:(i + 2) * n]) for i in range(len(head["signals"]))]
    return head


def encode_state(run, unit, seq, signals, times, values):
    """A binary state batch (format version 2), e.g. to publish from Python."""
    header = json.dumps({"format": "ipm-telemetry", "version": 2, "type": "state", "run": run, "unit": unit,
                         "seq": seq, "signals": signals, "samples": len(times)}).encode()
    out = bytearray(b"IPMS" + struct.pack("<HHI", 2, 0, len(header)) + header)
    out += b"\0" * (-len(out) % 8)
    for col in [times, *values]:
        out += struct.pack(f"<{len(col)}d", *col)
    return bytes(out)


def _varint(data, at):
    v, shift = 0, 0
    while True:
        b = data[at]
        at += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return v, at


def decode_flat_protobuf(data):
    """The doubles of a flat protobuf message (field 1 = time, then the group's fields), and for a
    message of a shared channel the unit's name (a string in the last field) after them."""
    out, at = [], 0
    while at < len(data):
        key, at = _varint(data, at)
        if key & 7 == 2 and key >> 3 == len(out) + 1:
            n, at = _varint(data, at)
            assert at + n == len(data), "the unit is the last field"
            return out + [data[at:at + n].decode()]
        assert key & 7 == 1 and key >> 3 == len(out) + 1, f"field {key >> 3} wire type {key & 7}"
        out.append(struct.unpack_from("<d", data, at)[0])
        at += 8
    return out


def _iter_mcap(path, seeking):
    from mcap.reader import NonSeekingReader, make_reader

    with open(path, "rb") as f:
        if seeking:
            it = make_reader(f).iter_messages()
        else:
            it = NonSeekingReader(f, validate_crcs=False).iter_messages(log_time_order=False)
        try:
            yield from it
        except Exception:  # a truncated tail ends the scan; what came before counts
            if seeking:
                raise


def _decode_mcap_message(schema, channel, data):
    if channel.message_encoding == "protobuf" and schema.name.startswith("foxglove."):
        from mcap_protobuf.decoder import DecoderFactory

        msg = DecoderFactory().decoder_for("protobuf", schema)(data)
        if schema.name == "foxglove.SceneUpdate":
            (e,) = msg.entities
            xyz = lambda v: (v.x, v.y, v.z)  # noqa: E731
            return {"time": e.timestamp.seconds + e.timestamp.nanos * 1e-9, "id": e.id, "frame": e.frame_id,
                    "lines": [[xyz(p) for p in line.points] for line in e.lines],
                    "spheres": [xyz(b.pose.position) for b in e.spheres],
                    "texts": [(t.text, xyz(t.pose.position)) for t in e.texts],
                    "cubes": [(xyz(c.pose.position), xyz(c.size)) for c in e.cubes],
                    "arrows": [(xyz(a.pose.position), a.shaft_length + a.head_length) for a in e.arrows]}
        if schema.name == "foxglove.FrameTransforms":
            t = msg.transforms[0].timestamp
            return {"time": t.seconds + t.nanos * 1e-9,
                    "transforms": [(f.parent_frame_id, f.child_frame_id, (f.translation.x, f.translation.y, f.translation.z),
                                    (f.rotation.x, f.rotation.y, f.rotation.z, f.rotation.w)) for f in msg.transforms]}
        return {"time": msg.timestamp.seconds + msg.timestamp.nanos * 1e-9, "level": msg.level,
                "message": msg.message, "name": msg.name}
    if channel.message_encoding == "protobuf":
        names = json.loads(channel.metadata["signals"])
        values = decode_flat_protobuf(data)
        if channel.metadata.get("shared") == "true":
            # A channel many units share (a study's grid beyond its first 1000 units): the last
            # field names the unit.
            *values, unit = values
            assert len(values) == len(names) + 1, channel.topic
            return {"time": values[0], **dict(zip(names, values[1:])), "unit": unit}
        assert len(values) == len(names) + 1, channel.topic
        return {"time": values[0], **dict(zip(names, values[1:]))}
    return json.loads(data)


def mcap_messages(path, seeking=True):
    """[(topic, message, log_time, publish_time)] of an MCAP file; protobuf state messages
    become {"time": t, "<signal>": v, ...} with the signal names of their channel; seeking=False
    reads a file without summary (cut short by a crash)."""
    return [(channel.topic, _decode_mcap_message(schema, channel, message.data), message.log_time, message.publish_time)
            for schema, channel, message in _iter_mcap(path, seeking)]


def is_state_topic(topic):
    """A state channel: `.../state`, one protobuf message per sample with every signal."""
    return topic.endswith("/state")


def mcap_samples(path, seeking=True):
    """{(run, unit): [sample, ...]} of an MCAP file written by ipm: each unit's samples in
    order, each a dict {"time": t, "com.x": ..., "zmp": ..., ...} with the signal names of the
    variable tables. A unit has one protobuf state channel, `ipm/<run>/<unit>/state`
    (metadata `run`, `unit`, `signals`: the names of the fields after `time`), one message per
    sample (units sharing `ipm/<run>/units/state` name theirs in each message)."""
    out = {}
    for schema, channel, message in _iter_mcap(path, seeking):
        if channel.message_encoding != "protobuf" or not is_state_topic(channel.topic):
            continue
        row = _decode_mcap_message(schema, channel, message.data)
        key = (channel.metadata["run"], row.pop("unit", None) or channel.metadata["unit"])
        assert message.log_time == message.publish_time, channel.topic
        out.setdefault(key, []).append(row)
    return out


def mcap_metadata(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [(m.name, dict(m.metadata)) for m in make_reader(f).iter_metadata()]
