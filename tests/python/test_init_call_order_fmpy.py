"""Call order in Initialization Mode, as connecting masters use it (issue 10, section 1).

A master that connects FMUs reads outputs and writes inputs during Initialization Mode, several
rounds, before fmi2ExitInitializationMode (that is how masters solve initial algebraic loops).
FMI 2.0 (section 4.2.4) lets results depend on the values set, never on the order of calls.

- The shipped walking system (examples/cosim/walking_lippfm.txt: WalkingEngine.fmu on two
  LIPPFM.fmu plants), run by an fmpy master that exchanges every connection by get-then-set
  during Initialization Mode and then steps in the order of ``ipm cosim``, walks, and gives
  bit for bit the CSV of ``ipm cosim`` run with the same initial values. ``ipm cosim`` sets
  inputs only after initialisation; the exchange sets them before, and one of them,
  plant_y.input.anchor (the engine's first support foot, 5 cm aside), places that plant's COM
  by its documented meaning (init.x0 is in the stance-ankle frame): so the reference is
  ``ipm cosim`` on the system file with those values as ``set`` lines.
- WalkingEngine.fmu alone, read with fmi2GetReal/fmi2GetBoolean/fmi2GetInteger before an input
  is set in Initialization Mode, walks exactly as without the early reads.
"""

import math
import pathlib

from fmu_support import ENGINE, instantiate, slave
from test_cosim_fmpy import (
    Var,
    get,
    run_ipm_cosim,
    set_text,
    set_value,
    step_and_record,
    system_file,
)

ROUNDS = 3


def run_connecting_master(spec, extracted, descriptions, rounds=ROUNDS):
    """Like test_cosim_fmpy.run_fmpy_master, plus `rounds` get-then-set exchanges of every
    connection during Initialization Mode, before any instance leaves it. Returns the header,
    the rows and the last value each input got in Initialization Mode."""
    names = [n for n, _ in spec["fmus"]]
    models = {n: pathlib.Path(p).stem for n, p in spec["fmus"]}
    slaves, tables = {}, {}
    for n in names:
        md = descriptions[models[n]]
        slaves[n] = instantiate(slave(extracted[models[n]], md, n))
        tables[n] = {v.name: Var(v) for v in md.modelVariables}
    for inst, var, text in spec["sets"]:
        set_text(slaves[inst], tables[inst][var], text)
    links = [(a, tables[a][x], b, tables[b][y]) for a, x, b, y in spec["connect"]]
    for n in names:
        slaves[n].setupExperiment(startTime=spec["start"], stopTime=spec["stop"])
        slaves[n].enterInitializationMode()
    initial = {}
    for _ in range(rounds):
        # Gauss-Seidel: each connection read and written at once, so later reads see the
        # inputs just written (direct feedthrough in Initialization Mode).
        for (a, x, b, y), (_, _, b_name, y_name) in zip(links, spec["connect"]):
            value = get(slaves[a], x)
            set_value(slaves[b], y, value)
            initial[(b_name, y_name)] = value
    for n in names:
        slaves[n].exitInitializationMode()
    header, rows = step_and_record(spec, names, slaves, tables, links)
    return header, rows, initial


def test_connecting_master_walks_exactly_as_ipm_cosim(fmu_dir, extracted, descriptions, tmp_path):
    system, spec = system_file(fmu_dir, tmp_path)
    py_header, py, initial = run_connecting_master(spec, extracted, descriptions)
    assert len(initial) == len(spec["connect"])
    # The same system, the initial values the exchange ended on set before initialisation
    # (repr: the shortest text that reads back as the same double).
    lines = [f"set {inst}.{var} = {value!r}" for (inst, var), value in initial.items()]
    same_start = tmp_path / "walking_lippfm_same_start.txt"
    same_start.write_text(system.read_text() + "\n" + "\n".join(lines) + "\n")
    header, rust = run_ipm_cosim(same_start, tmp_path / "ipm.csv")
    assert header == py_header
    assert len(rust) == len(py) == 4001
    differing = [a[0] for a, b in zip(rust, py) if [x.hex() for x in a] != [x.hex() for x in b]]
    assert not differing, f"{len(differing)} rows differ, first at t = {differing[0]}"
    col = {name: i for i, name in enumerate(header)}
    # It walks (an engine that lost its start edge stays Idle: state 0, no steps) ...
    assert py[1][col["engine.state.code"]] == 1.0
    last = py[-1]
    assert last[col["engine.steps.done"]] >= 6
    assert last[col["engine.com.x"]] > 0.25
    assert all(r[col["engine.fallen"]] == 0.0 for r in py)
    assert all(math.isfinite(x) for r in py for x in r)
    # ... step for step as the shipped system under `ipm cosim` (which exchanges nothing in
    # Initialization Mode): the same walking states and step counts at every instant (the
    # strategy differs at first: the COM starts 5 cm aside and the hip helps).
    _, plain = run_ipm_cosim(system, tmp_path / "ipm_plain.csv")
    for name in ("engine.state.code", "engine.steps.done", "engine.fallen"):
        c = col[name]
        assert [r[c] for r in py] == [r[c] for r in plain], name


def engine_run(extracted, descriptions, early_reads, stop=4.0, h=0.001):
    """WalkingEngine.fmu alone (internal plant): command.vx set in Initialization Mode, after
    reading every Real, Boolean and Integer output first when `early_reads`; then stepped to
    `stop`. Returns (state.code and steps.done after the first step and at the end, every
    output after each step)."""
    md = descriptions[ENGINE]
    s = instantiate(slave(extracted[ENGINE], md, "engine"))
    by_name = {v.name: v for v in md.modelVariables}
    outs = {t: [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == t]
            for t in ("Real", "Integer", "Boolean")}
    code, done = by_name["state.code"].valueReference, by_name["steps.done"].valueReference
    s.setupExperiment(startTime=0.0, stopTime=stop)
    s.enterInitializationMode()
    if early_reads:
        s.getReal(outs["Real"])
        s.getBoolean(outs["Boolean"])
        s.getInteger(outs["Integer"])
    s.setReal([by_name["command.vx"].valueReference], [0.1])
    s.exitInitializationMode()
    first = None
    rows = []
    n = round(stop / h)
    for k in range(n):
        s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        if first is None:
            first = list(s.getInteger([code, done]))
        rows.append(
            [x.hex() for x in s.getReal(outs["Real"])]
            + list(s.getInteger(outs["Integer"]))
            + list(s.getBoolean(outs["Boolean"]))
        )
    final = s.getInteger([code, done])
    s.terminate()
    s.freeInstance()
    return first, list(final), rows


def test_engine_walks_after_early_reads_in_initialization_mode(extracted, descriptions):
    plain_first, plain_final, plain = engine_run(extracted, descriptions, early_reads=False)
    read_first, read_final, read = engine_run(extracted, descriptions, early_reads=True)
    # state.code 1 (Initialize: the start edge was seen) after the first step, and steps done
    # by t = 4 s, as without the early reads.
    assert read_first[0] == 1, f"state.code after the first step = {read_first[0]} (0 = Idle: the start edge was lost)"
    assert read_final[1] >= 6, f"steps.done at t = 4 s = {read_final[1]}"
    assert (read_first, read_final) == (plain_first, plain_final)
    differing = [k for k, (a, b) in enumerate(zip(plain, read)) if a != b]
    assert not differing, f"{len(differing)} steps differ from the run without early reads, first {differing[0]}"
