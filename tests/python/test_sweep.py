"""The fleet service-life sweep (scripts/sweep.py) on a Dask LocalCluster.

A small sweep (2 vehicles x 3 mileages, one scenario, 20.48 s at 100 Hz) is checked against the
native simulator run by hand with the same parameters and road, and the metrics are recomputed
here independently of `qcar metrics`: the Wk weighting from ISO 2631-1's analogue filter
definition (scipy), VDV, standard deviations, the lift-off count, and the modes of a linearization
written out here. Then: --resume redoes nothing (file mtimes), a deleted result is redone alone,
and a worker killed mid-sweep (os._exit, once) loses nothing and changes no result.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from scipy import optimize, signal

from conftest import PLAUSIBLE, QCAR_BIN, REPO, read_csv, run_native

SWEEP = REPO / "scripts" / "sweep.py"
GROUP2 = (0.95, 0.83, 0.70)
SMALL_SWEEP = ["--vehicles", "2", "--max-km", "300000", "--step-km", "150000", "--scenario", "D:30",
               "--duration", "20.48", "--rate", "100", "--workers", "2", "--seed", "7", "--spread", "0.3",
               "--no-progress"]
RUNS = 6


def sweep(out, *extra, timeout=120):
    proc = subprocess.run([sys.executable, str(SWEEP), "--out", str(out), *SMALL_SWEEP, *extra],
                          capture_output=True, text=True, timeout=timeout)
    return proc


def results(out):
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def run_files(out):
    return sorted((out / "runs").glob("*.json"))


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory, qcar_bin, fmu3_path):
    out = tmp_path_factory.mktemp("sweep") / "out"
    proc = sweep(out)
    assert proc.returncode == 0, proc.stderr
    return out


# ----------------------------------------------------------------- independent metric formulas

def wk_polynomials():
    """ISO 2631-1 Annex A, Wk: band limiting (f1 0.4 Hz high pass, f2 100 Hz low pass, Butterworth
    Q 1/sqrt2), a-v transition (f3 = f4 = 12.5 Hz, Q4 0.63), upward step (f5 2.37 Hz, Q5 0.91,
    f6 3.35 Hz, Q6 0.91), as numerator and denominator polynomials in s."""
    w = lambda f: 2 * math.pi * f  # noqa: E731
    q1 = 1 / math.sqrt(2)
    w1, w2, w3, w4, w5, w6 = w(0.4), w(100.0), w(12.5), w(12.5), w(2.37), w(3.35)
    parts = [
        ([1, 0, 0], [1, w1 / q1, w1**2]),                       # high pass
        ([w2**2], [1, w2 / q1, w2**2]),                         # low pass
        ([1 / w3, 1], [1 / w4**2, 1 / (0.63 * w4), 1]),         # a-v transition
        ([1, w5 / 0.91, w5**2], [1, w6 / 0.91, w6**2]),         # upward step
    ]
    b, a = np.array([1.0]), np.array([1.0])
    for num, den in parts:
        b, a = np.polymul(b, num), np.polymul(a, den)
    return b, a


def wk_weighted(accel, rate):
    """Wk applied by FFT to the record taken as one period."""
    n = len(accel)
    f = np.fft.rfftfreq(n, 1 / rate)
    b, a = wk_polynomials()
    _, h = signal.freqs(b, a, worN=2 * np.pi * f)
    return np.fft.irfft(np.fft.rfft(accel) * h, n)


def linear_modes(k1, k2, k3, p=PLAUSIBLE):
    """Natural frequencies [Hz] of the quarter car linearized about its static equilibrium (the
    damper's mean slope, as the project's linearization; x1 = 0 in `plausible`, so the damper's
    position term has no slope at rest), lowest first."""
    g, m1, m2 = p["gravity"], p["m1"], p["m2"]
    s0 = optimize.brentq(lambda s: k1 * (p["spring.c1"] * s + p["spring.c2"] * s**3) - m2 * g, 0, 1, xtol=1e-15)
    d0 = optimize.brentq(lambda d: k3 * (p["tire.c3"] * d + p["tire.c4"] * d**2 + p["tire.c5"] * d**3)
                         - (m1 + m2) * g, 0, 1, xtol=1e-15)
    ks = k1 * (p["spring.c1"] + 3 * p["spring.c2"] * s0**2)
    kt = k3 * (p["tire.c3"] + 2 * p["tire.c4"] * d0 + 3 * p["tire.c5"] * d0**2)
    c = k2 * 0.5 * (p["damper.x2"] + p["damper.x3"]) * p["damper.x5"]
    a = np.array([[0, 1, 0, 0],
                  [-(ks + kt) / m1, -c / m1, ks / m1, c / m1],
                  [0, 0, 0, 1],
                  [ks / m2, c / m2, -ks / m2, -c / m2]])
    lam = np.linalg.eigvals(a)
    return sorted(abs(x) / (2 * math.pi) for x in lam if x.imag > 1e-9)


def independent_metrics(run, params):
    t = run["time"]
    rate = (len(t) - 1) / (t[-1] - t[0])
    aw = wk_weighted(run["body_accel"], rate)
    tire = run["tire_force"]
    static_load = (params["m1"] + params["m2"]) * params["gravity"]
    modes = linear_modes(params["degradation.k1"], params["degradation.k2"], params["degradation.k3"])
    return {
        "weighted_rms_body_accel": float(np.sqrt(np.mean(aw**2))),
        "vdv": float((np.sum(aw**4) / rate) ** 0.25),
        "rms_susp_travel": float(np.std(run["susp_travel"])),
        "rms_dynamic_tire_load": float(np.std(tire)),
        "relative_dynamic_tire_load": float(np.std(tire) / static_load),
        "lift_off_share": float(np.mean(tire <= 0)),
        "body_mode_hz": modes[0],
        "wheel_hop_hz": modes[1],
    }


# ------------------------------------------------------------------------------------ tests

def test_wk_polynomials_match_the_standards_table():
    """The test's own Wk against ISO 2631-1 Table 3 (so the reference itself is checked)."""
    b, a = wk_polynomials()
    for f, table in [(0.5, 0.418), (1.0, 0.482), (2.0, 0.531), (4.0, 0.967), (8.0, 1.036), (16.0, 0.768),
                     (31.5, 0.405), (100.0, 0.0887)]:
        _, h = signal.freqs(b, a, worN=[2 * np.pi * f])
        assert abs(abs(h[0]) / table - 1) < 0.006, f


