"""A ctypes harness calling the FMU library directly: wrong calls return fmi2Error or fmi2Discard with
a message to the logger and never crash the process; instances are independent; fmi2Reset and the
FMU state functions work."""

import ctypes
import math
import os
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

import pytest
from fmpy import extract, read_model_description

from conftest import fmu_path

OK, DISCARD, ERROR = 0, 2, 3
ME, CS = 0, 1

LOGGER = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", c_void_p), ("freeMemory", c_void_p),
                ("stepFinished", c_void_p), ("componentEnvironment", c_void_p)]


class Library:
    """The FMU's shared library with the prototypes of fmi2Functions.h and a logger that keeps every
    message."""

    def __init__(self, path, model):
        md = read_model_description(path)
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        directory = extract(path)
        ident = model.replace("-", "_")
        self.lib = ctypes.CDLL(os.path.join(directory, "binaries", "linux64", ident + ".so"))
        self.messages = []
        self.logger = LOGGER(lambda env, name, status, category, message: self.messages.append(
            (status, category.decode(), message.decode())))
        self.callbacks = Callbacks(self.logger, None, None, None, None)
        L = self.lib
        comp = c_void_p
        L.fmi2Instantiate.restype = c_void_p
        L.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks), c_int, c_int]
        L.fmi2FreeInstance.argtypes = [comp]
        L.fmi2FreeInstance.restype = None
        L.fmi2SetupExperiment.argtypes = [comp, c_int, c_double, c_double, c_int, c_double]
        for name in ["fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
                     "fmi2EnterEventMode", "fmi2EnterContinuousTimeMode", "fmi2CancelStep"]:
            getattr(L, name).argtypes = [comp]
        for name in ["fmi2GetReal", "fmi2SetReal"]:
            getattr(L, name).argtypes = [comp, POINTER(c_uint), c_size_t, POINTER(c_double)]
        L.fmi2GetInteger.argtypes = [comp, POINTER(c_uint), c_size_t, POINTER(c_int)]
        L.fmi2SetRealInputDerivatives.argtypes = [comp, POINTER(c_uint), c_size_t, POINTER(c_int), POINTER(c_double)]
        L.fmi2DoStep.argtypes = [comp, c_double, c_double, c_int]
        L.fmi2GetRealStatus.argtypes = [comp, c_int, POINTER(c_double)]
        L.fmi2GetBooleanStatus.argtypes = [comp, c_int, POINTER(c_int)]
        for name in ["fmi2SetContinuousStates", "fmi2GetContinuousStates", "fmi2GetDerivatives"]:
            getattr(L, name).argtypes = [comp, POINTER(c_double), c_size_t]
        L.fmi2SetTime.argtypes = [comp, c_double]
        L.fmi2GetFMUstate.argtypes = [comp, POINTER(c_void_p)]
        L.fmi2SetFMUstate.argtypes = [comp, c_void_p]
        L.fmi2FreeFMUstate.argtypes = [comp, POINTER(c_void_p)]
        L.fmi2SetDebugLogging.argtypes = [comp, c_int, c_size_t, POINTER(c_char_p)]

    def instantiate(self, kind=CS, guid=None, name=b"test"):
        guid = self.md.guid.encode() if guid is None else guid
        return self.lib.fmi2Instantiate(name, kind, guid, b"", byref(self.callbacks), 0, 0)

    def ready(self, kind=CS, **start):
        c = self.instantiate(kind)
        assert c
        for k, v in start.items():
            assert self.set(c, k, v) == OK
        assert self.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK
        assert self.lib.fmi2EnterInitializationMode(c) == OK
        assert self.lib.fmi2ExitInitializationMode(c) == OK
        return c

    def get(self, c, name):
        out = c_double(float("nan"))
        assert self.lib.fmi2GetReal(c, (c_uint * 1)(self.vr[name]), 1, byref(out)) == OK
        return out.value

    def set(self, c, name, value):
        return self.lib.fmi2SetReal(c, (c_uint * 1)(self.vr[name]), 1, (c_double * 1)(value))

    def ramp_step(self, c, t, h, slope):
        """zr along `slope`, set at t, then one communication step."""
        assert self.set(c, "zr", slope * t) == OK
        assert self.lib.fmi2SetRealInputDerivatives(c, (c_uint * 1)(self.vr["zr"]), 1, (c_int * 1)(1),
                                                     (c_double * 1)(slope)) == OK
        return self.lib.fmi2DoStep(c, t, h, 1)

    def last_message(self):
        assert self.messages, "no message reached the logger"
        return self.messages[-1]


