"""More importers and checkers on the FMUs as built, each against fmpy on the bare FMU:

- libcosimpy (the Open Simulation Platform's libcosim, C++) runs the FMI 2.0 Co-Simulation FMU;
- a container FMU made by Renault's fmu_manipulation_toolbox (`fmucontainer`, its own C runtime
  embedding the FMU) around each FMU, FMI 2.0 and FMI 3.0, is run by fmpy;

over the same 3 s road at 1 ms steps, with the same start values. For body_accel, wheel_accel
and susp_travel the rms of the difference over the rms of fmpy's signal must be at most 1e-9.
The start values must reach the model (the results differ from a run without them). Then
`fmutool -check` and fmpy's `validate_fmu` find no error in either FMU, and both do find the
error in a copy whose modelDescription.xml has an attribute the FMI schema does not allow.

The packages are required (tests/python/requirements.txt): if one cannot be imported, its tests
fail with the reason instead of being skipped.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import DT, REPO, make_road, rms, run_python

try:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    LIBCOSIM_ERROR = None
except (ImportError, OSError) as e:
    LIBCOSIM_ERROR = f"libcosimpy cannot be imported ({e!r}): pip install -r tests/python/requirements.txt"

try:
    import fmu_manipulation_toolbox  # noqa: F401

    TOOLBOX_ERROR = None
except ImportError as e:
    TOOLBOX_ERROR = (f"fmu_manipulation_toolbox cannot be imported ({e!r}): "
                     "pip install -r tests/python/requirements.txt")

DURATION = 3.0
OUTPUTS = ["body_accel", "wheel_accel", "susp_travel"]
START = {"degradation.k2": 0.83, "spring.c1": 48000.0}
TOLERANCE = 1e-9
AGREEMENT = {}  # (importer, output) -> rms(diff) / rms(fmpy), printed by the tests


def require(error):
    if error is not None:
        pytest.fail(error, pytrace=False)


def tool(name):
    """A console script of the venv that runs these tests (fmucontainer, fmutool)."""
    path = Path(sys.executable).parent / name
    found = path if path.exists() else shutil.which(name)
    if not found:
        pytest.fail(f"{name} not found next to {sys.executable} nor on PATH", pytrace=False)
    return str(found)


@pytest.fixture(scope="module")
def road():
    return make_road(DURATION, seed=11)


def fmpy_run(fmu, road, start=START):
    """fmpy on an FMU: Co-Simulation, one communication step per road sample, held input."""
    return simulate_fmu(str(fmu), input=road, step_size=DT, output_interval=DT, stop_time=DURATION,
                        start_values=start, output=["time", *OUTPUTS])


def compare(name, got, ref):
    """rms(got - ref) / rms(ref) for each output, recorded and checked."""
    lines = []
    for j, out in enumerate(OUTPUTS):
        g = np.asarray(got[out] if isinstance(got, np.ndarray) and got.dtype.names else got[:, j],
                       dtype=float)
        r = np.asarray(ref[out], dtype=float)
        assert g.shape == r.shape, f"{name} {out}: {g.shape} samples, fmpy {r.shape}"
        assert np.all(np.isfinite(g)), f"{name} {out}: non-finite values"
        err = rms(g - r) / rms(r)
        AGREEMENT[(name, out)] = err
        lines.append(f"{name} vs fmpy, {out}: rms difference / rms = {err:.2e}")
        assert err <= TOLERANCE, lines[-1]
    print("\n" + "\n".join(lines))


# ----------------------------------------------------------------------------- libcosimpy

def libcosim_run(fmu_path, q, start):
    """libcosim with a fixed 1 ms step (in ns): the road set through an override manipulator
    before each step, the outputs read by a last-value observer after it."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=1_000_000)
    slave = CosimLocalSlave(fmu_path=str(fmu_path), instance_name="car")
    index = execution.add_local_slave(local_slave=slave)
    assert index >= 0, "libcosim did not load the FMU"
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=manipulator)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for name, value in {**start, "road_height": q[0]}.items():
        assert execution.real_initial_value(index, refs[name], float(value))
    road_ref = [refs["road_height"]]
    out_refs = [refs[n] for n in OUTPUTS]
    rows = np.empty((len(q) - 1, len(OUTPUTS)))
    for k in range(len(q) - 1):
        assert manipulator.slave_real_values(index, road_ref, [float(q[k])])
        assert execution.step(), f"libcosim step {k} failed: {execution.status()}"
        rows[k] = observer.last_real_values(index, out_refs)
    applied = observer.last_real_values(index, [refs[n] for n in start])
    status = execution.status()
    execution.stop()
    return rows, dict(zip(start, applied)), status


