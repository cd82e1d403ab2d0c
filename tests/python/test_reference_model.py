"""The FMU against an independent implementation of ../shared/spec/model.md written here in Python
(forces, static equilibrium with scipy, the RK4 substep rule of "Numerics"). The native simulator
shares the Rust core with the FMU; this reference shares nothing but the specification."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.optimize import brentq

from conftest import DT, OUTPUTS, PLAUSIBLE, make_road, rms, road_signal

# The generic correction's knee velocity [m/s], as the modelDescription's descriptions of
# correction.susp_kc and .susp_kr state it.
KNEE_VELOCITY = 0.1

DEFAULTS = {
    **PLAUSIBLE,
    "damper.tanh_mode": 0,
    "degradation.k1": 1.0,
    "degradation.k2": 1.0,
    "degradation.k3": 1.0,
    "solver.step": 0.001,
    "friction.force": 0.0,
    "friction.v_eps": 0.005,
    "bump_stop.gap": 0.05,
    "bump_stop.stiffness": 0.0,
    "tire.lift_off": 0,
    "tire.damping": 0.0,
    "payload.mass": 0.0,
    "actuator.gain": 1.0,
    "actuator.lag": 0.0,
    "top_mount.stiffness": 0.0,
    "top_mount.damping": 0.0,
    **{f"correction.{k}": 0.0 for k in ("susp_d2", "susp_d3", "susp_v2", "susp_v3", "susp_dv", "susp_vc", "susp_kc", "susp_kr",
                                             "tire_d2", "tire_d3")},
}
PAPER = {
    "tire.c3": 5000.0, "tire.c4": 500000.0, "tire.c5": 500000.0,
    "damper.x1": 20.25, "damper.x2": 0.008, "damper.x3": 0.02, "damper.x4": -9.51,
    "damper.x5": -2.091, "damper.x6": 0.0015, "damper.tanh_mode": 1,
}


class Reference:
    """model.md, line by line."""

    def __init__(self, **overrides):
        p = {**DEFAULTS, **overrides}
        self.p = p
        self.M2 = p["m2"] + p["payload.mass"]
        g = p["gravity"]
        # s0: Fs(s0) + k2 x1 x5 = M2 g (spring force is monotone in s for c1, c2 >= 0)
        target = self.M2 * g - p["degradation.k2"] * p["damper.x1"] * p["damper.x5"]
        self.s0 = brentq(lambda s: self.spring(s) - target, -1.0, 1.0, xtol=1e-18, rtol=1e-15)
        # D0: the smallest positive root of Ft(D) = (m1 + M2) g at which Ft increases
        W = (p["m1"] + self.M2) * g
        grid = np.linspace(0.0, 1.0, 100001)
        f = self.tire_poly(grid) - W
        i = int(np.flatnonzero((f[:-1] < 0) & (f[1:] >= 0))[0])
        self.D0 = brentq(lambda D: self.tire_poly(D) - W, grid[i], grid[i + 1], xtol=1e-18, rtol=1e-15)

    def spring(self, s):
        p = self.p
        return p["degradation.k1"] * (p["spring.c1"] * s + p["spring.c2"] * s**3)

    def tire_poly(self, D):
        p = self.p
        return p["degradation.k3"] * (p["tire.c3"] * D + p["tire.c4"] * D**2 + p["tire.c5"] * D**3)

    def applied(self, x, u):
        """The actuator's applied force: its lag state, or gain * command without lag."""
        p = self.p
        return x[4] if p["actuator.lag"] > 0 else p["actuator.gain"] * u[2]

    def damper(self, v, d):
        """Eq. 5 at damper velocity v and stroke d."""
        p = self.p
        xv = p["damper.x2"] if v >= 0 else p["damper.x3"]
        arg = d / (3 * p["damper.sigma_dz"])
        shape = math.tanh(arg) if p["damper.tanh_mode"] == 0 else arg - arg**3 / 3
        return p["degradation.k2"] * (p["damper.x1"] + xv * v + p["damper.x4"] * v * abs(v)) * (
            p["damper.x5"] + p["damper.x6"] * shape
        )

    def mount_rate(self, x):
        """The top mount's compression rate u' from its series constraint
        km u + cm u' = Fd(sdot - u', d), solved here by bracketing (the damper's force rises
        with its velocity)."""
        p = self.p
        z1, v1, z2, v2, _, um = x
        km, cm = p["top_mount.stiffness"], p["top_mount.damping"]
        sdot, d = v1 - v2, z1 - z2

        def g(rate):
            return km * um + cm * rate - self.damper(sdot - rate, d)

        lo, hi = -1.0, 1.0
        while g(lo) > 0:
            lo *= 2
        while g(hi) < 0:
            hi *= 2
        return brentq(g, lo, hi, xtol=1e-15, rtol=1e-15)

    def forces(self, x, u):
        p = self.p
        z1, v1, z2, v2, _, um = x
        q, qdot, _ = u
        fa = self.applied(x, u)
        d = z1 - z2
        s = self.s0 + d
        sdot = v1 - v2
        fs = self.spring(s)
        if p["top_mount.stiffness"] > 0:
            rate = self.mount_rate(x)
            fd = p["top_mount.stiffness"] * um + p["top_mount.damping"] * rate
        else:
            fd = self.damper(sdot, d)
        ff = p["friction.force"] * math.tanh(sdot / p["friction.v_eps"])
        fb = p["bump_stop.stiffness"] * max(0.0, d - p["bump_stop.gap"])
        c = {k[11:]: v for k, v in p.items() if k.startswith("correction.")}
        fc = (c["susp_d2"] * d**2 + c["susp_d3"] * d**3 + c["susp_v2"] * sdot * abs(sdot) + c["susp_v3"] * sdot**3
              + c["susp_dv"] * d * sdot + c["susp_vc"] * max(sdot, 0.0)
              + c["susp_kc"] * math.tanh(max(sdot, 0.0) / KNEE_VELOCITY)
              + c["susp_kr"] * math.tanh(min(sdot, 0.0) / KNEE_VELOCITY))
        fsusp = fs + fd + ff + fb + fa + fc
        D = self.D0 + q - z1
        ft = (self.tire_poly(D) + p["tire.damping"] * (qdot - v1) + c["tire_d2"] * (q - z1) ** 2
              + c["tire_d3"] * (q - z1) ** 3)
        if p["tire.lift_off"]:
            ft = max(ft, 0.0)
        g = p["gravity"]
        a2 = (fsusp - self.M2 * g) / self.M2
        a1 = (ft - fsusp - p["m1"] * g) / p["m1"]
        return dict(a1=a1, a2=a2, fs=fs, fd=fd, ft=ft, fsusp=fsusp, D=D)

    def deriv(self, x, u):
        f = self.forces(x, u)
        lag = self.p["actuator.lag"]
        # lag * Fa' = gain * u - Fa; the state is unused (derivative 0) without lag
        dfa = (self.p["actuator.gain"] * u[2] - x[4]) / lag if lag > 0 else 0.0
        du = self.mount_rate(x) if self.p["top_mount.stiffness"] > 0 else 0.0
        return np.array([x[1], f["a1"], x[3], f["a2"], dfa, du])

    def outputs(self, x, u):
        f = self.forces(x, u)
        z1, v1, z2, v2, _, _ = x
        return [f["a2"], f["a1"], z2, z1, v2, v1, z2 - z1, f["D"], f["fs"], f["fd"], f["ft"], f["fsusp"]]

    def simulate(self, t, u):
        """One communication step per sample interval, input u[k] held over [t_k, t_k+1]."""
        km = self.p["top_mount.stiffness"]
        u0 = self.p["degradation.k2"] * self.p["damper.x1"] * self.p["damper.x5"] / km if km > 0 else 0.0
        x = np.array([u[0][0], 0.0, u[0][0], 0.0, self.p["actuator.gain"] * u[0][2], u0])
        rows = [self.outputs(x, u[0])]
        hmax = self.p["solver.step"]
        for k in range(len(t) - 1):
            h = t[k + 1] - t[k]
            n = max(1, math.ceil(h / hmax - 1e-6))
            for i in range(n):
                dt = (t[k] + h * (i + 1) / n if i + 1 < n else t[k + 1]) - (t[k] + h * i / n)
                k1 = self.deriv(x, u[k])
                k2 = self.deriv(x + 0.5 * dt * k1, u[k])
                k3 = self.deriv(x + 0.5 * dt * k2, u[k])
                k4 = self.deriv(x + dt * k3, u[k])
                x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            rows.append(self.outputs(x, u[k]))
        return np.array(rows)


