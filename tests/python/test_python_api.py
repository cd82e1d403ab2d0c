"""The Python API (`import qcar`, python/) against the `qcar` command and scipy.signal.

Every function is held to what the command line writes for the same inputs, run here as a
subprocess, and the spectral ones also to scipy.signal:

- `qcar` writes every number of its CSV and JSON files in the shortest form that reads back to
  the same float64 (`format_number`, serde_json), and Python's `float` and `json` read them back
  exactly: so the comparisons with the command are exact (`np.array_equal`, `==`), bit for bit;
- scipy.signal's welch, csd and coherence (same defaults): within 1e-12 of the peak value;
- bad input raises ValueError with a one-line message naming the array and sample or the
  parameter, the command's own message where the command has the same input (a missing file).

Signals are short (a few seconds), and the one diagnosis runs on a 20 s recording at 100 Hz.
Last, the packaging: a wheel built by maturin installs into a fresh venv and runs there.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as sps

import qcar
from conftest import OUTPUTS, QCAR_BIN, REPO

WORN = {"degradation.k1": 0.95, "degradation.k2": 0.83, "degradation.k3": 0.70}


def cli(*args, check=True):
    proc = subprocess.run([str(QCAR_BIN), *map(str, args)], capture_output=True, text=True,
                          timeout=300)
    if check:
        assert proc.returncode == 0, f"qcar {' '.join(map(str, args))}: {proc.stderr}"
    return proc


def read_columns(path):
    """A qcar CSV's columns, every number parsed by Python's float (exact for shortest
    round-trip text)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, data = rows[0], rows[1:]
    return {h: np.array([float(r[i]) for r in data]) for i, h in enumerate(header)}


def write_csv(path, columns):
    with open(path, "w", newline="") as f:
        f.write(",".join(columns) + "\n")
        for row in zip(*columns.values()):
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def assert_same(got, want, what):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, f"{what}: shape {got.shape} vs {want.shape}"
    assert np.array_equal(got, want, equal_nan=True), (
        f"{what}: largest difference {np.nanmax(np.abs(got - want))}")


def json_arrays_equal(got, want, what):
    """A spectra.json array (null where undefined) and the API's (NaN there)."""
    assert_same(got, [np.nan if v is None else v for v in want], what)


@pytest.fixture(scope="module")
def road_file(tmp_path_factory, qcar_bin):
    """`qcar road`, 4 s of class C at 200 Hz with a bump and a pothole."""
    path = tmp_path_factory.mktemp("api") / "road.csv"
    cli("road", "--class", "C", "--speed", "20", "--duration", "4", "--rate", "200", "--seed", "7",
        "--bump", "0.02,0.5,30", "--pothole", "0.015,0.3,50", "--out", path)
    return path


# ----------------------------------------------------------------------------- road

def test_road_equals_the_command(road_file):
    got = qcar.road("C", 20.0, 4.0, 200.0, seed=7, bumps=[(0.02, 0.5, 30.0)],
                    potholes=[(0.015, 0.3, 50.0)])
    want = read_columns(road_file)
    assert list(got) == ["time", "road_height", "road_velocity"]
    for name in got:
        assert got[name].dtype == np.float64
        assert_same(got[name], want[name], name)


def test_road_defaults_are_the_commands(tmp_path, qcar_bin):
    cli("road", "--out", tmp_path / "r.csv")
    got, want = qcar.road(), read_columns(tmp_path / "r.csv")
    for name in want:
        assert_same(got[name], want[name], name)


# ------------------------------------------------------------------------- simulate

@pytest.mark.parametrize("params", ["plausible", "worn", "paper-table1"])
def test_simulate_equals_the_command(road_file, tmp_path, params):
    road = read_columns(road_file)
    t, q, v = road["time"], road["road_height"], road["road_velocity"]
    force = 200.0 * np.sin(2 * np.pi * 3.0 * t)
    if params == "worn":
        arg = tmp_path / "worn.json"
        arg.write_text(json.dumps({**WORN, "tire.damping": 150.0}))
        api_params = {**WORN, "tire.damping": 150.0}
    else:
        arg = api_params = params
    write_csv(tmp_path / "road.csv", {"time": t, "road_height": q, "road_velocity": v,
                                      "actuator_force": force})
    cli("simulate", "--params", arg, "--road", tmp_path / "road.csv", "--out", tmp_path / "run.csv")
    want = read_columns(tmp_path / "run.csv")
    got = qcar.simulate(api_params, t, q, road_velocity=v, actuator_force=force)
    assert list(got) == ["time", *OUTPUTS] == list(want)
    for name in got:
        assert got[name].dtype == np.float64 and len(got[name]) == len(t)
        assert_same(got[name], want[name], name)


