"""Telemetry seen from Python: a zenoh subscriber decodes what `ipm` publishes, the MCAP holds
one sample per simulation step equal to the study's results, rerun-sdk loads the .rrd, and the
recorder survives SIGKILL (--recover), restarts without overwriting and skips malformed
messages. Skipped (with the reason) when the ipm binary lacks the `telemetry` feature.
"""

import csv
import json
import signal
import time

import pytest

import telemetry_helpers as th

pytestmark = pytest.mark.skipif(th.telemetry_skip_reason() is not None, reason=str(th.telemetry_skip_reason()))

DT = 1e-3
# A two-run grid: LIPM with the ankle strategy at x0 = 0, one push it recovers from, one it does not.
GRID = ["--models", "lipm", "--strategies", "ankle", "--x0-min", "0", "--x0-max", "0", "--x0-step", "0.02",
        "--xdot0-min", "0.1", "--xdot0-max", "0.5", "--xdot0-step", "0.4", "--quiet", "--record-runs", "grid"]


def runs_csv(folder):
    with open(folder / "runs.csv") as f:
        return list(csv.DictReader(f))


def unit_of(row):
    return f"lipm_ankle_x{float(row['x0_m']):g}_v{float(row['xdot0_mps']):g}"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One study run recorded directly to MCAP and RRD."""
    d = tmp_path_factory.mktemp("direct")
    th.run_ipm(["study", *GRID, "--out", d / "study", "--run", "direct",
                "--record-mcap", d / "s.mcap", "--record-rrd", d / "s.rrd"])
    return d


def rust_float_text(v):
    # Units name x0/xdot0 as Rust prints them: 0.1 -> "0.1", 0.5 -> "0.5", 0 -> "0".
    return f"{v:g}"


def test_mcap_holds_one_sample_per_step_equal_to_the_study(recorded):
    msgs = th.mcap_messages(recorded / "s.mcap")
    rows = runs_csv(recorded / "study")
    assert len(rows) == 2
    for row in rows:
        unit = f"lipm_ankle_x{rust_float_text(float(row['x0_m']))}_v{rust_float_text(float(row['xdot0_mps']))}"
        states = [m for m in msgs if m[0] == f"ipm/direct/{unit}/state"]
        end = float(row["time_s"])
        assert len(states) == round(end / DT) + 1, unit
        times = [m[1]["time"] for m in states]
        assert times[0] == 0.0 and times[-1] == pytest.approx(end, abs=1e-12)
        assert all(b > a for a, b in zip(times, times[1:]))
        assert all(m[2] == m[3] == round(m[1]["time"] * 1e9) for m in states), "log_time = publish_time = sim time"
        first = states[0][1]
        assert first["com"]["x"] == float(row["x0_m"])
        assert first["com"]["xd"] == float(row["xdot0_mps"])
        last = states[-1][1]
        events = [m[1] for m in msgs if m[0] == f"ipm/direct/{unit}/event"]
        if row["recovered"] == "true":
            assert last["recovered"] == 1
            assert any(e["kind"] == "recovered" and e["time"] == pytest.approx(end) for e in events)
        else:
            assert last["fallen"] == 1
            assert any(e["kind"] == "fallen" for e in events)
        # The last sample's input is never applied (the run ends there): the study's peak covers the rest.
        peak = max((abs(m[1]["applied"]["cop"]) for m in states[:-1]), default=0.0)
        assert peak == pytest.approx(float(row["peak_cop_m"]), abs=1e-12)


def test_mcap_has_schemas_and_parameter_metadata(recorded):
    from mcap.reader import make_reader

    with open(recorded / "s.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    encodings = {s.encoding for s in summary.schemas.values()}
    assert encodings == {"jsonschema"}
    schema = next(s for s in summary.schemas.values() if s.name.startswith("ipm.state"))
    props = json.loads(schema.data)["properties"]
    assert props["com"]["properties"]["x"]["description"] == "unit: m"
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}
    meta = th.mcap_metadata(recorded / "s.mcap")
    names = [m[0] for m in meta]
    assert names[0] == "ipm" and names.count("params") == 2
    params = [m[1] for m in meta if m[0] == "params"]
    assert all(p["param.sim.dt"] == "0.001" and p["param.model"] == "lipm" for p in params)


def test_rerun_loads_the_rrd_with_plots_world_and_events(recorded):
    from rerun.experimental import RrdReader

    store = RrdReader(str(recorded / "s.rrd")).stream().collect()
    df = store.reader(index="sim_time", contents="/plots/**").to_pandas()
    cols = " ".join(map(str, df.columns))
    assert "/plots/direct/lipm_ankle_x0_v0.1/com/x" in cols
    assert "/plots/direct/lipm_ankle_x0_v0.5/cp" in cols
    n = df["/plots/direct/lipm_ankle_x0_v0.1/com/x:Scalars:scalars"].notna().sum()
    rows = runs_csv(recorded / "study")
    assert n == round(float(rows[0]["time_s"]) / DT) + 1
    world = store.reader(index="sim_time", contents="/world/**").to_pandas()
    wcols = " ".join(map(str, world.columns))
    for e in ("leg", "com", "ground"):
        assert f"/world/direct/lipm_ankle_x0_v0.1/{e}" in wcols
    ev = store.reader(index="sim_time", contents="/events/**").to_pandas()
    assert any("/events/direct/" in str(c) for c in ev.columns)


def test_zenoh_subscriber_decodes_the_ipm_publisher(tmp_path):
    port = th.free_port()
    with th.zenoh_listener(port) as got:
        th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "pub",
                    "--publish", "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "10"])
        time.sleep(0.5)
        msgs = list(got)
    rows = runs_csv(tmp_path / "study")
    for row in rows:
        unit = unit_of(row)
        states = [m for k, m in msgs if k == f"ipm/pub/{unit}/state"]
        assert states, f"nothing for {unit}: {sorted({k for k, _ in msgs})}"
        for m in states:
            assert (m["format"], m["version"], m["type"]) == ("ipm-telemetry", 1, "state")
        names = [s["name"] for s in states[0]["signals"]]
        assert "com.x" in names and "recovered" in names
        assert sorted(m["seq"] for m in states) == list(range(len(states)))
        samples = sum(len(m["time"]) for m in states)
        assert samples == round(float(row["time_s"]) / DT) + 1
        x = names.index("com.xd")
        assert states[0]["values"][x][0] == float(row["xdot0_mps"])
        params = [m for k, m in msgs if k == f"ipm/pub/{unit}/params"]
        assert params and params[0]["params"]["model"] == "lipm"


def test_recorder_sigkill_then_recover(tmp_path):
    port = th.free_port()
    out = tmp_path / "killed.mcap"
    rec = th.start(["record", "ipm/**", "--mcap", out, "--listen", f"tcp/127.0.0.1:{port}"])
    try:
        assert th.wait_for_port(port), "recorder did not listen"
        th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "kill",
                    "--publish", "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "10"])
        time.sleep(2.5)  # at least two checkpoints
    finally:
        th.stop(rec, signal.SIGKILL)
    expected = sum(round(float(r["time_s"]) / DT) + 1 for r in runs_csv(tmp_path / "study"))
    salvaged = th.mcap_messages(out, seeking=False)
    assert len([m for m in salvaged if m[0].endswith("/state")]) == expected
    r = th.run_ipm(["record", "--recover", out, "-o", tmp_path / "fixed.mcap"])
    assert "recover:" in r.stdout
    fixed = th.mcap_messages(tmp_path / "fixed.mcap")  # a complete file: the seeking reader works
    assert len([m for m in fixed if m[0].endswith("/state")]) == expected
    assert any(name == "params" for name, _ in th.mcap_metadata(tmp_path / "fixed.mcap"))


def test_restart_writes_a_new_file_and_never_overwrites(tmp_path):
    out = tmp_path / "rec.mcap"
    out.write_bytes(b"an earlier recording")
    port = th.free_port()
    r = th.run_ipm(["record", "--mcap", out, "--listen", f"tcp/127.0.0.1:{port}", "--samples", "0"])
    assert out.read_bytes() == b"an earlier recording"
    assert (tmp_path / "rec-1.mcap").exists()
    assert "rec-1.mcap" in r.stdout
    th.mcap_messages(tmp_path / "rec-1.mcap")  # finished cleanly, readable


def test_malformed_and_foreign_messages_are_counted_and_skipped_and_sigterm_finishes(tmp_path):
    import zenoh

    port = th.free_port()
    out = tmp_path / "m.mcap"
    rec = th.start(["record", "ipm/**", "--mcap", out, "--listen", f"tcp/127.0.0.1:{port}"])
    try:
        assert th.wait_for_port(port)
        good = {"format": "ipm-telemetry", "version": 1, "type": "state", "run": "py", "unit": "u", "seq": 0,
                "signals": [{"name": "com.x", "unit": "m"}], "time": [0.0, 0.001], "values": [[0.5, None]]}
        session = zenoh.open(th.zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
        try:
            pubs = {k: session.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                    for k in ("ipm/py/u/state", "ipm/py/u/other", "ipm/py/u/event")}
            end = time.monotonic() + 10
            while not pubs["ipm/py/u/state"].matching_status.matching and time.monotonic() < end:
                time.sleep(0.05)
            pubs["ipm/py/u/state"].put(b"\x00 not json")
            pubs["ipm/py/u/state"].put(json.dumps({"format": "other"}))
            pubs["ipm/py/u/event"].put(json.dumps(good))  # a state batch on the event key
            pubs["ipm/py/u/other"].put(json.dumps(good))  # outside the key space
            pubs["ipm/py/u/state"].put(json.dumps(good))
            time.sleep(1.0)
        finally:
            session.close()
    finally:
        code, stdout, stderr = th.stop(rec, signal.SIGTERM)
    assert code == 0, stderr
    assert "skipped 3 malformed and 1 foreign" in stdout, stdout
    msgs = th.mcap_messages(out)  # SIGTERM finished the file: summary present
    states = [m for m in msgs if m[0] == "ipm/py/u/state"]
    assert [m[1]["com"]["x"] for m in states] == [0.5, None]
