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
- A massless elastic damper top mount (a rubber mount of stiffness km in series between the damper
  rod and the body; the spring keeps its own seat on the body, as in a dual-path mount): the
  damper force equals the mount force km*u and the mount deflection u is a state: udot = sdot -
  Vd(km*u), where Vd inverts eq. 5 in the damper velocity (closed form: eq. 5 is quadratic in the
  velocity on each side of zero), eq. 5's position term at the strut's stroke d (the project's
  definition of the effect: the mount's sub-millimetre compression does not move it). The tool's
  library has this effect (`top_mount`) since issue 10.
- Physics outside the tool's model (OUTSIDE_DEFAULTS), written here only: a top mount whose node
  has a mass of its own (and the mount a damping), a third mode; a damper that follows a measured
  curve from a table (piecewise linear, digressive, no eq. 5) and lags it by a first-order
  compliance (hysteresis loops); a second-order resonant actuator instead of model.md's lag; a tire
  footprint that averages the road over a contact length (the road the tire sees, built from the
  same lines times sinc(n L); the recorded road stays the point road).
- The road: an ISO 8608 random-phase multisine synthesized here from the class formula
  Gd(n) = 16e-6 * 4^i m^3 * (n / n0)^-2, n0 = 0.1 cycles/m, 0.025 to 3 cycles/m, at speed v, plus
  optional humps and potholes (h sin^4 in space). Height, velocity and acceleration are summed
  exactly on a grid of at least 4 kHz by inverse FFT and interpolated by quintic Hermite polynomials,
  so the integrator sees a C2 function of time and the tire-damping term gets the true road velocity.
- A pre-roll of 3 s (road faded in from flat) before the recording starts, so the recording starts
  mid-drive as a real one does, and the anti-alias filters have settled.
- Sensors (the DAQ): per channel a gain error, a delay, a constant bias on the accelerations, a causal
  analog Butterworth anti-alias filter (2nd or 4th order, 100 to 500 Hz, the same for every channel
  or each channel its own) integrated together with the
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
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy import signal as sps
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
    "actuator.gain": 1.0,
    "actuator.lag": 0.0,
}
DEFAULTS = {**PLAUSIBLE, **EFFECT_DEFAULTS}

# The library effects of model.md / diagnosis.md and their main parameters (as the contract names them).
# The tool's library grew a massless top mount (issue 10): the truth's massless mount is that effect.
LIBRARY = ("strut_friction", "bump_stop", "tire_lift_off", "tire_damping", "payload_mass", "top_mount")
MAIN_PARAMETER = {
    "strut_friction": "friction.force",
    "bump_stop": "bump_stop.gap",
    "tire_lift_off": None,
    "tire_damping": "tire.damping",
    "payload_mass": "payload.mass",
    "top_mount": "top_mount.stiffness",
}
# The tool's model of what no library effect names (diagnosis.md's open vocabulary).
GENERIC = "generic_correction"
# What switches each library effect off (for the effect-size reference run).
EFFECT_OFF = {
    "strut_friction": {"friction.force": 0.0},
    "bump_stop": {"bump_stop.stiffness": 0.0},
    "tire_lift_off": {"tire.lift_off": 0},
    "tire_damping": {"tire.damping": 0.0},
    "payload_mass": {"payload.mass": 0.0},
}

# Physics outside the tool's model (the project's model.md has none of it), each off by default:
# - a top mount with its own node mass (`mount.node_mass` [kg], needs a top mount stiffness) and
#   damping (`mount.damping` [N s/m], with a node mass): the damper rod ends on a node of mass mn
#   that the rubber mount (km, cm) ties to the body, a third mode at sqrt(km / mn);
# - a damper that follows a measured curve (`damper.table`: (velocity [m/s], force [N]) points,
#   piecewise linear, no wear factor) instead of eq. 5, and whose force lags that curve
#   (`damper.lag` [s]: h' = (F(v) - h) / lag, the compliance of oil and gas: hysteresis loops);
# - actuator dynamics of second order (`actuator.natural_hz`, `actuator.damping_ratio`) instead of
#   model.md's first-order lag: fa'' = w^2 (gain u - fa) - 2 zeta w fa'.
# The tire's footprint (a road averaged over a contact length) is a property of the road the tire
# sees, built by the road generator (Case.contact_length).
OUTSIDE_DEFAULTS = {"mount.node_mass": 0.0, "mount.damping": 0.0, "damper.table": (), "damper.lag": 0.0,
                    "actuator.natural_hz": 0.0, "actuator.damping_ratio": 0.0}
OUTSIDE_PHYSICS = tuple(OUTSIDE_DEFAULTS)
# The plant's states: wheel and body position and velocity, the massless mount's compression, the
# actuator's force, the mount node's position and velocity, the actuator's force rate (second-order
# actuator), the lagging damper's force. States a case does not use keep a zero derivative.
STATES = ("z1", "v1", "z2", "v2", "u", "fa", "zn", "vn", "fad", "h")

# Every channel the DAQ can record, and what the recordings hold by default (a car).
ALL_CHANNELS = ("road_height", "body_accel", "wheel_accel", "susp_travel", "body_pos", "wheel_pos")
CHANNELS = ("road_height", "body_accel", "wheel_accel", "susp_travel")
VALIDATION_FRACTION = 0.3  # diagnosis.md's default split, for the diagnostics in truth.json
PRE_ROLL_S = 3.0           # simulated before the recording starts (mid-drive start, filters settled)
FADE_S = 1.0               # road faded in over the first second of the pre-roll
MIN_INTERNAL_RATE = 4000.0  # Hz: the road grid (Hermite interpolation error negligible)
MAX_DELAY_S = 0.05          # the longest channel delay a sensor may have


class ModelError(ValueError):
    """A non-physical parameter set (as the FMU refuses it at initialization)."""


