"""`qcar diagnose` against its contract (../shared/spec/diagnosis.md): a recording made from the
native simulator's output (5 kHz road so that its held input is close to a continuous road,
decimated to 200 Hz, sensor noise and accelerometer biases), the keys and types of diagnosis.json, improved.json applied to the FMU as fmpy start values
reproducing the improved fit, and bad recordings refused with exit status 2, one line, nothing
written."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import QCAR_BIN, make_road, rms, run_native

RATE = 200.0
FINE_DT = 2e-4  # the native simulation's road and communication step
DECIMATE = 25  # 5 kHz -> 200 Hz
CHANNELS = ["body_accel", "wheel_accel", "susp_travel"]
BIASES = {"body_accel": 0.04, "wheel_accel": -0.08, "susp_travel": 0.0}


def make_recording(path, params, duration=40.0, noise=0.03, seed=1, rms_m=0.008):
    """Writes a recording of `params` simulated by `qcar simulate`; returns the road and the
    measured channels at 200 Hz."""
    road = make_road(duration, rms=rms_m, f_lo=0.3, f_hi=25.0, seed=seed, dt=FINE_DT)
    out = run_native(road, params, path.parent)
    idx = np.arange(0, len(road), DECIMATE)
    rng = np.random.default_rng(seed + 100)
    t = road["time"][idx]
    cols = {"time": t, "road_height": road["road_height"][idx]}
    for c in CHANNELS:
        x = np.asarray(out[c], float)[idx]
        cols[c] = x + BIASES[c] + noise * rms(x) * rng.standard_normal(len(x))
    with open(path, "w") as f:
        f.write("# source: qcar simulate + noise (test_diagnose.py)\n")
        f.write(",".join(cols) + "\n")
        for k in range(len(t)):
            f.write(",".join(repr(float(cols[c][k])) for c in cols) + "\n")
    return cols


def diagnose(recording, out_dir, *extra):
    cmd = [str(QCAR_BIN), "diagnose", str(recording), "--out", str(out_dir), *map(str, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def hermite_upsample(t, q, factor):
    """The road as the diagnosis sees it: cubic Hermite with Catmull-Rom tangents, evaluated at
    the midpoints of `factor` equal substeps per sample interval (so that the FMU's held input
    over each substep is the interpolated road at the substep's centre), and its derivative."""
    h = t[1] - t[0]
    m = np.empty_like(q)
    m[1:-1] = 0.5 * (q[2:] - q[:-2])
    m[0] = q[1] - q[0]
    m[-1] = q[-1] - q[-2]
    n = len(q) - 1
    s = (np.arange(factor) + 0.5) / factor
    k = np.repeat(np.arange(n), factor)
    s = np.tile(s, n)
    s2, s3 = s * s, s * s * s
    p1, p2, m1, m2 = q[k], q[k + 1], m[k], m[k + 1]
    value = (2 * s3 - 3 * s2 + 1) * p1 + (s3 - 2 * s2 + s) * m1 + (-2 * s3 + 3 * s2) * p2 + (s3 - s2) * m2
    slope = ((6 * s2 - 6 * s) * p1 + (3 * s2 - 4 * s + 1) * m1 + (-6 * s2 + 6 * s) * p2 + (3 * s2 - 2 * s) * m2) / h
    times = t[0] + (np.repeat(np.arange(n), factor) + np.tile(np.arange(factor), n) / factor) * h
    return times, value, slope


@pytest.fixture(scope="module")
def friction_case(tmp_path_factory, qcar_bin):
    work = tmp_path_factory.mktemp("diagnose")
    truth = {"friction.force": 60.0, "degradation.k2": 0.9}
    rec = work / "recording.csv"
    cols = make_recording(rec, truth, duration=40.0, seed=3)
    out = work / "out"
    proc = diagnose(rec, out)
    return work, rec, cols, out, proc


def test_exit_status_and_contract_keys(friction_case):
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    assert "finding" in proc.stdout
    d = json.loads((out / "diagnosis.json").read_text())
    assert list(d) == ["recording", "split", "baseline", "degradation", "mismatch", "findings",
                       "improved", "unexplained"]
    r = d["recording"]
    assert set(r) == {"file", "samples", "rate_hz", "channels"}
    assert isinstance(r["file"], str) and r["samples"] == len(cols["time"])
    assert isinstance(r["samples"], int) and abs(r["rate_hz"] - RATE) < 1e-6
    assert r["channels"] == CHANNELS
    assert set(d["split"]) == {"fit_s", "validation_s"}
    fit, val = d["split"]["fit_s"], d["split"]["validation_s"]
    assert fit[0] == 0.0 and abs(val[1] - 40.0) < 1e-9 and fit[1] == val[0]
    assert abs((val[1] - val[0]) / 40.0 - 0.3) < 0.01
    for key in ("baseline", "improved"):
        assert set(d[key]) == {"validation_nrmse"}
        assert set(d[key]["validation_nrmse"]) == set(CHANNELS)
    assert set(d["degradation"]) == {"k1", "k2", "k3", "validation_nrmse"}
    assert all(isinstance(d["degradation"][k], float) for k in ("k1", "k2", "k3"))
    m = d["mismatch"]
    assert set(m) == {"frequency_bands_hz", "state_regions", "time_windows_s"}
    for band in m["frequency_bands_hz"] + m["time_windows_s"]:
        assert len(band) == 2 and band[0] < band[1]
    for region in m["state_regions"]:
        assert set(region) == {"signal", "from", "to"}
        assert region["signal"] in ("susp_travel", "susp_velocity", "tire_compression")
    assert isinstance(d["unexplained"], bool)
    for f in d["findings"]:
        assert set(f) == {"effect", "parameters", "evidence", "validation_gain"}
        assert isinstance(f["evidence"], str) and isinstance(f["validation_gain"], float)
    names = [f["effect"] for f in d["findings"]]
    assert names and names[0] == "strut_friction", names
    assert abs(d["findings"][0]["parameters"]["friction.force"] - 60.0) < 12.0
    assert d["improved"]["validation_nrmse"]["body_accel"] <= 0.5 * d["degradation"]["validation_nrmse"]["body_accel"]
    for name in ("report.md", "improved.json", "frf.png", "restoring_force.png",
                 "residual_spectra.png", "time_windows.png"):
        assert (out / name).stat().st_size > 100, name


def test_signals_csv_reproduces_the_reported_nrmse(friction_case):
    """signals.csv (recording beside the three models) recomputes diagnosis.json's validation
    NRMSE with numpy, and its measured columns are the recording minus a constant bias."""
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    sig = np.genfromtxt(out / "signals.csv", delimiter=",", names=True, dtype=None, encoding="utf-8",
                        deletechars="")
    assert len(sig) == len(cols["time"])
    assert np.array_equal(sig["time"], cols["time"])
    segment = sig["segment"]
    val = segment == "validation"
    assert abs(sig["time"][val][0] - d["split"]["validation_s"][0]) < 1e-9
    assert set(segment) == {"warmup", "fit", "validation"}
    for c in CHANNELS:
        offset = cols[c] - sig[c]
        assert np.ptp(offset) < 1e-9 * max(1.0, rms(cols[c])), c
        if c == "susp_travel":
            assert np.max(np.abs(offset)) < 1e-15
        for model, key in (("baseline", "baseline"), ("wear", "degradation"), ("improved", "improved")):
            err = sig[c][val] - sig[f"{c}.{model}"][val]
            nrmse = rms(err) / rms(cols[c][val])
            if model == "improved":  # the biases written are the final model's
                assert abs(nrmse - d[key]["validation_nrmse"][c]) < 2e-5, (c, model, nrmse)
            else:
                assert nrmse > 0.0


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_improved_json_reproduces_the_fit_in_the_fmu(friction_case, version, request):
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    fmu = request.getfixturevalue(f"fmu{version[-1]}_path")
    improved = json.loads((out / "improved.json").read_text())
    d = json.loads((out / "diagnosis.json").read_text())
    t, q = cols["time"], cols["road_height"]
    factor = 20  # 0.25 ms communication steps
    times, value, slope = hermite_upsample(t, q, factor)
    signal = np.zeros(len(times), dtype=[("time", float), ("road_height", float), ("road_velocity", float)])
    signal["time"], signal["road_height"], signal["road_velocity"] = times, value, slope
    dt = (t[1] - t[0]) / factor
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", start_values=improved, input=signal,
                       output=CHANNELS, output_interval=dt, stop_time=float(t[-1]))
    sim_t = np.asarray(res["time"])
    k_fit0 = int(round(2.0 * RATE))
    k_split = int(np.searchsorted(t, d["split"]["validation_s"][0] - 1e-9))
    for c in CHANNELS:
        sim = np.interp(t, sim_t, np.asarray(res[c]))
        meas = cols[c]
        bias = np.mean(meas[k_fit0:k_split]) - np.mean(sim[k_fit0:k_split]) if "accel" in c else 0.0
        err = meas[k_split:] - sim[k_split:] - bias
        nrmse = rms(err) / rms(meas[k_split:])
        expected = d["improved"]["validation_nrmse"][c]
        assert abs(nrmse - expected) < 0.01 + 0.05 * expected, (c, nrmse, expected)