@pytest.fixture
def lib(fmu_dir):
    return Library(fmu_path(fmu_dir, "mcpherson-paper"), "mcpherson-paper")


def test_a_null_component_is_an_error_everywhere(lib):
    L = lib.lib
    value = c_double(0.0)
    assert L.fmi2GetReal(None, (c_uint * 1)(1), 1, byref(value)) == ERROR
    assert L.fmi2SetReal(None, (c_uint * 1)(1), 1, byref(value)) == ERROR
    assert L.fmi2DoStep(None, 0.0, 1e-3, 1) == ERROR
    assert L.fmi2SetupExperiment(None, 0, 0.0, 0.0, 0, 0.0) == ERROR
    assert L.fmi2EnterInitializationMode(None) == ERROR
    assert L.fmi2GetDerivatives(None, (c_double * 4)(), 4) == ERROR
    assert L.fmi2Reset(None) == ERROR
    L.fmi2FreeInstance(None)


def test_instantiate_refuses_a_foreign_guid_and_null_arguments(lib):
    assert not lib.instantiate(guid=b"{00000000-0000-0000-0000-000000000000}")
    status, category, message = lib.last_message()
    assert status == ERROR and "GUID" in message
    assert not lib.instantiate(name=None)
    assert not lib.lib.fmi2Instantiate(b"x", CS, lib.md.guid.encode(), b"", None, 0, 0)
    assert not lib.instantiate(kind=7)


def test_unknown_value_references_and_null_arrays_are_errors(lib):
    c = lib.ready()
    out = (c_double * 2)()
    assert lib.lib.fmi2GetReal(c, (c_uint * 2)(1, 9999), 2, out) == ERROR
    assert "unknown value reference 9999" in lib.last_message()[2]
    assert lib.lib.fmi2SetReal(c, (c_uint * 1)(9999), 1, (c_double * 1)(1.0)) == ERROR
    assert lib.lib.fmi2GetReal(c, None, 1, out) == ERROR
    assert "NULL" in lib.last_message()[2]
    assert lib.lib.fmi2GetInteger(c, (c_uint * 1)(0), 1, (c_int * 1)()) == ERROR
    # Outputs are computed, never set.
    assert lib.set(c, "yc", 1.0) == ERROR
    lib.lib.fmi2FreeInstance(c)


def test_calls_in_the_wrong_state_are_errors_and_change_nothing(lib):
    c = lib.instantiate()
    assert lib.lib.fmi2DoStep(c, 0.0, 1e-3, 1) == ERROR
    assert "not allowed in instantiated" in lib.last_message()[2]
    assert lib.lib.fmi2ExitInitializationMode(c) == ERROR
    assert lib.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == OK
    assert lib.lib.fmi2EnterInitializationMode(c) == OK
    assert lib.lib.fmi2ExitInitializationMode(c) == OK
    # A Model Exchange function on a Co-Simulation instance.
    assert lib.lib.fmi2SetContinuousStates(c, (c_double * 4)(), 4) == ERROR
    assert "Model Exchange" in lib.last_message()[2]
    # States are set only before initialisation ends.
    assert lib.set(c, "zs", 0.1) == ERROR
    # A communication point that is not the FMU's time.
    assert lib.lib.fmi2DoStep(c, 5.0, 1e-3, 1) == ERROR
    assert lib.lib.fmi2DoStep(c, 0.0, 1e-3, 1) == OK
    assert lib.lib.fmi2Terminate(c) == OK
    assert lib.lib.fmi2DoStep(c, 1e-3, 1e-3, 1) == ERROR
    assert lib.lib.fmi2Terminate(c) == ERROR
    lib.lib.fmi2FreeInstance(c)


