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

Two engines run each vehicle. `--engine fmu` (default): the FMU, stepped by fmpy, then `qcar metrics`
on the run's CSV. `--engine native`: the Python module `qcar` (python/, built with maturin), the same
Rust simulator and ride metrics in the worker's process, without the FMU's per-step calls, the CSV
or the subprocess; the results are the same to rounding (tests/python/test_sweep.py holds them to
1e-9). Each run's ride metrics come from the project's Rust numerics. Results: one JSON
file per run under OUT/runs (written as each run finishes, atomically, so --resume skips it;
a run made by another build of the FMU or qcar, told by their sha256, is redone),
then OUT/results.csv (and .parquet if pyarrow is there), percentiles.csv (10/50/90 % across the
fleet per scenario and mileage), crossings.csv (mileage at which the median and the worst 10 %
cross each limit), plots (OUT/plots/<scenario>.png) and summary.md.

    python scripts/sweep.py --vehicles 20 --max-km 300000 --step-km 25000 --scenario A:30 --scenario C:20
    python scripts/sweep.py ... --scheduler tcp://host:8786     # an existing Dask cluster
    python scripts/sweep.py ... --resume                        # continue an interrupted sweep
    python scripts/sweep.py ... --engine native                 # the in-process Rust engine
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


# ------------------------------------------------------------------------------- one run (task)

def simulate_run(task):
    """One run, on a Dask worker: the FMU over the road, then `qcar metrics` on the result.
    Returns the result record (status ok, diverged, failed or worn_out); never raises for what the
    model does, only for a broken installation."""
    if task.get("crash_marker"):
        _crash_once(task["crash_marker"])
    start = time.perf_counter()
    record = {"run_id": task["run_id"], "inputs": task["inputs"], "worker": socket.gethostname() + f":{os.getpid()}"}
    k = [task["inputs"]["params"][f"degradation.k{i}"] for i in (1, 2, 3)]
    worn = [f"k{i + 1} = {v:.4g}" for i, v in enumerate(k) if v <= 0.0]
    if worn:
        record.update(status="worn_out", message=f"{', '.join(worn)} <= 0: the element has no stiffness "
                      "or damping left at this wear rate; not simulated", metrics={})
        return _finish(record, start)
    road = scenario_road(task["qcar"], task["inputs"]["road"])
    if task.get("engine", "fmu") == "native":
        return _run_native(task, record, road, start)
    outputs = ["body_accel", "susp_travel", "tire_force"]
    rows, failure, _ = fmu_runner.run_fmu(road, task["inputs"]["params"], outputs=outputs,
                                          fmu_path=task["fmu"], instance_name=task["run_id"])
    if failure is not None:
        status = "failed" if len(rows) == 0 else "diverged"
        record.update(status=status, message=f"t = {failure['time_s']:.3f} s: {failure['message']}",
                      samples=len(rows), metrics={})
        return _finish(record, start)
    with tempfile.TemporaryDirectory(prefix="qcar-sweep-") as tmp:
        run_csv = os.path.join(tmp, "run.csv")
        params_json = os.path.join(tmp, "params.json")
        fmu_runner.write_run_csv(run_csv, road["time"], dict(zip(outputs, rows.T)))
        with open(params_json, "w") as f:
            json.dump(task["inputs"]["params"], f)
        proc = subprocess.run([task["qcar"], "metrics", run_csv, "--params", params_json],
                              capture_output=True, text=True)
    if proc.returncode != 0:
        record.update(status="failed", message="qcar metrics: " + proc.stderr.strip().splitlines()[-1]
                      if proc.stderr.strip() else f"qcar metrics exit {proc.returncode}", metrics={})
        return _finish(record, start)
    return _record_metrics(record, json.loads(proc.stdout), len(rows), start)


def _run_native(task, record, road, start):
    """The run through the `qcar` module: the same core and metrics in this process."""
    import qcar as native  # the extension module (python/), not this folder's files
    result = native.run_metrics(task["inputs"]["params"], *_road_columns(task["inputs"]["road"], road))
    record["model_seconds"] = result["model_seconds"]
    if result["status"] != "ok":
        record.update(status=result["status"], message=result["message"], samples=result["samples"],
                      metrics={})
        return _finish(record, start)
    return _record_metrics(record, result["metrics"], result["samples"], start)


_ROAD_COLUMNS = {}


