"""Illegal call sequences, unknown value references, NaN inputs, non-physical parameters and a
diverging state: each returns an error status with a message through the logger callback, and the
process survives (each scenario runs in its own Python process, so a crash shows as a failure of
that scenario only), a Reset instance simulates again, and so does a fresh instance."""

import json

import pytest

from conftest import run_python

SCENARIOS = r"""
import json, math, sys
import numpy as np
from conftest import Slave, OUTPUTS

unzipdir, scenario = sys.argv[1], sys.argv[2]
s = Slave(unzipdir, name="victim")
st = {}

def call(label, fn, *args, **kwargs):
    st[label] = s.status_of(fn, *args, **kwargs)

def steps(slave, n=20, t0=0.0):
    for k in range(n):
        slave.do_step(t0 + k * 1e-3, 1e-3)
    return slave.get(OUTPUTS)

def init_ok(slave, start=None):
    slave.initialize(start or {})

if scenario == "step_before_init":
    call("doStep", s.do_step, 0.0, 1e-3)
elif scenario == "fixed_parameter_after_init":
    init_ok(s)
    call("set m1", s.set, {"m1": 30.0})
    call("set gravity", s.set, {"gravity": 9.0})
elif scenario == "exit_initialization_twice":
    init_ok(s)
    call("exitInitializationMode", s.fmu.exitInitializationMode)
elif scenario == "unknown_value_reference":
    init_ok(s)
    call("get vr 9999", s.get_real, [9999])
    call("set vr 9999", s.set_real, [9999], [1.0])
elif scenario == "set_output":
    init_ok(s)
    call("set body_pos", s.set, {"body_pos": 0.1})
elif scenario == "nan_input":
    init_ok(s)
    steps(s, 5)
    call("set road_height nan", s.set, {"road_height": float("nan")})
elif scenario == "nan_parameter":
    init_ok(s)
    call("set spring.c1 nan", s.set, {"spring.c1": float("nan")})
elif scenario == "negative_step":
    init_ok(s)
    call("doStep h<0", s.do_step, 0.0, -1e-3)
elif scenario == "negative_mass":
    # refused when set, or at the latest by exitInitializationMode
    call("setupExperiment", s.fmu.setupExperiment, startTime=0.0) if not s.fmi3 else None
    call("set m1", s.set, {"m1": -1.0})
    if s.fmi3:
        call("enterInitializationMode", s.fmu.enterInitializationMode, startTime=0.0)
    else:
        call("enterInitializationMode", s.fmu.enterInitializationMode)
    call("exitInitializationMode", s.fmu.exitInitializationMode)
elif scenario == "no_static_equilibrium":
    if not s.fmi3:
        call("setupExperiment", s.fmu.setupExperiment, startTime=0.0)
    call("set tire", s.set, {"tire.c3": -1e5, "tire.c4": 0.0, "tire.c5": 0.0})
    if s.fmi3:
        call("enterInitializationMode", s.fmu.enterInitializationMode, startTime=0.0)
    else:
        call("enterInitializationMode", s.fmu.enterInitializationMode)
    call("exitInitializationMode", s.fmu.exitInitializationMode)
elif scenario == "diverging_state":
    # a damper that pushes with the motion (negative slopes) feeds the wheel hop until the wheel
    # leaves the road by a metre (a stiff one no longer diverges: RK4 takes the substeps it needs)
    init_ok(s, {"damper.x2": -5000.0, "damper.x3": -5000.0})
    s.set({"road_height": 0.01})
    for k in range(2000):
        status = s.status_of(s.do_step, k * 1e-3, 1e-3)
        if status:
            break
    st["doStep diverging"] = status
    st["diverged at step"] = k
    outs = s.get(OUTPUTS)
    st["outputs finite after divergence"] = int(all(math.isfinite(v) for v in outs))
    call("doStep after divergence", s.do_step, (k + 1) * 1e-3, 1e-3)
elif scenario == "subnormal_mass":
    # 5e-324 kg is > 0 but far below the declared minimum: it used to initialize, wheel_accel -inf
    call("set m1 5e-324", s.set, {"m1": 5e-324})
    init_ok(s)
    outs = s.get(OUTPUTS)
    st["m1 after refusal"] = s.get(["m1"])[0]
    st["outputs finite"] = int(all(math.isfinite(v) for v in outs))
elif scenario == "huge_inputs":
    init_ok(s)
    steps(s, 5)
    call("set road_height 1e300", s.set, {"road_height": 1e300})
    call("set actuator_force -1e300", s.set, {"actuator_force": -1e300})
    outs = steps(s, 5, 5e-3)
    st["outputs finite"] = int(all(math.isfinite(v) for v in outs))
elif scenario == "solver_step_minimum":
    import time
    call("set solver.step 1e-9", s.set, {"solver.step": 1e-9})
    declared = {v.name: v for v in s.md.modelVariables}
    minimum = float(declared["solver.step"].min)
    init_ok(s, {"solver.step": minimum})
    s.set({"road_height": 0.01})
    start = time.perf_counter()
    st["doStep h = 1 at the minimum"] = s.status_of(s.do_step, 0.0, 1.0)
    st["seconds"] = time.perf_counter() - start
    st["minimum"] = minimum
else:
    raise SystemExit(f"unknown scenario {scenario}")

report = {"status": st, "errors": s.errors(), "messages": s.messages}

# the instance recovers through Reset ...
s.messages.clear()
report["reset"] = s.status_of(s.reset)
try:
    init_ok(s)
    report["after_reset"] = all(math.isfinite(v) for v in steps(s))
except Exception as e:
    report["after_reset"] = repr(e)
report["reset_messages"] = s.errors()
s.free()

# ... and a fresh instance in the same process simulates normally
fresh = Slave(unzipdir, name="fresh")
init_ok(fresh)
out = steps(fresh, 100)
report["fresh_ok"] = all(math.isfinite(v) for v in out) and not fresh.errors()
fresh.free()
print(json.dumps(report))
"""