def test_non_finite_inputs_and_out_of_range_parameters_are_refused(lib):
    c = lib.ready()
    assert lib.set(c, "zr", 0.01) == OK
    for bad in (float("nan"), float("inf")):
        assert lib.set(c, "zr", bad) == ERROR
        assert "finite" in lib.last_message()[2]
    assert lib.get(c, "zr") == 0.01
    assert lib.lib.fmi2SetRealInputDerivatives(c, (c_uint * 1)(lib.vr["zr"]), 1, (c_int * 1)(1),
                                               (c_double * 1)(float("nan"))) == ERROR
    assert lib.lib.fmi2SetRealInputDerivatives(c, (c_uint * 1)(lib.vr["zr"]), 1, (c_int * 1)(2),
                                               (c_double * 1)(1.0)) == ERROR
    assert lib.set(c, "ms", -1.0) == ERROR
    assert "ms" in lib.last_message()[2]
    assert lib.get(c, "ms") == 439.4
    # A call with several values is all or nothing.
    vrs = (c_uint * 2)(lib.vr["ks"], lib.vr["zr"])
    assert lib.lib.fmi2SetReal(c, vrs, 2, (c_double * 2)(30000.0, float("nan"))) == ERROR
    assert lib.get(c, "ks") == 38404.0
    assert lib.lib.fmi2DoStep(c, 0.0, 1e-3, 1) == OK
    lib.lib.fmi2FreeInstance(c)


def test_a_pose_that_fails_is_a_discard_with_the_last_successful_time(fmu_dir):
    lib = Library(fmu_path(fmu_dir, "mcpherson-exact"), "mcpherson-exact")
    # Wheel travel far outside the declared domain of the exact model (|zu - zs| <= 0.2 m).
    c = lib.instantiate()
    assert lib.set(c, "zu", 0.5) == OK
    assert lib.lib.fmi2EnterInitializationMode(c) == OK
    assert lib.lib.fmi2ExitInitializationMode(c) == DISCARD
    assert "cannot be evaluated" in lib.last_message()[2]
    lib.lib.fmi2FreeInstance(c)
    # A road that drives the wheel out of the domain during a step.
    c = lib.ready()
    t, status = 0.0, OK
    while status == OK and t < 1.0:
        status = lib.ramp_step(c, t, 0.01, 100.0)
        t += 0.01
    assert status == DISCARD
    assert "failed" in lib.last_message()[2]
    last = c_double(-1.0)
    assert lib.lib.fmi2GetRealStatus(c, 2, byref(last)) == OK
    assert 0.0 < last.value < t
    terminated = c_int(0)
    assert lib.lib.fmi2GetBooleanStatus(c, 3, byref(terminated)) == OK and terminated.value == 1
    assert lib.lib.fmi2DoStep(c, last.value, 0.01, 1) == ERROR
    assert lib.lib.fmi2Terminate(c) == OK
    lib.lib.fmi2FreeInstance(c)


def test_instances_are_independent(lib):
    a = lib.ready(ks=30000.0)
    b = lib.ready()
    alone = lib.ready()
    for i in range(200):
        t = i * 1e-3
        assert lib.ramp_step(a, t, 1e-3, 0.5) == OK
        assert lib.ramp_step(b, t, 1e-3, -0.5) == OK
    for i in range(200):
        assert lib.ramp_step(alone, i * 1e-3, 1e-3, -0.5) == OK
    assert lib.get(b, "zu") == lib.get(alone, "zu")
    assert lib.get(a, "zu") > 0 > lib.get(b, "zu")
    assert lib.get(a, "ks") == 30000.0 and lib.get(b, "ks") == 38404.0
    for c in (a, b, alone):
        lib.lib.fmi2FreeInstance(c)


