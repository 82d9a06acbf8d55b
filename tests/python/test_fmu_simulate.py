"""fmpy's own simulation loop (``simulate_fmu``) on the FMUs: the LIPM with the ankle strategy
recovers exactly where capture-point theory says it can, every model's default experiment shows a
recovery, and ``stop_on_fall`` ends a run at the fall through fmi2Discard/fmi2Terminated.

Each FMU is extracted once (see conftest) and the folder is passed to fmpy, so nothing is
re-extracted per run."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_support import MODELS

OMEGA = math.sqrt(9.81 / 0.45)  # LIPM natural frequency with the default robot.zc
FOOT = (-0.05, 0.05)  # CoP range: ankle mid-foot, 10 cm foot
EDGE_MARGIN = 0.005  # points this close to the band edge are left out (discretisation)


def run(extracted, descriptions, model, stop=5.0, interval=0.01, **start_values):
    return simulate_fmu(
        extracted[model],
        model_description=descriptions[model],
        validate=False,
        start_values=start_values,
        stop_time=stop,
        output_interval=interval,
        output=["recovered", "fallen", "cp", "com.x"],
    )


def grid():
    for x0 in np.linspace(-0.04, 0.04, 5):
        for xd0 in np.linspace(-0.4, 0.4, 9):
            xi = x0 + xd0 / OMEGA
            if min(abs(xi - FOOT[0]), abs(xi - FOOT[1])) >= EDGE_MARGIN:
                yield round(float(x0), 6), round(float(xd0), 6), FOOT[0] <= xi <= FOOT[1]


def test_lipm_ankle_recovers_exactly_inside_the_capture_band(extracted, descriptions):
    cases = list(grid())
    assert sum(c[2] for c in cases) >= 10 and sum(not c[2] for c in cases) >= 10
    wrong = []
    for x0, xd0, inside in cases:
        r = run(extracted, descriptions, "LIPM", **{"init.x0": x0, "init.xd0": xd0, "strategy": "ankle"})
        recovered, fallen = bool(r["recovered"][-1]), bool(r["fallen"][-1])
        if inside != recovered or inside == fallen:
            wrong.append((x0, xd0, x0 + xd0 / OMEGA, recovered, fallen))
    assert not wrong, f"(x0, xd0, capture point, recovered, fallen) disagreeing with theory: {wrong}"


@pytest.mark.parametrize("model", MODELS)
def test_default_experiment_shows_a_recovery(extracted, descriptions, model):
    r = run(extracted, descriptions, model, stop=float(descriptions[model].defaultExperiment.stopTime))
    assert bool(r["recovered"][-1]) and not r["fallen"].any(), model
    assert r["time"][-1] == pytest.approx(5.0)


def test_stop_on_fall_ends_the_run_at_the_fall(extracted, descriptions):
    # A capture point beyond the foot with the hip strategy: the flywheel cannot save it.
    r = run(extracted, descriptions, "LIPPFM", **{"init.xd0": 0.35, "stop_on_fall": True})
    assert bool(r["fallen"][-1])
    assert 0.0 < r["time"][-1] < 5.0, "fmpy stops at fmi2LastSuccessfulTime"
    # Without stop_on_fall the run goes on to the stop time, flagged fallen.
    r = run(extracted, descriptions, "LIPPFM", stop=1.0, **{"init.xd0": 0.35})
    assert r["time"][-1] == pytest.approx(1.0) and bool(r["fallen"][-1])


def test_walking_engine_walks_in_fmpys_own_loop(extracted, descriptions):
    # fmpy picks its own communication step here (the 1 ms stepSize doubled to 16 ms for the
    # 10 s default experiment); the engine integrates any step exactly.
    r = simulate_fmu(
        extracted["WalkingEngine"],
        model_description=descriptions["WalkingEngine"],
        validate=False,
        start_values={"command.vx": 0.1, "command.start": True},
        output=["com.x", "steps.done", "fallen", "foot.left.x"],
    )
    assert r["time"][-1] == pytest.approx(10.0)
    assert not r["fallen"].any()
    assert r["steps.done"][-1] >= 15, r["steps.done"][-1]
    # 0.1 m/s for about 9 s after the 0.5 s initialisation: roughly 0.9 m.
    assert 0.6 < r["com.x"][-1] < 1.1, r["com.x"][-1]


def test_walking_engine_stop_on_fall_ends_the_run_at_the_fall(extracted, descriptions):
    r = simulate_fmu(
        extracted["WalkingEngine"],
        model_description=descriptions["WalkingEngine"],
        validate=False,
        start_values={"stop_on_fall": True, "engine.recovery": "none", "push.fx": 80.0},
        stop_time=5.0,
        output_interval=0.01,
        output=["fallen", "com.x"],
    )
    assert bool(r["fallen"][-1])
    assert 0.0 < r["time"][-1] < 2.0, "fmpy stops at fmi2LastSuccessfulTime"
