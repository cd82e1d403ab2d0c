#!/usr/bin/env python3
"""Independent truth generator for the diagnosis benchmark (issue 4, "Proof on concealed effects").

It writes synthetic "measured" recordings of a quarter car whose physics is known, so that
`qcar diagnose` can be scored against the truth. Independence is the point: nothing here imports or
reads the project's model code; the equations are written from `../shared/spec/model.md` alone and
integrated with a high-accuracy adaptive integrator (DOP853, rtol 1e-10, atol 1e-12, max step 1 ms)
instead of the project's fixed-step RK4, so an error common to both implementations would have to
be an error in the specification.

What is simulated
- model.md in its up-positive frame: static equilibrium s0, D0 by root finding, eqs. 4 to 6 with the
  wear factors k1..k3, and all five optional effects of model.md (strut friction Fc*tanh(sdot/v_eps),
  bump stop kb*max(0, d - gap), tire lift-off clamp, tire damping ct*Ddot, payload mass).
- One effect outside the project's library: an elastic damper top mount (a rubber mount of stiffness
  km in series between the damper rod and the body; the spring keeps its own seat on the body, as in a
  dual-path mount). The mount node is massless, so the damper force equals the mount force km*u and
  the mount deflection u is a fifth state: udot = sdot - Vd(km*u), where Vd inverts eq. 5 in the
  damper velocity (closed form: eq. 5 is quadratic in the velocity on each side of zero). Its
  signature is a damper force that lags the velocity above km/(2 pi c) (30 to 50 Hz for 400 kN/m):
  less damping of the wheel hop and a stiffer wheel-to-body path at high frequency, which no
  library term reproduces.
- The road: an ISO 8608 random-phase multisine synthesized here from the class formula
  Gd(n) = 16e-6 * 4^i m^3 * (n / n0)^-2, n0 = 0.1 cycles/m, 0.025 to 3 cycles/m, at speed v, plus
  optional humps and potholes (h sin^4 in space). Height, velocity and acceleration are summed
  exactly on a grid of at least 4 kHz by inverse FFT and interpolated by quintic Hermite polynomials,
  so the integrator sees a C2 function of time and the tire-damping term gets the true road velocity.
- A pre-roll of 3 s (road faded in from flat) before the recording starts, so the recording starts
  mid-drive as a real one does, and the anti-alias filters have settled.
- Sensors (the DAQ): per channel a gain error, a constant bias on the accelerations, a causal analog
  Butterworth anti-alias filter (2nd or 4th order, 100 to 500 Hz) integrated together with the
  plant, sampling at the recording rate, and white noise of a set fraction of the channel's rms.
  The road sensor goes through the same chain (the same DAQ filter, its own noise), so the road the
  tool sees is imperfect too.
- The integrator is scipy's DOP853 through scipy.integrate.ode (the Hairer-Wanner code; solve_ivp's
  DOP853 is the same method in Python, with a per-step overhead that made a 120 s case take minutes).

Outputs (into --out DIR)
- `recording.csv`: the format of `../shared/spec/diagnosis.md` (`# key: value` metadata with the speed
  and the case name only, then `time, road_height, body_accel, wheel_accel, susp_travel`).
- `truth.json`: the true parameters (FMI names), the out-of-library effect, road and sensor settings,
  the expected findings, and diagnostics of how concealed the effect is (its NRMSE on body_accel
  against the same car without it, the number of bump-stop / lift-off contacts).
- `true_signals.npz`: the true channels at the recording's samples (`time`, each channel clean and
  `CHANNEL_filtered` through the DAQ's anti-alias filter without noise, gain or bias), for scoring.
- `baseline.json`: the parameter file the engineer has (the `plausible` set, in FMI names, with the
  wear the engineer believes in).

    python scripts/truth.py --list
    python scripts/truth.py --case friction --out out/truth/friction [--seed 1] [--duration 120] [--rate 200]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.integrate import ode
from scipy.optimize import brentq

# ------------------------------------------------------------------------------ parameters

# model.md's `plausible` set (the FMU's defaults), in its FMI names.
PLAUSIBLE = {
    "m1": 27.5,
    "m2": 250.0,
    "spring.c1": 50000.0,
    "spring.c2": 10000.0,
    "tire.c3": 150000.0,
    "tire.c4": 1.0e6,
    "tire.c5": 0.0,
    "damper.x1": 0.0,
    "damper.x2": 1200.0,
    "damper.x3": 3000.0,
    "damper.x4": -300.0,
    "damper.x5": 1.0,
    "damper.x6": 0.1,
    "damper.sigma_dz": 0.01,
    "damper.tanh_mode": 0,
    "degradation.k1": 1.0,
    "degradation.k2": 1.0,
    "degradation.k3": 1.0,
    "gravity": 9.81,
}
# model.md's optional effects, all off by default (the base model is the paper's).
EFFECT_DEFAULTS = {
    "friction.force": 0.0,
    "friction.v_eps": 0.005,
    "bump_stop.gap": 0.05,
    "bump_stop.stiffness": 0.0,
    "tire.lift_off": 0,
    "tire.damping": 0.0,
    "payload.mass": 0.0,
}
DEFAULTS = {**PLAUSIBLE, **EFFECT_DEFAULTS}

# The library effects of model.md / diagnosis.md and their main parameters (as the contract names them).
LIBRARY = ("strut_friction", "bump_stop", "tire_lift_off", "tire_damping", "payload_mass")
MAIN_PARAMETER = {
    "strut_friction": "friction.force",
    "bump_stop": "bump_stop.gap",
    "tire_lift_off": None,
    "tire_damping": "tire.damping",
    "payload_mass": "payload.mass",
}
# What switches each library effect off (for the effect-size reference run).
EFFECT_OFF = {
    "strut_friction": {"friction.force": 0.0},
    "bump_stop": {"bump_stop.stiffness": 0.0},
    "tire_lift_off": {"tire.lift_off": 0},
    "tire_damping": {"tire.damping": 0.0},
    "payload_mass": {"payload.mass": 0.0},
}

CHANNELS = ("road_height", "body_accel", "wheel_accel", "susp_travel")
VALIDATION_FRACTION = 0.3  # diagnosis.md's default split, for the diagnostics in truth.json
PRE_ROLL_S = 3.0           # simulated before the recording starts (mid-drive start, filters settled)
FADE_S = 1.0               # road faded in over the first second of the pre-roll
MIN_INTERNAL_RATE = 4000.0  # Hz: the road grid (Hermite interpolation error negligible)


class ModelError(ValueError):
    """A non-physical parameter set (as the FMU refuses it at initialization)."""


class Model:
    """model.md's quarter car with its optional effects and the out-of-library top mount.

    All parameters are plain float attributes so that the right-hand side stays cheap in pure Python.
    `top_mount` is the mount stiffness km [N/m]; 0 means no mount (damper fixed to the body).
    """

    def __init__(self, params: dict | None = None, top_mount: float = 0.0):
        params = dict(params or {})
        unknown = sorted(set(params) - set(DEFAULTS))
        if unknown:
            raise ModelError(f"unknown parameter(s): {', '.join(unknown)}")
        self.params = {**DEFAULTS, **params}
        p = self.params
        if int(p["damper.tanh_mode"]) != 0:
            raise ModelError("only damper.tanh_mode = 0 (exact tanh) is simulated here")
        self.m1 = float(p["m1"])
        self.M2 = float(p["m2"]) + float(p["payload.mass"])
        self.g = float(p["gravity"])
        self.c1, self.c2 = float(p["spring.c1"]), float(p["spring.c2"])
        self.c3, self.c4, self.c5 = float(p["tire.c3"]), float(p["tire.c4"]), float(p["tire.c5"])
        self.x1, self.x2, self.x3 = float(p["damper.x1"]), float(p["damper.x2"]), float(p["damper.x3"])
        self.x4, self.x5, self.x6 = float(p["damper.x4"]), float(p["damper.x5"]), float(p["damper.x6"])
        self.pos_scale = 1.0 / (3.0 * float(p["damper.sigma_dz"]))
        self.k1, self.k2, self.k3 = (float(p[f"degradation.k{i}"]) for i in (1, 2, 3))
        self.Fc, self.v_eps = float(p["friction.force"]), float(p["friction.v_eps"])
        self.gap, self.kb = float(p["bump_stop.gap"]), float(p["bump_stop.stiffness"])
        self.lift_off = bool(int(p["tire.lift_off"]))
        self.ct = float(p["tire.damping"])
        self.km = float(top_mount)
        values = [self.m1, self.M2, self.g, self.c1, self.c3, self.k1, self.k2, self.k3]
        if not all(math.isfinite(v) for v in values) or self.m1 <= 0 or self.M2 <= 0:
            raise ModelError("masses must be positive and every parameter finite")
        if self.km < 0 or (self.km > 0 and (self.x2 <= 0 or self.x3 <= 0)):
            raise ModelError("a top mount needs km >= 0 and a damper with positive slopes x2, x3")
        self.s0, self.D0 = self._equilibrium()
        # The mount carries the static damper force k2*x1*x5 (x1 = 0 in `plausible`: none).
        self.u0 = self.k2 * self.x1 * self.x5 / self.km if self.km > 0 else 0.0

    # -- element forces (eqs. 4 to 6); each works on floats and on numpy arrays alike
    def spring(self, s):
        return self.k1 * (self.c1 * s + self.c2 * s * s * s)

    def tire_poly(self, D):
        return self.k3 * (self.c3 * D + self.c4 * D * D + self.c5 * D * D * D)

    def damper(self, v, d, tanh=math.tanh):
        """Eq. 5: compression slope x2 for v >= 0, rebound slope x3 for v < 0."""
        slope = self.x3 + (self.x2 - self.x3) * (v >= 0)
        return self.k2 * (self.x1 + slope * v + self.x4 * v * abs(v)) * (self.x5 + self.x6 * tanh(d * self.pos_scale))

    def damper_velocity(self, F, d, tanh=math.tanh, sqrt=math.sqrt):
        """The damper velocity at which eq. 5 gives force F at stroke d (the top mount's series
        constraint). On each side of zero eq. 5 is a*w + x4*w^2 = |g| in w = |v|; the root is written
        in the cancellation-free form 2|g| / (a + sqrt(a^2 + 4 x4 |g|)). Beyond the peak of a
        degressive curve (x4 < 0, forces above a^2 / 4|x4|, 1200 N in compression for `plausible`) there
        is no root; the discriminant is then clamped at 0, which a benchmark case never reaches."""
        g = F / (self.k2 * (self.x5 + self.x6 * tanh(d * self.pos_scale))) - self.x1
        positive = g >= 0
        a = self.x3 + (self.x2 - self.x3) * positive
        ag = abs(g)
        disc = a * a + 4.0 * self.x4 * ag
        w = 2.0 * ag / (a + sqrt(0.5 * (disc + abs(disc))))
        return (2.0 * positive - 1.0) * w

    def _equilibrium(self):
        """s0: Fs(s0) + k2*x1*x5 = M2*g; D0: the smallest positive root of Ft(D0) = (m1 + M2)*g at which
        Ft increases (model.md). Brent's method on a bracket found by scanning, to machine precision."""
        w_body = self.M2 * self.g
        w_total = (self.m1 + self.M2) * self.g
        s0 = _first_rising_root(lambda s: self.spring(s) + self.k2 * self.x1 * self.x5 - w_body)
        D0 = _first_rising_root(lambda D: self.tire_poly(D) - w_total)
        if s0 is None or D0 is None:
            raise ModelError("no static equilibrium (spring or tire cannot carry the weight within 1 m)")
        return s0, D0

    # -- the whole force balance
    def evaluate(self, z1, v1, z2, v2, u, q, qd, tanh=math.tanh, sqrt=math.sqrt):
        """Accelerations and forces at one state (floats) or along a trajectory (arrays).

        Returns (wheel_accel, body_accel, udot, Fs, Fd, Ff, Fb, Ftire). Pass np.tanh / np.sqrt for arrays.
        `u` is the top-mount compression (ignored without a mount)."""
        d = z1 - z2
        sdot = v1 - v2
        Fs = self.spring(self.s0 + d)
        if self.km > 0:
            Fd = self.km * u
            udot = sdot - self.damper_velocity(Fd, d - (u - self.u0), tanh, sqrt)
        else:
            Fd = self.damper(sdot, d, tanh)
            udot = 0.0 * sdot
        Ff = self.Fc * tanh(sdot / self.v_eps) if self.Fc != 0 else 0.0 * sdot
        e = d - self.gap
        Fb = self.kb * 0.5 * (e + abs(e))
        Ft = self.tire_poly(self.D0 + q - z1) + self.ct * (qd - v1)
        if self.lift_off:
            Ft = 0.5 * (Ft + abs(Ft))
        Fsusp = Fs + Fd + Ff + Fb
        a2 = Fsusp / self.M2 - self.g
        a1 = (Ft - Fsusp) / self.m1 - self.g
        return a1, a2, udot, Fs, Fd, Ff, Fb, Ft

    def initial_state(self, q0):
        """Static equilibrium for the road height q0: z1 = z2 = q0, at rest, mount at its static
        deflection."""
        return np.array([q0, 0.0, q0, 0.0, self.u0])


