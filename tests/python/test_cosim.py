"""The quarter car inside a co-simulation, with the SkyhookController FMU closing the loop
through its `actuator_force` input (`cosim/SystemStructure.ssd`, packed by fmu-build into
`QuarterCarSkyhook-fmi{2,3}.ssp`; the runners are `scripts/cosim.py`'s), on a 5 s ISO 8608 class C
road at 20 m/s:

- the controller FMUs pass fmpy's `validate_fmu` and `fmutool -check`, and compute their law
  (checked against the formula written here, at random points and in saturation);
- libcosim (FMI 2, from the archive) and fmu_manipulation_toolbox containers run by fmpy (FMI 2
  and 3, parallel and sequential scheduling) compute exactly the discrete closed loop that the
  native simulator (`qcar simulate --controller skyhook`, another implementation of the law on
  the project's core) computes with the same coupling and step: rms difference <= 1e-9;
- against the native continuous-limit reference (64 control steps per road sample), their
  coupling error is a few per cent at most and halves (ratio <= 0.5) when the step halves from
  1 ms to 0.5 ms;
- with the controller's gains at 0 (passive), each co-simulation equals the bare QuarterCar
  FMU run by fmpy to 1e-9; with c_sky the body acceleration falls (the sign damps the body);
- the archive holds the committed description; the container made from the `.ssp` itself equals
  the one made from the generated description; bad controller options of `qcar simulate` are
  refused in one line with exit status 2 and nothing written.

Every co-simulation and FMU run goes to a fresh Python process (`isolated`): after ecospy has
run an FMU in a process (tests/python/test_ecospy.py), libcosim and the containers crash there.
"""

from __future__ import annotations

import io
import pickle
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import REPO, QCAR_BIN, rms

sys.path.insert(0, str(REPO / "scripts"))
import cosim  # noqa: E402

TOLERANCE_SAME = 1e-9  # a co-simulation against the native loop with the same scheme
TOLERANCE_PASSIVE = 1e-9  # a passive co-simulation against the bare FMU
MAX_COUPLING_ERROR = 0.05  # rms error / rms of the continuous-limit reference, at 1 ms
STEPS = cosim.STEPS  # 1 ms and 0.5 ms
CONTROLLER_FMUS = {v: cosim.FMU_DIR / f"SkyhookController-fmi{v}.fmu" for v in (2, 3)}

# (label, coupling scheme, how to run it at a step)
TOOLS = {
    "libcosim FMI 2": "jacobi",
    "fmucontainer FMI 2": "jacobi",
    "fmucontainer FMI 2 sequential": "gauss-seidel",
    "fmucontainer FMI 3": "jacobi",
    "fmucontainer FMI 3 sequential": "gauss-seidel",
}
REPORT = {}  # printed at the end of the module


def require(path: Path) -> Path:
    if not path.exists():
        pytest.fail(f"{path} not found: run `bash scripts/test.sh` (it builds it)", pytrace=False)
    return path


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    for v in (2, 3):
        require(cosim.ssp_path(v))
        require(CONTROLLER_FMUS[v])
    require(QCAR_BIN)
    return tmp_path_factory.mktemp("cosim")


@pytest.fixture(scope="module")
def road(work):
    return cosim.make_road(work / "roadC.csv", "C", 20.0, 5.0, seed=3)


CHILD = """
import pickle, sys
sys.path.insert(0, sys.argv[3])
import cosim
name, args, kwargs = pickle.loads(open(sys.argv[1], "rb").read())
open(sys.argv[2], "wb").write(pickle.dumps(getattr(cosim, name)(*args, **kwargs)))
"""


