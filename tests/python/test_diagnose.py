"""`qcar diagnose` against its contract (../shared/spec/diagnosis.md).

The recordings are made here from the native simulator's output (a 5 kHz road, so that its held
input is close to a continuous road, decimated to 200 Hz) through sensors this file defines: a
gain, a delay (a whole number of 5 kHz samples, so it is exact), an offset and white noise per
channel. Checked against what this file put in, not against what the tool prints:

- the keys and types of diagnosis.json, the calibration's estimates against the sensors and car
  made here, the finding and its main parameter;
- signals.csv: every reported validation NRMSE recomputed with numpy, for every model and channel;
- improved.json run unchanged in both FMUs and in `qcar simulate` (equal to each other), seen
  through the reported sensor gains and delays, reproduces the tool's own prediction;
- --validate-with a second recording, and a rig with position encoders only;
- bad recordings and options refused with exit status 2, one line, nothing written.
"""

import json
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import QCAR_BIN, make_road, rms, run_native

RATE = 200.0
FINE_DT = 2e-4  # the native simulation's road and communication step
DECIMATE = 25  # 5 kHz -> 200 Hz
CHANNELS = ["body_accel", "wheel_accel", "susp_travel"]
# The sensors of the recordings: gain, delay [s] (a multiple of FINE_DT), offset, noise / rms.
SENSORS = {
    "body_accel": (1.05, 0.003, 0.04, 0.03),
    "wheel_accel": (0.97, 0.0012, -0.08, 0.03),
    "susp_travel": (1.0, 0.0, 0.0005, 0.02),
}
TRUTH = {"friction.force": 60.0, "degradation.k2": 0.9, "payload.mass": 40.0}


def make_recording(path, params, duration=40.0, seed=1, rms_m=0.008, sensors=SENSORS,
                   channels=CHANNELS):
    """Writes a recording of `params` simulated by `qcar simulate`, measured by `sensors`; returns
    its columns."""
    road = make_road(duration, rms=rms_m, f_lo=0.3, f_hi=25.0, seed=seed, dt=FINE_DT)
    out = run_native(road, params, path.parent)
    idx = np.arange(int(round(0.5 / FINE_DT)), len(road), DECIMATE)  # the first 0.5 s dropped
    rng = np.random.default_rng(seed + 100)
    t = road["time"][idx] - road["time"][idx[0]]
    cols = {"time": t, "road_height": road["road_height"][idx]}
    for c in channels:
        gain, delay, offset, noise = sensors[c]
        lag = int(round(delay / FINE_DT))
        x = np.asarray(out[c], float)[idx - lag]
        cols[c] = gain * x + offset + noise * rms(x) * rng.standard_normal(len(x))
    with open(path, "w") as f:
        f.write("# source: qcar simulate through sensors of test_diagnose.py\n")
        f.write(",".join(cols) + "\n")
        for k in range(len(t)):
            f.write(",".join(repr(float(cols[c][k])) for c in cols) + "\n")
    return cols


