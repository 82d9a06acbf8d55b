"""Every FMU passes fmpy's validation (XSD + semantics) and fmu-manipulation-toolbox's check, and
its archive and model description say what the binary does."""

import pathlib
import shutil
import subprocess
import sys
import zipfile

import pytest

from fmu_support import ENGINE, MODELS, UNITS


@pytest.mark.parametrize("model", UNITS)
def test_fmpy_validate_reports_no_problem(fmu_dir, model):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


def fmutool():
    exe = pathlib.Path(sys.executable).with_name("fmutool")
    return str(exe) if exe.exists() else shutil.which("fmutool")


@pytest.mark.parametrize("model", UNITS)
def test_fmutool_check_finds_the_fmu_compliant(fmu_dir, model, tmp_path):
    tool = fmutool()
    assert tool, "fmutool (fmu-manipulation-toolbox) is not installed"
    # cwd: fmutool may write next to where it runs; keep that out of the repository.
    run = subprocess.run([tool, "-input", str(fmu_dir / f"{model}.fmu"), "-check"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    assert "seems to be compliant with FMI-2.0" in out, out
    assert "No semantic error against the FMI-2 standard" in out, out
    assert "ERROR" not in out, out


@pytest.mark.parametrize("model", UNITS)
def test_archive_holds_description_and_renamed_binary(fmu_dir, model):
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        names = sorted(z.namelist())
    assert names == ["binaries/linux64/%s.so" % model, "modelDescription.xml"]
    assert all("\\" not in n for n in names)


@pytest.mark.parametrize("model", UNITS)
def test_description_declares_the_capabilities_and_experiment(descriptions, model):
    md = descriptions[model]
    cs = md.coSimulation
    assert md.fmiVersion == "2.0"
    assert md.variableNamingConvention == "structured"
    assert cs.modelIdentifier == model
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.needsExecutionTool and cs.canNotUseMemoryManagementFunctions
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    assert md.generationDateAndTime == "2026-12-13T00:00:00Z"
    e = md.defaultExperiment
    stop = 10.0 if model == ENGINE else 5.0
    assert (float(e.startTime), float(e.stopTime), float(e.stepSize)) == (0.0, stop, 0.001)
    assert [c.name for c in md.logCategories] == ["logEvents", "logStatusWarning", "logStatusError", "logStatusFatal", "logAll"]


def test_guids_differ_between_models(descriptions):
    guids = [descriptions[m].guid for m in UNITS]
    assert len(set(guids)) == len(guids)


def test_units_carry_si_exponents(descriptions):
    units = {u.name: u.baseUnit for u in descriptions["ELIPPFM"].unitDefinitions}
    assert units["N.m"].kg == 1 and units["N.m"].m == 2 and units["N.m"].s == -2
    assert units["rad/s"].rad == 1 and units["rad/s"].s == -1
    assert units["m/s2"].m == 1 and units["m/s2"].s == -2


def test_outputs_declare_their_direct_feedthrough(descriptions):
    md = descriptions["LIPPFM"]
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert deps["zmp"] == ["input.anchor", "input.cop"]
    assert deps["cmp"] == ["input.anchor", "input.cop", "input.tau_w"]
    assert deps["cp"] == [] and deps["state.com.x"] == []
    assert sorted(v.variable.name for v in md.initialUnknowns) == sorted(
        v.name for v in md.modelVariables if v.causality == "output"
    )


def test_walking_engine_declares_its_interface(descriptions):
    md = descriptions[ENGINE]
    v = {x.name: x for x in md.modelVariables}
    for name in ["command.vx", "command.vy", "command.start", "command.stop", "push.fx", "push.fy"]:
        assert v[name].causality == "input", name
    for name in ["com.x", "zmp_ref.x", "zmp.x", "cp.x", "foot.left.x", "foot.right.y", "swing.z",
                 "state", "strategy", "state.code", "strategy.code", "joint.left.knee", "fallen",
                 "cmd.cop.x", "cmd.tau.y", "cmd.anchor.x"]:
        assert v[name].causality == "output", name
        assert v[name].start is None, f"{name}: a calculated output declares no start"
    assert v["state.code"].type == "Integer" and v["estimator.seed"].type == "Integer"
    assert v["engine.plant"].start == "internal" and v["engine.model"].start == "lippfm"
    assert v["stop_on_fall"].type == "Boolean" and v["stop_on_fall"].causality == "parameter"
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert "plant.x" in deps["cmd.cop.x"] and deps["com.x"] == []


def test_root_model_description_is_the_packaged_walking_engine_description(fmu_dir):
    root = (pathlib.Path(__file__).resolve().parents[2] / "modelDescription.xml").read_bytes()
    with zipfile.ZipFile(fmu_dir / f"{ENGINE}.fmu") as z:
        assert z.read("modelDescription.xml") == root, "regenerate: cargo run -- fmu --write-root-description"
