#!/usr/bin/env python3
"""Benchmark of `qcar diagnose` on recordings with concealed effects (issue 4).

Generates every case of `scripts/truth.py` (the independent truth generator), runs

    target/release/qcar diagnose REC --baseline baseline.json --out DIR

on each, and scores the diagnosis against the truth:
- named: the set of library effects found equals the truth's (controls: none; the out-of-library
  case: no library effect, and `unexplained` or a finding outside the library);
- main parameter (as diagnosis.md names it) within 20 % of the truth;
- validation NRMSE of body_accel against the recording, baseline vs improved, and their ratio;
- the models' validation error against the true motion (the generator's noise-free signals), the
  model's own error that the recording's noise hides, and its ratio (target <= 0.5 where a library
  effect is present: "validation error at least halved");
- false positives on the controls (target: none);
- runtime of `qcar diagnose` per case (target: a 120 s recording at 200 Hz in under 30 s).

Prints a Markdown table (for the README) and writes it to out/bench/diagnosis.md, with the raw
scores in out/bench/diagnosis.json. Generated cases are cached in out/bench/cases/NAME/ and reused
while truth.py, the seed, duration and rate are unchanged; --rescore scores the diagnoses already
there without running qcar. Exits 0 even when targets are missed (it
is a benchmark) and lists the missed targets.

    .venv/bin/python scripts/bench_diagnosis.py [--cases a,b] [--seed 1] [--duration 120] [--rate 200]
        [--out out/bench] [--qcar target/release/qcar] [--regenerate] [--rescore] [--jobs 1]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import truth  # noqa: E402

TARGET_DIR = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
QCAR = (TARGET_DIR if TARGET_DIR.is_absolute() else REPO / TARGET_DIR) / "release" / "qcar"

PARAM_TOLERANCE = 0.20   # main parameter within 20 %
NRMSE_RATIO_TARGET = 0.5  # validation error at least halved
RUNTIME_TARGET_S = 30.0   # for a 120 s recording at 200 Hz


# ------------------------------------------------------------------------------ generation

def _case_key(name, seed, duration, rate):
    """What a cached case depends on: the generator's source and its arguments."""
    source = (REPO / "scripts" / "truth.py").read_bytes()
    h = hashlib.sha256(source)
    h.update(json.dumps([name, seed, duration, rate]).encode())
    return h.hexdigest()


def ensure_case(name, root: Path, seed, duration, rate, regenerate=False):
    """Generates case `name` into root/name unless an up-to-date copy is there; returns its dir
    and whether it was generated now."""
    d = root / name
    key = _case_key(name, seed, duration, rate)
    stamp = d / ".key"
    if not regenerate and stamp.exists() and stamp.read_text() == key and (d / "truth.json").exists():
        return d, False
    truth.generate(name, d, seed=seed, duration=duration, rate=rate)
    stamp.write_text(key)
    return d, True


def _generate_one(args):
    name, root, seed, duration, rate, regenerate = args
    t = time.perf_counter()
    d, fresh = ensure_case(name, Path(root), seed, duration, rate, regenerate)
    return name, str(d), fresh, time.perf_counter() - t


# ------------------------------------------------------------------------------- diagnosis

def qcar_has_diagnose(qcar: Path) -> bool:
    if not qcar.exists():
        return False
    proc = subprocess.run([str(qcar), "diagnose", "--help"], capture_output=True, text=True)
    return proc.returncode == 0


def run_diagnose(qcar: Path, case_dir: Path, timeout=900):
    """Runs `qcar diagnose` on one case; returns (diagnosis dict or None, improved parameters or None,
    seconds, error text). The runtime is kept beside the diagnosis for --rescore."""
    out = case_dir / "diagnosis"
    cmd = [str(qcar), "diagnose", str(case_dir / "recording.csv"), "--baseline", str(case_dir / "baseline.json"),
           "--out", str(out)]
    t = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, None, time.perf_counter() - t, f"timed out after {timeout} s"
    seconds = time.perf_counter() - t
    if proc.returncode != 0:
        return None, None, seconds, f"exit {proc.returncode}: {(proc.stderr or proc.stdout).strip()[:300]}"
    (out / "bench_runtime.json").write_text(json.dumps({"seconds": seconds}) + "\n")
    return read_diagnosis(case_dir)


