"""Active suspension in a co-simulation: the QuarterCar FMU with the SkyhookController FMU beside
it, connected once in `cosim/SystemStructure.ssd` (packed by fmu-build into
`target/fmu/QuarterCarSkyhook-fmi{2,3}.ssp` with the FMUs and their `.ssv` parameter sets), run
in two co-simulation tools and against the native closed loop (`qcar simulate --controller`).

Each tool gets the one description in the form it reads:

- libcosim (`libcosimpy`, FMI 2) reads SSP itself: the archive's FMUs, connections and parameter
  bindings (`.ssv`). Its SSP parser (libcosim 0.0.6) requires every connection to start at a
  component, so the system's boundary connections (the road in, the signals out) are left out of
  the copy it loads; the master plays the boundary: an override manipulator sets the car's
  `road_height` before each step (the input the boundary connection names) and a last-value
  observer reads the outputs the boundary connections name.
- fmu_manipulation_toolbox's `fmucontainer` reads an `.ssp` too, but without its parameter
  bindings, so the container's JSON description is generated from the `.ssd` (links, the
  boundary connections as the container's inputs and outputs) and the bound `.ssv` files (start
  values); fmpy then runs the container (FMI 2 or FMI 3 interface, embedding the FMUs of that
  version) with the road as its input.

Coupling: libcosim's fixed-step algorithm and the container's default scheduling step the two
FMUs in parallel (Jacobi: the force held over a step is the controller's output computed from
the car's outputs one step earlier); the container's `sequential` mode steps them one after the
other (Gauss-Seidel). `qcar simulate --controller skyhook --coupling jacobi|gauss-seidel
--control-substeps N` computes either scheme natively on the project's simulation core, and with
many control steps per road sample the continuous closed loop they converge to.

    .venv/bin/python scripts/cosim.py [--out out/cosim] [--class B] [--speed 20] [--duration 20]

writes `OUT/skyhook.png` (body acceleration, suspension travel and actuator force over time,
passive against skyhook), `OUT/table.md` and `table.csv` (ISO 2631-1 a_w, VDV, rms travel, rms
dynamic tire load, from `qcar metrics`), `OUT/agreement.md` (each co-simulation against the
native loop at 1 ms and 0.5 ms on a 5 s class C record, and the halving ratios) and the runs
(`OUT/runs/*.csv`). The functions below are also what `tests/python/test_cosim.py` drives.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
if not TARGET.is_absolute():
    TARGET = REPO / TARGET
FMU_DIR = TARGET / "fmu"
QCAR = TARGET / "release" / "qcar"


def ssp_path(version: int) -> Path:
    return FMU_DIR / f"QuarterCarSkyhook-fmi{version}.ssp"


SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"

# The signals the runs record: the system's outputs (the car's and the controller's).
SIGNALS = ["body_accel", "wheel_accel", "susp_travel", "tire_force", "actuator_force"]


class CosimError(Exception):
    """A co-simulation tool refused the system or a step."""


# ----------------------------------------------------------------------------- the description

@dataclass
class Component:
    name: str
    source: str
    connectors: dict[str, str]  # name -> kind
    bindings: list[str]  # ParameterBinding sources (.ssv paths inside the archive)


@dataclass
class Connection:
    start_element: str | None  # None: the system itself (a system input)
    start_connector: str
    end_element: str | None  # None: the system itself (a system output)
    end_connector: str

    @property
    def internal(self) -> bool:
        return self.start_element is not None and self.end_element is not None


@dataclass
class System:
    name: str
    connectors: dict[str, str]
    components: dict[str, Component]
    connections: list[Connection]
    base_step: float | None = None  # the OSP fixed-step annotation of the DefaultExperiment
    parameters: dict[str, dict[str, object]] = field(default_factory=dict)  # from the bindings

    def inputs(self) -> dict[str, list[tuple[str, str]]]:
        """System input -> the (component, connector) pairs it drives."""
        out: dict[str, list[tuple[str, str]]] = {}
        for c in self.connections:
            if c.start_element is None:
                out.setdefault(c.start_connector, []).append((c.end_element, c.end_connector))
        return out

    def outputs(self) -> dict[str, tuple[str, str]]:
        """System output -> the (component, connector) it comes from."""
        return {c.end_connector: (c.start_element, c.start_connector)
                for c in self.connections if c.end_element is None}


def _connectors(node) -> dict[str, str]:
    block = node.find(f"{{{SSD}}}Connectors")
    if block is None:
        return {}
    return {c.get("name"): c.get("kind") for c in block.findall(f"{{{SSD}}}Connector")}


def parse_ssd(text: str) -> System:
    """The system of an SSP 1.0 `.ssd` (one system, FMU components)."""
    root = ET.fromstring(text)
    system = root.find(f"{{{SSD}}}System")
    components = {}
    for comp in system.find(f"{{{SSD}}}Elements").findall(f"{{{SSD}}}Component"):
        bindings = [b.get("source") for b in comp.findall(f"{{{SSD}}}ParameterBindings/{{{SSD}}}ParameterBinding")
                    if b.get("source")]
        components[comp.get("name")] = Component(comp.get("name"), comp.get("source"), _connectors(comp), bindings)
    connections = [Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                              c.get("endConnector"))
                   for c in system.find(f"{{{SSD}}}Connections").findall(f"{{{SSD}}}Connection")]
    step = None
    fixed = root.find(f"{{{SSD}}}DefaultExperiment/{{{SSD}}}Annotations/{{{SSC}}}Annotation/"
                      f"{{{OSP}}}Algorithm/{{{OSP}}}FixedStepAlgorithm")
    if fixed is not None:
        step = float(fixed.get("baseStepSize"))
    return System(system.get("name"), _connectors(system), components, connections, step)


def parse_ssv(text: str) -> dict[str, object]:
    """The values of an SSP 1.0 parameter set: name -> float, int or bool."""
    root = ET.fromstring(text)
    values: dict[str, object] = {}
    for p in root.find(f"{{{SSV}}}Parameters").findall(f"{{{SSV}}}Parameter"):
        for tag, convert in (("Real", float), ("Integer", int), ("Boolean", lambda s: s in ("true", "1"))):
            v = p.find(f"{{{SSV}}}{tag}")
            if v is not None:
                values[p.get("name")] = convert(v.get("value"))
    return values


def read_ssp(path: Path) -> System:
    """The archive's system, with the values of each component's first parameter binding (the
    set an SSP tool applies by default)."""
    with zipfile.ZipFile(path) as z:
        system = parse_ssd(z.read("SystemStructure.ssd").decode())
        for comp in system.components.values():
            if comp.bindings:
                system.parameters[comp.name] = parse_ssv(z.read(comp.bindings[0]).decode())
    return system


def libcosim_ssd(text: str) -> str:
    """The `.ssd` without its boundary connections (those from or to the system itself), for
    libcosim's parser; everything else unchanged."""
    root = ET.fromstring(text)
    block = root.find(f"{{{SSD}}}System/{{{SSD}}}Connections")
    for c in list(block):
        if c.get("startElement") is None or c.get("endElement") is None:
            block.remove(c)
    for prefix, uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP)):
        ET.register_namespace(prefix, uri)  # libcosim's parser reads the prefixes literally
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


