#!/usr/bin/env python3
"""Benchmark: the spectral estimators of `qcar spectra` against scipy.signal on the same 1e6
samples, measured in one run on this machine, printed as a ratio. Not a test.

    .venv/bin/python scripts/bench_spectra.py [--samples 1000000] [--nperseg 256] [--repeats 10]

How the Rust side is timed: parsing a 1e6-row CSV would dominate a timing of the whole command,
so the hidden flag `qcar spectra FILE --input x --output y --bench REPEATS` reads the file once and
then times the estimators in memory, printing the best of REPEATS as JSON: `spectra_s` (FFT
planning, Gxx, Gyy, Gxy, coherence, |H1| and unwrapped phase, |H2| and the random errors) and
`xcorr_s` (the normalized cross-correlation over +-max-lag). Nothing is written with --bench.

The scipy side, best of the same number of repeats on the same samples:
- `scipy (welch x, welch y, csd, coherence)`: the calls a scipy user makes for these estimates
  (`coherence` recomputes the three spectra internally), plus H1/H2/phase/errors with numpy;
- `scipy minimal (welch x, welch y, csd)`: the three spectra once, coherence and the rest from
  them with numpy (the fastest way to the same numbers with scipy);
- `scipy.signal.correlate(method='fft')` for the cross-correlation, normalized the same way.

Needs the release binary (`cargo build --release`); uses target/release/qcar (or $QCAR_BIN).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import signal

ROOT = Path(__file__).resolve().parents[1]


def best_of(repeats, fn):
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--nperseg", type=int, default=256)
    ap.add_argument("--overlap", type=float, default=0.5)
    ap.add_argument("--max-lag", type=float, default=5.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args()

    qcar = Path(os.environ.get("QCAR_BIN", ROOT / "target" / "release" / "qcar"))
    if not qcar.exists():
        sys.exit(f"{qcar} not found: run `cargo build --release` first")

    rng = np.random.default_rng(7)
    n, fs = args.samples, args.rate
    x = rng.standard_normal(n)
    r, theta = 0.97, 2 * np.pi * 10.0 / fs
    y = signal.lfilter([0.2, 0.1], [1.0, -2 * r * np.cos(theta), r * r], x)
    y += 0.01 * rng.standard_normal(n)
    t = np.arange(n) / fs

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.csv"
        print(f"writing {n} samples to {path} ...", file=sys.stderr)
        with open(path, "w") as f:
            f.write("time,x,y\n")
            f.write("\n".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(t.tolist(), x.tolist(), y.tolist())))
            f.write("\n")
        cmd = [str(qcar), "spectra", str(path), "--input", "x", "--output", "y",
               "--nperseg", str(args.nperseg), "--overlap", str(args.overlap),
               "--max-lag", str(args.max_lag), "--bench", str(args.repeats)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rust = json.loads(proc.stdout)

    noverlap = int(np.floor(args.overlap * args.nperseg))
    kw = dict(fs=fs, window="hann", nperseg=args.nperseg, noverlap=noverlap, detrend="constant")

    def derived(pxx, pyy, pxy, cxy, nd):
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = pxy / pxx
            np.abs(h1)
            np.degrees(np.unwrap(np.angle(h1)))
            np.abs(pyy / np.conj(pxy))
            g = np.sqrt(cxy)
            np.sqrt(np.maximum(1 - cxy, 0)) / (g * np.sqrt(2 * nd))
            1 / (g * np.sqrt(nd))
            np.sqrt(2) * (1 - cxy) / (g * np.sqrt(nd))

    def scipy_user():
        _, pxx = signal.welch(x, scaling="density", **kw)
        _, pyy = signal.welch(y, scaling="density", **kw)
        _, pxy = signal.csd(x, y, scaling="density", **kw)
        _, cxy = signal.coherence(x, y, **kw)
        derived(pxx, pyy, pxy, cxy, rust["averages"])

    def scipy_minimal():
        _, pxx = signal.welch(x, scaling="density", **kw)
        _, pyy = signal.welch(y, scaling="density", **kw)
        _, pxy = signal.csd(x, y, scaling="density", **kw)
        cxy = np.abs(pxy) ** 2 / pxx / pyy
        derived(pxx, pyy, pxy, cxy, rust["averages"])

    lag = rust["max_lag_samples"]

    def scipy_xcorr():
        xc, yc = x - x.mean(), y - y.mean()
        full = signal.correlate(yc, xc, mode="full", method="fft")
        full[n - 1 - lag: n + lag] / (n * xc.std() * yc.std())

    user_s = best_of(args.repeats, scipy_user)
    minimal_s = best_of(args.repeats, scipy_minimal)
    xcorr_s = best_of(args.repeats, scipy_xcorr)

    print(f"{n} samples, nperseg {args.nperseg}, overlap {args.overlap} ({rust['averages']} averages), "
          f"+-{lag} lags; best of {args.repeats} (CSV read once by qcar in {rust['read_s']:.2f} s, not timed)")
    print(f"  qcar spectra estimators               {rust['spectra_s'] * 1e3:9.2f} ms")
    print(f"  scipy welch x, welch y, csd, coherence {user_s * 1e3:9.2f} ms   ratio scipy/qcar {user_s / rust['spectra_s']:6.2f}")
    print(f"  scipy minimal (welch x, welch y, csd)  {minimal_s * 1e3:9.2f} ms   ratio scipy/qcar {minimal_s / rust['spectra_s']:6.2f}")
    print(f"  qcar cross-correlation                {rust['xcorr_s'] * 1e3:9.2f} ms")
    print(f"  scipy.signal.correlate (fft)           {xcorr_s * 1e3:9.2f} ms   ratio scipy/qcar {xcorr_s / rust['xcorr_s']:6.2f}")


if __name__ == "__main__":
    main()