def test_instances_in_threads_give_the_runs_they_give_alone(lib):
    # ctypes releases the GIL during each call, so the two threads step their instances at once.
    import threading

    def run(c, slope, out):
        for i in range(2000):
            out.append(lib.ramp_step(c, i * 1e-3, 1e-3, slope))
        out.append(lib.get(c, "zu"))

    slopes = (0.4, -0.3)
    threaded = [[] for _ in slopes]
    instances = [lib.ready() for _ in slopes]
    threads = [threading.Thread(target=run, args=(c, s, out)) for c, s, out in zip(instances, slopes, threaded)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for c, slope, out in zip(instances, slopes, threaded):
        alone = []
        single = lib.ready()
        run(single, slope, alone)
        assert out == alone and set(out[:-1]) == {OK}
        lib.lib.fmi2FreeInstance(single)
        lib.lib.fmi2FreeInstance(c)


def test_fmu_states_and_reset_bring_an_instance_back(lib):
    c = lib.ready()
    for i in range(100):
        assert lib.ramp_step(c, i * 1e-3, 1e-3, 0.2) == OK
    state = c_void_p()
    assert lib.lib.fmi2GetFMUstate(c, byref(state)) == OK and state.value
    for i in range(100, 200):
        assert lib.ramp_step(c, i * 1e-3, 1e-3, 0.2) == OK
    first = (lib.get(c, "zs"), lib.get(c, "zu"), lib.get(c, "time"))
    assert lib.lib.fmi2SetFMUstate(c, state) == OK
    assert lib.get(c, "time") == pytest.approx(0.1)
    for i in range(100, 200):
        assert lib.ramp_step(c, i * 1e-3, 1e-3, 0.2) == OK
    assert (lib.get(c, "zs"), lib.get(c, "zu"), lib.get(c, "time")) == first
    assert lib.lib.fmi2FreeFMUstate(c, byref(state)) == OK and not state.value
    assert lib.lib.fmi2SetFMUstate(c, None) == ERROR
    assert lib.lib.fmi2Reset(c) == OK
    assert lib.get(c, "time") == 0.0 and lib.get(c, "zu") == 0.0
    assert lib.lib.fmi2DoStep(c, 0.0, 1e-3, 1) == ERROR  # back in the instantiated state
    lib.lib.fmi2FreeInstance(c)


def test_model_exchange_calls_check_their_sizes_and_values(lib):
    c = lib.ready(kind=ME)
    assert lib.lib.fmi2EnterContinuousTimeMode(c) == OK
    assert lib.lib.fmi2GetDerivatives(c, (c_double * 3)(), 3) == ERROR
    assert "4 states" in lib.last_message()[2]
    assert lib.lib.fmi2SetContinuousStates(c, (c_double * 4)(0.0, float("nan"), 0.0, 0.0), 4) == ERROR
    assert lib.lib.fmi2SetTime(c, float("inf")) == ERROR
    assert lib.lib.fmi2DoStep(c, 0.0, 1e-3, 1) == ERROR
    dx = (c_double * 4)()
    assert lib.lib.fmi2SetContinuousStates(c, (c_double * 4)(0.01, 0.0, 0.0, 0.0), 4) == OK
    assert lib.lib.fmi2GetDerivatives(c, dx, 4) == OK
    assert all(math.isfinite(v) for v in dx) and dx[2] < 0  # the spring pulls the raised body down
    categories = (c_char_p * 1)(b"nonsense")
    assert lib.lib.fmi2SetDebugLogging(c, 1, 1, categories) == ERROR
    lib.lib.fmi2FreeInstance(c)
