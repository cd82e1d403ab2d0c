#!/usr/bin/env python3
"""Benchmark of `qcar diagnose` on recordings with concealed effects and imperfect measurements
(issues 4, 9 and 29).

Generates every case of `scripts/truth.py` (the independent truth generator) for each seed (a
case with drawn values is another car or rig per seed), runs

    target/release/qcar diagnose REC --baseline baseline.json [--calibrate ...] [--validate-with ...] --out DIR

on each (the options the case's engineer would give, from truth.json), and scores the diagnosis
against the truth, on data that decided nothing:
- named: the set of library effects found equals the truth's, besides extras the tool itself
  reports as unconfirmed by the validation data (shown in the verdict); a control (nothing missing): no
  finding and `unexplained` false (an unexplained control is a false alarm); a case with physics
  outside the tool's model: named in kind (a library effect the case lists as modelling that
  physics, as a top mount models a lagging damper) or flagged `unexplained` with a located band,
  region or time window, and never a wrong library name with a validation gain above 0.1;
- where a generic correction is fitted: the validation error against the true motion at most 0.6
  times that of the wear-and-calibration fit without it;
- main parameter of each found effect (as diagnosis.md names it) within 20 % of the truth;
- a compound case (two or more library effects at once, issue 29): every expected effect named
  (the rule above), each main parameter within 35 % (not 20 %), no `generic_correction` among the
  findings (a correction standing in for a library effect is a miss), and, without --calibrate,
  no calibrated parameter flagged `beyond_tolerance` (more than two tolerances from the manual's
  value, `calibration.parameters.NAME.beyond_tolerance`) whose truth lies within two tolerances
  of the manual (a rig whose manual is three times off is flagged rightly); the other targets of
  an effect apply too;
- every calibration estimate the case scores (wear, payload, actuator gain and lag, the
  `--calibrate` parameters, sensor gains and delays) within 10 % of its truth, or within an
  absolute floor for values near zero (0.01 for gains, 0.5 ms for delays, 2 kg for the payload,
  1 ms for a lag), unless the tool names it as not identifiable;
- an encoder that reads off (a fixed gain, issue 29): its `CHANNEL.suspect_gain`
  (`calibration.sensors.CHANNEL.suspect_gain.value`) within 0.002 of the channel's true gain over
  the road's, none reported being a miss; such a case is a control (nothing missing: no finding,
  `unexplained` false);
- validation NRMSE of the body channel against the recording, baseline vs improved;
- the models' validation error against the true motion seen through the sensors without their
  noise (the generator's noise-free channels), the model's own error that the recording's noise
  hides, and its ratio (target <= 0.5 where a library effect is present);
- on a second recording (the rig): the improved model's NRMSE within 1.2 times the true model's
  (the noise alone), and improved.json alone (`qcar simulate` on the second recording's road and
  actuator) at most the NRMSE of a linear grey-box an engineer fits to the first
  (scripts/greybox.py) on the position channels (seen through the suspect gains the tool reports
  for encoders that read off: the grey-box fits the recorded scale, the model the true motion);
- no wear factor above 1.2 without --calibrate; the rigs diagnosed with no flag score their rates
  as improved.json has them in effect (a rate times its wear factor), a wear factor likewise (times
  its rate over the baseline's, for a tool that calibrated the rate itself);
- runtime of `qcar diagnose` per case (targets for the 120 s recordings at 200 Hz: each under
  20 s since issue 29 (30 s before), their median under 3 s). The diagnoses run one after
  another, so each has both cores. After each diagnosis the C loop of the core bench
  (`benches/c-loop`, compiled with `cc`) is timed, and the runtimes are also given at the speed
  of the machine the targets were set on.

The per-seed table also says how an escalation ended (`calibration.escalated`: "escalation kept",
or "escalation lost to" the winning hypothesis and its findings) and which parameters the tool
flags beyond tolerance.

Writes out/bench/diagnosis.md (one row per case and seed, and the missed targets),
out/bench/diagnosis.json (the raw scores) and out/bench/readme_table.md (one row per case, over the
seeds: the table of docs/benchmarks.md; `--readme` puts it there between its markers). Generated cases
are cached in out/bench/cases/NAME-sSEED/ and reused while truth.py, the seed, duration and rate are
unchanged; --rescore scores the diagnoses already there without running qcar. Exits 0 even when
targets are missed (it is a benchmark) and lists the missed targets.

    .venv/bin/python scripts/bench_diagnosis.py [--cases a,b] [--seeds 1,2,3] [--duration 120] [--rate 200]
        [--out out/bench] [--qcar target/release/qcar] [--regenerate] [--rescore] [--jobs 1] [--readme]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
import greybox  # noqa: E402
import truth  # noqa: E402

TARGET_DIR = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
QCAR = (TARGET_DIR if TARGET_DIR.is_absolute() else REPO / TARGET_DIR) / "release" / "qcar"

PARAM_TOLERANCE = 0.20       # an effect's main parameter within 20 %
COMPOUND_PARAM_TOLERANCE = 0.35  # in a compound case (two or more effects at once), within 35 % (issue 29)
SUSPECT_GAIN_TOLERANCE = 0.002   # an encoder's suspect gain within 0.2 % absolute (issue 29)
ESTIMATE_TOLERANCE = 0.10    # a calibration estimate within 10 %
NRMSE_RATIO_TARGET = 0.5     # validation error at least halved
SECOND_FILE_TARGET = 1.2     # on a second recording, within 1.2 times the true model's NRMSE
GREYBOX_TARGET = 1.0         # improved.json alone at most the linear grey-box's NRMSE (issue 29; 1.2 in issue 21)
MAX_PHYSICAL_WEAR = 1.2      # no wear factor above this without a flag (issue 21)
QCAR_FOR_GREYBOX = [QCAR]    # the qcar that simulates improved.json (set from --qcar)
RUNTIME_TARGET_S = 20.0      # for a 120 s recording at 200 Hz (issue 29; 30 s before)
MEDIAN_RUNTIME_TARGET_S = 3.0  # the median over the 120 s recordings at 200 Hz (issue 11)
# The machine the runtime targets were set on ran the C loop of the core bench in 87 ns per step
# (issue 11). These machines differ in speed by two to three times from day to day, so each
# diagnosis is also stated at that speed: its runtime times 87 ns over the C loop's time per step
# measured right after it (benches/c-loop/src/time_loop.c).
TARGETS_C_LOOP_NS = 87.0
C_LOOP_SRC = REPO / "benches" / "c-loop" / "src"
WRONG_NAME_GAIN = 0.1        # a wrong library name is a misattribution above this validation gain
CORRECTION_TARGET = 0.6      # a generic correction: validation error at most 0.6 times the wear-only fit's
README_BEGIN = "<!-- bench_diagnosis table: begin -->"
README_END = "<!-- bench_diagnosis table: end -->"


def floor_of(name: str) -> float:
    """The absolute tolerance of an estimate near zero."""
    if name.endswith(".delay_s"):
        return 5e-4
    if name.endswith(".gain") and not name.startswith("actuator"):
        return 0.01
    if name == "payload.mass":
        return 2.0
    if name == "actuator.lag":
        return 1e-3
    return 0.0


def tolerance_of(name: str, true: float) -> float:
    """The absolute tolerance of a calibration estimate: 10 % of its truth or its floor near zero;
    a suspect gain (a fixed gain the tool says reads off) within 0.002."""
    if name.endswith(".suspect_gain"):
        return SUSPECT_GAIN_TOLERANCE
    return max(ESTIMATE_TOLERANCE * abs(true), floor_of(name))


def tolerance_text(name: str) -> str:
    """The tolerance of an estimate in words, for a missed target."""
    return f"{SUSPECT_GAIN_TOLERANCE:g} absolute" if name.endswith(".suspect_gain") else \
        f"{ESTIMATE_TOLERANCE:.0%}".replace("%", " %")


def is_compound(expected) -> bool:
    """A compound case: two or more library effects at once (issue 29's targets apply)."""
    return len(expected) >= 2


# ------------------------------------------------------------------------------ generation

def _case_key(name, seed, duration, rate):
    """What a cached case depends on: the generator's code (truth.py without its table of cases,
    so that adding a case regenerates none of the others), the case as resolved for the seed,
    and the arguments."""
    source = (REPO / "scripts" / "truth.py").read_text()
    begin, end = source.index("\nCASES = ["), source.index("\nCASE_BY_NAME = ")
    h = hashlib.sha256((source[:begin] + source[end:]).encode())
    case = truth.resolve(truth.CASE_BY_NAME[name], seed)
    h.update(json.dumps(truth.asdict(case), sort_keys=True, default=repr).encode())
    h.update(json.dumps([name, seed, duration, rate]).encode())
    return h.hexdigest()


def ensure_case(name, root: Path, seed, duration, rate, regenerate=False):
    """Generates case `name` for `seed` into root/NAME-sSEED unless an up-to-date copy is there;
    returns its dir and whether it was generated now."""
    d = root / f"{name}-s{seed}"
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
    return name, seed, str(d), fresh, time.perf_counter() - t


# ------------------------------------------------------------------------------- diagnosis

def qcar_has_diagnose(qcar: Path) -> bool:
    if not qcar.exists():
        return False
    proc = subprocess.run([str(qcar), "diagnose", "--help"], capture_output=True, text=True)
    return proc.returncode == 0


def run_diagnose(qcar: Path, case_dir: Path, timeout=900):
    """Runs `qcar diagnose` on one case with its options; returns (diagnosis dict or None, improved
    parameters or None, seconds, error text). The runtime is kept beside the diagnosis."""
    out = case_dir / "diagnosis"
    tr = json.loads((case_dir / "truth.json").read_text())
    options = [str(case_dir / o) if o.endswith(".csv") else o for o in tr.get("diagnose_options", [])]
    cmd = [str(qcar), "diagnose", str(case_dir / "recording.csv"), "--baseline", str(case_dir / "baseline.json"),
           *options, "--out", str(out)]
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


def build_c_loop(out: Path):
    """The C loop's timer compiled into `out` (None, with a note, without a C compiler)."""
    exe = out / "time_loop"
    cmd = ["cc", "-O3", "-march=x86-64", str(C_LOOP_SRC / "time_loop.c"), "-lm", "-o", str(exe)]
    try:
        subprocess.run(cmd, check=True, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"the C loop could not be compiled ({' '.join(cmd)}: {e}): runtimes are not scaled")
        return None
    return exe


def time_c_loop(exe: Path | None):
    """This machine's time per step of the C loop [ns], now (median over its rounds), or None."""
    if exe is None:
        return None
    proc = subprocess.run([str(exe)], capture_output=True, text=True)
    try:
        return float(proc.stdout.split()[0]) if proc.returncode == 0 else None
    except (IndexError, ValueError):
        return None


def c_loop_of(case_dir: Path):
    """The C loop's time per step [ns] measured after the case's diagnosis, or None."""
    try:
        return json.loads((case_dir / "diagnosis" / "bench_runtime.json").read_text()).get("c_loop_ns")
    except (OSError, ValueError, AttributeError):
        return None


def record_c_loop(case_dir: Path, ns):
    path = case_dir / "diagnosis" / "bench_runtime.json"
    try:
        runtime = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    runtime["c_loop_ns"] = ns
    path.write_text(json.dumps(runtime) + "\n")


def at_target_speed(r):
    """A row's runtime at the speed of the machine the targets were set on, or NaN."""
    ns = r.get("c_loop_ns")
    return r["seconds"] * TARGETS_C_LOOP_NS / ns if ns else float("nan")


def runtime_text(r):
    """A row's runtime [s], its runtime at the targets' machine speed in brackets where measured."""
    scaled = at_target_speed(r)
    return f"{r['seconds']:.1f}" + ("" if math.isnan(scaled) else f" ({scaled:.1f})")


# --------------------------------------------------------------------------------- scoring

# The rate each wear factor scales: a factor is scored in effect, times its rate over the
# baseline's (a tool that calibrated the rate itself holds the factor at the baseline's).
WEAR_RATE = {"degradation.k1": "spring.c1", "degradation.k2": "damper.x2", "degradation.k3": "tire.c3"}


def effective_of(improved: dict | None, name: str, baseline: dict | None = None):
    """A base parameter as the improved model has it in effect: a rate times its wear factor, a
    wear factor times its rate over the baseline's; None without improved.json."""
    if improved is None or name not in improved:
        return None
    if name in WEAR_RATE and baseline:
        rate = WEAR_RATE[name]
        return improved[name] * improved[rate] / baseline[rate]
    factor = {rate: k for k, rate in WEAR_RATE.items()}.get(name)
    return improved[name] * (improved[factor] if factor else 1.0)


def estimate_of(diag: dict, name: str, improved: dict | None = None, baseline: dict | None = None):
    """The tool's final estimate of a calibration quantity, or None."""
    cal = diag.get("calibration") or {}
    if name.startswith("degradation.k") and improved is not None and baseline:
        return effective_of(improved, name, baseline)
    if name in (cal.get("parameters") or {}):
        return cal["parameters"][name]["value"]
    if name.endswith(".suspect_gain"):
        # `calibration.sensors.CHANNEL.suspect_gain` = {"value": ..., "sd": ...}, absent when the
        # tool suspects nothing (read defensively: older binaries do not write it)
        sensor = (cal.get("sensors") or {}).get(name[: -len(".suspect_gain")])
        suspect = sensor.get("suspect_gain") if isinstance(sensor, dict) else None
        if isinstance(suspect, dict):
            suspect = suspect.get("value")
        return float(suspect) if isinstance(suspect, (int, float)) and not isinstance(suspect, bool) else None
    for suffix, key in ((".gain", "gain"), (".delay_s", "delay_s")):
        channel = name[: -len(suffix)]
        if name.endswith(suffix) and channel in (cal.get("sensors") or {}):
            return cal["sensors"][channel][key]
    if name.startswith("degradation.k"):
        return ((diag.get("improved") or {}).get("degradation") or {}).get(name.split(".")[1])
    return None


def beyond_tolerance(diag: dict, tr: dict | None = None) -> list:
    """The calibrated model parameters the tool flags as more than two tolerances from the manual
    (`calibration.parameters.NAME.beyond_tolerance`), each with its estimate, its prior
    (`{"value": the manual's, "tolerance": 0.3}` or null) and, given the truth `tr`, whether the
    truth itself lies beyond two tolerances of the manual (`true_beyond`: then the flag is right,
    a manual that far off); read defensively, as older binaries do not write these fields."""
    out = []
    params = (tr or {}).get("params") or {}
    for name, p in sorted(((diag.get("calibration") or {}).get("parameters") or {}).items()):
        if isinstance(p, dict) and p.get("beyond_tolerance") is True:
            prior = p.get("prior") if isinstance(p.get("prior"), dict) else {}
            manual, tol, true = prior.get("value"), prior.get("tolerance"), params.get(name)
            true_beyond = None
            if all(isinstance(v, (int, float)) for v in (manual, tol, true)) and manual > 0 and true > 0 and tol > 0:
                true_beyond = abs(math.log(true / manual)) / math.log1p(tol) > 2.0
            out.append({"name": name, "value": p.get("value"), "prior": manual, "tolerance": tol,
                        "true": true, "true_beyond": true_beyond})
    return out


def _names(findings) -> list:
    """Effect names from a hypothesis' findings (strings, or objects with an `effect`)."""
    out = []
    for f in findings or []:
        name = f.get("effect") if isinstance(f, dict) else f
        if isinstance(name, str):
            out.append(name)
    return out


def escalation_text(diag: dict):
    """Which hypothesis of an escalation won (`calibration.escalated.kept` and `.hypotheses`), in
    words, e.g. "escalation kept" or "escalation lost to wear + strut_friction, bump_stop"; with an
    older binary's escalation (no `kept`), "escalated" or "escalation withdrawn"; None without one."""
    esc = (diag.get("calibration") or {}).get("escalated")
    if not isinstance(esc, dict):
        return None
    hypotheses = [h for h in esc.get("hypotheses") or [] if isinstance(h, dict)]
    winner = next((h for h in hypotheses if h.get("kept") is True), None)
    won = None
    if winner is not None:
        findings = _names(winner.get("findings"))
        won = str(winner.get("name", "?")) + (" + " + ", ".join(findings) if findings else "")
    kept = esc.get("kept")
    if kept is True:
        return "escalation kept" + (f" ({won})" if won else "")
    if kept is False:
        return "escalation lost" + (f" to {won}" if won else "")
    return "escalation withdrawn" if esc.get("withdrawn") else "escalated"


def score(tr: dict, diag: dict | None, improved: dict | None, seconds: float, error: str,
          case_dir: Path | None = None) -> dict:
    """Scores one diagnosis against its truth (see the module docstring)."""
    expected = set(tr["expected"]["effects"])
    out_of_library = tr["out_of_library"]
    kind = "control" if not expected and not out_of_library else ("outside" if out_of_library else "effect")
    body = "body_accel" if "body_accel" in tr["diagnostics"]["noise_nrmse_validation"] else \
        next(iter(tr["diagnostics"]["noise_nrmse_validation"]))
    compound = kind == "effect" and is_compound(expected)
    row = {"case": tr["case"], "seed": tr["seed"], "kind": kind, "expected": sorted(expected), "compound": compound,
           "seconds": seconds, "error": error, "duration": tr["duration_s"], "rate": tr["rate_hz"],
           "body": body,
           "effect_nrmse": tr["diagnostics"].get("effect_nrmse_validation", {}).get(body),
           "noise_nrmse": tr["diagnostics"]["noise_nrmse_validation"][body],
           "truth_k": [tr["params"][f"degradation.k{i}"] for i in (1, 2, 3)]}
    if diag is None:
        row.update(found=None, named=False, verdict="no diagnosis", params=[], estimates=[])
        return row
    findings = diag.get("findings") or []
    found = [f.get("effect") for f in findings]
    library_found = {e for e in found if e in truth.LIBRARY}
    other_found = [e for e in found if e not in truth.LIBRARY]
    unexplained = bool(diag.get("unexplained"))
    row.update(found=found, unexplained=unexplained)
    if kind == "control":
        row["named"] = not found and not unexplained
        if found:
            row["verdict"] = "false positive: " + ", ".join(found)
        elif unexplained:
            row["verdict"] = "false alarm: unexplained"
        else:
            row["verdict"] = "clean"
    elif kind == "outside":
        # named in kind (a library effect that models the physics, e.g. a top mount for a lagging
        # damper), or flagged unexplained with where; never a wrong library name that gains > 0.1
        acceptable = set(out_of_library.get("acceptable") or [])
        wrong = sorted({f["effect"] for f in findings if f.get("effect") in truth.LIBRARY
                        and f["effect"] not in acceptable and (f.get("validation_gain") or 0.0) > WRONG_NAME_GAIN})
        in_kind = sorted({e for e in found if e in acceptable})
        mismatch = diag.get("mismatch") or {}
        located = any(mismatch.get(k) for k in ("frequency_bands_hz", "state_regions", "time_windows_s"))
        flagged = unexplained and located
        row["named"] = not wrong and (flagged or bool(in_kind))
        row["wrong_names"] = wrong
        if wrong:
            row["verdict"] = "misattributed to " + ", ".join(wrong)
        elif in_kind:
            row["verdict"] = "named in kind (" + ", ".join(in_kind) + ")" + (" + unexplained" if unexplained else "")
        elif flagged:
            row["verdict"] = "flagged unexplained" + (" (" + ", ".join(other_found) + ")" if other_found else "")
        else:
            row["verdict"] = "missed" + (" (unexplained but not located)" if unexplained else "")
    else:
        # an extra finding the validation data do not confirm is reported as such by the tool
        # (`confirmed: false`): shown, not a wrong name; a confirmed extra is one
        unconfirmed = {f["effect"] for f in findings
                       if f.get("effect") in library_found - expected and f.get("confirmed") is False}
        missing, extra = expected - library_found, library_found - expected - unconfirmed
        row["named"] = not missing and not extra
        row["verdict"] = ("found" if row["named"] else "; ".join(
            ([f"missed {', '.join(sorted(missing))}"] if missing else []) +
            ([f"extra {', '.join(sorted(extra))}"] if extra else []))) + (
            f" (+ {', '.join(sorted(unconfirmed))}, unconfirmed)" if unconfirmed else "")
        if compound and truth.GENERIC in found:
            # a generic correction standing in for a library effect is a miss in a compound case
            row["verdict"] += f"; {truth.GENERIC}"
    # main parameters of the effects
    values = {}
    for f in findings:
        values.update(f.get("parameters") or {})
    params = []
    param_tolerance = COMPOUND_PARAM_TOLERANCE if compound else PARAM_TOLERANCE
    for effect in sorted(expected):
        name = truth.MAIN_PARAMETER[effect]
        if name is None:
            continue
        true = tr["expected"]["main"][name]
        est = values.get(name)
        rel = None if est is None else abs(est - true) / abs(true)
        params.append({"name": name, "true": true, "estimate": est, "rel_error": rel, "main": True,
                       "tolerance": param_tolerance, "ok": rel is not None and rel <= param_tolerance})
        if effect == "bump_stop":  # reported beside the gap, not scored (the contract's main is the gap)
            true = tr["expected"]["main"]["bump_stop.stiffness"]
            est = values.get("bump_stop.stiffness")
            params.append({"name": "bump_stop.stiffness", "true": true, "estimate": est, "main": False,
                           "rel_error": None if est is None else abs(est - true) / abs(true), "ok": None})
    row["params"] = params
    # calibration estimates
    held = set(((diag.get("calibration") or {}).get("held") or {}))
    estimates = []
    baseline = tr.get("baseline")
    for name, true in (tr["expected"].get("calibration") or {}).items():
        est = estimate_of(diag, name, improved, baseline)
        tol = tolerance_of(name, true)
        estimates.append({"name": name, "true": true, "estimate": est, "held": name in held,
                          "error": None if est is None else est - true,
                          "ok": est is not None and abs(est - true) <= tol})
    for name, true in (tr["expected"].get("effective") or {}).items():
        est = effective_of(improved, name)
        estimates.append({"name": f"{name} (in effect)", "true": true, "estimate": est, "held": False,
                          "error": None if est is None else est - true,
                          "ok": est is not None and abs(est - true) <= ESTIMATE_TOLERANCE * abs(true)})
    row["estimates"] = estimates
    row["not_identifiable"] = (diag.get("calibration") or {}).get("not_identifiable") or []
    row["at_bound"] = sorted(n for n, p in ((diag.get("calibration") or {}).get("parameters") or {}).items()
                             if p.get("at_bound"))
    row["estimated_k"] = [((diag.get("improved") or {}).get("degradation") or {}).get(f"k{i}") for i in (1, 2, 3)]
    row["flagged"] = "--calibrate" in (tr.get("diagnose_options") or [])
    row["beyond_tolerance"] = beyond_tolerance(diag, tr)
    row["escalation"] = escalation_text(diag)
    row["generic_found"] = truth.GENERIC in found
    base = ((diag.get("baseline") or {}).get("validation_nrmse") or {}).get(body)
    final = ((diag.get("improved") or {}).get("validation_nrmse") or {}).get(body)
    row["nrmse_baseline"], row["nrmse_improved"] = base, final
    row["nrmse_ratio"] = final / base if base and final is not None else None
    second = tr["diagnostics"].get("noise_nrmse_validation_file")
    if second:
        finals = (diag.get("improved") or {}).get("validation_nrmse") or {}
        row["second_file_ratio"] = max(finals[c] / second[c] for c in second if c in finals)
    row.update(model_error(case_dir, body))
    if case_dir is not None and second and improved is not None:
        row.update(against_greybox(case_dir, tr))
    if truth.GENERIC in found and row.get("model_error_calibrated"):
        # the generic correction against the wear-and-calibration fit without it
        row["correction_ratio"] = row["model_error_improved"] / row["model_error_calibrated"]
    return row


# improved.json is run on the second recording's road and command resampled this many times
# finer, each fine step holding the inputs' values at its midpoint: held over the recording's own
# samples the inputs would lag the recorded ones by half a sample (1 ms at 500 Hz), an error of
# the simulation's input, not of the model, that would dominate a model as good as the noise; a
# midpoint hold is the midpoint rule, without the lag (at 8 times finer with start values, the
# sixteenth of a sample left was 1 % of a rig's wheel travel).
UPSAMPLE = 8


def against_greybox(case_dir: Path, tr: dict) -> dict:
    """On a rig's second recording: improved.json run by `qcar simulate` on its road and actuator
    command (resampled UPSAMPLE times finer, linear between samples) against the linear grey-box
    an engineer fits to the first recording (scripts/greybox.py, the same inputs), NRMSE per
    position channel (means removed, after the warm-up); the worst ratio. Cached in the case's
    diagnosis directory."""
    out = case_dir / "diagnosis"
    cache = out / "greybox.json"
    if cache.exists() and cache.stat().st_mtime >= (out / "improved.json").stat().st_mtime:
        return json.loads(cache.read_text())
    rec = greybox.read(case_dir / "validation.csv")
    road = out / "validation_road.csv"
    t = rec["time"]
    fine = np.linspace(t[0], t[-1], (len(t) - 1) * UPSAMPLE + 1)
    # held over the step from each fine sample: the midpoint's values (the last sample's own)
    mid = np.minimum(fine + 0.5 * (fine[1] - fine[0]), t[-1])
    # the road as the diagnosis reads it between samples: a cubic Hermite with central-difference
    # tangents, its velocity that curve's derivative (a tire damping acts on it)
    spline = CubicHermiteSpline(t, rec["road_height"], np.gradient(rec["road_height"], t))
    columns = {"time": fine, "road_height": spline(mid), "road_velocity": spline.derivative()(mid)}
    if "actuator_force" in rec:
        columns["actuator_force"] = np.interp(mid, t, rec["actuator_force"])
    np.savetxt(road, np.column_stack(list(columns.values())),
               delimiter=",", header=",".join(columns), comments="", fmt="%.12g")
    simulated = out / "validation_simulated.csv"
    proc = subprocess.run([str(QCAR_FOR_GREYBOX[0]), "simulate", "--params", str(out / "improved.json"),
                           "--road", str(road), "--out", str(simulated)], capture_output=True, text=True)
    if proc.returncode != 0:
        return {"greybox_error": proc.stderr.strip()[:200]}
    # an output after a fine step holds the road of that step's start: read at the sample times
    sim = {k: v[::UPSAMPLE] for k, v in greybox.read(simulated).items()}
    # an encoder the tool says reads off is compared through that gain: the model predicts the
    # true motion, the recording (and the grey-box fitted to it) the scaled one
    sensors = (json.loads((out / "diagnosis.json").read_text()).get("calibration") or {}).get("sensors") or {}
    for channel, sensor in sensors.items():
        suspect = sensor.get("suspect_gain") if isinstance(sensor, dict) else None
        if isinstance(suspect, dict) and channel in sim and isinstance(suspect.get("value"), (int, float)):
            sim[channel] = suspect["value"] * sim[channel]
    skip = int(round(greybox.WARM_UP_S / (rec["time"][1] - rec["time"][0])))
    # the tool's own answer is one of the grey-box's starts: the reference is at least as good
    # as the linear part of what the tool found
    improved_params = json.loads((out / "improved.json").read_text())
    theta = greybox.fit(greybox.read(case_dir / "recording.csv"), tr["baseline"], (improved_params,))
    grey = greybox.validate(theta, rec)
    channels = [c for c in ("body_pos", "wheel_pos") if c in rec] or list(grey)
    improved = {c: greybox.nrmse(rec[c], sim[c], skip) for c in channels}
    result = {"greybox_nrmse": {c: grey[c] for c in channels}, "improved_simulated_nrmse": improved,
              "greybox_ratio": max(improved[c] / grey[c] for c in channels)}
    cache.write_text(json.dumps(result) + "\n")
    return result


def model_error(case_dir: Path | None, body: str) -> dict:
    """The models' error against the true motion on the validation segment: rms(predicted - true)
    / rms(true) of the body channel, the predictions from the diagnosis' signals.csv (the model as
    its calibrated sensors see it), the truth the generator's noise-free recording (the whole
    sensor chain, without its noise), both with their offsets removed. The recording's noise drops
    out; what remains is the model's own error (and the road sensor's noise, which every model
    shares). For a case validated on a second recording, on that recording."""
    if case_dir is None:
        return {}
    try:
        band_limited = json.loads((case_dir / "diagnosis" / "diagnosis.json").read_text())["recording"]["band_limited"]
    except (OSError, ValueError, KeyError):
        band_limited = {}
    if body in band_limited:
        return {}  # its predictions are judged in the channel's trusted band, the truth is not
    second = (case_dir / "validation.csv").exists()
    try:
        true = np.load(case_dir / ("true_validation.npz" if second else "true_signals.npz"))
        sig = np.genfromtxt(case_dir / "diagnosis" / ("validation_signals.csv" if second else "signals.csv"),
                            delimiter=",", names=True, dtype=None, encoding="utf-8", deletechars="")
    except (OSError, ValueError):
        return {}
    if len(sig) != len(true["time"]) or f"{body}_noise_free" not in true.files:
        return {}
    val = sig["segment"] == "validation"
    ref = true[f"{body}_noise_free"][val]
    ref = ref - np.mean(ref)
    scale = float(np.sqrt(np.mean(ref**2)))
    out = {}
    for model in ("baseline", "calibrated", "improved"):
        pred = sig[f"{body}.{model}"][val]
        err = (pred - np.mean(pred)) - ref
        out[f"model_error_{model}"] = float(np.sqrt(np.mean(err**2))) / scale
    b, i = out["model_error_baseline"], out["model_error_improved"]
    out["model_error_ratio"] = i / b if b > 0 else None
    return out


def timed_rows(rows):
    """The diagnosed 120 s recordings at 200 Hz (the runtime targets' cases) with a runtime."""
    return [r for r in rows
            if r["duration"] >= 120 and r["rate"] >= 200 and not r["error"] and r["seconds"] == r["seconds"]]


def timed(rows):
    """Runtimes [s] of the runtime targets' cases, sorted."""
    return sorted(r["seconds"] for r in timed_rows(rows))


def scaled_timed(rows):
    """Their runtimes at the targets' machine speed, sorted; empty unless every one has it."""
    scaled = [at_target_speed(r) for r in timed_rows(rows)]
    return sorted(scaled) if scaled and not any(math.isnan(v) for v in scaled) else []


def median(values):
    n = len(values)
    return float("nan") if n == 0 else (values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2]))