def diagnose(recording, out_dir, *extra):
    cmd = [str(QCAR_BIN), "diagnose", str(recording), "--out", str(out_dir), *map(str, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def read_signals(path):
    return np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8",
                         deletechars="")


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
    rec = work / "recording.csv"
    cols = make_recording(rec, TRUTH, duration=40.0, seed=3)
    out = work / "out"
    proc = diagnose(rec, out)
    return work, rec, cols, out, proc


def test_contract_keys_and_types(friction_case):
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    assert list(d) == ["recording", "split", "baseline", "degradation", "calibration", "mismatch",
                       "findings", "improved", "unexplained"]
    r = d["recording"]
    assert set(r) == {"file", "samples", "rate_hz", "channels", "derived", "band_limited"}
    assert isinstance(r["file"], str) and r["samples"] == len(cols["time"])
    assert isinstance(r["samples"], int) and abs(r["rate_hz"] - RATE) < 1e-6
    assert r["channels"] == CHANNELS and r["derived"] == {} and r["band_limited"] == {}
    assert set(d["split"]) == {"fit_s", "validation_s", "excitation_warning"}
    assert d["split"]["excitation_warning"] is None  # a stationary road
    fit, val = d["split"]["fit_s"], d["split"]["validation_s"]
    duration = cols["time"][-1]
    assert fit[0] == 0.0 and abs(val[1] - duration) < 1e-9 and fit[1] == val[0]
    assert abs((val[1] - val[0]) / duration - 0.3) < 0.01
    for key in ("baseline", "degradation"):
        assert set(d[key]["validation_nrmse"]) == set(CHANNELS)
    assert set(d["degradation"]) == {"k1", "k2", "k3", "validation_nrmse", "validation_nrmse_model"}
    assert set(d["improved"]) == {"degradation", "validation_nrmse", "validation_nrmse_model",
                                  "validation_nrmse_model_held", "residual_over_noise"}
    for key in ("degradation", "improved"):
        assert set(d[key]["validation_nrmse_model"]) == set(CHANNELS)
    assert set(d["improved"]["degradation"]) == {"k1", "k2", "k3"}
    assert set(d["improved"]["residual_over_noise"]) == set(CHANNELS)
    c = d["calibration"]
    assert set(c) == {"parameters", "sensors", "not_identifiable", "held", "escalated"}
    assert c["escalated"] is None  # the baseline is right but for the wear and the payload
    assert {"degradation.k1", "degradation.k2", "degradation.k3", "payload.mass"} <= set(c["parameters"])
    for p in c["parameters"].values():
        assert isinstance(p["value"], float) and isinstance(p["at_bound"], bool)
        assert p["sd"] is None or p["sd"] >= 0
    assert set(c["sensors"]) == set(CHANNELS)
    for s in c["sensors"].values():
        assert {"gain", "delay_s", "offset", "prior", "at_bound"} <= set(s)
    assert isinstance(c["not_identifiable"], list)
    m = d["mismatch"]
    assert set(m) == {"frequency_bands_hz", "state_regions", "time_windows_s"}
    for band in m["frequency_bands_hz"] + m["time_windows_s"]:
        assert len(band) == 2 and band[0] < band[1]
    for region in m["state_regions"]:
        assert set(region) == {"signal", "from", "to"}
        assert region["signal"] in ("susp_travel", "susp_velocity", "tire_compression")
    assert isinstance(d["unexplained"], bool)
    for f in d["findings"]:
        assert set(f) == {"effect", "parameters", "evidence", "validation_gain", "validation_gain_model",
                          "confirmed"}
        assert isinstance(f["evidence"], str) and isinstance(f["validation_gain"], float)
        assert f["confirmed"] == (f["validation_gain"] >= 0.05)
    for name in ("report.md", "improved.json", "signals.csv", "frf.png", "restoring_force.png",
                 "residual_spectra.png", "time_windows.png"):
        assert (out / name).stat().st_size > 100, name


def test_calibration_recovers_the_sensors_and_car_and_the_friction_is_found(friction_case):
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    sensors = d["calibration"]["sensors"]
    # (The tool sees the road at 200 Hz, interpolated; the car here drove its 5 kHz samples: the
    # wheel's acceleration, the most sensitive to the road's finest detail, by about 1 %.)
    for c, (gain, delay, offset, _) in SENSORS.items():
        assert sensors[c]["gain"] == pytest.approx(gain, abs=0.015), (c, sensors[c])
        assert sensors[c]["delay_s"] == pytest.approx(delay, abs=5e-4), (c, sensors[c])
    parameters = d["calibration"]["parameters"]
    assert parameters["payload.mass"]["value"] == pytest.approx(40.0, abs=4.0), parameters
    assert d["improved"]["degradation"]["k2"] == pytest.approx(0.9, abs=0.02)
    # A heavier body and worn damper are calibration, not findings: only the friction is.
    assert [f["effect"] for f in d["findings"]] == ["strut_friction"], d["findings"]
    assert d["findings"][0]["parameters"]["friction.force"] == pytest.approx(60.0, rel=0.1)
    assert d["findings"][0]["validation_gain"] > 0.2
    assert d["unexplained"] is False
    assert d["findings"][0]["confirmed"] is True
    # The summary names the finding (and no other), confirmed, and leads with the model alone.
    lines = [line for line in proc.stdout.splitlines() if line.startswith("finding:")]
    assert len(lines) == 1 and "strut_friction" in lines[0] and "confirmed" in lines[0], proc.stdout
    assert proc.stdout.startswith("validation NRMSE, model alone"), proc.stdout
    # The final model's validation error is the noise put in here, and the noise the tool
    # estimated from the recording is that noise: the residual's rms over residual_over_noise.
    sig = read_signals(out / "signals.csv")
    val, fit = sig["segment"] == "validation", sig["segment"] == "fit"
    for c, (gain, _, offset, noise) in SENSORS.items():
        # measured = gain * clean + offset + noise * rms(clean) * N(0, 1), rms over the recording
        sigma = noise * rms(cols[c] - offset) / np.sqrt(gain**2 + noise**2)
        floor = sigma / rms(cols[c][val])
        got = d["improved"]["validation_nrmse"][c]
        assert 0.95 * floor < got < 1.3 * floor, (c, got, floor)
        pred = sig[f"{c}.improved"]
        residual = cols[c][val] - pred[val] - np.mean(cols[c][fit] - pred[fit])
        implied = rms(residual) / d["improved"]["residual_over_noise"][c]
        assert implied == pytest.approx(sigma, rel=0.25), (c, implied, sigma)


def test_sensor_priors_given_on_the_command_line_are_the_ones_fitted(friction_case, tmp_path):
    """--sensor-gain and --sensor-delay end to end, against the sensors this file put in: a
    tolerance narrower than the true gain error ends at its bound and is flagged, the last of two
    overrides of one channel wins, a fixed gain or delay is not estimated at all."""
    _, rec, _, _, _ = friction_case
    out = tmp_path / "out"
    proc = diagnose(rec, out, "--sensor-gain", "body_accel=0.02", "--sensor-gain", "wheel_accel=free",
                    "--sensor-gain", "wheel_accel=fixed", "--sensor-delay", "susp_travel=fixed")
    assert proc.returncode == 0, proc.stderr
    sensors = json.loads((out / "diagnosis.json").read_text())["calibration"]["sensors"]
    body, wheel, travel = sensors["body_accel"], sensors["wheel_accel"], sensors["susp_travel"]
    # body_accel reads 5 % high (SENSORS): within 2 % it ends at 1.02, flagged
    assert SENSORS["body_accel"][0] > 1.02
    assert body["gain"] == pytest.approx(1.02, abs=1e-9) and body["at_bound"] is True, body
    assert "±2 %" in body["prior"], body
    # the last override of wheel_accel (fixed) wins over the first (free)
    assert wheel["gain"] == 1.0 and wheel["gain_sd"] is None, wheel
    assert "fixed" in wheel["prior"], wheel
    # a fixed delay: exactly 0, no standard error; the gain is still estimated (within 5 %)
    assert travel["delay_s"] == 0.0 and travel["delay_sd"] is None, travel
    assert travel["gain_sd"] is not None and abs(travel["gain"] - 1.0) <= 0.05 + 1e-12, travel


def test_the_held_figure_is_improved_json_run_by_qcar_simulate(friction_case, tmp_path):
    """validation_nrmse_model_held is what `qcar simulate` makes of improved.json on the recording
    (its samples held over each interval), recomputed here with numpy: offsets from the fit
    segment, NRMSE over the validation segment."""
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    road = tmp_path / "road.csv"
    with open(road, "w") as f:
        f.write("time,road_height\n")
        for t, q in zip(cols["time"], cols["road_height"]):
            f.write(f"{float(t)!r},{float(q)!r}\n")
    run = tmp_path / "run.csv"
    sim = subprocess.run([str(QCAR_BIN), "simulate", "--params", str(out / "improved.json"), "--road", str(road),
                          "--out", str(run)], capture_output=True, text=True)
    assert sim.returncode == 0, sim.stderr
    y = np.genfromtxt(run, delimiter=",", names=True)
    t = cols["time"]
    fit = (t >= d["split"]["fit_s"][0] + 2.0) & (t < d["split"]["fit_s"][1])
    val = t >= d["split"]["validation_s"][0]
    for c in CHANNELS:
        offset = np.mean(cols[c][fit] - y[c][fit])
        nrmse = rms(cols[c][val] - y[c][val] - offset) / rms(cols[c][val])
        assert nrmse == pytest.approx(d["improved"]["validation_nrmse_model_held"][c], rel=1e-3), c


def test_signals_csv_reproduces_every_reported_nrmse(friction_case):
    """signals.csv (recording beside the three models) recomputes every validation NRMSE of
    diagnosis.json with numpy, and its measured columns are the recording minus a constant."""
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    sig = read_signals(out / "signals.csv")
    assert len(sig) == len(cols["time"])
    assert np.array_equal(sig["time"], cols["time"])
    val = sig["segment"] == "validation"
    assert abs(sig["time"][val][0] - d["split"]["validation_s"][0]) < 1e-9
    assert set(sig["segment"]) == {"warmup", "fit", "validation"}
    fit = sig["segment"] == "fit"
    for c in CHANNELS:
        offset = cols[c] - sig[c]
        assert np.ptp(offset) < 1e-9 * max(1.0, rms(cols[c])), c
        assert offset[0] == pytest.approx(d["calibration"]["sensors"][c]["offset"], rel=1e-4, abs=1e-12)
        for model, key in (("baseline", "baseline"), ("calibrated", "degradation"), ("improved", "improved")):
            pred = sig[f"{c}.{model}"]
            # each model's own offset: the mean over the fit segment
            bias = np.mean(cols[c][fit] - pred[fit])
            nrmse = rms(cols[c][val] - pred[val] - bias) / rms(cols[c][val])
            assert nrmse == pytest.approx(d[key]["validation_nrmse"][c], rel=1e-4), (c, model)


def delayed(t, y, delay):
    """y read `delay` late at the times t (linear interpolation of a fine series)."""
    return np.interp(t - delay, t, y, left=y[0])


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_improved_json_runs_unchanged_in_the_fmu_and_in_qcar_simulate(friction_case, version, request, tmp_path):
    work, rec, cols, out, proc = friction_case
    assert proc.returncode == 0, proc.stderr
    fmu = request.getfixturevalue(f"fmu{version[-1]}_path")
    improved = json.loads((out / "improved.json").read_text())
    d = json.loads((out / "diagnosis.json").read_text())
    sig = read_signals(out / "signals.csv")
    t, q = cols["time"], cols["road_height"]
    factor = 40  # 0.125 ms communication steps
    times, value, slope = hermite_upsample(t, q, factor)
    signal = np.zeros(len(times), dtype=[("time", float), ("road_height", float), ("road_velocity", float)])
    signal["time"], signal["road_height"], signal["road_velocity"] = times, value, slope
    dt = (t[1] - t[0]) / factor
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", start_values=improved, input=signal,
                       output=CHANNELS, output_interval=dt, stop_time=float(t[-1]))
    native = run_native(signal, improved, tmp_path)
    fine_t = np.asarray(res["time"])
    val = sig["segment"] == "validation"
    for c in CHANNELS:
        fmu_c = np.asarray(res[c])
        # the same core: the FMU and qcar simulate agree to rounding
        n = min(len(fmu_c), len(native[c]))
        scale = rms(fmu_c)
        assert np.max(np.abs(fmu_c[:n] - np.asarray(native[c])[:n])) <= 1e-9 * scale, c
        # Seen through the reported sensor, the FMU gives the diagnosis's own prediction. (An
        # output read after a step holds the road of that step's middle, 62.5 us old: the tire
        # force, and so wheel_accel, lags the continuous road the diagnosis uses by that much.)
        s = d["calibration"]["sensors"][c]
        pred = s["gain"] * np.interp(t - s["delay_s"], fine_t, fmu_c, left=fmu_c[0])
        err = rms(pred[val] - sig[f"{c}.improved"][val]) / rms(sig[f"{c}.improved"][val])
        assert err < (1e-2 if c == "wheel_accel" else 2e-3), (c, err)