def test_sweep_metrics_match_the_native_simulator(small_sweep, tmp_path):
    rows = results(small_sweep)
    assert len(rows) == RUNS and {r["status"] for r in rows} == {"ok"}
    assert sorted({float(r["km"]) for r in rows}) == [0.0, 150000.0, 300000.0]
    vehicles = {r["vehicle"]: (float(r["m_spring"]), float(r["m_damper"]), float(r["m_tire"])) for r in rows}
    assert len(vehicles) == 2 and len(set(vehicles.values())) == 2, "each vehicle draws its own wear rates"

    # The road is `qcar road` with the recorded seed, exactly.
    road_file = small_sweep / "roads" / "D30.csv"
    again = tmp_path / "road.csv"
    subprocess.run([str(QCAR_BIN), "road", "--class", "D", "--speed", "30", "--duration", "20.48", "--rate", "100",
                    "--seed", rows[0]["road_seed"], "--out", str(again)], check=True)
    assert again.read_bytes() == road_file.read_bytes()
    road = read_csv(road_file)
    assert len(road) == 2048

    changed = []
    for row in rows:
        km = float(row["km"])
        m = vehicles[row["vehicle"]]
        # model.md's law with the vehicle's multipliers.
        k = [1 - mi * (1 - g) * km / 200000 for mi, g in zip(m, GROUP2)]
        assert [float(row[f"k{i}"]) for i in (1, 2, 3)] == pytest.approx(k, rel=1e-15, abs=1e-15)
        params = {**PLAUSIBLE, **{f"degradation.k{i + 1}": k[i] for i in range(3)}}
        work = tmp_path / row["run_id"]
        work.mkdir()
        native = run_native(road, params, work)
        expected = independent_metrics(native, params)
        for name, value in expected.items():
            got = float(row[name])
            assert got == pytest.approx(value, rel=1e-11, abs=1e-14), f"{row['run_id']} {name}: sweep {got}, native {value}"
        if km > 0:
            changed.append(expected["body_mode_hz"])
    # Wear must show: softer springs lower the body mode (guards against k never reaching the FMU).
    first = float(next(r for r in rows if float(r["km"]) == 0)["body_mode_hz"])
    assert all(f < first * 0.97 for f in changed)


