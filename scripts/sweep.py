#!/usr/bin/env python3
"""Fleet-scale service-life sweep of the QuarterCar FMU (fmpy), parallel on Dask distributed.

Every vehicle of a fleet is driven over each scenario's ISO 8608 road at every mileage from 0 to
--max-km; its wear follows the linear law of model.md with rates of its own (the paper's L, the
stochastic variation of the vibration parameters over the service life):

    k_i(tau) = 1 - m_i * (1 - k_i,group2) * tau / 200 000 km,   group 2 = (0.95, 0.83, 0.70)

with one multiplier m_i per element (spring, damper, tire) and vehicle, drawn once per vehicle:
lognormal with median 1 and log standard deviation --spread (default; rates stay positive, so no
part gets better with mileage, and a few vehicles wear much faster than the median, as fleets do),
or uniform on [1 - spread, 1 + spread]. The three elements are drawn independently. A vehicle
whose rate would take a factor to 0 or below before --max-km is simulated up to there and its
later runs are recorded as `worn_out`.

Two engines run each vehicle. `--engine native` (default): the fleet engine of the Python module
`qcar` (python/, built with maturin), the Rust simulator and ride metrics in the worker's process,
a batch of runs of one road per call with the metrics back as arrays, without the FMU's per-step
calls, a CSV or a subprocess. `--engine fmu`: the FMU, stepped by fmpy, then `qcar metrics` on the
run's CSV, to check the FMU; the results are the same to rounding (tests/python/test_sweep.py holds
them and the runs' time series to 1e-9). Each run's ride metrics come from the project's Rust
numerics. Results: one JSON
file per run under OUT/runs (written as each batch finishes, atomically, so --resume skips it;
a run made by another build of the FMU or qcar, told by their sha256, is redone),
then OUT/results.csv (and .parquet if pyarrow is there), percentiles.csv (10/50/90 % across the
fleet per scenario and mileage), crossings.csv (mileage at which the median and the worst 10 %
cross each limit), plots (OUT/plots/<scenario>.png) and summary.md.

    python scripts/sweep.py --vehicles 20 --max-km 300000 --step-km 25000 --scenario A:30 --scenario C:20
    python scripts/sweep.py ... --scheduler tcp://host:8786     # an existing Dask cluster
    python scripts/sweep.py ... --resume                        # continue an interrupted sweep
    python scripts/sweep.py ... --engine fmu                    # the FMU in fmpy, run by run
"""

import argparse
import csv
import hashlib
import json
import logging
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fmu_runner  # noqa: E402  (the FMU runner shared with study.py)

MAX_KM_OF_LAW = 400_000.0  # model.md defines the wear law from 0 to 400 000 km
GROUP2_KM = 200_000.0
GROUP2 = (0.95, 0.83, 0.70)
ROAD_CLASSES = "ABCDEFGH"
SCHEMA = 1  # bump when the result file's content changes meaning

# Per-run metrics (CSV columns), from `qcar metrics`; mode lists are split into body / wheel hop.
METRICS = {
    "weighted_rms_body_accel": "Wk rms body acceleration a_w [m/s^2]",
    "vdv": "VDV [m/s^1.75]",
    "rms_susp_travel": "rms suspension travel [m]",
    "rms_dynamic_tire_load": "rms dynamic tire load [N]",
    "relative_dynamic_tire_load": "dynamic / static tire load [-]",
    "lift_off_share": "lift-off share (tire force <= 0) [-]",
    "body_mode_hz": "body mode [Hz]",
    "wheel_hop_hz": "wheel hop mode [Hz]",
}
# Metrics for which a larger value is worse (limits apply to these; "worst 10 %" = 90th percentile).
LIMITABLE = ["weighted_rms_body_accel", "vdv", "rms_susp_travel", "rms_dynamic_tire_load",
             "relative_dynamic_tire_load", "lift_off_share"]
PERCENTILES = (10, 50, 90)


class UsageError(Exception):
    """Bad input: reported in one line, nothing written."""


# ------------------------------------------------------------------------------------ the plan

def parse_scenario(text):
    """'C:20' -> ('C', 20.0)."""
    road_class, sep, speed = text.partition(":")
    road_class = road_class.strip().upper()
    if not sep or len(road_class) != 1 or road_class not in ROAD_CLASSES:
        raise UsageError(f"--scenario '{text}': expected CLASS:SPEED with CLASS in A..H, e.g. A:30")
    try:
        speed_mps = float(speed)
    except ValueError:
        raise UsageError(f"--scenario '{text}': speed '{speed}' is not a number [m/s]") from None
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise UsageError(f"--scenario '{text}': speed must be positive [m/s]")
    return road_class, speed_mps


def scenario_name(road_class, speed_mps):
    return f"{road_class}{speed_mps:g}".replace(".", "p")


