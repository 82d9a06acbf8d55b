"""The bad-call matrix: each misuse of the FMI 2.0 API, through fmpy's low-level ``FMU2Slave``,
is answered with fmi2Error (or NULL from fmi2Instantiate) plus a log message that says what was
wrong, and never crashes. Every case runs in a forked child process, so even a crash would be
reported as that case failing rather than taking the test session down."""

import ctypes
import multiprocessing
import traceback

import pytest
from fmpy.fmi2 import (
    fmi2Boolean,
    fmi2CoSimulation,
    fmi2Integer,
    fmi2ModelExchange,
    fmi2Real,
    fmi2String,
    fmi2ValueReference,
)

from fmu_support import ERROR, OK, RECORDER, instantiate, slave, start, status_of, vr

NULL = None
VR_FIXED = 0  # robot.m_c: a fixed Real parameter
VR_STOP_ON_FALL = 0  # Boolean parameter
VR_FALLEN = 2  # Boolean output
VR_STRATEGY = 0  # String parameter


def reals(*v):
    return (fmi2Real * len(v))(*v)


def vrs(*v):
    return (fmi2ValueReference * len(v))(*v)


def set_real(s, vr_, value):
    return status_of(s.fmi2SetReal, s.component, vrs(vr_), 1, reals(value))


def get_real(s, vr_):
    return status_of(s.fmi2GetReal, s.component, vrs(vr_), 1, reals(0.0))


def set_string(s, vr_, text):
    return status_of(s.fmi2SetString, s.component, vrs(vr_), 1, (fmi2String * 1)(text.encode()))


def do_step(s, t, h):
    return status_of(s.fmi2DoStep, s.component, t, h, 1)


def new_state(s):
    state = ctypes.c_void_p()
    s.fmi2GetFMUstate(s.component, ctypes.byref(state))
    return state


def serialized(s, state):
    size = ctypes.c_size_t()
    s.fmi2SerializedFMUstateSize(s.component, state, ctypes.byref(size))
    buf = (ctypes.c_char * size.value)()
    s.fmi2SerializeFMUstate(s.component, state, buf, size)
    return buf