def test_a_second_recording_validates(tmp_path, qcar_bin):
    first = make_recording(tmp_path / "a.csv", TRUTH, duration=30.0, seed=11)
    make_recording(tmp_path / "b.csv", TRUTH, duration=30.0, seed=12)
    out = tmp_path / "out"
    proc = diagnose(tmp_path / "a.csv", out, "--validate-with", tmp_path / "b.csv")
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    assert set(d["split"]) == {"fit_s", "validation_file", "excitation_warning"}
    assert d["split"]["fit_s"] == [0.0, pytest.approx(first["time"][-1])]
    assert d["split"]["validation_file"].endswith("b.csv")
    sig = read_signals(out / "validation_signals.csv")
    b = np.genfromtxt(tmp_path / "b.csv", delimiter=",", names=True, skip_header=1)
    val = sig["segment"] == "validation"
    assert np.array_equal(sig["time"], b["time"])
    for c in CHANNELS:
        pred = sig[f"{c}.improved"]
        bias = np.mean(b[c][val] - pred[val])  # the second file's own offset
        nrmse = rms(b[c][val] - pred[val] - bias) / rms(b[c][val])
        assert nrmse == pytest.approx(d["improved"]["validation_nrmse"][c], rel=1e-4), c
    assert [f["effect"] for f in d["findings"]] == ["strut_friction"]