class Model:
    """model.md's quarter car with its optional effects, the actuator, and the out-of-library top
    mount.

    All parameters are plain float attributes so that the right-hand side stays cheap in pure Python.
    `top_mount` is the mount stiffness km [N/m]; 0 means no mount (damper fixed to the body).
    The states are (z1, v1, z2, v2, u, fa): wheel and body position and velocity, the mount's
    compression u and the actuator's applied force fa (model.md: lag * fa' = gain * command - fa;
    with lag 0 the force is gain * command at once and fa is unused).
    """

    def __init__(self, params: dict | None = None, top_mount: float = 0.0, outside: dict | None = None):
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
        self.ka, self.tau = float(p["actuator.gain"]), float(p["actuator.lag"])
        self.km = float(top_mount)
        self.outside = dict(outside or {})
        unknown = sorted(set(self.outside) - set(OUTSIDE_PHYSICS))
        if unknown:
            raise ModelError(f"unknown outside physics: {', '.join(unknown)}")
        o = {**OUTSIDE_DEFAULTS, **self.outside}
        self.mn, self.cm = float(o["mount.node_mass"]), float(o["mount.damping"])
        self.table = tuple((float(v), float(f)) for v, f in o["damper.table"]) if o["damper.table"] else ()
        self.tau_h = float(o["damper.lag"])
        self.wa = 2.0 * math.pi * float(o["actuator.natural_hz"])
        self.za = float(o["actuator.damping_ratio"])
        values = [self.m1, self.M2, self.g, self.c1, self.c3, self.k1, self.k2, self.k3, self.ka, self.tau,
                  self.mn, self.cm, self.tau_h, self.wa, self.za]
        if not all(math.isfinite(v) for v in values) or self.m1 <= 0 or self.M2 <= 0 or self.tau < 0:
            raise ModelError("masses must be positive, the actuator lag >= 0 and every parameter finite")
        if self.km < 0 or (self.km > 0 and self.mn == 0 and (self.x2 <= 0 or self.x3 <= 0)):
            raise ModelError("a top mount needs km >= 0 and a damper with positive slopes x2, x3")
        if min(self.mn, self.cm, self.tau_h, self.wa, self.za) < 0:
            raise ModelError("outside physics: node mass, mount damping, damper lag and actuator dynamics >= 0")
        if (self.mn > 0 or self.cm > 0) and self.km <= 0:
            raise ModelError("a mount node mass or mount damping needs a top mount stiffness")
        if self.cm > 0 and self.mn <= 0:
            raise ModelError("mount damping is simulated with a node mass only")
        if (self.table or self.tau_h > 0) and self.km > 0 and self.mn == 0:
            raise ModelError("a damper table or lag is not combined with a massless top mount")
        if self.table and (any(b[0] <= a[0] for a, b in zip(self.table, self.table[1:]))
                           or len(self.table) < 2):
            raise ModelError("damper.table: at least two (velocity, force) points, velocities increasing")
        self.s0, self.D0 = self._equilibrium()
        # The mount carries the static damper force k2*x1*x5 (x1 = 0 in `plausible`: none).
        self.u0 = self.k2 * self.x1 * self.x5 / self.km if self.km > 0 and self.mn == 0 else 0.0
        # With a node mass, the mount's static force: the static damper force less the node's weight.
        self.Fd0 = self.damper(0.0, 0.0) if not self.table else self.table_force(0.0)
        self.Fm0 = self.Fd0 - self.mn * self.g

    # -- element forces (eqs. 4 to 6); each works on floats and on numpy arrays alike
    def spring(self, s):
        return self.k1 * (self.c1 * s + self.c2 * s * s * s)

    def tire_poly(self, D):
        return self.k3 * (self.c3 * D + self.c4 * D * D + self.c5 * D * D * D)

    def damper(self, v, d, tanh=math.tanh):
        """Eq. 5: compression slope x2 for v >= 0, rebound slope x3 for v < 0."""
        slope = self.x3 + (self.x2 - self.x3) * (v >= 0)
        return self.k2 * (self.x1 + slope * v + self.x4 * v * abs(v)) * (self.x5 + self.x6 * tanh(d * self.pos_scale))

    def table_force(self, v):
        """The damper force of a measured curve (`damper.table`): piecewise linear in the velocity
        through its points, extended linearly beyond its ends; no stroke dependence, no wear factor.
        Floats and arrays."""
        vs = np.array([p[0] for p in self.table])
        fs = np.array([p[1] for p in self.table])
        v = np.asarray(v, float)
        f = np.interp(v, vs, fs)
        lo = (fs[1] - fs[0]) / (vs[1] - vs[0])
        hi = (fs[-1] - fs[-2]) / (vs[-1] - vs[-2])
        f = np.where(v < vs[0], fs[0] + lo * (v - vs[0]), f)
        f = np.where(v > vs[-1], fs[-1] + hi * (v - vs[-1]), f)
        return float(f) if f.ndim == 0 else f

    def damper_curve(self, v, d, tanh=math.tanh):
        """The damper's force at velocity v and stroke d: its table if it has one, else eq. 5."""
        return self.table_force(v) if self.table else self.damper(v, d, tanh)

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
        # the mount node (if it has mass) hangs on the body: the spring carries it too
        w_body = (self.M2 + self.mn) * self.g
        w_total = (self.m1 + self.M2 + self.mn) * self.g
        fd0 = self.table_force(0.0) if self.table else self.k2 * self.x1 * self.x5
        s0 = _first_rising_root(lambda s: self.spring(s) + fd0 - w_body)
        D0 = _first_rising_root(lambda D: self.tire_poly(D) - w_total)
        if s0 is None or D0 is None:
            raise ModelError("no static equilibrium (spring or tire cannot carry the weight within 1 m)")
        return s0, D0

    def applied(self, fa, cmd):
        """The actuator force acting: the lag's (or the actuator dynamics') state, or gain * command
        without either."""
        return fa if self.tau > 0 or self.wa > 0 else self.ka * cmd

    # -- the whole force balance
    def evaluate(self, y, q, qd, cmd=0.0, tanh=math.tanh, sqrt=math.sqrt):
        """The state derivatives and forces at one state (floats) or along a trajectory (arrays).

        `y` holds the plant states (z1, v1, z2, v2, u, fa, zn, vn, fad, h) (see STATES). Returns a
        dict: `der` the derivatives of the states (in their order) and the forces Fs, Fd (the
        damper's, on the wheel), Fm (the mount's, on the body), Ff, Fb, Ft, Fa. Pass np.tanh /
        np.sqrt for arrays."""
        z1, v1, z2, v2, u, fa, zn, vn, fad, h = y
        zero = 0.0 * v1
        d = z1 - z2
        sdot = v1 - v2
        Fs = self.spring(self.s0 + d)
        udot = vndot = fadd = hdot = zero
        if self.mn > 0:  # mount with its own node: the damper works between wheel and node
            dv, dd = v1 - vn, z1 - zn
        else:
            dv, dd = sdot, d
        if self.km > 0 and self.mn == 0:
            Fd = self.km * u
            udot = sdot - self.damper_velocity(Fd, d, tanh, sqrt)
        elif self.tau_h > 0:  # the damper's force lags its curve (oil and gas compliance)
            Fd = h + zero
            hdot = (self.damper_curve(dv, dd, tanh) - h) / self.tau_h
        else:
            Fd = self.damper_curve(dv, dd, tanh)
        if self.mn > 0:
            Fm = self.Fm0 + self.km * (zn - z2) + self.cm * (vn - v2)
            vndot = (Fd - Fm) / self.mn - self.g
        else:
            Fm = Fd
        Ff = self.Fc * tanh(sdot / self.v_eps) if self.Fc != 0 else zero
        e = d - self.gap
        Fb = self.kb * 0.5 * (e + abs(e))
        Ft = self.tire_poly(self.D0 + q - z1) + self.ct * (qd - v1)
        if self.lift_off:
            Ft = 0.5 * (Ft + abs(Ft))
        Fa = self.applied(fa, cmd) + zero
        if self.wa > 0:  # second-order actuator: fa'' = wa^2 (gain cmd - fa) - 2 za wa fa'
            fadot = fad + zero
            fadd = self.wa * self.wa * (self.ka * cmd - fa) - 2.0 * self.za * self.wa * fad
        elif self.tau > 0:
            fadot = (self.ka * cmd - fa) / self.tau
        else:
            fadot = zero
        Fwheel = Fs + Fd + Ff + Fb + Fa
        Fbody = Fs + Fm + Ff + Fb + Fa
        a2 = Fbody / self.M2 - self.g
        a1 = (Ft - Fwheel) / self.m1 - self.g
        return {"der": (v1, a1, v2, a2, udot, fadot, vn, vndot, fadd, hdot),
                "Fs": Fs, "Fd": Fd, "Fm": Fm, "Ff": Ff, "Fb": Fb, "Ft": Ft, "Fa": Fa}

    def initial_state(self, q0, cmd0=0.0):
        """Static equilibrium for the road height q0: z1 = z2 = q0, at rest, the massless mount at its
        static deflection, the mount node at rest on the body, the actuator's force at gain * command
        (model.md: Fa(t0) = gain * u(t0)), a lagging damper at its static force."""
        return np.array([q0, 0.0, q0, 0.0, self.u0, self.ka * cmd0, q0, 0.0, 0.0, self.Fd0])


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


