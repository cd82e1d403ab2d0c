"""Hostile sizes under a memory limit (issue 30, "Hardening"): every command and API function that
takes a size (a segment length, an overlap, a lag range, a road's duration times its rate, a
sample interval's substeps, control steps) is run in a child process whose address space is
limited to 2 GB (`RLIMIT_AS`, as `ulimit -v`), with sizes far past the data or the stated limits.
Each must give its one-line error naming the argument, with a non-zero exit status (a command)
or a `ValueError` (a function), write nothing, and stay under 500 MB of resident memory (the
children's peak, `getrusage`); the child is given 10 s, the refusals take milliseconds
(measured and printed, not asserted: the machines are noisy)."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

LIMIT_BYTES = 2 * 1024**3
PEAK_LIMIT_MB = 500
TIMEOUT_S = 10
ENV = dict(os.environ, OPENBLAS_NUM_THREADS="1", RAYON_NUM_THREADS="1", OMP_NUM_THREADS="1")


def limited():
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


# Runs the command as its only child and writes that child's peak resident set [MB] to the file
# named by QCAR_PEAK_FILE (getrusage of its own children: nothing else is counted).
PEAK_WRAPPER = """
import os, resource, subprocess, sys
code = subprocess.run(sys.argv[1:]).returncode
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
open(os.environ["QCAR_PEAK_FILE"], "w").write(repr(peak))
sys.exit(code if code >= 0 else 128 - code)
"""


def run_limited(args, cwd):
    """`args` under the address-space limit: (the process, seconds, its peak resident set [MB])."""
    peak_file = Path(cwd) / ".peak"
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", PEAK_WRAPPER, *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, preexec_fn=limited,
                          timeout=TIMEOUT_S, env=dict(ENV, QCAR_PEAK_FILE=str(peak_file)))
    seconds = time.perf_counter() - start
    peak = float(peak_file.read_text())
    peak_file.unlink()
    return proc, seconds, peak


def write_series(path, n, columns=("x", "y"), dt=0.01):
    lines = ["time," + ",".join(columns)]
    for k in range(n):
        lines.append(f"{k * dt!r}," + ",".join(f"{0.001 * ((k * 7 + j) % 5)!r}"
                                              for j in range(len(columns))))
    path.write_text("\n".join(lines) + "\n")


def one_line(text):
    lines = text.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0], f"not one line: {text[:1000]!r}"
    return lines[0]


def _cli_cases(tmp):
    short = tmp / "short.csv"
    write_series(short, 10)
    gap = tmp / "gap.csv"
    gap.write_text("time,road_height\n0,0\n0.01,0\n1000000000,0\n")
    road = tmp / "road.csv"
    road.write_text("time,road_height\n" + "".join(f"{k * 0.01!r},0\n" for k in range(50)))
    spectra = ["spectra", short, "--input", "x", "--output", "y", "--out", tmp / "spectra_out"]
    return [
        ("spectra --nperseg 1e9", spectra + ["--nperseg", 1_000_000_000], "nperseg",
         tmp / "spectra_out"),
        ("spectra --nperseg 2^22 on 10 samples", spectra + ["--nperseg", 4_194_304],
         "nperseg", tmp / "spectra_out"),
        ("road 1e9 s at 1 MHz", ["road", "--duration", "1e9", "--rate", "1e6", "--out",
                                 tmp / "road_out.csv"], "duration x rate", tmp / "road_out.csv"),
        ("road 1e5 s at 1e5 Hz", ["road", "--duration", "1e5", "--rate", "1e5", "--f-max", "10",
                                  "--out", tmp / "road_out.csv"], "duration x rate",
         tmp / "road_out.csv"),
        ("simulate a gap of 1e9 s", ["simulate", "--road", gap, "--out", tmp / "sim_out.csv"],
         "substeps", tmp / "sim_out.csv"),
        ("simulate --control-substeps 1e12", ["simulate", "--road", road, "--controller",
                                              "skyhook", "--control-substeps", 10**12, "--out",
                                              tmp / "sim_out.csv"], "--control-substeps",
         tmp / "sim_out.csv"),
    ]


def test_commands_refuse_hostile_sizes_under_a_memory_limit(qcar_bin, tmp_path):
    for label, args, needle, output in _cli_cases(tmp_path):
        proc, seconds, peak = run_limited([qcar_bin, *args], tmp_path)
        assert proc.returncode != 0, f"{label}: exit status 0\n{proc.stdout[:500]}"
        line = one_line(proc.stderr)
        assert needle in line, f"{label}: {line!r} does not name {needle!r}"
        assert not output.exists(), f"{label}: {output} was written"
        assert peak < PEAK_LIMIT_MB, f"{label}: {peak:.0f} MB"
        print(f"{label}: refused in {seconds * 1000:.0f} ms, {peak:.0f} MB: {line[:100]}")


def test_a_lag_range_past_the_data_is_the_data_s_under_a_memory_limit(qcar_bin, tmp_path):
    """`--max-lag 1e300` s on 10 samples: lags up to the series' n - 1 (documented), not 1e302
    of them."""
    short = tmp_path / "short.csv"
    write_series(short, 10)
    out = tmp_path / "spectra_out"
    proc, seconds, peak = run_limited([qcar_bin, "spectra", short, "--input", "x", "--output", "y",
                                 "--nperseg", 8, "--max-lag", "1e300", "--out", out], tmp_path)
    assert proc.returncode == 0, proc.stderr
    lags = json.loads((out / "spectra.json").read_text())["xcorr_lag_s"]
    assert len(lags) == 2 * 10 - 1
    assert peak < PEAK_LIMIT_MB, f"{peak:.0f} MB"
    print(f"--max-lag 1e300 on 10 samples: {len(lags)} lags in {seconds * 1000:.0f} ms, {peak:.0f} MB")


API = textwrap.dedent(r'''
    import sys, time
    import numpy as np
    import qcar
    x = np.zeros(10)
    t = np.array([0.0, 0.01, 1e9])
    cases = {
        "welch nperseg=10**9": lambda: qcar.welch(np.zeros(0), 100.0, nperseg=10**9),
        "welch nperseg=2**22 on 10 samples": lambda: qcar.welch(x, 100.0, nperseg=2**22),
        "welch noverlap=10**12": lambda: qcar.welch(x, 100.0, nperseg=8, noverlap=10**12),
        "csd nperseg=10**9": lambda: qcar.csd(x, x, 100.0, nperseg=10**9),
        "coherence nperseg=2**22": lambda: qcar.coherence(x, x, 100.0, nperseg=2**22),
        "transfer nperseg=10**9": lambda: qcar.transfer(x, x, 100.0, nperseg=10**9),
        "road 1e9 s": lambda: qcar.road(duration=1e9, rate=1e6),
        "simulate a gap of 1e9 s": lambda: qcar.simulate("plausible", t, np.zeros(3)),
        "sweep_runs a gap of 1e9 s": lambda: qcar.sweep_runs(
            "plausible", ["degradation.k2"], np.ones((1, 1)), t, np.zeros(3)),
    }
    needles = {"welch noverlap=10**12": "noverlap",
               "road 1e9 s": "duration x rate", "simulate a gap of 1e9 s": "substeps",
               "sweep_runs a gap of 1e9 s": "substeps"}
    for label, call in cases.items():
        start = time.perf_counter()
        try:
            result = call()
        except ValueError as e:
            text = str(e)
            ok = "\n" not in text and needles.get(label, "nperseg") in text
            print(f"{'ok' if ok else 'BAD'}\t{label}\t{(time.perf_counter() - start) * 1000:.0f} ms\t{text[:150]}")
            continue
        except BaseException as e:
            print(f"BAD\t{label}\t{type(e).__name__}: {str(e)[:150]}")
            continue
        if label.startswith("sweep_runs") and result["status"][0] != "ok":
            ok = needles[label] in result["message"][0]
            print(f"{'ok' if ok else 'BAD'}\t{label}\t{(time.perf_counter() - start) * 1000:.0f} ms\t{result['message'][0][:150]}")
            continue
        print(f"BAD\t{label}\tno error")
''')


def test_api_functions_refuse_hostile_sizes_under_a_memory_limit(tmp_path):
    pytest.importorskip("qcar")
    script = tmp_path / "api.py"
    script.write_text(API)
    proc, seconds, peak = run_limited([sys.executable, script], tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().split("\n")
    assert len(lines) == 9, proc.stdout
    bad = [line for line in lines if not line.startswith("ok\t")]
    assert not bad, "\n".join(bad)
    # numpy and the module loaded, every refusal made: the process's peak.
    assert peak < PEAK_LIMIT_MB, f"{peak:.0f} MB"
    print(proc.stdout)
