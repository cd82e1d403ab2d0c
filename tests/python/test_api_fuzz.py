"""The Python API fuzzed (issue 30, "Hardening"): calls of every function of the `qcar` module
with one or two arguments replaced by hostile values (negative, huge and non-integer sizes, ints
no float holds, NaN and infinities, wrong types, arrays of the wrong shape or dtype, bad
parameter dicts), each in a child process, as the FMI fuzzer does. Every call must return, or
raise a `ValueError` or a `TypeError` naming what was wrong: no crash, no hang, no
`PanicException` or `OverflowError`, and no NaN returned from finite input where the function
does not document NaN for undefined values.

The seed is new each run (printed with every failure; `QCAR_FUZZ_SEED` repeats a run,
`QCAR_FUZZ_CALLS` sets the number of calls, 1000 by default, about 3 s)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

CALLS = int(os.environ.get("QCAR_FUZZ_CALLS", "1000"))
CHILDREN = 6
# A child's calls run one after another; a child that takes longer than this hangs.
CHILD_TIMEOUT_S = 120

# The child: builds each call from (seed, index) alone, runs it, and writes one JSON line
# before ("start") and after ("done") each call, so that a crash names the call it died in.
CHILD = textwrap.dedent(r'''
    import json, math, random, sys, warnings
    import numpy as np
    import qcar

    seed, first, count = map(int, sys.argv[1:4])
    N = 400
    FS = 100.0

    def finite_signal(rng, n=N):
        return np.asarray([rng.gauss(0.0, 1.0) for _ in range(n)])

    HOSTILE_INTS = [-1, 0, 1, 2, 3, 7, -2**31, 2**31, 2**63, 2**64, 2**70, -2**70, 10**400,
                    10**9, 4194305, 2.5, float("nan"), float("inf"), "256", None, True,
                    np.int64(64), np.int64(-5), np.float64(64.0), [], {}]
    HOSTILE_REALS = [-1.0, 0.0, -0.0, 1e-300, 1e300, 1e308, float("nan"), float("inf"),
                     -float("inf"), 10**400, -10**400, 2**70, "1.0", None, [], {}, True,
                     np.float32(3.0), complex(1, 1)]

    def hostile_arrays(rng):
        return [np.zeros(0), np.zeros(1), np.zeros((3, 3)), np.zeros((2, 0)),
                np.array(["a", "b"]), np.array([1, 2], dtype=object),
                np.array([1 + 1j, 2]), [10**400, 1.0], [1.0, None], [[1.0, 2.0], [3.0]],
                "abc", None, 3.0, {}, np.full(N, np.nan), np.full(N, np.inf),
                np.full(N, 1e200), np.arange(N, dtype=np.int32),
                finite_signal(rng)[::2], finite_signal(rng).astype(np.float32),
                np.asarray(finite_signal(rng, 2 * N))[::2]]

    HOSTILE_PARAMS = [{"m1": -1.0}, {"m1": 10**400}, {"m1": float("nan")}, {"spring.c9": 1.0},
                      {1: 2.0}, {"m1": "heavy"}, {"m1": None}, {"solver.step": 1e-300},
                      {"solver.step": 1e300}, {"degradation.k1": 0.0}, "no-such-set",
                      "/no/such/file.json", 42, None, [], {"friction.force": 1e300}]

    def base_call(rng, name):
        x, y = finite_signal(rng), finite_signal(rng)
        t = np.arange(N) / FS
        q = 0.01 * np.sin(2 * np.pi * 1.5 * t)
        if name == "simulate":
            return dict(params="plausible", time=t, road_height=q)
        if name == "road":
            return dict(iso_class="B", speed=20.0, duration=4.0, rate=100.0, seed=3,
                        f_min=0.5, f_max=20.0, fade=0.5)
        if name == "metrics":
            run = qcar.simulate("plausible", t, q)
            return dict(run={k: run[k] for k in ("time", "body_accel", "susp_travel",
                                                  "tire_force")})
        if name == "modes":
            return dict(params="plausible")
        if name == "welch":
            return dict(x=x, fs=FS, nperseg=64)
        if name in ("csd", "coherence", "transfer"):
            return dict(x=x, y=y, fs=FS, nperseg=64)
        if name == "spectra":
            return dict(x=x, y=y, fs=FS, nperseg=64, max_lag=0.5)
        if name == "sweep_runs":
            return dict(params="plausible", names=["degradation.k2"],
                        values=np.array([[1.0], [0.8]]), time=t, road_height=q,
                        outputs=["body_accel"])
        if name == "diagnose":
            # Only refusals are fuzzed: a diagnosis that runs takes seconds.
            return dict(recording="/no/such/recording.csv")
        raise AssertionError(name)

    SIZE_ARGS = {"nperseg", "noverlap", "seed"}
    ARRAY_ARGS = {"x", "y", "time", "road_height", "road_velocity", "actuator_force", "values"}
    PARAM_ARGS = {"params", "baseline"}
    OPTIONAL = {"simulate": ["road_velocity", "actuator_force"], "welch": ["noverlap"],
                "csd": ["noverlap"], "coherence": ["noverlap"], "transfer": ["noverlap"],
                "spectra": ["noverlap"], "road": ["bumps", "potholes"],
                "diagnose": ["calibrate", "validation_fraction", "sensor_gain", "baseline"],
                "sweep_runs": ["road_velocity"]}
    # Functions that document NaN for undefined values (coherence where Pxx Pyy = 0, the
    # transfer function's estimates, the spectra's).
    NAN_DOCUMENTED = {"coherence", "transfer", "spectra", "metrics", "modes"}
    FUNCTIONS = ["simulate", "road", "metrics", "modes", "welch", "csd", "coherence",
                 "transfer", "spectra", "sweep_runs", "diagnose"]

    def hostile_for(rng, arg):
        if arg in SIZE_ARGS:
            return rng.choice(HOSTILE_INTS)
        if arg in ARRAY_ARGS:
            return rng.choice(hostile_arrays(rng))
        if arg in PARAM_ARGS:
            return rng.choice(HOSTILE_PARAMS)
        if arg in ("bumps", "potholes"):
            return rng.choice([[(0.05, 0.5, 10.0)], [(0.05, 0.5)], [(10**400, 1, 1)],
                               [("a", 1, 1)], "bump", 3, [None], [(0.05, -1.0, 2.0)]])
        if arg == "iso_class":
            return rng.choice(["Z", "", "AB", 3, None, "a"])
        if arg in ("calibrate", "sensor_gain"):
            return rng.choice(["m1=lots", {"m1": "x"}, {"m1": 10**400}, [1, 2], 3,
                               {"nope": 0.1}, "body_accel=", {5: 1}])
        if arg == "names":
            return rng.choice([["nope"], "degradation.k2", [1], [], None])
        if arg == "outputs":
            return rng.choice([["nope"], "body_accel", [1], None])
        if arg == "run":
            return rng.choice([{}, {"time": [0, 1]}, "/no/such/run.csv", 3, None,
                               {"time": np.arange(5.0), "body_accel": np.zeros(4),
                                "susp_travel": np.zeros(5), "tire_force": np.zeros(5)}])
        if arg == "recording":
            return rng.choice([None, 3, "", "/", b"x"])
        if arg == "window":
            return rng.choice(["hamming", "", None, 3])
        return rng.choice(HOSTILE_REALS)

    def case(i):
        rng = random.Random(seed * 1_000_003 + i)
        name = FUNCTIONS[i % len(FUNCTIONS)]
        kwargs = base_call(rng, name)
        names = list(kwargs) + OPTIONAL.get(name, []) + (
            ["window"] if name in ("welch", "csd", "coherence", "transfer", "spectra") else [])
        for arg in rng.sample(names, min(len(names), rng.choice([1, 1, 2]))):
            kwargs[arg] = hostile_for(rng, arg)
        return name, kwargs

    def has_nan(v):
        if isinstance(v, dict):
            return any(has_nan(x) for x in v.values())
        if isinstance(v, (list, tuple)):
            return any(has_nan(x) for x in v)
        if isinstance(v, np.ndarray) and v.dtype.kind in "fc":
            return bool(np.isnan(v).any())
        if isinstance(v, float):
            return math.isnan(v)
        return False

    def finite_input(kwargs):
        for v in kwargs.values():
            try:
                a = np.asarray(v, dtype=float)
            except Exception:
                continue
            if a.size and not np.isfinite(a).all():
                return False
        return True

    warnings.simplefilter("ignore")
    for i in range(first, first + count):
        name, kwargs = case(i)
        print(json.dumps({"start": i, "call": f"{name}({', '.join(map(str, kwargs))})"}),
              flush=True)
        outcome = {"done": i, "call": name}
        try:
            result = getattr(qcar, name)(**kwargs)
            outcome["result"] = "ok"
            if name == "sweep_runs":
                # NaN is documented for a run without a result and an overdamped mode only.
                ok = [k for k, s in enumerate(result["status"]) if s == "ok"]
                checked = {key: v[ok] for key, v in result.items() if isinstance(v, np.ndarray)
                           and not key.endswith(("_hz", "_ratio"))}
                outcome["nan"] = finite_input(kwargs) and has_nan(checked)
            elif name not in NAN_DOCUMENTED and finite_input(kwargs) and has_nan(result):
                outcome["nan"] = True
        except BaseException as e:
            outcome["error"] = type(e).__name__
            outcome["message"] = str(e)[:300]
            outcome["bad"] = [repr(v)[:80] for v in kwargs.values()]
        print(json.dumps(outcome), flush=True)
''')


def _seed():
    return int(os.environ.get("QCAR_FUZZ_SEED") or int.from_bytes(os.urandom(4), "little"))


def test_every_api_call_returns_or_raises_a_named_value_or_type_error(tmp_path):
    pytest.importorskip("qcar")
    seed = _seed()
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    per_child = -(-CALLS // CHILDREN)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", RAYON_NUM_THREADS="1")
    children = [
        subprocess.Popen([sys.executable, str(script), str(seed), str(k * per_child),
                          str(per_child)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)
        for k in range(CHILDREN)
    ]
    problems, calls, refusals = [], 0, 0
    for child in children:
        try:
            out, err = child.communicate(timeout=CHILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            child.kill()
            out, err = child.communicate()
            err = f"hung for {CHILD_TIMEOUT_S} s\n" + err
        records = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
        started = [r for r in records if "start" in r]
        done = {r["done"]: r for r in records if "done" in r}
        for r in done.values():
            calls += 1
            if r.get("nan"):
                problems.append(f"{r['call']}: NaN returned from finite input")
            kind = r.get("error")
            if kind is None:
                continue
            refusals += 1
            if kind not in ("ValueError", "TypeError"):
                problems.append(f"{r['call']}: {kind}: {r['message']} (arguments {r['bad']})")
            elif "\n" in r["message"] or not r["message"]:
                problems.append(f"{r['call']}: not a one-line message: {r['message']!r}")
        unfinished = [r for r in started if r["start"] not in done]
        if child.returncode != 0 or unfinished:
            last = unfinished[0]["call"] if unfinished else "?"
            problems.append(f"child exited with {child.returncode} in {last}: {err[-500:]}")
    assert not problems, f"seed {seed}: " + "\n".join(problems[:20])
    # The fuzzer reached the functions' checks: most calls were refused, some ran.
    assert calls == per_child * CHILDREN, f"seed {seed}: {calls} calls finished"
    assert 0.3 * calls < refusals < calls, f"seed {seed}: {refusals} of {calls} refused"
