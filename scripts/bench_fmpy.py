#!/usr/bin/env python3
"""Times a 20 s quarter-car simulation through fmpy (Co-Simulation, 1 ms communication steps, the
1 kHz multisine road as input) for both FMUs, against what the model itself costs, all measured in
this one run:

  model       one doStep(0, 20 s): 20 000 RK4 substeps inside the FMU, no importer in the loop
  native      `qcar simulate` on the same road (process start, CSV in and out included)
  doStep      20 000 fmpy doStep calls of 1 ms, nothing else (fmpy's per-call overhead)
  set+step+get  the loop an importer writes by hand with fmpy's wrappers (one input, 12 outputs)
  simulate_fmu  fmpy's own loop (input interpolation, recorder; extraction and instantiation
              timed separately)

fmpy ships no Reference FMU, so its per-step overhead is measured on our FMU: (doStep loop -
model) / steps. Not a test; run it after `bash scripts/test.sh` (or fmu-build and
`cargo build --release`):

  .venv/bin/python scripts/bench_fmpy.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path


REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "python"))

from conftest import DT, FMU_PATHS, OUTPUTS, QCAR_BIN, Slave, make_road, unzip, write_road_csv  # noqa: E402

from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.simulation import instantiate_fmu  # noqa: E402

DURATION = 20.0


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bench_version(version, road, unzipdir, repeat):
    q = road["road_height"]
    steps = len(q) - 1
    md = read_model_description(str(unzipdir))
    out = {}

    def model_only():
        s = Slave(unzipdir, logging_on=False)
        s.initialize({}, road_height=0.01)
        t = time.perf_counter()
        s.do_step(0.0, DURATION)
        out.setdefault("_model", []).append(time.perf_counter() - t)
        s.free()

    for _ in range(repeat):
        model_only()
    out["model"] = min(out.pop("_model"))

    s = Slave(unzipdir, logging_on=False)
    s.initialize({}, road_height=0.0)

    def dostep_loop():
        for k in range(steps):
            s.do_step(k * DT, DT)

    def reset():
        s.reset()
        s.initialize({}, road_height=0.0)

    times = []
    for _ in range(repeat):
        reset()
        t = time.perf_counter()
        dostep_loop()
        times.append(time.perf_counter() - t)
    out["doStep"] = min(times)

    times = []
    for _ in range(repeat):
        reset()
        t = time.perf_counter()
        s.run(q)
        times.append(time.perf_counter() - t)
    out["set+step+get"] = min(times)
    s.free()

    def instantiate_only():
        fmu = instantiate_fmu(str(unzipdir), md, "CoSimulation")
        fmu.freeInstance()

    out["instantiate"] = best(instantiate_only, repeat)

    def sim(path=unzipdir, **kw):
        # fmpy prints a warning for each input the road leaves out (road_velocity, actuator_force)
        with contextlib.redirect_stdout(io.StringIO()):
            simulate_fmu(str(path), fmi_type="CoSimulation", input=road, output=OUTPUTS, output_interval=DT,
                         stop_time=DURATION, **kw)

    out["simulate_fmu"] = best(lambda: sim(model_description=md), repeat)
    out["simulate_fmu (zip)"] = best(lambda: sim(FMU_PATHS[version]), 1)
    return steps, out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the best time counts (default 3)")
    args = ap.parse_args()

    for v, p in FMU_PATHS.items():
        if not p.exists():
            sys.exit(f"{p} is missing: run `cargo run --release -p fmu-build` first")
    road = make_road(DURATION)

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        native = None
        if QCAR_BIN.exists():
            write_road_csv(tmp / "road.csv", road)
            cmd = [str(QCAR_BIN), "simulate", "--params", "plausible", "--road", str(tmp / "road.csv"),
                   "--out", str(tmp / "out.csv")]
            native = best(lambda: subprocess.run(cmd, check=True, capture_output=True), args.repeat)

        print(f"20 s quarter car, 1 ms communication steps ({int(DURATION / DT)} steps), best of {args.repeat}")
        print(f"python {sys.version.split()[0]}, fmpy {__import__('fmpy').__version__}")
        if native is not None:
            print(f"native `qcar simulate` (process, CSV in/out): {native * 1e3:8.1f} ms")
        for version in FMU_PATHS:
            steps, r = bench_version(version, road, unzip(FMU_PATHS[version], tmp / version), args.repeat)
            model = r["model"]
            overhead = (r["doStep"] - model) / steps
            print(f"\n{version}:")
            print(f"  model only, one doStep of 20 s : {model * 1e3:8.2f} ms  ({model / steps * 1e9:7.1f} ns/step)")
            for key in ("doStep", "set+step+get", "simulate_fmu"):
                t = r[key]
                print(f"  {key:<31}: {t * 1e3:8.1f} ms  ({t / steps * 1e6:6.2f} us/step, {t / model:7.1f} x model)")
            print(f"  simulate_fmu from the .fmu     : {r['simulate_fmu (zip)'] * 1e3:8.1f} ms (incl. unzip)")
            print(f"  instantiate + free             : {r['instantiate'] * 1e3:8.2f} ms")
            print(f"  fmpy overhead per doStep call  : {overhead * 1e6:6.2f} us = {overhead / (model / steps):6.1f} x the model step")
            print(f"  simulate_fmu / doStep loop     : {r['simulate_fmu'] / r['doStep']:6.2f}")
            if native is not None:
                print(f"  simulate_fmu / native          : {r['simulate_fmu'] / native:6.2f}")


if __name__ == "__main__":
    main()
