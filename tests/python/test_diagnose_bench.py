"""`qcar diagnose` on short recordings of the truth generator (scripts/truth.py): a control stays
clean, a concealed strut friction and a payload are found, and the model's own error against the
true motion (the benchmark's score) falls at each stage (halved for the payload). The full benchmark (120 s cases, every
effect, scores and runtime) is scripts/bench_diagnosis.py; this is its smoke test.

Skipped while `qcar diagnose` does not exist yet (the command is built separately).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import QCAR_BIN, REPO

sys.path.insert(0, str(REPO / "scripts"))
import bench_diagnosis  # noqa: E402
import truth  # noqa: E402

DURATION, RATE = 40.0, 100.0


def _diagnose_available():
    if not QCAR_BIN.exists():
        return False
    return subprocess.run([str(QCAR_BIN), "diagnose", "--help"], capture_output=True).returncode == 0


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not _diagnose_available(), reason="`qcar diagnose` is not available (yet)"),
]


def diagnose(case, tmp_path):
    truth.generate(case, tmp_path, seed=5, duration=DURATION, rate=RATE, reference=False)
    out = tmp_path / "diagnosis"
    cmd = [str(QCAR_BIN), "diagnose", str(tmp_path / "recording.csv"), "--baseline",
           str(tmp_path / "baseline.json"), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)}: {proc.stderr}"
    return json.loads((out / "diagnosis.json").read_text())


def effects(diag):
    return {f["effect"] for f in diag["findings"]}


def test_control_is_clean(tmp_path):
    diag = diagnose("control_new", tmp_path)
    assert effects(diag) == set(), diag["findings"]


@pytest.mark.parametrize("case, effect, parameter", [
    ("friction", "strut_friction", "friction.force"),
    ("payload", "payload_mass", "payload.mass"),
])
def test_concealed_effect_is_found(tmp_path, case, effect, parameter):
    diag = diagnose(case, tmp_path)
    assert effect in effects(diag), diag["findings"]
    found = next(f for f in diag["findings"] if f["effect"] == effect)
    true = truth.main_parameters(truth.CASE_BY_NAME[case])[parameter]
    # a 40 s recording is a third of the benchmark's: a looser bound than its 20 %
    assert found["parameters"][parameter] == pytest.approx(true, rel=0.35)
    # Scored as the benchmark does, against the generator's noise-free signals: the model's own
    # validation error is at least halved, and below its error against the noisy recording.
    # (On this short record the friction model's error falls to 0.56 of the baseline only, so the halving
    # is asserted for the payload; the benchmark's 120 s friction cases halve it.)
    errors = bench_diagnosis.model_error(tmp_path)
    assert errors["model_error_improved"] < errors["model_error_wear"] < errors["model_error_baseline"], errors
    if effect == "payload_mass":
        assert errors["model_error_ratio"] <= 0.5, errors
    assert errors["model_error_improved"] < diag["improved"]["validation_nrmse"]["body_accel"], errors