def test_a_rig_with_position_encoders_only(tmp_path, qcar_bin):
    """body_pos and wheel_pos only: accepted, accelerations derived with a stated filter."""
    sensors = {"body_pos": (1.0, 0.0, 0.001, 0.01), "wheel_pos": (1.0, 0.0, -0.002, 0.01)}
    make_recording(tmp_path / "rig.csv", {"degradation.k2": 0.8}, duration=30.0, seed=4,
                   sensors=sensors, channels=list(sensors))
    out = tmp_path / "out"
    proc = diagnose(tmp_path / "rig.csv", out)
    assert proc.returncode == 0, proc.stderr
    d = json.loads((out / "diagnosis.json").read_text())
    assert d["recording"]["channels"] == ["body_pos", "wheel_pos"]
    derived = d["recording"]["derived"]
    assert set(derived) == {"body_accel", "wheel_accel"}
    assert "low-pass" in derived["body_accel"] and "body_pos" in derived["body_accel"]
    assert "low-pass" in (out / "report.md").read_text()
    assert d["findings"] == []
    assert d["improved"]["degradation"]["k2"] == pytest.approx(0.8, abs=0.03)
    for c in ("body_pos", "wheel_pos"):
        assert d["improved"]["validation_nrmse"][c] < 0.05


def write_rows(path, header, rows, comments=()):
    with open(path, "w") as f:
        for c in comments:
            f.write(f"# {c}\n")
        f.write(header + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")


def good_rows(n=4001, rate=200.0):
    return [[repr(k / rate), "0.001", "0.1", "0.2"] for k in range(n)]


def check_refused(proc, out, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not out.exists() or not any(out.iterdir())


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
    line = {"missing_column": ":2:", "nan": ":13:", "non_monotone": ":13:", "too_short": ":2002:"}[case]
    check_refused(diagnose(rec, out), out, "bad.csv", "column '", line)


def test_bad_options_exit_2_and_write_nothing(tmp_path, qcar_bin):
    rec = tmp_path / "ok.csv"
    write_rows(rec, "time,road_height,body_accel,wheel_accel", good_rows())
    out = tmp_path / "out"
    check_refused(diagnose(rec, out, "--calibrate", "spring.c9"), out, "--calibrate", "spring.c9")
    check_refused(diagnose(rec, out, "--calibrate", "solver.step"), out, "solver.step")
    check_refused(diagnose(rec, out, "--calibrate", "spring.c1=lots"), out, "--calibrate", "spring.c1=lots")
    check_refused(diagnose(rec, out, "--calibrate", "tire.c3=0"), out, "--calibrate", "tire.c3=0")
    # a sensor prior for a channel the recording does not have, and one for no channel at all
    check_refused(diagnose(rec, out, "--sensor-gain", "body_pos=free"), out, "--sensor-gain", "body_pos")
    check_refused(diagnose(rec, out, "--sensor-delay", "elbow=2"), out, "--sensor-delay", "elbow")
    other = tmp_path / "other.csv"
    write_rows(other, "time,road_height,body_accel", [r[:3] for r in good_rows()])
    check_refused(diagnose(rec, out, "--validate-with", other), out, "other.csv", "--validate-with")
