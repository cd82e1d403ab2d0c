"""Physics through the FMU, against independent references: the static equilibrium solved here,
the analytic transfer function of the linearized quarter car, and the group 2 wear shifts of
seed-findings.md (body mode about -0.12 Hz from about 2.1 Hz, wheel hop 14.3 -> 12.8 Hz)."""

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy import signal as sps
from scipy.optimize import brentq, least_squares

from conftest import DT, GROUP2, OUTPUTS, PLAUSIBLE, make_road, road_signal

P = PLAUSIBLE


def simulate(fmu_path, road, start_values=None, output=OUTPUTS):
    return simulate_fmu(
        str(fmu_path), fmi_type="CoSimulation", start_values=start_values or {}, input=road,
        output=output, output_interval=DT, stop_time=float(road["time"][-1]),
    )


def tire_force(D, k3=1.0, p=P):
    return k3 * (p["tire.c3"] * D + p["tire.c4"] * D**2 + p["tire.c5"] * D**3)


def spring_force(s, k1=1.0, p=P):
    return k1 * (p["spring.c1"] * s + p["spring.c2"] * s**3)


# ---------------------------------------------------------------------------- static equilibrium

@pytest.mark.parametrize(
    "start, height",
    [({}, 0.0), ({}, 0.05), ({"payload.mass": 80.0, "damper.x1": 20.0, **GROUP2}, -0.02)],
    ids=["flat", "raised-road", "payload-x1-worn"],
)
def test_static_equilibrium_holds(fmu_path, start, height):
    t = np.arange(2001) * DT
    res = simulate(fmu_path, road_signal(t, np.full(t.size, height)), start)
    k1 = start.get("degradation.k1", 1.0)
    k2 = start.get("degradation.k2", 1.0)
    k3 = start.get("degradation.k3", 1.0)
    x1 = start.get("damper.x1", P["damper.x1"])
    g = P["gravity"]
    M2 = P["m2"] + start.get("payload.mass", 0.0)
    W = (P["m1"] + M2) * g
    # independent roots: Ft(D0) = (m1 + M2) g, Fs(s0) + k2 x1 x5 = M2 g
    D0 = brentq(lambda D: tire_force(D, k3) - W, 0.0, 1.0, xtol=1e-15)
    Fd0 = k2 * x1 * P["damper.x5"]
    s0 = brentq(lambda s: spring_force(s, k1) + Fd0 - M2 * g, 0.0, 1.0, xtol=1e-15)
    for name in ("body_pos", "wheel_pos"):
        assert np.max(np.abs(res[name] - height)) < 1e-12, name
    for name in ("body_vel", "wheel_vel", "body_accel", "wheel_accel", "susp_travel"):
        assert np.max(np.abs(res[name])) < 1e-11, name
    assert np.allclose(res["tire_compression"], D0, rtol=1e-12, atol=0)
    assert np.allclose(res["tire_force"], W, rtol=1e-12, atol=0)
    assert np.allclose(res["susp_force"], M2 * g, rtol=1e-12, atol=0)
    assert np.allclose(res["spring_force"], spring_force(s0, k1), rtol=1e-10, atol=0)
    assert np.allclose(res["damper_force"], Fd0, rtol=1e-10, atol=1e-9)


# ------------------------------------------------------------------------- transfer functions

PERIOD = 20.48  # s: one period of the multisine, frequency lines every 1/PERIOD = 0.049 Hz


def periodic_road(rms, seed=5):
    """Three periods of a periodic multisine (the first one holds the fade-in and transients)."""
    return make_road(3 * PERIOD, rms=rms, seed=seed, period=PERIOD, fade=1.0)


def frf(res, road, output="body_accel"):
    """H1 = Pyu / Puu over the last two periods, one Welch segment per period (rectangular window:
    exact DFT lines of a periodic signal). Returns frequencies and H on the excited lines."""
    n = int(round(PERIOD / DT))
    u = np.asarray(road["road_height"])[-2 * n:]
    y = np.asarray(res[output])[-2 * n:]
    kw = dict(fs=1 / DT, window="boxcar", nperseg=n, noverlap=0, detrend=False)
    f, puu = sps.welch(u, **kw)
    _, pyu = sps.csd(u, y, **kw)  # conj(U) Y
    band = (f >= 0.5) & (f <= 30.0) & (puu > 1e-12 * puu.max())
    return f[band], pyu[band] / puu[band]


