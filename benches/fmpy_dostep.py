#!/usr/bin/env python3
"""fmi2DoStep cost through fmpy (h = 1 ms, one internal RK4 step), per model.

Measures, on one extracted copy of each FMU:
  - ctypes_floor: fmi2GetTypesPlatform through fmpy's bound function (the Python-to-C call cost);
  - lowlevel:     FMU2Slave.fmi2DoStep(component, t, h, 1) (ctypes call + status check);
  - doStep:       FMU2Slave.doStep(t, h) (fmpy's convenience wrapper);
and prints microseconds per call. Compare with the native numbers of
``cargo bench --workspace --bench dostep`` (core, fmi_inprocess, fmi_dlopen); pass the core cost
with --core-ns to get the FMI/fmpy overhead in percent.

Usage: python benches/fmpy_dostep.py [--steps N] [--core-ns NS] [--models LIPM,ELIPPFM]
FMUs: IPM_FMU_DIR, else packaged with `cargo run --release -- fmu` into a temporary folder.
"""

import argparse
import os
import pathlib
import subprocess
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
# Steps of one recovery window (4 s): the run restarts from its initial FMU state after each, so
# the state never decays into subnormal numbers (slow arithmetic unrelated to real runs).
WINDOW = 4000
MODELS = ["IP", "LIPM", "TMIPM", "MMIPM", "LIPPFM", "ELIPPFM"]


def fmu_dir():
    given = os.environ.get("IPM_FMU_DIR")
    if given:
        return pathlib.Path(given)
    out = pathlib.Path(tempfile.mkdtemp(prefix="ipm-fmpy-bench-"))
    cargo = os.environ.get("CARGO", "cargo")
    subprocess.run([cargo, "run", "--release", "--", "fmu", "--out", str(out)], cwd=REPO, check=True)
    return out


def per_call_us(fn, n):
    fn(0)  # warm up
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(n):
            fn(k)
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--core-ns", type=float, default=None, help="core Simulator::advance(1 ms) cost in ns, for the overhead column")
    ap.add_argument("--models", default=",".join(MODELS))
    args = ap.parse_args()

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    folder = fmu_dir()
    h = 0.001
    print(f"{'model':8} {'ctypes_floor':>13} {'lowlevel':>10} {'doStep':>10}   (us per call, best of 3 x {args.steps})")
    for model in args.models.split(","):
        unzip = extract(str(folder / f"{model}.fmu"))
        md = read_model_description(unzip)
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=model, instanceName="bench")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        comp = s.component
        initial = s.getFMUstate()
        state = {"n": 0}

        def restart_window():
            if state["n"] == WINDOW:
                s.setFMUstate(initial)
                state["n"] = 0

        def low(_):
            restart_window()
            s.fmi2DoStep(comp, state["n"] * h, h, 1)
            state["n"] += 1

        def high(_):
            restart_window()
            s.doStep(state["n"] * h, h)
            state["n"] += 1

        floor = per_call_us(lambda _: s.fmi2GetTypesPlatform(), args.steps)
        lowlevel = per_call_us(low, args.steps)
        wrapped = per_call_us(high, args.steps)
        line = f"{model:8} {floor:13.3f} {lowlevel:10.3f} {wrapped:10.3f}"
        if args.core_ns:
            core_us = args.core_ns / 1000.0
            line += f"   overhead vs core: lowlevel {100 * (lowlevel - core_us) / core_us:.0f} %, doStep {100 * (wrapped - core_us) / core_us:.0f} %"
        print(line)
        s.freeFMUstate(initial)
        s.terminate()
        s.fmi2FreeInstance(comp)


if __name__ == "__main__":
    main()