def iso8608_road(t0, t1, dt, speed, class_index, seed, band=(0.025, 3.0), bumps=(), fade_s=FADE_S,
                 contact_length=0.0):
    """ISO 8608 random-phase multisine road over [t0, t1] on the grid dt, plus bumps.

    Spatial PSD Gd(n) = 16e-6 * 4^i * (n / 0.1)^-2 m^3 (i = 0 for class A); lines every 1/T in time
    (T = t1 - t0, so the multisine is one period of the record) between band[0] and band[1] cycles/m,
    each of amplitude sqrt(2 Gd(n) dn) with dn = df / v and a random phase. Height, velocity and
    acceleration are summed exactly on the grid by inverse FFT. Faded in from flat over `fade_s`
    from t0 (a C2 smoothstep). `bumps`: (time [s], length [m], height [m]) humps of the C3 shape
    h sin^4(pi x / L) (height < 0: potholes).

    `contact_length` L > 0: the road as a tire's footprint sees it, the height averaged over L
    along the road (each line's amplitude times sinc(n L), n in cycles/m; same phases, so it is
    the same road through the footprint's filter). Bumps are added unfiltered.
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
    if contact_length > 0:
        amp *= np.sinc(nspace * contact_length)  # numpy's sinc(x) = sin(pi x) / (pi x)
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


def _smoothstep(t, start, fade_s):
    """The C2 fade-in w = 10 s^3 - 15 s^4 + 6 s^5 from `start` over `fade_s`, and its two
    derivatives (0 before `start`)."""
    s = np.clip((t - start) / fade_s, 0.0, 1.0)
    inside = (s > 0) & (s < 1)
    w = s**3 * (10 - 15 * s + 6 * s**2)
    w1 = np.where(inside, 30 * s**2 * (1 - s) ** 2 / fade_s, 0.0)
    w2 = np.where(inside, 60 * s * (1 - s) * (1 - 2 * s) / fade_s**2, 0.0)
    return w, w1, w2


def sweep_signal(t0, t1, dt, start, f0, f1, amplitude, duration, fade_s=0.5):
    """An exponential swept sine on the grid dt over [t0, t1]: A sin(phi(t)) from `start`, the
    frequency rising (or falling) from f0 to f1 over `duration` (phi' = 2 pi f0 e^(k (t - start))),
    faded in over `fade_s` and zero before `start`; height, velocity, acceleration exactly."""
    t = t0 + dt * np.arange(int(round((t1 - t0) / dt)) + 1)
    k = math.log(f1 / f0) / duration
    tau = np.maximum(t - start, 0.0)
    e = np.exp(k * tau)
    phi = 2 * np.pi * f0 * (e - 1.0) / k
    phi1 = 2 * np.pi * f0 * e
    phi2 = 2 * np.pi * f0 * k * e
    x = amplitude * np.sin(phi)
    x1 = amplitude * np.cos(phi) * phi1
    x2 = -amplitude * np.sin(phi) * phi1**2 + amplitude * np.cos(phi) * phi2
    w, w1, w2 = _smoothstep(t, start, fade_s)
    return GridRoad(t0, dt, w * x, w * x1 + w1 * x, w * x2 + 2 * w1 * x1 + w2 * x)


def multisine_signal(t0, t1, dt, band, rms_value, seed, start, fade_s=0.5, slope=0.0):
    """A random-phase multisine on the grid dt over [t0, t1] with lines every 1 / (t1 - t0) in
    `band` [Hz], amplitude ~ f^slope, rms `rms_value`, faded in from `start`; exact derivatives by
    inverse FFT."""
    n = int(round((t1 - t0) / dt)) + 1
    m = n - 1
    T = m * dt
    k = np.arange(m // 2 + 1)
    f = k / T
    lines = (f >= band[0]) & (f <= band[1]) & (k < m / 2)
    amp = np.zeros(k.size)
    amp[lines] = f[lines] ** slope
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    phase = rng.uniform(0.0, 2.0 * np.pi, k.size)
    spec = 0.5 * m * amp * np.exp(1j * phase)
    jw = 2j * np.pi * f

    def periodic(x):
        return np.append(x, x[0])

    h0 = periodic(np.fft.irfft(spec, m))
    scale = rms_value / float(np.sqrt(np.mean(h0[:-1] ** 2)))
    h0 = h0 * scale
    h1 = periodic(np.fft.irfft(spec * jw, m)) * scale
    h2 = periodic(np.fft.irfft(spec * jw * jw, m)) * scale
    t = t0 + dt * np.arange(n)
    w, w1, w2 = _smoothstep(t, start, fade_s)
    return GridRoad(t0, dt, w * h0, w * h1 + w1 * h0, w * h2 + 2 * w1 * h1 + w2 * h0)


# ------------------------------------------------------------------------------- integration

RTOL, ATOL, MAX_STEP = 1e-10, 1e-12, 1e-3


def _accelerations(m: Model):
    """model.md's force balance (and the outside physics) for one state as a closure over plain
    floats: the same equations as Model.evaluate (a test holds the two together), written out
    because a 120 s case costs over a million calls and every attribute lookup counts. Returns
    acc(z1, v1, z2, v2, u, fa, zn, vn, fad, h, q, qd, cmd) -> (a1, a2, udot, fadot, vndot, fadd, hdot)."""
    tanh, sqrt = math.tanh, math.sqrt
    s0, D0, u0 = m.s0, m.D0, m.u0
    k1c1, k1c2 = m.k1 * m.c1, m.k1 * m.c2
    k3c3, k3c4, k3c5 = m.k3 * m.c3, m.k3 * m.c4, m.k3 * m.c5
    k2, x1, x2, x3, x4, x5, x6, ps = m.k2, m.x1, m.x2, m.x3, m.x4, m.x5, m.x6, m.pos_scale
    Fc, inv_veps = m.Fc, 1.0 / m.v_eps
    kb, gap, ct, lift, km = m.kb, m.gap, m.ct, m.lift_off, m.km
    ka, tau = m.ka, m.tau
    inv_tau = 1.0 / tau if tau > 0 else 0.0
    inv_m1, inv_M2, grav = 1.0 / m.m1, 1.0 / m.M2, m.g
    mn, cm, Fm0 = m.mn, m.cm, m.Fm0
    inv_mn = 1.0 / mn if mn > 0 else 0.0
    massless_mount = km > 0 and mn == 0
    tau_h = m.tau_h
    inv_tau_h = 1.0 / tau_h if tau_h > 0 else 0.0
    wa, za = m.wa, m.za
    wa2, two_za_wa = wa * wa, 2.0 * za * wa
    tv = [p[0] for p in m.table]
    tf = [p[1] for p in m.table]
    if m.table:  # the table's segments, extended at both ends by their end slopes
        slopes = [(tf[i + 1] - tf[i]) / (tv[i + 1] - tv[i]) for i in range(len(tv) - 1)]
        last = len(slopes) - 1
    table = bool(m.table)

    def curve(v, dd):
        if table:
            i = 0
            while i < last and v > tv[i + 1]:
                i += 1
            return tf[i] + slopes[i] * (v - tv[i])
        P = k2 * (x5 + x6 * tanh(dd * ps))
        if v >= 0:
            return (x1 + x2 * v + x4 * v * v) * P
        return (x1 + x3 * v - x4 * v * v) * P

    def acc(z1, v1, z2, v2, u, fa, zn, vn, fad, h, q, qd, cmd):
        d = z1 - z2
        sdot = v1 - v2
        s = s0 + d
        F = k1c1 * s + k1c2 * s * s * s
        udot = vndot = hdot = fadd = 0.0
        if massless_mount:
            # top mount: the damper force is the mount force; the damper velocity follows from it
            Fd = km * u
            g = Fd / (k2 * (x5 + x6 * tanh(d * ps))) - x1
            if g >= 0:
                a, ag = x2, g
            else:
                a, ag = x3, -g
            disc = a * a + 4.0 * x4 * ag
            w = 2.0 * ag / (a + sqrt(disc if disc > 0.0 else 0.0))
            udot = sdot - (w if g >= 0 else -w)
        else:
            dv, dd = (v1 - vn, z1 - zn) if mn else (sdot, d)
            if tau_h:
                Fd = h
                hdot = (curve(dv, dd) - h) * inv_tau_h
            else:
                Fd = curve(dv, dd)
        if mn:
            Fm = Fm0 + km * (zn - z2) + cm * (vn - v2)
            vndot = (Fd - Fm) * inv_mn - grav
        else:
            Fm = Fd
        if Fc:
            F += Fc * tanh(sdot * inv_veps)
        if kb and d > gap:
            F += kb * (d - gap)
        if wa:
            F += fa
            fadot = fad
            fadd = wa2 * (ka * cmd - fa) - two_za_wa * fad
        elif tau > 0:
            F += fa
            fadot = (ka * cmd - fa) * inv_tau
        else:
            F += ka * cmd
            fadot = 0.0
        D = D0 + q - z1
        Ft = k3c3 * D + k3c4 * D * D + k3c5 * D * D * D + ct * (qd - v1)
        if lift and Ft < 0.0:
            Ft = 0.0
        return (Ft - F - Fd) * inv_m1 - grav, (F + Fm) * inv_M2 - grav, udot, fadot, vndot, fadd, hdot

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


def _zero_function():
    def zero(_t):
        return 0.0, 0.0

    return zero


def butterworth_sections(order: int, cutoff_hz: float):
    """An analog Butterworth low-pass as a cascade of unit-DC-gain sections: (w^2, 2 zeta w) for each
    pole pair (zeta = sin((2k - 1) pi / 2N)), plus (w, None) for the real pole of an odd order."""
    w = 2.0 * math.pi * cutoff_hz
    sections = [(w * w, 2.0 * math.sin((2 * k - 1) * math.pi / (2 * order)) * w) for k in range(1, order // 2 + 1)]
    if order % 2:
        sections.append((w, None))
    return sections


def group_delay_s(aa):
    """The low-frequency group delay [s] of an anti-alias filter (order, cutoff) or None: the sum of
    2 zeta / w per second-order section and 1 / w for a real pole. A sensor's filter is, at the
    frequencies a car moves, a delay of this much (what a delay estimate against the road sees)."""
    if not aa:
        return 0.0
    return sum(c / w2 if c is not None else 1.0 / w2 for w2, c in butterworth_sections(*aa))


# The signal each recordable channel measures, as an expression of the right-hand side's locals.
SIGNAL = {"road_height": "qr", "body_accel": "a2", "wheel_accel": "a1", "susp_travel": "(z2 - z1)",
          "body_pos": "z2", "wheel_pos": "z1"}
N_PLANT = len(STATES)


def _filters(aa, channels):
    """Per channel, its filter sections: `aa` is one (order, cutoff) for every channel, a dict of
    channel -> (order, cutoff) or None (an encoder: no filter), or None for no filters at all."""
    if aa is None:
        return {c: [] for c in channels}
    if isinstance(aa, dict):
        return {c: butterworth_sections(*aa[c]) if aa.get(c) else [] for c in channels}
    return {c: butterworth_sections(*aa) for c in channels}


def _rhs(model: Model, road_at, command_at, filters, recorded_road_at=None):
    """The ODE right-hand side: the plant states (z1, v1, z2, v2, u, fa), then the states of each
    recorded channel's analog anti-alias filter, driven by the clean signals. A real DAQ filters the
    analog signal before the ADC: integrating the filter with the plant is that, exactly, and lets
    the recording be sampled at its own times (no oversampled intermediate signal).

    Filter states are stored divided by a scale (see FILTER_TOL), so that the solver's absolute
    tolerance, not its relative one, sets their accuracy."""
    acc = _accelerations(model)
    lines, names, j = [], [], N_PLANT
    for channel, sections in filters.items():
        sp = _filter_scale(channel)
        x = SIGNAL[channel]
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
    states = "".join(f", y{i}" for i in range(N_PLANT, j))
    code = "\n".join([
        "def rhs(t, y):",
        f"    z1, v1, z2, v2, u, fa, zn, vn, fad, h{states} = y.tolist()",
        "    q, qd = road_at(t)",
        "    qr = recorded_road_at(t)[0]" if recorded_road_at is not None else "    qr = q",
        "    cmd = command_at(t)[0]",
        "    a1, a2, udot, fadot, vndot, fadd, hdot = acc(z1, v1, z2, v2, u, fa, zn, vn, fad, h, q, qd, cmd)",
        *("    " + line for line in lines),
        f"    return [v1, a1, v2, a2, udot, fadot, vn, vndot, fadd, hdot{''.join(', ' + n for n in names)}]",
    ])
    scope = {"road_at": road_at, "command_at": command_at, "acc": acc, "recorded_road_at": recorded_road_at}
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
CHANNEL_SCALE = {"road_height": 0.01, "body_accel": 1.0, "wheel_accel": 1.0, "susp_travel": 0.01,
                 "body_pos": 0.01, "wheel_pos": 0.01}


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


def simulate(model: Model, road: GridRoad, t_out, aa=None, command: GridRoad | None = None,
             channels=CHANNELS, contact: GridRoad | None = None):
    """Integrates `model` from the static equilibrium at road.t0 and returns the plant states at the
    (increasing) times t_out as an (n, N_PLANT) array; with `aa` (one (order, cutoff) for every
    channel, or a dict channel -> (order, cutoff) or None) also each of `channels` through its
    anti-alias filter at t_out, as a dict. `command` is the actuator command signal (none: 0).
    `contact`: the road the tire sees, when it differs from the recorded `road` (a footprint
    averages the road over its length). t_out should lie on the road grid where outputs are
    computed from the states, so that the road there is exact."""
    t_out = np.asarray(t_out, float)
    filters = _filters(aa, channels) if aa is not None else {}
    tire_road = contact if contact is not None else road
    q0 = float(tire_road.q[0])
    cmd0 = float(command.q[0]) if command is not None else 0.0
    y0 = list(model.initial_state(q0, cmd0))
    a1_0, a2_0 = _accelerations(model)(*y0, q0, 0.0, cmd0)[:2]
    at_rest = {"road_height": float(road.q[0]), "body_accel": a2_0, "wheel_accel": a1_0, "susp_travel": 0.0,
               "body_pos": q0, "wheel_pos": q0}
    for name, sections in filters.items():  # filters at rest on the signals at the start
        scale = _filter_scale(name)
        for _, c in sections:
            y0 += [at_rest[name] / scale] if c is None else [at_rest[name] / scale, 0.0]
    command_at = _road_function(command) if command is not None else _zero_function()
    recorded_at = _road_function(road) if contact is not None else None
    solver = _dop853(_rhs(model, _road_function(tire_road), command_at, filters, recorded_at), y0, road.t0)
    Y = np.empty((t_out.size, len(y0)))
    for k, tk in enumerate(t_out):
        Y[k] = y0 if tk == road.t0 else solver.integrate(tk)
        if not solver.successful():
            raise RuntimeError(f"integration failed at t = {tk:.6f} s")
    if not np.all(np.isfinite(Y)):
        raise RuntimeError("integration produced non-finite states")
    states = Y[:, :N_PLANT]
    if aa is None:
        return states
    # the output of each channel's last section (a position-like state) is the filtered signal;
    # an unfiltered channel (an encoder) is the clean signal itself, computed by the caller
    filtered, at = {}, N_PLANT
    for name, sections in filters.items():
        size = _filter_state_size(sections)
        if size:
            last = size - (1 if sections[-1][1] is None else 2)
            filtered[name] = Y[:, at + last] * _filter_scale(name)
        at += size
    return states, filtered


def outputs(model: Model, states, q, qd, cmd=None):
    """Output signals along a trajectory (model.md names), from the states and the inputs there
    (q, qd: the road the tire sees)."""
    y = np.asarray(states).T
    cmd = np.zeros_like(y[0]) if cmd is None else np.asarray(cmd, float)
    r = model.evaluate(tuple(y), q, qd, cmd, np.tanh, np.sqrt)
    z1, v1, z2, v2 = y[:4]
    a1, a2 = r["der"][1], r["der"][3]
    return {
        "body_accel": a2, "wheel_accel": a1, "body_pos": z2, "wheel_pos": z1, "body_vel": v2,
        "wheel_vel": v1, "susp_travel": z2 - z1, "tire_compression": model.D0 + q - z1,
        "spring_force": r["Fs"], "damper_force": r["Fd"], "mount_force": r["Fm"], "friction_force": r["Ff"],
        "bump_force": r["Fb"], "tire_force": r["Ft"], "susp_force": r["Fs"] + r["Fm"] + r["Ff"] + r["Fb"] + r["Fa"],
        "actuator_force": r["Fa"], "mount_rate": r["der"][4],
    }


def simulate_held(model: Model, t, q, cmd=None):
    """The FMU's co-simulation semantics, for the cross-check with it: road height q[k] (and the
    actuator command cmd[k], if given) held over [t[k], t[k+1]] (zero-order hold, road velocity 0),
    each interval integrated by DOP853 to its end (a new call per interval, so the held input's
    jump is never stepped over). Returns the outputs at t[1:], each with the state at t[k+1] and the
    input held over the step that ended there, as the FMU reports them."""
    cmd = np.zeros(len(t)) if cmd is None else np.asarray(cmd, float)
    held = [float(q[0]), float(cmd[0])]

    def road_at(_t):
        return held[0], 0.0

    def command_at(_t):
        return held[1], 0.0

    solver = _dop853(_rhs(model, road_at, command_at, {}), model.initial_state(held[0], held[1]),
                     float(t[0]))
    rows = np.empty((len(t) - 1, N_PLANT))
    for k in range(len(t) - 1):
        held[0], held[1] = float(q[k]), float(cmd[k])
        rows[k] = solver.integrate(float(t[k + 1]))
        if not solver.successful():
            raise RuntimeError(f"integration failed at t = {t[k + 1]:.6f} s")
    return outputs(model, rows, np.asarray(q[:-1], float), np.zeros(len(t) - 1), cmd[:-1])


# ------------------------------------------------------------------------------------- sensors

@dataclass(frozen=True)
class Sensor:
    """A data-acquisition chain: per channel a gain error, a pure delay (transducer electronics,
    channel skew), a constant offset (an accelerometer's bias, an encoder's zero), the DAQ's analog
    Butterworth anti-alias filter (`aa_order`, `aa_cutoff_hz` for every channel, or per channel in
    `aa`, None for an encoder without one), sampling, and white noise of a fraction of the
    channel's rms (transducer and ADC noise in the recorded band). Gain and offset act before the
    filter in a real chain; they are applied after it here, which is the same for a linear filter
    of unit DC gain."""

    noise: dict = field(default_factory=lambda: {"road_height": 0.01, "body_accel": 0.03,
                                                 "wheel_accel": 0.03, "susp_travel": 0.02})
    bias: dict = field(default_factory=lambda: {"body_accel": 0.05, "wheel_accel": -0.10})  # m/s2
    gain: dict = field(default_factory=lambda: {"road_height": 1.0, "body_accel": 1.02,
                                                "wheel_accel": 0.985, "susp_travel": 1.01})
    aa_order: int = 4
    aa_cutoff_hz: float = 100.0
    delay: dict = field(default_factory=dict)   # s, per channel (default 0)
    aa: dict | None = None                      # per channel (order, cutoff) or None

    def filter_of(self, channel):
        """The anti-alias filter (order, cutoff) of `channel`, or None."""
        if self.aa is not None and channel in self.aa:
            return self.aa[channel]
        return (self.aa_order, self.aa_cutoff_hz)

    def relative_delay(self, channel):
        """The delay a delay estimate against the road sees for `channel` [s]: its pure delay and its
        filter's low-frequency group delay, less the road channel's."""
        own = self.delay.get(channel, 0.0) + group_delay_s(self.filter_of(channel))
        road = self.delay.get("road_height", 0.0) + group_delay_s(self.filter_of("road_height"))
        return own - road


def measure(sensor: Sensor, filtered: dict, clean: dict, seed: int, channels):
    """Recorded channels from the anti-alias-filtered ones (at the recording's samples, each already
    read at its own delay): gain, offset, noise with sigma = fraction * rms(clean channel). Returns
    (recorded, noise_free)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 2]))
    out, noise_free = {}, {}
    for name in channels:
        y = sensor.gain.get(name, 1.0) * filtered[name] + sensor.bias.get(name, 0.0)
        sigma = sensor.noise.get(name, 0.0) * float(np.sqrt(np.mean(clean[name] ** 2)))
        noise_free[name] = y
        out[name] = y + sigma * rng.standard_normal(y.size)
    return out, noise_free


