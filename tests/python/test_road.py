"""`qcar road` against ISO 8608 and scipy: the PSD of a long generated road follows the class's
formula within the Welch estimator's own random error, the rms follows the analytic integral,
events and the fade-in are where they are asked to be, and bad arguments are refused."""

import subprocess

import numpy as np
import pytest
from scipy import signal

from conftest import QCAR_BIN

N0 = 0.1  # ISO 8608 reference spatial frequency [cycles/m]
GD0 = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}  # geometric-mean Gd(n0) [m^3]


def road(tmp_path, *args):
    out = tmp_path / "road.csv"
    subprocess.run([str(QCAR_BIN), "road", *args, "--out", str(out)], check=True, capture_output=True)
    with open(out) as f:
        lines = [line for line in f if not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    return {n: data[:, i] for i, n in enumerate(names)}


def iso_psd(road_class, speed, f):
    """Temporal one-sided PSD of ISO 8608 with waviness 2: Gd(n0) (n/n0)^-2 / v, n = f/v."""
    return GD0[road_class] * (f / speed / N0) ** -2.0 / speed


@pytest.mark.parametrize("road_class,speed", [("A", 30.0), ("C", 20.0)])
def test_psd_of_a_long_road_follows_iso_8608(tmp_path, road_class, speed):
    r = road(tmp_path, "--class", road_class, "--speed", str(speed), "--duration", "655.36", "--rate", "100",
             "--seed", "7", "--fade", "0")
    nperseg = 1024
    f, pxx = signal.welch(r["road_height"], fs=100.0, window="hann", nperseg=nperseg, noverlap=nperseg // 2)
    nd = 2 * len(r["road_height"]) // nperseg - 1
    band = (f >= 0.5) & (f <= 40.0)
    ratio = pxx[band] / iso_psd(road_class, speed, f[band])
    # Each bin scatters with the estimator's random error ~1/sqrt(nd) (Hann, 50 % overlap: a
    # little more); the mean over many bins must sit on the line, every bin within 5 sigma.
    sigma = 1.0 / np.sqrt(nd)
    assert abs(np.mean(ratio) - 1.0) < 3.0 * sigma / np.sqrt(band.sum()) + 0.01, np.mean(ratio)
    assert np.all(np.abs(ratio - 1.0) < 5.0 * 1.2 * sigma), (ratio.min(), ratio.max(), sigma)


@pytest.mark.parametrize("road_class", list("ABCDEFGH"))
def test_rms_matches_the_analytic_integral(tmp_path, road_class):
    speed, f_min, f_max = 30.0, 0.1, 50.0
    r = road(tmp_path, "--class", road_class, "--duration", "40.96", "--rate", "200", "--fade", "0")
    # Integral of Gd(n0) n0^2 n^-2 dn over n in [f_min/v, f_max/v].
    analytic = np.sqrt(GD0[road_class] * N0**2 * (speed / f_min - speed / f_max))
    assert np.std(r["road_height"]) == pytest.approx(analytic, rel=1e-6)


def test_velocity_fade_and_events(tmp_path):
    r = road(tmp_path, "--duration", "10.24", "--rate", "10000", "--fade", "1", "--bump", "0.03,0.6,150",
             "--pothole", "0.02,0.9,240")
    t, q, qd = r["time"], r["road_height"], r["road_velocity"]
    assert q[0] == 0.0 and qd[0] == 0.0
    # road_velocity is the derivative of road_height (central differences at 10 kHz).
    numeric = np.gradient(q, t)
    assert np.max(np.abs(numeric[5:-5] - qd[5:-5])) < 0.02 * np.max(np.abs(qd))
    # Against the same road without events: the difference is the events alone, a 30 mm bump
    # centred at (150 + 0.3) m / 30 m/s and a 20 mm pothole centred at (240 + 0.45) m / 30 m/s.
    plain = road(tmp_path, "--duration", "10.24", "--rate", "10000", "--fade", "1")["road_height"]
    events = q - plain
    assert np.max(events) == pytest.approx(0.03, rel=1e-6)
    assert t[np.argmax(events)] == pytest.approx(150.3 / 30.0, abs=1e-4)
    assert np.min(events) == pytest.approx(-0.02, rel=1e-6)
    assert t[np.argmin(events)] == pytest.approx(240.45 / 30.0, abs=1e-4)
    outside = (t < 5.0 - 1e-3) | ((t > 5.02 + 1e-3) & (t < 8.0 - 1e-3)) | (t > 8.03 + 1e-3)
    assert np.all(events[outside] == 0.0)


def test_is_deterministic_per_seed(tmp_path):
    a = road(tmp_path, "--seed", "3")["road_height"]
    b = road(tmp_path, "--seed", "3")["road_height"]
    c = road(tmp_path, "--seed", "4")["road_height"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("args", [["--class", "Z"], ["--speed", "0"], ["--f-min", "60", "--f-max", "70"],
                                  ["--bump", "0.1,abc,3"]])
def test_bad_arguments_are_refused_without_output(tmp_path, args):
    out = tmp_path / "road.csv"
    done = subprocess.run([str(QCAR_BIN), "road", *args, "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 2, done
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not out.exists()
