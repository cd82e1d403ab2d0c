"""fmpy's simulate_fmu in Co-Simulation and Model Exchange, against each other and against the
native simulator (`qcar simulate`) for the same held input."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import DT, OUTPUTS, as_matrix, make_road, rms, road_signal, run_native

# Every optional effect of model.md switched on, wear, and a tuned damper: the FMU's start values
# and the native simulator's parameter file must mean the same model.
EFFECTS = {
    "degradation.k1": 0.95,
    "degradation.k2": 0.83,
    "degradation.k3": 0.9,
    "friction.force": 40.0,
    "friction.v_eps": 0.01,
    "bump_stop.gap": 0.008,
    "bump_stop.stiffness": 2.0e5,
    "tire.damping": 150.0,
    "tire.lift_off": 1,
    "payload.mass": 80.0,
    "damper.x1": 5.0,
    "spring.c2": 2.0e6,
}


def simulate_cs(fmu_path, signal, start_values=None):
    return simulate_fmu(
        str(fmu_path),
        fmi_type="CoSimulation",
        start_values=start_values or {},
        input=signal,
        output=OUTPUTS,
        output_interval=DT,
        stop_time=float(signal["time"][-1]),
    )


def test_cs_and_me_agree_on_a_1khz_road(fmu_path, version):
    road = make_road(6.0)
    stop = float(road["time"][-1])
    cs = simulate_cs(fmu_path, road)
    me = simulate_fmu(
        str(fmu_path),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-8,
        input=road,
        output=OUTPUTS,
        output_interval=DT,
        stop_time=stop,
    )
    assert len(cs) == len(road), "CS: one row after initialization and one per step"
    assert np.array_equal(cs["time"], road["time"])
    assert len(me) == len(cs) and np.allclose(me["time"], cs["time"], rtol=0, atol=1e-12)
    for result in (cs, me):
        assert np.all(np.isfinite(as_matrix(result)))
    assert rms(cs["body_accel"]) > 0.1, "the road must excite the body"
    print()
    for name in ("body_pos", "body_accel"):
        rel = rms(me[name] - cs[name]) / rms(cs[name])
        print(f"{version} CS vs ME (CVode rtol 1e-8): rms({name} diff) / rms = {rel:.3e}")
        assert rel < 0.01, f"{name}: CS and ME differ by {rel:.2%} rms"


@pytest.mark.parametrize("params", ["plausible", "effects", "paper-table1"])
def test_cs_equals_native_simulator(fmu_path, version, params, tmp_path, qcar_bin):
    road = make_road(5.0, seed=3)
    t, q = road["time"], road["road_height"]
    if params == "effects":
        # every input: road velocity (feeds tire damping) and an actuator force
        qdot = np.gradient(q, DT)
        fa = 150.0 * np.sin(2 * np.pi * 1.3 * t) * (t > 0.5)
        signal = road_signal(t, q, road_velocity=qdot, actuator_force=fa)
        start_values, native_params = EFFECTS, EFFECTS
    elif params == "paper-table1":
        # the literal table (nearly undamped, cubic tanh); a gentle road keeps it in range
        signal = make_road(5.0, seed=3, rms=0.002)
        start_values = {
            "tire.c3": 5000.0, "tire.c4": 500000.0, "tire.c5": 500000.0,
            "damper.x1": 20.25, "damper.x2": 0.008, "damper.x3": 0.02, "damper.x4": -9.51,
            "damper.x5": -2.091, "damper.x6": 0.0015, "damper.tanh_mode": 1,
        }
        native_params = "paper-table1"
    else:
        signal, start_values, native_params = road, {}, "plausible"
    cs = simulate_cs(fmu_path, signal, start_values)
    native = run_native(signal, native_params, tmp_path)
    assert list(native.dtype.names) == ["time", *OUTPUTS]
    assert len(native) == len(cs) == len(signal)
    assert np.array_equal(native["time"], cs["time"])
    worst = 0.0
    for name in OUTPUTS:
        scale = rms(native[name])
        assert scale > 0, f"{name} is identically 0"
        err = float(np.max(np.abs(cs[name] - native[name]))) / scale
        worst = max(worst, err)
        assert err <= 1e-12, f"{name}: max |CS - native| / rms(native) = {err:.3e}"
    print(f"\n{version} {params}: worst max|CS - native| / rms(native) over all outputs = {worst:.3e}")