def isolated(name: str, *args, **kwargs):
    """`cosim.<name>(*args, **kwargs)` in a fresh Python process: the co-simulation tools load
    FMU binaries and C++ runtimes into their process, and a tool that another test ran in this
    process before (ecospy) can leave symbols behind that crash them."""
    with tempfile.TemporaryDirectory() as tmp:
        call, result = Path(tmp) / "call.pickle", Path(tmp) / "result.pickle"
        call.write_bytes(pickle.dumps((name, args, kwargs)))
        proc = subprocess.run([sys.executable, "-c", CHILD, str(call), str(result), str(REPO / "scripts")],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0 and result.exists(), (
            f"cosim.{name} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        return pickle.loads(result.read_bytes())


def run_tool(label: str, road, step: float, work: Path, start=None):
    if label.startswith("libcosim"):
        return isolated("run_libcosim", cosim.ssp_path(2), road, step, start)
    version = 3 if "FMI 3" in label else 2
    sequential = label.endswith("sequential")
    tag = f"{label.replace(' ', '_')}-{step * 1e6:.0f}us-{'passive' if start else 'skyhook'}"
    return isolated("run_system_in_container", cosim.ssp_path(version), version, work / tag, road, step,
                    sequential, start)


@pytest.fixture(scope="module")
def runs(work, road):
    """Every tool at both steps, skyhook at the FMU's default gains."""
    return {(label, step): run_tool(label, road, step, work) for label in TOOLS for step in STEPS}


@pytest.fixture(scope="module")
def reference(work, road):
    return cosim.run_native(road, work / "native", coupling="gauss-seidel", substeps=cosim.REFERENCE_SUBSTEPS)


# ------------------------------------------------------------------------- the controller FMU

@pytest.mark.parametrize("version", [2, 3])
def test_the_controller_fmus_pass_validate_fmu_and_fmutool_check(version):
    fmu = require(CONTROLLER_FMUS[version])
    assert validate_fmu(str(fmu)) == [], validate_fmu(str(fmu))
    tool = Path(sys.executable).parent / "fmutool"
    proc = subprocess.run([str(tool), "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "ERROR" not in log, log
    assert f"compliant with FMI-{version}.0" in log, log


@pytest.mark.parametrize("version", [2, 3])
def test_the_controller_fmu_computes_its_law(version, tmp_path):
    """actuator_force = clamp(-c_sky*body_vel + c_ground*wheel_vel, -force.max, force.max) at
    random inputs and gains, set between steps (the gains are tunable)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    fmu = require(CONTROLLER_FMUS[version])
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu), str(tmp_path / "unzip"))
    cls = FMU3Slave if version == 3 else FMU2Slave
    slave = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="controller")
    slave.instantiate()
    if version == 3:
        slave.enterInitializationMode(startTime=0.0)
    else:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    slave.exitInitializationMode()
    get = slave.getFloat64 if version == 3 else slave.getReal
    put = slave.setFloat64 if version == 3 else slave.setReal
    rng = np.random.default_rng(7)
    t = 0.0
    for k in range(200):
        c_sky, c_ground = rng.uniform(0, 5000, 2)
        force_max = rng.choice([100.0, 1e4])
        body_vel, wheel_vel = rng.normal(0, 0.3, 2)
        put([vr["c_sky"], vr["c_ground"], vr["force.max"], vr["body_vel"], vr["wheel_vel"]],
            [c_sky, c_ground, force_max, body_vel, wheel_vel])
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=1e-3)
        t += 1e-3
        (force,) = get([vr["actuator_force"]])
        expected = float(np.clip(-c_sky * body_vel + c_ground * wheel_vel, -force_max, force_max))
        assert force == pytest.approx(expected, rel=1e-15, abs=1e-12), (k, c_sky, c_ground, body_vel, wheel_vel)
    slave.terminate()
    slave.freeInstance()


def test_the_native_defaults_are_the_controller_fmus_start_values(work, road):
    """`qcar simulate --controller skyhook` without gains runs the FMU's start values."""
    for version in (2, 3):
        md = read_model_description(str(require(CONTROLLER_FMUS[version])))
        start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
        assert start == {"c_sky": 2500.0, "c_ground": 0.0, "force.max": 2000.0}
    default = cosim.run_native(road, work / "defaults")
    explicit = cosim.run_native(road, work / "explicit", c_sky=2500.0, c_ground=0.0, force_max=2000.0)
    for name in cosim.SIGNALS:
        np.testing.assert_array_equal(default[name], explicit[name])


# -------------------------------------------------------------------- the co-simulations

@pytest.mark.parametrize("label", list(TOOLS))
def test_each_cosimulation_computes_the_native_closed_loop_of_its_scheme(label, runs, road, work):
    coupling = TOOLS[label]
    for step in STEPS:
        got = runs[(label, step)]
        same = cosim.run_native(road, work / "native", coupling=coupling, substeps=road.steps_per_sample(step))
        assert np.all(np.isfinite(got["body_accel"]))
        for name in ("body_accel", "susp_travel", "tire_force", "actuator_force"):
            err = cosim.relative_error(got, same, name)
            REPORT[(label, step, "same", name)] = err
            assert err <= TOLERANCE_SAME, f"{label} at {step} s, {name}: {err:.2e} against native {coupling}"
        # the actuator force really acts (not a passive run that happens to agree)
        assert rms(got["actuator_force"]) > 10.0


@pytest.mark.parametrize("label", list(TOOLS))
def test_the_coupling_error_halves_when_the_step_halves(label, runs, reference):
    errors = {}
    for step in STEPS:
        for name in cosim.COMPARED:
            errors[(step, name)] = cosim.relative_error(runs[(label, step)], reference, name)
            REPORT[(label, step, "coupling", name)] = errors[(step, name)]
    for name in cosim.COMPARED:
        coarse, fine = errors[(STEPS[0], name)], errors[(STEPS[1], name)]
        assert 1e-4 < coarse <= MAX_COUPLING_ERROR, f"{label} {name}: coupling error {coarse:.2e} at 1 ms"
        ratio = fine / coarse
        REPORT[(label, "ratio", name)] = ratio
        assert ratio <= 0.5, f"{label} {name}: {coarse:.3e} at 1 ms, {fine:.3e} at 0.5 ms (ratio {ratio:.3f})"


def test_jacobi_lags_more_than_gauss_seidel(runs, reference):
    """Parallel stepping holds a force one step older: its coupling error is larger."""
    for version in (2, 3):
        for step in STEPS:
            par = cosim.relative_error(runs[(f"fmucontainer FMI {version}", step)], reference, "body_accel")
            seq = cosim.relative_error(runs[(f"fmucontainer FMI {version} sequential", step)], reference, "body_accel")
            assert par > 1.5 * seq, (version, step, par, seq)


@pytest.mark.parametrize("label", ["libcosim FMI 2", "fmucontainer FMI 2", "fmucontainer FMI 3 sequential"])
def test_a_passive_cosimulation_is_the_bare_fmu(label, road, work, runs):
    """Gains 0: the co-simulation must reproduce fmpy on the QuarterCar FMU alone; with c_sky the
    body acceleration is lower (the law's sign damps the body)."""
    version = 3 if "FMI 3" in label else 2
    step = STEPS[0]
    passive = run_tool(label, road, step, work, start=cosim.PASSIVE)
    bare = isolated("run_bare_fmu", version, road, step)
    assert np.all(passive["actuator_force"] == 0.0)
    for name in ("body_accel", "wheel_accel", "susp_travel", "tire_force"):
        err = cosim.relative_error(passive, bare, name)
        REPORT[(label, "passive", name)] = err
        assert err <= TOLERANCE_PASSIVE, f"{label} passive vs bare FMU, {name}: {err:.2e}"
    active = runs[(label, step)]
    ratio = rms(active["body_accel"]) / rms(passive["body_accel"])
    REPORT[(label, "skyhook/passive rms body_accel")] = ratio
    assert ratio < 0.97, f"skyhook does not damp the body: rms body_accel ratio {ratio:.3f}"


# ------------------------------------------------------------------------ the description

def test_the_archives_hold_the_committed_description_and_what_it_binds():
    committed = (REPO / "cosim" / "SystemStructure.ssd").read_bytes()
    for version in (2, 3):
        with zipfile.ZipFile(cosim.ssp_path(version)) as z:
            assert z.read("SystemStructure.ssd") == committed
            names = set(z.namelist())
            system = cosim.read_ssp(cosim.ssp_path(version))
            for comp in system.components.values():
                assert comp.source in names, comp.source
                assert set(comp.bindings) <= names, comp.bindings
                inner = read_model_description(io.BytesIO(z.read(comp.source)))
                assert inner.fmiVersion.startswith(str(version)), (comp.source, inner.fmiVersion)
                variables = {v.name: v.causality for v in inner.modelVariables}
                for connector, kind in comp.connectors.items():
                    assert variables.get(connector) == kind, (comp.name, connector, kind)
                for name in system.parameters[comp.name]:
                    assert variables.get(name) == "parameter", (comp.name, name)
    assert system.base_step == 0.001
    assert set(system.inputs()) == {"road_height"}
    assert set(system.outputs()) == set(cosim.SIGNALS)


def test_the_container_made_from_the_ssp_itself_is_the_generated_one(road, work):
    """fmucontainer reads the `.ssp` directly (not its parameter bindings): with the bound sets
    equal to the FMUs' start values it gives the container generated from the description."""
    step = STEPS[0]
    direct = isolated("run_container", cosim.build_container_from_ssp(cosim.ssp_path(2), 2, work / "direct", step),
                      road, step)
    generated = isolated("run_system_in_container", cosim.ssp_path(2), 2, work / "generated", road, step)
    for name in cosim.SIGNALS:
        np.testing.assert_array_equal(direct[name], generated[name])


# ------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("args, message", [
    (["--c-sky", "100"], "--c-sky needs --controller skyhook"),
    (["--controller", "skyhook", "--c-sky", "-1"], "--c-sky -1 must be finite and >= 0"),
    (["--controller", "skyhook", "--force-max", "inf"], "--force-max inf must be finite and >= 0"),
    (["--controller", "skyhook", "--control-substeps", "0"], "--control-substeps must be from 1 to 10000"),
    (["--controller", "groundhook"], "invalid value 'groundhook'"),
    (["--controller", "skyhook", "--coupling", "sideways"], "invalid value 'sideways'"),
])
def test_bad_controller_options_are_refused_in_one_line(args, message, road, tmp_path):
    out = tmp_path / "out.csv"
    proc = subprocess.run([str(QCAR_BIN), "simulate", "--road", str(road.csv_path), "--out", str(out), *args],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_road_that_sets_the_actuator_force_is_refused_with_a_controller(tmp_path):
    road = tmp_path / "road.csv"
    road.write_text("time,road_height,actuator_force\n0,0,0\n0.001,0,5\n0.002,0,0\n")
    out = tmp_path / "out.csv"
    proc = subprocess.run([str(QCAR_BIN), "simulate", "--road", str(road), "--out", str(out), "--controller",
                           "skyhook"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "actuator_force" in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_zz_report():
    """Prints what the module measured (run with -s to see it)."""
    lines = [f"{key}: {value:.3e}" for key, value in sorted(REPORT.items(), key=str)]
    print("\n" + "\n".join(lines))