def _first_rising_root(f, hi=1.0, n=20001):
    """Smallest root in (0, hi] where f crosses from negative to non-negative, bracketed on a grid
    (f takes arrays) and refined by brentq to machine precision."""
    x = np.linspace(0.0, hi, n)
    fx = f(x)
    idx = np.nonzero((fx[:-1] < 0) & (fx[1:] >= 0))[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    if fx[i + 1] == 0:
        return float(x[i + 1])
    return float(brentq(f, x[i], x[i + 1], xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=200))


# ----------------------------------------------------------------------------------- roads

class GridRoad:
    """A road as height, velocity and acceleration on a uniform time grid, quintic-Hermite
    interpolated between grid points (C2: the integrator meets no kink of its own making)."""

    def __init__(self, t0, dt, q, qd, qdd=None):
        self.t0, self.dt = float(t0), float(dt)
        self.q = np.asarray(q, float)
        self.qd = np.asarray(qd, float)
        self.qdd = np.zeros_like(self.q) if qdd is None else np.asarray(qdd, float)

    def times(self):
        return self.t0 + self.dt * np.arange(self.q.size)


def iso8608_road(t0, t1, dt, speed, class_index, seed, band=(0.025, 3.0), bumps=(), fade_s=FADE_S):
    """ISO 8608 random-phase multisine road over [t0, t1] on the grid dt, plus bumps.

    Spatial PSD Gd(n) = 16e-6 * 4^i * (n / 0.1)^-2 m^3 (i = 0 for class A); lines every 1/T in time
    (T = t1 - t0, so the multisine is one period of the record) between band[0] and band[1] cycles/m,
    each of amplitude sqrt(2 Gd(n) dn) with dn = df / v and a random phase. Height, velocity and
    acceleration are summed exactly on the grid by inverse FFT. Faded in from flat over `fade_s`
    from t0 (a C2 smoothstep). `bumps`: (time [s], length [m], height [m]) humps of the C3 shape
    h sin^4(pi x / L) (height < 0: potholes).
    """
    n = int(round((t1 - t0) / dt)) + 1
    m = n - 1  # FFT length: the period T = m * dt
    T = m * dt
    k = np.arange(m // 2 + 1)
    f = k / T
    nspace = f / speed
    lines = (nspace >= band[0]) & (nspace <= band[1]) & (k < m / 2)
    gd0 = 16e-6 * 4.0 ** class_index
    amp = np.zeros(k.size)
    amp[lines] = np.sqrt(2.0 * gd0 * (nspace[lines] / 0.1) ** -2 * (1.0 / T) / speed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    phase = rng.uniform(0.0, 2.0 * np.pi, k.size)
    spec = 0.5 * m * amp * np.exp(1j * phase)
    jw = 2j * np.pi * f

    def periodic(x):  # the last grid point closes the period
        return np.append(x, x[0])

    h0 = periodic(np.fft.irfft(spec, m))
    h1 = periodic(np.fft.irfft(spec * jw, m))
    h2 = periodic(np.fft.irfft(spec * jw * jw, m))
    t = t0 + dt * np.arange(n)
    # fade-in w = 10 s^3 - 15 s^4 + 6 s^5 and its derivatives, for the product rule
    if fade_s > 0:
        s = np.clip((t - t0) / fade_s, 0.0, 1.0)
        inside = (s > 0) & (s < 1)
        w = s**3 * (10 - 15 * s + 6 * s**2)
        w1 = np.where(inside, 30 * s**2 * (1 - s) ** 2 / fade_s, 0.0)
        w2 = np.where(inside, 60 * s * (1 - s) * (1 - 2 * s) / fade_s**2, 0.0)
    else:
        w, w1, w2 = np.ones(n), np.zeros(n), np.zeros(n)
    q = w * h0
    qd = w * h1 + w1 * h0
    qdd = w * h2 + 2 * w1 * h1 + w2 * h0
    for tb, length, h in bumps:
        r = speed / length                      # d(x)/dt, x the position along the bump in 0..1
        x = (t - tb) * r
        on = (x >= 0) & (x <= 1)
        a = np.pi * x[on]
        sn, cs = np.sin(a), np.cos(a)
        q[on] += h * sn**4
        qd[on] += h * 4 * np.pi * r * sn**3 * cs
        qdd[on] += h * 4 * (np.pi * r) ** 2 * sn**2 * (3 * cs**2 - sn**2)
    return GridRoad(t0, dt, q, qd, qdd)


# ------------------------------------------------------------------------------- integration

RTOL, ATOL, MAX_STEP = 1e-10, 1e-12, 1e-3


def _accelerations(m: Model):
    """model.md's force balance for one state as a closure over plain floats: the same equations as
    Model.evaluate (a test holds the two together), written out because a 120 s case costs over a
    million calls and every attribute lookup counts."""
    tanh, sqrt = math.tanh, math.sqrt
    s0, D0, u0 = m.s0, m.D0, m.u0
    k1c1, k1c2 = m.k1 * m.c1, m.k1 * m.c2
    k3c3, k3c4, k3c5 = m.k3 * m.c3, m.k3 * m.c4, m.k3 * m.c5
    k2, x1, x2, x3, x4, x5, x6, ps = m.k2, m.x1, m.x2, m.x3, m.x4, m.x5, m.x6, m.pos_scale
    Fc, inv_veps = m.Fc, 1.0 / m.v_eps
    kb, gap, ct, lift, km = m.kb, m.gap, m.ct, m.lift_off, m.km
    inv_m1, inv_M2, grav = 1.0 / m.m1, 1.0 / m.M2, m.g

    def acc(z1, v1, z2, v2, u, q, qd):
        d = z1 - z2
        sdot = v1 - v2
        s = s0 + d
        F = k1c1 * s + k1c2 * s * s * s
        if km:
            # top mount: the damper force is the mount force; the damper velocity follows from it
            Fd = km * u
            g = Fd / (k2 * (x5 + x6 * tanh((d - u + u0) * ps))) - x1
            if g >= 0:
                a, ag = x2, g
            else:
                a, ag = x3, -g
            disc = a * a + 4.0 * x4 * ag
            w = 2.0 * ag / (a + sqrt(disc if disc > 0.0 else 0.0))
            udot = sdot - (w if g >= 0 else -w)
        else:
            P = k2 * (x5 + x6 * tanh(d * ps))
            if sdot >= 0:
                Fd = (x1 + x2 * sdot + x4 * sdot * sdot) * P
            else:
                Fd = (x1 + x3 * sdot - x4 * sdot * sdot) * P
            udot = 0.0
        F += Fd
        if Fc:
            F += Fc * tanh(sdot * inv_veps)
        if kb and d > gap:
            F += kb * (d - gap)
        D = D0 + q - z1
        Ft = k3c3 * D + k3c4 * D * D + k3c5 * D * D * D + ct * (qd - v1)
        if lift and Ft < 0.0:
            Ft = 0.0
        return (Ft - F) * inv_m1 - grav, F * inv_M2 - grav, udot

    return acc


def _hermite_coefficients(road: GridRoad):
    """Per grid interval, the quintic q(s) = c0 + s (c1 + ... + s c5), s in [0, 1], matching height,
    velocity and acceleration at both ends (quintic Hermite)."""
    h = road.dt
    p0, p1 = road.q[:-1], road.q[1:]
    m0, m1 = road.qd[:-1] * h, road.qd[1:] * h
    a0, a1 = road.qdd[:-1] * h * h, road.qdd[1:] * h * h
    c3 = -10 * p0 - 6 * m0 - 1.5 * a0 + 0.5 * a1 - 4 * m1 + 10 * p1
    c4 = 15 * p0 + 8 * m0 + 1.5 * a0 - a1 + 7 * m1 - 15 * p1
    c5 = -6 * p0 - 3 * m0 - 0.5 * a0 + 0.5 * a1 - 3 * m1 + 6 * p1
    return [c.tolist() for c in (p0, m0, 0.5 * a0, c3, c4, c5)]


def _road_function(road: GridRoad):
    """q(t), qdot(t) of a GridRoad as a closure over lists."""
    C0, C1, C2, C3, C4, C5 = _hermite_coefficients(road)
    t0, inv, last = road.t0, 1.0 / road.dt, len(C0) - 1

    def road_at(t):
        x = (t - t0) * inv
        i = int(x)
        i = 0 if i < 0 else (last if i > last else i)
        s = x - i
        c1, c2, c3, c4, c5 = C1[i], C2[i], C3[i], C4[i], C5[i]
        q = C0[i] + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
        qd = (c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)))) * inv
        return q, qd

    return road_at