# --------------------------------------------------------------------------------------- cases

@dataclass(frozen=True)
class Case:
    name: str
    description: str
    truth: dict                      # FMI-name parameters of the true car beyond `system`
    expected: tuple = ()             # library effects the diagnosis should name
    baseline: dict = field(default_factory=dict)  # what the engineer believes beyond `system`
    top_mount: float = 0.0           # km [N/m] of the out-of-library top mount, 0 = none
    road_class: int = 1              # ISO 8608 class index: 0 A, 1 B, 2 C, 3 D
    speed: float = 20.0              # m/s
    bumps: tuple = ()                # (fraction of the duration, length [m], height [m])
    sensor: Sensor = field(default_factory=Sensor)
    out_of_library: str = ""         # name of the out-of-library effect, if any
    # the car or rig both truth and baseline start from, beyond `plausible` (a rig's own values)
    system: dict = field(default_factory=dict)
    # the recorded channels besides road_height
    channels: tuple = ("body_accel", "wheel_accel", "susp_travel")
    excitation: str = "iso8608"      # the road: an ISO 8608 road, or a rig's "sweep"
    # the actuator command: None, or {"kind": "multisine", "rms": ..., "band": (lo, hi)} or
    # {"kind": "sweep", "amplitude": ..., "band": (from, to)}
    actuator: dict | None = None
    rate: float | None = None        # the case's own sampling rate and duration (a rig's)
    duration: float | None = None
    second_recording: bool = False   # a second recording of the same car or rig, to validate with
    calibrate: tuple = ()            # what the engineer asks `qcar diagnose --calibrate` for
    scored: tuple = ()               # calibration estimates scored against the truth
    draw: object = None              # seed -> {"truth": ..., "baseline": ..., "sensor": ...}
    outside: dict = field(default_factory=dict)  # physics outside the tool's model (OUTSIDE_DEFAULTS)
    contact_length: float = 0.0      # the tire's footprint [m] (0: a point contact)
    # library effects that model the outside physics in kind (a lagging damper is a compliance in
    # series with it, as a top mount is): naming them is not a misattribution
    acceptable: tuple = ()
    # channels the DAQ does not measure but derives from another recorded one, with the filter:
    # {"body_accel": ("savgol", window, polyorder, "body_pos")} is the Savitzky-Golay second
    # derivative of the recorded encoder (its noise included), as a rig's software does
    derived: dict = field(default_factory=dict)
    # base parameters scored as the improved model has them in effect (a rate times its wear
    # factor): a diagnosis without --calibrate may call a manual's error wear or calibrate it
    effective: tuple = ()


def resolve(case: Case, seed: int) -> Case:
    """The case for one seed: `draw` (if any) sets the truth, baseline and sensors of this seed,
    from ranges, so several seeds are several cars."""
    if case.draw is None:
        return case
    rng = np.random.default_rng(np.random.SeedSequence([seed, 17]))
    changes = case.draw(rng)
    return Case(**{**asdict_shallow(case), **changes, "draw": None})


def asdict_shallow(case: Case) -> dict:
    return {f: getattr(case, f) for f in case.__dataclass_fields__}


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

# A DAQ whose channels have anti-alias filters of their own (order and cut-off per channel).
DAQ_D = Sensor(noise={"road_height": 0.01, "body_accel": 0.03, "wheel_accel": 0.04, "susp_travel": 0.02},
               bias={"body_accel": -0.04, "wheel_accel": 0.08},
               gain={"road_height": 1.0, "body_accel": 1.03, "wheel_accel": 0.98, "susp_travel": 1.01},
               aa={"road_height": (2, 150.0), "body_accel": (4, 100.0), "wheel_accel": (2, 400.0),
                   "susp_travel": (4, 200.0)})

# A measured damper curve (velocity [m/s], force [N], compression positive): digressive, with
# blow-off knees near 0.1 m/s, of the `plausible` damper's size at low speed and well below it fast.
DAMPER_TABLE = ((-1.0, -1300.0), (-0.3, -600.0), (-0.1, -330.0), (-0.03, -140.0), (0.0, 0.0),
                (0.03, 55.0), (0.1, 120.0), (0.3, 230.0), (1.0, 520.0))

# Bumps for the bump-stop cases: three humps, two in the fit segment and one in the validation
# segment (the last 30 %); for lift-off two potholes and two humps that launch the wheel, each a
# few tens of milliseconds in the air.
HUMPS = ((0.22, 1.2, 0.045), (0.51, 1.2, 0.050), (0.86, 1.2, 0.045))
LAUNCHERS = ((0.18, 0.8, -0.06), (0.47, 0.8, 0.05), (0.81, 0.8, 0.05), (0.93, 0.8, -0.06))

# A laboratory quarter-car rig: masses of a few kilograms on linear springs and a linear damper,
# driven by a shaker under the tire spring and an actuator between the masses, position encoders
# on body and wheel (no anti-alias filter), the shaker's own position sensor as the road.
RIG = {
    "m1": 1.2, "m2": 2.6, "spring.c1": 1100.0, "spring.c2": 0.0, "tire.c3": 6000.0, "tire.c4": 0.0,
    "tire.c5": 0.0, "damper.x1": 0.0, "damper.x2": 12.0, "damper.x3": 12.0, "damper.x4": 0.0,
    "damper.x5": 1.0, "damper.x6": 0.0,
}
RIG_SENSOR = Sensor(noise={"road_height": 0.005, "body_pos": 0.01, "wheel_pos": 0.01},
                    bias={"body_pos": 4e-4, "wheel_pos": -3e-4},
                    gain={"road_height": 1.0, "body_pos": 1.0, "wheel_pos": 1.0},
                    aa={"road_height": None, "body_pos": None, "wheel_pos": None})