def peak(f, h, lo, hi):
    """Frequency and magnitude of the largest |H| in [lo, hi], refined by a parabola through the
    log magnitudes of the three lines around it."""
    idx = np.flatnonzero((f >= lo) & (f <= hi))
    a = np.abs(h[idx])
    i = int(np.argmax(a))
    if 0 < i < len(idx) - 1:
        y0, y1, y2 = np.log(a[i - 1 : i + 2])
        d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        df = f[idx[1]] - f[idx[0]]
        return f[idx[i]] + d * df, float(np.exp(y1 - 0.25 * (y0 - y2) * d))
    return f[idx[i]], float(a[i])


def linear_frf(f, p=P, k=(1.0, 1.0, 1.0), damper_slope=None):
    """Road to body acceleration of the quarter car linearized about its static equilibrium."""
    k1, k2, k3 = k
    g, m1, M2 = p["gravity"], p["m1"], p["m2"]
    D0 = brentq(lambda D: tire_force(D, k3, p) - (m1 + M2) * g, 0.0, 1.0, xtol=1e-15)
    s0 = brentq(lambda s: spring_force(s, k1, p) - M2 * g, 0.0, 1.0, xtol=1e-15)
    ks = k1 * (p["spring.c1"] + 3 * p["spring.c2"] * s0**2)
    kt = k3 * (p["tire.c3"] + 2 * p["tire.c4"] * D0 + 3 * p["tire.c5"] * D0**2)
    slope = damper_slope if damper_slope is not None else 0.5 * (p["damper.x2"] + p["damper.x3"])
    c = k2 * slope * p["damper.x5"]
    s = 2j * np.pi * np.asarray(f)
    zs = ks + c * s
    a = np.array([[m1 * s**2 + kt + zs, -zs], [-zs, M2 * s**2 + zs]]).transpose(2, 0, 1)
    b = np.zeros((len(s), 2), complex)
    b[:, 0] = kt
    z = np.linalg.solve(a, b[..., None])[..., 0]
    return s**2 * z[:, 1]


@pytest.mark.slow
def test_small_amplitude_symmetric_damper_matches_the_linear_transfer_function(fmu2_path):
    road = periodic_road(rms=0.0005)
    start = {"damper.x2": 2100.0, "damper.x3": 2100.0}
    res = simulate(fmu2_path, road, start, output=["body_accel"])
    f, h = frf(res, road)
    h_lin = linear_frf(f, damper_slope=2100.0)
    # the FMU holds each sample over the step: the measured H carries the hold's half-step delay
    # and one sample of output delay; compare magnitudes
    sel = f <= 25.0
    err = np.abs(np.abs(h[sel]) - np.abs(h_lin[sel])) / np.abs(h_lin[sel])
    print(f"\nsmall amplitude, x2 = x3: max | |H| / |H_lin| - 1 | over 0.5-25 Hz = {err.max():.3e}")
    assert err.max() < 0.02
    fb, _ = peak(f, h, 1.0, 5.0)
    fb_lin, _ = peak(f, h_lin, 1.0, 5.0)
    assert abs(fb - fb_lin) < 0.03


def quarter_car_frf(f, ks, c, kt, m1=P["m1"], M2=P["m2"]):
    """Road to body acceleration of a linear quarter car (spring ks, damper c, tire kt)."""
    s = 2j * np.pi * np.asarray(f)
    zs = ks + c * s
    det = (m1 * s**2 + kt + zs) * (M2 * s**2 + zs) - zs**2
    return s**2 * kt * zs / det


def modes(ks, c, kt, m1=P["m1"], M2=P["m2"]):
    """(natural frequency [Hz], damping ratio) of the body and the wheel mode: |lambda| / 2 pi and
    -Re(lambda) / |lambda| of the eigenvalues, as seed-findings.md defines them."""
    a = np.array([
        [0, 1, 0, 0],
        [-(kt + ks) / m1, -c / m1, ks / m1, c / m1],
        [0, 0, 0, 1],
        [ks / M2, c / M2, -ks / M2, -c / M2],
    ])
    ev = np.linalg.eigvals(a)
    ev = ev[ev.imag > 0]
    ev = ev[np.argsort(np.abs(ev))]
    return [(abs(e) / (2 * np.pi), -e.real / abs(e)) for e in ev]


