"""Model Exchange beyond simulate_fmu: with inputs that stay constant, CS (RK4) and ME (CVode)
must agree to the integrators' accuracy, both must reach the analytic new equilibrium, and the
directional derivatives must equal finite differences of the derivatives."""

import xml.etree.ElementTree as ET
from ctypes import c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model
from scipy.optimize import brentq

from conftest import DT, PLAUSIBLE, rms, road_signal


def test_constant_actuator_force_step_cs_and_me_agree_and_settle(fmu_path, version):
    """The equilibrium is found with actuator_force = 0; a constant 800 N from t0 lifts the body
    to Fs(s) + Fa = M2 g with the tire load unchanged (wheel back at 0)."""
    fa, stop = 800.0, 8.0
    t = np.array([0.0, stop])
    signal = road_signal(t, np.zeros(2), actuator_force=np.full(2, fa))
    names = ["body_pos", "wheel_pos", "body_accel", "wheel_accel"]
    common = dict(input=signal, output=names, output_interval=DT, stop_time=stop)
    cs = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", **common)
    me = simulate_fmu(str(fmu_path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10, **common)
    assert len(cs) == len(me)
    print()
    for name in names:
        rel = rms(me[name] - cs[name]) / rms(cs[name])
        print(f"{version} constant input, CS vs ME: rms({name} diff) / rms = {rel:.2e}")
        assert rel < 1e-5, name
    weight = PLAUSIBLE["m2"] * PLAUSIBLE["gravity"]
    c1, c2 = PLAUSIBLE["spring.c1"], PLAUSIBLE["spring.c2"]
    s0 = brentq(lambda s: c1 * s + c2 * s**3 - weight, 0, 1, xtol=1e-15)
    s1 = brentq(lambda s: c1 * s + c2 * s**3 + fa - weight, 0, 1, xtol=1e-15)
    for res in (cs, me):
        assert res["body_pos"][-1] == pytest.approx(s0 - s1, rel=1e-5)
        assert abs(res["wheel_pos"][-1]) < 1e-7


def me_instance(unzipdir):
    md = read_model_description(str(unzipdir))
    fmi3 = md.fmiVersion.startswith("3")
    cls = FMU3Model if fmi3 else FMU2Model
    fmu = cls(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.modelExchange.modelIdentifier,
              instanceName="me")
    if fmi3:
        fmu.instantiate(logMessage=lambda *a: None)
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        fmu.updateDiscreteStates()
    else:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    return md, fmi3, fmu


def test_directional_derivatives_equal_finite_differences(unzipdir):
    md, fmi3, fmu = me_instance(unzipdir)
    # FMI 3 spells the capability flag in the plural, which fmpy 0.3.32 does not read: check the XML
    xml = ET.parse(Path(unzipdir) / "modelDescription.xml").getroot().find("ModelExchange")
    assert xml.get("providesDirectionalDerivatives" if fmi3 else "providesDirectionalDerivative") == "true"
    der = [u.variable for u in md.derivatives]
    states = [v.derivative for v in der]
    assert [s.name for s in states] == ["wheel_pos", "wheel_vel", "body_pos", "body_vel",
                                        "actuator_applied_force", "top_mount_deflection"]
    v = {x.name: x for x in md.modelVariables}
    set_real = fmu.setFloat64 if fmi3 else fmu.setReal
    road_vr = v["road_height"].valueReference
    # an actuator with a lag: its applied force is the fifth state (tunable: set in Event Mode)
    fmu.enterEventMode()
    set_real([v["actuator.gain"].valueReference, v["actuator.lag"].valueReference,
              v["actuator_force"].valueReference, v["top_mount.stiffness"].valueReference],
             [-2.0, 0.025, 15.0, 3e5])
    fmu.enterContinuousTimeMode()
    n = len(states)

    def derivatives(x, q):
        set_real([road_vr], [q])
        fmu.setContinuousStates((c_double * n)(*x), n)
        dx = (c_double * n)()
        (fmu.getContinuousStateDerivatives if fmi3 else fmu.getDerivatives)(dx, n)
        return np.array(dx[:])

    # away from the damper's switch (sdot = v1 - v2 clearly non-zero)
    x0, q0 = np.array([0.004, 0.25, -0.006, -0.08, 12.0, 0.0004]), 0.003
    known = [s.valueReference for s in states] + [road_vr]
    unknown = [d.valueReference for d in der]
    # the lag's own law, independent of the FMU: lag * Fa' = gain * u - Fa
    assert derivatives(x0, q0)[4] == pytest.approx((-2.0 * 15.0 - 12.0) / 0.025, rel=1e-12)
    jac_fd = np.empty((n, n + 1))
    for j in range(n + 1):
        h = {4: 1e-3, 5: 1e-9}.get(j, 1e-7)  # a force state in N; the stiff mount's compression
        xp, xm = x0.copy(), x0.copy()
        qp = qm = q0
        if j < n:
            xp[j] += h
            xm[j] -= h
        else:
            qp, qm = q0 + h, q0 - h
        jac_fd[:, j] = (derivatives(xp, qp) - derivatives(xm, qm)) / (2 * h)
    derivatives(x0, q0)
    jac = np.empty((n, n + 1))
    for j in range(n + 1):
        seed = [0.0] * (n + 1)
        seed[j] = 1.0
        jac[:, j] = fmu.getDirectionalDerivative(unknown, known, seed)
    fmu.terminate()
    fmu.freeInstance()
    scale = np.maximum(np.abs(jac_fd), 1.0)
    assert np.all(np.abs(jac - jac_fd) / scale < 1e-5), f"AD\n{jac}\nfinite differences\n{jac_fd}"
    # structure: dz/dt = v exactly; the lag state decays at 1 / lag
    assert jac[0].tolist() == [0, 1, 0, 0, 0, 0, 0] and jac[2].tolist() == [0, 0, 0, 1, 0, 0, 0]
    assert jac[4, 4] == pytest.approx(-1 / 0.025, rel=1e-12)
