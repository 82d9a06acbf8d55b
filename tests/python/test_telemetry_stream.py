"""Telemetry seen from Python: a zenoh subscriber decodes what `ipm` publishes, the MCAP holds
one sample per simulation step equal to the study's results, rerun-sdk loads the .rrd, and the
recorder survives SIGKILL (--recover), restarts without overwriting and skips malformed
messages. Skipped (with the reason) when the ipm binary lacks the `telemetry` feature.
"""

import csv
import json
import math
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
    samples = th.mcap_samples(recorded / "s.mcap")
    msgs = th.mcap_messages(recorded / "s.mcap")
    rows = runs_csv(recorded / "study")
    assert len(rows) == 2
    for row in rows:
        unit = f"lipm_ankle_x{rust_float_text(float(row['x0_m']))}_v{rust_float_text(float(row['xdot0_mps']))}"
        states = samples[("direct", unit)]
        end = float(row["time_s"])
        assert len(states) == round(end / DT) + 1, unit
        times = [m["time"] for m in states]
        assert times[0] == 0.0 and times[-1] == pytest.approx(end, abs=1e-12)
        assert all(b > a for a, b in zip(times, times[1:]))
        state = [m for m in msgs if m[0] == f"ipm/direct/{unit}/state"]
        assert len(state) == len(states), "one message per sample"
        assert all(m[2] == m[3] == round(m[1]["time"] * 1e9) for m in state), "log_time = publish_time = sim time"
        first = states[0]
        assert first["com.x"] == float(row["x0_m"])
        assert first["com.xd"] == float(row["xdot0_mps"])
        last = states[-1]
        events = [m[1] for m in msgs if m[0] == f"ipm/direct/{unit}/event"]
        if row["recovered"] == "true":
            assert last["recovered"] == 1
            assert any(e["kind"] == "recovered" and e["time"] == pytest.approx(end) for e in events)
        else:
            assert last["fallen"] == 1
            assert any(e["kind"] == "fallen" for e in events)
        # The last sample's input is never applied (the run ends there): the study's peak covers the rest.
        peak = max((abs(m["applied.cop"]) for m in states[:-1]), default=0.0)
        assert peak == pytest.approx(float(row["peak_cop_m"]), abs=1e-12)


