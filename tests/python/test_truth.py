"""Tests of the benchmark's truth generator (`scripts/truth.py`) itself.

The generator is the diagnosis benchmark's ground truth, written from model.md without the project's
model code; these tests check it on its own terms (static equilibrium, the effects acting where
they should, the anti-alias filter, the road's spectrum, the recording format) and at the one place
where the two independent implementations meet: with the FMU's own inputs (a 1 kHz road held over
1 ms communication steps) the generator and the FMU agree to the FMU's integrator accuracy.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy import signal as sps

from conftest import FMU_PATHS, REPO, make_road

sys.path.insert(0, str(REPO / "scripts"))
import truth  # noqa: E402

ALL_EFFECTS = {"friction.force": 40.0, "bump_stop.gap": 0.005, "bump_stop.stiffness": 1.5e5,
               "tire.lift_off": 1, "tire.damping": 150.0, "payload.mass": 60.0}
WORN = {"degradation.k1": 0.95, "degradation.k2": 0.83, "degradation.k3": 0.70}


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def grid_road(duration=2.0, speed=20.0, class_index=1, seed=2, bumps=(), dt=2.5e-4):
    return truth.iso8608_road(-0.5, duration, dt, speed, class_index, seed, bumps=bumps, fade_s=0.5)


def run(model, road, every=4):
    """Outputs of `model` over `road` at every `every`-th grid point (1 kHz for the default grid)."""
    idx = np.arange(0, road.q.size, every)
    states = truth.simulate(model, road, road.times()[idx])
    return truth.outputs(model, states, road.q[idx], road.qd[idx])


# ------------------------------------------------------------------------------ static equilibrium

@pytest.mark.parametrize("params, top_mount", [
    ({}, 0.0),
    ({"payload.mass": 80.0, "damper.x1": 20.0, **WORN}, 0.0),
    ({"tire.c3": 5000.0, "tire.c4": 5e5, "tire.c5": 5e5}, 0.0),  # paper-table1's tire
    ({"damper.x1": 20.0, **ALL_EFFECTS}, 4e5),
    ({"damper.x1": 20.0, "payload.mass": 30.0}, (6e5, {"mount.node_mass": 4.0, "mount.damping": 200.0})),
    ({}, (0.0, {"damper.table": ((-1.0, -1300.0), (0.0, 15.0), (1.0, 520.0)), "damper.lag": 0.004})),
], ids=["plausible", "payload-x1-worn", "paper-tire", "effects-mount", "mount-node", "damper-table"])
def test_static_equilibrium_has_zero_residual(params, top_mount):
    top_mount, outside = top_mount if isinstance(top_mount, tuple) else (top_mount, None)
    m = truth.Model(params, top_mount=top_mount, outside=outside)
    M2 = m.M2 + m.mn  # the mount node hangs on the body's spring
    W = (m.m1 + M2) * m.g
    # the defining equations of model.md, to machine precision
    assert abs(m.spring(m.s0) + m.Fd0 - M2 * m.g) <= 1e-12 * M2 * m.g
    assert abs(m.tire_poly(m.D0) - W) <= 1e-12 * W
    # D0 is the smallest positive root, with Ft rising there
    D = np.linspace(0.0, m.D0, 2001)[:-1]
    assert np.all(m.tire_poly(D) < W)
    assert m.tire_poly(m.D0 * (1 + 1e-6)) > W
    # the initial state is at rest: no acceleration, for a raised road too
    acc = truth._accelerations(m)
    for q0 in (0.0, 0.03):
        y = m.initial_state(q0)
        rates = acc(*y, q0, 0.0, 0.0)
        assert max(abs(r) for r in rates) < 1e-11, rates


def test_fast_rhs_agrees_with_vectorized_model():
    """The ODE's closure and the vectorized outputs are two writings of the same force balance."""
    rng = np.random.default_rng(4)
    n = 2000
    actuator = {"actuator.gain": -2.5, "actuator.lag": 0.02}
    node = {"mount.node_mass": 4.0, "mount.damping": 200.0}
    table = {"damper.table": ((-1.0, -1300.0), (-0.1, -330.0), (0.0, 0.0), (0.1, 120.0), (1.0, 520.0)),
             "damper.lag": 0.004}
    resonant = {"actuator.natural_hz": 12.0, "actuator.damping_ratio": 0.4}
    for params, km, outside in (({}, 0.0, None), ({**ALL_EFFECTS, **WORN, "damper.x1": 15.0}, 0.0, None),
                                ({**WORN}, 4e5, None), ({**actuator, "payload.mass": -40.0}, 0.0, None),
                                ({"actuator.gain": 3.0}, 0.0, None), ({**WORN, "damper.x1": 15.0}, 6e5, node),
                                ({**ALL_EFFECTS}, 0.0, table), ({"damper.x1": 10.0}, 6e5, {**node, **table}),
                                ({"actuator.gain": -2.0}, 0.0, resonant)):
        m = truth.Model(params, top_mount=km, outside=outside)
        y = np.column_stack([rng.normal(0, 0.02, n), rng.normal(0, 0.3, n), rng.normal(0, 0.02, n),
                             rng.normal(0, 0.3, n), m.u0 + rng.normal(0, 1e-3 if km else 0.0, n),
                             rng.normal(0, 100.0, n), rng.normal(0, 0.02, n), rng.normal(0, 0.3, n),
                             rng.normal(0, 1e3, n), rng.normal(0, 200.0, n)])
        q, qd, cmd = rng.normal(0, 0.02, n), rng.normal(0, 0.5, n), rng.normal(0, 50.0, n)
        acc = truth._accelerations(m)
        fast = np.array([acc(*row, qi, qdi, ci) for row, qi, qdi, ci in zip(y, q, qd, cmd)])
        der = m.evaluate(tuple(y.T), q, qd, cmd, np.tanh, np.sqrt)["der"]
        # the closure's rates (a1, a2, udot, fadot, vndot, fadd, hdot) are these derivatives
        for column, index in enumerate((1, 3, 4, 5, 7, 8, 9)):
            expected = np.broadcast_to(der[index], (n,))
            np.testing.assert_allclose(fast[:, column], expected, rtol=1e-12, atol=1e-9)


