"""The hot path counts no references (blfquad/compiled.py): every compiled function of the control and plant
steps is declared ``_nrt=False``, except the few that allocate, which keep NRT and run once per flight."""

from __future__ import annotations

import importlib

import numpy as np
from numba import njit
from numba.core.registry import CPUDispatcher

from blfquad.compiled import counts_references, hot

HOT_MODULES = [
    "blfquad.control.boundary",
    "blfquad.control.command_filter",
    "blfquad.control.common",
    "blfquad.control.extraction",
    "blfquad.control.fls_pid",
    "blfquad.control.ftaqc",
    "blfquad.control.ftaqc_lag",
    "blfquad.control.fuzzy",
    "blfquad.control.pid",
    "blfquad.control.quantizer",
    "blfquad.control.rbf",
    "blfquad.control.se3",
    "blfquad.plant.attitude",
    "blfquad.plant.dynamics",
    "blfquad.plant.estimation",
    "blfquad.plant.mixing",
    "blfquad.plant.native",
    "blfquad.plant.sensing",
    "blfquad.scenarios.disturbance",
    "blfquad.scenarios.reference",
    "blfquad.simulation.engine",
]
# these allocate (numba would refuse to compile them without NRT); none runs per step
ALLOCATING = {
    "blfquad.control.quantizer": {"quantizer_init"},
    "blfquad.control.boundary": {"boundary_init", "transition_coeffs", "transition_min_bound"},
    "blfquad.control.fuzzy": {"fuzzy_infer", "fuzzy_gains"},
    "blfquad.simulation.engine": {"plant_loop", "_new_scratch"},  # _new_scratch: once a flight
}


def _dispatchers(module_name: str) -> dict[str, CPUDispatcher]:
    mod = importlib.import_module(module_name)
    return {
        name: obj
        for name, obj in vars(mod).items()
        if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == module_name
    }


def test_every_compiled_function_of_the_hot_path_counts_no_references_except_the_allocating_ones():
    seen = 0
    for module_name in HOT_MODULES:
        allocating = ALLOCATING.get(module_name, set())
        found = _dispatchers(module_name)
        assert allocating <= set(found), f"{module_name}: {sorted(allocating - set(found))} are gone: update the list"
        for name, dispatcher in found.items():
            seen += 1
            if name in allocating:
                assert counts_references(dispatcher), f"{module_name}.{name} allocates: it needs NRT"
            else:
                assert not counts_references(dispatcher), f"{module_name}.{name}: declare it @hot (blfquad/compiled.py)"
    assert seen > 80  # the modules were searched (about 90 functions)


def test_the_built_in_engines_loops_count_no_references_and_a_users_step_keeps_its_own_choice():
    from blfquad.control.registry import SPECS
    from blfquad.simulation import engine as en

    for name, spec in SPECS.items():
        loop = en.closed_loop(en.CONTROLLER_IDS[name]).py_func.__globals__["_fly"]
        assert not counts_references(spec.step) and not counts_references(loop), name

    @njit
    def allocating_step(t, meas, ref, cp, cs, out):  # a user's step that allocates: legal, and kept working
        tmp = np.zeros(4)
        out[:4] = tmp

    assert counts_references(allocating_step)


def _a_step_of_the_boundary(nrt: bool):
    """A loop over the inlined hot leaf ``boundary_step_at`` (12 calls a sample, as a control step makes)."""
    from blfquad.control.boundary import BP_MU0, BP_MUE, BP_SCALE, BP_SIZE, BP_TC, BS_SIZE, boundary_step_at

    def loop(p, s, n):
        acc = 0.0
        for k in range(n):
            for i in range(12):
                a, b = boundary_step_at(k * 1e-3, 0.1, p, 0, s, i * BS_SIZE)
                acc += a + b
        return acc

    fn = njit(error_model="numpy", _nrt=nrt)(loop)
    p = np.zeros(BP_SIZE)
    p[BP_TC], p[BP_MU0], p[BP_MUE], p[BP_SCALE] = 3.0, 0.8, 0.7, 1.0
    s = np.zeros(12 * BS_SIZE)
    fn(p, s, 10)
    return "\n".join(fn.inspect_llvm().values())


def test_without_nrt_an_inlined_hot_call_makes_no_reference_count_calls_with_nrt_it_does():
    assert "NRT_incref" in _a_step_of_the_boundary(nrt=True)  # the cost blfquad/compiled.py removes
    assert "NRT_incref" not in _a_step_of_the_boundary(nrt=False)
    assert "NRT_decref" not in _a_step_of_the_boundary(nrt=False)


def test_hot_is_njit_with_the_hot_options():
    @hot(inline="always")
    def f(x):
        return x + 1.0

    assert f.targetoptions["_nrt"] is False and type(f._cache).__name__ == "FunctionCache"  # cached on disk
    assert f.targetoptions["error_model"] == "numpy" and f.targetoptions["inline"] == "always"
    assert f(1.0) == 2.0