# --------------------------------------------------------------------------------- the road

@dataclass
class Road:
    """A road sampled every `dt` seconds, each sample held over its interval (as `qcar simulate`
    and an importer that sets the input once per step do)."""
    time: np.ndarray
    height: np.ndarray
    csv_path: Path

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0])

    def steps_per_sample(self, step: float) -> int:
        m = round(self.dt / step)
        if m < 1 or abs(m * step - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"the step {step} s does not divide the road's sample interval {self.dt} s")
        return m

    def held(self, step: float) -> np.ndarray:
        """The road value held over each communication step of length `step`."""
        return np.repeat(self.height[:-1], self.steps_per_sample(step))


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    header = next(csv.reader(lines[:1]))
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {h: data[:, i] for i, h in enumerate(header)}


def make_road(path: Path, road_class: str, speed: float, duration: float, seed: int = 1,
              rate: float = 1000.0) -> Road:
    """An ISO 8608 road from `qcar road`."""
    run([str(QCAR), "road", "--class", road_class, "--speed", repr(speed), "--duration", repr(duration),
         "--rate", repr(rate), "--seed", str(seed), "--out", str(path)])
    columns = read_csv(path)
    return Road(columns["time"], columns["road_height"], path)


def run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    if proc.returncode != 0:
        raise CosimError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc


# ------------------------------------------------------------------------------ the runs
#
# Every runner returns a dict of arrays: `time` and the SIGNALS at the road's sample times after
# t0 (t0 + dt, ..., t_end), i.e. one row per road interval.

def run_native(road: Road, workdir: Path, params: dict | str = "plausible", c_sky=None, c_ground=None,
               force_max=None, coupling: str = "gauss-seidel", substeps: int = 1,
               controller: bool = True) -> dict[str, np.ndarray]:
    """`qcar simulate` with the controller law closing the loop natively (src/control.rs)."""
    workdir.mkdir(parents=True, exist_ok=True)
    out = workdir / f"native-{coupling}-{substeps}.csv"
    if isinstance(params, dict):
        param_file = workdir / "params.json"
        param_file.write_text(json.dumps(params))
        params = str(param_file)
    cmd = [str(QCAR), "simulate", "--params", params, "--road", str(road.csv_path), "--out", str(out)]
    if controller:
        cmd += ["--controller", "skyhook", "--coupling", coupling, "--control-substeps", str(substeps)]
        for flag, value in (("--c-sky", c_sky), ("--c-ground", c_ground), ("--force-max", force_max)):
            if value is not None:
                cmd += [flag, repr(float(value))]
    run(cmd, timeout=300)
    columns = read_csv(out)
    if "actuator_force" not in columns:
        columns["actuator_force"] = np.zeros_like(columns["time"])
    return {k: columns[k][1:] for k in ["time", *SIGNALS]}