# Each case: (id, model, phase the instance is brought to, action returning a status,
# text the error message must contain). Phases: instantiated, init, step, terminated, failed
# (after a discarded step), error (after a failed call).
CASES = [
    # --- state machine ---
    ("doStep before initialisation", "LIPM", "instantiated", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("doStep in initialisation mode", "LIPM", "init", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("exitInitializationMode before enter", "LIPM", "instantiated", lambda s, md: status_of(s.exitInitializationMode), "Illegal call sequence"),
    ("enterInitializationMode twice", "LIPM", "init", lambda s, md: status_of(s.enterInitializationMode), "Illegal call sequence"),
    ("setupExperiment in initialisation mode", "LIPM", "init", lambda s, md: status_of(s.setupExperiment, None, 0.0, 1.0), "Illegal call sequence"),
    ("setupExperiment after initialisation", "LIPM", "step", lambda s, md: status_of(s.setupExperiment, None, 0.0, 1.0), "Illegal call sequence"),
    ("getReal before initialisation mode", "LIPM", "instantiated", lambda s, md: get_real(s, 200), "Illegal call sequence"),
    ("terminate before initialisation", "LIPM", "instantiated", lambda s, md: status_of(s.terminate), "Illegal call sequence"),
    ("doStep after terminate", "LIPM", "terminated", lambda s, md: do_step(s, 0.01, 0.01), "Illegal call sequence"),
    ("setReal of an input after terminate", "LIPM", "terminated", lambda s, md: set_real(s, vr(md, "input.push"), 1.0), "Illegal call sequence"),
    ("terminate twice", "LIPM", "terminated", lambda s, md: status_of(s.terminate), "Illegal call sequence"),
    ("exitInitializationMode after terminate", "LIPM", "terminated", lambda s, md: status_of(s.exitInitializationMode), "Illegal call sequence"),
    ("doStep in the error state", "LIPM", "error", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("setReal in the error state", "LIPM", "error", lambda s, md: set_real(s, vr(md, "input.push"), 1.0), "Illegal call sequence"),
    ("terminate in the error state", "LIPM", "error", lambda s, md: status_of(s.terminate), "Illegal call sequence"),
    ("doStep after a discarded step", "LIPM", "failed", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("cancelStep without an asynchronous step", "LIPM", "step", lambda s, md: status_of(s.fmi2CancelStep, s.component), "fmi2CancelStep"),
    # --- values ---
    ("getReal of an unknown value reference", "LIPM", "step", lambda s, md: get_real(s, 9999), "value reference 9999"),
    ("setReal of an unknown value reference", "LIPM", "step", lambda s, md: set_real(s, 4242, 1.0), "value reference 4242"),
    ("getBoolean of an unknown value reference", "LIPM", "step", lambda s, md: status_of(s.fmi2GetBoolean, s.component, vrs(77), 1, (fmi2Boolean * 1)()), "value reference 77"),
    ("getString of an unknown value reference", "LIPM", "step", lambda s, md: status_of(s.fmi2GetString, s.component, vrs(5), 1, (fmi2String * 1)()), "value reference 5"),
    ("getInteger (the FMU has no Integer)", "LIPM", "step", lambda s, md: status_of(s.fmi2GetInteger, s.component, vrs(0), 1, (fmi2Integer * 1)()), "Integer value reference 0"),
    ("setInteger (the FMU has no Integer)", "LIPM", "instantiated", lambda s, md: status_of(s.fmi2SetInteger, s.component, vrs(3), 1, (fmi2Integer * 1)(1)), "Integer value reference 3"),
    ("setReal of a NaN input", "LIPM", "step", lambda s, md: set_real(s, vr(md, "input.push"), float("nan")), "input.push"),
    ("setReal of an infinite input", "LIPM", "step", lambda s, md: set_real(s, vr(md, "input.cop"), float("inf")), "input.cop"),
    ("setReal of an infinite initial condition", "LIPM", "instantiated", lambda s, md: set_real(s, vr(md, "init.x0"), float("-inf")), "init.x0"),
    ("setReal of an initial condition out of range", "LIPM", "instantiated", lambda s, md: set_real(s, vr(md, "init.xd0"), 3.0), "init.xd0"),
    ("setReal of a parameter out of range", "LIPM", "instantiated", lambda s, md: set_real(s, vr(md, "robot.m_c"), -1.0), "robot.m_c"),
    ("setReal of a fixed parameter after initialisation", "LIPM", "step", lambda s, md: set_real(s, VR_FIXED, 8.0), "after initialisation"),
    ("setBoolean of stop_on_fall after initialisation", "LIPM", "step", lambda s, md: status_of(s.fmi2SetBoolean, s.component, vrs(VR_STOP_ON_FALL), 1, (fmi2Boolean * 1)(1)), "stop_on_fall"),
    ("setString of the strategy after initialisation", "LIPM", "step", lambda s, md: set_string(s, VR_STRATEGY, "ankle"), "strategy"),
    ("setString of an unknown strategy", "LIPM", "instantiated", lambda s, md: set_string(s, VR_STRATEGY, "walk"), "unknown strategy"),
    ("setString of a strategy the model cannot use", "LIPM", "instantiated", lambda s, md: set_string(s, VR_STRATEGY, "ankle+hip"), "no flywheel"),
    ("setReal of an output", "LIPM", "step", lambda s, md: set_real(s, vr(md, "com.x"), 0.0), "output"),
    ("setBoolean of an output", "LIPM", "step", lambda s, md: status_of(s.fmi2SetBoolean, s.component, vrs(VR_FALLEN), 1, (fmi2Boolean * 1)(0)), "output"),
    ("getReal with a NULL value-reference array", "LIPM", "step", lambda s, md: status_of(s.fmi2GetReal, s.component, NULL, 2, reals(0.0, 0.0)), "NULL"),
    ("getReal with a NULL value array", "LIPM", "step", lambda s, md: status_of(s.fmi2GetReal, s.component, vrs(200, 201), 2, NULL), "NULL"),
    ("setReal with a NULL value array", "LIPM", "step", lambda s, md: status_of(s.fmi2SetReal, s.component, vrs(103), 1, NULL), "NULL"),
    ("setString with a NULL string", "LIPM", "instantiated", lambda s, md: status_of(s.fmi2SetString, s.component, vrs(0), 1, (fmi2String * 1)(NULL)), "NULL"),
    ("exitInitializationMode with inconsistent parameters", "LIPM", "init-inconsistent", lambda s, md: status_of(s.exitInitializationMode), "inconsistent"),
    # --- stepping ---
    ("doStep with h = 0", "LIPM", "step", lambda s, md: do_step(s, 0.0, 0.0), "positive"),
    ("doStep with h < 0", "LIPM", "step", lambda s, md: do_step(s, 0.0, -0.01), "positive"),
    ("doStep with h = NaN", "LIPM", "step", lambda s, md: do_step(s, 0.0, float("nan")), "positive"),
    ("doStep at the wrong communication point", "LIPM", "step", lambda s, md: do_step(s, 0.5, 0.01), "does not match"),
    ("doStep past the stop time", "LIPM", "step", lambda s, md: do_step(s, 0.0, 6.0), "stop time"),
    ("setupExperiment with stopTime before startTime", "LIPM", "instantiated", lambda s, md: status_of(s.setupExperiment, None, 1.0, 0.5), "stopTime"),
    # --- logging ---
    ("setDebugLogging with an unknown category", "LIPM", "instantiated", lambda s, md: status_of(s.setDebugLogging, True, ["logEverythingPlease"]), "unknown log category"),
    ("setDebugLogging with NULL categories", "LIPM", "instantiated", lambda s, md: status_of(s.fmi2SetDebugLogging, s.component, 1, 2, NULL), "NULL"),
    # --- status and unsupported functions ---
    ("getRealStatus of an invalid status kind", "LIPM", "step", lambda s, md: status_of(s.fmi2GetRealStatus, s.component, 99, ctypes.byref(fmi2Real())), "not an fmi2StatusKind"),
    ("getBooleanStatus before initialisation", "LIPM", "instantiated", lambda s, md: status_of(s.fmi2GetBooleanStatus, s.component, 3, ctypes.byref(fmi2Boolean())), "Illegal call sequence"),
    ("getDirectionalDerivative", "LIPM", "step", lambda s, md: status_of(s.fmi2GetDirectionalDerivative, s.component, vrs(200), 1, vrs(100), 1, reals(1.0), reals(0.0)), "not provided"),
    ("setRealInputDerivatives", "LIPM", "step", lambda s, md: status_of(s.setRealInputDerivatives, [100], [1], [0.0]), "not supported"),
    ("getRealOutputDerivatives", "LIPM", "step", lambda s, md: status_of(s.getRealOutputDerivatives, [200], [1]), "not supported"),
    # --- FMU states ---
    ("setFMUstate with a state of another instance", "LIPM", "step", "foreign-state", "not made by this instance"),
    ("setFMUstate with a freed state", "LIPM", "step", "freed-state", "not made by this instance"),
    ("deSerializeFMUstate of corrupted bytes", "LIPM", "step", "corrupt-bytes", "checksum"),
    ("deSerializeFMUstate of another model's state", "LIPM", "step", "other-model-bytes", "another FMU"),
    ("serializeFMUstate into too small a buffer", "LIPM", "step", "small-buffer", "too small"),
]

ENGINE = "WalkingEngine"


def set_integer(s, vr_, value):
    return status_of(s.fmi2SetInteger, s.component, vrs(vr_), 1, (fmi2Integer * 1)(value))


# The same misuses against the walking engine, plus its Integer variables and String settings.
CASES += [
    ("engine: doStep before initialisation", ENGINE, "instantiated", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("engine: getReal before initialisation mode", ENGINE, "instantiated", lambda s, md: get_real(s, vr(md, "com.x")), "Illegal call sequence"),
    ("engine: doStep after terminate", ENGINE, "terminated", lambda s, md: do_step(s, 0.01, 0.01), "Illegal call sequence"),
    ("engine: setReal in the error state", ENGINE, "error", lambda s, md: set_real(s, vr(md, "push.fx"), 1.0), "Illegal call sequence"),
    ("engine: getReal of an unknown value reference", ENGINE, "step", lambda s, md: get_real(s, 9999), "value reference 9999"),
    ("engine: getInteger of an unknown value reference", ENGINE, "step", lambda s, md: status_of(s.fmi2GetInteger, s.component, vrs(99), 1, (fmi2Integer * 1)()), "Integer value reference 99"),
    ("engine: setInteger of a negative seed", ENGINE, "instantiated", lambda s, md: set_integer(s, vr(md, "estimator.seed"), -3), "estimator.seed"),
    ("engine: setInteger of the seed after initialisation", ENGINE, "step", lambda s, md: set_integer(s, vr(md, "estimator.seed"), 3), "after initialisation"),
    ("engine: setInteger of an output", ENGINE, "step", lambda s, md: set_integer(s, vr(md, "state.code"), 1), "output"),
    ("engine: setReal of a NaN input", ENGINE, "step", lambda s, md: set_real(s, vr(md, "push.fx"), float("nan")), "push.fx"),
    ("engine: setReal of an infinite plant input", ENGINE, "step", lambda s, md: set_real(s, vr(md, "plant.x"), float("inf")), "plant.x"),
    ("engine: setReal of a fixed setting after initialisation", ENGINE, "step", lambda s, md: set_real(s, vr(md, "walk.t_ss"), 0.4), "after initialisation"),
    ("engine: setReal of an output", ENGINE, "step", lambda s, md: set_real(s, vr(md, "cmd.cop.x"), 0.0), "output"),
    ("engine: setString of an unknown model", ENGINE, "instantiated", lambda s, md: set_string(s, vr(md, "engine.model"), "biped9000"), "engine.model"),
    ("engine: setString of an unknown plant mode", ENGINE, "instantiated", lambda s, md: set_string(s, vr(md, "engine.plant"), "outside"), "internal or external"),
    ("engine: setString of the recovery after initialisation", ENGINE, "step", lambda s, md: set_string(s, vr(md, "engine.recovery"), "ankle"), "after initialisation"),
    ("engine: exitInitializationMode with inconsistent settings", ENGINE, "init-inconsistent", lambda s, md: status_of(s.exitInitializationMode), "preview_dt"),
    ("engine: doStep at the wrong communication point", ENGINE, "step", lambda s, md: do_step(s, 0.5, 0.01), "does not match"),
    ("engine: doStep past the stop time", ENGINE, "step", lambda s, md: do_step(s, 0.0, 6.0), "stop time"),
    ("engine: doStep after a discarded step", ENGINE, "failed", lambda s, md: do_step(s, 0.0, 0.01), "Illegal call sequence"),
    ("engine: setFMUstate with a state of another instance", ENGINE, "step", "foreign-state", "not made by this instance"),
    ("engine: deSerializeFMUstate of corrupted bytes", ENGINE, "step", "corrupt-bytes", "checksum"),
    ("engine: deSerializeFMUstate of another model's state", ENGINE, "step", "other-model-bytes", "another FMU"),
]

INSTANTIATE_CASES = [
    ("wrong GUID", dict(guid="{00000000-0000-8000-8000-000000000000}"), "GUID"),
    ("fmuType ModelExchange", dict(fmu_type=fmi2ModelExchange), "Co-Simulation only"),
    ("empty instance name", dict(name=b""), "instanceName"),
    ("NULL GUID", dict(guid=None), "fmuGUID"),
]


def bring(s, md, phase):
    instantiate(s)
    engine = md.coSimulation.modelIdentifier == ENGINE
    if phase == "instantiated":
        return
    if phase == "init-inconsistent":
        if engine:
            s.setReal([vr(md, "preview.dt")], [-0.01])  # a negative preview step
        else:
            s.setReal([vr(md, "robot.zc")], [0.6])  # above robot.z_max = 0.5
        s.setupExperiment(startTime=0.0, stopTime=5.0)
        s.enterInitializationMode()
        return
    if phase == "failed" and engine:
        # No recovery and a hard push: it falls within the first second.
        s.setBoolean([vr(md, "stop_on_fall")], [True])
        s.setString([vr(md, "engine.recovery")], ["none"])
        s.setReal([vr(md, "push.fx")], [80.0])
        start(s)
        t = 0.0
        while do_step(s, t, 0.01) == OK:
            t += 0.01
            assert t < 2.0, "the pushed engine did not fall"
        assert s.getBooleanStatus(3)  # fmi2Terminated
        return
    if phase == "failed":
        s.setBoolean([VR_STOP_ON_FALL], [True])
        s.setReal([vr(md, "init.xd0")], [0.45])  # capture point far beyond the foot
    s.setupExperiment(startTime=0.0, stopTime=5.0)
    s.enterInitializationMode()
    if phase == "init":
        return
    s.exitInitializationMode()
    if phase == "terminated":
        s.doStep(0.0, 0.01)
        s.terminate()
    elif phase == "error":
        assert get_real(s, 31337) == ERROR
    elif phase == "failed":
        assert do_step(s, 0.0, 0.01) == 2  # fmi2Discard
        assert s.getBooleanStatus(3)  # fmi2Terminated


def state_case(kind, s, md, folder):
    if kind == "foreign-state":
        other = instantiate(slave(folder, md, "other"))
        start(other)
        state = new_state(other)
        return status_of(s.fmi2SetFMUstate, s.component, state)
    if kind == "freed-state":
        state = new_state(s)
        copy = ctypes.c_void_p(state.value)
        s.fmi2FreeFMUstate(s.component, ctypes.byref(state))
        assert state.value is None, "fmi2FreeFMUstate sets the handle to NULL"
        return status_of(s.fmi2SetFMUstate, s.component, copy)
    if kind == "corrupt-bytes":
        buf = serialized(s, new_state(s))
        raw = bytearray(buf)
        raw[len(raw) // 2] ^= 0x55
        bad = (ctypes.c_char * len(raw)).from_buffer(raw)
        out = ctypes.c_void_p()
        return status_of(s.fmi2DeSerializeFMUstate, s.component, bad, len(raw), ctypes.byref(out))
    if kind == "other-model-bytes":
        return "other-model"
    if kind == "small-buffer":
        state = new_state(s)
        buf = (ctypes.c_char * 16)()
        return status_of(s.fmi2SerializeFMUstate, s.component, state, buf, 16)
    raise AssertionError(kind)


def run_case(index, folders, descriptions):
    case_id, model, phase, action, expected = CASES[index]
    md = descriptions[model]
    s = slave(folders[model], md, "bad")
    bring(s, md, phase)
    RECORDER.clear()
    if isinstance(action, str):
        status = state_case(action, s, md, folders[model])
        if status == "other-model":
            ip = instantiate(slave(folders["IP"], descriptions["IP"], "ip"))
            buf = serialized(ip, new_state(ip))
            RECORDER.clear()
            out = ctypes.c_void_p()
            status = status_of(s.fmi2DeSerializeFMUstate, s.component, buf, len(buf), ctypes.byref(out))
    else:
        status = action(s, md)
    assert status == ERROR, f"{case_id}: status {status}, messages {RECORDER.messages}"
    errors = RECORDER.texts(ERROR)
    assert any(expected in t for t in errors), f"{case_id}: no error message containing {expected!r}: {RECORDER.messages}"
    assert all(n is not None for n in RECORDER.instance_names), "a message without an instance name"
    assert all(c is not None for _, c, _ in RECORDER.messages), "a message without a category"
    # After the error, the instance is still usable for the allowed calls: Reset, then a full run.
    assert status_of(s.reset) == OK, f"{case_id}: reset after the error failed: {RECORDER.messages}"
    start(s)
    s.doStep(0.0, 0.01)
    s.fmi2FreeInstance(s.component)


def run_instantiate_case(index, folders, descriptions):
    case_id, change, expected = INSTANTIATE_CASES[index]
    md = descriptions["LIPM"]
    s = slave(folders["LIPM"], md, "inst")
    RECORDER.clear()
    name = change.get("name", b"inst")
    guid = change.get("guid", md.guid)
    guid = guid.encode() if isinstance(guid, str) else guid
    resources = ("file://" + str(folders["LIPM"]) + "/resources").encode()
    component = s.fmi2Instantiate(
        name, change.get("fmu_type", fmi2CoSimulation), guid, resources, ctypes.byref(RECORDER.callbacks), 0, 0
    )
    assert not component, f"{case_id}: fmi2Instantiate returned an instance"
    assert any(expected in t for t in RECORDER.texts(ERROR)), f"{case_id}: {RECORDER.messages}"


def _child(fn, index, folders, descriptions):
    try:
        fn(index, folders, descriptions)
    except BaseException:
        traceback.print_exc()
        raise SystemExit(1)
    raise SystemExit(0)


def in_child(fn, index, extracted, descriptions):
    ctx = multiprocessing.get_context("fork")
    p = ctx.Process(target=_child, args=(fn, index, extracted, descriptions))
    p.start()
    p.join(60)
    if p.is_alive():
        p.kill()
        pytest.fail("the case hung")
    assert p.exitcode == 0, f"the case failed or crashed (exit code {p.exitcode}); see captured stderr"


def test_matrix_has_at_least_forty_cases():
    assert len(CASES) + len(INSTANTIATE_CASES) >= 40


@pytest.mark.parametrize("index", range(len(CASES)), ids=[c[0] for c in CASES])
def test_bad_call_is_an_error_with_a_message(index, extracted, descriptions):
    in_child(run_case, index, extracted, descriptions)


@pytest.mark.parametrize("index", range(len(INSTANTIATE_CASES)), ids=[c[0] for c in INSTANTIATE_CASES])
def test_bad_instantiate_returns_null_with_a_message(index, extracted, descriptions):
    in_child(run_instantiate_case, index, extracted, descriptions)


def test_null_component_is_an_error_not_a_crash(extracted, descriptions):
    def case(_, folders, descriptions):
        md = descriptions["LIPM"]
        s = slave(folders["LIPM"], md, "null")
        for call in (
            lambda: s.fmi2DoStep(None, 0.0, 0.01, 1),
            lambda: s.fmi2GetReal(None, vrs(200), 1, reals(0.0)),
            lambda: s.fmi2Terminate(None),
            lambda: s.fmi2SetFMUstate(None, None),
        ):
            assert status_of(call) == ERROR
        s.fmi2FreeInstance(None)  # a no-op

    in_child(case, 0, extracted, descriptions)


def test_free_instance_works_from_every_state(extracted, descriptions):
    def case(_, folders, descriptions):
        md = descriptions["LIPM"]
        for phase in ["instantiated", "init", "step", "terminated", "error", "failed"]:
            s = slave(folders["LIPM"], md, phase)
            bring(s, md, phase)
            state = new_state(s)  # states still alive are freed with the instance
            assert state.value
            s.fmi2FreeInstance(s.component)

    in_child(case, 0, extracted, descriptions)
