"""FMUs streaming their outputs over Zenoh while `ipm record` records them (the `telemetry.*`
parameters): fmpy's results and the MCAP agree sample for sample and bit for bit; two
instances of two models stream from one fmpy process, which then frees them, unloads the
libraries and exits cleanly; telemetry is off by default and refuses bad settings by name.

Everything stays on 127.0.0.1; the recorder is stopped by PID. Skipped when the ipm binary
lacks `ipm record` (see telemetry_helpers.telemetry_skip_reason).
"""

import json
import re
import os
import subprocess
import sys
import textwrap

import pytest

from fmu_support import ERROR, instantiate, slave, start as start_slave, status_of, vr
from telemetry_helpers import free_port, mcap_samples, start, stop, telemetry_skip_reason, wait_for_port

SKIP = telemetry_skip_reason()
needs_ipm = pytest.mark.skipif(SKIP is not None, reason=SKIP or "")


def record(tmp_path, port, samples=None, key="ipm/**"):
    """Starts `ipm record` listening on 127.0.0.1:port into tmp_path/run.mcap."""
    mcap = tmp_path / "run.mcap"
    args = ["record", key, "--mcap", mcap, "--listen", f"tcp/127.0.0.1:{port}"]
    if samples is not None:
        args += ["--samples", samples]
    proc = start(args)
    assert wait_for_port(port), "the recorder does not listen"
    return proc, mcap


def finish(proc, timeout=30.0):
    """Lets a recorder with --samples end by itself (bounded), else stops it with SIGTERM."""
    try:
        out, err = proc.communicate(timeout=timeout)
        return proc.returncode, out, err
    except subprocess.TimeoutExpired:
        return stop(proc)


def expected_times(times):
    """The FMU stamps a sample with t + h, h = next - t as fmpy computes it (the same double
    as fmpy's next point, or one ULP off)."""
    out = [times[0]]
    for prev, cur in zip(times[:-1], times[1:]):
        out.append(prev + (cur - prev))
    return out


@needs_ipm
def test_mcap_holds_one_sample_per_step_equal_to_fmpys_results(extracted, descriptions, tmp_path):
    from fmpy import simulate_fmu

    md = descriptions["LIPPFM"]
    real_outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    port = free_port()
    n = 1000
    proc, mcap = record(tmp_path, port, samples=n + 1)
    try:
        result = simulate_fmu(
            extracted["LIPPFM"],
            stop_time=2.0,
            output_interval=0.002,
            output=real_outputs,
            start_values={
                "telemetry.enabled": True,
                "telemetry.endpoint": f"tcp/127.0.0.1:{port}",
                "telemetry.run": "fmpy1",
                "telemetry.unit": "plant",
            },
        )
    finally:
        code, out, err = finish(proc)
    assert code == 0, err
    assert len(result) == n + 1
    samples = mcap_samples(mcap)
    assert list(samples) == [("fmpy1", "plant")], samples.keys()
    got = samples[("fmpy1", "plant")]
    assert len(got) == n + 1
    times = expected_times([float(t) for t in result["time"]])
    for k, s in enumerate(got):
        assert s["time"] == times[k], k
        for name in real_outputs:
            assert s[name] == float(result[name][k]), (k, name)


def test_telemetry_is_off_by_default_and_results_are_unchanged(extracted, descriptions):
    from fmpy import simulate_fmu

    md = descriptions["LIPM"]
    v = {x.name: x for x in md.modelVariables}
    assert v["telemetry.enabled"].type == "Boolean" and v["telemetry.enabled"].start in ("false", False)
    assert v["telemetry.endpoint"].start == "tcp/127.0.0.1:7447"
    for name in ("telemetry.enabled", "telemetry.endpoint", "telemetry.run", "telemetry.unit", "telemetry.wait"):
        assert v[name].causality == "parameter" and v[name].variability == "fixed", name
    # Switched on with nobody listening (wait 0): the same numbers as off, and no failure.
    off = simulate_fmu(extracted["LIPM"], stop_time=0.5, output_interval=0.01)
    on = simulate_fmu(
        extracted["LIPM"],
        stop_time=0.5,
        output_interval=0.01,
        start_values={"telemetry.enabled": True, "telemetry.endpoint": f"tcp/127.0.0.1:{free_port()}", "telemetry.wait": 0.0},
    )
    assert off.tobytes() == on.tobytes()


