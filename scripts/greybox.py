#!/usr/bin/env python3
"""The reference a careful engineer fits to a rig recording (issue 21): a plain linear quarter car
(suspension and tire stiffness and damping, the wheel mass, the actuator's gain and first-order
lag free, the manual's body mass, every sensor gain 1), fitted on one recording, predicting
another. The diagnosis benchmark holds `improved.json` to it on a rig's second recording.

Written here with scipy, independent of the project's model: the linear equations of motion
(up positive, from the static equilibrium)

    M2 z2'' = -ks (z2 - z1) - cs (z2' - z1') + Fa
    m1 z1'' =  ks (z2 - z1) + cs (z2' - z1') - Fa + kt (q - z1) + ct (q' - z1')
    lag Fa' = g u - Fa

discretized exactly for inputs linear between their samples (scipy's first-order hold: the
recorded road and command as continuous signals, not a staircase), the road's rate from its
samples. Least squares (scipy's trust-region reflective) on
every recorded channel over the samples after a 2 s warm-up, each channel's mean removed and its
residual over its rms, from the manual's values and from a few starts around them.

    python scripts/greybox.py FIT.csv --baseline manual.json --validate OTHER.csv
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy import signal as sps
from scipy.optimize import least_squares

WARM_UP_S = 2.0
OUTPUTS = ("body_pos", "wheel_pos", "body_accel", "wheel_accel", "susp_travel")
NAMES = ("ks", "cs", "kt", "ct", "m1", "lag", "gain")


def read(path):
    """A recording (diagnosis.md's CSV) as a dict of float arrays."""
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


def simulate(theta: dict, m2: float, rec: dict) -> dict:
    """The linear quarter car `theta` (body mass `m2`) driven by the recording's road and
    actuator command, held over each sample."""
    ks, cs, kt, ct, m1, lag, g = (theta[n] for n in NAMES)
    # states z1, z1', z2, z2', Fa
    a = np.array([[0.0, 1.0, 0.0, 0.0, 0.0],
                  [-(ks + kt) / m1, -(cs + ct) / m1, ks / m1, cs / m1, -1.0 / m1],
                  [0.0, 0.0, 0.0, 1.0, 0.0],
                  [ks / m2, cs / m2, -ks / m2, -cs / m2, 1.0 / m2],
                  [0.0, 0.0, 0.0, 0.0, -1.0 / lag]])
    # inputs q, q', u
    b = np.array([[0.0, 0.0, 0.0],
                  [kt / m1, ct / m1, 0.0],
                  [0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0],
                  [0.0, 0.0, g / lag]])
    c = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 0.0], a[3], a[1], [-1.0, 0.0, 1.0, 0.0, 0.0]])
    d = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], b[3], b[1], [0.0, 0.0, 0.0]])
    t = rec["time"]
    dt = float(t[1] - t[0])
    ad, bd, cd, dd, _ = sps.cont2discrete((a, b, c, d), dt, method="foh")
    q = rec["road_height"]
    inputs = (q, np.gradient(q, dt), rec.get("actuator_force", np.zeros_like(q)))
    y = np.zeros((len(OUTPUTS), len(t)))
    for j, u in enumerate(inputs):
        # each input's transfer functions to the outputs, from rest (the recording starts at its
        # static equilibrium up to the warm-up the residuals skip)
        num, den = sps.ss2tf(ad, bd[:, j:j + 1], cd, dd[:, j:j + 1])
        for i in range(len(OUTPUTS)):
            y[i] += sps.lfilter(num[i], den, u)
    return {name: y[i] for i, name in enumerate(OUTPUTS)}


def nrmse(measured, predicted, skip):
    """rms of the residual (means removed) over rms(measured), after `skip` samples."""
    m, p = measured[skip:], predicted[skip:]
    r = (m - m.mean()) - (p - p.mean())
    return float(np.sqrt(np.mean(r**2)) / np.sqrt(np.mean(m**2)))


def channels_of(rec):
    return [c for c in OUTPUTS if c in rec]