def runtime_line(rows):
    """The runtime over the 120 s recordings at 200 Hz, for the summary."""
    seconds = timed(rows)
    if not seconds:
        return "Runtime: no 120 s recording at 200 Hz was timed."
    line = (f"Runtime over the {len(seconds)} recordings of 120 s at 200 Hz: median {median(seconds):.1f} s "
            f"(target < {MEDIAN_RUNTIME_TARGET_S:g} s), slowest {seconds[-1]:.1f} s (target < {RUNTIME_TARGET_S:g} s).")
    scaled = scaled_timed(rows)
    if scaled:
        ns = sorted(r["c_loop_ns"] for r in timed_rows(rows) if r.get("c_loop_ns"))
        line += (f" The C loop of the core bench, timed after each diagnosis, took {ns[0]:.0f} to {ns[-1]:.0f} ns "
                 f"per step (median {median(ns):.0f}); at the speed of the machine the targets were set on "
                 f"({TARGETS_C_LOOP_NS:g} ns per step), median {median(scaled):.1f} s, slowest {scaled[-1]:.1f} s.")
    return line


def _beyond_text(b) -> str:
    """A parameter flagged beyond two tolerances, in words."""
    value = "?" if not isinstance(b.get("value"), (int, float)) else f"{b['value']:.6g}"
    prior = "" if not isinstance(b.get("prior"), (int, float)) else f" vs the manual's {b['prior']:.6g}"
    tol = "" if not isinstance(b.get("tolerance"), (int, float)) else f" (tolerance {100 * b['tolerance']:g} %)"
    return f"{b['name']} {value}{prior}{tol}"