def write_rows(path, header, rows, comments=()):
    with open(path, "w") as f:
        for c in comments:
            f.write(f"# {c}\n")
        f.write(header + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")


def good_rows(n=4001, rate=200.0):
    return [[repr(k / rate), "0.001", "0.1", "0.2"] for k in range(n)]


@pytest.mark.parametrize("case", ["missing_column", "nan", "non_monotone", "too_short"])
def test_bad_recordings_exit_2_and_write_nothing(tmp_path, qcar_bin, case):
    rows = good_rows()
    header = "time,road_height,body_accel,wheel_accel"
    if case == "missing_column":
        header = "time,road_height,wheel_accel,x"
    elif case == "nan":
        rows[10][2] = "NaN"
    elif case == "non_monotone":
        rows[10][0] = rows[8][0]
    elif case == "too_short":
        rows = rows[:2000]
    rec = tmp_path / "bad.csv"
    write_rows(rec, header, rows, comments=["speed_mps: 20"])
    out = tmp_path / "out"
    proc = diagnose(rec, out)
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "bad.csv" in lines[0] and "column '" in lines[0], lines[0]
    line = {"missing_column": ":2:", "nan": ":13:", "non_monotone": ":13:", "too_short": ":2002:"}[case]
    assert line in lines[0], lines[0]
    assert not out.exists() or not any(out.iterdir())