def linear_values(p: dict) -> dict:
    """A parameter file's linear quarter car: its rates times their wear factors, the damper's mean
    slope, its actuator."""
    return {"ks": float(p.get("spring.c1", 1.0)) * float(p.get("degradation.k1", 1.0)),
            "cs": 0.5 * (float(p.get("damper.x2", 1.0)) + float(p.get("damper.x3", 1.0)))
            * float(p.get("degradation.k2", 1.0)),
            "kt": float(p.get("tire.c3", 1.0)) * float(p.get("degradation.k3", 1.0)),
            "m1": float(p.get("m1", 1.0)), "gain": float(p.get("actuator.gain", 1.0)),
            "lag": max(float(p.get("actuator.lag", 0.0)), 0.005), "ct": float(p.get("tire.damping", 0.0))}


def fit(rec: dict, manual: dict, also_from: tuple = ()) -> dict:
    """The linear quarter car fitted to `rec` from the manual's values (see the module docstring):
    the best of several starts (the manual's stiffnesses, a third and three times them, short and
    long actuator lags, either sign of the gain, and the parameter files `also_from`) refined."""
    m2 = float(manual.get("m2", 250.0)) + float(manual.get("payload.mass", 0.0))
    t = rec["time"]
    skip = int(round(WARM_UP_S / (t[1] - t[0])))
    chans = channels_of(rec)
    scale = {c: float(np.std(rec[c][skip:])) for c in chans}
    start = linear_values(manual)
    positive = ("ks", "cs", "kt", "ct", "m1", "lag")

    def packed(values):
        v = dict(values)
        v["ct"] = max(v["ct"], 1e-3 * 2.0 * np.sqrt(v["kt"] * v["m1"]))
        return np.array([np.log(v[n]) for n in positive] + [v["gain"]])

    def unpack(u):
        theta = {n: float(np.exp(u[i])) for i, n in enumerate(positive)}
        theta["gain"] = float(u[-1])
        return theta

    def residuals(u):
        try:
            y = simulate(unpack(u), m2, rec)
        except (np.linalg.LinAlgError, ValueError):
            return np.full(sum(len(rec[c]) - skip for c in chans), 1e3)
        out = []
        for c in chans:
            m, p = rec[c][skip:], y[c][skip:]
            out.append(((m - m.mean()) - (p - p.mean())) / (scale[c] * np.sqrt(len(m))))
        r = np.concatenate(out)
        return r if np.all(np.isfinite(r)) else np.full_like(r, 1e3)

    # within a factor 100 of the manual, a gain within 50 times the manual's either way
    centre = packed(start)
    span = np.array([np.log(100.0)] * len(positive) + [50.0 * max(abs(start["gain"]), 1.0)])
    lo, hi = centre - span, centre + span
    starts = []
    for factor in (1.0, 1 / 3, 3.0):
        for lag in (0.005, 0.03):
            for sign in (1.0, -1.0):
                v = {**start, "ks": factor * start["ks"], "kt": factor * start["kt"], "lag": lag,
                     "gain": sign * abs(start["gain"])}
                starts.append(packed(v))
    starts += [packed(linear_values(p)) for p in also_from]
    tried = []
    for u0 in starts:
        u0 = np.clip(u0, lo + 1e-9, hi - 1e-9)
        tried.append(least_squares(residuals, u0, method="trf", x_scale="jac", max_nfev=60, bounds=(lo, hi)))
    best = min(tried, key=lambda sol: sol.cost)
    best = least_squares(residuals, best.x, method="trf", x_scale="jac", max_nfev=500, bounds=(lo, hi))
    return {"m2": m2, **unpack(best.x), "cost": float(2.0 * best.cost)}


def validate(theta: dict, rec: dict) -> dict:
    """NRMSE per recorded channel of the fitted model on another recording."""
    y = simulate(theta, theta["m2"], rec)
    t = rec["time"]
    skip = int(round(WARM_UP_S / (t[1] - t[0])))
    return {c: nrmse(rec[c], y[c], skip) for c in channels_of(rec)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording")
    ap.add_argument("--baseline", required=True, help="the manual's parameter file (JSON)")
    ap.add_argument("--validate", help="a second recording to predict")
    args = ap.parse_args(argv)
    manual = json.loads(open(args.baseline).read())
    theta = fit(read(args.recording), manual)
    out = {"fit": theta}
    if args.validate:
        out["validation_nrmse"] = validate(theta, read(args.validate))
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