def _road_columns(spec, road):
    """The road's time, height and velocity as the lists the module takes, converted once per
    process and road (every run of a scenario has the same road)."""
    key = json.dumps(spec, sort_keys=True)
    if key not in _ROAD_COLUMNS:
        _ROAD_COLUMNS[key] = tuple(road[c].tolist() for c in ("time", "road_height", "road_velocity"))
    return _ROAD_COLUMNS[key]


def _record_metrics(record, raw, samples, start):
    """The record of a run that has metrics (`raw`: the JSON of `qcar metrics`)."""
    metrics = {name: raw[name] for name in LIMITABLE}
    metrics["crest_factor"] = raw["crest_factor"]
    freqs, zetas = raw["mode_frequencies_hz"], raw["mode_damping_ratios"]
    # An overdamped mode drops out of qcar's list: then the frequency is not a number.
    metrics["body_mode_hz"] = freqs[0] if len(freqs) > 0 else None
    metrics["wheel_hop_hz"] = freqs[1] if len(freqs) > 1 else None
    metrics["body_damping_ratio"] = zetas[0] if len(zetas) > 0 else None
    metrics["wheel_hop_damping_ratio"] = zetas[1] if len(zetas) > 1 else None
    record.update(status="ok", message="", samples=samples, metrics=metrics, comfort=raw["comfort"])
    return _finish(record, start)


_ROADS = {}


def road_command(qcar, road, out_path):
    return [qcar, "road", "--class", road["class"], "--speed", repr(road["speed_mps"]),
            "--duration", repr(road["duration_s"]), "--rate", repr(road["rate_hz"]),
            "--seed", str(road["seed"]), "--out", out_path]


def scenario_road(qcar, road):
    """The scenario's road, made on the worker by `qcar road` (deterministic for its seed) once per
    process: tasks carry a few numbers instead of the samples, so a fleet of thousands of runs
    does not fill the scheduler's memory with copies of the same road, and a restarted worker
    needs nothing from the dead one."""
    key = json.dumps(road, sort_keys=True)
    if key not in _ROADS:
        with tempfile.TemporaryDirectory(prefix="qcar-sweep-road-") as tmp:
            path = os.path.join(tmp, "road.csv")
            proc = subprocess.run(road_command(qcar, road, path), capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"qcar road: {proc.stderr.strip()}")
            _ROADS[key] = fmu_runner.read_road(path)
    return _ROADS[key]


def _finish(record, start):
    record["seconds"] = round(time.perf_counter() - start, 4)
    return record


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
    tmp = f"{path}.partial-{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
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
    """The stored record of `run`, or None (missing, or made by another build than `tools`); a file
    of other inputs means another sweep's output."""
    path = result_path(out, run["run_id"])
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            record = json.load(f)
    except (OSError, ValueError):
        return None  # unreadable (cannot happen with atomic writes, but then just redo it)
    if record.get("inputs") != run_inputs(run):
        raise UsageError(f"{path} was made with other settings (seed, parameters, road or record): "
                         "resume with the same options, or use another --out")
    if tools is not None and record.get("tools") != tools:
        return None
    return record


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
        by_km = {km: [r for r in rows if r["scenario"] == scenario and r["km"] == km] for km in kms}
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

    names = list(METRICS)
    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5), sharex=True)
    km_axis = np.array(kms) / 1000.0
    for ax, name in zip(axes.flat, names):
        p = {q: np.array([e[f"p{q}"] for e in percentile_rows if e["scenario"] == scenario and e["metric"] == name])
             for q in PERCENTILES}
        for v in sorted({r["vehicle"] for r in rows if r["scenario"] == scenario}):
            ys = [r[name] for r in rows if r["scenario"] == scenario and r["vehicle"] == v]
            ax.plot(km_axis, ys, color="0.75", lw=0.5, zorder=1)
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
    parser.add_argument("--engine", choices=["fmu", "native"], default="fmu",
                        help="fmu: the FMI 3 FMU in fmpy, then `qcar metrics` (default); native: the qcar "
                             "Python module, the same Rust core and metrics in-process")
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
        # The workers unpickle simulate_run, which needs the shared runner module.
        client.upload_file(fmu_runner.__file__)
        return client, None, f"the cluster at {args.scheduler}"
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    return client, cluster, f"a LocalCluster of {args.workers} worker(s)"