def test_mcap_has_one_state_channel_per_unit_with_protobuf_schemas_and_parameter_metadata(recorded):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(recorded / "s.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert {(s.name, s.encoding) for s in summary.schemas.values()} >= {("ipm.State", "protobuf"),
                                                                         ("ipm.event", "jsonschema")}
    unit = "lipm_ankle_x0_v0.1"
    topics = sorted(c.topic for c in summary.channels.values() if c.topic.startswith(f"ipm/direct/{unit}/"))
    assert topics == [f"ipm/direct/{unit}/{t}" for t in ("event", "log", "scene", "state")]
    state = next(c for c in summary.channels.values() if c.topic == f"ipm/direct/{unit}/state")
    signals = json.loads(state.metadata["signals"])
    assert {"com.x", "com.xd", "com.z", "com.zd", "applied.cop", "zmp"} <= set(signals)
    assert json.loads(state.metadata["units"])["com.xd"] == "m/s"
    # The protobuf runtime itself reads our FileDescriptorSet and decodes every message to the
    # same numbers as the plain decoder.
    plain = th.mcap_samples(recorded / "s.mcap")[("direct", unit)]
    with open(recorded / "s.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        decoded = [m for _s, _c, _m, m in reader.iter_decoded_messages(topics=[state.topic])]
    assert [d.DESCRIPTOR.full_name for d in decoded[:1]] == ["ipm.State"]
    # Flat fields, as Foxglove's and PlotJuggler's plots address them: `com.x` is `com_x`.
    assert [[getattr(d, n.replace(".", "_")) for n in ["time", *signals]] for d in decoded] == [
        [p[n] for n in ["time", *signals]] for p in plain]
    # Events also as Foxglove's well-known foxglove.Log, for its Log panel.
    log_topics = [c.topic for c in summary.channels.values() if c.topic.endswith("/log")]
    with open(recorded / "s.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        logs = [(s.name, m.log_time, d) for s, _c, m, d in reader.iter_decoded_messages(topics=log_topics)]
    assert len(logs) == 2 and {name for name, _, _ in logs} == {"foxglove.Log"}
    by_text = {d.message: (t, d) for _, t, d in logs}
    t, fallen = by_text["fallen"]
    assert fallen.level == 3 and fallen.name == "lipm_ankle_x0_v0.5"  # WARNING
    t, recovered = by_text["recovered"]
    assert recovered.level == 2 and recovered.timestamp.seconds * 10**9 + recovered.timestamp.nanos == t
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
    assert "/plots/direct/lipm_ankle_x0_v0.1/com" in cols
    assert "/plots/direct/lipm_ankle_x0_v0.5/main" in cols
    com = df["/plots/direct/lipm_ankle_x0_v0.1/com:Scalars:scalars"].dropna()
    rows = runs_csv(recorded / "study")
    assert len(com) == round(float(rows[0]["time_s"]) / DT) + 1
    # One row holds the group's signals in order: com.x, com.xd, com.z, com.zd.
    assert list(com.iloc[0])[:2] == [float(rows[0]["x0_m"]), float(rows[0]["xdot0_mps"])]
    world = store.reader(index="sim_time", contents="/world/**").to_pandas()
    wcols = " ".join(map(str, world.columns))
    # The moving parts of the scene (the foot and the capture band are static).
    for e in ("body/links", "body/masses", "points"):
        assert f"/world/direct/lipm_ankle_x0_v0.1/{e}" in wcols
    ev = store.reader(index="sim_time", contents="/events/**").to_pandas()
    assert any("/events/direct/" in str(c) for c in ev.columns)


def test_mcap_draws_the_model_for_foxgloves_3d_panel_every_10_ms(recorded):
    """`ipm/<run>/<unit>/scene`: Foxglove's well-known foxglove.SceneUpdate (decoded here by the
    protobuf runtime from the schema in the file), one pose per 10 ms of simulation time: the
    foot, the capture band, the LIPM's massless leg from the ankle to its mass at the COM, and
    the COM, ZMP, capture point and CMP as labelled balls where the samples put them."""
    from mcap.reader import make_reader

    unit = "lipm_ankle_x0_v0.1"
    with open(recorded / "s.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    scene = next(c for c in summary.channels.values() if c.topic == f"ipm/direct/{unit}/scene")
    assert summary.schemas[scene.schema_id].name == "foxglove.SceneUpdate"
    assert scene.message_encoding == "protobuf"
    samples = th.mcap_samples(recorded / "s.mcap")[("direct", unit)]
    poses = [m for t, m, _, _ in th.mcap_messages(recorded / "s.mcap") if t == scene.topic]
    assert len(poses) == (len(samples) - 1) // 10 + 1
    for k, pose in enumerate(poses):
        s = samples[10 * k]
        assert pose["time"] == pytest.approx(s["time"], abs=1e-9)
        assert (pose["id"], pose["frame"]) == (unit, "world")
        com = (s["com.x"], 0.0, s["com.z"])
        band, leg = pose["lines"]
        assert leg == [(0.0, 0.0, 0.0), com]
        # The ankle alone holds capture points over the 10 cm foot.
        assert band == [(-0.05, 0.0, 0.002), (0.05, 0.0, 0.002)]
        assert pose["spheres"][0] == com, "the LIPM's whole mass at the COM"
        assert pose["texts"] == [
            ("COM", (com[0], 0.0, com[2] + 0.04)),
            ("ZMP", (s["zmp"], 0.0, 0.04)),
            ("CP", (s["cp"], 0.0, 0.04)),
            ("CMP", (s["cmp"], 0.0, 0.04)),
        ]
        (foot_centre, foot_size), = pose["cubes"]
        assert foot_size[0] == pytest.approx(0.10) and foot_centre[0] == pytest.approx(0.0)
        assert pose["arrows"] == [], "no push in this run"


def rrd_layout(path):
    """(views as {(class, name, origin)}, tab names) of the last viewer layout in an .rrd."""
    from rerun.experimental import RrdReader

    reader = RrdReader(str(path))
    layouts = reader.blueprints()
    assert layouts and all(b.application_id == "ipm" for b in layouts), layouts
    views, tabs = set(), []
    for chunk in reader.stream(store=layouts[-1]):
        batch = chunk.to_record_batch()
        col = {f.name: batch.column(f.name).to_pylist() for f in batch.schema}
        if "ViewBlueprint:class_identifier" in col:
            for cls, name, origin in zip(col["ViewBlueprint:class_identifier"], col["ViewBlueprint:display_name"],
                                         col["ViewBlueprint:space_origin"]):
                views.add((cls[0], name[0], origin[0]))
        if "ContainerBlueprint:display_name" in col:
            tabs += [n[0] for n in col["ContainerBlueprint:display_name"]]
    return views, sorted(tabs)


def test_the_rrd_opens_with_a_tab_per_unit_showing_its_scene_events_and_plots(recorded):
    from rerun.experimental import RrdReader

    views, tabs = rrd_layout(recorded / "s.rrd")
    units = [unit_of(row) for row in runs_csv(recorded / "study")]
    assert tabs == sorted(units)
    store = RrdReader(str(recorded / "s.rrd")).stream().collect()
    plots = {str(c).split(":")[0] for c in store.reader(index="sim_time", contents="/plots/**").to_pandas().columns}
    expected = set()
    for u in units:
        expected |= {("3D", "scene", f"/world/direct/{u}"), ("TextLog", "events", f"/events/direct/{u}"),
                     ("TextDocument", "parameters", f"/params/direct/{u}")}
        groups = [p.rsplit("/", 1)[1] for p in plots if p.startswith(f"/plots/direct/{u}/")]
        assert sorted(groups) == ["applied", "com", "input", "main"], groups
        expected |= {("TimeSeries", g, f"/plots/direct/{u}/{g}") for g in groups}
    assert views == expected


def test_a_recording_of_many_units_falls_back_to_reruns_automatic_layout(tmp_path):
    from rerun.experimental import RrdReader

    grid = [a if a != "0.4" else "0.005" for a in GRID]  # 81 runs: more than the 64 tabs
    th.run_ipm(["study", *grid, "--out", tmp_path / "study", "--run", "many", "--record-rrd", tmp_path / "m.rrd"])
    assert len(runs_csv(tmp_path / "study")) == 81
    views, tabs = rrd_layout(tmp_path / "m.rrd")
    assert views == set() and tabs == []
    reader = RrdReader(str(tmp_path / "m.rrd"))
    auto = [c.to_record_batch().column("ViewportBlueprint:auto_views").to_pylist()
            for c in reader.stream(store=reader.blueprints()[-1]) if c.entity_path == "/viewport"]
    assert auto == [[[True]]], auto


def test_a_whole_study_grid_fits_one_mcap_file_on_shared_channels(tmp_path):
    """1771 units recorded into one MCAP file: the first 1000 get channels of their own, the
    rest share one state channel (`ipm/<run>/units/state`, the unit the message's last field),
    every sample is there (the state channels' message counts add up to the samples the study
    recorded), and the protobuf runtime decodes the shared messages from their schema as our
    reader does."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out = tmp_path / "grid.mcap"
    r = th.run_ipm(["study", "--models", "lipm", "--strategies", "ankle", "--x0-step", "0.0025", "--record-runs",
                    "grid", "--mcap", out, "--out", tmp_path / "study", "--quiet"])
    recorded = int(r.stdout.split("recorded ")[1].split(" samples")[0])
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = summary.channels.values()
        own = {c.metadata["unit"] for c in channels if th.is_state_topic(c.topic) and "shared" not in c.metadata}
        shared = [c for c in channels if c.metadata.get("shared") == "true"]
        assert len(own) == 1000, len(own)
        shared_states = [c for c in shared if th.is_state_topic(c.topic)]
        assert [c.topic.rsplit("/", 2)[1:] for c in shared_states] == [["units", "state"]]
        assert len(summary.channels) < 65535
        counts = summary.statistics.channel_message_counts
        states = [c.id for c in channels if th.is_state_topic(c.topic)]
        assert sum(counts[i] for i in states) == recorded
        shared_com = shared_states[0]
        decoder = DecoderFactory().decoder_for("protobuf", summary.schemas[shared_com.schema_id])
        units = set()
        for n, (schema, channel, message) in enumerate(reader.iter_messages(topics=[shared_com.topic])):
            mine = th._decode_mcap_message(schema, channel, message.data)
            theirs = decoder(message.data)
            fields = [f.name for f in theirs.DESCRIPTOR.fields]
            assert [getattr(theirs, f) for f in fields] == [mine["time"], *[mine[s] for s in json.loads(
                channel.metadata["signals"])], mine["unit"]]
            units.add(mine["unit"])
            if n == 3000:
                break
    assert len(units) > 5 and not units & own, "shared units are other units than those with channels"


def test_zenoh_subscriber_decodes_the_ipm_publisher(tmp_path):
    port = th.free_port()
    with th.zenoh_listener(port) as got:
        r = th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "pub",
                        "--publish", "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "10"])
        time.sleep(0.5)
        msgs = list(got)
    # A plain subscriber has no `received` queryable: nothing is claimed confirmed or lost.
    assert "confirmed" not in r.stdout, r.stdout
    rows = runs_csv(tmp_path / "study")
    for row in rows:
        unit = unit_of(row)
        states = [m for k, m in msgs if k == f"ipm/pub/{unit}/state"]
        assert states, f"nothing for {unit}: {sorted({k for k, _ in msgs})}"
        for m in states:
            assert (m["format"], m["version"], m["type"]) == ("ipm-telemetry", 2, "state")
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
    rrd = tmp_path / "killed.rrd"
    rec = th.start(["record", "ipm/**", "--mcap", out, "--rrd", rrd, "--listen", f"tcp/127.0.0.1:{port}"])
    try:
        assert th.wait_for_port(port), "recorder did not listen"
        th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "kill",
                    "--publish", "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "10"])
        time.sleep(2.5)  # at least two checkpoints
    finally:
        th.stop(rec, signal.SIGKILL)
    expected = sum(round(float(r["time_s"]) / DT) + 1 for r in runs_csv(tmp_path / "study"))
    salvaged = th.mcap_samples(out, seeking=False)
    assert sum(map(len, salvaged.values())) == expected
    r = th.run_ipm(["record", "--recover", out, "-o", tmp_path / "fixed.mcap"])
    assert "recover:" in r.stdout
    fixed = th.mcap_samples(tmp_path / "fixed.mcap")  # a complete file: the seeking reader works
    assert sum(map(len, fixed.values())) == expected
    assert any(name == "params" for name, _ in th.mcap_metadata(tmp_path / "fixed.mcap"))
    # The .rrd has no footer after SIGKILL, yet every checkpointed row reads back.
    from rerun.experimental import RrdReader

    df = RrdReader(str(rrd)).stream().collect().reader(index="sim_time", contents="/plots/**").to_pandas()
    com = [c for c in df.columns if str(c).endswith("/com:Scalars:scalars")]
    assert len(com) == 2
    assert sum(int(df[c].notna().sum()) for c in com) == expected


def test_restart_writes_a_new_file_and_never_overwrites(tmp_path):
    out = tmp_path / "rec.mcap"
    out.write_bytes(b"an earlier recording")
    port = th.free_port()
    r = th.run_ipm(["record", "--mcap", out, "--listen", f"tcp/127.0.0.1:{port}", "--samples", "0"])
    assert out.read_bytes() == b"an earlier recording"
    assert (tmp_path / "rec-1.mcap").exists()
    assert "rec-1.mcap" in r.stdout
    th.mcap_messages(tmp_path / "rec-1.mcap")  # finished cleanly, readable


def test_a_running_recorder_confirms_every_published_sample(tmp_path):
    # The publisher asks the recorder's `received` queryable before it closes its session, so
    # "sent" is backed by what the recorder wrote (a tail lost on the way would be reported).
    port = th.free_port()
    rec = th.start(["record", "--mcap", tmp_path / "rec.mcap", "--listen", f"tcp/127.0.0.1:{port}"])
    try:
        assert th.wait_for_port(port), "the recorder did not listen"
        r = th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "confirm", "--publish",
                        "--connect", f"tcp/127.0.0.1:{port}", "--wait-subscriber", "20"])
    finally:
        code, out, err = th.stop(rec)
    assert code == 0, err
    assert "0 dropped" in r.stdout and "; all confirmed by a recorder" in r.stdout, r.stdout
    recorded = int(out.split("record: ")[1].split(" samples")[0])
    sent = int(r.stdout.split("published run confirm: ")[1].split(" samples")[0])
    assert recorded == sent > 0, (out, r.stdout)


def test_a_recorder_that_cannot_start_leaves_no_file_and_no_numbered_names(tmp_path):
    import socket
    import subprocess

    # The port is taken (a listening socket of ours), so Zenoh cannot listen there.
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for _ in range(2):
            r = subprocess.run([str(th.ipm_binary()), "record", "--mcap", tmp_path / "rec.mcap", "--rrd",
                                tmp_path / "rec.rrd", "--listen", f"tcp/127.0.0.1:{port}", "--samples", "0"],
                               capture_output=True, text=True, timeout=60)
            assert r.returncode != 0, r.stdout
            assert "error" in r.stderr.lower(), r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_malformed_and_foreign_messages_are_counted_and_skipped_and_sigterm_finishes(tmp_path):
    import zenoh

    port = th.free_port()
    out = tmp_path / "m.mcap"
    rec = th.start(["record", "ipm/**", "--mcap", out, "--listen", f"tcp/127.0.0.1:{port}"])
    try:
        assert th.wait_for_port(port)
        # A binary batch made in Python: NaN travels as it is.
        good = th.encode_state("py", "u", 0, [{"name": "com.x", "unit": "m"}], [0.0, 0.001], [[0.5, math.nan]])
        session = zenoh.open(th.zenoh_config(connect=[f"tcp/127.0.0.1:{port}"]))
        try:
            pubs = {k: session.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                    for k in ("ipm/py/u/state", "ipm/py/u/other", "ipm/py/u/event")}
            end = time.monotonic() + 10
            while not pubs["ipm/py/u/state"].matching_status.matching and time.monotonic() < end:
                time.sleep(0.05)
            pubs["ipm/py/u/state"].put(b"\x00 not json")
            pubs["ipm/py/u/state"].put(json.dumps({"format": "other"}))
            pubs["ipm/py/u/event"].put(good)  # a state batch on the event key
            pubs["ipm/py/u/other"].put(good)  # outside the key space
            pubs["ipm/py/u/state"].put(good)
            time.sleep(1.0)
        finally:
            session.close()
    finally:
        code, stdout, stderr = th.stop(rec, signal.SIGTERM)
    assert code == 0, stderr
    assert "skipped 3 malformed and 1 foreign" in stdout, stdout
    states = th.mcap_samples(out)[("py", "u")]  # SIGTERM finished the file: summary present
    assert states[0] == {"time": 0.0, "com.x": 0.5}
    assert states[1]["time"] == 0.001 and math.isnan(states[1]["com.x"])


def test_record_streams_to_a_live_rerun_viewer(tmp_path):
    """`ipm record --rerun-connect URL` feeds a running viewer: here a headless `rerun` gRPC
    server on 127.0.0.1 that saves what it receives."""
    import pathlib
    import subprocess

    from rerun.experimental import RrdReader

    import rerun_cli

    viewer_port = th.free_port()
    saved = tmp_path / "viewer.rrd"
    # The binary itself (the `rerun` script would run it as a child we could not stop by PID);
    # it ends on SIGINT.
    rerun_exe = pathlib.Path(rerun_cli.__file__).parent / "rerun"
    # SIGINT back to its default in the child: a shell running us in the background ignores it.
    viewer = subprocess.Popen([str(rerun_exe), "--bind", "127.0.0.1", "--port", str(viewer_port), "--save", str(saved)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert th.wait_for_port(viewer_port), "the rerun server did not listen"
        rec, zenoh_port = th.start_listening(lambda port: [
            "record", "ipm/**", "--rerun-connect", f"rerun+http://127.0.0.1:{viewer_port}/proxy",
            "--listen", f"tcp/127.0.0.1:{port}"])
        try:
            th.run_ipm(["study", *GRID, "--out", tmp_path / "study", "--run", "live",
                        "--publish", "--connect", f"tcp/127.0.0.1:{zenoh_port}", "--wait-subscriber", "10"])
            time.sleep(1.0)
        finally:
            code, stdout, stderr = th.stop(rec, signal.SIGTERM)
        assert code == 0, stderr
        time.sleep(1.0)
    finally:
        th.stop(viewer, signal.SIGINT)
    df = RrdReader(str(saved)).stream().collect().reader(index="sim_time", contents="/plots/**").to_pandas()
    for row in runs_csv(tmp_path / "study"):
        col = f"/plots/live/{unit_of(row)}/com:Scalars:scalars"
        assert int(df[col].notna().sum()) == round(float(row["time_s"]) / DT) + 1, col
    # The viewer got the layout too: a tab per unit.
    _, tabs = rrd_layout(saved)
    assert tabs == sorted(unit_of(row) for row in runs_csv(tmp_path / "study"))