def missed_targets(rows):
    missed = []
    seconds = timed(rows)
    if seconds and median(seconds) >= MEDIAN_RUNTIME_TARGET_S:
        scaled = scaled_timed(rows)
        at_speed = f"; {median(scaled):.1f} s at the targets' machine speed" if scaled else ""
        missed.append(f"median runtime {median(seconds):.1f} s over {len(seconds)} recordings of 120 s at 200 Hz "
                      f"(target < {MEDIAN_RUNTIME_TARGET_S:g} s{at_speed})")
    for r in rows:
        label = f"{r['case']} (seed {r['seed']})"
        if r["error"]:
            missed.append(f"{label}: no diagnosis ({r['error']})")
            continue
        if r["kind"] == "control" and not r["named"]:
            missed.append(f"{label}: no missing physics, yet {r['verdict']}")
        if r["kind"] == "effect":
            if not r["named"]:
                missed.append(f"{label}: effect not named correctly ({r['verdict']})")
            for p in r["params"]:
                if p["main"] and not p["ok"]:
                    est = "none" if p["estimate"] is None else f"{p['estimate']:.4g}"
                    tol = p.get("tolerance", PARAM_TOLERANCE)
                    missed.append(f"{label}: {p['name']} {est} vs truth {p['true']:g} (beyond {100 * tol:g} %"
                                  + (", a compound case's tolerance)" if r.get("compound") else ")"))
            if r.get("compound") and r.get("generic_found"):
                missed.append(f"{label}: a {truth.GENERIC} among the findings of a compound case (a correction "
                              f"standing in for a library effect is a miss)")
            # flagged beyond two tolerances where the truth is within them: a calibration a vehicle
            # engineer would not believe (a manual that far off is flagged rightly)
            beyond = [b for b in r.get("beyond_tolerance") or [] if b.get("true_beyond") is not True]
            if r.get("compound") and beyond and not r.get("flagged"):
                missed.append(f"{label}: without --calibrate, " + "; ".join(_beyond_text(b) for b in beyond)
                              + " (beyond two tolerances of the manual, its truth within them, in a compound case)")
            ratio = r.get("model_error_ratio")
            if ratio is None or ratio > NRMSE_RATIO_TARGET:
                text = "n/a" if ratio is None else f"{ratio:.2f}"
                missed.append(f"{label}: validation error against the true motion, ratio {text} "
                              f"(target <= {NRMSE_RATIO_TARGET})")
        if r["kind"] == "outside" and not r["named"]:
            missed.append(f"{label}: out-of-library effect {r['verdict']}")
        if r.get("correction_ratio") is not None and r["correction_ratio"] > CORRECTION_TARGET:
            missed.append(f"{label}: generic correction, validation error {r['correction_ratio']:.2f} times the "
                          f"wear-only fit's (target <= {CORRECTION_TARGET})")
        for e in r["estimates"]:
            if not e["ok"]:
                why = " (held as not identifiable)" if e["held"] else ""
                if e["estimate"] is None and e["name"].endswith(".suspect_gain"):
                    missed.append(f"{label}: {e['name']} not reported, truth {e['true']:.5g} (the tool suspects "
                                  f"no gain of this encoder){why}")
                    continue
                digits = ".5g" if e["name"].endswith(".suspect_gain") else ".4g"  # scored within 0.002
                est = "none" if e["estimate"] is None else format(e["estimate"], digits)
                missed.append(f"{label}: {e['name']} {est} vs truth {e['true']:{digits}} "
                              f"(beyond {tolerance_text(e['name'])}){why}")
        if r.get("greybox_ratio") is not None and r["greybox_ratio"] > GREYBOX_TARGET:
            missed.append(f"{label}: improved.json alone {r['greybox_ratio']:.2f} times the linear grey-box's NRMSE "
                          f"on the second recording (target <= {GREYBOX_TARGET})")
        if r.get("greybox_error"):
            missed.append(f"{label}: improved.json could not be simulated ({r['greybox_error']})")
        worn = [k for k in r.get("estimated_k") or [] if k is not None and k > MAX_PHYSICAL_WEAR]
        if worn and not r.get("flagged"):
            missed.append(f"{label}: a wear factor of {max(worn):.2f} (above {MAX_PHYSICAL_WEAR}) without a flag")
        if r.get("second_file_ratio") is not None and r["second_file_ratio"] > SECOND_FILE_TARGET:
            missed.append(f"{label}: NRMSE on the second recording {r['second_file_ratio']:.2f} times the true "
                          f"model's (target <= {SECOND_FILE_TARGET})")
        if r["duration"] >= 120 and r["rate"] >= 200 and r["seconds"] > RUNTIME_TARGET_S:  # (NaN: not timed)
            scaled = at_target_speed(r)
            at_speed = "" if math.isnan(scaled) else f"; {scaled:.1f} s at the targets' machine speed"
            missed.append(f"{label}: runtime {r['seconds']:.1f} s (target < {RUNTIME_TARGET_S:g} s{at_speed})")
    return missed