METRIC_COLUMNS = ["weighted_rms_body_accel", "vdv", "crest_factor", "rms_susp_travel", "rms_dynamic_tire_load",
                  "relative_dynamic_tire_load", "lift_off_share", "body_mode_hz", "wheel_hop_hz",
                  "body_damping_ratio", "wheel_hop_damping_ratio"]


def assert_same_metrics(fmu, native, what):
    """Every metric of the native engine within 1e-9 relative of the FMU engine's."""
    for name in METRIC_COLUMNS:
        a, b = (math.nan if v in (None, "") else float(v) for v in (fmu[name], native[name]))
        if math.isnan(a):  # an overdamped mode has no frequency: then neither engine has one
            assert math.isnan(b), f"{what} {name}: fmu none, native {b!r}"
            continue
        assert b == pytest.approx(a, rel=1e-9, abs=0.0 if name != "lift_off_share" else 1e-15), \
            f"{what} {name}: fmu {a!r}, native {b!r}"


def test_native_engine_equals_the_fmu_engine_in_a_sweep(small_sweep, tmp_path):
    """`sweep.py --engine fmu` end to end (the FMU stepped by fmpy in the Dask workers) against
    the module's sweep, made by the default engine, native: every metric of every run."""
    native_record = json.loads(next(iter(run_files(small_sweep))).read_text())
    assert native_record["tools"]["engine"] == "native"
    out = tmp_path / "fmu"
    proc = sweep(out, "--engine", "fmu")
    assert proc.returncode == 0, proc.stderr
    fmu_rows, native_rows = results(out), results(small_sweep)
    assert [r["run_id"] for r in native_rows] == [r["run_id"] for r in fmu_rows]
    assert {r["status"] for r in native_rows} == {r["status"] for r in fmu_rows} == {"ok"}
    for fmu, native in zip(fmu_rows, native_rows):
        assert float(fmu["weighted_rms_body_accel"]) > 0.1 and float(fmu["rms_susp_travel"]) > 1e-4
        assert_same_metrics(fmu, native, fmu["run_id"])
    assert "engine `fmu`" in (out / "summary.md").read_text()
    record = json.loads(next(iter(run_files(out))).read_text())
    # The FMU engine's fingerprint: the FMU and the binary, no engine key (that is the native's).
    assert "engine" not in record["tools"] and len(record["tools"]["fmu_sha256"]) == 64
    assert 0 < record["seconds"] and record["samples"] == round(20.48 * 100)


OUTPUTS = ["body_accel", "wheel_accel", "body_pos", "wheel_pos", "body_vel", "wheel_vel", "susp_travel",
           "tire_compression", "spring_force", "damper_force", "tire_force", "susp_force"]


def engine_batch(engine, params, road, fmu3_path, qcar_bin, actuator_force=None):
    """A sweep task (sweep.make_batch) of one run with `params` over `road`, and the actuator
    command both engines apply."""
    import sweep as sweep_module
    run = {"run_id": f"run-{engine}", "road": road, "k": [params[n] for n in sweep_module.WEAR_NAMES]}
    batch = sweep_module.make_batch([run], params, engine, str(fmu3_path), str(qcar_bin))
    return {**batch, "actuator_force": actuator_force}


