"""`qcar spectra` against scipy.signal itself: every array of spectra.json (frequency, PSDs, cross
spectrum, coherence, H1 magnitude and phase, H2) equals scipy's welch / csd / coherence with the
same settings to 1e-9 relative, on white noise, a filtered noise pair and a multisine, for segment
lengths 64, 256, 1000 and 255 (odd) and several overlaps; the cross-correlation equals numpy's
`np.correlate` biased estimate; the Bendat and Piersol errors follow their formulas; bad inputs exit
with status 2, a one-line message naming the file, line and column, and write nothing.

Tolerance: each value must agree to 1e-9 relative (the real and imaginary parts of the cross
spectrum relative to its modulus in that bin); values that are themselves at the round-off level of
their array (below 1e-12 of its largest magnitude, e.g. the Hann leakage floor between the lines of
a multisine, whose relative value is meaningless) must agree to 1e-9 of the largest magnitude
instead. The phase is compared in degrees to 1e-9 relative or 1e-9 degrees absolute. The random
errors are checked as formulas of the reported coherence (1 - gamma2 near gamma2 = 1 magnifies the
round-off of any two correct coherence estimates) and, where 1 - gamma2 > 1e-3, as the same
formulas of scipy's coherence to 1e-5. The resonance peak, its damping ratio and its bias error are
checked against the filter that made the signal (scipy.signal.freqz) and the Hann window's noise
bandwidth computed here, not against the tool's own bandwidth.
"""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from scipy import signal

RTOL = 1e-9
FLOOR = 1e-12  # relative to the largest magnitude of an array: below it only an absolute check

SETTINGS = [(64, 0.5), (256, 0.5), (1000, 0.25), (255, 0.5), (255, 0.3)]
WORST = {}  # array name -> worst relative difference seen (printed by the last test)


# ------------------------------------------------------------------------------------ signals

def white_pair(rng):
    """Two independent white noises at 100 Hz (low coherence: its bias level ~1/nd)."""
    n, fs = 20_000, 100.0
    return fs, rng.standard_normal(n) + 0.3, 2.0 * rng.standard_normal(n) - 1.0


def filtered_pair(rng):
    """White noise through a resonant 2nd-order filter, delayed 3 samples, plus measurement
    noise at 200 Hz: a lagging output with a resonance at 20 Hz."""
    n, fs = 24_000, 200.0
    r, theta = 0.95, 2 * np.pi * 20.0 / fs
    a = [1.0, -2 * r * np.cos(theta), r * r]
    b = [0.3, 0.2, -0.1]
    x = rng.standard_normal(n)
    y = signal.lfilter(b, a, x)
    y = np.concatenate([np.zeros(3), y[:-3]]) + 0.05 * rng.standard_normal(n)
    return fs, x, y


def multisine_pair(rng):
    """A random-phase multisine (lines off the bin grid) at 1 kHz and a scaled, delayed, filtered
    copy with a little noise."""
    n, fs = 30_000, 1000.0
    t = np.arange(n) / fs
    freqs = rng.uniform(1.0, 400.0, 25)
    phases = rng.uniform(0, 2 * np.pi, 25)
    amps = rng.uniform(0.2, 1.0, 25)
    x = sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in zip(amps, freqs, phases))
    x = x + 1e-3 * rng.standard_normal(n)
    y = signal.lfilter([0.2, 0.3], [1.0, -0.5], x)
    y = np.concatenate([np.zeros(5), y[:-5]]) + 1e-3 * rng.standard_normal(n)
    return fs, x, y


SIGNALS = {"white": white_pair, "filtered": filtered_pair, "multisine": multisine_pair}


# ------------------------------------------------------------------------------------ helpers

