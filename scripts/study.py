#!/usr/bin/env python3
"""The paper's study, simulation half: drives the QuarterCar FMU with fmpy.

A new car (group 1) and the same car after 200 000 km (group 2, Table 2) over an ISO 8608 class A
road at 30 m/s, for the `plausible` and `paper-table1` parameter sets and a linear copy of
`plausible`, on the paper's record (1024 points at 0.01 s) and a long record (102 400 points),
plus a mileage sweep 0 to 300 000 km. Writes the runs and a manifest for `qcar study-report`,
which does the analysis (spectra, comfort, figures, report) in Rust.

    python scripts/study.py [--out out/study/runs] [--seed 1] [--short]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from fmu_runner import FMU, OUTPUTS, QCAR, ROOT, parameter_set, read_road, run_fmu, write_run_csv

SPEED = 30.0
ROAD_CLASS = "A"
RATE = 100.0
GROUP2 = (0.95, 0.83, 0.70)
GROUP2_KM = 200_000.0


def wear(km):
    """Degradation factors after `km` (the linear law of model.md)."""
    return [1.0 - (1.0 - g) * km / GROUP2_KM for g in GROUP2]


def linear_copy(plausible):
    """`plausible` made linear about its static equilibrium: tangent spring and tire stiffness,
    the mean damper slope, no quadratic damping and no position term (seed-findings.md)."""
    modes = _modes_json("plausible")
    s0, d0 = modes["equilibrium"]["s0_m"], modes["equilibrium"]["d0_m"]
    p = dict(plausible)
    p["spring.c1"] = p["spring.c1"] + 3.0 * p["spring.c2"] * s0 * s0
    p["spring.c2"] = 0.0
    p["tire.c3"] = p["tire.c3"] + 2.0 * p["tire.c4"] * d0 + 3.0 * p["tire.c5"] * d0 * d0
    p["tire.c4"] = 0.0
    p["tire.c5"] = 0.0
    mean = 0.5 * (p["damper.x2"] + p["damper.x3"])
    p["damper.x2"] = mean
    p["damper.x3"] = mean
    p["damper.x4"] = 0.0
    p["damper.x6"] = 0.0
    return p


def _modes_json(params):
    path = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"qcar-modes-{os.getpid()}.json")
    subprocess.run([QCAR, "modes", "--params", params, "--json", path], check=True,
                   capture_output=True, text=True)
    with open(path) as f:
        data = json.load(f)
    os.remove(path)
    return data


def make_road(out_dir, name, duration, seed):
    path = os.path.join(out_dir, f"road_{name}.csv")
    subprocess.run([QCAR, "road", "--class", ROAD_CLASS, "--speed", str(SPEED), "--duration", str(duration),
                    "--rate", str(RATE), "--seed", str(seed), "--out", path], check=True)
    return {"file": os.path.basename(path), "duration_s": duration, "rate_hz": RATE}


def simulate(job):
    """One fmpy Co-Simulation run (scripts/fmu_runner.py): parameters as start values, the road
    as input held over each step; a run the FMU stops keeps its samples up to the last good step."""
    road_path, params, out_path = job
    road = read_road(road_path)
    start = time.perf_counter()
    rows, failure, messages = run_fmu(road, params, instance_name=os.path.basename(out_path))
    n = len(rows)
    columns = {"road_height": road["road_height"][:n], "road_velocity": road["road_velocity"][:n]}
    columns.update({name: rows[:, i] for i, name in enumerate(OUTPUTS)})
    write_run_csv(out_path, road["time"][:n], columns)
    warnings = [m for m in messages if "cubic" in m]
    return {"seconds": time.perf_counter() - start, "samples": int(n), "failure": failure,
            "warnings": warnings[:1]}


def versions():
    """FMU, FMI and fmpy versions for the report's header."""
    import fmpy
    from fmpy import read_model_description
    md = read_model_description(FMU)
    return {"fmu_version": md.version, "fmi_version": md.fmiVersion, "fmpy_version": fmpy.__version__}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "study", "runs"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--short", action="store_true",
                        help="a quick version for tests: 102.4 s long record, three mileages")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args()
    for path in (QCAR, FMU):
        if not os.path.exists(path):
            sys.exit(f"study.py: {path} is missing: run cargo build --release --workspace and "
                     "cargo run --release -p fmu-build first")
    os.makedirs(args.out, exist_ok=True)

    long_s = 102.4 if args.short else 1024.0
    mileage_s = 20.48 if args.short else 204.8
    kms = [0.0, 150_000.0, 300_000.0] if args.short else [25_000.0 * i for i in range(13)]
    roads = {
        "short": make_road(args.out, "short", 10.24, args.seed),
        "long": make_road(args.out, "long", long_s, args.seed),
        "mileage": make_road(args.out, "mileage", mileage_s, args.seed),
    }
    plausible = parameter_set("plausible")
    sets = {"plausible": plausible, "paper-table1": parameter_set("paper-table1"),
            "linear-copy": linear_copy(plausible)}

    runs, jobs = [], []
    for set_name, base in sets.items():
        for group, k in ((1, [1.0, 1.0, 1.0]), (2, list(GROUP2))):
            for record in ("short", "long"):
                params = dict(base)
                params.update({f"degradation.k{i + 1}": k[i] for i in range(3)})
                run_id = f"{set_name}_g{group}_{record}"
                runs.append({"id": run_id, "set": set_name, "group": group, "record": record,
                             "params": params, "file": f"{run_id}.csv"})
                jobs.append((os.path.join(args.out, roads[record]["file"]), params,
                             os.path.join(args.out, f"{run_id}.csv")))
    mileage_runs = []
    for km in kms:
        k = wear(km)
        params = dict(plausible)
        params.update({f"degradation.k{i + 1}": k[i] for i in range(3)})
        name = f"mileage_{int(km)}.csv"
        mileage_runs.append({"km": km, "k": k, "set": "plausible", "file": name})
        jobs.append((os.path.join(args.out, roads["mileage"]["file"]), params, os.path.join(args.out, name)))

    start = time.perf_counter()
    entries = runs + mileage_runs
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for i, outcome in enumerate(pool.map(simulate, jobs), 1):
            entry = entries[i - 1]
            entry["samples"] = outcome["samples"]
            if outcome["failure"]:
                entry["failure"] = outcome["failure"]
            if outcome["warnings"]:
                entry["warnings"] = outcome["warnings"]
            note = f"  stopped at t = {outcome['failure']['time_s']:.2f} s: {outcome['failure']['message']}" \
                if outcome["failure"] else ""
            print(f"[{i:2d}/{len(jobs)}] {entry['file']}: {outcome['samples']} samples, "
                  f"{outcome['seconds']:.1f} s{note}", flush=True)
    manifest = {"seed": args.seed, "speed_mps": SPEED, "road_class": ROAD_CLASS, "roads": roads,
                "runs": runs, "mileage_runs": mileage_runs,
                "fmu": os.path.relpath(FMU, ROOT), **versions(),
                "simulation_s": round(time.perf_counter() - start, 1)}
    with open(os.path.join(args.out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    print(f"study.py: {len(jobs)} fmpy runs in {manifest['simulation_s']} s -> {args.out}")


if __name__ == "__main__":
    main()