def test_simulate_takes_lists_and_a_parameter_file(road_file, tmp_path):
    road = read_columns(road_file)
    path = tmp_path / "worn.json"
    path.write_text(json.dumps(WORN))
    from_file = qcar.simulate(path, road["time"], road["road_height"])
    from_lists = qcar.simulate(WORN, road["time"].tolist(), road["road_height"].tolist())
    strided = np.repeat(road["road_height"], 2)[::2]  # not contiguous: copied
    from_strided = qcar.simulate(str(path), road["time"], strided)
    for name in from_file:
        assert_same(from_lists[name], from_file[name], name)
        assert_same(from_strided[name], from_file[name], name)


# -------------------------------------------------------------------- metrics, modes

def test_metrics_equal_the_command(road_file, tmp_path):
    road = read_columns(road_file)
    (tmp_path / "worn.json").write_text(json.dumps(WORN))
    cli("simulate", "--params", tmp_path / "worn.json", "--road", road_file,
        "--out", tmp_path / "run.csv")
    want = json.loads(cli("metrics", tmp_path / "run.csv", "--params",
                          tmp_path / "worn.json").stdout)
    run = qcar.simulate(WORN, road["time"], road["road_height"], road["road_velocity"])
    assert qcar.metrics(run, WORN) == want
    assert qcar.metrics(tmp_path / "run.csv", tmp_path / "worn.json") == want
    default = json.loads(cli("metrics", tmp_path / "run.csv").stdout)
    assert qcar.metrics(str(tmp_path / "run.csv")) == default


@pytest.mark.parametrize("params", ["plausible", "paper-table1", "worn"])
def test_modes_equal_the_command(tmp_path, params):
    if params == "worn":
        arg = tmp_path / "worn.json"
        arg.write_text(json.dumps(WORN))
        api_params = WORN
    else:
        arg = api_params = params
    cli("modes", "--params", arg, "--json", tmp_path / "modes.json")
    want = json.loads((tmp_path / "modes.json").read_text())
    assert qcar.modes(api_params) == want
    if params == "plausible":
        assert qcar.modes() == want


# -------------------------------------------------------------------------- spectra

