"""The quarter car's Rust simulator, spectral estimators and diagnosis, in-process.

Every function calls the library function its `qcar` command calls, on arrays instead of files
(docs/guide/python.md). Bad input raises ValueError with the command's one-line message, naming
the parameter, the array and the sample (``road_height[17]: NaN is not finite``); so do unreadable
files (the message of the command: ``PATH: cannot read: ...``).

Arrays in: 1-D float64 numpy arrays are read in place; lists and other dtypes are converted once.
Arrays out: float64 (``csd``: complex128) numpy arrays.
"""

import os
from typing import Any, Mapping, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]
# A dict of FMI names to numbers laid over `plausible`, a set's name ("plausible",
# "paper-table1") or the path of a parameter file.
Params = Union[Mapping[str, Union[float, int, bool]], str, "os.PathLike[str]"]

def simulate(
    params: Params,
    time: ArrayLike,
    road_height: ArrayLike,
    road_velocity: ArrayLike | None = None,
    actuator_force: ArrayLike | None = None,
) -> dict[str, FloatArray]:
    """`qcar simulate` on arrays: one communication step per sample interval, the sample held.

    `time` [s] strictly increasing, `road_height` [m], `road_velocity` [m/s] and
    `actuator_force` [N] (0 when None), one value per time. Returns "time" and the 12 outputs
    (body_accel, wheel_accel, body_pos, wheel_pos, body_vel, wheel_vel, susp_travel,
    tire_compression, spring_force, damper_force, tire_force, susp_force) as float64 arrays of
    the input's length. Runs without the GIL. ValueError for bad input and for a run the model
    refuses (no equilibrium, divergence), with the model's message.
    """

def road(
    iso_class: str = "A",
    speed: float = 30.0,
    duration: float = 10.24,
    rate: float = 100.0,
    seed: int = 1,
    f_min: float = 0.1,
    f_max: float = 50.0,
    fade: float = 1.0,
    bumps: Sequence[Tuple[float, float, float]] = (),
    potholes: Sequence[Tuple[float, float, float]] = (),
) -> dict[str, FloatArray]:
    """`qcar road`: an ISO 8608 road (class A to H) at `speed` [m/s], `duration` [s], `rate` [Hz].

    `bumps` and `potholes` are (height or depth, length, position) in metres, as `--bump` and
    `--pothole`. Returns "time", "road_height", "road_velocity".
    """

def metrics(
    run: Union[Mapping[str, ArrayLike], PathLike], params: Params | None = None
) -> dict[str, Any]:
    """`qcar metrics`: the ride metrics of a run (the JSON the command prints, as a dict).

    `run`: a mapping with "time" (uniform), "body_accel", "susp_travel", "tire_force" (what
    `simulate` returns) or the path of a run CSV. `params`: the run's parameters (`plausible`
    when None).
    """

def modes(params: Params | None = None) -> dict[str, Any]:
    """`qcar modes --json`: equilibrium, modes, states, inputs, outputs and A, B, C, D."""

def welch(
    x: ArrayLike,
    fs: float,
    nperseg: int | None = 256,
    noverlap: int | None = None,
    window: str = "hann",
) -> Tuple[FloatArray, FloatArray]:
    """scipy.signal.welch with its defaults: (f, Pxx), the one-sided PSD [unit^2/Hz].

    `nperseg` None is 256 (scipy's default), at most 2**22; `noverlap` None is nperseg // 2;
    the only window is "hann" (periodic). Unlike scipy, a signal shorter than `nperseg` is a
    ValueError, not a shorter segment. A size out of range is a ValueError naming it, a float
    for a size a TypeError.
    """

def csd(
    x: ArrayLike,
    y: ArrayLike,
    fs: float,
    nperseg: int | None = 256,
    noverlap: int | None = None,
    window: str = "hann",
) -> Tuple[FloatArray, npt.NDArray[np.complex128]]:
    """scipy.signal.csd with its defaults: (f, Pxy), Pxy = conj(X) Y averaged (complex128)."""

def coherence(
    x: ArrayLike,
    y: ArrayLike,
    fs: float,
    nperseg: int | None = 256,
    noverlap: int | None = None,
    window: str = "hann",
) -> Tuple[FloatArray, FloatArray]:
    """scipy.signal.coherence with its defaults: (f, Cxy) = |Pxy|^2 / (Pxx Pyy); NaN undefined."""