def test_native_engine_equals_the_fmu_engine_with_optional_physics(fmu3_path, qcar_bin):
    """Runs outside the base model (friction, bump stop, tire damping, a payload, a compliant top
    mount, the generic correction terms, an actuator command through a lag, the paper's cubic
    tanh) through both engines' task function: every metric, and every output's time series
    (the native engine's sweep_runs against the FMU stepped by fmpy), within 1e-9; and a run
    that cannot start."""
    sys.path.insert(0, str(REPO / "scripts"))
    import fmu_runner
    import qcar
    import sweep as sweep_module
    road = {"class": "D", "speed_mps": 25.0, "duration_s": 5.12, "rate_hz": 100.0, "seed": 11}
    samples, _ = sweep_module.scenario_road("fmu", str(qcar_bin), road)
    t = samples["time"]
    command = 400.0 * np.sin(2 * np.pi * 1.7 * t) + 150.0 * np.sign(np.sin(2 * np.pi * 0.6 * t))
    base = fmu_runner.parameter_set("plausible", str(fmu3_path))
    cases = {
        "friction_bump_stop_tire_damping": ({"friction.force": 60.0, "bump_stop.gap": 0.004,
                                             "bump_stop.stiffness": 2e5, "tire.damping": 150.0,
                                             "payload.mass": 35.0}, None),
        "top_mount": ({"top_mount.stiffness": 6e4, "top_mount.damping": 250.0}, None),
        "corrections": ({"correction.susp_d2": 3e5, "correction.susp_d3": -2e6, "correction.susp_v2": 400.0,
                         "correction.susp_dv": 5e3, "correction.susp_kc": 40.0, "correction.tire_d2": 8e5,
                         "correction.tire_d3": -1e7}, None),
        "actuator": ({"actuator.gain": 0.9, "actuator.lag": 0.004}, command),
        "paper_table1": (fmu_runner.parameter_set("paper-table1", str(fmu3_path)), None),
        "worn": ({"degradation.k1": 0.9, "degradation.k2": 0.7, "degradation.k3": 0.5}, None),
    }
    for name, (changes, actuator) in cases.items():
        params = {**base, "degradation.k1": 1.0, "degradation.k2": 1.0, "degradation.k3": 1.0, **changes}
        records = {engine: sweep_module.simulate_batch(engine_batch(engine, params, road, fmu3_path, qcar_bin,
                                                                    actuator))[0]
                   for engine in ("fmu", "native")}
        fmu, native = records["fmu"], records["native"]
        assert native["status"] == fmu["status"], (fmu.get("message"), native.get("message"))
        assert native["samples"] == fmu["samples"]
        if name != "paper_table1":  # the undamped set may diverge; then both stop at the same sample
            assert fmu["status"] == "ok" and fmu["samples"] == 512, fmu.get("message")
        if fmu["status"] != "ok":
            continue
        assert_same_metrics(fmu["metrics"], native["metrics"], name)
        assert fmu["comfort"] == native["comfort"]
        rows, failure, _ = fmu_runner.run_fmu(samples, params, outputs=OUTPUTS, fmu_path=str(fmu3_path),
                                              actuator_force=actuator)
        assert failure is None
        got = qcar.sweep_runs(params, [], np.empty((1, 0)), t, samples["road_height"], samples["road_velocity"],
                              actuator, outputs=OUTPUTS)
        for i, output in enumerate(OUTPUTS):
            want = rows[:, i]
            scale = max(np.max(np.abs(want)), 1e-300)
            np.testing.assert_allclose(got[output][0], want, rtol=1e-9, atol=1e-9 * scale,
                                       err_msg=f"{name}: {output}")
        # The physics is there: each case moves some output off the base model's.
        if name not in ("paper_table1",):
            plain = qcar.sweep_runs(base, [], np.empty((1, 0)), t, samples["road_height"],
                                    samples["road_velocity"], outputs=["susp_force"])
            assert np.max(np.abs(got["susp_force"][0] - plain["susp_force"][0])) > 1.0, name