def read_diagnosis(case_dir: Path):
    """An existing diagnosis of a case (for --rescore): (diagnosis, improved, seconds, error)."""
    out = case_dir / "diagnosis"
    try:
        diag = json.loads((out / "diagnosis.json").read_text())
    except (OSError, ValueError) as e:
        return None, None, 0.0, f"no readable diagnosis.json: {e}"
    try:
        improved = json.loads((out / "improved.json").read_text())
    except (OSError, ValueError):
        improved = None
    try:
        seconds = json.loads((out / "bench_runtime.json").read_text())["seconds"]
    except (OSError, ValueError, KeyError):
        seconds = float("nan")
    return diag, improved, seconds, ""


# --------------------------------------------------------------------------------- scoring

def score(tr: dict, diag: dict | None, improved: dict | None, seconds: float, error: str,
          case_dir: Path | None = None) -> dict:
    """Scores one diagnosis against its truth (see the module docstring)."""
    expected = set(tr["expected"]["effects"])
    out_of_library = tr["out_of_library"]
    kind = "control" if not expected and not out_of_library else ("outside" if out_of_library else "effect")
    row = {"case": tr["case"], "kind": kind, "expected": sorted(expected), "seconds": seconds, "error": error,
           "effect_nrmse": tr["diagnostics"].get("effect_nrmse_validation", {}).get("body_accel"),
           "sensor_nrmse": tr["diagnostics"]["sensor_nrmse_validation"]["body_accel"],
           "truth_k": [tr["params"][f"degradation.k{i}"] for i in (1, 2, 3)]}
    if diag is None:
        row.update(found=None, named=False, verdict="no diagnosis")
        return row
    findings = diag.get("findings") or []
    found = [f.get("effect") for f in findings]
    library_found = {e for e in found if e in truth.LIBRARY}
    other_found = [e for e in found if e not in truth.LIBRARY]
    unexplained = bool(diag.get("unexplained"))
    row.update(found=found, unexplained=unexplained)
    if kind == "control":
        row["named"] = not found
        row["verdict"] = "clean" if not found else "false positive: " + ", ".join(found)
    elif kind == "outside":
        row["named"] = not library_found and (unexplained or bool(other_found))
        if library_found:
            row["verdict"] = "misattributed to " + ", ".join(sorted(library_found))
        elif row["named"]:
            row["verdict"] = "flagged" + (" (" + ", ".join(other_found) + ")" if other_found else " unexplained")
        else:
            row["verdict"] = "missed"
    else:
        row["named"] = library_found == expected
        missing, extra = expected - library_found, library_found - expected
        row["verdict"] = "found" if row["named"] else "; ".join(
            ([f"missed {', '.join(sorted(missing))}"] if missing else []) +
            ([f"extra {', '.join(sorted(extra))}"] if extra else []))
    # main parameters
    estimates = {}
    for f in findings:
        estimates.update(f.get("parameters") or {})
    params = []
    for effect in sorted(expected):
        name = truth.MAIN_PARAMETER[effect]
        if name is None:
            continue
        true = tr["expected"]["main"][name]
        est = estimates.get(name)
        rel = None if est is None else abs(est - true) / abs(true)
        params.append({"name": name, "true": true, "estimate": est, "rel_error": rel, "main": True,
                       "ok": rel is not None and rel <= PARAM_TOLERANCE})
        if effect == "bump_stop":  # reported beside the gap, not scored (the contract's main is the gap)
            true = tr["expected"]["main"]["bump_stop.stiffness"]
            est = estimates.get("bump_stop.stiffness")
            params.append({"name": "bump_stop.stiffness", "true": true, "estimate": est, "main": False,
                           "rel_error": None if est is None else abs(est - true) / abs(true), "ok": None})
    row["params"] = params
    # wear of the final model (improved.json); the degradation stage's own estimate comes before the
    # findings and may absorb part of an effect (a payload looks like a softer spring at first)
    deg = diag.get("degradation") or {}
    row["wear_stage_k"] = [deg.get(f"k{i}") for i in (1, 2, 3)]
    row["estimated_k"] = ([improved.get(f"degradation.k{i}") for i in (1, 2, 3)] if improved
                          else row["wear_stage_k"])
    base = ((diag.get("baseline") or {}).get("validation_nrmse") or {}).get("body_accel")
    final = ((diag.get("improved") or {}).get("validation_nrmse") or {}).get("body_accel")
    row["nrmse_baseline"], row["nrmse_improved"] = base, final
    row["nrmse_ratio"] = final / base if base and final is not None else None
    # the best ratio a perfect model could show: sensor noise and gain error remain
    row["ratio_floor"] = row["sensor_nrmse"] / base if base else None
    row.update(model_error(case_dir))
    return row


