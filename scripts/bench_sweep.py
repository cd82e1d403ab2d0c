#!/usr/bin/env python3
"""Benchmark of the service-life sweep on Dask: runs per second on a LocalCluster of 1 and of 2
workers (same sweep, same tasks as scripts/sweep.py), and the scaling efficiency
rate2 / (2 * rate1). Not a test: the numbers depend on what else the machine is doing.

A serial loop over the same task function in the benchmark's own process is the baseline
(Dask's overhead is the difference to 1 worker). Each cluster is warmed up first (fmpy imported and the FMU unpacked on every worker, not timed),
then the clock runs from the first submit to the last result.

    python scripts/bench_sweep.py [--runs 24] [--duration 20.48] [--repeats 1]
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
    """fmpy imported, the FMU unpacked and the road made on a worker (each once per process)."""
    fmu_runner._unpacked(task["fmu"])
    sweep.scenario_road(task["qcar"], task["inputs"]["road"])
    return os.getpid()


def cpu_seconds():
    """CPU time of a worker process and its finished children (the qcar calls)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def tasks_for(runs, duration):
    """`runs` tasks of a sweep over 4 mileages and one class C road at 20 m/s."""
    vehicles = max(1, -(-runs // 4))
    args = sweep.parse_args(["--vehicles", str(vehicles), "--max-km", "300000", "--step-km", "100000",
                             "--scenario", "C:20", "--duration", repr(duration), "--no-progress"])
    plan = sweep.build_plan(args, sweep.load_base_params(args))[:runs]
    return [{"run_id": run["run_id"], "inputs": sweep.run_inputs(run), "fmu": args.fmu, "qcar": args.qcar,
             "crash_marker": None} for run in plan]


def measure(workers, tasks, repeat):
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        client.run(warm_up, tasks[0])
        rates, cpu_per_run = [], []
        for r in range(repeat):
            # Fresh keys per repeat, so Dask does not hand back the previous results.
            batch = [{**t, "run_id": f"{t['run_id']}-r{r}"} for t in tasks]
            statuses = []
            cpu_before = sum(client.run(cpu_seconds).values())
            start = time.perf_counter()
            sweep.run_tasks(client, batch, lambda rec: statuses.append(rec["status"]), progress=False)
            elapsed = time.perf_counter() - start
            cpu_per_run.append((sum(client.run(cpu_seconds).values()) - cpu_before) / len(batch))
            if statuses.count("ok") != len(batch):
                sys.exit(f"bench_sweep.py: {len(batch) - statuses.count('ok')} runs failed")
            rates.append(len(batch) / elapsed)
        return rates, cpu_per_run


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=24, help="runs per measurement (default 24)")
    parser.add_argument("--duration", type=float, default=20.48, help="record length [s] (default 20.48, at 100 Hz)")
    parser.add_argument("--repeats", type=int, default=1, help="measurements per worker count (default 1)")
    args = parser.parse_args()
    if args.runs < 2 or args.repeats < 1 or args.duration <= 0:
        sys.exit("bench_sweep.py: error: need --runs >= 2, --repeats >= 1 and a positive --duration")
    try:
        tasks = tasks_for(args.runs, args.duration)
    except sweep.UsageError as e:
        sys.exit(f"bench_sweep.py: error: {e}")
    print(f"bench_sweep.py: {len(tasks)} runs of {args.duration:g} s at 100 Hz (FMU via fmpy + qcar metrics), "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} before the start", flush=True)
    # Baseline without Dask: the same task function in this process, one run after another.
    warm_up(tasks[0])
    start = time.perf_counter()
    for task in tasks:
        sweep.simulate_run(task)
    serial = len(tasks) / (time.perf_counter() - start)
    print(f"  no Dask (this process, serial): {serial:.2f} runs/s", flush=True)
    # CPU per run stays put when other processes slow the runs down; runs/s does not.
    best = {}
    for workers in (1, 2):
        rates, cpu = measure(workers, tasks, args.repeats)
        best[workers] = max(rates)
        print(f"  {workers} worker(s): " + ", ".join(f"{r:.2f}" for r in rates) + " runs/s; worker CPU per run "
              + ", ".join(f"{c * 1000:.0f}" for c in cpu) + " ms", flush=True)
    efficiency = best[2] / (2 * best[1])
    print(f"  rate1 = {best[1]:.2f} runs/s, rate2 = {best[2]:.2f} runs/s, speed-up {best[2] / best[1]:.2f}, "
          f"scaling efficiency rate2 / (2 rate1) = {efficiency:.2f}")
    print(f"  load average after: {os.getloadavg()[0]:.2f} (the machine is shared: numbers are noisy)")


if __name__ == "__main__":
    main()