def run_libcosim(ssp: Path, road: Road, step: float,
                 start: dict[tuple[str, str], float] | None = None) -> dict[str, np.ndarray]:
    """libcosim on the SSP archive (FMI 2) with a fixed step [s]: the archive's parameter sets,
    then the `start` values {(component, variable): value}; the road set on the system input's
    target before each step, the system outputs read after it."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    system = read_ssp(ssp)
    m = road.steps_per_sample(step)
    held = road.held(step)
    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(tmp)
            (Path(tmp) / "SystemStructure.ssd").write_text(libcosim_ssd(z.read("SystemStructure.ssd").decode()))
        # FMI Library reports every FMI 2 `independent` variable without a start value as an
        # error while loading (the standard forbids that start value): silence the load only.
        log_output_level(CosimLogLevel.FATAL)
        try:
            execution = CosimExecution.from_ssp_file(tmp, step_size=round(step * 1e9))
        except AssertionError as e:
            raise CosimError(f"libcosim cannot load {ssp}: {e}") from e
        finally:
            log_output_level(CosimLogLevel.WARNING)
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
        refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
                for name, i in index.items()}
        manipulator = CosimManipulator.create_override()
        execution.add_manipulator(manipulator=manipulator)
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer=observer)
        (road_target,) = system.inputs()["road_height"]
        road_slave, road_ref = index[road_target[0]], refs[road_target[0]][road_target[1]]
        for (component, name), value in (start or {}).items():
            if not execution.real_initial_value(index[component], refs[component][name], float(value)):
                raise CosimError(f"libcosim refused the start value {component}.{name} = {value}")
        execution.real_initial_value(road_slave, road_ref, float(held[0]))
        sources = system.outputs()
        reads = {name: (index[sources[name][0]], refs[sources[name][0]][sources[name][1]]) for name in SIGNALS}
        rows = np.empty((len(held), len(SIGNALS)))
        for k, q in enumerate(held):
            manipulator.slave_real_values(road_slave, [road_ref], [float(q)])
            if not execution.step():
                raise CosimError(f"libcosim step {k} failed: {execution.status()}")
            for j, name in enumerate(SIGNALS):
                slave, ref = reads[name]
                rows[k, j] = observer.last_real_values(slave, [ref])[0]
        execution.stop()
    out = {"time": road.time[1:]}
    for j, name in enumerate(SIGNALS):
        out[name] = rows[m - 1::m, j]
    return out


def container_description(ssp: Path, step: float, sequential: bool = False,
                          start: dict[tuple[str, str], object] | None = None) -> dict:
    """The fmucontainer JSON description of the archive's system: its FMUs (by file name),
    internal connections as links, boundary connections as the container's inputs and outputs,
    the bound parameter sets (then `start`) as start values, a fixed internal step."""
    system = read_ssp(ssp)
    file_of = {name: Path(c.source).name for name, c in system.components.items()}
    values: dict[tuple[str, str], object] = {}
    for component, parameters in system.parameters.items():
        for name, value in parameters.items():
            values[(component, name)] = value
    values.update(start or {})

    def text(value):
        if isinstance(value, bool):
            return "true" if value else "false"
        return repr(value) if isinstance(value, float) else str(value)

    return {
        "name": f"{system.name}.fmu",
        "step_size": step,
        "sequential": sequential,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "fmu": [file_of[name] for name in system.components],
        "link": [[file_of[c.start_element], c.start_connector, file_of[c.end_element], c.end_connector]
                 for c in system.connections if c.internal],
        "input": [[c.start_connector, file_of[c.end_element], c.end_connector]
                  for c in system.connections if c.start_element is None],
        "output": [[file_of[c.start_element], c.start_connector, c.end_connector]
                   for c in system.connections if c.end_element is None],
        "start": [[file_of[comp], name, text(v)] for (comp, name), v in values.items()],
    }


def build_container(ssp: Path, version: int, workdir: Path, step: float, sequential: bool = False,
                    start: dict[tuple[str, str], object] | None = None) -> Path:
    """An FMU container (FMI `version` interface) of the archive's FMUs, made by `fmucontainer`
    from the description generated from the archive."""
    workdir.mkdir(parents=True, exist_ok=True)
    description = container_description(ssp, step, sequential, start)
    with zipfile.ZipFile(ssp) as z:
        for comp in read_ssp(ssp).components.values():
            (workdir / Path(comp.source).name).write_bytes(z.read(comp.source))
    name = f"container-fmi{version}.json"
    (workdir / name).write_text(json.dumps(description, indent=1))
    tool = Path(sys.executable).parent / "fmucontainer"
    run([str(tool if tool.exists() else "fmucontainer"), "-container", name, "-fmu-directory", str(workdir),
         "-fmi", str(version)], cwd=workdir, timeout=300)
    container = workdir / description["name"]
    if not container.exists():
        raise CosimError(f"fmucontainer wrote no {container}")
    return container


def build_container_from_ssp(ssp: Path, version: int, workdir: Path, step: float) -> Path:
    """The container `fmucontainer` makes from the `.ssp` archive itself (its connections; it
    does not apply the parameter bindings, so the FMUs keep their start values)."""
    workdir.mkdir(parents=True, exist_ok=True)
    local = workdir / ssp.name
    shutil.copy(ssp, local)
    tool = Path(sys.executable).parent / "fmucontainer"
    run([str(tool if tool.exists() else "fmucontainer"), "-container", f"{local.name}:{step!r}",
         "-fmu-directory", str(workdir), "-fmi", str(version)], cwd=workdir, timeout=300)
    container = local.with_suffix(".fmu")
    if not container.exists():
        raise CosimError(f"fmucontainer wrote no {container}")
    return container


def run_container(container: Path, road: Road, step: float) -> dict[str, np.ndarray]:
    """fmpy on the container: the road set as its input once per step, held over it."""
    from fmpy import simulate_fmu

    m = road.steps_per_sample(step)
    held = road.held(step)
    signal = np.zeros(len(held), dtype=[("time", np.float64), ("road_height", np.float64)])
    signal["time"] = np.arange(len(held)) * step
    signal["road_height"] = held
    result = simulate_fmu(str(container), input=signal, step_size=step, output_interval=step,
                          stop_time=len(held) * step, output=["time", *SIGNALS])
    out = {"time": road.time[1:]}
    for name in SIGNALS:
        out[name] = np.asarray(result[name], dtype=float)[m::m]
    if len(out[SIGNALS[0]]) != len(out["time"]):
        raise CosimError(f"the container gave {len(result)} rows for {len(held)} steps")
    return out


def run_system_in_container(ssp: Path, version: int, workdir: Path, road: Road, step: float,
                            sequential: bool = False,
                            start: dict[tuple[str, str], object] | None = None) -> dict[str, np.ndarray]:
    """`build_container`, then `run_container` on it."""
    return run_container(build_container(ssp, version, workdir, step, sequential, start), road, step)


def run_bare_fmu(version: int, road: Road, step: float, start: dict | None = None) -> dict[str, np.ndarray]:
    """The QuarterCar FMU alone in fmpy (no controller: actuator_force stays 0)."""
    from fmpy import simulate_fmu

    m = road.steps_per_sample(step)
    held = road.held(step)
    signal = np.zeros(len(held), dtype=[("time", np.float64), ("road_height", np.float64)])
    signal["time"] = np.arange(len(held)) * step
    signal["road_height"] = held
    outputs = [s for s in SIGNALS if s != "actuator_force"]
    result = simulate_fmu(str(FMU_DIR / f"QuarterCar-fmi{version}.fmu"), input=signal, step_size=step,
                          output_interval=step, stop_time=len(held) * step, start_values=start or {},
                          output=["time", *outputs])
    out = {"time": road.time[1:], "actuator_force": np.zeros(len(road.time) - 1)}
    for name in outputs:
        out[name] = np.asarray(result[name], dtype=float)[m::m]
    return out


# ---------------------------------------------------------------------------- comparisons

def rms(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def relative_error(got: dict, ref: dict, name: str) -> float:
    """rms(got - ref) / rms(ref) of one signal."""
    return rms(got[name] - ref[name]) / rms(ref[name])


STEPS = (0.001, 0.0005)  # the co-simulation steps compared [s]
REFERENCE_SUBSTEPS = 64  # control steps per 1 ms road sample of the native reference
COMPARED = ("body_accel", "susp_travel")
PASSIVE = {("controller", "c_sky"): 0.0, ("controller", "c_ground"): 0.0}


def agreement(road: Road, workdir: Path, sequential_container: bool = True) -> list[dict]:
    """Each co-simulation at each step against (a) the native loop with the same coupling and
    control step (the same discrete scheme: round-off only) and (b) the native continuous-limit
    reference (`REFERENCE_SUBSTEPS` Gauss-Seidel control steps per road sample): its coupling
    error. One dict per (tool, step)."""
    reference = run_native(road, workdir / "native", coupling="gauss-seidel", substeps=REFERENCE_SUBSTEPS)
    tools = [("libcosim FMI 2", "jacobi", lambda step: run_libcosim(ssp_path(2), road, step))]
    for version in (2, 3):
        for sequential in ((False, True) if sequential_container else (False,)):
            def container_run(step, version=version, sequential=sequential):
                tag = f"fmi{version}-{'seq' if sequential else 'par'}-{step * 1e6:.0f}us"
                container = build_container(ssp_path(version), version, workdir / tag, step, sequential)
                return run_container(container, road, step)
            label = f"fmucontainer FMI {version}" + (" sequential" if sequential else "")
            tools.append((label, "gauss-seidel" if sequential else "jacobi", container_run))
    rows = []
    for label, coupling, runner in tools:
        for step in STEPS:
            got = runner(step)
            substeps = road.steps_per_sample(step)
            same = run_native(road, workdir / "native", coupling=coupling, substeps=substeps)
            row = {"tool": label, "coupling": coupling, "step": step}
            for name in COMPARED:
                row[f"same_{name}"] = relative_error(got, same, name)
                row[f"coupling_{name}"] = relative_error(got, reference, name)
            rows.append(row)
    for row in rows:
        coarse = next(r for r in rows if r["tool"] == row["tool"] and r["step"] == STEPS[0])
        for name in COMPARED:
            row[f"ratio_{name}"] = row[f"coupling_{name}"] / coarse[f"coupling_{name}"]
    return rows


def agreement_markdown(rows: list[dict], road_text: str) -> str:
    lines = [
        f"Each co-simulation of `QuarterCarSkyhook` (c_sky = 2500 N s/m) on {road_text}, against the native "
        "closed loop (`qcar simulate --controller skyhook`). *Same scheme*: the native loop with the tool's "
        "coupling and control step; *coupling error*: against the native continuous-limit reference "
        f"({REFERENCE_SUBSTEPS} control steps per 1 ms road sample). rms(difference) / rms(reference); "
        "ratio: the error at 0.5 ms over the error at 1 ms.",
        "",
        "| tool | coupling | step | same scheme body_accel | same scheme susp_travel "
        "| coupling error body_accel | coupling error susp_travel | ratio body_accel | ratio susp_travel |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = "" if r["step"] == STEPS[0] else f"{r['ratio_body_accel']:.3f}"
        ratio2 = "" if r["step"] == STEPS[0] else f"{r['ratio_susp_travel']:.3f}"
        lines.append(f"| {r['tool']} | {r['coupling']} | {r['step'] * 1e3:g} ms | {r['same_body_accel']:.1e} "
                     f"| {r['same_susp_travel']:.1e} | {r['coupling_body_accel']:.2e} "
                     f"| {r['coupling_susp_travel']:.2e} | {ratio} | {ratio2} |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------- figure and table

def metrics(run_csv: Path, params: str = "plausible") -> dict:
    proc = run([str(QCAR), "metrics", str(run_csv), "--params", params], timeout=120)
    return json.loads(proc.stdout)


def write_run(path: Path, result: dict) -> None:
    """A run as CSV (time, the SIGNALS), for `qcar metrics`."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *SIGNALS])
        for k in range(len(result["time"])):
            w.writerow([repr(float(result["time"][k]))] + [repr(float(result[s][k])) for s in SIGNALS])


