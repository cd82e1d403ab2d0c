"""Shared fixtures and helpers of the fmpy test suite.

The FMUs (`target/fmu/QuarterCar-fmi{2,3}.fmu`) and the native simulator (`target/release/qcar`)
are built by `scripts/test.sh` before pytest runs. Helpers that a subprocess also needs (the
low-level `Slave`) are plain module-level code, importable as `conftest` from this folder.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import zipfile
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
if not TARGET.is_absolute():
    TARGET = REPO / TARGET
FMU_PATHS = {
    "fmi2": TARGET / "fmu" / "QuarterCar-fmi2.fmu",
    "fmi3": TARGET / "fmu" / "QuarterCar-fmi3.fmu",
}
QCAR_BIN = TARGET / "release" / "qcar"
VERSIONS = ["fmi2", "fmi3"]

# Outputs of model.md, in the order of the native simulator's CSV columns after `time`.
OUTPUTS = [
    "body_accel",
    "wheel_accel",
    "body_pos",
    "wheel_pos",
    "body_vel",
    "wheel_vel",
    "susp_travel",
    "tire_compression",
    "spring_force",
    "damper_force",
    "tire_force",
    "susp_force",
]

# The `plausible` set of model.md (the FMU's start values), for the independent references.
PLAUSIBLE = {
    "m1": 27.5,
    "m2": 250.0,
    "spring.c1": 50000.0,
    "spring.c2": 10000.0,
    "tire.c3": 150000.0,
    "tire.c4": 1.0e6,
    "tire.c5": 0.0,
    "damper.x1": 0.0,
    "damper.x2": 1200.0,
    "damper.x3": 3000.0,
    "damper.x4": -300.0,
    "damper.x5": 1.0,
    "damper.x6": 0.1,
    "damper.sigma_dz": 0.01,
    "gravity": 9.81,
}
GROUP2 = {"degradation.k1": 0.95, "degradation.k2": 0.83, "degradation.k3": 0.70}

DT = 1e-3  # the 1 kHz road's sample interval and the communication step


# ------------------------------------------------------------------------------------- roads

def make_road(duration=10.0, rms=0.01, f_lo=0.5, f_hi=30.0, seed=0, fade=1.0, period=None,
              slope=-1.0, dt=DT):
    """A deterministic random-phase multisine road height, as a structured array with `time` and
    `road_height` (fmpy's `input=`).

    Lines on the grid k / period (period defaults to the duration) between `f_lo` and `f_hi`,
    amplitude proportional to f**slope (slope -1: an ISO 8608 like road, displacement PSD ~ f^-2),
    random phases from `seed`, scaled to `rms` [m] over one period, faded in from 0 with a raised
    cosine over the first `fade` seconds. `time[k] = k * dt` exactly as fmpy's communication grid
    `start + k * step` (so the road samples and the FMU's communication points coincide bit for bit).
    """
    n = int(round(duration / dt)) + 1
    period = duration if period is None else period
    m = int(round(period / dt))
    rng = np.random.default_rng(seed)
    k = np.arange(m // 2 + 1)
    f = k / (m * dt)
    band = (f >= f_lo) & (f <= f_hi)
    spectrum = np.zeros(k.size, complex)
    spectrum[band] = f[band] ** slope * np.exp(2j * np.pi * rng.random(band.sum()))
    one_period = np.fft.irfft(spectrum, m)
    one_period *= rms / np.sqrt(np.mean(one_period**2))
    t = np.arange(n) * dt
    q = one_period[np.arange(n) % m]
    if fade > 0:
        ramp = t < fade
        q[ramp] *= 0.5 - 0.5 * np.cos(np.pi * t[ramp] / fade)
    return road_signal(t, q)


def road_signal(t, q, **columns):
    """Structured array `time`, `road_height` (+ further input columns) for fmpy's `input=`."""
    names = ["time", "road_height", *columns]
    signal = np.zeros(len(t), dtype=[(name, np.float64) for name in names])
    signal["time"] = t
    signal["road_height"] = q
    for name, values in columns.items():
        signal[name] = values
    return signal


# ------------------------------------------------------------------------------------ metrics

def rms(x):
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def as_matrix(result, names=OUTPUTS):
    """Columns `names` of a structured result as an (n, len(names)) float array."""
    return np.column_stack([np.asarray(result[name], dtype=float) for name in names])


# --------------------------------------------------------------------------- native simulator

def write_road_csv(path, signal):
    """The road as `qcar simulate --road` reads it, every number exactly (repr round-trips)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        cols = list(signal.dtype.names)
        w.writerow(cols)
        for row in signal:
            w.writerow([repr(float(v)) for v in row])


def read_csv(path):
    """A CSV with a header row as a structured array of float64 columns."""
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    header = next(csv.reader(lines[:1]))
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    out = np.zeros(data.shape[0], dtype=[(h, np.float64) for h in header])
    for i, h in enumerate(header):
        out[h] = data[:, i]
    return out


def run_native(signal, params, workdir):
    """`qcar simulate --params P --road road.csv --out out.csv`; `params` is a dict of start values
    or a built-in set name."""
    workdir = Path(workdir)
    road_csv = workdir / "road.csv"
    out_csv = workdir / "out.csv"
    write_road_csv(road_csv, signal)
    if isinstance(params, dict):
        param_arg = workdir / "params.json"
        param_arg.write_text(json.dumps(params))
    else:
        param_arg = params
    cmd = [str(QCAR_BIN), "simulate", "--params", str(param_arg), "--road", str(road_csv), "--out", str(out_csv)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return read_csv(out_csv)


# ----------------------------------------------------------------------- low-level FMI access

def unzip(fmu_path, target_dir):
    """Extracts an FMU once into `target_dir` (all instances of one test session share the
    library, so global state in it would show)."""
    target_dir = Path(target_dir)
    if not (target_dir / "modelDescription.xml").exists():
        with zipfile.ZipFile(fmu_path) as z:
            z.extractall(target_dir)
    return target_dir


class FMUError(Exception):
    """An FMI call returned a status above Warning."""

    def __init__(self, function, status):
        super().__init__(f"{function} returned status {status}")
        self.function = function
        self.status = status


class Slave:
    """One Co-Simulation instance driven through fmpy's low-level FMU2Slave / FMU3Slave, with
    every message of the FMU's logger callback captured in `messages` as (status, category, text).
    """

    def __init__(self, unzipdir, name="qcar", logging_on=True, instantiate=True):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.unzipdir = str(unzipdir)
        self.md = read_model_description(self.unzipdir)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self.name = name
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.time = None
        if instantiate:
            self.instantiate(logging_on)

    # -- logging
    def _log(self, status, category, message):
        def text(b):
            return b.decode("utf-8", "replace") if isinstance(b, bytes) else str(b)

        self.messages.append((int(status), text(category), text(message)))

    def instantiate(self, logging_on=True):
        if self.fmi3:
            def log3(env, status, category, message):
                self._log(status, category, message)

            self.fmu.instantiate(loggingOn=logging_on, logMessage=log3)
        else:
            from fmpy import calloc, free
            from fmpy.fmi2 import (
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )
            from fmpy.logging import addLoggerProxy

            def log2(env, instance_name, status, category, message):
                self._log(status, category, message)

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(log2)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(callbacks))  # formats the variadic message in C
            self._callbacks = callbacks  # keep alive
            self.fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)

    def errors(self):
        """Logged messages with status Error or Fatal."""
        return [m for m in self.messages if m[0] >= 3]

    # -- status-returning call
    def status_of(self, fn, *args, **kwargs):
        """Calls `fn`; returns the FMI status (0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal)."""
        from fmpy.fmi1 import FMICallException

        try:
            fn(*args, **kwargs)
            return 0
        except FMICallException as e:
            return e.status

    # -- variables
    def vr(self, name):
        return self.variables[name].valueReference

    def set(self, values):
        """Sets {name: value}, each through the setter of its type."""
        for name, value in values.items():
            v = self.variables[name]
            if v.type in ("Real", "Float64"):
                (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([v.valueReference], [float(value)])
            elif v.type in ("Integer", "Int32"):
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                raise TypeError(f"{name}: type {v.type}")

    def set_real(self, vrs, values):
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(list(vrs), [float(x) for x in values])

    def get_real(self, vrs):
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(list(vrs))

    def get(self, names):
        return self.get_real([self.vr(n) for n in names])

    # -- life cycle
    def initialize(self, start_values=None, t0=0.0, road_height=0.0, inputs=None):
        """Start values, (setupExperiment,) enter / exit initialization mode with the inputs."""
        start_values = start_values or {}
        inputs = {"road_height": road_height, **(inputs or {})}
        if self.fmi3:
            self.set(start_values)
            self.fmu.enterInitializationMode(startTime=t0)
        else:
            self.fmu.setupExperiment(startTime=t0)
            self.set(start_values)
            self.fmu.enterInitializationMode()
        self.set(inputs)
        self.fmu.exitInitializationMode()
        self.time = t0

    def do_step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def run(self, q, k0=0, k1=None, dt=DT, outputs=OUTPUTS, t0=0.0, between=None, fixed_step=False):
        """Drives the instance over road samples q[k0:k1] like fmpy's CS loop: at t_k = t0 + k*dt set
        road_height = q[k], doStep(t_k, t_{k+1} - t_k), read `outputs`. Returns one row per step
        (the state at t_{k+1}). `between(k)` is called before setting the input of step k.
        `fixed_step`: every step size exactly `dt` (as importers that add up the time do)."""
        k1 = len(q) - 1 if k1 is None else k1
        vr_road = [self.vr("road_height")]
        vr_out = [self.vr(n) for n in outputs]
        rows = np.empty((k1 - k0, len(outputs)))
        for i, k in enumerate(range(k0, k1)):
            if between is not None:
                between(k)
            t, t_next = t0 + k * dt, t0 + (k + 1) * dt
            self.set_real(vr_road, [q[k]])
            self.do_step(t, dt if fixed_step else t_next - t)
            rows[i] = self.get_real(vr_out)
        self.time = t0 + k1 * dt
        return rows

    def reset(self):
        self.fmu.reset()

    def get_state(self):
        return self.fmu.getFMUState() if self.fmi3 else self.fmu.getFMUstate()

    def set_state(self, state):
        (self.fmu.setFMUState if self.fmi3 else self.fmu.setFMUstate)(state)

    def free_state(self, state):
        (self.fmu.freeFMUState if self.fmi3 else self.fmu.freeFMUstate)(state)

    def serialize(self, state):
        return (self.fmu.serializeFMUState if self.fmi3 else self.fmu.serializeFMUstate)(state)

    def deserialize(self, data):
        return (self.fmu.deserializeFMUState if self.fmi3 else self.fmu.deSerializeFMUstate)(data)

    def free(self):
        """Frees the instance (and drops this object's reference to the library)."""
        self.fmu.freeInstance()


def run_python(code, *args, timeout=120):
    """Runs `code` in a fresh Python process that can `import conftest`; returns the
    CompletedProcess (text)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(HERE) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-c", code, *map(str, args)],
        capture_output=True, text=True, timeout=timeout, env=env, cwd=str(HERE),
    )


# ------------------------------------------------------------------------------------ fixtures

def _require(path, what):
    if not Path(path).exists():
        pytest.fail(f"{what} not found at {path}: run `bash scripts/test.sh` (it builds it)", pytrace=False)
    return Path(path)


@pytest.fixture(scope="session")
def fmu2_path():
    return _require(FMU_PATHS["fmi2"], "FMI 2.0 FMU")


@pytest.fixture(scope="session")
def fmu3_path():
    return _require(FMU_PATHS["fmi3"], "FMI 3.0 FMU")


@pytest.fixture(params=VERSIONS)
def version(request):
    return request.param


@pytest.fixture
def fmu_path(version):
    return _require(FMU_PATHS[version], f"{version} FMU")


@pytest.fixture(scope="session")
def qcar_bin():
    return _require(QCAR_BIN, "qcar release binary")


@pytest.fixture(scope="session")
def _unzip_root(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture
def unzipdir(version, _unzip_root):
    """The FMU of `version`, extracted once per session."""
    return unzip(_require(FMU_PATHS[version], f"{version} FMU"), _unzip_root / version)


@pytest.fixture(scope="session")
def road10():
    """10 s of the 1 kHz multisine road (0.5-30 Hz, 10 mm rms, faded in over 1 s)."""
    return make_road(10.0)


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long simulations (spectral estimates, many steps)")
