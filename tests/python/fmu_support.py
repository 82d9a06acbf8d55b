"""Shared helpers of the FMU tests: unit lists, a message recorder behind the FMI logger, and
low-level slave construction (``fmpy.fmi2.FMU2Slave``) on an extracted FMU."""

import ctypes
import pathlib

from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi1 import FMICallException

REPO = pathlib.Path(__file__).resolve().parents[2]
MODELS = ["IP", "LIPM", "TMIPM", "MMIPM", "LIPPFM", "ELIPPFM"]
ENGINE = "WalkingEngine"
UNITS = MODELS + [ENGINE]  # every FMU ipm packages
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


class Recorder:
    """Collects every message the FMUs log: (status, category, text).

    fmpy's native proxy formats the printf-style message before it reaches Python, and it keeps
    one Python logger per process, so there is exactly one recorder (``RECORDER``).
    """

    def __init__(self):
        from fmpy.logging import addLoggerProxy

        self.messages = []
        self.instance_names = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, env, instance_name, status, category, message):
        # NULL name or category would arrive as None here and fail the checks in the tests.
        self.instance_names.append(instance_name)
        text = message.decode("utf-8", "replace") if message is not None else None
        cat = category.decode("utf-8", "replace") if category is not None else None
        self.messages.append((status, cat, text))

    def clear(self):
        self.messages.clear()
        self.instance_names.clear()

    def texts(self, status=None):
        return [t for s, _, t in self.messages if status is None or s == status]


RECORDER = Recorder()


def slave(folder, md, name="test", guid=None):
    """An FMU2Slave on an extracted FMU (not yet instantiated)."""
    return FMU2Slave(
        guid=md.guid if guid is None else guid,
        unzipDirectory=folder,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )


def instantiate(s, logging_on=False):
    """Instantiates with the recorder's callbacks (raises if fmi2Instantiate returns NULL)."""
    s.instantiate(callbacks=RECORDER.callbacks, loggingOn=logging_on)
    return s


def vr(md, name):
    """Value reference of a variable by name."""
    for v in md.modelVariables:
        if v.name == name:
            return v.valueReference
    raise KeyError(name)


def status_of(call, *args):
    """Runs an fmpy call and returns the FMI status (0 when it returned normally)."""
    try:
        call(*args)
        return OK
    except FMICallException as e:
        return e.status


def start(s, stop=5.0):
    s.setupExperiment(startTime=0.0, stopTime=stop)
    s.enterInitializationMode()
    s.exitInitializationMode()