def simulate_batch(tasks):
    """Several runs in one Dask task (the native engine: a run takes milliseconds, about what
    Dask spends on a task)."""
    return [simulate_run(task) for task in tasks]


def batches(tasks, workers):
    """`tasks` in batches: one run per task for the FMU engine; for the native engine about four
    batches per worker (at most 32 runs each), so the workers stay evenly loaded to the end."""
    if not tasks or tasks[0].get("engine", "fmu") != "native":
        return [[task] for task in tasks]
    size = max(1, min(32, -(-len(tasks) // (4 * max(1, workers)))))
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


def run_tasks(client, tasks, on_result, progress=True, retries=2):
    """Submits `tasks` (simulate_run, in batches for the native engine), hands each record to
    `on_result` as soon as its task finishes. A worker that dies takes its running task with it;
    the scheduler reschedules it on another worker (up to distributed.scheduler.allowed-failures
    times), and `retries` covers a task that raised."""
    from dask.distributed import as_completed
    workers = max(1, sum(client.nthreads().values()))
    futures = [client.submit(simulate_batch, batch, key=f"runs-{batch[0]['run_id']}-{len(batch)}",
                             retries=retries, pure=False)
               for batch in batches(tasks, workers)]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), unit="run", file=sys.stderr, mininterval=0.5, smoothing=0.1)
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


def main(argv=None):
    started = time.perf_counter()
    args = parse_args(argv)
    base = load_base_params(args)
    plan = build_plan(args, base)
    out = os.path.abspath(args.out)
    runs_dir = os.path.join(out, "runs")
    if os.path.isdir(runs_dir) and os.listdir(runs_dir) and not args.resume:
        raise UsageError(f"{out} already holds a sweep: pass --resume to continue it, or use another --out")
    records = {}
    tools = tool_fingerprint(args.fmu, args.qcar, args.engine)
    rebuilt = 0
    if args.resume and os.path.isdir(runs_dir):
        for run in plan:
            rec = existing_result(out, run, tools)
            if rec is not None:
                records[run["run_id"]] = rec
            elif os.path.exists(result_path(out, run["run_id"])):
                rebuilt += 1
    for folder in ("runs", "roads", "plots"):
        os.makedirs(os.path.join(out, folder), exist_ok=True)
    make_roads(args, plan, out)
    todo = [run for run in plan if run["run_id"] not in records]
    reused = len(records)
    print(f"sweep.py: {len(plan)} runs ({args.vehicles} vehicles x {len(args.kms)} mileages x "
          f"{len(args.scenarios)} scenarios), {reused} already done, {len(todo)} to run"
          + (f" ({rebuilt} made by another FMU or qcar build, redone)" if rebuilt else ""), flush=True)

    cluster_name = "no cluster (nothing to run)"
    if todo:
        client, cluster, cluster_name = connect(args)
        try:
            tasks = [{"run_id": run["run_id"], "inputs": run_inputs(run), "fmu": args.fmu, "qcar": args.qcar,
                      "engine": args.engine, "crash_marker": args.inject_worker_crash}
                     for run in todo]

            def store(record):
                record["tools"] = tools
                write_atomically(result_path(out, record["run_id"]), json.dumps(record, indent=1) + "\n")
                records[record["run_id"]] = record

            run_tasks(client, tasks, store, progress=not args.no_progress, retries=args.retries)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    rows, percentile_rows, crossings = aggregate(plan, records, args.kms, args.limits)
    write_csv(os.path.join(out, "results.csv"), rows)
    parquet = write_parquet(os.path.join(out, "results.parquet"), rows)
    write_csv(os.path.join(out, "percentiles.csv"), percentile_rows)
    write_csv(os.path.join(out, "crossings.csv"), crossings)
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        plot(out, scenario, args.kms, percentile_rows, rows, args.limits)
    stats = {"ran": len(todo), "reused": reused, "seconds": time.perf_counter() - started,
             "cluster": cluster_name, "parquet": parquet}
    write_atomically(os.path.join(out, "summary.md"), summary_markdown(args, rows, percentile_rows, crossings, stats))
    failed = sum(r["status"] != "ok" for r in rows)
    print(f"sweep.py: done in {stats['seconds']:.1f} s: {len(todo)} run, {reused} reused, {failed} without a "
          f"result -> {out}/summary.md", flush=True)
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
