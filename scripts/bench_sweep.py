#!/usr/bin/env python3
"""Benchmark of the service-life sweep (scripts/sweep.py) on a Dask LocalCluster, as a user who
sizes a study would measure it: whole sweep.py processes, each engine at two fleet sizes.

- Each engine (`--engine fmu`: the FMU in fmpy and `qcar metrics`; `--engine native`: the `qcar`
  module's fleet engine) runs a small and a large fleet of 5 mileages (20.48 s at 100 Hz on a
  class C road at 20 m/s) on 2 workers: the FMU engine 8 and 88 vehicles (40 and 440 runs), the
  native engine ten times more (440 and 4 440 runs: 440 of its runs take well under a second,
  too short a difference to time). The rate at scale is the extra runs over the extra time, so
  start-up (Python, Dask, the cluster) cancels out; the whole-process times are printed too.
- The split of the native engine's time per run, from the large sweep's run records and its
  phases: the model (the simulation), the metrics, the road synthesis, the conversions (arrays in
  and out, the records), and what is left to Dask and the client (scheduling, transfers, storing
  the records), with the model's own limit on the workers (workers / model time per run).
- A fleet sweep of --fleet vehicles (default 2000, 10 000 runs) with the native engine, as one
  whole process, and --sample of its runs (default 12) redone by the FMU engine: every metric
  within 1e-9 relative.

Not a test: the numbers depend on what else the machine is doing.

    python scripts/bench_sweep.py [--small 8] [--large 88] [--native-scale 10] [--fleet 2000] [--sample 12]
                                  [--engine fmu|native]
"""

import argparse
import glob
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sweep  # noqa: E402

SWEEP = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sweep.py")
MILEAGES = ["--max-km", "200000", "--step-km", "50000"]  # 0, 50 000, ..., 200 000: 5 mileages
COMMON = ["--scenario", "C:20", "--duration", "20.48", "--rate", "100", "--workers", "2", "--no-progress"]


def run_sweep(out, vehicles, engine):
    """One whole sweep.py process: (wall seconds, its phases {name: seconds})."""
    cmd = [sys.executable, SWEEP, "--out", out, "--vehicles", str(vehicles), "--engine", engine,
           *MILEAGES, *COMMON]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"bench_sweep.py: {' '.join(cmd)} failed:\n{proc.stderr.strip()}")
    line = next(x for x in proc.stdout.splitlines() if x.startswith("sweep.py: phases: "))
    phases = {name: float(s) for name, s in re.findall(r"(\w+) ([0-9.]+) s", line)}
    return wall, phases


def records_of(out):
    return [json.load(open(p)) for p in glob.glob(os.path.join(out, "runs", "*.json"))]