def model_error(case_dir: Path | None) -> dict:
    """The models' error against the true motion (not the noisy recording) on the validation
    segment: rms(simulated - true) / rms(true) of body_accel, from the diagnosis' signals.csv and
    the generator's true_signals.npz. The truth is taken as a perfect sensor behind the same
    anti-alias filter sees it (the road channel went through that filter too, so the simulation
    driven by it is filtered alike). Sensor noise, bias and gain error drop out; what remains is
    the model's own error (and the road sensor's noise, which every model shares)."""
    if case_dir is None:
        return {}
    try:
        true = np.load(case_dir / "true_signals.npz")
        sig = np.genfromtxt(case_dir / "diagnosis" / "signals.csv", delimiter=",", names=True,
                            dtype=None, encoding="utf-8", deletechars="")
    except (OSError, ValueError):
        return {}
    if len(sig) != len(true["time"]):
        return {}
    val = sig["segment"] == "validation"
    ref = true["body_accel_filtered"][val]
    scale = float(np.sqrt(np.mean(ref**2)))
    out = {}
    for model in ("baseline", "wear", "improved"):
        err = sig[f"body_accel.{model}"][val] - ref
        out[f"model_error_{model}"] = float(np.sqrt(np.mean(err**2))) / scale
    b, i = out["model_error_baseline"], out["model_error_improved"]
    out["model_error_ratio"] = i / b if b > 0 else None
    return out


def missed_targets(rows, duration, rate):
    missed = []
    for r in rows:
        if r["error"]:
            missed.append(f"{r['case']}: no diagnosis ({r['error']})")
            continue
        if r["kind"] == "control" and not r["named"]:
            missed.append(f"{r['case']}: control not clean ({r['verdict']})")
        if r["kind"] == "effect":
            if not r["named"]:
                missed.append(f"{r['case']}: effect not named correctly ({r['verdict']})")
            for p in r["params"]:
                if p["main"] and not p["ok"]:
                    est = "none" if p["estimate"] is None else f"{p['estimate']:.4g}"
                    missed.append(f"{r['case']}: {p['name']} {est} vs truth {p['true']:g} (beyond 20 %)")
            ratio = r.get("model_error_ratio")
            if ratio is None or ratio > NRMSE_RATIO_TARGET:
                text = "n/a" if ratio is None else f"{ratio:.2f}"
                missed.append(f"{r['case']}: validation error against the true motion, ratio {text} "
                              f"(target <= {NRMSE_RATIO_TARGET}; recorded NRMSE ratio "
                              f"{_f(r.get('nrmse_ratio'), '{:.2f}')}, sensor floor {_f(r.get('ratio_floor'), '{:.2f}')})")
        if r["kind"] == "outside" and not r["named"]:
            missed.append(f"{r['case']}: out-of-library effect {r['verdict']}")
        if duration >= 120 and rate >= 200 and r["seconds"] > RUNTIME_TARGET_S:  # (NaN: not timed)
            missed.append(f"{r['case']}: runtime {r['seconds']:.1f} s (target < {RUNTIME_TARGET_S:g} s)")
    return missed


# --------------------------------------------------------------------------------- table

def _f(x, fmt="{:.3f}"):
    return "–" if x is None else fmt.format(x)