def write_csv(path, t, columns, comments=("source: test_spectra.py",)):
    """`time` plus the named columns, every number exactly (repr round-trips)."""
    names = ["time", *columns]
    data = [t, *columns.values()]
    with open(path, "w") as f:
        for c in comments:
            f.write(f"# {c}\n")
        f.write(",".join(names) + "\n")
        for row in zip(*data):
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def run_spectra(qcar_bin, csv_path, out_dir, *args, input="x", output="y"):
    cmd = [str(qcar_bin), "spectra", str(csv_path), "--input", input, "--output", output,
           "--out", str(out_dir), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def as_array(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def compare(name, got, ref, phase=False, modulus=None):
    """Asserts `got` (list with None for undefined) matches `ref` bin by bin; records the worst
    relative difference. `modulus`: per-bin magnitudes to measure relative differences against
    (for the real and imaginary parts of a complex spectrum, its modulus)."""
    got = as_array(got)
    ref = np.asarray(ref, dtype=float)
    assert got.shape == ref.shape, f"{name}: {got.shape} vs {ref.shape}"
    defined = np.isfinite(ref)
    assert np.array_equal(np.isfinite(got), defined), f"{name}: undefined bins differ"
    g, r = got[defined], ref[defined]
    if g.size == 0:
        return
    size = np.abs(r) if modulus is None else np.asarray(modulus, dtype=float)[defined]
    scale = np.max(size)
    diff = np.abs(g - r)
    tiny = size < FLOOR * scale
    rel = diff[~tiny] / size[~tiny]
    worst = float(rel.max()) if rel.size else 0.0
    WORST[name] = max(WORST.get(name, 0.0), worst)
    if phase:
        bad = (diff > RTOL * np.abs(r)) & (diff > 1e-9)
    else:
        bad = np.where(tiny, diff > RTOL * scale, diff > RTOL * size)
    assert not bad.any(), (
        f"{name}: {bad.sum()} bins differ beyond 1e-9, worst relative {worst:.3g} "
        f"(first at bin {np.flatnonzero(bad)[0]}: {g[bad][0]!r} vs {r[bad][0]!r})"
    )


def scipy_reference(x, y, fs, nperseg, overlap):
    noverlap = int(math.floor(overlap * nperseg))
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap, detrend="constant")
    f, pxx = signal.welch(x, scaling="density", **kw)
    _, pyy = signal.welch(y, scaling="density", **kw)
    _, pxy = signal.csd(x, y, scaling="density", **kw)
    _, cxy = signal.coherence(x, y, **kw)  # density scaling is coherence's own
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = pxy / pxx
        h2 = pyy / np.conj(pxy)
    return dict(f=f, pxx=pxx, pyy=pyy, pxy=pxy, cxy=cxy, h1=h1, h2=h2, noverlap=noverlap)


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    """Each signal pair written once as CSV (with comment lines, an extra column)."""
    root = tmp_path_factory.mktemp("spectra")
    rng = np.random.default_rng(20240611)
    out = {}
    for name, make in SIGNALS.items():
        fs, x, y = make(rng)
        t = np.arange(len(x)) / fs
        path = root / f"{name}.csv"
        write_csv(path, t, {"x": x, "other": np.zeros_like(x), "y": y})
        out[name] = (path, fs, x, y)
    return out


# -------------------------------------------------------------------------------- the arrays

@pytest.mark.parametrize("nperseg,overlap", SETTINGS)
@pytest.mark.parametrize("name", list(SIGNALS))
def test_every_array_matches_scipy(qcar_bin, cases, tmp_path, name, nperseg, overlap):
    check_every_array(qcar_bin, cases, tmp_path, name, nperseg, overlap)


def check_every_array(qcar_bin, cases, tmp_path, name, nperseg, overlap):
    """Every array of spectra.json and spectra.csv against scipy / numpy (asserts)."""
    path, fs, x, y = cases[name]
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out, "--nperseg", nperseg, "--overlap", overlap,
                       "--max-lag", 0.5)
    assert proc.returncode == 0, proc.stderr
    js = json.loads((out / "spectra.json").read_text())

    rate = js["rate_hz"]
    assert rate == pytest.approx(fs, rel=1e-12)
    ref = scipy_reference(x, y, rate, nperseg, overlap)
    step = nperseg - ref["noverlap"]
    assert js["nperseg"] == nperseg and js["overlap"] == overlap
    assert js["averages"] == (len(x) - ref["noverlap"]) // step

    compare("frequency_hz", js["frequency_hz"], ref["f"])
    compare("psd_input", js["psd_input"], ref["pxx"])
    compare("psd_output", js["psd_output"], ref["pyy"])
    compare("csd_re", js["csd_re"], ref["pxy"].real, modulus=np.abs(ref["pxy"]))
    compare("csd_im", js["csd_im"], ref["pxy"].imag, modulus=np.abs(ref["pxy"]))
    compare("coherence", js["coherence"], ref["cxy"])
    compare("h1_magnitude", js["h1_magnitude"], np.abs(ref["h1"]))
    compare("h1_phase_deg", js["h1_phase_deg"], np.degrees(np.unwrap(np.angle(ref["h1"]))),
            phase=True)
    compare("h2_magnitude", js["h2_magnitude"], np.abs(ref["h2"]))

    # Bendat and Piersol random errors: the formulas applied to the reported coherence (checked
    # against scipy above; 1 - gamma2 near gamma2 = 1 magnifies its round-off, so the formulas are
    # checked on the same coherence values rather than on scipy's).
    nd = js["averages"]
    g2 = as_array(js["coherence"])
    g = np.sqrt(g2)
    with np.errstate(divide="ignore", invalid="ignore"):
        errors = {
            "error_psd_random": np.full(g2.shape, 1 / np.sqrt(nd)),
            "error_csd_random": 1 / (g * np.sqrt(nd)),
            "error_coherence_random": np.sqrt(2) * np.maximum(1 - g2, 0) / (g * np.sqrt(nd)),
            "error_h_random": np.sqrt(np.maximum(1 - g2, 0)) / (g * np.sqrt(2 * nd)),
        }
    for key, expected in errors.items():
        compare(key, js[key], expected)
    # ... and, where 1 - gamma2 is not dominated by round-off, the same formulas applied to
    # scipy's own coherence (independent of the tool's numbers).
    cxy = np.asarray(ref["cxy"], dtype=float)
    usable = (1 - cxy > 1e-3) & (cxy > 1e-6)
    with np.errstate(divide="ignore", invalid="ignore"):
        independent = {
            "error_csd_random": 1 / (np.sqrt(cxy) * np.sqrt(nd)),
            "error_coherence_random": np.sqrt(2) * (1 - cxy) / (np.sqrt(cxy) * np.sqrt(nd)),
            "error_h_random": np.sqrt(1 - cxy) / (np.sqrt(cxy) * np.sqrt(2 * nd)),
        }
    assert usable.sum() > 10
    for key, expected in independent.items():
        np.testing.assert_allclose(as_array(js[key])[usable], expected[usable], rtol=1e-5,
                                   err_msg=key)
    np.testing.assert_allclose(as_array(js["error_psd_random"]), 1 / np.sqrt(
        (len(x) - ref["noverlap"]) // step), rtol=1e-12)

    # spectra.csv carries the same per-bin numbers.
    table = np.genfromtxt(out / "spectra.csv", delimiter=",", names=True)
    for column in ("frequency_hz", "psd_input", "psd_output", "csd_re", "csd_im", "coherence",
                   "h1_magnitude", "h1_phase_deg", "h2_magnitude", "error_h_random"):
        np.testing.assert_array_equal(table[column], as_array(js[column]), err_msg=column)
    for png in ("psd.png", "coherence.png", "transfer.png", "phase.png", "xcorr.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png


def filter_resonance(fs):
    """The filtered pair's true resonance, from its filter (scipy.signal.freqz on a fine grid):
    the frequency of the |H| maximum and the half-power (-3 dB) bandwidth around it."""
    r, theta = 0.95, 2 * np.pi * 20.0 / fs
    f = np.linspace(0.01, fs / 2, 400_001)
    _, h = signal.freqz([0.3, 0.2, -0.1], [1.0, -2 * r * np.cos(theta), r * r], worN=f, fs=fs)
    m = np.abs(h)
    k = int(np.argmax(m))
    half = m[k] / np.sqrt(2)
    low = np.interp(half, m[: k + 1], f[: k + 1])
    high = np.interp(-half, -m[k:], f[k:])
    return f[k], high - low


def test_phase_lags_for_a_delayed_output(qcar_bin, cases, tmp_path):
    """scipy's convention Gxy = conj(X) Y: a delayed output has a falling, negative phase, and
    the resonance of the filtered pair is found where its filter has it, with the damping ratio
    of the filter's half-power bandwidth and the bias error that bandwidth and the Hann window's
    noise bandwidth give (both computed here: the filter from freqz, Be = fs sum(w^2) /
    sum(w)^2 of scipy's Hann window)."""
    path, fs, x, y = cases["filtered"]
    out = tmp_path / "out"
    nperseg = 512
    proc = run_spectra(qcar_bin, path, out, "--nperseg", nperseg)
    assert proc.returncode == 0, proc.stderr
    js = json.loads((out / "spectra.json").read_text())
    f = np.array(js["frequency_hz"])
    phase = as_array(js["h1_phase_deg"])
    band = (f > 1) & (f < 10)
    assert np.all(phase[band] < 0)
    # the filter's phase plus the 3-sample delay (freqz), to a few degrees where the output's
    # noise is small against it
    r, theta = 0.95, 2 * np.pi * 20.0 / fs
    _, h = signal.freqz([0.3, 0.2, -0.1], [1.0, -2 * r * np.cos(theta), r * r], worN=f[band],
                        fs=fs)
    expected = np.degrees(np.angle(h * np.exp(-2j * np.pi * f[band] * 3 / fs)))
    difference = (phase[band] - expected + 180) % 360 - 180
    assert np.max(np.abs(difference)) < 3.0, difference
    peaks = js["peaks"]
    assert len(peaks) >= 1, proc.stdout
    main = max(peaks, key=lambda p: p["magnitude"])
    f0, bandwidth = filter_resonance(fs)
    assert main["frequency_hz"] == pytest.approx(f0, abs=fs / nperseg)
    # 512 points at 200 Hz: bins of 0.39 Hz across a 3.3 Hz wide peak, a few % of bandwidth
    assert main["bandwidth_hz"] == pytest.approx(bandwidth, rel=0.05)
    assert main["damping_ratio"] == pytest.approx(bandwidth / (2 * f0), rel=0.05)
    w = signal.get_window("hann", nperseg)
    be = js["rate_hz"] * np.sum(w**2) / np.sum(w) ** 2
    assert js["noise_bandwidth_hz"] == pytest.approx(be, rel=1e-12)
    assert main["psd_bias_error"] == pytest.approx((be / bandwidth) ** 2 / 3, rel=0.1)
    assert set(main) == {"frequency_hz", "magnitude", "bandwidth_hz", "damping_ratio",
                         "psd_bias_error"}


# ---------------------------------------------------------------------------- cross-correlation

@pytest.mark.parametrize("name,max_lag", [("white", 5.0), ("filtered", 2.0), ("multisine", 5.0),
                                          ("short", 0.05)])
def test_xcorr_matches_numpy(qcar_bin, cases, tmp_path, name, max_lag):
    if name == "short":  # few samples and lags: the direct sum
        path0, fs, x, y = cases["filtered"]
        x, y = x[:600], y[:600]
        path = tmp_path / "short.csv"
        write_csv(path, np.arange(len(x)) / fs, {"x": x, "y": y})
        nperseg = 64
    else:
        path, fs, x, y = cases[name]
        nperseg = 256
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out, "--nperseg", nperseg, "--max-lag", max_lag)
    assert proc.returncode == 0, proc.stderr
    js = json.loads((out / "spectra.json").read_text())
    n = len(x)
    lag = int(math.floor(max_lag * fs * (1 + 1e-9)))
    xc, yc = x - x.mean(), y - y.mean()
    full = np.correlate(yc, xc, "full") / (n * xc.std() * yc.std())
    ref = full[n - 1 - lag: n + lag]
    got = as_array(js["xcorr"])
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    WORST["xcorr"] = max(WORST.get("xcorr", 0.0), float(np.max(np.abs(got - ref))))
    np.testing.assert_allclose(js["xcorr_lag_s"], np.arange(-lag, lag + 1) / js["rate_hz"],
                               rtol=1e-12, atol=1e-15)
    if name == "filtered":  # the delayed, filtered output follows the input
        best = js["xcorr_lag_s"][int(np.argmax(np.abs(got)))]
        assert best > 0


# ------------------------------------------------------------------------------- bad inputs

def check_rejected(proc, out, csv_path, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    message = proc.stderr.strip()
    assert "\n" not in message, message
    assert str(csv_path) in message, message
    for needle in needles:
        assert needle in message, f"{needle!r} not in {message!r}"
    assert not out.exists() or not any(out.iterdir()), f"{out} has contents after an error"


def small_csv(tmp_path, lines):
    path = tmp_path / "bad.csv"
    path.write_text("# source: hand written\n" + "\n".join(lines) + "\n")
    return path


def uniform_rows(n=300, fs=100.0):
    rng = np.random.default_rng(1)
    return [f"{k / fs!r},{float(v)!r},{float(-v)!r}" for k, v in enumerate(rng.standard_normal(n))]


def test_missing_column(qcar_bin, tmp_path):
    path = small_csv(tmp_path, ["time,x,y", *uniform_rows()])
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out, output="body_accel")
    check_rejected(proc, out, path, f"{path}:2:", "body_accel")


def test_non_uniform_time(qcar_bin, tmp_path):
    rows = uniform_rows()
    t, rest = rows[100].split(",", 1)
    rows[100] = f"{float(t) + 0.004!r},{rest}"
    path = small_csv(tmp_path, ["time,x,y", *rows])
    out = tmp_path / "out"
    out.mkdir()  # an existing, empty output directory stays empty
    proc = run_spectra(qcar_bin, path, out)
    # Row 100 is line 103 (one comment line, the header).
    check_rejected(proc, out, path, f"{path}:103:", "time", "non-uniform")


def test_time_not_increasing(qcar_bin, tmp_path):
    rows = uniform_rows()
    rows[50] = rows[49]
    path = small_csv(tmp_path, ["time,x,y", *rows])
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out)
    check_rejected(proc, out, path, f"{path}:53:", "time", "does not increase")


@pytest.mark.parametrize("bad", ["NaN", "abc", "inf", ""])
def test_bad_values(qcar_bin, tmp_path, bad):
    rows = uniform_rows()
    t, x, _ = rows[10].split(",")
    rows[10] = f"{t},{x},{bad}"
    path = small_csv(tmp_path, ["time,x,y", *rows])
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out)
    check_rejected(proc, out, path, f"{path}:13:", "column 'y'")


