"""Randomised FMI call sequences: thousands of sequences of legal and illegal calls (bad
arguments, wrong states, FMU-state juggling) against each FMU, checked call by call against a
Python model of the state machine (fmu_random_worker.py). Each model runs in a child process
with a time limit, so a crash or a hang fails the test.

Sequences per FMU: ``--sequences N`` or env IPM_FMU_SEQUENCES (default 500, so 3500 in all;
use 100000 for a soak run)."""

import json
import pathlib
import subprocess
import sys

import pytest

from fmu_support import UNITS

WORKER = pathlib.Path(__file__).with_name("fmu_random_worker.py")


@pytest.mark.parametrize("model", UNITS)
def test_random_call_sequences_respect_the_state_machine(extracted, sequences, model):
    seed = 1000 + UNITS.index(model)
    limit = 60 + 0.05 * sequences
    try:
        run = subprocess.run(
            [sys.executable, str(WORKER), str(extracted[model]), str(seed), str(sequences)],
            capture_output=True,
            text=True,
            timeout=limit,
            cwd=WORKER.parent,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{model}: {sequences} sequences did not finish within {limit:.0f} s (hang?)")
    assert run.returncode == 0, f"{model} (seed {seed}): exit {run.returncode}\n{run.stdout}\n{run.stderr[-4000:]}"
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    assert summary["sequences"] == sequences
    statuses = summary["statuses"]
    # The mix really exercised both sides: successes and rejected calls.
    assert statuses.get("0", 0) > sequences and statuses.get("3", 0) > sequences // 10, statuses
