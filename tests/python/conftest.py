"""Finds or builds the FMUs once per test session and extracts each once.

IPM_FMU_DIR names a folder that already holds IP.fmu ... ELIPPFM.fmu and WalkingEngine.fmu; otherwise the FMUs are
packaged with ``ipm fmu --out <tmp>`` by the ipm binary of this build (``IPM_BIN``, else
``target/release/ipm``, which ``cargo test --workspace --release`` builds together with the FMU
library; built with ``cargo build --release`` when missing). A cargo command for the FMU package
alone would build the library a second time with another feature set.
"""

import os
import pathlib
import subprocess

import pytest

from fmu_support import REPO, UNITS
from telemetry_helpers import ipm_binary


def pytest_addoption(parser):
    parser.addoption(
        "--sequences",
        type=int,
        default=None,
        help="random call sequences per model for test_fmu_random (default: env IPM_FMU_SEQUENCES or 500)",
    )


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    given = os.environ.get("IPM_FMU_DIR")
    if given:
        path = pathlib.Path(given)
        missing = [m for m in UNITS if not (path / f"{m}.fmu").is_file()]
        assert not missing, f"IPM_FMU_DIR={given} lacks {missing}"
        return path
    out = tmp_path_factory.mktemp("fmus")
    exe = ipm_binary()
    if not exe.exists():
        subprocess.run([os.environ.get("CARGO", "cargo"), "build", "--release"], cwd=REPO, check=True)
    subprocess.run([str(exe), "fmu", "--out", str(out)], cwd=REPO, check=True)
    return out


@pytest.fixture(scope="session")
def extracted(fmu_dir, tmp_path_factory):
    """Model identifier -> folder of the extracted FMU (extracted once, shared by all tests)."""
    from fmpy import extract

    return {m: extract(str(fmu_dir / f"{m}.fmu"), unzipdir=str(tmp_path_factory.mktemp(m))) for m in UNITS}


@pytest.fixture(scope="session")
def descriptions(extracted):
    from fmpy import read_model_description

    return {m: read_model_description(d) for m, d in extracted.items()}


@pytest.fixture(scope="session")
def sequences(request):
    opt = request.config.getoption("--sequences")
    if opt is not None:
        return opt
    return int(os.environ.get("IPM_FMU_SEQUENCES", "500"))