def test_bad_settings_are_refused_by_name(extracted, descriptions):
    from fmu_support import RECORDER
    from fmpy.fmi2 import fmi2String, fmi2ValueReference

    md = descriptions["WalkingEngine"]
    s = instantiate(slave(extracted["WalkingEngine"], md, "bad"))
    try:
        for name, value in [("telemetry.endpoint", "udp/127.0.0.1:7447"), ("telemetry.endpoint", "nonsense"), ("telemetry.run", "a/b"), ("telemetry.unit", "x y")]:
            RECORDER.clear()
            st = status_of(s.fmi2SetString, s.component, (fmi2ValueReference * 1)(vr(md, name)), 1, (fmi2String * 1)(value.encode()))
            assert st == ERROR, (name, value)
            assert any(name in t and value in t for t in RECORDER.texts(ERROR)), RECORDER.messages
            s.reset()
        s.setString([vr(md, "telemetry.run")], ["r1"])
        start_slave(s, stop=1.0)  # getters are accepted from initialisation mode on
        assert s.getString([vr(md, "telemetry.run"), vr(md, "telemetry.unit")]) == [b"r1", b""]
        assert status_of(s.fmi2SetString, s.component, (fmi2ValueReference * 1)(vr(md, "telemetry.run")), 1, (fmi2String * 1)(b"r2")) == ERROR
        s.reset()
        start_slave(s, stop=1.0)
        assert s.getString([vr(md, "telemetry.run")]) == [b"fmu"]
    finally:
        s.fmi2FreeInstance(s.component)


TWO_INSTANCES = textwrap.dedent(
    """
    import json, sys
    sys.path.insert(0, sys.argv[1])
    from fmu_support import RECORDER, instantiate, slave, vr
    from fmpy import read_model_description

    port, folders = sys.argv[2], json.loads(sys.argv[3])
    slaves = []
    for model, folder in folders.items():
        md = read_model_description(folder)
        s = instantiate(slave(folder, md, "inst_" + model), logging_on=True)
        s.setBoolean([vr(md, "telemetry.enabled")], [True])
        s.setString([vr(md, "telemetry.endpoint"), vr(md, "telemetry.run")], ["tcp/127.0.0.1:" + port, "two"])
        s.setupExperiment(startTime=0.0, stopTime=1.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
    for n in range(200):
        for s in slaves:
            s.doStep(n * 0.005, 0.005)
    for s in slaves:
        s.terminate()
        s.freeInstance()
        s.freeLibrary()  # dlclose: the library is NODELETE, Zenoh's threads stay valid
    print(json.dumps([t for _, _, t in RECORDER.messages if t and t.startswith("fmi2Terminate: telemetry")]))
    """
)


@needs_ipm
def test_two_instances_stream_from_one_process_that_exits_cleanly(extracted, tmp_path):
    port = free_port()
    proc, mcap = record(tmp_path, port, samples=2 * 201)
    script = tmp_path / "two.py"
    script.write_text(TWO_INSTANCES)
    folders = {m: str(extracted[m]) for m in ("LIPM", "ELIPPFM")}
    try:
        r = subprocess.run(
            [sys.executable, str(script), os.path.dirname(__file__), str(port), json.dumps(folders)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        code, _, err = finish(proc)
    assert r.returncode == 0, r.stderr
    lines = json.loads(r.stdout.strip().splitlines()[-1])
    # A recorder still running when an instance ends confirms its samples; this one stops at the
    # last sample (--samples), so the second may end unconfirmed: both reports are right.
    assert len(lines) == 2, lines
    for m in folders:
        pattern = rf"fmi2Terminate: telemetry ipm/two/inst_{m}: 201 samples, 201 sent, 0 dropped(; all confirmed by a recorder)?"
        assert any(re.fullmatch(pattern, line) for line in lines), (m, lines)
    assert code == 0, err
    samples = mcap_samples(mcap)
    assert sorted(samples) == [("two", "inst_ELIPPFM"), ("two", "inst_LIPM")]
    for key, rows in samples.items():
        assert len(rows) == 201, key
        assert [s["time"] for s in rows[:3]] == [0.0, 0.005, 0.01], key


@needs_ipm
def test_cosim_publish_streams_every_instance_live_equal_to_the_csv(fmu_dir, tmp_path):
    """`ipm cosim --publish` sets each FMU's telemetry parameters: the three instances of the
    walking example stream while the master runs, one sample per communication point, equal
    to the master's CSV."""
    import csv

    from test_cosim_fmpy import system_file
    from telemetry_helpers import run_ipm

    system, _spec = system_file(fmu_dir, tmp_path)
    port = free_port()
    rec, mcap = record(tmp_path, port)
    try:
        out = tmp_path / "cosim.csv"
        run_ipm(["cosim", system, "--out", out, "--publish", "--publish-to", f"tcp/127.0.0.1:{port}", "--run", "cos"])
    finally:
        code, _out, err = stop(rec)
    assert code == 0, err
    with open(out) as f:
        rows = list(csv.DictReader(f))
    samples = mcap_samples(mcap)
    assert set(samples) == {("cos", "engine"), ("cos", "plant_x"), ("cos", "plant_y")}
    for unit in ("engine", "plant_x", "plant_y"):
        got = samples[("cos", unit)]
        assert len(got) == len(rows), unit
        for row, sample in zip(rows, got):
            assert sample["time"] == pytest.approx(float(row["time"]), abs=1e-12)
    # An FMU streams its outputs at the end of each step; the master's CSV row of a point is
    # read after it has set that point's inputs, which moves outputs that feed through (the
    # engine's estimate, a plant's applied CoP). The plants' COM is state: it must agree.
    for unit in ("plant_x", "plant_y"):
        streamed = [s["com.x"] for s in samples[("cos", unit)]]
        assert streamed == [float(r[f"{unit}.com.x"]) for r in rows], unit