def parse_limit(text):
    """'relative_dynamic_tire_load=0.33' -> (name, 0.33)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or name not in LIMITABLE:
        raise UsageError(f"--safety-limit '{text}': expected METRIC=VALUE with METRIC one of {', '.join(LIMITABLE)}")
    try:
        limit = float(value)
    except ValueError:
        raise UsageError(f"--safety-limit '{text}': '{value}' is not a number") from None
    if not math.isfinite(limit):
        raise UsageError(f"--safety-limit '{text}': the limit must be finite")
    return name, limit


def mileages(max_km, step_km):
    """0, step, 2 step, ... and max_km itself (the last step may be shorter)."""
    count = int(math.floor(max_km / step_km + 1e-9))
    kms = [round(i * step_km, 6) for i in range(count + 1)]
    if max_km - kms[-1] > 1e-6:
        kms.append(max_km)
    return kms


def wear_multipliers(seed, vehicles, distribution, spread):
    """(vehicles, 3) rate multipliers of spring, damper, tire. Drawn vehicle by vehicle from their
    own stream, so vehicle i keeps its rates when the fleet grows (a larger sweep extends a
    smaller one and --resume reuses its runs)."""
    wear_seed = np.random.SeedSequence([seed, 0])
    rng = np.random.default_rng(wear_seed)
    if distribution == "lognormal":
        return rng.lognormal(mean=0.0, sigma=spread, size=(vehicles, 3))
    return rng.uniform(1.0 - spread, 1.0 + spread, size=(vehicles, 3))


def road_seed(seed, scenario):
    """The seed of a scenario's road: from the sweep seed and the scenario's name (not its place in
    the list, so a sweep of C:20 alone drives the same road as one of A:30 and C:20), independent
    of the wear stream."""
    name = int.from_bytes(scenario.encode(), "little")
    return int(np.random.SeedSequence([seed, 1, name]).generate_state(1)[0])


def degradation(multipliers, km):
    """k1, k2, k3 of a vehicle with rate `multipliers` after `km` (model.md's law, scaled)."""
    return [1.0 - float(m) * (1.0 - g) * km / GROUP2_KM for m, g in zip(multipliers, GROUP2)]


def build_plan(args, base_params):
    """Every run of the sweep, in a fixed order (scenario, vehicle, mileage)."""
    multipliers = wear_multipliers(args.seed, args.vehicles, args.wear_distribution, args.spread)
    runs = []
    for road_class, speed in args.scenarios:
        name = scenario_name(road_class, speed)
        road = {"class": road_class, "speed_mps": speed, "duration_s": args.duration,
                "rate_hz": args.rate, "seed": road_seed(args.seed, name)}
        for v in range(args.vehicles):
            for km in args.kms:
                k = degradation(multipliers[v], km)
                params = dict(base_params)
                params.update({f"degradation.k{i + 1}": k[i] for i in range(3)})
                runs.append({
                    "run_id": f"{name}_v{v:04d}_km{int(round(km)):06d}",
                    "scenario": name, "road": road, "vehicle": v, "km": km,
                    "rate_multipliers": [float(m) for m in multipliers[v]],
                    "k": k, "params": params,
                })
    return runs


def run_inputs(run):
    """What determines a run's result; a result file is reused only if these match exactly."""
    return {"schema": SCHEMA, "road": run["road"], "params": run["params"]}


# ------------------------------------------------------------------------------ one batch (task)

# The per-run metrics of a record, from `qcar metrics` (the mode lists split by mode name).
RECORD_METRICS = LIMITABLE + ["crest_factor", "body_mode_hz", "wheel_hop_hz", "body_damping_ratio",
                              "wheel_hop_damping_ratio"]
# The parameters a sweep's runs do not share: a vehicle's wear factors at a mileage.
WEAR_NAMES = ("degradation.k1", "degradation.k2", "degradation.k3")


def make_batch(runs, base_params, engine, fmu, qcar, crash_marker=None):
    """A Dask task of `runs` (plan entries of one scenario): the road's spec and the base
    parameters once, then per run its id and its wear factors k1..k3, the only parameters a
    sweep's runs do not share. (A batch may also hold `actuator_force`, an actuator command on the
    road's samples that both engines apply; the sweep itself has none.)"""
    return {"engine": engine, "road": runs[0]["road"], "params": base_params, "names": list(WEAR_NAMES),
            "runs": [(run["run_id"], [float(k) for k in run["k"]]) for run in runs],
            "fmu": fmu, "qcar": qcar, "crash_marker": crash_marker}



def simulate_batch(batch):
    """One Dask task: every run of `batch` (make_batch) over the scenario's road, by its engine.
    Returns one record per run (status ok, diverged, failed or worn_out, the metrics, where the
    time went); never raises for what the model does, only for a broken installation. The
    client adds each record's inputs and tools."""
    if batch.get("crash_marker"):
        _crash_once(batch["crash_marker"])
    start = time.perf_counter()
    worker = socket.gethostname() + f":{os.getpid()}"
    road, road_seconds = scenario_road(batch["engine"], batch["qcar"], batch["road"])
    records, todo = [], []
    for run_id, values in batch["runs"]:
        worn = [f"{name.rsplit('.', 1)[1]} = {v:.4g}" for name, v in zip(batch["names"], values)
                if name in WEAR_NAMES and v <= 0.0]
        record = {"run_id": run_id, "worker": worker}
        if worn:
            record.update(status="worn_out", message=f"{', '.join(worn)} <= 0: the element has no stiffness "
                          "or damping left at this wear rate; not simulated", metrics={}, seconds=0.0)
        else:
            todo.append((record, values))
        records.append(record)
    if todo and batch["engine"] == "native":
        _run_native(batch, road, todo)
    else:
        for record, values in todo:
            params = {**batch["params"], **dict(zip(batch["names"], values))}
            _run_fmu(batch, road, params, record)
    # Each record's share of the task: the road, if this task made it, and what no run measured.
    measured = sum(r["seconds"] for r in records)
    spare = max(0.0, time.perf_counter() - start - road_seconds - measured) / len(records)
    for r in records:
        r["road_seconds"] = road_seconds / len(records)
        r["seconds"] = round(r["seconds"] + spare + r["road_seconds"], 6)
    return records


def _run_fmu(batch, road, params, record):
    """One run through the FMU engine: the FMU over the road in fmpy, then `qcar metrics` on the
    run's CSV."""
    start = time.perf_counter()
    outputs = ["body_accel", "susp_travel", "tire_force"]
    rows, failure, _ = fmu_runner.run_fmu(road, params, outputs=outputs, fmu_path=batch["fmu"],
                                          instance_name=record["run_id"],
                                          actuator_force=batch.get("actuator_force"))
    if failure is not None:
        status = "failed" if len(rows) == 0 else "diverged"
        record.update(status=status, message=f"t = {failure['time_s']:.3f} s: {failure['message']}",
                      samples=len(rows), metrics={})
        record["seconds"] = time.perf_counter() - start
        return
    with tempfile.TemporaryDirectory(prefix="qcar-sweep-") as tmp:
        run_csv = os.path.join(tmp, "run.csv")
        params_json = os.path.join(tmp, "params.json")
        fmu_runner.write_run_csv(run_csv, road["time"], dict(zip(outputs, rows.T)))
        with open(params_json, "w") as f:
            json.dump(params, f)
        proc = subprocess.run([batch["qcar"], "metrics", run_csv, "--params", params_json],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        record.update(status="failed", message="qcar metrics: " + proc.stderr.strip().splitlines()[-1]
                      if proc.stderr.strip() else f"qcar metrics exit {proc.returncode}", metrics={})
    else:
        raw = json.loads(proc.stdout)
        metrics = {name: raw[name] for name in LIMITABLE + ["crest_factor"]}
        # The modes by name; an overdamped mode drops out of qcar's list: then it has none.
        modes = dict(zip(raw["mode_names"], zip(raw["mode_frequencies_hz"], raw["mode_damping_ratios"])))
        body, wheel = modes.get("body", (None, None)), modes.get("wheel hop", (None, None))
        metrics.update(body_mode_hz=body[0], body_damping_ratio=body[1], wheel_hop_hz=wheel[0],
                       wheel_hop_damping_ratio=wheel[1])
        record.update(status="ok", message="", samples=len(rows), metrics=metrics, comfort=raw["comfort"])
    record["seconds"] = time.perf_counter() - start


def _run_native(batch, road, todo):
    """The runs through the `qcar` module's fleet engine: one call for the whole batch, the same
    core and metrics as the FMU engine in this process, the metrics back as arrays."""
    import qcar as native  # the extension module (python/), not this folder's files
    start = time.perf_counter()
    values = np.array([v for _, v in todo], dtype=float).reshape(len(todo), len(batch["names"]))
    res = native.sweep_runs(batch["params"], batch["names"], values, road["time"], road["road_height"],
                            road["road_velocity"], batch.get("actuator_force"))
    columns = {name: res[name].tolist() for name in RECORD_METRICS}
    model, metric_time = res["model_seconds"].tolist(), res["metrics_seconds"].tolist()
    samples = res["samples"].tolist()
    for i, (record, _) in enumerate(todo):
        record.update(status=res["status"][i], message=res["message"][i], samples=samples[i],
                      model_seconds=model[i], metrics_seconds=metric_time[i])
        if record["status"] == "ok":
            # NaN (an overdamped mode) is None in the record, as the FMU engine's missing mode.
            record["metrics"] = {name: (None if math.isnan(columns[name][i]) else columns[name][i])
                                 for name in RECORD_METRICS}
            record["comfort"] = res["comfort"][i]
        else:
            record["metrics"] = {}
    # The call's time beyond the runs (conversions in and out, the records) shared among them.
    conversions = max(0.0, time.perf_counter() - start - sum(model) - sum(metric_time)) / len(todo)
    for i, (record, _) in enumerate(todo):
        record["conversion_seconds"] = conversions
        record["seconds"] = model[i] + metric_time[i] + conversions


_ROADS = {}


def road_command(qcar, road, out_path):
    return [qcar, "road", "--class", road["class"], "--speed", repr(road["speed_mps"]),
            "--duration", repr(road["duration_s"]), "--rate", repr(road["rate_hz"]),
            "--seed", str(road["seed"]), "--out", out_path]


def scenario_road(engine, qcar, road):
    """The scenario's road as arrays `time`, `road_height`, `road_velocity`, and the seconds spent
    making it (0 when this process had it). Made on the worker once per process and scenario
    (deterministic for its seed), so tasks carry a few numbers instead of the samples and a
    restarted worker needs nothing from the dead one: by `qcar.road` in process for the native
    engine, by a `qcar road` process for the FMU engine (the same samples: the CSV's numbers are
    shortest round-trip)."""
    key = (engine, json.dumps(road, sort_keys=True))
    if key in _ROADS:
        return _ROADS[key], 0.0
    start = time.perf_counter()
    if engine == "native":
        import qcar as native
        made = native.road(road["class"], road["speed_mps"], road["duration_s"], road["rate_hz"],
                           seed=road["seed"])
        _ROADS[key] = {name: made[name] for name in ("time", "road_height", "road_velocity")}
    else:
        with tempfile.TemporaryDirectory(prefix="qcar-sweep-road-") as tmp:
            path = os.path.join(tmp, "road.csv")
            proc = subprocess.run(road_command(qcar, road, path), capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"qcar road: {proc.stderr.strip()}")
            _ROADS[key] = fmu_runner.read_road(path)
    return _ROADS[key], time.perf_counter() - start


def _crash_once(marker):
    """Fault injection for the resilience test (--inject-worker-crash): the first task to get here
    kills its worker process, as a segfault or the OOM killer would; every later one runs."""
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, f"{os.getpid()}\n".encode())
    os.close(fd)
    os._exit(17)


# ------------------------------------------------------------------------------ result files

def result_path(out, run_id):
    return os.path.join(out, "runs", f"{run_id}.json")


def write_atomically(path, text):
    """`text` in `path` through a temporary file and a rename: a reader, or a --resume after a
    crash, sees the whole file or none. Not fsync'ed (a few ms a run at thousands of runs): a file
    that a power cut left empty does not parse, and --resume redoes its run."""
    tmp = f"{path}.partial-{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def tool_fingerprint(fmu, qcar, engine="fmu"):
    """sha256 of the FMU and of the qcar binary a result is made with (and of the `qcar` module
    for the native engine): after a rebuild, --resume redoes the runs the old build made instead of
    mixing two builds in one sweep."""
    def sha256(path):
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        return h.hexdigest()
    tools = {"fmu_sha256": sha256(fmu), "qcar_sha256": sha256(qcar)}
    if engine == "native":
        tools["engine"] = "native"
        tools["module_sha256"] = sha256(native_module_path())
    return tools


def native_module_path():
    """The file of the `qcar` extension module; a one-line error if it is not installed."""
    try:
        import qcar as native
    except ImportError as e:
        raise UsageError(f"--engine native needs the qcar module ({e}): build it with "
                         "`.venv/bin/pip install ./python` (scripts/setup.sh does)") from None
    return native.__file__


def existing_result(out, run, tools=None):
    """The stored record of `run` and None, or None and why there is none to reuse: "missing",
    "unreadable" (a file a power cut left empty or cut short: redone) or "rebuilt" (made by
    another build than `tools`: redone). A file of other inputs means another sweep's output."""
    path = result_path(out, run["run_id"])
    if not os.path.exists(path):
        return None, "missing"
    try:
        with open(path) as f:
            record = json.load(f)
    except (OSError, ValueError):
        return None, "unreadable"
    if not isinstance(record, dict):
        return None, "unreadable"
    if record.get("inputs") != run_inputs(run):
        raise UsageError(f"{path} was made with other settings (seed, parameters, road or record): "
                         "resume with the same options, or use another --out")
    if tools is not None and record.get("tools") != tools:
        return None, "rebuilt"
    return record, None


# ------------------------------------------------------------------------------ aggregation

def fleet_percentile(values, q):
    """Linear-interpolated percentile across the fleet, a run without a result counting as the
    worst (+inf): a sweep in which 20 % of the cars failed must not look better than one without."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return float("nan")
    pos = q / 100.0 * (v.size - 1)
    lo, hi = int(math.floor(pos)), int(math.ceil(pos))
    frac = pos - lo
    if frac == 0.0 or v[lo] == v[hi]:
        return float(v[lo])
    if math.isinf(v[hi]):
        return float("inf")
    return float(v[lo] + (v[hi] - v[lo]) * frac)


def crossing_km(kms, curve, limit):
    """First mileage at which `curve` (a percentile against mileage) exceeds `limit`, linearly
    interpolated between the two mileages around it; (km, note)."""
    if curve[0] > limit:
        return 0.0, "exceeded at 0 km"
    for i in range(1, len(kms)):
        if curve[i] > limit:
            if math.isinf(curve[i]):
                return kms[i], "runs without a result at this mileage"
            a, b = curve[i - 1], curve[i]
            return kms[i - 1] + (limit - a) / (b - a) * (kms[i] - kms[i - 1]), ""
    return None, f"not crossed up to {kms[-1]:g} km"


def aggregate(plan, records, kms, limits):
    rows = []
    for run in plan:
        rec = records[run["run_id"]]
        row = {"run_id": run["run_id"], "scenario": run["scenario"], "road_class": run["road"]["class"],
               "speed_mps": run["road"]["speed_mps"], "road_seed": run["road"]["seed"],
               "vehicle": run["vehicle"], "km": run["km"],
               "m_spring": run["rate_multipliers"][0], "m_damper": run["rate_multipliers"][1],
               "m_tire": run["rate_multipliers"][2],
               "k1": run["k"][0], "k2": run["k"][1], "k3": run["k"][2], "status": rec["status"]}
        for name in list(METRICS) + ["crest_factor", "body_damping_ratio", "wheel_hop_damping_ratio"]:
            value = rec["metrics"].get(name)
            row[name] = float("nan") if value is None else float(value)
        row["message"] = rec.get("message", "")
        rows.append(row)

    percentile_rows, crossings = [], []
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        by_km = {km: [] for km in kms}
        for r in rows:
            if r["scenario"] == scenario:
                by_km[r["km"]].append(r)
        curves = {}
        for name in METRICS:
            curves[name] = {q: [] for q in PERCENTILES}
            for km in kms:
                # A run without a result is the worst case for a limitable metric, unknown otherwise.
                values = [r[name] if r["status"] == "ok" and math.isfinite(r[name])
                          else (math.inf if name in LIMITABLE else math.nan) for r in by_km[km]]
                finite = [v for v in values if not math.isnan(v)]
                failed = sum(r["status"] != "ok" for r in by_km[km])
                entry = {"scenario": scenario, "km": km, "metric": name, "vehicles": len(values),
                         "without_result": failed}
                for q in PERCENTILES:
                    p = fleet_percentile(finite, q)
                    entry[f"p{q}"] = p
                    curves[name][q].append(p)
                percentile_rows.append(entry)
        for name, limit in limits:
            for label, q in (("median", 50), ("worst 10 %", 90)):
                km, note = crossing_km(kms, curves[name][q], limit)
                crossings.append({"scenario": scenario, "metric": name, "limit": limit, "fleet": label,
                                  "percentile": q, "km": km, "note": note})
    return rows, percentile_rows, crossings


def write_csv(path, rows):
    tmp = f"{path}.partial"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for row in rows:
            w.writerow({k: (repr(float(v)) if isinstance(v, float) else ("" if v is None else v))
                        for k, v in row.items()})
    os.replace(tmp, path)


def write_parquet(path, rows):
    """results.parquet when pyarrow is installed (optional)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    table = pa.Table.from_pydict({k: [r[k] for r in rows] for k in rows[0]})
    pq.write_table(table, f"{path}.partial")
    os.replace(f"{path}.partial", path)
    return True


def plot(out, scenario, kms, percentile_rows, rows, limits):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    names = list(METRICS)
    by_vehicle = {}
    for r in rows:
        if r["scenario"] == scenario:
            by_vehicle.setdefault(r["vehicle"], {n: [] for n in names})
            for n in names:
                by_vehicle[r["vehicle"]][n].append(r[n])
    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5), sharex=True)
    km_axis = np.array(kms) / 1000.0
    for ax, name in zip(axes.flat, names):
        p = {q: np.array([e[f"p{q}"] for e in percentile_rows if e["scenario"] == scenario and e["metric"] == name])
             for q in PERCENTILES}
        # One collection of every vehicle's line: thousands of vehicles plot in one call.
        ax.add_collection(LineCollection([np.column_stack([km_axis, by_vehicle[v][name]]) for v in by_vehicle],
                                         colors="0.75", linewidths=0.5, zorder=1))
        band = np.isfinite(p[10]) & np.isfinite(p[90])
        ax.fill_between(km_axis, np.where(band, p[10], np.nan), np.where(band, p[90], np.nan),
                        color="tab:blue", alpha=0.25, label="10-90 %", zorder=2)
        ax.plot(km_axis, p[50], color="tab:blue", lw=2, label="median", zorder=3)
        for limit_name, limit in limits:
            if limit_name == name:
                ax.axhline(limit, color="tab:red", ls="--", lw=1.2, label=f"limit {limit:g}")
        ax.set_title(METRICS[name], fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("mileage [1000 km]")
    vehicles = len({r["vehicle"] for r in rows})
    fig.suptitle(f"Service-life sweep, scenario {scenario}: {vehicles} vehicles, percentiles across the fleet "
                 "(grey: single vehicles)")
    fig.tight_layout()
    path = os.path.join(out, "plots", f"{scenario}.png")
    fig.savefig(f"{path}.partial.png", dpi=90)
    plt.close(fig)
    os.replace(f"{path}.partial.png", path)
    return path


def summary_markdown(args, rows, percentile_rows, crossings, stats):
    lines = ["# Service-life sweep", "",
             f"- {args.vehicles} vehicles x {len(args.kms)} mileages (0 to {args.max_km:g} km, step "
             f"{args.step_km:g} km) x {len(args.scenarios)} scenario(s) = {len(rows)} runs; "
             f"{stats['ran']} run now, {stats['reused']} reused from earlier (--resume), "
             f"{stats['seconds']:.1f} s on {stats['cluster']}.",
             f"- Parameter set `{args.params}`; record {args.duration:g} s at {args.rate:g} Hz; seed {args.seed}; "
             f"engine `{args.engine}`.",
             f"- Wear (the paper's L): k_i(tau) = 1 - m_i (1 - k_i,group2) tau / 200 000 km, one multiplier "
             f"m_i per element and vehicle, {args.wear_distribution} with spread {args.spread:g}"
             + (" (median 1, log standard deviation)." if args.wear_distribution == "lognormal"
                else " (uniform on [1 - spread, 1 + spread]).")]
    statuses = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    lines.append("- Run status: " + ", ".join(f"{n} {s}" for s, n in sorted(statuses.items())) + ".")
    lines += ["", "## Limit crossings", "",
              "Mileage at which the fleet's median and its worst 10 % (90th percentile) first exceed each "
              "limit, linearly interpolated between mileages.", "",
              "| scenario | metric | limit | median | worst 10 % |", "|---|---|---|---|---|"]
    for scenario in dict.fromkeys(c["scenario"] for c in crossings):
        for name, limit in args.limits:
            cells = []
            for label in ("median", "worst 10 %"):
                c = next(c for c in crossings if c["scenario"] == scenario and c["metric"] == name
                         and c["fleet"] == label)
                if c["km"] is None or c["note"] == "exceeded at 0 km":
                    cells.append(c["note"])
                else:
                    cells.append(f"{c['km']:,.0f} km" + (f" ({c['note']})" if c["note"] else ""))
            lines.append(f"| {scenario} | {name} | {limit:g} | {cells[0]} | {cells[1]} |")
    lines += ["", "## Fleet at the first and last mileage (10 / 50 / 90 %)", "",
              "| scenario | metric | " + f"{args.kms[0]:g} km | {args.kms[-1]:g} km |", "|---|---|---|---|"]
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        for name in METRICS:
            cells = []
            for km in (args.kms[0], args.kms[-1]):
                e = next(e for e in percentile_rows if e["scenario"] == scenario and e["metric"] == name
                         and e["km"] == km)
                cells.append(" / ".join(f"{e[f'p{q}']:.4g}" for q in PERCENTILES))
            lines.append(f"| {scenario} | {name} | {cells[0]} | {cells[1]} |")
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        lines += ["", "## Runs without a result", ""]
        lines += [f"- `{r['run_id']}`: {r['status']}: {r['message']}" for r in bad[:50]]
        if len(bad) > 50:
            lines.append(f"- ... and {len(bad) - 50} more (results.csv, column status)")
    lines += ["", "## Files", "", "- `results.csv`" + (" and `results.parquet`" if stats["parquet"] else "")
              + ": one row per run.", "- `percentiles.csv`, `crossings.csv`.",
              "- `runs/*.json`: the record of each run (inputs, metrics, worker, seconds).", ""]
    lines += [f"![{s}](plots/{s}.png)" for s in dict.fromkeys(r["scenario"] for r in rows)]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------- driver

class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors in one line too
        raise UsageError(message)


def parse_args(argv):
    parser = _Parser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--out", default=os.path.join(fmu_runner.ROOT, "out", "sweep"), help="output folder")
    parser.add_argument("--vehicles", type=int, default=20, help="fleet size N (default 20)")
    parser.add_argument("--max-km", type=float, default=300_000.0, help="last mileage, at most 400000 (default 300000)")
    parser.add_argument("--step-km", type=float, default=25_000.0, help="mileage step (default 25000)")
    parser.add_argument("--wear-distribution", choices=["lognormal", "uniform"], default="lognormal",
                        help="distribution of each vehicle's wear-rate multipliers (default lognormal)")
    parser.add_argument("--spread", type=float, default=0.25,
                        help="lognormal: log standard deviation; uniform: half width (default 0.25)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the wear draws and the roads (default 1)")
    parser.add_argument("--scenario", action="append", metavar="CLASS:SPEED",
                        help="ISO 8608 road class and speed [m/s], repeatable (default A:30)")
    parser.add_argument("--duration", type=float, default=20.48, help="record length [s] (default 20.48)")
    parser.add_argument("--rate", type=float, default=100.0, help="sampling rate = communication rate [Hz] (default 100)")
    parser.add_argument("--params", default="plausible",
                        help="base parameter set: plausible, paper-table1, or a JSON file over plausible")
    parser.add_argument("--comfort-limit", type=float, default=0.63,
                        help="a_w limit [m/s^2] (default 0.63, the top of ISO 2631-1's 'a little uncomfortable')")
    parser.add_argument("--safety-limit", action="append", metavar="METRIC=VALUE",
                        help="a safety limit, repeatable (default relative_dynamic_tire_load=0.333: at a "
                             "dynamic load of a third of the static one a Gaussian wheel load reaches zero "
                             "about 0.1 %% of the time)")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    parser.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--retries", type=int, default=2, help="Dask retries of a task that raised (default 2)")
    parser.add_argument("--resume", action="store_true", help="keep finished runs in OUT/runs and do only the rest")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--engine", choices=["fmu", "native"], default="native",
                        help="native: the qcar Python module's fleet engine, the Rust core and metrics "
                             "in-process, runs in batches (default); fmu: the FMI 3 FMU in fmpy, then "
                             "`qcar metrics`, run by run (to check the FMU)")
    parser.add_argument("--fmu", default=fmu_runner.FMU, help="the FMI 3 FMU (path as the workers see it)")
    parser.add_argument("--qcar", default=fmu_runner.QCAR, help="the qcar binary (path as the workers see it)")
    parser.add_argument("--inject-worker-crash", metavar="MARKER", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if not math.isfinite(args.max_km) or args.max_km < 0:
        raise UsageError(f"--max-km {args.max_km:g}: must be between 0 and {MAX_KM_OF_LAW:.0f} km")
    if args.max_km > MAX_KM_OF_LAW:
        raise UsageError(f"--max-km {args.max_km:g} is beyond {MAX_KM_OF_LAW:.0f} km, where model.md's wear law ends")
    if not (math.isfinite(args.step_km) and args.step_km > 0):
        raise UsageError(f"--step-km {args.step_km:g}: must be positive")
    if args.vehicles < 1:
        raise UsageError(f"--vehicles {args.vehicles}: need at least one vehicle")
    if not (math.isfinite(args.spread) and args.spread >= 0):
        raise UsageError(f"--spread {args.spread:g}: must be >= 0")
    if args.wear_distribution == "uniform" and args.spread > 1:
        raise UsageError(f"--spread {args.spread:g}: a uniform spread above 1 would make wear rates negative")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration {args.duration:g}: must be positive [s]")
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise UsageError(f"--rate {args.rate:g}: must be positive [Hz]")
    if args.duration * args.rate < 16:
        raise UsageError(f"--duration {args.duration:g} s at --rate {args.rate:g} Hz: fewer than 16 samples")
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: need at least one")
    if args.retries < 0:
        raise UsageError(f"--retries {args.retries}: must be >= 0")
    if not (math.isfinite(args.comfort_limit) and args.comfort_limit > 0):
        raise UsageError(f"--comfort-limit {args.comfort_limit:g}: must be positive [m/s^2]")
    if args.scheduler and "://" not in args.scheduler:
        raise UsageError(f"--scheduler '{args.scheduler}': expected an address like tcp://host:8786")
    args.scenarios = [parse_scenario(s) for s in (args.scenario or ["A:30"])]
    names = [scenario_name(*s) for s in args.scenarios]
    if len(set(names)) != len(names):
        raise UsageError(f"--scenario given twice: {', '.join(names)}")
    args.limits = [("weighted_rms_body_accel", args.comfort_limit)]
    args.limits += [parse_limit(s) for s in (args.safety_limit or ["relative_dynamic_tire_load=0.333"])]
    args.kms = mileages(args.max_km, args.step_km)
    for path, what in ((args.fmu, "FMU"), (args.qcar, "qcar binary")):
        if not os.path.exists(path):
            raise UsageError(f"{what} {path} is missing: run cargo build --release --workspace and "
                             "cargo run --release -p fmu-build first")
    return args


def load_base_params(args):
    base = fmu_runner.parameter_set("plausible", args.fmu)
    if args.params in ("plausible", "paper-table1"):
        return fmu_runner.parameter_set(args.params, args.fmu)
    try:
        with open(args.params) as f:
            overrides = json.load(f)
    except (OSError, ValueError) as e:
        raise UsageError(f"--params {args.params}: not a built-in set (plausible, paper-table1) nor a readable "
                         f"JSON file: {e}") from None
    if not isinstance(overrides, dict):
        raise UsageError(f"--params {args.params}: expected a JSON object of FMI names to numbers")
    unknown = sorted(set(overrides) - set(base))
    if unknown:
        raise UsageError(f"--params {args.params}: unknown parameter(s) {', '.join(unknown)}")
    base.update(overrides)
    return base


def make_roads(args, plan, out):
    """One road per scenario (`qcar road`), shared by every vehicle and mileage so the fleet's
    spread is the wear's alone. Written to OUT/roads for the record (the workers make their own
    copy, `scenario_road`); also checks the road options before anything is submitted."""
    roads = {}
    for run in plan:
        name, road = run["scenario"], run["road"]
        if name in roads:
            continue
        path = os.path.join(out, "roads", f"{name}.csv")
        proc = subprocess.run(road_command(args.qcar, road, path), capture_output=True, text=True)
        if proc.returncode != 0:
            raise UsageError(f"qcar road for scenario {name}: {proc.stderr.strip()}")
        roads[name] = fmu_runner.read_road(path)
    return roads


def connect(args):
    """A Dask client: to the given scheduler, or to a new LocalCluster (one process per worker,
    one thread each: the FMU runs hold the GIL in fmpy's ctypes loop)."""
    from dask.distributed import Client, LocalCluster
    if args.scheduler:
        client = Client(args.scheduler, timeout="20s")
        # The workers unpickle simulate_batch, which needs the shared runner module.
        client.upload_file(fmu_runner.__file__)
        return client, None, f"the cluster at {args.scheduler}"
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    return client, cluster, f"a LocalCluster of {args.workers} worker(s)"


def batches(runs, base_params, args, workers):
    """The Dask tasks of `runs`, each runs of one scenario. The FMU engine: one run per task (a
    run takes a second or so). The native engine: about four tasks per worker, at most 256 runs
    each (a run takes milliseconds, about what Dask spends on a task), so the workers stay evenly
    loaded to the end and a finished batch is stored while the next runs."""
    by_scenario = {}
    for run in runs:
        by_scenario.setdefault(run["scenario"], []).append(run)
    if args.engine == "native":
        size = max(1, min(256, -(-len(runs) // (4 * max(1, workers)))))
    else:
        size = 1
    return [make_batch(group[i:i + size], base_params, args.engine, args.fmu, args.qcar,
                       args.inject_worker_crash)
            for group in by_scenario.values() for i in range(0, len(group), size)]


def run_tasks(client, make_tasks, on_result, total, progress=True, retries=2):
    """Submits the tasks (`make_tasks(workers)`, simulate_batch each), hands each record to
    `on_result` as soon as its task finishes. A worker that dies takes its running task with it;
    the scheduler reschedules it on another worker (up to distributed.scheduler.allowed-failures
    times), and `retries` covers a task that raised."""
    from dask.distributed import as_completed
    workers = max(1, sum(client.nthreads().values()))
    futures = [client.submit(simulate_batch, batch, key=f"runs-{batch['runs'][0][0]}-{len(batch['runs'])}",
                             retries=retries, pure=False)
               for batch in make_tasks(workers)]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="run", file=sys.stderr, mininterval=0.5, smoothing=0.1)
    try:
        for future in as_completed(futures):
            records = future.result()
            for record in records:
                on_result(record)
            future.release()
            if bar is not None:
                bar.update(len(records))
    finally:
        if bar is not None:
            bar.close()


class Phases:
    """Wall time of each phase of a sweep, printed at the end (and read by bench_sweep.py)."""

    def __init__(self):
        self.seconds, self._last = {}, time.perf_counter()

    def done(self, name):
        now = time.perf_counter()
        self.seconds[name] = self.seconds.get(name, 0.0) + now - self._last
        self._last = now

    def line(self):
        return ", ".join(f"{name} {s:.2f} s" for name, s in self.seconds.items())


def main(argv=None):
    started = time.perf_counter()
    phases = Phases()
    args = parse_args(argv)
    base = load_base_params(args)
    plan = build_plan(args, base)
    out = os.path.abspath(args.out)
    runs_dir = os.path.join(out, "runs")
    if os.path.isdir(runs_dir) and os.listdir(runs_dir) and not args.resume:
        raise UsageError(f"{out} already holds a sweep: pass --resume to continue it, or use another --out")
    records = {}
    tools = tool_fingerprint(args.fmu, args.qcar, args.engine)
    redone = {"rebuilt": 0, "unreadable": 0}
    if args.resume and os.path.isdir(runs_dir):
        for run in plan:
            rec, why = existing_result(out, run, tools)
            if rec is not None:
                records[run["run_id"]] = rec
            elif why in redone:
                redone[why] += 1
    for folder in ("runs", "roads", "plots"):
        os.makedirs(os.path.join(out, folder), exist_ok=True)
    phases.done("plan")
    make_roads(args, plan, out)
    phases.done("roads")
    todo = [run for run in plan if run["run_id"] not in records]
    reused = len(records)
    print(f"sweep.py: {len(plan)} runs ({args.vehicles} vehicles x {len(args.kms)} mileages x "
          f"{len(args.scenarios)} scenarios), {reused} already done, {len(todo)} to run"
          + "".join(f" ({n} {what}, redone)" for what, n in (
              ("made by another FMU or qcar build", redone["rebuilt"]),
              ("unreadable (cut short or empty)", redone["unreadable"])) if n), flush=True)

    cluster_name = "no cluster (nothing to run)"
    if todo:
        client, cluster, cluster_name = connect(args)
        phases.done("cluster")
        try:
            by_id = {run["run_id"]: run for run in todo}

            def store(record):
                record["inputs"] = run_inputs(by_id[record["run_id"]])
                record["tools"] = tools
                write_atomically(result_path(out, record["run_id"]), json.dumps(record) + "\n")
                records[record["run_id"]] = record

            run_tasks(client, lambda workers: batches(todo, base, args, workers), store, len(todo),
                      progress=not args.no_progress, retries=args.retries)
            phases.done("runs")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
            phases.done("cluster")

    rows, percentile_rows, crossings = aggregate(plan, records, args.kms, args.limits)
    write_csv(os.path.join(out, "results.csv"), rows)
    parquet = write_parquet(os.path.join(out, "results.parquet"), rows)
    write_csv(os.path.join(out, "percentiles.csv"), percentile_rows)
    write_csv(os.path.join(out, "crossings.csv"), crossings)
    phases.done("results")
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        plot(out, scenario, args.kms, percentile_rows, rows, args.limits)
    phases.done("plots")
    stats = {"ran": len(todo), "reused": reused, "seconds": time.perf_counter() - started,
             "cluster": cluster_name, "parquet": parquet}
    write_atomically(os.path.join(out, "summary.md"), summary_markdown(args, rows, percentile_rows, crossings, stats))
    failed = sum(r["status"] != "ok" for r in rows)
    print(f"sweep.py: done in {stats['seconds']:.1f} s: {len(todo)} run, {reused} reused, {failed} without a "
          f"result -> {out}/summary.md", flush=True)
    print(f"sweep.py: phases: {phases.line()}", flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except UsageError as e:
        print(f"sweep.py: error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("sweep.py: interrupted; finished runs are kept, continue with --resume", file=sys.stderr)
        sys.exit(130)
