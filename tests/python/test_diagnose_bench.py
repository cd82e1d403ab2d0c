"""`qcar diagnose` on short recordings of the truth generator (scripts/truth.py), scored as the
benchmark scores them (scripts/bench_diagnosis.py): a car behind imperfect sensors with a lighter
body stays clean with its sensors and body calibrated, a concealed strut friction is found, the
laboratory rig (the manual off by up to 3 times, an actuator of unknown gain and lag, position
encoders only) is calibrated to its truth and validated on its second recording, and the model's
own error against the true motion falls; a body-only control stays clean (no finding, not
unexplained) and a damper curve outside the model is never given a wrong library name.
test_diagnose_weighed.py holds the manual weighed against missing physics. The full benchmark (every case, three seeds, 120 s) is
scripts/bench_diagnosis.py; this is its smoke test in the test command.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from conftest import QCAR_BIN, REPO

sys.path.insert(0, str(REPO / "scripts"))
import bench_diagnosis  # noqa: E402
import truth  # noqa: E402

DURATION, RATE = 40.0, 100.0


@pytest.fixture(scope="module")
def qcar():
    # the test command builds it first: a missing binary is a failure, not a skip
    assert QCAR_BIN.exists(), f"{QCAR_BIN} is missing: build it (cargo build --release)"
    return QCAR_BIN


def diagnose(case, tmp_path, qcar, seed=5, duration=DURATION, rate=RATE, against_truth=True):
    """Generates `case`, diagnoses it with its engineer's options and scores it; `against_truth`
    False skips the scores that read the case's directory (the model error against the true
    motion, a rig's linear grey-box fit)."""
    tr = truth.generate(case, tmp_path, seed=seed, duration=duration, rate=rate, reference=False)
    out = tmp_path / "diagnosis"
    options = [str(tmp_path / o) if o.endswith(".csv") else o for o in tr["diagnose_options"]]
    cmd = [str(qcar), "diagnose", str(tmp_path / "recording.csv"), "--baseline",
           str(tmp_path / "baseline.json"), *options, "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)}: {proc.stderr}"
    diag = json.loads((out / "diagnosis.json").read_text())
    improved = json.loads((out / "improved.json").read_text())
    return tr, diag, bench_diagnosis.score(tr, diag, improved, 0.0, "", tmp_path if against_truth else None)


def test_a_lighter_body_behind_imperfect_sensors_is_calibration_not_physics(tmp_path, qcar):
    tr, diag, row = diagnose("light_body", tmp_path, qcar)
    assert row["verdict"] == "clean", diag["findings"]
    assert diag["unexplained"] is False
    for e in row["estimates"]:
        assert e["ok"], e
    payload = diag["calibration"]["parameters"]["payload.mass"]
    assert payload["value"] < 0 and not payload["at_bound"]


def test_a_concealed_friction_is_found_and_the_model_error_falls(tmp_path, qcar):
    tr, diag, row = diagnose("friction", tmp_path, qcar)
    assert row["named"], row["verdict"]
    p = row["params"][0]
    # a 40 s recording is a third of the benchmark's: a looser bound than its 20 %
    assert p["rel_error"] < 0.35, p
    assert row["model_error_improved"] < row["model_error_calibrated"] < row["model_error_baseline"], row


def test_the_rig_is_calibrated_to_its_truth_and_validated_on_its_second_recording(tmp_path, qcar):
    tr, diag, row = diagnose("rig", tmp_path, qcar, seed=2)
    assert row["verdict"] == "clean", diag["findings"]
    for e in row["estimates"]:
        assert e["ok"], e
    # the scale the recording cannot fix is named, the body mass held
    assert "payload.mass" in diag["calibration"]["held"]
    assert any(n.startswith("payload.mass with") for n in diag["calibration"]["not_identifiable"])
    assert diag["split"]["validation_file"].endswith("validation.csv")
    assert row["second_file_ratio"] <= bench_diagnosis.SECOND_FILE_TARGET, row


def test_a_body_acceleration_alone_on_a_worn_car_is_clean(tmp_path, qcar):
    """Controls score `unexplained` too: a false alarm fails as a false finding does."""
    tr, diag, row = diagnose("body_only_control", tmp_path, qcar)
    assert diag["recording"]["channels"] == ["body_accel"]
    assert row["verdict"] == "clean", (diag["findings"], diag["unexplained"])


def test_a_damper_curve_outside_the_model_is_never_called_friction(tmp_path, qcar):
    """A measured, lagging damper curve (truth.py's outside physics): named in kind (a series
    compliance, a top mount) or flagged unexplained, never a wrong library name that gains more
    than 0.1 on the validation data; a fitted generic correction improves the true motion."""
    tr, diag, row = diagnose("damper_curve", tmp_path, qcar)
    assert row["kind"] == "outside"
    assert not row["wrong_names"], diag["findings"]
    assert row["named"], row["verdict"]
    if "correction_ratio" in row:
        assert row["model_error_improved"] < row["model_error_calibrated"], row


def test_the_generic_correction_follows_a_measured_damper_curve(tmp_path, qcar):
    """On a longer recording of the damper curve (60 s at 200 Hz) the generic correction is fitted,
    and the model with it (and whatever is named on top of it) errs against the true motion by at
    most the benchmark's target fraction of the wear-and-calibration fit's error."""
    tr, diag, row = diagnose("damper_curve", tmp_path, qcar, duration=60.0, rate=200.0)
    assert not row["wrong_names"], diag["findings"]
    assert diag["unexplained"] is True
    assert "correction_ratio" in row, diag["findings"]
    assert row["correction_ratio"] <= bench_diagnosis.CORRECTION_TARGET, row


def test_the_c_loop_timer_builds_and_states_a_runtime_at_the_targets_machine_speed(tmp_path):
    # The benchmark's machine reference must build on a fresh machine, or every runtime loses its
    # scaling without anyone noticing.
    exe = bench_diagnosis.build_c_loop(tmp_path)
    assert exe is not None and exe.exists()
    ns = bench_diagnosis.time_c_loop(exe)
    # One RK4 step with four tanh and every output: tens to hundreds of nanoseconds, not a
    # loop the compiler removed (well under 1 ns) nor a broken timer.
    assert ns is not None and 5.0 < ns < 5000.0, ns
    row = {"seconds": 10.0, "c_loop_ns": 2 * bench_diagnosis.TARGETS_C_LOOP_NS}
    assert bench_diagnosis.at_target_speed(row) == pytest.approx(5.0)
    assert math.isnan(bench_diagnosis.at_target_speed({"seconds": 10.0, "c_loop_ns": None}))