def test_bad_settings(qcar_bin, tmp_path):
    path = small_csv(tmp_path, ["time,x,y", *uniform_rows(300)])
    out = tmp_path / "out"
    proc = run_spectra(qcar_bin, path, out, "--nperseg", 512)
    check_rejected(proc, out, path, "300 samples", "nperseg = 512")
    for args in (["--overlap", "1.0"], ["--nperseg", "1"], ["--max-lag", "-1"]):
        proc = run_spectra(qcar_bin, path, out, *args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "\n" not in proc.stderr.strip()
        assert not out.exists()
    proc = run_spectra(qcar_bin, tmp_path / "missing.csv", out)
    check_rejected(proc, out, tmp_path / "missing.csv", "cannot read")


def test_worst_relative_difference_report(qcar_bin, cases, tmp_path):
    """Prints the worst relative difference to scipy / numpy seen in this session (run with -s
    to see). Run alone it checks one setting itself first, so it always asserts something."""
    check_every_array(qcar_bin, cases, tmp_path, "multisine", 256, 0.5)
    assert "coherence" in WORST and "h1_magnitude" in WORST
    for name, worst in sorted(WORST.items()):
        print(f"spectra vs scipy: {name:24s} worst difference {worst:.3g}")
    assert all(w <= RTOL for name, w in WORST.items() if name != "xcorr")