# Each importer runs in a process of its own: once another loader (fmpy's, in an earlier test of
# the same pytest process) has loaded the FMU's library, libcosim and the fmucontainer runtime
# crash loading theirs in that process.
ISOLATED = """
import json, sys
import numpy as np
import test_importers as t
kind, fmu, out = sys.argv[1], sys.argv[2], sys.argv[3]
road = np.load(sys.argv[4])
if kind == "libcosim":
    rows, applied, status = t.libcosim_run(fmu, road["road_height"], t.START)
    np.save(out, rows)
    print(json.dumps({"applied": applied, "time_ns": status.current_time}))
else:
    got = t.simulate_fmu(fmu, input=road, step_size=t.DT, output_interval=t.DT, stop_time=t.DURATION,
                         output=["time", *t.OUTPUTS])
    np.save(out, got)
"""


def isolated(kind, fmu, road, workdir):
    workdir.mkdir(exist_ok=True)
    np.save(workdir / "road.npy", road)
    out = workdir / f"{kind}.npy"
    proc = run_python(ISOLATED, kind, fmu, out, workdir / "road.npy", timeout=300)
    assert proc.returncode == 0, f"{kind} run failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return np.load(out), proc.stdout


def test_libcosimpy_runs_the_fmi2_fmu_like_fmpy(fmu2_path, road, tmp_path):
    require(LIBCOSIM_ERROR)
    rows, stdout = isolated("libcosim", fmu2_path, road, tmp_path)
    report = json.loads(stdout.strip().splitlines()[-1])
    assert report["applied"] == START, f"libcosim did not apply the start values: {report}"
    assert report["time_ns"] == round(DURATION * 1e9), report
    ref = fmpy_run(fmu2_path, road)
    # fmpy reports t = 0 too; libcosim's row k is the state after step k
    compare("libcosimpy", rows, ref[1:])


# ------------------------------------------------------------------ fmu_manipulation_toolbox

def build_container(fmu_path, version, workdir):
    """`fmucontainer` around one FMU: every input and output exposed under its own name, the
    start values set inside, a 1 ms internal step; the container's interface is FMI `version`."""
    workdir.mkdir()
    embedded = workdir / Path(fmu_path).name
    shutil.copy(fmu_path, embedded)
    name = f"Container-fmi{version}.fmu"
    description = {
        "name": name,
        "step_size": DT,
        "fmu": [embedded.name],
        "start": [[embedded.name, k, v] for k, v in START.items()],
    }
    (workdir / "container.json").write_text(json.dumps(description))
    proc = subprocess.run([tool("fmucontainer"), "-container", "container.json", "-fmu-directory",
                           str(workdir), "-fmi", str(version)], cwd=workdir, capture_output=True,
                          text=True, timeout=120)
    container = workdir / name
    assert proc.returncode == 0 and container.exists(), (
        f"fmucontainer failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    # the container holds the FMU's own description and binary (extracted under resources/)
    with zipfile.ZipFile(container) as z, zipfile.ZipFile(fmu_path) as f:
        inner = [n for n in z.namelist()
                 if n.startswith("resources/") and n.endswith("/modelDescription.xml")]
        assert len(inner) == 1, z.namelist()
        folder = inner[0][: -len("modelDescription.xml")]
        for member in f.namelist():
            if member.startswith("binaries/") or member == "modelDescription.xml":
                assert z.read(folder + member) == f.read(member), f"{member} differs in {name}"
    return container


@pytest.mark.parametrize("version", [2, 3])
def test_a_container_of_each_fmu_runs_in_fmpy_like_the_fmu(fmu2_path, fmu3_path, road, tmp_path,
                                                           version):
    require(TOOLBOX_ERROR)
    fmu = {2: fmu2_path, 3: fmu3_path}[version]
    container = build_container(fmu, version, tmp_path / "container")
    got, _ = isolated("container", container, road, tmp_path / "run")
    ref = fmpy_run(fmu, road)
    np.testing.assert_allclose(got["time"], ref["time"], rtol=0, atol=1e-9)
    compare(f"fmucontainer (FMI {version})", got, ref)
    # the start values inside the container reach the model: without them fmpy differs
    plain = fmpy_run(fmu, road, start={})
    assert rms(plain["body_accel"] - got["body_accel"]) > 1e-3 * rms(plain["body_accel"])


# ------------------------------------------------------------------------------ checkers

def fmutool_check(fmu):
    proc = subprocess.run([tool("fmutool"), "-input", str(fmu), "-check"], capture_output=True,
                          text=True, timeout=120)
    return proc.returncode, proc.stdout + proc.stderr


def test_fmutool_check_and_fmpy_validate_find_no_error(fmu2_path, fmu3_path):
    require(TOOLBOX_ERROR)
    for fmu, version in ((fmu2_path, "2.0"), (fmu3_path, "3.0")):
        code, log = fmutool_check(fmu)
        assert code == 0 and "ERROR" not in log, f"fmutool -check {fmu.name} ({code}):\n{log}"
        assert f"compliant with FMI-{version}" in log, log
        problems = validate_fmu(str(fmu))
        assert problems == [], f"fmpy validate_fmu {fmu.name}: {problems}"


def test_both_checkers_find_a_schema_error(fmu3_path, tmp_path):
    """The negative control: an attribute the FMI 3.0 schema does not allow."""
    require(TOOLBOX_ERROR)
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(fmu3_path) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'fmiVersion="3.0"', b'fmiVersion="3.0"\n  bogusAttribute="1"')
            dst.writestr(item, data)
    code, log = fmutool_check(bad)
    assert code != 0 and "bogusAttribute" in log, log
    assert any("bogusAttribute" in p for p in validate_fmu(str(bad)))


