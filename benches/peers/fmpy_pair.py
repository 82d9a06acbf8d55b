"""fmi2DoStep of LIPM.fmu and of the hand-written C LIPM FMU through fmpy (a Python master), in
one process, alternated, medians: what a Python user pays per step with either FMU.

    python fmpy_pair.py OURS_DIR C_DIR [REPS]      (extracted FMUs; one JSON line per h)
"""

import json
import statistics
import sys
import time

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

VR_XD0 = 29  # init.xd0 in both FMUs


def slave(folder, name):
    md = read_model_description(folder)
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    return s


def batch(s, h, steps):
    """`steps` steps of h from rest (fmi2Reset keeps the instance): seconds per step."""
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([VR_XD0], [0.0])
    s.exitInitializationMode()
    step = s.fmi2DoStep  # the bound ctypes function: fmpy's lowest-level call, status checked
    c = s.component
    t0 = time.perf_counter()
    for n in range(steps):
        step(c, n * h, h, 1)
    return (time.perf_counter() - t0) / steps


def main():
    ours, peer = slave(sys.argv[1], "ours"), slave(sys.argv[2], "c")
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 15
    for h, steps in [(1e-3, 3000), (1e-2, 300)]:
        times = {"ours": [], "c": []}
        pair = [("ours", ours), ("c", peer)]
        for r in range(reps + 1):
            for name, s in (pair if r % 2 == 0 else pair[::-1]):
                t = batch(s, h, steps)
                if r:  # the first round warms up
                    times[name].append(t)
        mo, mc = statistics.median(times["ours"]), statistics.median(times["c"])
        print(json.dumps({"h": h, "steps": steps, "reps": reps, "ours_ns": mo * 1e9,
                          "c_ns": mc * 1e9, "ratio": mo / mc}), flush=True)
    for s in (ours, peer):
        s.terminate()
        s.freeInstance()


if __name__ == "__main__":
    main()