# --------------------------------------------------------------------------------- tables

def _f(x, fmt="{:.3f}"):
    return "–" if x is None else fmt.format(x)


def _estimates_text(r):
    parts = []
    if r.get("escalation"):
        parts.append(r["escalation"])
    if r.get("beyond_tolerance"):
        parts.append("beyond tolerance: " + ", ".join(_beyond_text(b) for b in r["beyond_tolerance"]))
    for e in r["estimates"]:
        if e["estimate"] is None:
            parts.append(f"{e['name']} –")
        elif e["name"].endswith(".delay_s"):
            parts.append(f"{e['name']} {1e3 * e['true']:.2f} → {1e3 * e['estimate']:.2f} ms")
        elif e["name"].endswith(".suspect_gain"):
            parts.append(f"{e['name']} {e['true']:.4f} → {e['estimate']:.4f}")
        else:
            parts.append(f"{e['name']} {e['true']:.4g} → {e['estimate']:.4g}")
    return "; ".join(parts) or "–"


def markdown(rows, have_diagnose):
    """One row per case and seed."""
    lines = [
        "| case | seed | truth | found | verdict | effect parameter: truth → estimate | calibration: truth → estimate | "
        "body NRMSE baseline → improved | model error vs true motion baseline → improved (ratio) | noise floor | runtime [s] (at the targets' machine speed) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        tr_effects = ", ".join(r["expected"]) or ("outside library" if r["kind"] == "outside" else "none")
        found = "–" if r.get("found") is None else (", ".join(r["found"]) or "none")
        if r.get("unexplained"):
            found += " + unexplained"
        params = "; ".join(f"{p['name']} {p['true']:g} → {_f(p['estimate'], '{:.4g}')}" for p in r["params"]) or "–"
        nrmse = f"{_f(r.get('nrmse_baseline'))} → {_f(r.get('nrmse_improved'))}" if r.get("found") is not None else "–"
        if r.get("second_file_ratio") is not None:
            nrmse += f" (second recording: {r['second_file_ratio']:.2f} × the true model's)"
        if r.get("greybox_ratio") is not None:
            nrmse += f" (improved.json alone: {r['greybox_ratio']:.2f} × the linear grey-box's)"
        err = (f"{_f(r.get('model_error_baseline'))} → {_f(r.get('model_error_improved'))} "
               f"({_f(r.get('model_error_ratio'), '{:.2f}')})" if "model_error_baseline" in r else "–")
        runtime = runtime_text(r) if have_diagnose and r["seconds"] == r["seconds"] else "–"
        lines.append(f"| {r['case']} | {r['seed']} | {tr_effects} | {found} | {r['verdict']} | {params} | "
                     f"{_estimates_text(r)} | {nrmse} | {err} | {_f(r['noise_nrmse'])} | {runtime} |")
    return "\n".join(lines)


def readme_table(rows):
    """One row per case over its seeds: what was found, the worst estimate and parameter errors,
    the worst ratios, the slowest run."""
    by_case = {}
    for r in rows:
        by_case.setdefault(r["case"], []).append(r)
    lines = [
        "| case | truth | seeds | verdicts | worst effect parameter error | worst calibration estimate (error / tolerance) | "
        "model error vs true motion, improved / baseline (worst) | slowest [s] (at the targets' machine speed) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, rs in by_case.items():
        r0 = rs[0]
        tr_effects = ", ".join(r0["expected"]) or ("outside the library" if r0["kind"] == "outside" else "nothing missing")
        verdicts = {}
        for r in rs:
            verdicts[r["verdict"]] = verdicts.get(r["verdict"], 0) + 1
        verdict = ", ".join(f"{v} {n}/{len(rs)}" for v, n in verdicts.items())
        rel = [p["rel_error"] for r in rs for p in r["params"] if p["main"] and p["rel_error"] is not None]
        worst_param = f"{max(rel):.0%}" if rel else "–"
        # each estimate's error over its tolerance (10 %, or the floor near zero); the worst
        est = [(abs(e["error"]) / tolerance_of(e["name"], e["true"]), e["name"])
               for r in rs for e in r["estimates"] if e["estimate"] is not None]
        missing = sum(1 for r in rs for e in r["estimates"] if e["estimate"] is None)
        worst_est = f"{max(est)[1]}: {max(est)[0]:.2f} of its tolerance" if est else "–"
        if missing:
            worst_est += f" ({missing} not estimated)"
        ratios = [r.get("model_error_ratio") for r in rs if r.get("model_error_ratio") is not None]
        ratio = f"{max(ratios):.2f}" if ratios else "–"
        corrections = [r["correction_ratio"] for r in rs if r.get("correction_ratio") is not None]
        if corrections:
            ratio += f"; generic correction {max(corrections):.2f} × the wear-only fit's"
        second = [r["second_file_ratio"] for r in rs if r.get("second_file_ratio") is not None]
        if second:
            ratio += f"; second recording {max(second):.2f} × the true model's NRMSE"
        grey = [r["greybox_ratio"] for r in rs if r.get("greybox_ratio") is not None]
        if grey:
            ratio += f", improved.json alone {max(grey):.2f} × the linear grey-box's"
        slowest_row = max((r for r in rs if r["seconds"] == r["seconds"]), key=lambda r: r["seconds"], default=None)
        slowest = runtime_text(slowest_row) if slowest_row else "nan"
        lines.append(f"| {name} | {tr_effects} | {len(rs)} | {verdict} | {worst_param} | {worst_est} | {ratio} | "
                     f"{slowest} |")
    return "\n".join(lines)


def write_readme(table: str, summary: str):
    path = REPO / "docs" / "benchmarks.md"
    text = path.read_text()
    if README_BEGIN not in text or README_END not in text:
        raise SystemExit(f"{path}: no {README_BEGIN} ... {README_END} markers")
    head, rest = text.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    path.write_text(f"{head}{README_BEGIN}\n{table}\n\n{summary}\n{README_END}{tail}")


# ---------------------------------------------------------------------------------- main

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--seeds", default="1,2,3", help="comma-separated seeds (default 1,2,3)")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--out", default=str(REPO / "out" / "bench"))
    ap.add_argument("--qcar", default=str(QCAR))
    ap.add_argument("--regenerate", action="store_true", help="ignore cached cases")
    ap.add_argument("--jobs", type=int, default=1, help="parallel case generation (the machine is shared)")
    ap.add_argument("--rescore", action="store_true",
                    help="score the diagnoses already in the case directories, without running qcar")
    ap.add_argument("--readme", action="store_true", help="write the per-case table into docs/benchmarks.md")
    args = ap.parse_args(argv)

    names = args.cases.split(",") if args.cases else [c.name for c in truth.CASES]
    unknown = [n for n in names if n not in truth.CASE_BY_NAME]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}; see scripts/truth.py --list")
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        ap.error(f"--seeds {args.seeds!r}: comma-separated integers expected")
    out = Path(args.out)
    root = out / "cases"
    root.mkdir(parents=True, exist_ok=True)

    jobs = [(n, str(root), s, args.duration, args.rate, args.regenerate) for n in names for s in seeds]
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            generated = list(pool.map(_generate_one, jobs))
    else:
        generated = []
        for job in jobs:
            generated.append(_generate_one(job))
            name, seed, _, fresh, sec = generated[-1]
            print(f"  {name} seed {seed}: {'generated' if fresh else 'cached'} ({sec:.1f} s)", flush=True)
    print(f"cases ready in {time.perf_counter() - t0:.1f} s under {root}")

    qcar = Path(args.qcar)
    QCAR_FOR_GREYBOX[0] = qcar
    have = args.rescore or qcar_has_diagnose(qcar)
    if not have:
        print(f"`{qcar} diagnose` is not available: scoring the generated cases only")
    c_loop = build_c_loop(out) if have and not args.rescore else None
    rows = []
    for name, seed, d, _, _ in generated:
        d = Path(d)
        tr = json.loads((d / "truth.json").read_text())
        if args.rescore:
            diag, improved, seconds, error = read_diagnosis(d)
            c_loop_ns = c_loop_of(d)
        elif have:
            diag, improved, seconds, error = run_diagnose(qcar, d)
            c_loop_ns = time_c_loop(c_loop)
            record_c_loop(d, c_loop_ns)
            speed = f", C loop {c_loop_ns:.0f} ns per step after it" if c_loop_ns else ""
            print(f"  {name} seed {seed}: diagnosed in {seconds:.1f} s{speed}" + (f" ({error})" if error else ""),
                  flush=True)
        else:
            diag, improved, seconds, error = None, None, 0.0, "qcar diagnose not available"
            c_loop_ns = None
        rows.append(score(tr, diag, improved, seconds, error, d))
        rows[-1]["c_loop_ns"] = c_loop_ns

    table = markdown(rows, have)
    missed = missed_targets(rows)
    summary = "Missed targets:\n" + "\n".join(f"- {m}" for m in missed) if missed else "All targets met."
    summary = runtime_line(rows) + "\n\n" + summary
    text = (f"Diagnosis benchmark: {len(rows)} recordings from `scripts/truth.py` (seeds {args.seeds}), "
            f"{args.duration:g} s at {args.rate:g} Hz unless the case has its own (the rigs: 30 s at 500 Hz).\n\n"
            + table + "\n\n" + summary + "\n")
    print()
    print(text)
    (out / "diagnosis.md").write_text(text)
    (out / "diagnosis.json").write_text(json.dumps(rows, indent=2) + "\n")
    per_case = readme_table(rows)
    (out / "readme_table.md").write_text(per_case + "\n\n" + summary + "\n")
    print(f"written: {out / 'diagnosis.md'}, {out / 'diagnosis.json'}, {out / 'readme_table.md'}")
    if args.readme:
        write_readme(per_case, summary)
        print("docs/benchmarks.md: table replaced")
    return 0


if __name__ == "__main__":
    sys.exit(main())