# What the standard texts of the licenses crates name say (one phrase each), to tell a license
# text from a file that is only named like one.
LICENSE_PHRASES = {
    "MIT": "Permission is hereby granted",
    "Apache-2.0": "Apache License",
    "BSD-2-Clause": "Redistribution and use",
    "BSD-3-Clause": "Redistribution and use",
    "ISC": "Permission to use, copy, modify",
    "Zlib": "provided 'as-is'",
    "Unicode-3.0": "UNICODE",
    "Unicode-DFS-2016": "UNICODE",
    "BSL-1.0": "Boost Software License",
    "CC0-1.0": "CC0",
    "MPL-2.0": "Mozilla Public License",
    "0BSD": "Permission to use, copy, modify",
}


def linked_crates(package):
    """The crates linked into `package`'s library by `cargo tree` (normal edges, no procedural
    macros, the FMUs' platform), a listing made apart from fmu-build's `cargo metadata` walk:
    {(name, version)} without the workspace's own (path) packages."""
    args = ["cargo", "tree", "--offline", "-e", "normal,no-proc-macro", "--target",
            "x86_64-unknown-linux-gnu", "-p", package, "--prefix", "none", "-f", "{p}"]
    proc = subprocess.run(args, capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:  # an index not cached yet: the registry is reachable on CI
        proc = subprocess.run([a for a in args if a != "--offline"], capture_output=True,
                              text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    crates = set()
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[1].startswith("v"):
            if not (len(parts) > 2 and parts[2].startswith("(/")):
                crates.add((parts[0], parts[1][1:]))
    return crates


@pytest.mark.parametrize("fmu_name, package", [("QuarterCar", "qcar"),
                                               ("SkyhookController", "qcar-controller-fmu")])
def test_the_fmus_carry_the_licenses_of_the_linked_crates(fmu_name, package):
    """documentation/licenses/ of the QuarterCar and the SkyhookController FMUs (FMI 2.0 and
    3.0): the index lists exactly the crates `cargo tree` says the library links, each crate's
    file holds a text of a license its expression names (that license's characteristic phrase),
    and the project's own licence texts are the repository's root files."""
    linked = linked_crates(package)
    assert len(linked) > (20 if package == "qcar" else 3), linked
    for version in (2, 3):
        fmu = REPO / "target" / "fmu" / f"{fmu_name}-fmi{version}.fmu"
        if not fmu.exists():
            pytest.fail(f"{fmu} not found: run `bash scripts/test.sh` (it builds it)")
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            index = z.read("documentation/licenses/README.txt").decode()
            listed = {}
            for line in index.splitlines():
                parts = line.split()
                if len(parts) >= 3 and parts[-1] == f"{parts[0]}-{parts[1]}.txt":
                    listed[(parts[0], parts[1])] = (" ".join(parts[2:-1]), parts[-1])
            assert set(listed) == linked, (
                f"{fmu.name}: listed but not linked {sorted(set(listed) - linked)}, "
                f"linked but not listed {sorted(linked - set(listed))}")
            for (name, crate_version), (expression, file) in listed.items():
                path = f"documentation/licenses/{file}"
                assert path in names, f"{fmu.name}: {path} listed but missing"
                text = z.read(path).decode().lower()
                words = expression.replace("(", " ").replace(")", " ").replace("/", " ").split()
                named = [lic for lic in LICENSE_PHRASES if lic in words]
                assert named, f"{fmu.name}: {name} {crate_version}: no known license in {expression!r}"
                assert any(LICENSE_PHRASES[lic].lower() in text for lic in named), \
                    f"{fmu.name}: {path} holds no text of {expression}"
            for own in ("LICENSE-MIT", "LICENSE-APACHE"):
                text = z.read(f"documentation/licenses/{own}.txt").decode()
                assert text == (REPO / own).read_text(), f"{fmu.name}: {own}"
