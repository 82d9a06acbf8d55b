"""Random FMI call sequences against one FMU, checked against a Python model of the FMI 2.0
Co-Simulation state machine. Run by test_fmu_random.py in a child process (so a crash or a
hang fails the test instead of killing pytest):

    python fmu_random_worker.py FOLDER SEED SEQUENCES

Prints one JSON line of counters; exits non-zero with the failing sequence on a mismatch.
"""

import ctypes
import json
import random
import sys

from fmpy import read_model_description
from fmpy.fmi2 import fmi2Boolean, fmi2Real, fmi2String, fmi2ValueReference

from fmu_support import DISCARD, ERROR, OK, RECORDER, slave, status_of

INST, INIT, STEP, FAILED, TERM, ERR = "Instantiated", "InitializationMode", "StepComplete", "StepFailed", "Terminated", "Error"
GETTERS = {INIT, STEP, FAILED, TERM, ERR}
SETTERS = {INST, INIT, STEP}
STATUS_STATES = {STEP, FAILED, TERM}
ALL = {INST, INIT, STEP, FAILED, TERM, ERR}


class Model:
    """What the FMU must do: life-cycle state plus the few facts that decide outcomes."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.state = INST
        self.time = 0.0
        self.stop = None
        self.stop_on_fall = False
        self.terminated = False

    def snapshot(self):
        return dict(self.__dict__)

    def restore(self, snap):
        self.__dict__.update(snap)


def arr(ctype, values):
    return (ctype * len(values))(*values)


class Runner:
    def __init__(self, folder, seed):
        self.md = read_model_description(folder)
        self.folder = folder
        self.rng = random.Random(seed)
        vars_ = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in vars_.items()}
        self.outputs = [v.valueReference for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = [v.valueReference for v in self.md.modelVariables if v.causality == "input" and v.type == "Real"]
        self.params = [v.valueReference for v in self.md.modelVariables if v.causality == "parameter" and v.type == "Real"]
        # The unit's configuration knobs: a Real initial condition or setting, the String
        # strategy, stop_on_fall. The walking engine has no init.xd0; it falls under a push.
        self.engine = "engine.recovery" in vars_
        if self.engine:
            self.real_param, self.real_values = "walk.step_height", [0.02, 0.03, 0.04]
            self.text_param, self.texts = "engine.recovery", ["none", "ankle+hip+step", "ankle"]
            self.push = self.vr["push.fx"]
        else:
            self.real_param, self.real_values = "init.xd0", [0.0, 0.1, 0.45, 0.45]
            self.text_param = "strategy"
            self.texts = [vars_["strategy"].start]
        self.s = slave(folder, self.md, "random")
        self.counts = {}
        self.trace = []

    # --- one call -----------------------------------------------------------------------------
    def call(self, name, fn, *args):
        RECORDER.clear()
        status = status_of(fn, *args)
        self.trace.append((name, status))
        self.counts[status] = self.counts.get(status, 0) + 1
        if status == ERROR and not RECORDER.texts(ERROR):
            self.fail(f"{name} returned fmi2Error without an error message")
        return status

    def fail(self, why):
        raise AssertionError(f"{why}\nmodel state {self.m.state}\nlast calls: {self.trace[-25:]}")

    def expect(self, name, status, allowed, ok_next=None):
        """Checks `status` against the model: OK iff the state allows the call (and its
        arguments are good), else Error; moves the model on."""
        m = self.m
        if m.state in allowed:
            if status != OK:
                self.fail(f"{name}: expected fmi2OK in {m.state}, got {status}: {RECORDER.messages}")
            if ok_next:
                m.state = ok_next
        else:
            if status != ERROR:
                self.fail(f"{name}: expected fmi2Error in {m.state}, got {status}")
            if not any("Illegal call sequence" in t for t in RECORDER.texts(ERROR)):
                self.fail(f"{name}: no 'Illegal call sequence' message: {RECORDER.messages}")
            m.state = ERR

    def expect_error(self, name, status):
        """A call with a bad argument: Error wherever it is made (the message may be the
        argument's or the state's), then the error state."""
        if status != ERROR:
            self.fail(f"{name}: expected fmi2Error for a bad argument in {self.m.state}, got {status}")
        self.m.state = ERR

    # --- the operations ------------------------------------------------------------------------
    def op_setup(self):
        s, m = self.s, self.m
        stop = self.rng.choice([None, 1.0, 3.0])
        st = self.call("setupExperiment", s.setupExperiment, None, 0.0, stop)
        self.expect("setupExperiment", st, {INST})
        if st == OK:
            m.stop, m.time = stop, 0.0

    def op_enter(self):
        self.expect("enterInitializationMode", self.call("enter", self.s.enterInitializationMode), {INST}, INIT)

    def op_exit(self):
        st = self.call("exit", self.s.exitInitializationMode)
        self.expect("exitInitializationMode", st, {INIT}, STEP)
        if st == OK:
            self.m.terminated = False

    def op_step(self):
        s, m = self.s, self.m
        h = self.rng.choice([0.001, 0.01, 0.05, 0.2])
        bad = self.rng.random() < 0.1
        t = m.time + (0.5 if bad else 0.0)
        st = self.call("doStep", s.fmi2DoStep, s.component, t, h, 1)
        past_stop = m.stop is not None and m.time + h > m.stop + 1e-9
        if m.state == STEP and (bad or past_stop):
            return self.expect_error("doStep(bad t or past stop)", st)
        if m.state == STEP and st == DISCARD:
            if not m.stop_on_fall:
                self.fail("doStep discarded without stop_on_fall")
            m.state = FAILED
            m.terminated = True
            if not RECORDER.texts(DISCARD):
                self.fail("fmi2Discard without a message")
            lst = fmi2Real()
            s.fmi2GetRealStatus(s.component, 2, ctypes.byref(lst))
            m.time = lst.value
            return
        self.expect("doStep", st, {STEP})
        if st == OK:
            m.time = m.time + h

    def op_terminate(self):
        self.expect("terminate", self.call("terminate", self.s.terminate), {STEP, FAILED}, TERM)

    def op_reset(self):
        st = self.call("reset", self.s.reset)
        self.expect("reset", st, ALL)
        if st == OK:
            self.m.reset()

    def op_get_real(self):
        s = self.s
        picks = [self.rng.choice(self.outputs + self.params + self.inputs) for _ in range(self.rng.randint(0, 5))]
        bad = self.rng.random() < 0.05
        if bad:
            picks.append(9999)
        st = self.call("getReal", s.fmi2GetReal, s.component, arr(fmi2ValueReference, picks), len(picks), arr(fmi2Real, [0.0] * len(picks)))
        if bad and self.m.state in GETTERS:
            return self.expect_error("getReal(unknown vr)", st)
        if not picks and self.m.state in GETTERS:
            return self.expect("getReal(nvr=0)", st, ALL)
        self.expect("getReal", st, GETTERS)

    def op_set_input(self):
        s = self.s
        vr = self.rng.choice(self.inputs)
        bad = self.rng.random() < 0.05
        value = float("nan") if bad else self.rng.uniform(-0.02, 0.02)
        if self.engine and not bad and self.rng.random() < 0.6:
            vr, value = self.push, self.rng.choice([0.0, 400.0, 400.0])  # topples it within 0.1 s
        st = self.call("setReal(input)", s.fmi2SetReal, s.component, arr(fmi2ValueReference, [vr]), 1, arr(fmi2Real, [value]))
        if bad and self.m.state in SETTERS:
            return self.expect_error("setReal(NaN input)", st)
        self.expect("setReal(input)", st, SETTERS)

    def op_set_param(self):
        s, m = self.s, self.m
        kind = self.rng.choice(["real", "stop_on_fall", "text"])
        if kind == "real":
            value = self.rng.choice(self.real_values)
            st = self.call(f"setReal({self.real_param})", s.fmi2SetReal, s.component, arr(fmi2ValueReference, [self.vr[self.real_param]]), 1, arr(fmi2Real, [value]))
        elif kind == "stop_on_fall":
            value = self.rng.choice([0, 1, 7])
            st = self.call("setBoolean(stop_on_fall)", s.fmi2SetBoolean, s.component, arr(fmi2ValueReference, [self.vr["stop_on_fall"]]), 1, arr(fmi2Boolean, [value]))
        else:
            text = self.rng.choice(self.texts)
            st = self.call(f"setString({self.text_param})", s.fmi2SetString, s.component, arr(fmi2ValueReference, [self.vr[self.text_param]]), 1, arr(fmi2String, [text.encode()]))
        if m.state == STEP:
            return self.expect_error("set fixed parameter after init", st)
        self.expect(f"set {kind}", st, {INST, INIT})
        if st == OK and kind == "stop_on_fall":
            m.stop_on_fall = value != 0
        if m.state == INST and self.rng.random() < 0.5:
            self.op_enter()  # keep going: a configured instance usually gets initialised

    def op_status(self):
        s, m = self.s, self.m
        v = fmi2Boolean()
        st = self.call("getBooleanStatus", s.fmi2GetBooleanStatus, s.component, 3, ctypes.byref(v))
        self.expect("getBooleanStatus(terminated)", st, STATUS_STATES)
        if st == OK and bool(v.value) != m.terminated:
            self.fail(f"fmi2Terminated is {bool(v.value)}, expected {m.terminated}")

    def op_get_state(self):
        s = self.s
        h = ctypes.c_void_p()
        reuse = self.states and self.rng.random() < 0.3
        if reuse:
            h = self.rng.choice(list(self.states))
            h = ctypes.c_void_p(h)
        st = self.call("getFMUstate", s.fmi2GetFMUstate, s.component, ctypes.byref(h))
        self.expect("getFMUstate", st, ALL)
        if st == OK:
            self.states[h.value] = self.m.snapshot()

    def op_set_state(self):
        if not self.states:
            return self.op_get_state()
        s = self.s
        h = self.rng.choice(list(self.states))
        st = self.call("setFMUstate", s.fmi2SetFMUstate, s.component, ctypes.c_void_p(h))
        self.expect("setFMUstate", st, ALL)
        if st == OK:
            self.m.restore(self.states[h])

    def op_free_state(self):
        if not self.states:
            return
        s = self.s
        h = self.rng.choice(list(self.states))
        p = ctypes.c_void_p(h)
        st = self.call("freeFMUstate", s.fmi2FreeFMUstate, s.component, ctypes.byref(p))
        self.expect("freeFMUstate", st, ALL)
        if st == OK:
            del self.states[h]
            if p.value is not None:
                self.fail("fmi2FreeFMUstate left the handle non-NULL")

    def op_roundtrip_state(self):
        if not self.states:
            return
        s = self.s
        h = self.rng.choice(list(self.states))
        size = ctypes.c_size_t()
        st = self.call("serializedFMUstateSize", s.fmi2SerializedFMUstateSize, s.component, ctypes.c_void_p(h), ctypes.byref(size))
        self.expect("serializedFMUstateSize", st, ALL)
        if st != OK:
            return
        buf = (ctypes.c_char * size.value)()
        st = self.call("serializeFMUstate", s.fmi2SerializeFMUstate, s.component, ctypes.c_void_p(h), buf, size)
        self.expect("serializeFMUstate", st, ALL)
        if st != OK:
            return
        out = ctypes.c_void_p()
        st = self.call("deSerializeFMUstate", s.fmi2DeSerializeFMUstate, s.component, buf, size, ctypes.byref(out))
        self.expect("deSerializeFMUstate", st, ALL)
        if st == OK:
            self.states[out.value] = dict(self.states[h])

    def op_logging(self):
        s = self.s
        bad = self.rng.random() < 0.2
        cats = ["logNothing"] if bad else self.rng.choice([[], ["logEvents"], ["logAll", "logStatusError"]])
        st = self.call("setDebugLogging", s.setDebugLogging, self.rng.random() < 0.5, cats)
        if bad:
            return self.expect_error("setDebugLogging(unknown category)", st)
        self.expect("setDebugLogging", st, ALL)

    OPS = [
        ("op_setup", 3), ("op_enter", 4), ("op_exit", 4), ("op_step", 12), ("op_terminate", 2),
        ("op_reset", 2), ("op_get_real", 6), ("op_set_input", 4), ("op_set_param", 4),
        ("op_status", 2), ("op_get_state", 2), ("op_set_state", 2), ("op_free_state", 1),
        ("op_roundtrip_state", 1), ("op_logging", 1),
    ]

    NEXT = {INST: "op_set_param", INIT: "op_exit", STEP: "op_step", FAILED: "op_status", TERM: "op_reset", ERR: "op_reset"}

    def sequence(self, length):
        s = self.s
        RECORDER.clear()
        s.component = s.fmi2Instantiate(s.instanceName.encode(), 1, self.md.guid.encode(), b"", ctypes.byref(RECORDER.callbacks), 0, 0)
        if not s.component:
            self.fail(f"fmi2Instantiate failed: {RECORDER.messages}")
        self.m = Model()
        self.states = {}
        names, weights = zip(*self.OPS)
        for _ in range(length):
            # Mostly recover from errors, and mostly move the life cycle on, so sequences reach
            # stepping, falls and termination instead of idling in the error state.
            if self.m.state == ERR and self.rng.random() < 0.6:
                op = "op_reset"
            elif self.rng.random() < 0.35:
                op = self.NEXT[self.m.state]
            else:
                op = self.rng.choices(names, weights)[0]
            getattr(self, op)()
        s.fmi2FreeInstance(s.component)  # from whatever state the sequence ended in
        self.trace.clear()


def main():
    folder, seed, count = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    r = Runner(folder, seed)
    for _ in range(count):
        r.sequence(r.rng.randint(5, 40))
    print(json.dumps({"sequences": count, "statuses": {str(k): v for k, v in sorted(r.counts.items())}}))


if __name__ == "__main__":
    main()