ERROR = 3

# scenario -> (calls that must return Error, words one of the error messages must contain)
EXPECT = {
    "step_before_init": (["doStep"], []),
    "fixed_parameter_after_init": (["set m1", "set gravity"], ["m1"]),
    "exit_initialization_twice": (["exitInitializationMode"], []),
    "unknown_value_reference": (["get vr 9999", "set vr 9999"], ["9999"]),
    "set_output": (["set body_pos"], []),
    "nan_input": (["set road_height nan"], ["road_height"]),
    "nan_parameter": (["set spring.c1 nan"], []),
    "negative_step": (["doStep h<0"], []),
    "negative_mass": ([], ["m1"]),
    "no_static_equilibrium": (["exitInitializationMode"], ["equilibrium"]),
    "diverging_state": (["doStep diverging", "doStep after divergence"], []),
    "subnormal_mass": (["set m1 5e-324"], ["m1", "minimum 0.01 kg"]),
    "huge_inputs": (["set road_height 1e300", "set actuator_force -1e300"], ["road_height", "actuator_force", "maximum", "minimum"]),
    "solver_step_minimum": (["set solver.step 1e-9"], ["solver.step", "minimum"]),
}


@pytest.mark.parametrize("scenario", list(EXPECT))
def test_error_returns_status_logs_and_process_survives(unzipdir, scenario):
    proc = run_python(SCENARIOS, unzipdir, scenario)
    assert proc.returncode == 0, (
        f"the process did not survive '{scenario}' (exit {proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    )
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    status, errors = report["status"], report["errors"]
    must_fail, words = EXPECT[scenario]
    for label in must_fail:
        assert status[label] == ERROR, f"{label}: status {status[label]}, expected Error (3); log: {report['messages']}"
    if scenario == "negative_mass":
        # -1 kg refused when set or at exitInitializationMode, never accepted
        assert ERROR in (status["set m1"], status["exitInitializationMode"]), status
    assert errors, f"no Error message reached the logger callback; all messages: {report['messages']}"
    assert all(text.strip() for _, _, text in errors), "an empty error message"
    text = " ".join(t for _, _, t in errors).lower()
    for w in words:
        assert w.lower() in text, f"the error message does not mention '{w}': {errors}"
    if scenario == "diverging_state":
        assert status["outputs finite after divergence"] == 1, "outputs after divergence are not finite"
    if scenario in ("subnormal_mass", "huge_inputs"):
        assert status["outputs finite"] == 1, "outputs after the refused values are not finite"
    if scenario == "subnormal_mass":
        assert status["m1 after refusal"] == 27.5, "the refused mass was applied"
    if scenario == "solver_step_minimum":
        # a hang guard, not a speed test: 1e-9 s took minutes for one simulated second
        assert status["minimum"] == 1e-6, status
        assert status["doStep h = 1 at the minimum"] == 0, report["messages"]
        assert status["seconds"] < 5.0, status
    assert report["reset"] == 0, f"Reset after the error returned {report['reset']}"
    assert report["after_reset"] is True, f"simulating after Reset: {report['after_reset']} {report['reset_messages']}"
    assert report["fresh_ok"] is True, "a fresh instance did not simulate after the error"


ZERO_LENGTH = r"""
import json, sys
from ctypes import c_uint32, c_double, POINTER, cast
from conftest import Slave
s = Slave(sys.argv[1])
s.initialize({})
f = s.fmu
get = f.fmi3GetFloat64 if s.fmi3 else f.fmi2GetReal
vr, val = (c_uint32 * 0)(), (c_double * 0)()
res = {}
res["empty arrays"] = s.status_of(get, f.component, vr, 0, val, 0) if s.fmi3 else s.status_of(get, f.component, vr, 0, val)
null_vr, null_val = cast(None, POINTER(c_uint32)), cast(None, POINTER(c_double))
res["NULL arrays, n = 0"] = (s.status_of(get, f.component, null_vr, 0, null_val, 0) if s.fmi3
                             else s.status_of(get, f.component, null_vr, 0, null_val))
res["messages"] = s.errors()
s.free()
print(json.dumps(res))
"""


def test_zero_length_value_arrays_are_fine(unzipdir):
    proc = run_python(ZERO_LENGTH, unzipdir)
    assert proc.returncode == 0, proc.stderr[-4000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["empty arrays"] == 0 and res["NULL arrays, n = 0"] == 0, res