def test_signals(n=3000, fs=128.0, seed=3):
    """A noisy, resonant input/output pair at a power-of-two rate (k / fs exact)."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n)
    b, a = sps.iirpeak(12.0, 4.0, fs=fs)
    y = sps.lfilter(b, a, x) + 0.3 * rng.standard_normal(n)
    return np.arange(n) / fs, x, y


test_signals.__test__ = False  # a helper, not a test


@pytest.mark.parametrize("nperseg, overlap", [(256, 0.5), (128, 0.0), (101, 0.5), (200, 0.75)])
def test_spectra_equal_the_command(tmp_path, nperseg, overlap):
    t, x, y = test_signals()
    write_csv(tmp_path / "xy.csv", {"time": t, "x": x, "y": y})
    cli("spectra", tmp_path / "xy.csv", "--input", "x", "--output", "y", "--nperseg", nperseg,
        "--overlap", overlap, "--max-lag", 2, "--out", tmp_path / "out")
    want = json.loads((tmp_path / "out" / "spectra.json").read_text())
    fs = (len(t) - 1) / (t[-1] - t[0])  # the rate the command reads from the times
    noverlap = int(np.floor(overlap * nperseg))
    got = qcar.spectra(x, y, fs, nperseg=nperseg, noverlap=noverlap, max_lag=2.0)
    for key in ["rate_hz", "nperseg", "noverlap", "averages", "samples", "noise_bandwidth_hz",
                "peak_rule"]:
        assert got[key] == want[key], key
    # The API's overlap is the fraction that gives back its noverlap (101 // 2 of 101 here).
    assert int(np.floor(got["overlap"] * nperseg)) == want["noverlap"]
    arrays = [k for k, v in want.items() if isinstance(v, list) and k != "peaks"]
    assert set(arrays) <= set(got)
    for key in arrays:
        json_arrays_equal(got[key], want[key], key)
    assert got["peaks"] == want["peaks"]
    transfer = qcar.transfer(x, y, fs, nperseg=nperseg, noverlap=noverlap)
    for key, value in transfer.items():
        if key == "averages":
            assert value == want[key]
        else:
            json_arrays_equal(value, want[key], key)
    f, pxx = qcar.welch(x, fs, nperseg=nperseg, noverlap=noverlap)
    json_arrays_equal(f, want["frequency_hz"], "welch f")
    json_arrays_equal(pxx, want["psd_input"], "welch Pxx")
    f, pxy = qcar.csd(x, y, fs, nperseg=nperseg, noverlap=noverlap)
    json_arrays_equal(pxy.real, want["csd_re"], "csd re")
    json_arrays_equal(pxy.imag, want["csd_im"], "csd im")
    f, cxy = qcar.coherence(x, y, fs, nperseg=nperseg, noverlap=noverlap)
    json_arrays_equal(cxy, want["coherence"], "coherence")


def close_to(got, want, what, rel=1e-12):
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape, what
    scale = np.max(np.abs(want))
    worst = np.max(np.abs(got - want)) / scale
    assert worst <= rel, f"{what}: {worst:.3g} of the peak"


@pytest.mark.parametrize("nperseg, noverlap", [(256, None), (64, 0), (255, 100), (100, 99)])
def test_spectral_functions_equal_scipy(nperseg, noverlap):
    _, x, y = test_signals(n=2500, fs=100.0)
    fs = 100.0
    kw = dict(nperseg=nperseg, noverlap=noverlap)
    f, pxx = qcar.welch(x, fs, **kw)
    fs_, pxx_s = sps.welch(x, fs, **kw)
    assert_same(f, fs_, "frequencies")  # rfftfreq's arithmetic: bit for bit
    close_to(pxx, pxx_s, "welch")
    f, pxy = qcar.csd(x, y, fs, **kw)
    _, pxy_s = sps.csd(x, y, fs, **kw)
    assert pxy.dtype == np.complex128
    close_to(pxy, pxy_s, "csd")
    f, cxy = qcar.coherence(x, y, fs, **kw)
    _, cxy_s = sps.coherence(x, y, fs, **kw)
    close_to(cxy, cxy_s, "coherence")
    # H1 and H2 of transfer against scipy's spectra.
    tr = qcar.transfer(x, y, fs, **kw)
    _, pyy_s = sps.welch(y, fs, **kw)
    close_to(tr["h1_magnitude"], np.abs(pxy_s) / pxx_s, "|H1|")
    close_to(tr["h2_magnitude"], pyy_s / np.abs(pxy_s), "|H2|")
    close_to(tr["coherence"], cxy_s, "transfer coherence")
    phase = np.degrees(np.unwrap(np.angle(pxy_s)))
    assert np.max(np.abs(tr["h1_phase_deg"] - phase)) < 1e-9
    nd = tr["averages"]
    assert_same(tr["error_psd_random"], np.full(len(f), 1 / np.sqrt(nd)), "psd error")
    gamma = np.sqrt(cxy_s)
    close_to(tr["error_h_random"], np.sqrt(1 - cxy_s) / (gamma * np.sqrt(2 * nd)), "|H| error",
             rel=1e-9)


# ------------------------------------------------------------------------- diagnose

@pytest.fixture(scope="module")
def recording(tmp_path_factory, qcar_bin):
    """A 20 s recording at 100 Hz of a car with strut friction, made by `qcar road` and
    `qcar simulate`, with a little deterministic sensor noise."""
    work = tmp_path_factory.mktemp("diagnose")
    cli("road", "--class", "C", "--speed", "25", "--duration", "20.48", "--rate", "100",
        "--seed", "3", "--out", work / "road.csv")
    (work / "truth.json").write_text(json.dumps({"friction.force": 80.0, "degradation.k2": 0.9}))
    cli("simulate", "--params", work / "truth.json", "--road", work / "road.csv",
        "--out", work / "run.csv")
    road, run = read_columns(work / "road.csv"), read_columns(work / "run.csv")
    rng = np.random.default_rng(5)
    cols = {"time": run["time"], "road_height": road["road_height"]}
    for c in ["body_accel", "wheel_accel", "susp_travel"]:
        cols[c] = run[c] + 0.02 * np.std(run[c]) * rng.standard_normal(len(run[c]))
    path = work / "recording.csv"
    write_csv(path, cols)
    return path


def test_diagnose_equals_the_command(recording, tmp_path):
    """diagnosis.json rounds its numbers to 6 digits (report::round6): the API returns that same
    text's contents; improved.json and signals.csv, in full precision, are compared byte for
    byte."""
    cli("diagnose", recording, "--calibrate", "tire.c3=0.2,m1", "--sensor-gain", "susp_travel=free",
        "--out", tmp_path / "cli")
    got = qcar.diagnose(recording, baseline="plausible", calibrate={"tire.c3": 0.2, "m1": None},
                        sensor_gain={"susp_travel": "free"}, out=tmp_path / "api")
    want = json.loads((tmp_path / "cli" / "diagnosis.json").read_text())
    assert got == want
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert sorted(p.name for p in (tmp_path / "api").iterdir()) == names
    for name in names:
        if name != "report.md":  # it states the elapsed time
            assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name


# ---------------------------------------------------------------------- bad input

def refused(match, fn, *args, **kwargs):
    with pytest.raises(ValueError, match=match) as e:
        fn(*args, **kwargs)
    assert "\n" not in str(e.value)
    return str(e.value)


def test_bad_simulation_input_is_a_value_error_naming_the_sample():
    t = np.arange(100) / 100.0
    q = np.zeros(100)
    q[37] = np.nan
    refused(r"^road_height\[37\]: NaN is not finite$", qcar.simulate, "plausible", t, q)
    refused(r"road_velocity has 99 samples, time has 100", qcar.simulate, "plausible", t,
            np.zeros(100), road_velocity=np.zeros(99))
    t2 = t.copy()
    t2[50] = t2[49]
    refused(r"^time\[50\]: 0\.49 does not increase", qcar.simulate, "plausible", t2, np.zeros(100))
    q = np.zeros(100)
    q[5] = 2000.0  # beyond the input's declared range
    refused(r"^sample 5: .*road_height", qcar.simulate, "plausible", t, q)
    q[5] = 5.0  # a 5 m step: the model diverges
    refused(r"^diverged: .* t = 0\.05", qcar.simulate, "plausible", t, q)
    refused(r"^params: 'spring\.c9': unknown parameter$", qcar.simulate, {"spring.c9": 1.0}, t,
            np.zeros(100))
    refused(r"^params: non-physical parameters: m1 = -1 kg is below its declared minimum", qcar.simulate,
            {"m1": -1.0}, t, np.zeros(100))
    refused(r"^params: 'm1': NaN is not a finite number", qcar.simulate, {"m1": float("nan")}, t,
            np.zeros(100))
    refused(r"unknown parameter set|cannot read", qcar.simulate, "no-such-set", t, np.zeros(100))
    refused(r"needs at least two samples", qcar.simulate, "plausible", [0.0], [0.0])


def test_bad_spectral_settings_are_value_errors_naming_the_parameter():
    x = np.random.default_rng(1).standard_normal(200)
    refused(r"200 samples, fewer than one segment \(nperseg = 256\)", qcar.welch, x, 100.0)
    refused(r"^window: unknown window 'hamming'", qcar.welch, x, 100.0, 64, None, "hamming")
    refused(r"noverlap must be less than nperseg", qcar.csd, x, x, 100.0, nperseg=64, noverlap=64)
    refused(r"^nperseg must be an integer from 2 to 4194304, got 1", qcar.coherence, x, x, 100.0,
            nperseg=1)
    # Sizes pyo3 would refuse with a nameless OverflowError: a ValueError naming the argument.
    refused(r"^nperseg must be an integer from 2 to 4194304, got -1", qcar.welch, x, 100.0,
            nperseg=-1)
    refused(r"^noverlap must be an integer from 0 to 4194303, got -1", qcar.welch, x, 100.0,
            noverlap=-1)
    refused(r"^nperseg must be an integer from 2 to 4194304, got 1180591620717411303424",
            qcar.transfer, x, x, 100.0, nperseg=2**70)
    refused(r"^seed must be an integer from 0 to 18446744073709551615, got -1", qcar.road,
            seed=-1)
    with pytest.raises(TypeError, match=r"^nperseg must be an integer, got float"):
        qcar.welch(x, 100.0, nperseg=64.0)
    refused(r"differ in length", qcar.coherence, x, x[:-1], 100.0, nperseg=64)
    refused(r"sampling rate must be positive", qcar.welch, x, 0.0, nperseg=64)
    bad = x.copy()
    bad[3] = np.inf
    refused(r"^y\[3\]: inf is not finite$", qcar.transfer, x, bad, 100.0, nperseg=64)
    refused(r"maximum lag must be a non-negative", qcar.spectra, x, x, 100.0, nperseg=64,
            max_lag=-1.0)


@pytest.mark.parametrize("params", [{"spring.c9": 1.0}, {"m1": -1.0}, {"tire.lift_off": 2},
                                    {"damper.x2": "soft"}, {"solver.step": 0}])
def test_bad_parameters_give_the_commands_message(tmp_path, params):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(params))
    proc = cli("modes", "--params", path, check=False)
    assert proc.returncode == 2
    want = proc.stderr.strip().removeprefix("qcar: error: ").replace(str(path), "params")
    assert refused("^params: ", qcar.modes, params) == want
    assert refused("^baseline: ", qcar.diagnose, "no-recording.csv", params).replace(
        "baseline", "params", 1) == want


def test_bad_files_give_the_commands_message(tmp_path, recording):
    missing = tmp_path / "missing.csv"
    want = cli("metrics", missing, check=False).stderr.strip().removeprefix("qcar: error: ")
    assert refused("cannot read", qcar.metrics, missing) == want
    want = cli("diagnose", missing, "--out", tmp_path / "d", check=False).stderr.strip()
    assert refused("cannot read", qcar.diagnose, missing) == want.removeprefix("qcar: error: ")
    assert not (tmp_path / "d").exists()
    proc = cli("diagnose", recording, "--sensor-delay", "body_accel=soon", "--out", tmp_path / "x",
               check=False)
    want = proc.stderr.strip().removeprefix("qcar: error: ")
    assert refused("body_accel", qcar.diagnose, recording, sensor_delay=["body_accel=soon"]) == want
    proc = cli("diagnose", recording, "--calibrate", "tire.c3=lots", "--out", tmp_path / "y", check=False)
    want = proc.stderr.strip().removeprefix("qcar: error: ")
    assert refused("tire.c3=lots", qcar.diagnose, recording, calibrate={"tire.c3": "lots"}) == want
    refused(r"^calibrate: expected parameter names", qcar.diagnose, recording, calibrate=[1, 2])
    refused(r"^run: no 'tire_force'", qcar.metrics, {"time": [0.0, 0.1], "body_accel": [0, 0],
                                                      "susp_travel": [0, 0]})
    refused(r"^iso_class: expected one letter", qcar.road, "AB")
    refused(r"class", qcar.road, "Z")


# ------------------------------------------------------------------------------ packaging

def test_a_wheel_builds_and_installs_in_a_fresh_venv(tmp_path, road_file):
    """`maturin build` makes a wheel of python/ (reusing the release build), and that wheel
    installs into a new venv (numpy pulled in as its dependency) with its type stubs: its
    `simulate` there equals the command's output, bit for bit."""
    maturin = Path(sys.executable).parent / "maturin"
    wheels = tmp_path / "wheels"
    subprocess.run([str(maturin), "build", "--release", "--quiet", "-m", str(REPO / "python" / "Cargo.toml"),
                    "-o", str(wheels)], check=True, capture_output=True, timeout=600)
    wheel = next(wheels.glob("qcar-*.whl"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    proc = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    script = (
        "import json, sys, qcar, pathlib\n"
        "from qcar import simulate\n"
        "pkg = pathlib.Path(qcar.__file__).parent\n"
        "rows = [l.split(',') for l in open(sys.argv[1]) if not l.startswith('#')][1:]\n"
        "t, h, v = ([float(r[i]) for r in rows] for i in range(3))\n"
        "out = simulate({'degradation.k2': 0.83}, t, h, v)\n"
        "print(json.dumps({'file': qcar.__file__, 'stubs': sorted(p.name for p in pkg.iterdir()),\n"
        "                  'body_accel': out['body_accel'].tolist()}))\n")
    proc = subprocess.run([str(python), "-c", script, str(road_file)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["file"].startswith(str(venv)), got["file"]
    assert {"__init__.pyi", "py.typed"} <= set(got["stubs"])
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"degradation.k2": 0.83}))
    cli("simulate", "--params", params, "--road", road_file, "--out", tmp_path / "run.csv")
    assert_same(got["body_accel"], read_columns(tmp_path / "run.csv")["body_accel"], "body_accel")


# ------------------------------------------------------------------------------ the guide

@pytest.mark.parametrize("doc", ["docs/guide/python.md", "docs/guide/fmu.md", "README.md"])
def test_the_documented_python_examples_run(doc, recording, tmp_path, fmu3_path):
    """Every ```python block of the Python and FMU guides and of the README runs as it is
    written: the Python guide's in a folder holding the `recording.csv` its notebook session
    diagnoses, the others from the repository (their paths are the checkout's); figures to a
    file backend."""
    text = (REPO / doc).read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    assert blocks, f"{doc} has no python example"
    (tmp_path / "recording.csv").write_bytes(Path(recording).read_bytes())
    cwd = tmp_path if doc == "docs/guide/python.md" else REPO
    for k, block in enumerate(blocks):
        proc = subprocess.run([sys.executable, "-c", block], cwd=cwd, capture_output=True, text=True,
                              timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
        assert proc.returncode == 0, f"{doc}, python example {k + 1}:\n{block}\n{proc.stderr}"