def butterworth_sections(order: int, cutoff_hz: float):
    """An analog Butterworth low-pass as a cascade of unit-DC-gain sections: (w^2, 2 zeta w) for each
    pole pair (zeta = sin((2k - 1) pi / 2N)), plus (w, None) for the real pole of an odd order."""
    w = 2.0 * math.pi * cutoff_hz
    sections = [(w * w, 2.0 * math.sin((2 * k - 1) * math.pi / (2 * order)) * w) for k in range(1, order // 2 + 1)]
    if order % 2:
        sections.append((w, None))
    return sections


# The channels the DAQ records, in the order of their filter states in the ODE.
FILTERED = CHANNELS


def _rhs(model: Model, road_at, sections=()):
    """The ODE right-hand side: the 5 model states (z1, v1, z2, v2, u), then, if `sections` is given,
    the states of the DAQ's analog anti-alias filter for each recorded channel (road height, body and
    wheel acceleration, suspension travel), driven by the clean signals. A real DAQ filters the
    analog signal before the ADC: integrating the filter with the plant is that, exactly, and lets
    the recording be sampled at its own rate (no oversampled intermediate signal).

    Filter states are stored divided by a scale (see FILTER_TOL), so that the solver's absolute
    tolerance, not its relative one, sets their accuracy."""
    acc = _accelerations(model)
    if not sections:
        def rhs(t, y):
            z1, v1, z2, v2, u = y.tolist()
            q, qd = road_at(t)
            a1, a2, udot = acc(z1, v1, z2, v2, u, q, qd)
            return [v1, a1, v2, a2, udot]

        return rhs
    # The filter part is generated as straight-line code with the constants inlined: a loop over
    # channels and sections cost more than the mechanics; this is a third of it.
    lines, names, j = [], [], 5
    for channel, signal in zip(FILTERED, ("q", "a2", "a1", "(z2 - z1)")):
        sp = _filter_scale(channel)
        x = signal
        for w2, c in sections:
            if c is None:  # first-order section: w2 holds w
                lines.append(f"p = y{j} * {sp!r}")
                lines.append(f"r{j} = {w2!r} * ({x} - p) / {sp!r}")
                names.append(f"r{j}")
                j += 1
            else:
                sd = sp * math.sqrt(w2)
                lines.append(f"p = y{j} * {sp!r}; pd = y{j + 1} * {sd!r}")
                lines.append(f"r{j} = pd / {sp!r}; r{j + 1} = ({w2!r} * ({x} - p) - {c!r} * pd) / {sd!r}")
                names += [f"r{j}", f"r{j + 1}"]
                j += 2
            lines.append(f"x{j} = p")
            x = f"x{j}"
    states = ", ".join(f"y{i}" for i in range(5, j))
    code = "\n".join([
        "def rhs(t, y):",
        f"    z1, v1, z2, v2, u, {states} = y.tolist()",
        "    q, qd = road_at(t)",
        "    a1, a2, udot = acc(z1, v1, z2, v2, u, q, qd)",
        *("    " + line for line in lines),
        f"    return [v1, a1, v2, a2, udot, {', '.join(names)}]",
    ])
    scope = {"road_at": road_at, "acc": acc}
    exec(code, scope)  # noqa: S102 - generated from the filter constants above only
    return scope["rhs"]


def _filter_state_size(sections):
    return sum(1 if c is None else 2 for _, c in sections)


# The anti-alias filter states only shape a signal that is then recorded with 1 % noise or more:
# an absolute accuracy of 1e-5 of the channel's scale (1e-5 m/s2, 0.1 um) is three orders of
# magnitude below the smallest noise, while the mechanics' relative 1e-10 would make the filters,
# driven by the accelerations' kinks, set the step size (four times more steps at 500 Hz). The
# solver takes scalar tolerances only, so the filter states are scaled instead: stored as p / S
# with S = FILTER_TOL * scale / ATOL, the absolute tolerance ATOL on them is FILTER_TOL * scale on p.
FILTER_TOL = 1e-5
CHANNEL_SCALE = {"road_height": 0.01, "body_accel": 1.0, "wheel_accel": 1.0, "susp_travel": 0.01}


def _filter_scale(name):
    return FILTER_TOL * CHANNEL_SCALE[name] / ATOL


def _dop853(rhs, y0, t0, rtol=RTOL, atol=ATOL):
    """scipy's DOP853 (the Hairer-Wanner code, the same method solve_ivp's DOP853 re-implements in
    Python) at rtol 1e-10, atol 1e-12, max step 1 ms. Used through scipy.integrate.ode because
    solve_ivp's per-step Python overhead made a 120 s case cost about a minute; this costs the
    right-hand side only. Each integrate() call lands exactly on the requested time."""
    solver = ode(rhs).set_integrator("dop853", rtol=rtol, atol=atol, max_step=MAX_STEP, nsteps=10**8)
    solver.set_initial_value(np.asarray(y0, float), t0)
    return solver


def simulate(model: Model, road: GridRoad, t_out, aa=None):
    """Integrates `model` from the static equilibrium at road.t0 and returns the states at the
    (increasing) times t_out as an (n, 5) array; with aa = (order, cutoff_hz) also the DAQ's
    anti-alias-filtered channels at t_out, as a dict. t_out should lie on the road grid, so that the
    road there is exact when outputs are computed from the states."""
    t_out = np.asarray(t_out, float)
    sections = butterworth_sections(*aa) if aa else []
    q0 = float(road.q[0])
    y0 = list(model.initial_state(q0))
    at_rest = {"road_height": q0, "body_accel": 0.0, "wheel_accel": 0.0, "susp_travel": 0.0}
    for name in FILTERED:  # filters at rest on the signals at the equilibrium
        scale = _filter_scale(name)
        for _, c in sections:
            y0 += [at_rest[name] / scale] if c is None else [at_rest[name] / scale, 0.0]
    solver = _dop853(_rhs(model, _road_function(road), sections), y0, road.t0)
    Y = np.empty((t_out.size, len(y0)))
    for k, tk in enumerate(t_out):
        Y[k] = y0 if tk == road.t0 else solver.integrate(tk)
        if not solver.successful():
            raise RuntimeError(f"integration failed at t = {tk:.6f} s")
    if not np.all(np.isfinite(Y)):
        raise RuntimeError("integration produced non-finite states")
    states = Y[:, :5]
    if not aa:
        return states
    # the output of each channel's last section (a position-like state) is the filtered signal
    per = _filter_state_size(sections)
    last = per - (1 if sections[-1][1] is None else 2)
    filtered = {name: Y[:, 5 + i * per + last] * _filter_scale(name) for i, name in enumerate(FILTERED)}
    return states, filtered


def outputs(model: Model, states, q, qd):
    """Output signals along a trajectory (model.md names), from the states and the road there."""
    z1, v1, z2, v2, u = np.asarray(states).T
    a1, a2, udot, Fs, Fd, Ff, Fb, Ft = model.evaluate(z1, v1, z2, v2, u, q, qd, np.tanh, np.sqrt)
    return {
        "body_accel": a2, "wheel_accel": a1, "body_pos": z2, "wheel_pos": z1, "body_vel": v2,
        "wheel_vel": v1, "susp_travel": z2 - z1, "tire_compression": model.D0 + q - z1,
        "spring_force": Fs, "damper_force": Fd, "friction_force": Ff, "bump_force": Fb,
        "tire_force": Ft, "susp_force": Fs + Fd + Ff + Fb, "mount_rate": udot,
    }


def simulate_held(model: Model, t, q):
    """The FMU's co-simulation semantics, for the cross-check with it: road height q[k] held over
    [t[k], t[k+1]] (zero-order hold, road velocity 0), each interval integrated by DOP853 to its end
    (a new call per interval, so the held input's jump is never stepped over). Returns the outputs
    at t[1:], each with the state at t[k+1] and the input held over the step that ended there, as
    the FMU reports them."""
    held = [float(q[0])]

    def road_at(_t):
        return held[0], 0.0

    solver = _dop853(_rhs(model, road_at), model.initial_state(held[0]), float(t[0]))
    rows = np.empty((len(t) - 1, 5))
    for k in range(len(t) - 1):
        held[0] = float(q[k])
        rows[k] = solver.integrate(float(t[k + 1]))
        if not solver.successful():
            raise RuntimeError(f"integration failed at t = {t[k + 1]:.6f} s")
    return outputs(model, rows, np.asarray(q[:-1], float), np.zeros(len(t) - 1))


# ------------------------------------------------------------------------------------- sensors

@dataclass(frozen=True)
class Sensor:
    """A data-acquisition chain: per channel a gain error and (accelerations) a constant bias of the
    transducer, the DAQ's analog Butterworth anti-alias filter (causal: it is analog), sampling, and
    white noise of a fraction of the channel's rms (transducer and ADC noise in the recorded band).
    Gain and bias act before the filter in a real chain; they are applied after it here, which is
    the same for a linear filter of unit DC gain."""

    noise: dict = field(default_factory=lambda: {"road_height": 0.01, "body_accel": 0.03,
                                                 "wheel_accel": 0.03, "susp_travel": 0.02})
    bias: dict = field(default_factory=lambda: {"body_accel": 0.05, "wheel_accel": -0.10})  # m/s2
    gain: dict = field(default_factory=lambda: {"road_height": 1.0, "body_accel": 1.02,
                                                "wheel_accel": 0.985, "susp_travel": 1.01})
    aa_order: int = 4
    aa_cutoff_hz: float = 100.0


def measure(sensor: Sensor, filtered: dict, clean: dict, seed: int):
    """Recorded channels from the anti-alias-filtered ones (at the recording's samples): gain, bias,
    noise with sigma = fraction * rms(clean channel)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 2]))
    out = {}
    for name in CHANNELS:
        y = sensor.gain.get(name, 1.0) * filtered[name] + sensor.bias.get(name, 0.0)
        sigma = sensor.noise.get(name, 0.0) * float(np.sqrt(np.mean(clean[name] ** 2)))
        out[name] = y + sigma * rng.standard_normal(y.size)
    return out


# --------------------------------------------------------------------------------------- cases

@dataclass(frozen=True)
class Case:
    name: str
    description: str
    truth: dict                      # FMI-name parameters of the true car beyond `plausible`
    expected: tuple = ()             # library effects the diagnosis should name
    baseline: dict = field(default_factory=dict)  # what the engineer believes beyond `plausible`
    top_mount: float = 0.0           # km [N/m] of the out-of-library top mount, 0 = none
    road_class: int = 1              # ISO 8608 class index: 0 A, 1 B, 2 C, 3 D
    speed: float = 20.0              # m/s
    bumps: tuple = ()                # (fraction of the duration, length [m], height [m])
    sensor: Sensor = field(default_factory=Sensor)
    out_of_library: str = ""         # name of the out-of-library effect, if any


GROUP2 = {"degradation.k1": 0.95, "degradation.k2": 0.83, "degradation.k3": 0.70}
HALF_LIFE = {"degradation.k1": 0.975, "degradation.k2": 0.915, "degradation.k3": 0.85}  # 100 000 km
NEW = {"degradation.k1": 1.0, "degradation.k2": 1.0, "degradation.k3": 1.0}

# Three DAQ set-ups, rotated over the cases so every case has noise, bias, gain error and an
# anti-alias filter, and the filter spans 100 to 500 Hz and both orders.
DAQ_A = Sensor()
DAQ_B = Sensor(noise={"road_height": 0.02, "body_accel": 0.05, "wheel_accel": 0.05, "susp_travel": 0.03},
               bias={"body_accel": -0.08, "wheel_accel": 0.15},
               gain={"road_height": 1.0, "body_accel": 0.98, "wheel_accel": 1.02, "susp_travel": 0.99},
               aa_order=2, aa_cutoff_hz=250.0)
DAQ_C = Sensor(noise={"road_height": 0.01, "body_accel": 0.04, "wheel_accel": 0.04, "susp_travel": 0.02},
               bias={"body_accel": 0.03, "wheel_accel": 0.05},
               gain={"road_height": 1.0, "body_accel": 1.01, "wheel_accel": 0.97, "susp_travel": 1.0},
               aa_order=4, aa_cutoff_hz=500.0)

# Bumps for the bump-stop cases: three humps, two in the fit segment and one in the validation
# segment (the last 30 %); for lift-off two potholes and two humps that launch the wheel, each a
# few tens of milliseconds in the air.
HUMPS = ((0.22, 1.2, 0.045), (0.51, 1.2, 0.050), (0.86, 1.2, 0.045))
LAUNCHERS = ((0.18, 0.8, -0.06), (0.47, 0.8, 0.05), (0.81, 0.8, 0.05), (0.93, 0.8, -0.06))

CASES = [
    # controls: nothing missing, only wear (which is not missing physics)
    Case("control_new", "new car, baseline new: nothing to find", {**NEW}, sensor=DAQ_A),
    Case("control_worn", "group 2 wear (k = 0.95/0.83/0.70), baseline new: wear only", {**GROUP2},
         sensor=DAQ_B),
    Case("control_half_worn", "wear after 100 000 km, baseline new, rougher road", {**HALF_LIFE},
         road_class=2, speed=15.0, sensor=DAQ_C),
    # each library effect, concealed
    Case("friction", "strut friction 40 N, new car", {"friction.force": 40.0},
         expected=("strut_friction",), sensor=DAQ_B),
    Case("bump_stop", "bump stop (gap 25 mm, 150 kN/m) touched by three humps only",
         {"bump_stop.gap": 0.025, "bump_stop.stiffness": 150000.0}, expected=("bump_stop",),
         bumps=HUMPS, sensor=DAQ_C),
    Case("lift_off", "tire lift-off over two potholes and two humps on a class C road",
         {"tire.lift_off": 1}, expected=("tire_lift_off",), road_class=2, speed=25.0, bumps=LAUNCHERS,
         sensor=DAQ_A),
    Case("tire_damping", "tire damping 150 N s/m, new car", {"tire.damping": 150.0},
         expected=("tire_damping",), sensor=DAQ_C),
    Case("payload", "payload 60 kg (driver and luggage), new car", {"payload.mass": 60.0},
         expected=("payload_mass",), sensor=DAQ_A),
    # effects mixed with wear
    Case("friction_worn", "strut friction 30 N with a worn damper (k2 = 0.85)",
         {"friction.force": 30.0, "degradation.k2": 0.85}, expected=("strut_friction",), sensor=DAQ_C),
    Case("payload_worn", "payload 80 kg on a worn car (k = 0.95/0.85/0.80)",
         {"payload.mass": 80.0, "degradation.k1": 0.95, "degradation.k2": 0.85, "degradation.k3": 0.80},
         expected=("payload_mass",), sensor=DAQ_B),
    Case("bump_stop_worn", "bump stop (gap 30 mm, 100 kN/m) with a worn damper (k2 = 0.85), three humps",
         {"bump_stop.gap": 0.030, "bump_stop.stiffness": 100000.0, "degradation.k2": 0.85},
         expected=("bump_stop",), bumps=HUMPS, sensor=DAQ_A),
    Case("tire_damping_worn", "tire damping 200 N s/m with a worn damper and tire (k2 = 0.85, k3 = 0.85)",
         {"tire.damping": 200.0, "degradation.k2": 0.85, "degradation.k3": 0.85},
         expected=("tire_damping",), sensor=DAQ_B),
    Case("friction_wrong_wear", "strut friction 40 N on group 2 wear; the engineer believes k2 = 0.9",
         {"friction.force": 40.0, **GROUP2}, expected=("strut_friction",),
         baseline={"degradation.k2": 0.9}, sensor=DAQ_A),
    # outside the library
    Case("top_mount", "elastic damper top mount 400 kN/m in series with the damper (outside the library)",
         {}, top_mount=4.0e5, out_of_library="top_mount", sensor=DAQ_C),
    Case("top_mount_worn", "damper top mount 400 kN/m with a worn damper (k2 = 0.85)",
         {"degradation.k2": 0.85}, top_mount=4.0e5, out_of_library="top_mount", sensor=DAQ_B),
]
CASE_BY_NAME = {c.name: c for c in CASES}


def main_parameters(case: Case) -> dict:
    """The contract's main parameter of each expected effect, with its true value."""
    truth = {**DEFAULTS, **case.truth}
    out = {}
    for effect in case.expected:
        name = MAIN_PARAMETER[effect]
        if name:
            out[name] = truth[name]
        if effect == "bump_stop":
            out["bump_stop.stiffness"] = truth["bump_stop.stiffness"]
        if effect == "tire_lift_off":
            out["tire.lift_off"] = 1
    return out


# ------------------------------------------------------------------------------------ generate

def _episodes(mask, dt):
    """Number of separate True runs in a boolean series and their total duration."""
    mask = np.asarray(mask, bool)
    starts = int(np.sum(mask[1:] & ~mask[:-1]) + (1 if mask.size and mask[0] else 0))
    return starts, float(mask.sum() * dt)


def _nrmse(measured, simulated):
    return float(np.sqrt(np.mean((measured - simulated) ** 2)) / np.sqrt(np.mean(measured**2)))


def generate(case: Case | str, out_dir, seed: int = 1, duration: float = 120.0, rate: float = 200.0,
             reference: bool = True) -> dict:
    """Generates one case into out_dir (recording.csv, truth.json, baseline.json); returns the truth.

    `reference`: also simulate the same car without its effect(s) (wear kept), for the effect-size
    diagnostic in truth.json."""
    case = CASE_BY_NAME[case] if isinstance(case, str) else case
    if duration <= 0 or rate <= 0:
        raise ValueError("duration and rate must be positive")
    if duration < 20 or rate < 50:  # shorter files are fine for testing the generator itself
        print(f"truth.py: warning: diagnosis.md asks for 20 s or more at 50 Hz or more "
              f"({duration:g} s at {rate:g} Hz)", file=sys.stderr)
    started = time.perf_counter()
    # Road grid: a multiple of the recording rate of at least 4 kHz, so every recording sample is a
    # grid point (the road there is exact) and the Hermite interpolation error is negligible.
    factor = int(math.ceil(MIN_INTERNAL_RATE / rate))
    dt = 1.0 / (rate * factor)
    n_pre = int(round(PRE_ROLL_S * rate))        # recording-rate samples before t = 0
    n_rec = int(round(duration * rate))          # t = 0 .. duration - 1/rate
    t_out = (np.arange(-n_pre, n_rec)) / rate    # sampled over the pre-roll too (filters settle)
    t0 = float(t_out[0])
    n_grid = (n_pre + n_rec - 1) * factor + 1
    bumps = tuple((frac * duration, length, height) for frac, length, height in case.bumps)
    road = iso8608_road(t0, t0 + (n_grid - 1) * dt, dt, case.speed, case.road_class, seed, bumps=bumps)
    on_grid = np.arange(n_pre + n_rec) * factor
    q, qd = road.q[on_grid], road.qd[on_grid]

    model = Model(case.truth, top_mount=case.top_mount)
    states, filtered = simulate(model, road, t_out, aa=(case.sensor.aa_order, case.sensor.aa_cutoff_hz))
    sig = outputs(model, states, q, qd)
    sig["road_height"] = q
    rec_span = slice(n_pre, None)
    clean = {name: sig[name][rec_span] for name in CHANNELS}
    rec = measure(case.sensor, {name: filtered[name][rec_span] for name in CHANNELS}, clean, seed)
    t_rec = t_out[rec_span]

    # diagnostics: how concealed the effect is, how often it is touched (recording span only)
    val = slice(int(round((1 - VALIDATION_FRACTION) * n_rec)), None)
    # sensor error alone: the recording (bias removed) against the same channel anti-alias-filtered
    # but otherwise perfect, i.e. noise and gain error
    diag = {"sensor_nrmse_validation": {
        name: _nrmse(rec[name][val] - case.sensor.bias.get(name, 0.0), filtered[name][rec_span][val])
        for name in ("body_accel", "wheel_accel")}}
    d = -clean["susp_travel"]
    if model.kb > 0:
        n, seconds = _episodes(d > model.gap, 1.0 / rate)
        diag["bump_stop_contacts"] = {"episodes": n, "seconds": seconds,
                                      "max_compression_beyond_gap_m": float(max(0.0, d.max() - model.gap)),
                                      "in_validation": _episodes((d > model.gap)[val], 1.0 / rate)[0]}
    if model.lift_off:
        airborne = sig["tire_force"][rec_span] <= 0.0
        n, seconds = _episodes(airborne, 1.0 / rate)
        diag["lift_off"] = {"episodes": n, "seconds": seconds, "in_validation": _episodes(airborne[val], 1.0 / rate)[0]}
    if reference and (case.expected or case.top_mount):
        off = dict(case.truth)
        for effect in case.expected:
            off.update(EFFECT_OFF[effect])
        ref_model = Model(off, top_mount=0.0)
        ref = outputs(ref_model, simulate(ref_model, road, t_out), q, qd)
        diag["effect_nrmse_validation"] = {
            name: _nrmse(clean[name][val], ref[name][rec_span][val]) for name in ("body_accel", "wheel_accel")}

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_recording(out_dir / "recording.csv", case, t_rec, rec, seed, rate)
    # The true motion at the recording's samples, for scoring a model against the truth rather
    # than against the noisy recording: clean, and through the DAQ filter (a perfect sensor).
    np.savez_compressed(out_dir / "true_signals.npz", time=t_rec,
                        **{name: clean[name] for name in CHANNELS},
                        **{f"{name}_filtered": filtered[name][rec_span] for name in CHANNELS})
    baseline = {**PLAUSIBLE, **NEW, **case.baseline}
    (out_dir / "baseline.json").write_text(json.dumps(baseline, indent=2) + "\n")
    truth = {
        "case": case.name,
        "description": case.description,
        "seed": seed, "duration_s": duration, "rate_hz": rate,
        "params": {**DEFAULTS, **case.truth},
        "out_of_library": ({"effect": case.out_of_library, "top_mount.stiffness": case.top_mount}
                           if case.out_of_library else None),
        "expected": {"effects": list(case.expected), "main": main_parameters(case),
                     "unexplained": bool(case.out_of_library)},
        "baseline": baseline,
        "static": {"s0": model.s0, "D0": model.D0},
        "road": {"iso8608_class": "ABCDEFGH"[case.road_class], "speed_mps": case.speed,
                 "band_cycles_per_m": [0.025, 3.0], "pre_roll_s": PRE_ROLL_S, "grid_hz": rate * factor,
                 "bumps": [{"time_s": t, "length_m": length, "height_m": h} for t, length, h in bumps]},
        "sensor": asdict(case.sensor),
        "diagnostics": diag,
        "generator": {"integrator": f"scipy DOP853 (scipy.integrate.ode) rtol {RTOL} atol {ATOL} max_step {MAX_STEP}",
                      "anti_alias": "analog Butterworth integrated with the plant (causal)",
                      "seconds": round(time.perf_counter() - started, 2)},
    }
    (out_dir / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    return truth


def _write_recording(path, case, t, rec, seed, rate):
    """diagnosis.md's CSV: metadata comments (no truth parameters), header, SI columns."""
    columns = ["time", *CHANNELS]
    data = np.column_stack([t, *(rec[c] for c in CHANNELS)])
    with open(path, "w", newline="") as f:
        f.write(f"# speed_mps: {case.speed:g}\n")
        f.write(f"# case: {case.name}\n")
        f.write(f"# rate_hz: {rate:g}\n")
        f.write(f"# seed: {seed}\n")
        f.write("# generator: scripts/truth.py (synthetic recording; truth in truth.json)\n")
        f.write(",".join(columns) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.10g")


def case_table_markdown() -> str:
    rows = ["| case | effect | truth | road | DAQ (noise body/wheel/road, bias, gain, anti-alias) |",
            "|---|---|---|---|---|"]
    for c in CASES:
        outside = f"{c.out_of_library} (outside library)" if c.out_of_library else "none (control)"
        effect = ", ".join(c.expected) or outside
        truth = ", ".join(f"{k}={v:g}" for k, v in c.truth.items())
        if c.top_mount:
            truth += (", " if truth else "") + f"top_mount.stiffness={c.top_mount:g}"
        if c.baseline:
            truth += "; baseline " + ", ".join(f"{k}={v:g}" for k, v in c.baseline.items())
        road = f"{'ABCD'[c.road_class]} {c.speed:g} m/s" + (f", {len(c.bumps)} bumps" if c.bumps else "")
        s = c.sensor
        daq = (f"{s.noise['body_accel']:.0%}/{s.noise['wheel_accel']:.0%}/{s.noise['road_height']:.0%}, "
               f"{s.bias['body_accel']:+g}/{s.bias['wheel_accel']:+g} m/s2, "
               f"x{s.gain['body_accel']:g}/x{s.gain['wheel_accel']:g}, "
               f"Butterworth {s.aa_order} {s.aa_cutoff_hz:g} Hz")
        rows.append(f"| {c.name} | {effect} | {truth or 'new car'} | {road} | {daq} |")
    return "\n".join(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="print the case table and exit")
    ap.add_argument("--case", help="case name (see --list)")
    ap.add_argument("--out", help="output directory")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=120.0, help="recording length [s]")
    ap.add_argument("--rate", type=float, default=200.0, help="recording rate [Hz]")
    args = ap.parse_args(argv)
    if args.list:
        print(case_table_markdown())
        return 0
    if not args.case or not args.out:
        ap.error("--case and --out are required (or --list)")
    if args.case not in CASE_BY_NAME:
        ap.error(f"unknown case {args.case!r}; one of: {', '.join(CASE_BY_NAME)}")
    truth = generate(args.case, args.out, args.seed, args.duration, args.rate)
    print(f"{args.case}: {args.out}/recording.csv ({truth['generator']['seconds']} s); "
          f"diagnostics {json.dumps(truth['diagnostics'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