def split(records, phases, workers=2):
    """ms per run of each part of the native engine's time, and the model's limit [runs/s]."""
    n = len(records)
    part = {name: 1000 * sum(r.get(key, 0.0) for r in records) / n
            for name, key in (("model", "model_seconds"), ("metrics", "metrics_seconds"),
                              ("road synthesis", "road_seconds"), ("conversions", "conversion_seconds"))}
    task = 1000 * sum(r["seconds"] for r in records) / n
    part["rest of the task"] = task - sum(part.values())
    # What the workers' time in the runs phase holds beyond the tasks: Dask and the client.
    part["Dask and the client"] = max(0.0, 1000 * phases["runs"] * workers / n - task)
    return part, workers / (part["model"] / 1000)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--small", type=int, default=8, help="vehicles of the FMU engine's small fleet (default 8)")
    parser.add_argument("--large", type=int, default=88, help="vehicles of its large fleet (default 88)")
    parser.add_argument("--native-scale", type=int, default=10,
                        help="the native engine's fleets are this many times larger (default 10)")
    parser.add_argument("--fleet", type=int, default=2000, help="vehicles of the fleet sweep (default 2000; 0: none)")
    parser.add_argument("--sample", type=int, default=12, help="runs of the fleet sweep redone by the FMU engine")
    parser.add_argument("--engine", action="append", choices=["fmu", "native"],
                        help="engine(s) measured at two fleet sizes, repeatable (default both)")
    args = parser.parse_args()
    if not 1 <= args.small < args.large or args.fleet < 0 or args.sample < 0 or args.native_scale < 1:
        sys.exit("bench_sweep.py: error: need 1 <= --small < --large, --fleet >= 0, --sample >= 0, "
                 "--native-scale >= 1")
    engines = args.engine or ["fmu", "native"]
    mileages = 5
    print(f"bench_sweep.py: whole sweep.py processes, 2 workers, {mileages} mileages, C:20, 20.48 s at "
          f"100 Hz; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} before the start", flush=True)
    rate = {}
    with tempfile.TemporaryDirectory(prefix="qcar-bench-sweep-") as tmp:
        for engine in engines:
            scale = args.native_scale if engine == "native" else 1
            sizes = (args.small * scale, args.large * scale)
            (small_s, _), (large_s, phases) = (run_sweep(os.path.join(tmp, f"{engine}-{v}"), v, engine)
                                               for v in sizes)
            runs = [v * mileages for v in sizes]
            rate[engine] = (runs[1] - runs[0]) / (large_s - small_s)
            print(f"  {engine}: {runs[0]} runs in {small_s:.2f} s, {runs[1]} runs in {large_s:.2f} s (whole "
                  f"processes; {runs[1] / large_s:.0f} runs/s); at scale {rate[engine]:.0f} runs/s "
                  f"(the {runs[1] - runs[0]} extra runs over the extra time)", flush=True)
            print(f"  {engine}: phases of the {runs[1]}-run sweep: "
                  + ", ".join(f"{k} {v:.2f} s" for k, v in phases.items()), flush=True)
            if engine == "native":
                part, limit = split(records_of(os.path.join(tmp, f"{engine}-{sizes[1]}")), phases)
                total = sum(part.values())
                print("  native: per run " + ", ".join(f"{k} {v:.3f} ms ({v / total:.0%})" for k, v in part.items())
                      + f"; the model's limit on 2 workers {limit:.0f} runs/s, reached "
                      f"{rate[engine] / limit:.0%}", flush=True)
        if len(rate) == 2:
            print(f"  native / fmu at scale: {rate['native'] / rate['fmu']:.1f} x", flush=True)
        if args.fleet:
            fleet(tmp, args.fleet, args.sample, mileages)
    print(f"  load average after: {os.getloadavg()[0]:.2f} (the machine is shared: numbers are noisy)")


def fleet(tmp, vehicles, sample, mileages):
    """The big native sweep, whole process, and a sample of its runs redone by the FMU engine."""
    out = os.path.join(tmp, "fleet")
    wall, phases = run_sweep(out, vehicles, "native")
    runs = vehicles * mileages
    print(f"  fleet: {runs} runs ({vehicles} vehicles x {mileages} mileages, native) in {wall:.2f} s, whole "
          "process; phases " + ", ".join(f"{k} {v:.2f} s" for k, v in phases.items()), flush=True)
    if not sample:
        return
    argv = ["--out", out, "--vehicles", str(vehicles), *MILEAGES, *COMMON]
    opts = sweep.parse_args(argv)
    base = sweep.load_base_params(opts)
    plan = sweep.build_plan(opts, base)
    picked = [plan[round(i * (len(plan) - 1) / max(1, sample - 1))] for i in range(sample)]
    worst = 0.0
    for run in picked:
        fmu = sweep.simulate_batch(sweep.make_batch([run], base, "fmu", opts.fmu, opts.qcar))[0]
        native = json.load(open(sweep.result_path(out, run["run_id"])))
        if fmu["status"] != native["status"]:
            sys.exit(f"bench_sweep.py: {run['run_id']}: fmu {fmu['status']}, native {native['status']}")
        for name, a in fmu["metrics"].items():
            b = native["metrics"][name]
            if a is None or b is None:
                if (a is None) != (b is None):
                    sys.exit(f"bench_sweep.py: {run['run_id']} {name}: fmu {a}, native {b}")
                continue
            worst = max(worst, abs(b - a) / max(abs(a), 1e-300) if a != b else 0.0)
    verdict = "within 1e-9" if worst <= 1e-9 else "NOT within 1e-9"
    print(f"  fleet: {sample} runs redone by the FMU engine: largest relative difference of a metric "
          f"{worst:.1e} ({verdict})", flush=True)
    if not math.isfinite(worst) or worst > 1e-9:
        sys.exit(1)


if __name__ == "__main__":
    main()