def markdown(rows, duration, rate, seed, have_diagnose):
    lines = [
        f"Diagnosis benchmark: {len(rows)} synthetic recordings of {duration:g} s at {rate:g} Hz "
        f"(`scripts/truth.py`, seed {seed}), each diagnosed by `qcar diagnose` with the baseline the "
        "engineer has (`plausible`, new car unless stated).",
        "",
        "| case | truth | found | verdict | main parameter: truth → estimate (error) | k1/k2/k3 final (truth) "
        "| body NRMSE baseline → improved (ratio) | body error vs true motion baseline → improved (ratio) "
        "| effect size | sensor floor | runtime [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        tr_effects = ", ".join(r["expected"]) or ("top mount (outside library)" if r["kind"] == "outside" else "none")
        if r.get("found") is None:
            found = "–"
        else:
            found = ", ".join(r["found"]) or "none"
            if r.get("unexplained"):
                found += " + unexplained"
        params = "; ".join(
            f"{p['name']} {p['true']:g} → {_f(p['estimate'], '{:.4g}')} ({_f(p['rel_error'], '{:.0%}')})"
            for p in r.get("params", [])) or "–"
        k_est = r.get("estimated_k") or [None] * 3
        ks = "/".join(_f(k, "{:.3f}") for k in k_est) + " (" + "/".join(f"{k:g}" for k in r["truth_k"]) + ")"
        nrmse = (f"{_f(r.get('nrmse_baseline'))} → {_f(r.get('nrmse_improved'))} ({_f(r.get('nrmse_ratio'), '{:.2f}')})"
                 if r.get("found") is not None else "–")
        truth_error = (f"{_f(r.get('model_error_baseline'))} → {_f(r.get('model_error_improved'))} "
                       f"({_f(r.get('model_error_ratio'), '{:.2f}')})" if "model_error_baseline" in r else "–")
        runtime = f"{r['seconds']:.1f}" if have_diagnose and r["seconds"] == r["seconds"] else "–"
        lines.append(f"| {r['case']} | {tr_effects} | {found} | {r['verdict']} | {params} | {ks} | {nrmse} "
                     f"| {truth_error} | {_f(r['effect_nrmse'])} | {_f(r['sensor_nrmse'])} | {runtime} |")
    lines += [
        "",
        "Effect size: NRMSE of the true body acceleration against the same car without the effect (wear kept), "
        "validation segment, before any sensor error. Sensor floor: NRMSE of the recorded body acceleration "
        "(bias removed) against the true one through the same anti-alias filter, i.e. noise and gain error, "
        "the least a perfect model can show. Body error vs true motion: rms(simulated - true) / rms(true) of "
        "body_accel on the validation segment, the simulation from the diagnosis' signals.csv, the truth as "
        "a perfect sensor behind the same anti-alias filter sees it (no noise, gain or bias); it is the "
        "model's own error, which the recording's noise hides. k final: the wear "
        "of improved.json. Targets: controls clean, every library effect named with its main parameter "
        "within 20 %, validation error (against the true motion) at least halved where a library effect is "
        "present, under 30 s per 120 s recording at 200 Hz.",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- main

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--out", default=str(REPO / "out" / "bench"))
    ap.add_argument("--qcar", default=str(QCAR))
    ap.add_argument("--regenerate", action="store_true", help="ignore cached cases")
    ap.add_argument("--jobs", type=int, default=1, help="parallel case generation (the machine is shared)")
    ap.add_argument("--rescore", action="store_true",
                    help="score the diagnoses already in the case directories, without running qcar")
    args = ap.parse_args(argv)

    names = args.cases.split(",") if args.cases else [c.name for c in truth.CASES]
    unknown = [n for n in names if n not in truth.CASE_BY_NAME]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; see scripts/truth.py --list")
    out = Path(args.out)
    root = out / "cases"
    root.mkdir(parents=True, exist_ok=True)

    jobs = [(n, str(root), args.seed, args.duration, args.rate, args.regenerate) for n in names]
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            generated = list(pool.map(_generate_one, jobs))
    else:
        generated = []
        for job in jobs:
            generated.append(_generate_one(job))
            name, _, fresh, sec = generated[-1]
            print(f"  {name}: {'generated' if fresh else 'cached'} ({sec:.1f} s)", flush=True)
    print(f"cases ready in {time.perf_counter() - t0:.1f} s under {root}")

    qcar = Path(args.qcar)
    have = args.rescore or qcar_has_diagnose(qcar)
    if not have:
        print(f"`{qcar} diagnose` is not available: scoring the generated cases only")
    rows = []
    for name, d, _, _ in generated:
        d = Path(d)
        tr = json.loads((d / "truth.json").read_text())
        if args.rescore:
            diag, improved, seconds, error = read_diagnosis(d)
        elif have:
            diag, improved, seconds, error = run_diagnose(qcar, d)
            print(f"  {name}: diagnosed in {seconds:.1f} s" + (f" ({error})" if error else ""), flush=True)
        else:
            diag, improved, seconds, error = None, None, 0.0, "qcar diagnose not available"
        rows.append(score(tr, diag, improved, seconds, error, d))

    table = markdown(rows, args.duration, args.rate, args.seed, have)
    missed = missed_targets(rows, args.duration, args.rate)
    summary = "Missed targets:\n" + "\n".join(f"- {m}" for m in missed) if missed else "All targets met."
    text = table + "\n\n" + summary + "\n"
    print()
    print(text)
    (out / "diagnosis.md").write_text(text)
    (out / "diagnosis.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(f"written: {out / 'diagnosis.md'}, {out / 'diagnosis.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
