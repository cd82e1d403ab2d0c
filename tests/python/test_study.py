"""The short study end to end: `scripts/study.py --short` drives the FMU through fmpy, then
`qcar study-report` writes the report. Checks that every promised output exists, that the
measurements the verdicts use agree with scipy.signal on the run files themselves, that the Bendat
and Piersol table reproduces the paper's 0.10 / 0.118 / 0.003 from their formulas, that the report
is deterministic, and that a broken manifest fails in one line without writing anything.
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from conftest import QCAR_BIN, REPO

LABELS = {"**confirmed**", "**contradicted**", "**not testable**"}
TABLES = ["setup", "verdicts", "road", "resonances", "wear", "wear_attribution", "seed_check",
          "errors", "comfort", "mileage", "measurements"]
FIGURES = ["road", "coherence", "xcorr", "transfer", "phase", "psd_body_accel", "time_histories",
           "mileage"]


def report(runs, out):
    return subprocess.run([str(QCAR_BIN), "study-report", "--runs", str(runs), "--out", str(out)],
                          capture_output=True, text=True)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    runs = root / "runs"
    sim = subprocess.run([sys.executable, str(REPO / "scripts" / "study.py"), "--short",
                          "--out", str(runs)], capture_output=True, text=True)
    assert sim.returncode == 0, sim.stderr
    out = root / "out"
    r = report(runs, out)
    assert r.returncode == 0, r.stderr
    return runs, out


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def measurement(out, key):
    (row,) = [r for r in rows(out / "tables" / "measurements.csv") if r["key"] == key]
    return float(row["value"]) if row["value"] else None


def run_columns(runs, run_id):
    manifest = json.loads((runs / "manifest.json").read_text())
    (run,) = [r for r in manifest["runs"] if r["id"] == run_id]
    data = np.genfromtxt(runs / run["file"], delimiter=",", names=True)
    return data["road_height"], data["body_accel"]


def test_every_output_is_written(study):
    runs, out = study
    md = (out / "report.md").read_text()
    for section in ["## What was run", "## 1. Verdicts", "## 2. The road", "## 4. Resonances",
                    "## 5. Statistical errors", "## 6. Ride comfort"]:
        assert section in md
    assert "<table>" in (out / "report.html").read_text()
    for name in TABLES:
        assert (out / "tables" / f"{name}.csv").stat().st_size > 0
        json.loads((out / "tables" / f"{name}.json").read_text())
        assert f"`tables/{name}.csv`" in md
    for name in FIGURES:
        assert (out / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    verdicts = rows(out / "tables" / "verdicts.csv")
    assert len(verdicts) == 19
    assert {v["verdict"] for v in verdicts} <= LABELS
    manifest = json.loads((runs / "manifest.json").read_text())
    for run in manifest["runs"]:
        spectra = out / "spectra" / run["id"] / "spectra.json"
        assert spectra.exists() == ("failure" not in run and "error" not in run), run["id"]


def test_the_verdicts_numbers_agree_with_scipy_on_the_run_files(study):
    runs, out = study
    for run_id, key in [("plausible_g1_short", "coherence_dip_short_plausible_g1"),
                        ("linear-copy_g1_short", "coherence_dip_short_linear_g1")]:
        x, y = run_columns(runs, run_id)
        f, c = signal.coherence(x, y, fs=100.0, nperseg=256, noverlap=128)
        band = (f >= 0.5) & (f <= 5.0)
        assert measurement(out, key) == pytest.approx(c[band].min(), rel=1e-9)
    # The short record's averages and its PSD random error.
    assert measurement(out, "averages_short") == 7
    assert measurement(out, "psd_random_short") == pytest.approx(1 / np.sqrt(7), rel=1e-12)


def test_the_error_table_reproduces_the_papers_figures(study):
    _, out = study
    table = rows(out / "tables" / "errors.csv")
    (quoted,) = [r for r in table if r["case"] == "the paper, as quoted"]
    assert (float(quoted["psd_random"]), float(quoted["csd_random"]), float(quoted["bias"])) == (
        0.10, 0.118, 0.003)
    full = [r for r in table if r["reproduces"] == "0.10, 0.118, 0.003"]
    assert len(full) == 1 and full[0]["averages"] == "100" and full[0]["samples"] == "102400"
    assert float(full[0]["psd_random"]) == pytest.approx(1 / np.sqrt(100))
    assert float(full[0]["csd_random"]) == pytest.approx(1 / (np.sqrt(0.72) * 10))
    assert float(full[0]["bias"]) == pytest.approx((1 / 10.24 / 1.03) ** 2 / 3)
    (short,) = [r for r in table if r["case"].startswith("paper's record")]
    assert short["averages"] == "7" and short["reproduces"] == "none"


def test_the_report_is_deterministic(study, tmp_path):
    runs, out = study
    again = tmp_path / "again"
    r = report(runs, again)
    assert r.returncode == 0, r.stderr
    for folder in ["tables", "figures", "spectra"]:
        first = sorted(p.relative_to(out) for p in (out / folder).rglob("*") if p.is_file())
        second = sorted(p.relative_to(again) for p in (again / folder).rglob("*") if p.is_file())
        assert first == second
        for p in first:
            assert (out / p).read_bytes() == (again / p).read_bytes(), p


def test_a_broken_manifest_fails_in_one_line_and_writes_nothing(study, tmp_path):
    runs, _ = study
    broken = tmp_path / "runs"
    shutil.copytree(runs, broken)
    manifest = json.loads((broken / "manifest.json").read_text())
    manifest["runs"] = manifest["runs"][1:]
    (broken / "manifest.json").write_text(json.dumps(manifest))
    out = tmp_path / "out"
    r = report(broken, out)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "manifest.json" in r.stderr and "no run of set plausible" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("value", ["1e101", "-1.7e308"])
def test_a_huge_finite_value_in_a_run_or_road_file_is_refused_naming_its_line(study, tmp_path,
                                                                             value):
    """Values beyond ±1e100 (`qcar::timeseries::MAX_MAGNITUDE`) in a run file's `body_accel` and
    in a road file's `road_height`: `qcar study-report` refuses each naming the file, its line and
    its column, and writes nothing."""
    runs, _ = study
    manifest = json.loads((runs / "manifest.json").read_text())
    targets = [(manifest["runs"][0]["file"], "body_accel"),
               (next(iter(manifest["roads"].values()))["file"], "road_height")]
    for k, (name, column) in enumerate(targets):
        broken = tmp_path / f"runs{k}"
        shutil.copytree(runs, broken)
        lines = (broken / name).read_text().split("\n")
        header_line = next(i for i, line in enumerate(lines) if not line.startswith("#"))
        j = lines[header_line].split(",").index(column)
        row = header_line + 40
        fields = lines[row].split(",")
        fields[j] = value
        lines[row] = ",".join(fields)
        (broken / name).write_text("\n".join(lines))
        out = tmp_path / f"out{k}"
        r = report(broken, out)
        assert r.returncode == 2, r.stdout
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert f"{name}:{row + 1}:" in r.stderr and f"column '{column}'" in r.stderr, r.stderr
        assert not out.exists()
