"""Both FMUs pass fmpy's validation and describe the variables of model.md."""

import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import OUTPUTS, REPO

PLATFORM_DIR = {"fmi2": "binaries/linux64/", "fmi3": "binaries/x86_64-linux/"}

TUNABLE = [
    "spring.c1", "spring.c2", "tire.c3", "tire.c4", "tire.c5",
    "damper.x1", "damper.x2", "damper.x3", "damper.x4", "damper.x5", "damper.x6", "damper.sigma_dz",
    "degradation.k1", "degradation.k2", "degradation.k3",
    "friction.force", "friction.v_eps", "bump_stop.gap", "bump_stop.stiffness",
    "tire.lift_off", "tire.damping", "payload.mass", "actuator.gain", "actuator.lag",
    "top_mount.stiffness", "top_mount.damping", "correction.susp_d2", "correction.susp_d3",
    "correction.susp_v2", "correction.susp_v3", "correction.susp_dv", "correction.tire_d2",
    "correction.tire_d3", "correction.susp_vc", "correction.susp_kc", "correction.susp_kr",
]
FIXED = ["m1", "m2", "gravity", "damper.tanh_mode", "solver.step"]
INPUTS = ["road_height", "road_velocity", "actuator_force"]


def test_validate_fmu_reports_no_problem(fmu_path):
    problems = validate_fmu(str(fmu_path))
    assert problems == [], "\n".join(problems)


def test_model_description_has_the_variables_of_model_md(fmu_path, version):
    md = read_model_description(str(fmu_path), validate=True)
    assert md.fmiVersion.startswith(version[-1])
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "QuarterCar"
    v = {x.name: x for x in md.modelVariables}
    for name in OUTPUTS:
        assert v[name].causality == "output", name
        assert v[name].unit, f"{name} has no unit"
    for name in INPUTS:
        assert v[name].causality == "input", name
        assert float(v[name].start) == 0.0, name
    for name in TUNABLE:
        assert v[name].causality == "parameter" and v[name].variability == "tunable", name
    for name in FIXED:
        assert v[name].causality == "parameter" and v[name].variability == "fixed", name
    assert v["tire.lift_off"].type == "Boolean"
    assert v["damper.tanh_mode"].type == ("Int32" if version == "fmi3" else "Integer")
    # wheel and body positions and velocities, the actuator lag's applied force (model.md) and
    # the top mount's compression
    assert md.numberOfContinuousStates == 6
    assert v["actuator_applied_force"].causality == "local"
    assert v["top_mount_deflection"].causality == "local"
    assert md.numberOfEventIndicators == 0
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 10.24, 0.001)
    # units with base-unit exponents (m/s2 is m^1 s^-2)
    units = {u.name: u for u in md.unitDefinitions}
    acc = units[v["body_accel"].unit]
    assert (acc.baseUnit.m, acc.baseUnit.s) == (1, -2)
    # display units engineers expect
    g = {d.name: d for d in acc.displayUnits}["g"]
    assert abs(float(g.factor) - 1 / 9.80665) < 1e-12
    mm = {d.name: d for d in units[v["body_pos"].unit].displayUnits}["mm"]
    assert float(mm.factor) == 1000.0


def test_fmu_archive_layout(fmu_path, version):
    with zipfile.ZipFile(fmu_path) as z:
        names = z.namelist()
    assert "modelDescription.xml" in names
    assert PLATFORM_DIR[version] + "QuarterCar.so" in names, names
    assert "documentation/index.html" in names, names
    assert not any("\\" in n for n in names)


def test_fmi3_description_in_the_fmu_is_the_committed_one(fmu3_path):
    committed = REPO / "modelDescription.xml"
    if not committed.exists():
        pytest.fail("modelDescription.xml is not committed at the repository root")
    with zipfile.ZipFile(fmu3_path) as z:
        packaged = z.read("modelDescription.xml")
    assert packaged == committed.read_bytes()