def modes(model):
    """Natural frequencies [Hz] and damping ratios of the central-difference Jacobian at the static
    equilibrium (the difference across sdot = 0 averages the damper's two slopes, as the linearization
    of seed-findings.md does)."""
    acc = truth._accelerations(model)
    y0 = model.initial_state(0.0)[:4]

    def f(y):
        a1, a2 = acc(y[0], y[1], y[2], y[3], model.u0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[:2]
        return np.array([y[1], a1, y[3], a2])

    h = 1e-7
    J = np.column_stack([(f(y0 + h * e) - f(y0 - h * e)) / (2 * h) for e in np.eye(4)])
    lam = np.linalg.eigvals(J)
    lam = lam[lam.imag > 0]
    order = np.argsort(np.abs(lam))
    return np.abs(lam[order]) / (2 * np.pi), -lam[order].real / np.abs(lam[order])


def test_linearized_modes_match_seed_findings():
    f, zeta = modes(truth.Model({}))
    assert f == pytest.approx([2.04, 14.3], abs=0.01)
    assert zeta == pytest.approx([0.21, 0.44], abs=0.01)
    f2, zeta2 = modes(truth.Model(WORN))
    assert f2[0] - f[0] == pytest.approx(-0.12, abs=0.02)
    assert f2[1] == pytest.approx(12.8, abs=0.1)
    assert zeta2[0] == pytest.approx(0.16, abs=0.01)
    # payload: the body mode drops about as sqrt(m2 / (m2 + payload))
    f3, _ = modes(truth.Model({"payload.mass": 60.0}))
    assert f3[0] / f[0] == pytest.approx(math.sqrt(250 / 310), rel=0.02)


# ------------------------------------------------------------------------- agreement with the FMU

@pytest.mark.parametrize("params", [{}, WORN, ALL_EFFECTS], ids=["plausible", "worn", "all-effects"])
def test_agrees_with_fmu(params):
    """The FMU (FMI 3 CS, 1 ms communication steps, the 1 kHz road held over each) against the
    generator with the same held road, integrated exactly per step. With the FMU's default RK4
    substep of 1 ms the residual is the FMU's own integration error (the damper's kink at sdot = 0
    costs RK4 its order); with 25 us substeps it falls by three orders of magnitude, so what remains
    is not a difference of the models."""
    # rough enough for the effects case to lift the wheel off and reach the bump stop
    road = make_road(2.0, rms=0.02 if params.get("tire.lift_off") else 0.012, f_hi=30.0, seed=3)
    t, q = np.asarray(road["time"]), np.asarray(road["road_height"])
    mine = truth.simulate_held(truth.Model(params), t, q)
    if params.get("tire.lift_off"):
        assert mine["tire_force"].min() == 0.0, "the road should lift the wheel off"
        assert (-mine["susp_travel"]).max() > params["bump_stop.gap"], "the road should reach the bump stop"
    err = {}
    for step in (1e-3, 2.5e-5):
        res = simulate_fmu(str(FMU_PATHS["fmi3"]), fmi_type="CoSimulation", input=road,
                           start_values={**params, "solver.step": step}, output=["body_accel", "wheel_accel"],
                           output_interval=1e-3, stop_time=float(t[-1]))
        err[step] = {name: float(np.max(np.abs(np.asarray(res[name])[1:] - mine[name])) / rms(mine[name]))
                     for name in ("body_accel", "wheel_accel")}
    print(f"\nFMU vs truth generator, max |error| / rms: {err}")
    assert err[2.5e-5]["body_accel"] < 3e-6 and err[2.5e-5]["wheel_accel"] < 5e-6, err
    assert err[1e-3]["body_accel"] < 1e-2, err
    assert err[1e-3]["body_accel"] > 30 * err[2.5e-5]["body_accel"], err


def test_agrees_with_fmu_with_a_top_mount_and_a_lagging_actuator():
    """The same cross-check with what the plain cases leave out: a compliant top mount (the
    generator's massless mount, the FMU's `top_mount.stiffness`) and an actuator of negative gain
    behind a first-order lag, its command held like the road."""
    road = make_road(2.0, rms=0.012, f_hi=30.0, seed=5)
    t, q = np.asarray(road["time"]), np.asarray(road["road_height"])
    rng = np.random.default_rng(7)
    # a smooth command: white noise through a 15 Hz first-order low-pass, about 300 N rms
    cmd = sps.lfilter([1 - math.exp(-2 * math.pi * 15 * 1e-3)], [1, -math.exp(-2 * math.pi * 15 * 1e-3)],
                      rng.standard_normal(len(t)))
    cmd *= 300.0 / rms(cmd)
    params = {"actuator.gain": -1.8, "actuator.lag": 0.012, "damper.x1": 20.0}
    km = 4.0e5
    mine = truth.simulate_held(truth.Model(params, top_mount=km), t, q, cmd)
    assert rms(mine["actuator_force"]) > 100.0 and np.ptp(mine["mount_rate"]) > 0.0
    inputs = np.zeros(len(t), dtype=[("time", float), ("road_height", float), ("actuator_force", float)])
    inputs["time"], inputs["road_height"], inputs["actuator_force"] = t, q, cmd
    err = {}
    for step in (1e-3, 2.5e-5):
        res = simulate_fmu(str(FMU_PATHS["fmi3"]), fmi_type="CoSimulation", input=inputs,
                           start_values={**params, "top_mount.stiffness": km, "solver.step": step},
                           output=["body_accel", "wheel_accel", "damper_force"], output_interval=1e-3,
                           stop_time=float(t[-1]))
        err[step] = {name: float(np.max(np.abs(np.asarray(res[name])[1:] - mine[name])) / rms(mine[name]))
                     for name in ("body_accel", "wheel_accel", "damper_force")}
    print(f"\nFMU vs truth generator (top mount, actuator), max |error| / rms: {err}")
    assert all(e < 2e-5 for e in err[2.5e-5].values()), err
    assert err[1e-3]["body_accel"] < 1e-2, err
    assert err[1e-3]["body_accel"] > 30 * err[2.5e-5]["body_accel"], err


# ------------------------------------------------------------------------ effects where they should

def first_time(mask, t):
    idx = np.nonzero(mask)[0]
    assert idx.size, "the effect was never engaged: the test road is too gentle"
    return t[idx[0]]


def test_bump_stop_acts_only_beyond_the_gap():
    road = grid_road(bumps=((1.0, 1.2, 0.05),))
    base = run(truth.Model({}), road)
    stop = run(truth.Model({"bump_stop.gap": 0.02, "bump_stop.stiffness": 1.5e5}), road)
    t = road.times()[::4]
    d = -stop["susp_travel"]
    np.testing.assert_allclose(stop["bump_force"], 1.5e5 * np.maximum(0.0, d - 0.02), rtol=1e-12, atol=1e-9)
    t_touch = first_time(-base["susp_travel"] > 0.02, t)
    before = t < t_touch - 2e-3
    assert np.max(np.abs(stop["body_accel"][before] - base["body_accel"][before])) < 1e-7
    assert np.max(np.abs(stop["body_accel"][~before] - base["body_accel"][~before])) > 0.5


def test_lift_off_keeps_the_tire_force_non_negative():
    road = grid_road(class_index=2, speed=25.0, bumps=((1.0, 0.8, 0.05),))
    stuck = run(truth.Model({}), road)
    free = run(truth.Model({"tire.lift_off": 1}), road)
    t = road.times()[::4]
    assert free["tire_force"].min() >= 0.0
    t_lift = first_time(stuck["tire_force"] < 0.0, t)  # the model without lift-off pulls the wheel down
    before = t < t_lift - 2e-3
    assert np.max(np.abs(free["wheel_accel"][before] - stuck["wheel_accel"][before])) < 1e-6
    assert np.max(np.abs(free["wheel_accel"] - stuck["wheel_accel"])) > 5.0


def test_friction_is_a_small_amplitude_effect():
    """Dry friction sticks the strut when the road is smooth and matters little on a rough one."""
    force = {}
    for class_index in (0, 2):
        road = grid_road(class_index=class_index, duration=1.5)
        base = run(truth.Model({}), road)
        fric = run(truth.Model({"friction.force": 60.0}), road)
        # the friction force is Fc tanh(sdot / v_eps): saturated wherever the strut moves
        sdot = fric["wheel_vel"] - fric["body_vel"]
        np.testing.assert_allclose(fric["friction_force"], 60.0 * np.tanh(sdot / 0.005), rtol=1e-12)
        force[class_index] = rms(fric["susp_travel"]) / rms(base["susp_travel"])
    assert force[0] < force[2] - 0.05, force
    assert force[2] > 0.9, force


def test_tire_damping_force_follows_the_tire_deflection_rate():
    road = grid_road(duration=1.5)
    m = truth.Model({"tire.damping": 150.0})
    out = run(m, road)
    q, qd = road.q[::4], road.qd[::4]
    np.testing.assert_allclose(out["tire_force"] - m.tire_poly(m.D0 + q - out["wheel_pos"]),
                               150.0 * (qd - out["wheel_vel"]), rtol=1e-9, atol=1e-9)
    base = run(truth.Model({}), road)
    assert rms(out["wheel_accel"] - base["wheel_accel"]) > 0.02 * rms(base["wheel_accel"])


def test_top_mount_carries_the_damper_force_and_vanishes_when_stiff():
    road = grid_road(duration=1.5)
    base = run(truth.Model({}), road)
    soft_model = truth.Model({}, top_mount=4e5)
    soft = run(soft_model, road)
    # series constraint: the mount force is eq. 5 at the damper's own velocity, its position term
    # at the strut's stroke (the project's definition of the effect)
    sdot = soft["wheel_vel"] - soft["body_vel"]
    d = -soft["susp_travel"]
    np.testing.assert_allclose(soft["damper_force"], soft_model.damper(sdot - soft["mount_rate"], d, np.tanh),
                               rtol=1e-9, atol=1e-6)
    stiff = run(truth.Model({}, top_mount=1e7), road)
    e_soft = rms(soft["wheel_accel"] - base["wheel_accel"])
    e_stiff = rms(stiff["wheel_accel"] - base["wheel_accel"])
    assert e_soft > 0.05 * rms(base["wheel_accel"])
    assert e_stiff < e_soft / 10  # the mount's effect goes as 1 / km (25 times stiffer here)


# ------------------------------------------------------------------- physics outside the library

def test_a_light_mount_node_is_the_massless_mount():
    """A 20 g node on the mount is, below the node's own mode (800 Hz), the massless series
    mount: two independent writings of the mount (a node with two states, a constraint solved for
    the damper's velocity) agree."""
    road = grid_road(duration=1.5)
    massless = run(truth.Model({}, top_mount=4e5), road)
    light = run(truth.Model({}, top_mount=4e5, outside={"mount.node_mass": 0.02}), road)
    heavy = run(truth.Model({}, top_mount=4e5, outside={"mount.node_mass": 4.0, "mount.damping": 200.0}), road)
    scale = rms(massless["wheel_accel"])
    assert rms(light["wheel_accel"] - massless["wheel_accel"]) < 0.02 * scale
    assert rms(heavy["wheel_accel"] - massless["wheel_accel"]) > 0.05 * scale  # the node's mass matters


def test_a_damper_table_sampled_from_eq5_is_eq5_and_its_lag_is_first_order():
    params = {"damper.x6": 0.0}  # no stroke dependence, so that a velocity table can be eq. 5
    eq5 = truth.Model(params)
    v = np.concatenate([-np.geomspace(2.0, 1e-4, 400), [0.0], np.geomspace(1e-4, 2.0, 400)])
    table = tuple(zip(v.tolist(), eq5.damper(v, 0.0, np.tanh).tolist()))
    road = grid_road(duration=1.5)
    base = run(eq5, road)
    tabled = run(truth.Model(params, outside={"damper.table": table}), road)
    assert rms(tabled["body_accel"] - base["body_accel"]) < 1e-3 * rms(base["body_accel"])
    # a lag short against the motion (1 ms; 0.1 ms is as stiff for the explicit integrator as it
    # is short and took 40 s): the force is the curve's a lag earlier, to first order in the lag
    # (h = F(v(t - lag)) + O(lag^2)), much closer to it than to the curve now; 4 ms: it trails
    short_model = truth.Model(params, outside={"damper.table": table, "damper.lag": 1e-3})
    short = run(short_model, road, every=1)
    now = short_model.table_force(short["wheel_vel"] - short["body_vel"])
    shift = int(round(1e-3 / road.dt))
    assert shift * road.dt == pytest.approx(1e-3)
    h, earlier = short["damper_force"][shift:], now[:-shift]
    assert rms(h - now[shift:]) < 0.1 * rms(now)
    assert rms(h - earlier) < 0.2 * rms(h - now[shift:])
    lagged_model = truth.Model(params, outside={"damper.table": table, "damper.lag": 0.004})
    lagged = run(lagged_model, road, every=1)
    curve = lagged_model.table_force(lagged["wheel_vel"] - lagged["body_vel"])
    assert rms(lagged["damper_force"] - curve) > 0.1 * rms(curve)
    # h' = (F(v) - h) / lag, checked by central differences on the 4 kHz output
    h, dt = lagged["damper_force"], road.dt
    rate = ((curve - h) / 0.004)[1:-1]
    assert rms((h[2:] - h[:-2]) / (2 * dt) - rate) < 0.01 * rms(rate)  # (kinks at v = 0 in single samples)


def test_second_order_actuator_has_its_step_response():
    """A command step: fa = K u (1 - exp(-z w t) (cos wd t + z / sqrt(1 - z^2) sin wd t))."""
    fn, z, gain = 10.0, 0.4, -2.0
    m = truth.Model({"actuator.gain": gain}, outside={"actuator.natural_hz": fn, "actuator.damping_ratio": z})
    dt = 2.5e-4
    t = np.arange(0.0, 0.4 + dt / 2, dt)
    road = truth.GridRoad(0.0, dt, np.zeros_like(t), np.zeros_like(t))
    w, w1, w2 = truth._smoothstep(t, 0.05, 1e-3)
    command = truth.GridRoad(0.0, dt, 100.0 * w, 100.0 * w1, 100.0 * w2)
    states = truth.simulate(m, road, t, command=command)
    after = t > 0.06
    tau = t[after] - (0.05 + 0.5e-3)
    wn = 2 * np.pi * fn
    wd = wn * np.sqrt(1 - z * z)
    expected = gain * 100.0 * (1 - np.exp(-z * wn * tau) * (np.cos(wd * tau) + z / np.sqrt(1 - z * z) * np.sin(wd * tau)))
    assert np.max(np.abs(states[after, 5] - expected)) < 0.01 * abs(gain) * 100.0


def test_a_footprint_averages_the_road_over_its_length():
    """The contact road is the point road's moving average over L / v in time."""
    dt, speed, length = 2.5e-4, 10.0, 0.3
    point = truth.iso8608_road(0.0, 8.0, dt, speed, 2, 3, fade_s=0.0)
    contact = truth.iso8608_road(0.0, 8.0, dt, speed, 2, 3, fade_s=0.0, contact_length=length)
    half = int(round(length / speed / dt / 2))
    c = np.cumsum(np.concatenate([[0.0], 0.5 * (point.q[1:] + point.q[:-1]) * dt]))
    inner = np.arange(half, point.q.size - half)
    average = (c[inner + half] - c[inner - half]) / (2 * half * dt)
    assert rms(contact.q[inner] - average) < 0.01 * rms(point.q)
    assert rms(contact.qd) < 0.8 * rms(point.qd)  # the footprint removes the short waves


# ---------------------------------------------------------------------------- sensors and the road

@pytest.mark.parametrize("order, cutoff", [(2, 250.0), (4, 100.0), (3, 500.0)])
def test_anti_alias_filter_is_butterworth(order, cutoff):
    sections = truth.butterworth_sections(order, cutoff)
    w = 2 * np.pi * np.geomspace(1.0, 5000.0, 200)
    s = 1j * w
    H = np.ones_like(s)
    for w2, c in sections:
        H *= w2 / (s + w2) if c is None else w2 / (s * s + c * s + w2)
    _, H_ref = sps.freqs(*sps.butter(order, 2 * np.pi * cutoff, analog=True), worN=w)
    np.testing.assert_allclose(H, H_ref, rtol=1e-9)
    # integrated with the plant: a sinusoidal road comes out with |H| and arg H
    f0, A = 60.0, 0.01
    dt = 2.5e-4
    t = np.arange(-0.2, 0.3 + dt / 2, dt)
    ramp = np.clip((t + 0.2) / 0.1, 0, 1)
    w_fade = ramp**3 * (10 - 15 * ramp + 6 * ramp**2)
    wd = 30 * ramp**2 * (1 - ramp) ** 2 / 0.1 * ((ramp > 0) & (ramp < 1))
    wdd = 60 * ramp * (1 - ramp) * (1 - 2 * ramp) / 0.01 * ((ramp > 0) & (ramp < 1))
    om = 2 * np.pi * f0
    x, xd, xdd = A * np.sin(om * t), A * om * np.cos(om * t), -A * om**2 * np.sin(om * t)
    road = truth.GridRoad(t[0], dt, w_fade * x, w_fade * xd + wd * x, w_fade * xdd + 2 * wd * xd + wdd * x)
    keep = t > 0.1
    _, filt = truth.simulate(truth.Model({}), road, t[keep], aa=(order, cutoff))
    Hs = np.prod([w2 / (1j * om + w2) if c is None else w2 / (-(om**2) + 1j * om * c + w2) for w2, c in sections])
    expected = A * np.abs(Hs) * np.sin(om * t[keep] + np.angle(Hs))
    assert np.max(np.abs(filt["road_height"] - expected)) < 1e-4 * A


def test_road_has_the_iso8608_variance_and_is_deterministic():
    speed, class_index = 20.0, 2
    a = truth.iso8608_road(0.0, 200.0, 1e-3, speed, class_index, seed=7, fade_s=0.0)
    b = truth.iso8608_road(0.0, 200.0, 1e-3, speed, class_index, seed=7, fade_s=0.0)
    c = truth.iso8608_road(0.0, 200.0, 1e-3, speed, class_index, seed=8, fade_s=0.0)
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)
    gd0, n0, (lo, hi) = 16e-6 * 4**class_index, 0.1, (0.025, 3.0)
    variance = gd0 * n0**2 * (1 / lo - 1 / hi)  # integral of Gd(n0) (n / n0)^-2 over the band
    assert np.var(a.q[:-1]) == pytest.approx(variance, rel=0.02)
    # velocity and acceleration are the height's derivatives (central differences on a fine grid)
    h = 1e-5
    r = truth.iso8608_road(0.0, 2.0, h, speed, class_index, seed=7, bumps=((1.0, 0.8, 0.05),))
    assert np.max(np.abs((r.q[2:] - r.q[:-2]) / (2 * h) - r.qd[1:-1])) < 1e-4 * rms(r.qd)
    assert np.max(np.abs((r.qd[2:] - r.qd[:-2]) / (2 * h) - r.qdd[1:-1])) < 1e-3 * rms(r.qdd)