def test_fleet_engine_batch_equals_single_runs_and_fails_runs_alone(fmu3_path, qcar_bin):
    """sweep_runs on a batch: each row's run equal to run_metrics of the same parameters (the
    single-run function), a refused value fails its run alone, bad arguments are one-line
    ValueErrors."""
    import qcar
    road = qcar.road("C", 20.0, 5.12, 100.0, seed=3)
    t, h, v = road["time"], road["road_height"], road["road_velocity"]
    names = ["degradation.k1", "degradation.k2", "tire.damping"]
    values = np.array([[1.0, 1.0, 0.0], [0.9, 0.7, 120.0], [0.9, -1.0, 0.0], [0.8, 0.6, 50.0]])
    res = qcar.sweep_runs("plausible", names, values, t, h, v)
    assert res["status"] == ["ok", "ok", "failed", "ok"]
    assert "degradation.k2 = -1 is below its declared minimum 0" in res["message"][2]
    assert math.isnan(res["vdv"][2]) and res["samples"][2] == 0
    for i in (0, 1, 3):
        params = {**PLAUSIBLE, **dict(zip(names, values[i]))}
        single = qcar.run_metrics(params, t.tolist(), h.tolist(), v.tolist())
        assert single["status"] == "ok" and res["samples"][i] == single["samples"] == len(t)
        m = single["metrics"]
        assert res["vdv"][i] == m["vdv"] and res["rms_susp_travel"][i] == m["rms_susp_travel"]
        assert res["body_mode_hz"][i] == m["mode_frequencies_hz"][0]
        assert res["wheel_hop_damping_ratio"][i] == m["mode_damping_ratios"][1]
        assert res["comfort"][i] == m["comfort"]
        assert 0 < res["model_seconds"][i] and 0 < res["metrics_seconds"][i]
    with pytest.raises(ValueError, match=r"^values has 2 columns, names has 3"):
        qcar.sweep_runs("plausible", names, values[:, :2], t, h, v)
    with pytest.raises(ValueError, match=r"^names: unknown parameter 'spring.c9'"):
        qcar.sweep_runs("plausible", ["spring.c9"], [[1.0]], t, h, v)
    with pytest.raises(ValueError, match=r"^names: 'body_accel' is not a parameter"):
        qcar.sweep_runs("plausible", ["body_accel"], [[1.0]], t, h, v)
    with pytest.raises(ValueError, match=r"^outputs: unknown output 'speed'"):
        qcar.sweep_runs("plausible", names, values, t, h, v, outputs=["speed"])
    with pytest.raises(ValueError, match=r"^road_height\[4\]: NaN is not finite"):
        qcar.sweep_runs("plausible", names, values, t, np.where(np.arange(len(h)) == 4, np.nan, h), v)


def test_sweep_outputs_percentiles_crossings_plots_summary(small_sweep):
    with open(small_sweep / "percentiles.csv", newline="") as f:
        pct = list(csv.DictReader(f))
    rows = results(small_sweep)
    at_300k = [float(r["weighted_rms_body_accel"]) for r in rows if float(r["km"]) == 300000]
    entry = next(e for e in pct if e["metric"] == "weighted_rms_body_accel" and float(e["km"]) == 300000)
    assert float(entry["p50"]) == pytest.approx(np.median(at_300k), rel=1e-12)
    assert float(entry["p10"]) == pytest.approx(np.percentile(at_300k, 10), rel=1e-12)
    with open(small_sweep / "crossings.csv", newline="") as f:
        crossings = list(csv.DictReader(f))
    assert {(c["metric"], c["fleet"]) for c in crossings} >= {("weighted_rms_body_accel", "median"),
                                                              ("weighted_rms_body_accel", "worst 10 %")}
    png = small_sweep / "plots" / "D30.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = (small_sweep / "summary.md").read_text()
    assert "Limit crossings" in summary and "6 ok" in summary


def test_crossing_mileage_is_interpolated():
    sys.path.insert(0, str(REPO / "scripts"))
    import sweep as sweep_module

    assert sweep_module.crossing_km([0, 100, 200], [1.0, 2.0, 4.0], 3.0) == (150.0, "")
    assert sweep_module.crossing_km([0, 100], [1.0, 2.0], 5.0)[0] is None
    assert sweep_module.crossing_km([0, 100], [6.0, 7.0], 5.0) == (0.0, "exceeded at 0 km")
    # A failed run counts as the worst: the percentile is infinite once it is reached.
    assert sweep_module.fleet_percentile([1.0, 2.0, math.inf], 50) == 2.0
    assert sweep_module.fleet_percentile([1.0, 2.0, math.inf], 90) == math.inf