def transfer(
    x: ArrayLike,
    y: ArrayLike,
    fs: float,
    nperseg: int | None = 256,
    noverlap: int | None = None,
    window: str = "hann",
) -> dict[str, Any]:
    """The transfer-function estimates of `qcar spectra` from input x to output y.

    Keys as in spectra.json: "frequency_hz", "averages" (int), "coherence", "h1_magnitude"
    (|Gxy| / Gxx), "h1_phase_deg" (unwrapped from the lowest bin), "h2_magnitude" (Gyy / |Gxy|),
    and the Bendat and Piersol normalized random errors "error_psd_random",
    "error_csd_random", "error_coherence_random", "error_h_random". Undefined values are NaN.
    """

def spectra(
    x: ArrayLike,
    y: ArrayLike,
    fs: float,
    nperseg: int | None = 256,
    noverlap: int | None = None,
    window: str = "hann",
    max_lag: float = 5.0,
) -> dict[str, Any]:
    """Everything `qcar spectra` writes to spectra.json, for input x and output y.

    The keys of `transfer` plus "rate_hz", "nperseg", "noverlap", "overlap", "samples",
    "psd_input", "psd_output", "csd_re", "csd_im", "xcorr_lag_s", "xcorr", "noise_bandwidth_hz",
    "peaks" (list of dicts: frequency_hz, magnitude, bandwidth_hz, damping_ratio,
    psd_bias_error; None where undefined) and "peak_rule". Arrays are numpy, NaN undefined.
    """

def diagnose(
    recording: PathLike,
    baseline: Params | None = None,
    validate_with: PathLike | None = None,
    calibrate: Union[str, Sequence[str], Mapping[str, Union[str, float, None]], None] = None,
    out: PathLike | None = None,
    validation_fraction: float = 0.3,
    sensor_gain: Union[Mapping[str, Union[str, float]], Sequence[str], None] = None,
    sensor_delay: Union[Mapping[str, Union[str, float]], Sequence[str], None] = None,
) -> dict[str, Any]:
    """`qcar diagnose`: the contents of diagnosis.json, as a dict.

    `recording` and `validate_with` are recording CSV paths; `baseline` as `params` elsewhere
    (`plausible` when None); `calibrate` the parameters to calibrate, "NAME", "NAME=TOL" or
    "NAME=free" (a list or one comma-separated str), or a dict of name to tolerance
    ({"spring.c1": 0.2, "damper.x2": "free", "m1": None}: None keeps the kind's prior);
    `sensor_gain`, `sensor_delay` the `--sensor-gain` / `--sensor-delay` priors, a dict of
    channel to prior ({"body_accel": "free"}) or a list of "CHANNEL=PRIOR" str.
    With `out` every file of `qcar diagnose --out` is written there too (all or nothing).
    Runs without the GIL.
    """

def sweep_runs(
    params: Params,
    names: Sequence[str],
    values: ArrayLike,
    time: ArrayLike,
    road_height: ArrayLike,
    road_velocity: ArrayLike | None = None,
    actuator_force: ArrayLike | None = None,
    outputs: Sequence[str] = (),
) -> dict[str, Any]:
    """The fleet engine of scripts/sweep.py: one run per row of `values` (2-D, one column per name
    of `names`), each `params` with that row's values set, over the same road, then the ride
    metrics of `qcar metrics`.

    Returns "status", "message", "comfort" (lists of str, one per run), "samples" (int64 array),
    one float64 array per metric (weighted_rms_body_accel, vdv, crest_factor, rms_susp_travel,
    rms_dynamic_tire_load, relative_dynamic_tire_load, lift_off_share, body_mode_hz,
    wheel_hop_hz, body_damping_ratio, wheel_hop_damping_ratio; NaN without a result or for an
    overdamped mode), "model_seconds", "metrics_seconds", and a (runs, samples) array per name of
    `outputs`. A refused parameter value fails its run alone; a name that is no parameter is a
    ValueError. Runs without the GIL.
    """

def run_metrics(
    params: Mapping[str, Union[float, int, bool]],
    time: Sequence[float],
    road_height: Sequence[float],
    road_velocity: Sequence[float],
) -> dict[str, Any]:
    """One run and its ride metrics, as the fleet sweep's records have them.

    Returns {"status": "ok" | "diverged" | "failed", "message", "samples", "metrics" (the
    `qcar metrics` dict or None), "model_seconds"}.
    """