def figure(path: Path, runs: dict[str, dict], window: tuple[float, float], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8.5), sharex=True)
    styles = {"passive": dict(color="0.45", lw=1.0), "skyhook": dict(color="tab:red", lw=1.0)}
    t = runs["passive"]["time"]
    sel = (t >= window[0]) & (t <= window[1])
    for label, result in runs.items():
        axes[0].plot(t[sel], result["body_accel"][sel], label=label, **styles[label])
        axes[1].plot(t[sel], 1e3 * result["susp_travel"][sel], label=label, **styles[label])
        axes[2].plot(t[sel], result["actuator_force"][sel], label=label, **styles[label])
    axes[0].set_ylabel("body acceleration [m/s²]")
    axes[1].set_ylabel("suspension travel [mm]\n(+ rebound)")
    axes[2].set_ylabel("actuator force [N]\n(+ pushes apart)")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO / "out" / "cosim")
    parser.add_argument("--class", dest="road_class", default="B", help="ISO 8608 road class (default B)")
    parser.add_argument("--speed", type=float, default=20.0, help="[m/s] (default 20)")
    parser.add_argument("--duration", type=float, default=20.0, help="[s] (default 20)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--c-sky", type=float, default=2500.0, help="[N s/m] (default: the FMU's 2500)")
    parser.add_argument("--no-agreement", action="store_true", help="skip the agreement study (agreement.md)")
    args = parser.parse_args(argv)
    for path in (ssp_path(2), ssp_path(3), QCAR):
        if not path.exists():
            parser.error(f"{path} not found: run `cargo build --release --workspace && cargo run --release -p fmu-build`")
    if not (math.isfinite(args.c_sky) and args.c_sky >= 0):
        parser.error(f"--c-sky {args.c_sky} must be finite and >= 0")
    if not (math.isfinite(args.duration) and args.duration > 1.0):
        parser.error(f"--duration {args.duration} must be > 1 s")
    out = args.out
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        road = make_road(work / "road.csv", args.road_class, args.speed, args.duration, args.seed)
        step = 0.001
        skyhook = {("controller", "c_sky"): args.c_sky}
        print(f"libcosim (FMI 2, {step * 1e3:g} ms): passive and skyhook, class {args.road_class} at {args.speed:g} m/s, "
              f"{args.duration:g} s", flush=True)
        runs = {"passive": run_libcosim(ssp_path(2), road, step, PASSIVE),
                "skyhook": run_libcosim(ssp_path(2), road, step, skyhook)}
        print("fmucontainer (FMI 3) and the native loop", flush=True)
        container = build_container(ssp_path(3), 3, work / "container", step, start=skyhook)
        checks = {"fmucontainer FMI 3": run_container(container, road, step),
                  "native (Jacobi, 1 ms)": run_native(road, work / "native", c_sky=args.c_sky, coupling="jacobi"),
                  "native (continuous limit)": run_native(road, work / "native", c_sky=args.c_sky,
                                                          substeps=REFERENCE_SUBSTEPS)}
        (out / "runs").mkdir(parents=True, exist_ok=True)
        table = []
        for label, result in runs.items():
            run_csv = out / "runs" / f"{label}-libcosim.csv"
            write_run(run_csv, result)
            m = metrics(run_csv)
            table.append({"run": label, "a_w": m["weighted_rms_body_accel"], "vdv": m["vdv"],
                          "rms_susp_travel_mm": 1e3 * m["rms_susp_travel"],
                          "rms_dynamic_tire_load": m["rms_dynamic_tire_load"],
                          "relative_dynamic_tire_load": m["relative_dynamic_tire_load"],
                          "rms_actuator_force": rms(result["actuator_force"]),
                          "peak_actuator_force": float(np.max(np.abs(result["actuator_force"])))})
        figure(out / "skyhook.png", runs, (min(5.0, args.duration / 2), min(10.0, args.duration)),
               f"QuarterCar + SkyhookController (c_sky = {args.c_sky:g} N s/m) in libcosim (FMI 2, 1 ms), "
               f"ISO 8608 class {args.road_class} road at {args.speed:g} m/s")
        lines = [
            f"ISO 8608 class {args.road_class} road at {args.speed:g} m/s, {args.duration:g} s (seed {args.seed}), "
            f"libcosim FMI 2 at {step * 1e3:g} ms, `plausible` car, SkyhookController c_sky = {args.c_sky:g} N s/m "
            "(passive: c_sky = 0); metrics from `qcar metrics`.",
            "",
            "| run | a_w (ISO 2631-1 Wk) [m/s²] | VDV [m/s^1.75] | rms susp. travel [mm] | rms dyn. tire load [N] "
            "| rel. dyn. tire load | rms / peak actuator force [N] |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in table:
            lines.append(f"| {r['run']} | {r['a_w']:.3f} | {r['vdv']:.3f} | {r['rms_susp_travel_mm']:.2f} "
                         f"| {r['rms_dynamic_tire_load']:.0f} | {r['relative_dynamic_tire_load']:.3f} "
                         f"| {r['rms_actuator_force']:.0f} / {r['peak_actuator_force']:.0f} |")
        p, s = table
        lines.append(f"| skyhook / passive | {s['a_w'] / p['a_w']:.2f} | {s['vdv'] / p['vdv']:.2f} "
                     f"| {s['rms_susp_travel_mm'] / p['rms_susp_travel_mm']:.2f} "
                     f"| {s['rms_dynamic_tire_load'] / p['rms_dynamic_tire_load']:.2f} | | |")
        lines += ["", "The skyhook run against other computations of the same closed loop "
                  "(rms(difference) / rms(libcosim)):", "",
                  "| against | body_accel | susp_travel |", "|---|---|---|"]
        for label, other in checks.items():
            lines.append(f"| {label} | {relative_error(other, runs['skyhook'], 'body_accel'):.1e} "
                         f"| {relative_error(other, runs['skyhook'], 'susp_travel'):.1e} |")
        (out / "table.md").write_text("\n".join(lines) + "\n")
        with open(out / "table.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
        print("\n".join(lines))
        if not args.no_agreement:
            print("\nagreement study: 5 s class C road at 20 m/s, 1 ms and 0.5 ms", flush=True)
            short = make_road(work / "roadC.csv", "C", 20.0, 5.0, seed=3)
            rows = agreement(short, work / "agreement")
            text = agreement_markdown(rows, "a 5 s ISO 8608 class C road at 20 m/s (seed 3)")
            (out / "agreement.md").write_text(text)
            print(text)
    print(f"wrote {out / 'skyhook.png'}, {out / 'table.md'}, {out / 'table.csv'}"
          + ("" if args.no_agreement else f", {out / 'agreement.md'}"))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CosimError as e:
        print(f"cosim.py: error: {e}", file=sys.stderr)
        sys.exit(2)
