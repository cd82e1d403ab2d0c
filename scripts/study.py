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
import zipfile
from concurrent.futures import ProcessPoolExecutor

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
QCAR = os.path.join(TARGET, "release", "qcar")
FMU = os.path.join(TARGET, "fmu", "QuarterCar-fmi3.fmu")

SPEED = 30.0
ROAD_CLASS = "A"
RATE = 100.0
OUTPUTS = ["body_accel", "wheel_accel", "body_pos", "wheel_pos", "body_vel", "wheel_vel",
           "susp_travel", "tire_compression", "spring_force", "damper_force", "tire_force",
           "susp_force"]
GROUP2 = (0.95, 0.83, 0.70)
GROUP2_KM = 200_000.0


def wear(km):
    """Degradation factors after `km` (the linear law of model.md)."""
    return [1.0 - (1.0 - g) * km / GROUP2_KM for g in GROUP2]


def parameter_set(name):
    """A built-in set as packaged in the FMU's resources (every parameter, FMI names)."""
    with zipfile.ZipFile(FMU) as z:
        return json.loads(z.read(f"resources/{name}.json"))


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


def read_road(path):
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    road = np.zeros(len(data), dtype=[("time", float), ("road_height", float), ("road_velocity", float)])
    for name in road.dtype.names:
        road[name] = data[:, names.index(name)]
    return road


_FMU_CACHE = {}


def _fmu():
    """The FMI 3 FMU's description and unpacked folder, once per process."""
    if not _FMU_CACHE:
        from fmpy import extract, read_model_description
        _FMU_CACHE["md"] = read_model_description(FMU)
        _FMU_CACHE["dir"] = extract(FMU)
    return _FMU_CACHE["md"], _FMU_CACHE["dir"]


def simulate(job):
    """One fmpy Co-Simulation run of the FMI 3 FMU: parameters as start values, the road as input
    (held over each communication step, one step per road sample). A run the FMU stops with an
    error (a diverging state) keeps its samples up to the last good step and reports why."""
    from fmpy.fmi3 import FMU3Slave

    road_path, params, out_path = job
    road = read_road(road_path)
    md, unzipped = _fmu()
    var = {v.name: v for v in md.modelVariables}
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode("utf-8", "replace"))

    start = time.perf_counter()
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=os.path.basename(out_path))
    fmu.instantiate(logMessage=log, loggingOn=False)
    for name, value in params.items():
        v = var[name]
        {"Float64": fmu.setFloat64, "Int32": fmu.setInt32, "Boolean": fmu.setBoolean}[v.type](
            [v.valueReference], [bool(value) if v.type == "Boolean" else value])
    inputs = [var[n].valueReference for n in ("road_height", "road_velocity")]
    outputs = [var[n].valueReference for n in OUTPUTS]
    rows = np.empty((len(road), len(OUTPUTS)))
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64(inputs, [road["road_height"][0], road["road_velocity"][0]])
    fmu.exitInitializationMode()
    rows[0] = fmu.getFloat64(outputs)
    failure = None
    n = len(road)
    for k in range(len(road) - 1):
        t, h = road["time"][k], road["time"][k + 1] - road["time"][k]
        fmu.setFloat64(inputs, [road["road_height"][k], road["road_velocity"][k]])
        try:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception:  # the FMU's error status; its logged message says why
            failure = {"time_s": float(t), "message": messages[-1] if messages else "fmi3DoStep failed"}
            n = k + 1
            break
        rows[k + 1] = fmu.getFloat64(outputs)
    if failure is None:
        fmu.terminate()
    fmu.freeInstance()

    table = np.column_stack([road["time"][:n], road["road_height"][:n], road["road_velocity"][:n], rows[:n]])
    header = ",".join(["time", "road_height", "road_velocity"] + OUTPUTS)
    tmp = out_path + ".partial"
    np.savetxt(tmp, table, delimiter=",", header=header, comments="", fmt="%.17g")
    os.replace(tmp, out_path)
    warnings = [m for m in messages if "cubic" in m]
    return {"seconds": time.perf_counter() - start, "samples": int(n), "failure": failure,
            "warnings": warnings[:1]}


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
                "fmu": os.path.relpath(FMU, ROOT),
                "simulation_s": round(time.perf_counter() - start, 1)}
    with open(os.path.join(args.out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    print(f"study.py: {len(jobs)} fmpy runs in {manifest['simulation_s']} s -> {args.out}")


if __name__ == "__main__":
    main()
