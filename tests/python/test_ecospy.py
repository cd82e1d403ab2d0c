"""Second, independent FMI 2.0 Co-Simulation importer: ecospy (Ecos, C++) runs the FMI 2 FMU with
parameter start values and a road input set before every step; the result must equal fmpy's
Co-Simulation of the same FMU with the same held input and the same step sizes.

Ecos runs in a process of its own: once it has run an FMU in a process, libcosim and the
fmucontainer runtime crash in that process (test_importers.py, test_cosim.py), as if it left the
FMU's symbols global."""

import importlib.util

import numpy as np
import pytest

from conftest import DT, OUTPUTS, Slave, make_road, rms, run_python, unzip

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ecospy") is None,
                                reason="ecospy is not installed; scripts/test.sh installs it from PyPI")

N = 2000
START = {"degradation.k2": 0.83, "spring.c1": 48000.0}


def ecos_run(fmu_path, q, start):
    from ecospy import EcosSimulation, EcosSimulationStructure

    ss = EcosSimulationStructure()
    ss.add_model("car", str(fmu_path))
    ss.add_parameter_set("init", {f"car::{k}": float(v) for k, v in {**start, "road_height": q[0]}.items()})
    sim = EcosSimulation(structure=ss, step_size=DT)
    try:
        sim.init(parameter_set="init")
        rows = np.empty((len(q) - 1, len(OUTPUTS)))
        for k in range(len(q) - 1):
            sim.set_real("car::road_height", float(q[k]))
            sim.step()
            rows[k] = [sim.get_real(f"car::{n}") for n in OUTPUTS]
        for n, v in start.items():
            assert sim.get_real(f"car::{n}") == v, f"ecospy did not apply the start value of {n}"
        sim.terminate()
    finally:
        sim.free()
    return rows


RUN_ECOS = """
import sys
import numpy as np
try:
    import ecospy
except (ImportError, OSError) as e:  # OSError: libecosc.so needs Debian's libtbb12
    print(f"ecospy cannot be loaded: {e}", file=sys.stderr)
    sys.exit(3)
from test_ecospy import START, ecos_run
np.save(sys.argv[3], ecos_run(sys.argv[1], np.load(sys.argv[2]), START))
print(ecospy.EcosLib.version())
"""


def test_ecospy_equals_fmpy_cosimulation(fmu2_path, tmp_path):
    q = make_road(N * DT, seed=7)["road_height"]
    np.save(tmp_path / "q.npy", q)
    proc = run_python(RUN_ECOS, fmu2_path, tmp_path / "q.npy", tmp_path / "ecos.npy")
    if proc.returncode == 3:
        pytest.skip(proc.stderr.strip())
    assert proc.returncode == 0, proc.stderr
    ecos = np.load(tmp_path / "ecos.npy")
    s = Slave(unzip(fmu2_path, tmp_path / "fmi2"))
    s.initialize(START, road_height=q[0])
    ref = s.run(q, fixed_step=True)  # Ecos steps by exactly 1e-3
    s.free()
    assert np.all(np.isfinite(ecos))
    print()
    for j, name in enumerate(OUTPUTS):
        err = float(np.max(np.abs(ecos[:, j] - ref[:, j]))) / rms(ref[:, j])
        assert err <= 1e-12, f"{name}: max |ecospy - fmpy| / rms = {err:.3e}"
    print(f"ecospy {proc.stdout.strip()} vs fmpy: max difference {np.max(np.abs(ecos - ref)):.3e}")
