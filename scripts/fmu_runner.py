"""Drives the QuarterCar FMI 3 FMU with fmpy's low-level `FMU3Slave`: the runner that
scripts/study.py and scripts/sweep.py share.

Parameters go in as start values, the road as input held over each communication step (one step
per road sample), and a run the FMU stops with an error (a diverging state, a set without a
static equilibrium) keeps its samples up to the last good step and reports why, rather than
being lost.
"""

import atexit
import json
import os
import shutil
import zipfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
if not os.path.isabs(TARGET):
    TARGET = os.path.join(ROOT, TARGET)
QCAR = os.path.join(TARGET, "release", "qcar")
FMU = os.path.join(TARGET, "fmu", "QuarterCar-fmi3.fmu")

OUTPUTS = ["body_accel", "wheel_accel", "body_pos", "wheel_pos", "body_vel", "wheel_vel",
           "susp_travel", "tire_compression", "spring_force", "damper_force", "tire_force",
           "susp_force"]


def parameter_set(name, fmu_path=FMU):
    """A built-in set as packaged in the FMU's resources (every parameter, FMI names)."""
    with zipfile.ZipFile(fmu_path) as z:
        return json.loads(z.read(f"resources/{name}.json"))


def read_road(path):
    """A road CSV (`qcar road`): structured array of time, road_height, road_velocity."""
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    road = np.zeros(len(data), dtype=[("time", float), ("road_height", float), ("road_velocity", float)])
    for name in road.dtype.names:
        road[name] = data[:, names.index(name)]
    return road


_EXTRACTED = {}


def _unpacked(fmu_path):
    """The FMU's model description and unpacked folder, once per process and FMU (removed when
    the process ends, so long-lived workers do not leave a folder per run)."""
    if fmu_path not in _EXTRACTED:
        from fmpy import extract, read_model_description
        folder = extract(fmu_path)
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        _EXTRACTED[fmu_path] = (read_model_description(folder), folder)
    return _EXTRACTED[fmu_path]


def run_fmu(road, params, outputs=OUTPUTS, fmu_path=FMU, instance_name="qcar", actuator_force=None):
    """One Co-Simulation run of the FMI 3 FMU over `road` (structured array as `read_road`, or a
    mapping of the same arrays), with `actuator_force` (one value per road sample, held as the
    road) as the actuator input when given.

    Returns `(rows, failure, messages)`: `rows` is an (n, len(outputs)) array, one row per road
    sample up to the last good step (row 0 is the initial state); `failure` is None or
    {"time_s", "message"}; `messages` every text the FMU logged."""
    from fmpy.fmi3 import FMU3Slave

    md, unzipped = _unpacked(fmu_path)
    var = {v.name: v for v in md.modelVariables}
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode("utf-8", "replace"))

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    fmu.instantiate(logMessage=log, loggingOn=False)
    try:
        for name, value in params.items():
            v = var[name]
            {"Float64": fmu.setFloat64, "Int32": fmu.setInt32, "Boolean": fmu.setBoolean}[v.type](
                [v.valueReference], [bool(value) if v.type == "Boolean" else value])
        columns = [road["road_height"], road["road_velocity"]]
        names = ["road_height", "road_velocity"]
        if actuator_force is not None:
            columns.append(np.asarray(actuator_force, dtype=float))
            names.append("actuator_force")
        inputs = [var[n].valueReference for n in names]
        output_refs = [var[n].valueReference for n in outputs]
        count = len(road["time"])
        rows = np.empty((count, len(outputs)))
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64(inputs, [float(c[0]) for c in columns])
        try:
            fmu.exitInitializationMode()
        except Exception:  # no static equilibrium: the FMU's log says why
            return rows[:0], {"time_s": 0.0, "message": messages[-1] if messages else
                              "fmi3ExitInitializationMode failed"}, messages
        rows[0] = fmu.getFloat64(output_refs)
        n = count
        failure = None
        for k in range(count - 1):
            t, h = road["time"][k], road["time"][k + 1] - road["time"][k]
            fmu.setFloat64(inputs, [float(c[k]) for c in columns])
            try:
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            except Exception:  # the FMU's error status; its logged message says why
                failure = {"time_s": float(t), "message": messages[-1] if messages else "fmi3DoStep failed"}
                n = k + 1
                break
            rows[k + 1] = fmu.getFloat64(output_refs)
        if failure is None:
            fmu.terminate()
        return rows[:n], failure, messages
    finally:
        fmu.freeInstance()


def write_run_csv(path, time, columns):
    """`time` and the named `columns` ({name: array}) as CSV, full precision, written atomically
    (a reader never sees half a file)."""
    table = np.column_stack([time] + list(columns.values()))
    tmp = f"{path}.partial"
    np.savetxt(tmp, table, delimiter=",", header=",".join(["time", *columns]), comments="", fmt="%.17g")
    os.replace(tmp, path)