CASES = {
    "plausible": ({}, dict(rms=0.01)),
    "paper-table1": (PAPER, dict(rms=0.002)),
    "effects": (
        {
            "degradation.k1": 0.95, "degradation.k2": 0.83, "degradation.k3": 0.7,
            "friction.force": 60.0, "bump_stop.gap": 0.006, "bump_stop.stiffness": 3e5,
            "tire.damping": 200.0, "tire.lift_off": 1, "payload.mass": 60.0, "damper.x1": 8.0,
        },
        dict(rms=0.025),
    ),
    # a lighter body (signed payload) driven by an actuator of negative gain behind a lag
    "actuator": (
        {"payload.mass": -60.0, "actuator.gain": -2.5, "actuator.lag": 0.03, "degradation.k2": 0.9},
        dict(rms=0.01),
    ),
    # a compliant top mount (the damper's force through it) and the generic correction
    "mount-correction": (
        {"top_mount.stiffness": 3e5, "top_mount.damping": 250.0, "damper.x1": 12.0,
         "correction.susp_d2": 2e5, "correction.susp_d3": -3e6, "correction.susp_v2": 400.0,
         "correction.susp_v3": -90.0, "correction.susp_dv": 1500.0, "correction.tire_d2": 4e5,
         "correction.susp_vc": 700.0, "correction.susp_kc": -60.0, "correction.susp_kr": 45.0,
         "correction.tire_d3": -2e7},
        dict(rms=0.01),
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fmu_matches_an_independent_python_model(fmu_path, version, case):
    params, road_kw = CASES[case]
    # 2 ms communication steps: two RK4 substeps of 1 ms per step
    road = make_road(4.0, seed=21, dt=2 * DT, **road_kw)
    t, q = road["time"], road["road_height"]
    qdot = np.gradient(q, t)
    fa = 100.0 * np.sin(2 * np.pi * 0.7 * t)
    signal = road_signal(t, q, road_velocity=qdot, actuator_force=fa)
    res = simulate_fmu(
        str(fmu_path), fmi_type="CoSimulation", start_values=params, input=signal, output=OUTPUTS,
        output_interval=2 * DT, stop_time=float(t[-1]),
    )
    ref = Reference(**params).simulate(t, list(zip(q, qdot, fa)))
    assert len(res) == len(ref)
    worst = 0.0
    for j, name in enumerate(OUTPUTS):
        scale = rms(ref[:, j])
        err = float(np.max(np.abs(res[name] - ref[:, j]))) / scale
        worst = max(worst, err)
        assert err < 1e-8, f"{name}: max |FMU - reference| / rms = {err:.3e}"
    print(f"\n{version} {case}: worst max|FMU - Python reference| / rms = {worst:.2e}")