def test_resume_redoes_nothing_and_only_what_is_missing(small_sweep, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(small_sweep, out)  # copy2: keeps the mtimes
    before = {p.name: p.stat().st_mtime_ns for p in run_files(out)}
    assert len(before) == RUNS
    proc = sweep(out, "--resume")
    assert proc.returncode == 0, proc.stderr
    assert f"{RUNS} already done, 0 to run" in proc.stdout
    assert {p.name: p.stat().st_mtime_ns for p in run_files(out)} == before
    assert results(out) == results(small_sweep)

    missing = out / "runs" / "D30_v0001_km150000.json"
    old = json.loads(missing.read_text())
    missing.unlink()
    proc = sweep(out, "--resume", "--workers", "1")  # one run to redo: one worker starts faster
    assert proc.returncode == 0, proc.stderr
    assert f"{RUNS - 1} already done, 1 to run" in proc.stdout
    after = {p.name: p.stat().st_mtime_ns for p in run_files(out)}
    assert {k: v for k, v in after.items() if k != missing.name} == {k: v for k, v in before.items()
                                                                     if k != missing.name}
    assert json.loads(missing.read_text())["metrics"] == old["metrics"]

    # Without --resume an existing sweep is not overwritten.
    proc = sweep(out)
    assert proc.returncode != 0 and "--resume" in proc.stderr


def test_resume_redoes_a_run_file_cut_short_and_counts_it_as_unreadable(small_sweep, tmp_path):
    """A run file a power cut left half written (or empty) does not parse: --resume redoes that
    run alone, says it was unreadable (not "made by another build") and writes the same result."""
    out = tmp_path / "out"
    shutil.copytree(small_sweep, out)
    cut, empty = out / "runs" / "D30_v0000_km300000.json", out / "runs" / "D30_v0001_km000000.json"
    whole = {p: json.loads(p.read_text()) for p in (cut, empty)}
    cut.write_text(cut.read_text()[: len(cut.read_text()) // 2])
    empty.write_text("")
    proc = sweep(out, "--resume", "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    assert f"{RUNS - 2} already done, 2 to run (2 unreadable (cut short or empty), redone)" \
        in proc.stdout, proc.stdout
    assert "another FMU" not in proc.stdout
    for path, record in whole.items():
        assert json.loads(path.read_text())["metrics"] == record["metrics"], path.name
    assert results(out) == results(small_sweep)


def test_resume_redoes_the_runs_of_another_build(small_sweep, tmp_path, fmu3_path):
    """A rebuilt FMU (here: the same FMU with one more documentation file, so another sha256)
    makes --resume redo every run, with the same results."""
    out = tmp_path / "out"
    shutil.copytree(small_sweep, out)
    rebuilt = tmp_path / "QuarterCar-rebuilt.fmu"
    with zipfile.ZipFile(fmu3_path) as src, zipfile.ZipFile(rebuilt, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item.filename))
        dst.writestr("documentation/rebuilt.txt", "another build\n")
    proc = sweep(out, "--resume", "--fmu", str(rebuilt))
    assert proc.returncode == 0, proc.stderr
    assert f"0 already done, {RUNS} to run ({RUNS} made by another FMU or qcar build, redone)" in proc.stdout
    records = [json.loads(p.read_text()) for p in run_files(out)]
    assert all(len(r["tools"]["fmu_sha256"]) == 64 for r in records)
    assert results(out) == results(small_sweep)
    proc = sweep(out, "--resume", "--fmu", str(rebuilt))
    assert proc.returncode == 0 and f"{RUNS} already done, 0 to run" in proc.stdout, proc.stdout


def test_a_killed_worker_loses_nothing(small_sweep, tmp_path):
    out, marker = tmp_path / "out", tmp_path / "crashed"
    proc = sweep(out, "--inject-worker-crash", str(marker))
    assert proc.returncode == 0, proc.stderr
    assert marker.exists(), "the fault injection did not fire"
    killed_pid = marker.read_text().strip()
    records = [json.loads(p.read_text()) for p in run_files(out)]
    assert len(records) == RUNS and all(r["status"] == "ok" for r in records)
    # The run the dead worker had started was redone in another process.
    assert all(r["worker"].rsplit(":", 1)[1] != killed_pid for r in records)
    # results.csv holds nothing that depends on where or when a run ran: equal to the byte.
    assert (out / "results.csv").read_bytes() == (small_sweep / "results.csv").read_bytes()


@pytest.mark.parametrize("bad, says", [
    (["--max-km", "400001"], "400000"),
    (["--scenario", "Z:30"], "--scenario"),
    (["--step-km", "0"], "--step-km"),
    (["--safety-limit", "comfort=1"], "--safety-limit"),
    (["--vehicles", "two"], "--vehicles"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, bad, says):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(SWEEP), "--out", str(out), *bad], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and lines[0].startswith("sweep.py: error:"), proc.stderr
    assert not out.exists()
