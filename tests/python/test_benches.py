"""Smoke run of the peer benchmarks (``benches/run.sh --quick``, seconds): the checks that must hold
before BENCHMARKS.md may compare any time. The hand-written C LIPM FMU gives LIPM.fmu's
trajectories (1e-12), and every study peer (C, numpy RK4, scipy RK45, Octave ode45) recovers
exactly the grid points ``ipm study`` recovers. The timings themselves are not checked here:
benchmarks are not part of the timed test suite.
"""

import json
import os
import shutil
import subprocess
import sys

import pytest

from fmu_support import REPO
import telemetry_helpers as th
from telemetry_helpers import ipm_binary

MAPS = ["lipm ankle", "lippfm ankle+hip"]
ALWAYS = ["C (gcc -O2)", "numpy, vectorised RK4", "scipy solve_ivp RK45"]
OCTAVE = "GNU Octave ode45"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed: the C peers cannot be built")
    out = tmp_path_factory.mktemp("benches")
    env = dict(os.environ, PYTHON=sys.executable, IPM_BIN=str(ipm_binary()))
    p = subprocess.run(
        [str(REPO / "benches" / "run.sh"), "--quick", "--json", str(out / "results.json"),
         "--out", str(out / "BENCHMARKS.md")],
        capture_output=True, text=True, env=env, timeout=600,
    )
    results = out / "results.json"
    assert results.exists(), f"benches/run.sh --quick wrote no results ({p.returncode}):\n{p.stderr[-4000:]}"
    res = json.loads(results.read_text())
    res["returncode"], res["stderr"] = p.returncode, p.stderr
    res["report"] = (out / "BENCHMARKS.md").read_text()
    return res


def test_c_fmu_gives_our_trajectories(quick):
    fmu = quick["fmu"]
    assert fmu["check"], quick["stderr"][-3000:]
    for case in fmu["check"]:
        assert case["pass"], case
        assert case["max_abs_diff"] <= 1e-12, case
    assert fmu["check_pass"]
    # The timing and counting ran, on both FMUs, for every scenario it covers.
    assert {t["scenario"] for t in fmu["time"]} >= {"rest-1ms", "rest-10ms", "push-1ms", "push-10ms", "getreal"}
    assert all(t["ours_ns"] > 0 and t["c_ns"] > 0 for t in fmu["time"])


@pytest.mark.parametrize("peer", ALWAYS)
def test_study_peer_recovers_what_ours_does(quick, peer):
    study = quick["study"]
    ours = study["ours"]["1"]
    maps = study["peers"][peer]
    for name in MAPS:
        assert maps[name]["runs"] == ours[name]["runs"] == 231, (peer, name)
        assert maps[name]["recovered"] == ours[name]["recovered"], (peer, name)
        assert maps[name]["outcomes"] == ours[name]["outcomes"], (peer, name)
    assert study["match"][peer]
    # One or two threads, our maps are the same.
    assert all(study["ours"]["2"][n]["outcomes"] == ours[n]["outcomes"] for n in MAPS)


def test_octave_peer_recovers_what_ours_does(quick):
    if not shutil.which("octave-cli"):
        pytest.skip("GNU Octave is not installed (apt-get install -y octave): the ode45 peer is not run")
    study = quick["study"]
    assert study["octave"] and OCTAVE in study["peers"], quick["stderr"][-3000:]
    maps = study["peers"][OCTAVE]
    # --quick runs Octave on the points our study decides within 0.3 s only; compare there.
    assert all(maps[n]["runs"] > 0 for n in MAPS)
    assert study["match"][OCTAVE], {n: maps[n]["outcomes"] for n in MAPS}


def test_quick_run_succeeds_and_reports(quick):
    assert quick["returncode"] == 0, quick["stderr"][-3000:]
    report = quick["report"]
    assert "ours / C" in report and "every point as ours" in report
    assert "**NO**" not in report