RIG_CALIBRATE = ("m1", "spring.c1", "tire.c3", "damper.x2", "damper.x3")


def _uniform(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def _signed(rng, lo, hi):
    """A magnitude in [lo, hi] of either sign."""
    return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _draw_gains(rng):
    gains = {"road_height": 1.0, **{c: _uniform(rng, 0.92, 1.08) for c in ("body_accel", "wheel_accel", "susp_travel")}}
    return {"sensor": replace(DAQ_A, gain=gains)}


def _draw_delays(rng):
    delays = {c: _uniform(rng, 0.0, 0.005) for c in ("body_accel", "wheel_accel", "susp_travel")}
    return {"sensor": replace(DAQ_C, delay=delays)}


def _draw_payload(sign):
    def draw(rng):
        return {"truth": {"payload.mass": sign * _uniform(rng, 20.0, 60.0)}}
    return draw


def _off(rng):
    """A factor 20 to 50 % off 1, either way."""
    return 1.0 + _signed(rng, 0.2, 0.5)


def _draw_stiffness(rng):
    f1, f3 = _off(rng), _off(rng)
    p = {**PLAUSIBLE}
    return {"truth": {"spring.c1": f1 * p["spring.c1"], "spring.c2": f1 * p["spring.c2"],
                      "tire.c3": f3 * p["tire.c3"], "tire.c4": f3 * p["tire.c4"]},
            "scored": (("degradation.k1", f1), ("degradation.k3", f3))}


def _draw_stiffness_named(rng):
    f1, f3 = _off(rng), _off(rng)
    return {"truth": {"spring.c1": f1 * PLAUSIBLE["spring.c1"], "tire.c3": f3 * PLAUSIBLE["tire.c3"]}}


def _draw_active(rng):
    gain = _signed(rng, 0.3, 5.0)
    lag = _uniform(rng, 0.005, 0.040)
    return {"truth": {"actuator.gain": gain, "actuator.lag": lag},
            "actuator": {"kind": "multisine", "rms": 300.0 / abs(gain), "band": (0.5, 20.0)}}


def _draw_actuator_dynamics(rng):
    gain = _signed(rng, 0.3, 5.0)
    return {"outside": {"actuator.natural_hz": _uniform(rng, 8.0, 15.0),
                        "actuator.damping_ratio": _uniform(rng, 0.3, 0.6)},
            "truth": {"actuator.gain": gain},
            "actuator": {"kind": "multisine", "rms": 300.0 / abs(gain), "band": (0.5, 20.0)}}


def _draw_rig(extra=None, mass_scale=(1.0, 1.0), outside=None):
    """A rig of this seed: masses 1 to 3 kg, its springs and damper around RIG's, an actuator of
    either sign and gain 0.3 to 5 behind a 5 to 40 ms lag; the manual's values off by up to 3 times
    (the body mass, weighed, right). `mass_scale`: a range the masses, rates and forces are scaled
    by together (a lighter rig with the same modes); `outside(rng, truth)`: physics outside the
    model for the case's `outside`."""
    def draw(rng):
        scale = _uniform(rng, *mass_scale) if mass_scale[0] != mass_scale[1] else mass_scale[0]
        m1, m2 = scale * _uniform(rng, 1.0, 2.0), scale * _uniform(rng, 2.0, 3.0)
        c1 = scale * _uniform(rng, 800.0, 1500.0)
        c3 = scale * _uniform(rng, 4000.0, 8000.0)
        x = scale * _uniform(rng, 8.0, 16.0)
        gain = _signed(rng, 0.3, 5.0)
        truth = {"m1": m1, "m2": m2, "spring.c1": c1, "tire.c3": c3, "damper.x2": x, "damper.x3": x,
                 "actuator.gain": gain, "actuator.lag": _uniform(rng, 0.005, 0.040)}
        manual = {"m1": m1 * _log_uniform(rng, 1 / 3, 3), "m2": m2,
                  "spring.c1": c1 * _log_uniform(rng, 1 / 3, 3), "tire.c3": c3 * _log_uniform(rng, 1 / 3, 3)}
        manual["damper.x2"] = manual["damper.x3"] = x * _log_uniform(rng, 1 / 3, 3)
        weight = (m2 + m1) * 9.81
        if extra:
            truth.update(extra(rng, truth))
        out = {"truth": truth, "baseline": manual,
               "actuator": {"kind": "sweep", "amplitude": 0.15 * weight / abs(gain), "band": (20.0, 0.5)}}
        if outside:
            out["outside"] = outside(rng, truth)
        return out
    return draw


def _rig_digressive_damper(rng, truth):
    """A damper that is not eq. 5: twice the rig's slope up to 2 cm/s, half of it beyond (a valve
    that opens), as a measured table; no wear factor acts on it."""
    x = truth["damper.x2"]
    knee = 0.02
    f_knee = 2.0 * x * knee
    top = f_knee + 0.5 * x * (0.5 - knee)
    return {"damper.table": ((-0.5, -top), (-knee, -f_knee), (0.0, 0.0), (knee, f_knee), (0.5, top))}


def _draw_heavy_friction(rng):
    return {"truth": {"friction.force": _uniform(rng, 2000.0, 4000.0),
                      "degradation.k2": _uniform(rng, 0.8, 0.95)}}


def _draw_mixed_sensors(rng):
    """The rig's draw, recorded by exact encoders beside accelerometers with gain errors."""
    out = _draw_rig()(rng)
    gains = {"road_height": 1.0, "body_pos": 1.0, "wheel_pos": 1.0,
             "body_accel": _uniform(rng, 0.92, 1.08), "wheel_accel": _uniform(rng, 0.92, 1.08)}
    out["sensor"] = replace(MIXED_SENSOR, gain=gains)
    return out


def _rig_friction(rng, truth):
    return {"friction.force": _uniform(rng, 0.02, 0.05) * truth["m2"] * 9.81}


def _rig_tire_damping(rng, truth):
    critical = 2.0 * math.sqrt(truth["tire.c3"] * truth["m1"])
    return {"tire.damping": _uniform(rng, 0.08, 0.15) * critical}


RIG_CASE = dict(system=RIG, channels=("body_pos", "wheel_pos"), excitation="sweep", rate=500.0,
                duration=30.0, second_recording=True, calibrate=RIG_CALIBRATE, sensor=RIG_SENSOR,
                scored=("m1", "spring.c1", "tire.c3", "damper.x2", "damper.x3", "actuator.gain",
                        "actuator.lag"))
# A rig diagnosed with no flag but --validate-with: its rates are scored as the improved model
# has them (a wear factor times the manual's rate, or the rate the tool calibrated itself).
RIG_NO_FLAG = {**RIG_CASE, "calibrate": (), "scored": ("actuator.gain", "actuator.lag"),
               "effective": ("m1", "spring.c1", "tire.c3", "damper.x2")}

# A truck's quarter: a body of 4 t on a leaf spring, an axle end of 650 kg on dual tires, its own
# nominal data (body mode 1.6 Hz, wheel hop 9.7 Hz).
HEAVY = {"m1": 650.0, "m2": 4000.0, "spring.c1": 4.0e5, "spring.c2": 0.0, "tire.c3": 2.0e6, "tire.c4": 1.0e7,
         "tire.c5": 0.0, "damper.x1": 0.0, "damper.x2": 1.6e4, "damper.x3": 4.0e4, "damper.x4": -4.0e3,
         "damper.x5": 1.0, "damper.x6": 0.1, "damper.sigma_dz": 0.02}

# A car whose body accelerometer has its own 20 Hz low-pass (second order, causal), the other
# channels the DAQ's 100 Hz filter.
DAQ_F = Sensor(noise={"road_height": 0.01, "body_accel": 0.03, "wheel_accel": 0.03, "susp_travel": 0.02},
               bias={"body_accel": 0.04, "wheel_accel": -0.06},
               gain={"road_height": 1.0, "body_accel": 1.03, "wheel_accel": 0.97, "susp_travel": 1.0},
               aa={"road_height": (4, 100.0), "body_accel": (2, 20.0), "wheel_accel": (4, 100.0),
                   "susp_travel": (4, 100.0)})

# A rig recorded by exact encoders (no filter, gain 1) beside accelerometers behind the DAQ's
# 100 Hz anti-alias filter (their gains drawn per seed).
MIXED_SENSOR = Sensor(noise={"road_height": 0.005, "body_pos": 0.01, "wheel_pos": 0.01, "body_accel": 0.03,
                             "wheel_accel": 0.03},
                      bias={"body_pos": 4e-4, "wheel_pos": -3e-4, "body_accel": 0.02, "wheel_accel": -0.03},
                      gain={"road_height": 1.0, "body_pos": 1.0, "wheel_pos": 1.0, "body_accel": 1.0,
                            "wheel_accel": 1.0},
                      aa={"road_height": None, "body_pos": None, "wheel_pos": None, "body_accel": (4, 100.0),
                          "wheel_accel": (4, 100.0)})

CASES = [
    # controls: nothing missing, only wear (which is not missing physics)
    Case("control_new", "new car, baseline new: nothing to find", {**NEW}, sensor=DAQ_A),
    Case("control_worn", "group 2 wear (k = 0.95/0.83/0.70), baseline new: wear only", {**GROUP2},
         sensor=DAQ_B, scored=("degradation.k1", "degradation.k2", "degradation.k3")),
    Case("control_half_worn", "wear after 100 000 km, baseline new, rougher road", {**HALF_LIFE},
         road_class=2, speed=15.0, sensor=DAQ_C, scored=("degradation.k1", "degradation.k2", "degradation.k3")),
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
    # a payload is calibration (the body's mass), not missing physics
    Case("payload", "payload 60 kg (driver and luggage), new car", {"payload.mass": 60.0},
         sensor=DAQ_A, scored=("payload.mass",)),
    # effects mixed with wear
    Case("friction_worn", "strut friction 30 N with a worn damper (k2 = 0.85)",
         {"friction.force": 30.0, "degradation.k2": 0.85}, expected=("strut_friction",), sensor=DAQ_C),
    Case("payload_worn", "payload 80 kg on a worn car (k = 0.95/0.85/0.80)",
         {"payload.mass": 80.0, "degradation.k1": 0.95, "degradation.k2": 0.85, "degradation.k3": 0.80},
         sensor=DAQ_B, scored=("payload.mass", "degradation.k2")),
    Case("bump_stop_worn", "bump stop (gap 30 mm, 100 kN/m) with a worn damper (k2 = 0.85), three humps",
         {"bump_stop.gap": 0.030, "bump_stop.stiffness": 100000.0, "degradation.k2": 0.85},
         expected=("bump_stop",), bumps=HUMPS, sensor=DAQ_A),
    Case("tire_damping_worn", "tire damping 200 N s/m with a worn damper and tire (k2 = 0.85, k3 = 0.85)",
         {"tire.damping": 200.0, "degradation.k2": 0.85, "degradation.k3": 0.85},
         expected=("tire_damping",), sensor=DAQ_B),
    Case("friction_wrong_wear", "strut friction 40 N on group 2 wear; the engineer believes k2 = 0.9",
         {"friction.force": 40.0, **GROUP2}, expected=("strut_friction",),
         baseline={"degradation.k2": 0.9}, sensor=DAQ_A),
    # a massless elastic top mount: a library effect since issue 10
    Case("top_mount", "elastic damper top mount 400 kN/m in series with the damper",
         {}, top_mount=4.0e5, expected=("top_mount",), sensor=DAQ_C),
    Case("top_mount_worn", "damper top mount 400 kN/m with a worn damper (k2 = 0.85)",
         {"degradation.k2": 0.85}, top_mount=4.0e5, expected=("top_mount",), sensor=DAQ_B),
    # physics outside the tool's model (issue 10): named in kind, or flagged unexplained
    Case("mount_node", "a rubber top mount (600 kN/m, 200 N s/m) carrying a 4 kg node under the damper rod",
         {}, top_mount=6.0e5, outside={"mount.node_mass": 4.0, "mount.damping": 200.0},
         out_of_library="mount_node_mass", acceptable=("top_mount",), sensor=DAQ_D),
    Case("damper_curve", "the damper follows a measured digressive curve (blow-off knees) and lags it by 4 ms",
         {}, outside={"damper.table": DAMPER_TABLE, "damper.lag": 0.004}, out_of_library="damper_table_hysteresis",
         acceptable=("top_mount",), sensor=DAQ_D),
    Case("footprint", "the tire averages the road over a 0.3 m footprint, class C road at 10 m/s",
         {}, contact_length=0.3, road_class=2, speed=10.0, out_of_library="tire_footprint", sensor=DAQ_B),
    Case("actuator_dynamics", "an active car whose actuator is a resonant second-order system (8 to 15 Hz, "
         "damping ratio 0.3 to 0.6) of gain 0.3 to 5 of either sign", {}, draw=_draw_actuator_dynamics,
         out_of_library="actuator_second_order", sensor=DAQ_C),
    # recordings of the body's acceleration only (issue 10)
    Case("body_only_control", "group 2 wear, body acceleration recorded alone", {**GROUP2},
         channels=("body_accel",), sensor=DAQ_D),
    Case("body_only_mount_node", "the rubber top mount with its 4 kg node, body acceleration recorded alone",
         {}, top_mount=6.0e5, outside={"mount.node_mass": 4.0, "mount.damping": 200.0},
         out_of_library="mount_node_mass", acceptable=("top_mount",), channels=("body_accel",), sensor=DAQ_A),
    # what real measurements bring, nothing missing (issue 9): one car per seed from the ranges
    Case("sensor_gains", "channel gains 0.92 to 1.08 (against the road's), nothing else", {},
         draw=_draw_gains, scored=("body_accel.gain", "wheel_accel.gain", "susp_travel.gain")),
    Case("sensor_delays", "channel delays 0 to 5 ms against the road, nothing else", {},
         draw=_draw_delays, scored=("body_accel.delay_s", "wheel_accel.delay_s", "susp_travel.delay_s")),
    Case("light_body", "a body 20 to 60 kg lighter than the baseline's", {}, draw=_draw_payload(-1.0),
         sensor=DAQ_B, scored=("payload.mass",)),
    Case("heavy_body", "a body 20 to 60 kg heavier than the baseline's", {}, draw=_draw_payload(1.0),
         sensor=DAQ_C, scored=("payload.mass",)),
    Case("stiffness_off", "spring and tire laws 20 to 50 % off the baseline's (no --calibrate)", {},
         draw=_draw_stiffness, sensor=DAQ_A, scored=("degradation.k1", "degradation.k3")),
    Case("stiffness_named", "spring.c1 and tire.c3 20 to 50 % off, with --calibrate spring.c1,tire.c3", {},
         draw=_draw_stiffness_named, sensor=DAQ_B, calibrate=("spring.c1", "tire.c3"),
         scored=("spring.c1", "tire.c3")),
    Case("active", "an active car: actuator gain of either sign 0.3 to 5, lag 5 to 40 ms, its command recorded",
         {}, draw=_draw_active, sensor=DAQ_C, scored=("actuator.gain", "actuator.lag")),
    Case("rig", "a laboratory rig (1 to 3 kg, linear springs, encoders, 500 Hz, 30 s swept sines), "
         "the manual off by up to 3 times, a second recording to validate", {}, draw=_draw_rig(), **RIG_CASE),
    Case("rig_friction", "the rig with dry friction in its linear bearings", {}, expected=("strut_friction",),
         draw=_draw_rig(_rig_friction), **RIG_CASE),
    Case("rig_tire_damping", "the rig with a damped tire spring", {}, expected=("tire_damping",),
         draw=_draw_rig(_rig_tire_damping), **RIG_CASE),
    # what real rigs and vehicles bring (issue 21): no flag but --validate-with, a manual that is
    # off, a heavy vehicle, sensors of every kind
    Case("rig_no_flag", "the rig diagnosed with no flag but --validate-with (its manual off by up to 3 times)",
         {}, draw=_draw_rig(), **RIG_NO_FLAG),
    Case("light_rig", "a rig of 0.3 to 0.9 kg (masses, rates and forces a fifth to a third of the rig's), "
         "no flag but --validate-with", {}, draw=_draw_rig(mass_scale=(0.15, 0.3)), **RIG_NO_FLAG),
    Case("rig_damper_law", "a rig whose damper is not eq. 5 (twice its slope to 2 cm/s, half beyond), "
         "its manual off, no flag but --validate-with", {}, draw=_draw_rig(outside=_rig_digressive_damper),
         out_of_library="damper_law", acceptable=("strut_friction",),
         # its damper has no eq. 5 slope to compare damper.x2 with
         **{**RIG_NO_FLAG, "effective": ("m1", "spring.c1", "tire.c3")}),
    Case("rig_mixed_sensors", "the rig recorded by exact encoders beside accelerometers with gain errors "
         "of 0.92 to 1.08, no flag but --validate-with", {}, draw=_draw_mixed_sensors,
         **{**RIG_NO_FLAG, "channels": ("body_accel", "wheel_accel", "body_pos", "wheel_pos"),
            "scored": ("actuator.gain", "actuator.lag", "body_accel.gain", "wheel_accel.gain")}),
    Case("rig_derived_accel", "the rig with its body acceleration differentiated from its encoder "
         "(Savitzky-Golay, 31 samples, cubic), no flag but --validate-with", {}, draw=_draw_rig(),
         derived={"body_accel": ("savgol", 31, 3, "body_pos")},
         **{**RIG_NO_FLAG, "channels": ("body_accel", "body_pos", "wheel_pos"),
            "sensor": replace(RIG_SENSOR, noise={**RIG_SENSOR.noise, "body_accel": 0.0},
                              aa={**RIG_SENSOR.aa, "body_accel": None})}),
    Case("filtered_accel", "a car whose body accelerometer has its own 20 Hz low-pass, group 2 wear",
         {**GROUP2}, sensor=DAQ_F, scored=("degradation.k2",)),
    Case("heavy_friction", "a truck's quarter (4 t body, 650 kg axle end, dual tires, its own nominal data) "
         "with leaf-spring friction of 2 to 4 kN and a damper worn to 0.8 to 0.95", {},
         expected=("strut_friction",), system=HEAVY, draw=_draw_heavy_friction, sensor=DAQ_A,
         scored=("degradation.k2",)),
]

# ----------------------------------------------------------------- several effects at once
# Compound cases (issue 29, item 6): two or three library effects in one car or rig, besides a
# wrong manual, a payload, a baseline that already has an effect switched on, or encoders that
# read a little off. Their helpers sit here, inside the table of cases that bench_diagnosis.py's
# cache key leaves out (the resolved case, which the key holds, is what they produce), so that
# adding them regenerates none of the cached cases above.

# Humps for a truck's quarter: two in the fit segment, one in the validation segment, each 4 m
# long and 70 to 75 mm high (the car's HUMPS are 1.2 m and 45 to 50 mm); at 20 m/s they compress
# the suspension some 25 mm beyond a 40 mm gap.
TRUCK_HUMPS = ((0.22, 4.0, 0.070), (0.51, 4.0, 0.075), (0.86, 4.0, 0.070))


def _draw_spring_off(rng):
    """A manual whose spring law (spring.c1 and spring.c2) is 20 % off the truth's, stiffer or
    softer per seed."""
    f = float(rng.choice([0.8, 1.2]))
    return {"baseline": {"spring.c1": f * PLAUSIBLE["spring.c1"], "spring.c2": f * PLAUSIBLE["spring.c2"]}}


def _draw_heavy_compound(rng):
    """The truck's leaf-spring friction of this seed and its bump stop (4 cm beyond the static
    position, 5 times the leaf spring's rate)."""
    return {"truth": {"friction.force": _uniform(rng, 2000.0, 4000.0), "bump_stop.gap": 0.040,
                      "bump_stop.stiffness": 2.0e6}}


def _rig_friction_tire_damping(rng, truth):
    return {**_rig_friction(rng, truth), **_rig_tire_damping(rng, truth)}


def _draw_rig_encoder_scale(rng):
    """The rig of this seed (the same as rig_no_flag's) whose position encoders read 0.5 to 1 %
    off, each of either sign (a pulley's radius), the shaker's sensor exact: scored as the suspect
    gains the tool reports for them. The encoders count as fine encoders do (noise 0.1 % of
    their rms, the shaker's 0.2 %): a scale error of a share of a percent is then several times
    their noise, as on a real rig."""
    out = _draw_rig()(rng)
    gains = {"road_height": 1.0, "body_pos": 1.0 + _signed(rng, 0.005, 0.01),
             "wheel_pos": 1.0 + _signed(rng, 0.005, 0.01)}
    out["sensor"] = replace(RIG_SENSOR, gain=gains,
                            noise={"road_height": 0.002, "body_pos": 0.001, "wheel_pos": 0.001})
    out["scored"] = (*RIG_NO_FLAG["scored"], ("body_pos.suspect_gain", gains["body_pos"]),
                     ("wheel_pos.suspect_gain", gains["wheel_pos"]))
    return out


CASES += [
    Case("friction_bump_stop", "strut friction 60 N and a bump stop (gap 30 mm, 100 kN/m) touched by three "
         "humps, new car; the humps lift the wheel off, which the engineer's baseline already models "
         "(tire lift-off on in both)",
         {"friction.force": 60.0, "bump_stop.gap": 0.030, "bump_stop.stiffness": 100000.0, "tire.lift_off": 1},
         expected=("strut_friction", "bump_stop"), baseline={"tire.lift_off": 1}, bumps=HUMPS, sensor=DAQ_A),
    Case("friction_tire_damping", "strut friction 50 N and tire damping 200 N s/m, new car",
         {"friction.force": 50.0, "tire.damping": 200.0}, expected=("strut_friction", "tire_damping"),
         sensor=DAQ_B),
    Case("payload_bump_stop_lift_off", "payload 80 kg, a bump stop (gap 35 mm, 100 kN/m) and tire lift-off "
         "on a class C road at 25 m/s with three humps, two potholes and two launching humps (the stop "
         "touched by the road and the humps, the wheel off the road after the bumps)",
         {"payload.mass": 80.0, "bump_stop.gap": 0.035, "bump_stop.stiffness": 100000.0, "tire.lift_off": 1},
         expected=("bump_stop", "tire_lift_off"), road_class=2, speed=25.0,
         bumps=tuple(sorted(HUMPS + LAUNCHERS)), sensor=DAQ_C, scored=("payload.mass",)),
    Case("top_mount_friction", "elastic damper top mount 400 kN/m and strut friction 50 N, new car",
         {"friction.force": 50.0}, top_mount=4.0e5, expected=("top_mount", "strut_friction"), sensor=DAQ_D),
    Case("friction_bump_stop_spring_off", "strut friction 50 N and a bump stop (gap 30 mm, 100 kN/m) touched "
         "by three humps, new car; the manual's spring law (spring.c1, spring.c2) 1.2 or 0.8 times the "
         "truth's per seed, no --calibrate",
         {"friction.force": 50.0, "bump_stop.gap": 0.030, "bump_stop.stiffness": 100000.0},
         expected=("strut_friction", "bump_stop"), bumps=HUMPS, draw=_draw_spring_off, sensor=DAQ_A,
         effective=("spring.c1",)),
    Case("three_effects", "strut friction 45 N, a bump stop (gap 28 mm, 120 kN/m) touched by three humps "
         "and tire damping 180 N s/m at once, new car",
         {"friction.force": 45.0, "bump_stop.gap": 0.028, "bump_stop.stiffness": 120000.0, "tire.damping": 180.0},
         expected=("strut_friction", "bump_stop", "tire_damping"), bumps=HUMPS, sensor=DAQ_B),
    Case("heavy_compound", "the truck's quarter with leaf-spring friction of 2 to 4 kN and a bump stop "
         "(gap 40 mm, 2000 kN/m, five times the leaf spring's rate) touched by three 4 m humps of 70 to "
         "75 mm, new", {},
         expected=("strut_friction", "bump_stop"), system=HEAVY, bumps=TRUCK_HUMPS, draw=_draw_heavy_compound,
         sensor=DAQ_C),
    Case("rig_compound", "the rig with dry friction in its linear bearings (2 to 5 % of the body's weight) "
         "and a tire spring damped at 8 to 15 % of critical, no flag but --validate-with", {}, expected=("strut_friction", "tire_damping"),
         draw=_draw_rig(_rig_friction_tire_damping), **RIG_NO_FLAG),
    Case("rig_encoder_scale", "the rig (nothing missing) whose position encoders read 0.5 to 1 % off, "
         "each of either sign, the shaker's sensor exact; no flag but --validate-with", {},
         draw=_draw_rig_encoder_scale, **RIG_NO_FLAG),
]
CASE_BY_NAME = {c.name: c for c in CASES}


def main_parameters(case: Case) -> dict:
    """The contract's main parameter of each expected effect, with its true value."""
    truth = {**DEFAULTS, **case.system, **case.truth}
    out = {}
    for effect in case.expected:
        name = MAIN_PARAMETER[effect]
        if name:
            out[name] = _main_value(truth, case, name)
        if effect == "bump_stop":
            out["bump_stop.stiffness"] = truth["bump_stop.stiffness"]
        if effect == "tire_lift_off":
            out["tire.lift_off"] = 1
    return out


def _main_value(truth: dict, case: Case, name: str):
    return case.top_mount if name == "top_mount.stiffness" else truth[name]


def scored_truth(case: Case) -> dict:
    """The true value of each calibration estimate the case scores: a model parameter (the
    payload against the baseline's; a wear factor as the truth's over the baseline's), a
    channel's gain against the road's, a channel's delay against the road's (its pure delay and
    its filter's group delay)."""
    truth = {**DEFAULTS, **case.system, **case.truth}
    base = {**DEFAULTS, **case.system, **NEW, **case.baseline}
    out = {}
    for item in case.scored:
        name, value = item if isinstance(item, tuple) else (item, None)
        if value is not None:
            out[name] = value
        elif name.endswith(".gain") and not name.startswith("actuator"):
            channel = name[:-5]
            out[name] = case.sensor.gain.get(channel, 1.0) / case.sensor.gain.get("road_height", 1.0)
        elif name.endswith(".delay_s"):
            out[name] = case.sensor.relative_delay(name[:-8])
        elif name == "payload.mass":
            out[name] = truth[name] - base[name]
        elif name.startswith("degradation."):
            out[name] = truth[name] / base[name]
        else:
            out[name] = truth[name]
    return out


# ------------------------------------------------------------------------------------ generate

def _episodes(mask, dt):
    """Number of separate True runs in a boolean series and their total duration."""
    mask = np.asarray(mask, bool)
    starts = int(np.sum(mask[1:] & ~mask[:-1]) + (1 if mask.size and mask[0] else 0))
    return starts, float(mask.sum() * dt)


def _nrmse(measured, simulated):
    return float(np.sqrt(np.mean((measured - simulated) ** 2)) / np.sqrt(np.mean(measured**2)))


def _excitation(case: Case, t0, t1, dt, duration, seed, validation=False):
    """The road and the actuator command of one recording (the second recording of a rig gets a
    random multisine where the first has sweeps: another excitation of the same rig)."""
    bumps = tuple((frac * duration, length, height) for frac, length, height in case.bumps)
    if case.excitation == "sweep":
        if validation:
            road = multisine_signal(t0, t1, dt, (0.5, 25.0), 0.0012, seed + 101, start=0.0)
        else:
            road = sweep_signal(t0, t1, dt, 0.0, 0.5, 25.0, 0.002, duration)
    else:
        road = iso8608_road(t0, t1, dt, case.speed, case.road_class, seed + (101 if validation else 0),
                            bumps=() if validation else bumps)
    contact = None
    if case.contact_length > 0:
        if case.excitation != "iso8608":
            raise ValueError("a tire footprint is simulated on an ISO 8608 road only")
        contact = iso8608_road(t0, t1, dt, case.speed, case.road_class, seed + (101 if validation else 0),
                               bumps=() if validation else bumps, contact_length=case.contact_length)
    command = None
    a = case.actuator
    if a:
        if a["kind"] == "sweep" and not validation:
            command = sweep_signal(t0, t1, dt, 0.0, a["band"][0], a["band"][1], a["amplitude"], duration)
        else:
            rms_value = a.get("rms", 0.5 * a.get("amplitude", 1.0))
            band = tuple(sorted(a["band"]))
            command = multisine_signal(t0, t1, dt, band, rms_value, seed + (202 if validation else 2),
                                       start=t0 + FADE_S if case.excitation != "sweep" else 0.0)
    return road, command, contact


def _record(case: Case, model: Model, seed, duration, rate, validation=False):
    """Simulates one recording of `case`: returns (time, recorded, noise_free, clean, filtered,
    inputs, signals) at the recording's samples."""
    factor = int(math.ceil(MIN_INTERNAL_RATE / rate))
    dt = 1.0 / (rate * factor)
    n_pre = int(round(PRE_ROLL_S * rate))        # recording-rate samples before t = 0
    n_rec = int(round(duration * rate))          # t = 0 .. duration - 1/rate
    t_out = (np.arange(-n_pre, n_rec)) / rate    # sampled over the pre-roll too (filters settle)
    t0 = float(t_out[0])
    n_grid = (n_pre + n_rec - 1) * factor + 1
    # the road starts a fixed margin earlier, so a channel read late still has its road, and a
    # case's road does not depend on its sensors' delays
    if max([0.0, *case.sensor.delay.values()]) > MAX_DELAY_S:
        raise ValueError(f"a channel delay beyond {MAX_DELAY_S} s")
    t_start = t0 - math.ceil(MAX_DELAY_S * rate) / rate
    n_grid += int(round((t0 - t_start) / dt))
    road, command, contact = _excitation(case, t_start, t_start + (n_grid - 1) * dt, dt, duration, seed,
                                         validation)
    channels = ("road_height", *case.channels)
    aa = {c: case.sensor.filter_of(c) for c in channels}
    # each channel read at its own delay: integrate to the union of the sampling times
    times = {c: t_out - case.sensor.delay.get(c, 0.0) for c in channels}
    union = np.unique(np.concatenate([times[c] for c in channels]))
    states, filtered_all = simulate(model, road, union, aa=aa, command=command, channels=channels,
                                    contact=contact)
    road_at = _road_function(road)
    tire_road_at = _road_function(contact) if contact is not None else road_at
    command_at = _road_function(command) if command is not None else _zero_function()
    index = {c: np.searchsorted(union, times[c]) for c in channels}
    rec_span = slice(n_pre, None)
    clean, filtered = {}, {}
    for c in channels:
        idx = index[c]
        qv = np.array([tire_road_at(t) for t in times[c]])
        cmd = np.array([command_at(t)[0] for t in times[c]])
        sig = outputs(model, states[idx], qv[:, 0], qv[:, 1], cmd)
        sig["road_height"] = np.array([road_at(t)[0] for t in times[c]])
        clean[c] = sig[c][rec_span]
        filtered[c] = (filtered_all[c][idx] if c in filtered_all else sig[c])[rec_span]
    rec, noise_free = measure(case.sensor, filtered, clean, seed + (303 if validation else 0), channels)
    for name, (method, window, order, source) in case.derived.items():
        if method != "savgol":
            raise ValueError(f"unknown derivation {method!r}")
        for signals_ in (rec, noise_free):
            signals_[name] = sps.savgol_filter(signals_[source], window, order, deriv=2, delta=1.0 / rate)
    # inputs and signals at the recording's own times (no delay), for the diagnostics
    qv = np.array([tire_road_at(t) for t in t_out])
    cmd = np.array([command_at(t)[0] for t in t_out])
    at = np.searchsorted(union, t_out)
    signals = outputs(model, states[at], qv[:, 0], qv[:, 1], cmd)
    signals = {k: v[rec_span] for k, v in signals.items()}
    command_rec = cmd[rec_span] if command is not None else None
    return (t_out[rec_span], rec, noise_free, clean, filtered, command_rec, signals,
            (road, command, union, t_out, contact))


def generate(case: Case | str, out_dir, seed: int = 1, duration: float = 120.0, rate: float = 200.0,
             reference: bool = True) -> dict:
    """Generates one case into out_dir (recording.csv, truth.json, baseline.json, true_signals.npz,
    and validation.csv for a case with a second recording); returns the truth.

    `reference`: also simulate the same car without its effect(s) (wear kept), for the effect-size
    diagnostic in truth.json. A case's own rate and duration (a rig's) override the arguments."""
    case = CASE_BY_NAME[case] if isinstance(case, str) else case
    case = resolve(case, seed)
    duration = case.duration or duration
    rate = case.rate or rate
    if duration <= 0 or rate <= 0:
        raise ValueError("duration and rate must be positive")
    if duration < 20 or rate < 50:  # shorter files are fine for testing the generator itself
        print(f"truth.py: warning: diagnosis.md asks for 20 s or more at 50 Hz or more "
              f"({duration:g} s at {rate:g} Hz)", file=sys.stderr)
    started = time.perf_counter()
    params = {**case.system, **case.truth}
    model = Model(params, top_mount=case.top_mount, outside=case.outside)
    t_rec, rec, noise_free, clean, filtered, command, sig, (road, cmd_signal, union, t_out, contact) = _record(
        case, model, seed, duration, rate)
    channels = ("road_height", *case.channels)
    n_rec = t_rec.size

    # diagnostics: how concealed the effect is, how often it is touched (recording span only)
    val = slice(int(round((1 - VALIDATION_FRACTION) * n_rec)), None)
    body = "body_accel" if "body_accel" in case.channels else case.channels[0]
    # the noise alone: the least any model can show against the recording (sensor gains and
    # delays are calibrated), and the former sensor floor with the gain error left in
    diag = {"noise_nrmse_validation": {c: _nrmse(rec[c][val] - case.sensor.bias.get(c, 0.0),
                                                 noise_free[c][val] - case.sensor.bias.get(c, 0.0))
                                       for c in case.channels},
            "sensor_nrmse_validation": {c: _nrmse(rec[c][val] - case.sensor.bias.get(c, 0.0), filtered[c][val])
                                        for c in case.channels}}
    d = -sig["susp_travel"]
    if model.kb > 0:
        n, seconds = _episodes(d > model.gap, 1.0 / rate)
        diag["bump_stop_contacts"] = {"episodes": n, "seconds": seconds,
                                      "max_compression_beyond_gap_m": float(max(0.0, d.max() - model.gap)),
                                      "in_validation": _episodes((d > model.gap)[val], 1.0 / rate)[0]}
    if model.lift_off:
        airborne = sig["tire_force"] <= 0.0
        n, seconds = _episodes(airborne, 1.0 / rate)
        diag["lift_off"] = {"episodes": n, "seconds": seconds, "in_validation": _episodes(airborne[val], 1.0 / rate)[0]}
    if reference and (case.expected or case.top_mount or case.outside or case.contact_length):
        off = dict(params)
        for effect in case.expected:
            off.update(EFFECT_OFF.get(effect, {}))
        ref_model = Model(off, top_mount=0.0)  # no mount, no outside physics, a point contact
        n_pre = t_out.size - n_rec
        at = np.searchsorted(union, t_out)
        road_at = _road_function(road)
        qv = np.array([road_at(t) for t in t_out])
        if cmd_signal is not None:
            command_at = _road_function(cmd_signal)
            cmd_all = np.array([command_at(t)[0] for t in t_out])
        else:
            cmd_all = np.zeros(t_out.size)
        ref_states = simulate(ref_model, road, union, command=cmd_signal)[at]
        ref = outputs(ref_model, ref_states, qv[:, 0], qv[:, 1], cmd_all)
        diag["effect_nrmse_validation"] = {
            c: _nrmse(sig[c][val], ref[c][n_pre:][val]) for c in ("body_accel", "wheel_accel", "body_pos")
            if c in sig}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_recording(out_dir / "recording.csv", case, t_rec, rec, command, rate)
    # The true motion at the recording's samples, for scoring a model against the truth rather
    # than against the noisy recording: clean, through the DAQ filter, and the whole sensor chain
    # without its noise.
    np.savez_compressed(out_dir / "true_signals.npz", time=t_rec,
                        **{name: clean[name] for name in channels},
                        **{f"{name}_filtered": filtered[name] for name in channels},
                        **{f"{name}_noise_free": noise_free[name] for name in channels})
    files = {"recording": "recording.csv"}
    if case.second_recording:
        t2, rec2, nf2, _, _, command2, _, _ = _record(case, model, seed, duration, rate, validation=True)
        _write_recording(out_dir / "validation.csv", case, t2, rec2, command2, rate)
        np.savez_compressed(out_dir / "true_validation.npz", time=t2,
                            **{f"{name}_noise_free": nf2[name] for name in channels})
        files["validation"] = "validation.csv"
        diag["noise_nrmse_validation_file"] = {
            c: _nrmse(rec2[c] - case.sensor.bias.get(c, 0.0), nf2[c] - case.sensor.bias.get(c, 0.0))
            for c in case.channels}
    baseline = {**PLAUSIBLE, **case.system, **NEW, **case.baseline}
    (out_dir / "baseline.json").write_text(json.dumps(baseline, indent=2) + "\n")
    options = []
    if case.calibrate:
        options += ["--calibrate", ",".join(case.calibrate)]
    if case.second_recording:
        options += ["--validate-with", "validation.csv"]
    truth = {
        "case": case.name,
        "description": case.description,
        "seed": seed, "duration_s": duration, "rate_hz": rate,
        "params": {**DEFAULTS, **params},
        "out_of_library": ({"effect": case.out_of_library, "top_mount.stiffness": case.top_mount,
                            "physics": {k: (list(map(list, v)) if k == "damper.table" else v)
                                        for k, v in case.outside.items()},
                            "contact_length_m": case.contact_length, "acceptable": list(case.acceptable)}
                           if case.out_of_library else None),
        "expected": {"effects": list(case.expected), "main": main_parameters(case),
                     "unexplained": bool(case.out_of_library), "calibration": scored_truth(case),
                     "effective": {n: {**DEFAULTS, **case.system, **case.truth}[n] for n in case.effective}},
        "baseline": baseline,
        "files": files,
        "diagnose_options": options,
        "static": {"s0": model.s0, "D0": model.D0},
        "road": {"excitation": case.excitation, "iso8608_class": "ABCDEFGH"[case.road_class],
                 "speed_mps": case.speed, "band_cycles_per_m": [0.025, 3.0], "pre_roll_s": PRE_ROLL_S,
                 "bumps": [{"time_s": f * duration, "length_m": length, "height_m": h} for f, length, h in case.bumps],
                 "actuator": case.actuator},
        "sensor": asdict(case.sensor),
        "diagnostics": diag,
        "generator": {"integrator": f"scipy DOP853 (scipy.integrate.ode) rtol {RTOL} atol {ATOL} max_step {MAX_STEP}",
                      "anti_alias": "analog Butterworth integrated with the plant (causal)",
                      "seconds": round(time.perf_counter() - started, 2)},
    }
    (out_dir / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    return truth


def _write_recording(path, case, t, rec, command, rate):
    """diagnosis.md's CSV: metadata comments (nothing that names the case or its truth), header,
    SI columns; the actuator command as `actuator_force` when the case has one."""
    columns = ["time", "road_height", *case.channels]
    data = [t, *(rec[c] for c in ("road_height", *case.channels))]
    if command is not None:
        columns.insert(2, "actuator_force")
        data.insert(2, command)
    with open(path, "w", newline="") as f:
        if case.excitation == "iso8608":
            f.write(f"# speed_mps: {case.speed:g}\n")
        f.write(f"# rate_hz: {rate:g}\n")
        f.write(",".join(columns) + "\n")
        np.savetxt(f, np.column_stack(data), delimiter=",", fmt="%.10g")


def case_table_markdown() -> str:
    rows = ["| case | effect | truth | excitation | DAQ |", "|---|---|---|---|---|"]
    for c in CASES:
        outside = f"{c.out_of_library} (outside library)" if c.out_of_library else "none"
        effect = ", ".join(c.expected) or outside
        truth = ", ".join(f"{k}={v:g}" for k, v in c.truth.items()) or ("drawn per seed" if c.draw else "new car")
        if c.top_mount:
            truth += f", top_mount.stiffness={c.top_mount:g}"
        for k, v in c.outside.items():
            truth += f", {k}=" + ("table" if k == "damper.table" else f"{v:g}")
        if c.contact_length:
            truth += f", footprint {c.contact_length:g} m"
        if c.baseline:
            truth += "; baseline " + ", ".join(f"{k}={v:g}" for k, v in c.baseline.items())
        if c.excitation == "sweep":
            road = "swept sines (road, actuator)"
        else:
            road = f"{'ABCD'[c.road_class]} {c.speed:g} m/s" + (f", {len(c.bumps)} bumps" if c.bumps else "")
        s = c.sensor
        daq = ", ".join(f"{ch} {s.noise.get(ch, 0):.0%}" for ch in c.channels)
        rows.append(f"| {c.name} | {effect} | {truth} | {road} | {daq} |")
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
