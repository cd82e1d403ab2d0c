#!/usr/bin/env python3
"""Benchmark of `qcar.simulate` (the Python API) against the simulation that `qcar simulate` runs:
a 120 s road at 1 kHz (class C at 20 m/s, 120 000 samples), the `plausible` car.

- `qcar.simulate`: the whole call from Python, conversions included (the arrays checked and read
  in place, the road series built, the 12 output arrays handed over).
- The in-process simulation: `qcar::model::simulate` alone, the library call the `qcar simulate`
  command makes between reading its CSV and writing its CSV, as the fleet engine times it
  (`qcar.sweep_runs(...)["model_seconds"]`, the same build).
- The `qcar simulate` process on the same road as a CSV, for scale (reading and writing the CSV
  files included).

Each is the best of --repeats calls, the first two interleaved. Not a test: the numbers depend on what else the machine is
doing.

    python scripts/bench_python_api.py [--repeats 7] [--duration 120] [--rate 1000]
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import qcar

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fmu_runner  # noqa: E402


def best(repeats, call):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        value = call()
        times.append(time.perf_counter() - start)
    return min(times), value


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7, help="calls of each, the best kept (default 7)")
    parser.add_argument("--duration", type=float, default=120.0, help="road length [s] (default 120)")
    parser.add_argument("--rate", type=float, default=1000.0, help="sampling rate [Hz] (default 1000)")
    args = parser.parse_args()
    road = qcar.road("C", 20.0, args.duration, args.rate, seed=1)
    t, h, v = road["time"], road["road_height"], road["road_velocity"]
    print(f"bench_python_api.py: {len(t)} samples ({args.duration:g} s at {args.rate:g} Hz), best of "
          f"{args.repeats}; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    # Interleaved, so that both see the same machine; the best of each.
    api, model = math.inf, math.inf
    for _ in range(args.repeats):
        start = time.perf_counter()
        out = qcar.simulate("plausible", t, h, v)
        api = min(api, time.perf_counter() - start)
        assert len(out["body_accel"]) == len(t)
        del out
        model = min(model, qcar.sweep_runs("plausible", [], np.empty((1, 0)), t, h, v)["model_seconds"][0])
    with tempfile.TemporaryDirectory(prefix="qcar-bench-api-") as tmp:
        road_csv, out_csv = os.path.join(tmp, "road.csv"), os.path.join(tmp, "out.csv")
        with open(road_csv, "w") as f:
            f.write("time,road_height,road_velocity\n")
            f.writelines(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), h.tolist(), v.tolist()))
        cmd = [fmu_runner.QCAR, "simulate", "--params", "plausible", "--road", road_csv, "--out", out_csv]
        process, _ = best(args.repeats, lambda: subprocess.run(cmd, check=True, capture_output=True))
    print(f"  qcar.simulate, conversions included: {api * 1000:.1f} ms", flush=True)
    print(f"  qcar::model::simulate in process (what `qcar simulate` runs): {model * 1000:.1f} ms", flush=True)
    print(f"  qcar.simulate / in-process simulation: {api / model:.3f} (target 1.2 at most)", flush=True)
    print(f"  the `qcar simulate` process, CSV in and out: {process * 1000:.1f} ms "
          f"({process / api:.1f} x qcar.simulate)", flush=True)
    print(json.dumps({"samples": len(t), "api_s": api, "model_s": model, "process_s": process}))


if __name__ == "__main__":
    main()
