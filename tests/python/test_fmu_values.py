"""Calls that must be accepted as other masters make them: empty batches with NULL arrays,
duplicates in any order, fmi2Boolean as a C int, instance-owned strings, odd resource URIs,
visible=1, no stop time, no logger; and messages with printf directives arriving verbatim."""

import ctypes

import pytest
from fmpy.fmi2 import (
    fmi2Boolean,
    fmi2CallbackFunctions,
    fmi2CoSimulation,
    fmi2Real,
    fmi2String,
    fmi2ValueReference,
)

from fmu_support import ERROR, OK, RECORDER, instantiate, slave, start, status_of, vr


@pytest.fixture
def lipm(extracted, descriptions):
    md = descriptions["LIPM"]
    s = instantiate(slave(extracted["LIPM"], md, "values"))
    yield s, md
    s.fmi2FreeInstance(s.component)


def test_version_and_platform_need_no_instance(extracted, descriptions):
    s = slave(extracted["LIPM"], descriptions["LIPM"])
    assert s.fmi2GetVersion() == b"2.0" and s.fmi2GetTypesPlatform() == b"default"


def test_empty_batches_accept_null_arrays(lipm):
    s, md = lipm
    start(s)
    for fn in (s.fmi2GetReal, s.fmi2SetReal, s.fmi2GetBoolean, s.fmi2SetBoolean, s.fmi2GetInteger, s.fmi2SetInteger, s.fmi2GetString, s.fmi2SetString):
        assert status_of(fn, s.component, None, 0, None) == OK, fn


def test_batches_in_any_order_with_duplicates_match_single_reads(lipm):
    s, md = lipm
    start(s)
    s.doStep(0.0, 0.1)
    names = ["cp", "com.x", "zmp", "cp", "robot.zc", "com.x", "state.com.xd"]
    batch = s.getReal([vr(md, n) for n in names])
    singles = [s.getReal([vr(md, n)])[0] for n in names]
    assert batch == singles and batch[0] == batch[3]


def test_any_nonzero_boolean_is_true(lipm):
    s, md = lipm
    s.fmi2SetBoolean(s.component, (fmi2ValueReference * 1)(0), 1, (fmi2Boolean * 1)(-5))
    start(s)
    assert s.getBoolean([0]) == [True]


def test_strings_are_instance_owned_copies(lipm):
    s, md = lipm
    text = ctypes.create_string_buffer(b"ankle")
    s.fmi2SetString(s.component, (fmi2ValueReference * 1)(0), 1, (fmi2String * 1)(ctypes.addressof(text)))
    text.value = b"XXXXX"  # the FMU copied it
    start(s)
    out = (fmi2String * 2)()
    s.fmi2GetString(s.component, (fmi2ValueReference * 2)(0, 0), 2, out)
    assert out[0] == b"ankle" and out[1] == b"ankle"


@pytest.mark.parametrize(
    "uri",
    ["file:////{d}/resources", "file:/{d}/resources", "file://localhost/{d}/resources", "file:///{d}/my%20res/", "{d}/resources", "", None],
)
def test_resource_locations_of_every_master_are_accepted(extracted, descriptions, uri):
    md = descriptions["LIPM"]
    s = slave(extracted["LIPM"], md)
    loc = None if uri is None else uri.format(d=str(extracted["LIPM"]).lstrip("/")).encode()
    c = s.fmi2Instantiate(b"uri", fmi2CoSimulation, md.guid.encode(), loc, ctypes.byref(RECORDER.callbacks), 1, 1)
    assert c
    s.component = c
    s.setupExperiment(startTime=0.0)  # no stop time, as OMSimulator and the FMU checker pass
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.fmi2FreeInstance(c)


def test_no_logger_is_fine_even_for_errors(extracted, descriptions):
    md = descriptions["LIPM"]
    s = slave(extracted["LIPM"], md)
    silent = fmi2CallbackFunctions()  # every callback NULL
    c = s.fmi2Instantiate(b"silent", fmi2CoSimulation, md.guid.encode(), b"", ctypes.byref(silent), 0, 1)
    assert c
    s.component = c
    assert status_of(s.fmi2DoStep, c, 0.0, 0.01, 1) == ERROR
    assert status_of(s.reset) == OK
    s.fmi2FreeInstance(c)


def test_printf_directives_in_messages_arrive_verbatim(lipm):
    s, md = lipm
    RECORDER.clear()
    evil = b"%s%s%n%x"
    assert status_of(s.fmi2SetString, s.component, (fmi2ValueReference * 1)(0), 1, (fmi2String * 1)(evil)) == ERROR
    assert any("%s%s%n%x" in t for t in RECORDER.texts(ERROR)), RECORDER.messages


def test_events_are_logged_only_when_switched_on(lipm):
    s, md = lipm
    start(s)
    RECORDER.clear()
    for n in range(300):
        s.doStep(n * 0.01, 0.01)
    assert not RECORDER.messages
    s.reset()
    s.setDebugLogging(True, ["logEvents"])
    start(s)
    RECORDER.clear()
    for n in range(300):
        s.doStep(n * 0.01, 0.01)
    assert any("recovered" in t for t in RECORDER.texts(OK)), RECORDER.messages


def test_two_instances_share_one_extracted_folder(extracted, descriptions):
    md = descriptions["LIPPFM"]
    a = instantiate(slave(extracted["LIPPFM"], md, "a"))
    b = instantiate(slave(extracted["LIPPFM"], md, "b"))
    b.setReal([vr(md, "init.xd0")], [-0.1])
    start(b)
    start(a)
    for n in range(100):
        b.doStep(n * 0.01, 0.01)
        a.doStep(n * 0.01, 0.01)
    xa, xb = a.getReal([vr(md, "com.xd")])[0], b.getReal([vr(md, "com.xd")])[0]
    assert xa != xb
    a.fmi2FreeInstance(a.component)
    b.doStep(1.0, 0.01)  # b unaffected by a's end
    b.fmi2FreeInstance(b.component)


def test_last_successful_time_and_real_status(lipm):
    s, md = lipm
    start(s)
    s.doStep(0.0, 0.25)
    value = fmi2Real()
    s.fmi2GetRealStatus(s.component, 2, ctypes.byref(value))
    assert value.value == 0.25
    assert s.getBooleanStatus(3) is False
