"""The shared library inside each FMU: exactly the 34 FMI 2.0 common + Co-Simulation functions
are exported (nothing else that could clash in a host), only libc/libm/libgcc_s and the loader
are needed, and it is marked NODELETE (it stays mapped after dlclose)."""

import ctypes
import pathlib
import shutil
import subprocess

import pytest

from fmu_support import UNITS

FMI2_CS_FUNCTIONS = sorted(
    """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
    fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate
    fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal fmi2SetInteger
    fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
    fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
    fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
    fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
    fmi2GetBooleanStatus fmi2GetStringStatus""".split()
)


def library(extracted, model):
    return str(pathlib.Path(extracted[model]) / "binaries" / "linux64" / f"{model}.so")


def test_the_standard_lists_34_functions():
    assert len(FMI2_CS_FUNCTIONS) == 34


@pytest.mark.parametrize("model", UNITS)
def test_every_function_resolves(extracted, model):
    lib = ctypes.CDLL(library(extracted, model))
    for name in FMI2_CS_FUNCTIONS:
        assert getattr(lib, name) is not None


@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) not installed")
def test_nothing_else_is_exported(extracted):
    out = subprocess.run(["nm", "-D", "--defined-only", library(extracted, "LIPM")], capture_output=True, text=True, check=True).stdout
    names = sorted(line.split()[-1] for line in out.splitlines() if line.strip())
    assert names == FMI2_CS_FUNCTIONS


@pytest.mark.skipif(shutil.which("readelf") is None, reason="readelf (binutils) not installed")
def test_runtime_dependencies_are_minimal_and_the_library_stays_loaded(extracted):
    out = subprocess.run(["readelf", "-d", library(extracted, "LIPM")], capture_output=True, text=True, check=True).stdout
    needed = sorted(line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line)
    allowed = ("libc.so", "libm.so", "libgcc_s.so", "ld-linux")
    assert needed and all(n.startswith(allowed) for n in needed), needed
    assert "NODELETE" in out
