#!/usr/bin/env python3
"""Benchmark of the service-life sweep on Dask, for both engines of scripts/sweep.py: runs per
second of the FMU engine (fmpy + `qcar metrics`) and of the native engine (the `qcar` module, in
process) on the same runs, each on a LocalCluster of 1 and of 2 workers, the speed-up 2 workers /
1 worker, the native engine's speed-up over the FMU engine, and the share of the native engine's
task time spent in the model itself (the simulation). Not a test: the numbers depend on what else
the machine is doing.

A serial loop over the same task function in the benchmark's own process is the baseline
(Dask's overhead is the difference to 1 worker). Each cluster is warmed up first (fmpy or the
module imported, the FMU unpacked, the road made on every worker, not timed), then the clock runs
from the first submit to the last result.

    python scripts/bench_sweep.py [--runs 48] [--duration 20.48] [--repeats 1] [--engine fmu --engine native]
"""

import argparse
import logging
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fmu_runner  # noqa: E402
import sweep  # noqa: E402


def warm_up(task):
    """The engine loaded and the road made on a worker (each once per process)."""
    if task["engine"] == "native":
        import qcar  # noqa: F401
    else:
        fmu_runner._unpacked(task["fmu"])
    sweep.scenario_road(task["qcar"], task["inputs"]["road"])
    return os.getpid()


def cpu_seconds():
    """CPU time of a worker process and its finished children (the qcar calls)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def tasks_for(runs, duration, engine):
    """`runs` tasks of a sweep over 4 mileages and one class C road at 20 m/s."""
    vehicles = max(1, -(-runs // 4))
    args = sweep.parse_args(["--vehicles", str(vehicles), "--max-km", "300000", "--step-km", "100000",
                             "--scenario", "C:20", "--duration", repr(duration), "--no-progress"])
    plan = sweep.build_plan(args, sweep.load_base_params(args))[:runs]
    return [{"run_id": run["run_id"], "inputs": sweep.run_inputs(run), "fmu": args.fmu, "qcar": args.qcar,
             "engine": engine, "crash_marker": None} for run in plan]


def check(records, count):
    bad = [r for r in records if r["status"] != "ok"]
    if bad or len(records) != count:
        sys.exit(f"bench_sweep.py: {len(bad)} runs failed ({bad[0]['message'] if bad else 'missing runs'})")


def measure(workers, tasks, repeat):
    """Rates (runs/s), worker CPU per run and the records of each repeat."""
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.run(warm_up, tasks[0])
        rates, cpu_per_run, records = [], [], []
        for r in range(repeat):
            # Fresh keys per repeat, so Dask does not hand back the previous results.
            batch = [{**t, "run_id": f"{t['run_id']}-r{r}"} for t in tasks]
            done = []
            cpu_before = sum(client.run(cpu_seconds).values())
            start = time.perf_counter()
            sweep.run_tasks(client, batch, done.append, progress=False)
            elapsed = time.perf_counter() - start
            cpu_per_run.append((sum(client.run(cpu_seconds).values()) - cpu_before) / len(batch))
            check(done, len(batch))
            rates.append(len(batch) / elapsed)
            records += done
        return rates, cpu_per_run, records


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=48, help="runs per measurement (default 48)")
    parser.add_argument("--duration", type=float, default=20.48, help="record length [s] (default 20.48, at 100 Hz)")
    parser.add_argument("--repeats", type=int, default=1, help="measurements per worker count (default 1)")
    parser.add_argument("--engine", action="append", choices=["fmu", "native"],
                        help="engine(s) to measure, repeatable (default both)")
    args = parser.parse_args()
    if args.runs < 2 or args.repeats < 1 or args.duration <= 0:
        sys.exit("bench_sweep.py: error: need --runs >= 2, --repeats >= 1 and a positive --duration")
    engines = args.engine or ["fmu", "native"]
    print(f"bench_sweep.py: {args.runs} runs of {args.duration:g} s at 100 Hz (class C road at 20 m/s), "
          f"engines {', '.join(engines)}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} "
          "before the start", flush=True)
    best = {}
    for engine in engines:
        try:
            tasks = tasks_for(args.runs, args.duration, engine)
            if engine == "native":
                sweep.native_module_path()
        except sweep.UsageError as e:
            sys.exit(f"bench_sweep.py: error: {e}")
        # Baseline without Dask: the same task function in this process, one run after another.
        warm_up(tasks[0])
        start = time.perf_counter()
        serial_records = [sweep.simulate_run(task) for task in tasks]
        serial = len(tasks) / (time.perf_counter() - start)
        check(serial_records, len(tasks))
        print(f"  {engine}: no Dask (this process, serial): {serial:.2f} runs/s", flush=True)
        # CPU per run stays put when other processes slow the runs down; runs/s does not.
        for workers in (1, 2):
            rates, cpu, records = measure(workers, tasks, args.repeats)
            best[engine, workers] = max(rates)
            # A measurement of well under a second is mostly Dask's fixed latencies: shown, so
            # that a 2-worker figure of fast runs is read with its length.
            line = (f"  {engine}: {workers} worker(s): " + ", ".join(f"{r:.2f}" for r in rates)
                    + " runs/s (" + ", ".join(f"{len(tasks) / r:.2f}" for r in rates) + " s)"
                    + "; worker CPU per run " + ", ".join(f"{c * 1000:.1f}" for c in cpu) + " ms")
            if engine == "native":
                model = sum(r["model_seconds"] for r in records)
                task = sum(r["seconds"] for r in records)
                line += f"; model {1000 * model / len(records):.2f} ms of {1000 * task / len(records):.2f} ms " \
                        f"per task ({model / task:.0%})"
            print(line, flush=True)
        print(f"  {engine}: speed-up 2 workers / 1 worker {best[engine, 2] / best[engine, 1]:.2f}, "
              f"scaling efficiency rate2 / (2 rate1) = {best[engine, 2] / (2 * best[engine, 1]):.2f}",
              flush=True)
    if len(engines) == 2:
        for workers in (1, 2):
            print(f"  native / fmu, {workers} worker(s): {best['native', workers] / best['fmu', workers]:.1f} x")
    print(f"  load average after: {os.getloadavg()[0]:.2f} (the machine is shared: numbers are noisy)")


if __name__ == "__main__":
    main()