def test_recording_format_and_files(tmp_path):
    duration, rate = 6.0, 100.0  # shorter than diagnosis.md's 20 s: the format is the point here
    tr = truth.generate("friction", tmp_path, seed=3, duration=duration, rate=rate, reference=False)
    lines = (tmp_path / "recording.csv").read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    assert all(":" in line for line in comments)
    meta = dict((k.strip(), v.strip()) for k, v in (line[1:].split(":", 1) for line in comments))
    assert float(meta["speed_mps"]) == 20.0
    # nothing in the recording names the case or its truth
    text = "\n".join(comments).lower()
    for word in ("case", "friction", "40", "degradation", "payload", "bump_stop", "tire.damping", "truth"):
        assert word not in text
    rows = list(csv.reader(lines[len(comments):]))
    assert rows[0] == ["time", "road_height", "body_accel", "wheel_accel", "susp_travel"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (int(duration * rate), 5)
    assert np.all(np.isfinite(data))
    dt = np.diff(data[:, 0])
    assert data[0, 0] == 0.0 and np.all(np.abs(dt - 1 / rate) < 1e-6 / rate)
    # the sensor chain is there: bias on the accelerations, noise everywhere
    sensor = truth.CASE_BY_NAME["friction"].sensor
    assert np.mean(data[:, 2]) == pytest.approx(sensor.bias["body_accel"], abs=0.05)
    assert np.mean(data[:, 3]) == pytest.approx(sensor.bias["wheel_accel"], abs=0.1)
    # truth and baseline beside it; the baseline is a valid parameter file of the FMU
    assert tr["expected"] == {"effects": ["strut_friction"], "main": {"friction.force": 40.0}, "unexplained": False,
                              "calibration": {}, "effective": {}}
    assert json.loads((tmp_path / "truth.json").read_text())["params"]["friction.force"] == 40.0
    baseline = json.loads((tmp_path / "baseline.json").read_text())
    with zipfile.ZipFile(FMU_PATHS["fmi3"]) as z:
        md = z.read("modelDescription.xml").decode()
    assert all(f'name="{name}"' in md for name in baseline)
    assert baseline["degradation.k2"] == 1.0 and "friction.force" not in baseline


def test_cases_are_well_formed():
    names = [c.name for c in truth.CASES]
    assert len(names) == len(set(names))
    assert sum(1 for c in truth.CASES if not c.expected and not c.out_of_library) >= 2  # controls
    assert sum(1 for c in truth.CASES if c.out_of_library) >= 1
    # every library effect is concealed somewhere (the payload is calibration now)
    assert {e for c in truth.CASES for e in c.expected} == set(truth.LIBRARY) - {"payload_mass"}
    mixed = [c for c in truth.CASES if c.expected and any(k.startswith("degradation") for k in c.truth)]
    assert len(mixed) >= 2
    for c in truth.CASES:
        for seed in (1, 2):
            r = truth.resolve(c, seed)
            truth.Model({**r.system, **r.truth}, top_mount=r.top_mount, outside=r.outside)  # valid
            assert set(r.baseline) <= set(truth.DEFAULTS)
            for channel in ("road_height", *r.channels):
                aa = r.sensor.filter_of(channel)
                # a DAQ's anti-alias filter, or a sensor's own low-pass (filtered_accel's 20 Hz)
                low_pass = c.name == "filtered_accel" and channel == "body_accel"
                assert aa is None or ((low_pass or 100.0 <= aa[1] <= 500.0) and aa[0] in (2, 4))
            assert set(r.derived) <= set(r.channels)
            assert all(source in r.channels for _, _, _, source in r.derived.values())
            assert set(truth.scored_truth(r)) == {s[0] if isinstance(s, tuple) else s for s in r.scored}
    # drawn cases are other cars for other seeds, within their ranges
    a, b = (truth.resolve(truth.CASE_BY_NAME["active"], s) for s in (1, 2))
    assert a.truth != b.truth
    for seed in range(1, 8):
        t = truth.resolve(truth.CASE_BY_NAME["active"], seed).truth
        assert 0.3 <= abs(t["actuator.gain"]) <= 5.0 and 0.005 <= t["actuator.lag"] <= 0.04
        rig = truth.resolve(truth.CASE_BY_NAME["rig"], seed)
        assert 1.0 <= rig.truth["m1"] <= 3.0 and 1.0 <= rig.truth["m2"] <= 3.0
        for name in ("m1", "spring.c1", "tire.c3", "damper.x2"):
            assert 1 / 3 - 1e-9 <= rig.baseline[name] / rig.truth[name] <= 3 + 1e-9
        payload = truth.resolve(truth.CASE_BY_NAME["light_body"], seed).truth["payload.mass"]
        assert -60.0 <= payload <= -20.0


def test_actuator_lag_follows_its_first_order_law():
    """A step of the command: the applied force is gain * u * (1 - exp(-t / lag)) (model.md)."""
    m = truth.Model({"actuator.gain": -2.5, "actuator.lag": 0.02})
    dt = 2.5e-4
    t = np.arange(0.0, 0.3 + dt / 2, dt)
    road = truth.GridRoad(0.0, dt, np.zeros_like(t), np.zeros_like(t))
    w, w1, w2 = truth._smoothstep(t, 0.05, 1e-3)  # the command switched on quickly at 50 ms
    command = truth.GridRoad(0.0, dt, 100.0 * w, 100.0 * w1, 100.0 * w2)
    states = truth.simulate(m, road, t, command=command)
    after = t > 0.06
    tau = t[after] - (0.05 + 0.5e-3)  # the switch's centre
    expected = -250.0 * (1.0 - np.exp(-tau / 0.02))
    # (a 1 ms switch is a step at its centre to (1 ms / lag)^2 / 12 of the force, 0.05 N)
    assert np.max(np.abs(states[after, 5] - expected)) < 0.5
    # without lag the force is gain * command at once
    m0 = truth.Model({"actuator.gain": -2.5})
    out = truth.outputs(m0, truth.simulate(m0, road, t, command=command), np.zeros_like(t), np.zeros_like(t),
                        100.0 * w)
    np.testing.assert_allclose(out["actuator_force"], -250.0 * w, rtol=1e-12, atol=1e-12)


def test_a_channel_delay_reads_the_channel_late(tmp_path):
    """The noise-free body channel with a 4 ms delay is the undelayed one 4 ms later, and the
    road's anti-alias filter makes the delay a delay estimate sees relative to the road."""
    base = truth.CASE_BY_NAME["sensor_delays"]
    sensor = truth.replace(truth.DAQ_C, delay={"body_accel": 0.004})
    runs = {}
    for name, s in (("late", sensor), ("on_time", truth.replace(truth.DAQ_C, delay={}))):
        case = truth.replace(base, draw=None, sensor=s, name=name)
        truth.generate(case, tmp_path / name, seed=2, duration=4.0, rate=1000.0, reference=False)
        runs[name] = np.load(tmp_path / name / "true_signals.npz")
    t = runs["late"]["time"]
    late = runs["late"]["body_accel_noise_free"]
    on_time = np.interp(t - 0.004, t, runs["on_time"]["body_accel_noise_free"])
    keep = t > 0.05
    assert np.max(np.abs(late[keep] - on_time[keep])) < 2e-3 * rms(late)
    case = truth.replace(base, draw=None, sensor=sensor, scored=("body_accel.delay_s", "wheel_accel.delay_s"))
    assert truth.scored_truth(case)["body_accel.delay_s"] == pytest.approx(0.004)
    assert truth.scored_truth(case)["wheel_accel.delay_s"] == pytest.approx(0.0)
    # a channel filtered when the road is not: the filter's group delay (4th order, 500 Hz)
    mixed = truth.replace(sensor, aa={"road_height": None})
    w = 2 * np.pi * 500.0
    group = sum(c / w2 for w2, c in truth.butterworth_sections(4, 500.0))
    assert mixed.relative_delay("wheel_accel") == pytest.approx(group)
    assert group == pytest.approx(2.613 / w, rel=1e-3)  # sum of 2 zeta / w for Butterworth 4


def test_a_rig_records_encoders_and_its_actuator_command(tmp_path):
    tr = truth.generate("rig", tmp_path, seed=1, reference=False)
    header = [line for line in (tmp_path / "recording.csv").read_text().splitlines() if not line.startswith("#")][0]
    assert header == "time,road_height,actuator_force,body_pos,wheel_pos"
    assert (tmp_path / "validation.csv").exists()
    assert tr["rate_hz"] == 500.0 and tr["duration_s"] == 30.0
    assert tr["diagnose_options"] == ["--calibrate", "m1,spring.c1,tire.c3,damper.x2,damper.x3",
                                      "--validate-with", "validation.csv"]
    rec = np.genfromtxt(tmp_path / "recording.csv", delimiter=",", names=True, skip_header=1)
    val = np.genfromtxt(tmp_path / "validation.csv", delimiter=",", names=True, skip_header=1)
    assert not np.allclose(rec["road_height"], val["road_height"])  # another excitation
    # the manual's values are the engineer's, not the truth
    assert tr["baseline"]["m2"] == tr["params"]["m2"] and tr["baseline"]["m1"] != tr["params"]["m1"]
