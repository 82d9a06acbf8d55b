"""The shipped co-simulation example (examples/cosim/walking_lippfm.txt: WalkingEngine.fmu on two
LIPPFM.fmu plants) run two ways: by ``ipm cosim`` (the Rust master) and by a small master written
here on fmpy's low-level ``FMU2Slave`` with the same step order (at each communication point read
every connected output, set every connected input, record, then doStep every instance in file
order). Both load the same FMUs, so the CSVs must agree bit for bit (tolerance 0); and the robot
walks forward without falling."""

import csv
import math
import os
import pathlib
import subprocess

from fmu_support import REPO, instantiate, slave
from telemetry_helpers import ipm_binary

EXAMPLE = REPO / "examples" / "cosim" / "walking_lippfm.txt"


def parse(text):
    """The connection-file statements (format of src/cosim/connections.rs)."""
    spec = {"fmus": [], "sets": [], "connect": [], "record": [], "start": 0.0}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        word, _, rest = line.partition(" ")
        rest = rest.strip()
        if word == "fmu":
            name, path = rest.split(None, 1)
            spec["fmus"].append((name, path.strip()))
        elif word == "set":
            lhs, value = (x.strip() for x in rest.split("=", 1))
            spec["sets"].append((*lhs.split(".", 1), value))
        elif word == "connect":
            a, b = (x.strip() for x in rest.split("->"))
            spec["connect"].append((*a.split(".", 1), *b.split(".", 1)))
        elif word == "record":
            spec["record"].append(tuple(rest.split(".", 1)))
        elif word in ("step", "start", "stop"):
            spec[word] = float(rest)
        else:
            raise ValueError(f"unknown statement {word}")
    return spec


def system_file(fmu_dir, tmp_path):
    """The example with its FMU paths pointing at the FMUs of this test session."""
    text = EXAMPLE.read_text().replace("../../out/fmu", str(fmu_dir))
    path = tmp_path / "walking_lippfm.txt"
    path.write_text(text)
    return path, parse(text)


def run_ipm_cosim(system, out):
    # The binary `cargo test --workspace --release` built (`cargo run` builds it when missing).
    exe = ipm_binary()
    if exe.exists():
        cmd = [str(exe)]
    else:
        cmd = [os.environ.get("CARGO", "cargo"), "run", "--release", "-q", "--"]
    subprocess.run([*cmd, "cosim", str(system), "--out", str(out)], cwd=REPO, check=True)
    with open(out) as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


class Var:
    def __init__(self, v):
        self.vr, self.type, self.causality = v.valueReference, v.type, v.causality


def get(s, var):
    if var.type == "Real":
        return s.getReal([var.vr])[0]
    if var.type == "Integer":
        return float(s.getInteger([var.vr])[0])
    if var.type == "Boolean":
        return 1.0 if s.getBoolean([var.vr])[0] else 0.0
    raise TypeError(var.type)


def set_value(s, var, value):
    if var.type == "Real":
        s.setReal([var.vr], [value])
    elif var.type == "Integer":
        s.setInteger([var.vr], [int(value)])
    elif var.type == "Boolean":
        s.setBoolean([var.vr], [value != 0.0])


def set_text(s, var, text):
    if var.type == "Real":
        s.setReal([var.vr], [float(text)])
    elif var.type == "Integer":
        s.setInteger([var.vr], [int(text)])
    elif var.type == "Boolean":
        s.setBoolean([var.vr], [text in ("true", "1")])
    else:
        s.setString([var.vr], [text.strip('"')])


def run_fmpy_master(spec, extracted, descriptions):
    names = [n for n, _ in spec["fmus"]]
    models = {n: pathlib.Path(p).stem for n, p in spec["fmus"]}
    slaves, tables = {}, {}
    for n in names:
        md = descriptions[models[n]]
        slaves[n] = instantiate(slave(extracted[models[n]], md, n))
        tables[n] = {v.name: Var(v) for v in md.modelVariables}
    for inst, var, text in spec["sets"]:
        set_text(slaves[inst], tables[inst][var], text)
    for n in names:
        slaves[n].setupExperiment(startTime=spec["start"], stopTime=spec["stop"])
        slaves[n].enterInitializationMode()
        slaves[n].exitInitializationMode()
    links = [(a, tables[a][x], b, tables[b][y]) for a, x, b, y in spec["connect"]]
    return step_and_record(spec, names, slaves, tables, links)


def step_and_record(spec, names, slaves, tables, links):
    """Steps initialised slaves as `ipm cosim` does (read every connected output, set the inputs,
    record the row, then doStep every instance in file order), frees them, and returns the CSV
    header and rows."""
    record = [(i, tables[i][v]) for i, v in spec["record"]]
    n_steps = round((spec["stop"] - spec["start"]) / spec["step"])
    rows, k, t = [], 0, spec["start"]
    while True:
        values = [get(slaves[a], x) for a, x, _, _ in links]
        for (_, _, b, y), value in zip(links, values):
            set_value(slaves[b], y, value)
        rows.append([t] + [get(slaves[i], v) for i, v in record])
        if k == n_steps:
            break
        for n in names:
            slaves[n].doStep(currentCommunicationPoint=t, communicationStepSize=spec["step"])
        k += 1
        t = spec["start"] + k * spec["step"]
    for n in names:
        slaves[n].terminate()
        slaves[n].freeInstance()
    header = ["time"] + [f"{i}.{v}" for i, v in spec["record"]]
    return header, rows


def test_fmpy_master_reproduces_ipm_cosim_bit_for_bit(fmu_dir, extracted, descriptions, tmp_path):
    system, spec = system_file(fmu_dir, tmp_path)
    header, rust = run_ipm_cosim(system, tmp_path / "ipm.csv")
    py_header, py = run_fmpy_master(spec, extracted, descriptions)
    assert header == py_header
    assert len(rust) == len(py) == 4001
    for a, b in zip(rust, py):
        assert [x.hex() for x in a] == [x.hex() for x in b], f"t = {a[0]}"
    col = {name: i for i, name in enumerate(header)}
    last = rust[-1]
    assert last[col["engine.steps.done"]] >= 6
    assert last[col["engine.com.x"]] > 0.25
    assert all(r[col["engine.fallen"]] == 0.0 for r in rust)
    assert all(math.isfinite(x) for r in rust for x in r)