# A small LIPM and ELIPPFM grid recorded to MCAP, what benches/mcap_size.py is smoke-run on. The
# ELIPPFM's 15 signals make 16 fields, so field 16 has a two-byte protobuf tag.
SIZE_GRID = ["study", "--models", "lipm,elippfm", "--strategies", "ankle", "--x0-min", "0", "--x0-max", "0",
             "--x0-step", "0.02", "--xdot0-min", "0.1", "--xdot0-max", "0.5", "--xdot0-step", "0.4",
             "--quiet", "--record-runs", "grid", "--run", "size"]


def test_mcap_size_splits_every_state_sample_of_a_recording(tmp_path):
    """benches/mcap_size.py (BENCHMARKS.md's recording sizes) counts every state sample, its raw
    doubles and its records as the MCAP reader sees them, and rewrites each signal as a float."""
    from mcap.reader import make_reader

    mcap = tmp_path / "s.mcap"
    th.run_ipm([*SIZE_GRID, "--out", tmp_path / "study", "--mcap", mcap])
    out = tmp_path / "size.json"
    p = subprocess.run([sys.executable, str(REPO / "benches" / "mcap_size.py"), str(mcap), "--levels=-3,1",
                        "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    r = json.loads(out.read_text())
    # What the reader sees: each state message, its channel's signals, its bytes.
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        state = [(len(json.loads(c.metadata["signals"])), len(m.data))
                 for _, c, m in reader.iter_messages() if th.is_state_topic(c.topic)]
    n = len(state)
    assert n > 0 and r["samples"] == n
    assert {k for k, _ in state} == {11, 15}, "LIPM and ELIPPFM units"
    assert r["raw_doubles"] * n == sum(8 * (1 + k) for k, _ in state)
    # Each record: a 31-byte header and the message; as floats, 4 bytes less per signal.
    assert round(r["uncompressed"]["state"] * n) == sum(31 + size for _, size in state)
    assert round(r["state_float32_uncompressed"] * n) == sum(31 + size - 4 * k for k, size in state)
    # One 16-byte entry per message, and a 15-byte header per index record.
    ids = {c.id for c in summary.channels.values() if th.is_state_topic(c.topic)}
    records = sum(len(ids & ci.message_index_offsets.keys()) for ci in summary.chunk_indexes)
    assert round(r["indexes"]["state"] * n) == 16 * n + 15 * records
    assert set(r["levels"]) == {"-3", "1"} and all(v["state"] > 0 for v in r["levels"].values())
    assert "the whole file" in p.stdout and "columns of the state values" in p.stdout


def test_mcap_size_names_a_missing_file(tmp_path):
    missing = tmp_path / "none.mcap"
    p = subprocess.run([sys.executable, str(REPO / "benches" / "mcap_size.py"), str(missing)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode != 0 and str(missing) in p.stderr


def _flat_message(name, floats, n):
    """A protobuf message class `name`: field 1 `time` (double), fields 2..n doubles or floats."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fdp = descriptor_pb2.FileDescriptorProto(name=f"{name}.proto", package="t", syntax="proto3")
    m = fdp.message_type.add(name=name)
    for i in range(1, n + 1):
        t = "TYPE_FLOAT" if floats and i > 1 else "TYPE_DOUBLE"
        m.field.add(name=f"f{i}", number=i, type=getattr(descriptor_pb2.FieldDescriptorProto, t),
                    label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"t.{name}"))


def test_mcap_size_writes_each_signal_as_a_float_also_past_field_15():
    """Fields from 16 on have two-byte tags: the float32 estimate must rewrite them too."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("mcap_size", REPO / "benches" / "mcap_size.py")
    size = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(size)
    n = 20
    wide, narrow = _flat_message("Wide", False, n), _flat_message("Narrow", True, n)
    values = {f"f{i}": 0.1 * i + 3e5 * (i % 3) for i in range(1, n + 1)}
    out = narrow.FromString(size.as_float32(wide(**values).SerializeToString()))
    assert out.f1 == values["f1"], "the time stays a double"
    for i in range(2, n + 1):
        assert out.ListFields()[i - 1][0].number == i
        assert getattr(out, f"f{i}") == pytest.approx(values[f"f{i}"], rel=1e-7), i