def fit_quarter_car(f, h, fmax=25.0):
    """Equivalent linear quarter car (ks, c, kt; the masses known) fitted to a measured FRF by
    least squares on log H. The nonlinear damper (asymmetric, so its distortion does not vanish
    at small amplitude) makes the single-realization H1 jagged from line to line; the fit gives
    the modes of its best linear approximation. Returns the parameters and the rms log residual."""
    sel = f <= fmax

    hold = np.exp(-1j * np.pi * f[sel] * DT)  # the held input acts half a step late

    def residual(logp):
        r = np.log(hold * quarter_car_frf(f[sel], *np.exp(logp)) / h[sel])
        return np.concatenate([r.real, r.imag])

    sol = least_squares(residual, np.log([50000.0, 2000.0, 180000.0]))
    return np.exp(sol.x), float(np.sqrt(np.mean(sol.fun**2)))


def linearized(k=(1.0, 1.0, 1.0), p=P):
    """ks, c, kt of model.md linearized about its static equilibrium, mean damper slope."""
    k1, k2, k3 = k
    g, m1, M2 = p["gravity"], p["m1"], p["m2"]
    D0 = brentq(lambda D: tire_force(D, k3, p) - (m1 + M2) * g, 0.0, 1.0, xtol=1e-15)
    s0 = brentq(lambda s: spring_force(s, k1, p) - M2 * g, 0.0, 1.0, xtol=1e-15)
    ks = k1 * (p["spring.c1"] + 3 * p["spring.c2"] * s0**2)
    kt = k3 * (p["tire.c3"] + 2 * p["tire.c4"] * D0 + 3 * p["tire.c5"] * D0**2)
    return ks, k2 * 0.5 * (p["damper.x2"] + p["damper.x3"]) * p["damper.x5"], kt


@pytest.mark.slow
def test_group2_wear_lowers_body_and_wheel_modes(fmu3_path):
    road = periodic_road(rms=0.01)
    new = simulate(fmu3_path, road, {}, output=["body_accel"])
    worn = simulate(fmu3_path, road, GROUP2, output=["body_accel"])
    for res in (new, worn):
        assert np.all(np.isfinite(res["body_accel"]))
    f, h_new = frf(new, road)
    _, h_worn = frf(worn, road)
    p_new, r_new = fit_quarter_car(f, h_new)
    p_worn, r_worn = fit_quarter_car(f, h_worn)
    (fb_new, zb_new), (fw_new, _) = modes(*p_new)
    (fb_worn, zb_worn), (fw_worn, _) = modes(*p_worn)
    fine = np.linspace(0.5, 25.0, 49001)
    hb_new = peak(fine, quarter_car_frf(fine, *p_new), 1.0, 5.0)
    hb_worn = peak(fine, quarter_car_frf(fine, *p_worn), 1.0, 5.0)
    print(
        f"\nfitted modes: body {fb_new:.3f} -> {fb_worn:.3f} Hz ({fb_worn - fb_new:+.3f} Hz), "
        f"damping {zb_new:.3f} -> {zb_worn:.3f}; wheel {fw_new:.2f} -> {fw_worn:.2f} Hz; "
        f"body |H| peak {hb_new[0]:.3f} -> {hb_worn[0]:.3f} Hz, x{hb_worn[1] / hb_new[1]:.3f}; "
        f"rms log residual {r_new:.3f}, {r_worn:.3f}"
    )
    assert r_new < 0.3 and r_worn < 0.3, "the FRF is not that of a quarter car"
    # new car (seed-findings.md): body about 2.04 Hz, wheel hop about 14.3 Hz
    assert 1.9 < fb_new < 2.2
    assert 13.5 < fw_new < 15.0
    # group 2: body about -0.12 Hz with less damping, wheel hop toward 12.8 Hz
    assert -0.2 < fb_worn - fb_new < -0.06
    assert zb_worn < zb_new - 0.02
    assert 12.2 < fw_worn < 13.3
    assert fw_worn - fw_new < -1.0
    # the body peak of |H| moves down and grows (seed-findings.md: about +9 %)
    assert hb_worn[0] < hb_new[0]
    assert 1.03 < hb_worn[1] / hb_new[1] < 1.2
    # and as the linearization of model.md says, mode by mode
    for measured, k in ((p_new, (1.0, 1.0, 1.0)), (p_worn, (0.95, 0.83, 0.70))):
        (fb, _), (fw, _) = modes(*measured)
        (fb_lin, _), (fw_lin, _) = modes(*linearized(k))
        assert abs(fb - fb_lin) < 0.06, (fb, fb_lin)
        assert abs(fw - fw_lin) < 0.4, (fw, fw_lin)
