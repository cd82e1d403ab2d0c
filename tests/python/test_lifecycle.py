"""FMI behaviour through fmpy's low-level API: reset, FMU state (in process and serialized into a
new process), independent instances (interleaved and in threads), tunable parameters mid-run."""

import json
import threading

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import DT, OUTPUTS, PLAUSIBLE, Slave, make_road, rms, road_signal, run_native, run_python

N = 3000  # steps of the low-level runs (3 s at 1 kHz)


@pytest.fixture(scope="module")
def road():
    return make_road(N * DT, seed=11)["road_height"]


def fresh_run(unzipdir, q, start_values=None, name="qcar"):
    s = Slave(unzipdir, name=name)
    s.initialize(start_values, road_height=q[0])
    rows = s.run(q)
    s.free()
    return rows


# ----------------------------------------------------------------------------------------- reset

def test_reset_gives_bit_identical_reruns(unzipdir, road):
    s = Slave(unzipdir)
    start = {"degradation.k2": 0.83, "friction.force": 30.0}
    s.initialize(start, road_height=road[0])
    first = s.run(road)
    s.reset()
    s.initialize(start, road_height=road[0])
    second = s.run(road)
    s.reset()
    # after Reset every variable has its start value again
    s.initialize({}, road_height=road[0])
    assert s.get(["degradation.k2", "friction.force"]) == [1.0, 0.0]
    default = s.run(road)
    s.free()
    assert np.array_equal(first, second), "rerun after Reset differs"
    assert np.array_equal(default, fresh_run(unzipdir, road)), "Reset did not restore the start values"
    assert not np.array_equal(first, default)
    assert np.all(np.isfinite(first))


# ------------------------------------------------------------------------------------- FMU state

RESTORE_SCRIPT = r"""
import sys, json
import numpy as np
from conftest import Slave
unzipdir, state_file, road_file, k0, out_file = sys.argv[1:6]
q = np.load(road_file)
s = Slave(unzipdir, name="restored")
state = s.deserialize(open(state_file, "rb").read())
s.set_state(state)        # as fmpy's simulate_fmu(fmu_state=...): no initialization after restore
s.free_state(state)
rows = s.run(q, k0=int(k0))
np.save(out_file, rows)
print(json.dumps({"errors": s.errors()}))
s.free()
"""


def test_fmu_state_round_trip_in_process_and_in_a_new_process(unzipdir, road, tmp_path):
    m = 1234
    ref = fresh_run(unzipdir, road, {"degradation.k2": 0.9})
    s = Slave(unzipdir)
    s.initialize({"degradation.k2": 0.9}, road_height=road[0])
    head = s.run(road, k1=m)
    state = s.get_state()
    blob = s.serialize(state)
    cont1 = s.run(road, k0=m)
    s.set_state(state)
    cont2 = s.run(road, k0=m)
    # a state restored into the same instance after deserialization continues the same way
    s.set_state(s.deserialize(blob))
    cont3 = s.run(road, k0=m)
    s.free_state(state)
    s.free()
    assert np.array_equal(np.vstack([head, cont1]), ref), "the state getter disturbed the run"
    assert np.array_equal(cont1, cont2), "setFMUstate did not continue identically"
    assert np.array_equal(cont1, cont3), "deserialized state did not continue identically"
    assert isinstance(blob, bytes) and len(blob) > 0

    state_file, road_file, out_file = tmp_path / "state.bin", tmp_path / "road.npy", tmp_path / "rows.npy"
    state_file.write_bytes(blob)
    np.save(road_file, road)
    proc = run_python(RESTORE_SCRIPT, unzipdir, state_file, road_file, m, out_file)
    assert proc.returncode == 0, f"restore in a new process failed:\n{proc.stdout}\n{proc.stderr}"
    assert json.loads(proc.stdout.strip().splitlines()[-1])["errors"] == []
    assert np.array_equal(np.load(out_file), cont1), "the new process continued differently"


def test_fmu_state_rejects_a_corrupted_blob(unzipdir, road):
    s = Slave(unzipdir)
    s.initialize({}, road_height=road[0])
    s.run(road, k1=100)
    state = s.get_state()
    blob = s.serialize(state)
    s.free_state(state)
    before = s.get(OUTPUTS)
    for bad in (blob[: len(blob) // 2], b"\x00" * len(blob), b"x" + blob[1:]):
        assert s.status_of(s.deserialize, bad) >= 3, "a corrupted state blob was accepted"
    assert s.errors(), "no error message for a corrupted state"
    assert s.get(OUTPUTS) == before
    s.free()


# -------------------------------------------------------------------------------- many instances

K2 = [1.0, 0.9, 0.83, 0.7]


def test_four_instances_interleaved_and_in_threads_equal_each_alone(unzipdir, road):
    alone = [fresh_run(unzipdir, road, {"degradation.k2": k}, name=f"alone{i}") for i, k in enumerate(K2)]
    for a, b in zip(alone, alone[1:]):
        assert not np.array_equal(a, b), "different parameters must give different results"

    # interleaved step by step in one thread
    slaves = [Slave(unzipdir, name=f"inter{i}") for i in range(4)]
    for s, k in zip(slaves, K2):
        s.initialize({"degradation.k2": k}, road_height=road[0])
    rows = [np.empty((len(road) - 1, len(OUTPUTS))) for _ in slaves]
    for k in range(len(road) - 1):
        for s, r in zip(slaves, rows):
            r[k] = s.run(road, k0=k, k1=k + 1)[0]
    for s in slaves:
        s.free()
    for i in range(4):
        assert np.array_equal(rows[i], alone[i]), f"interleaved instance {i} (k2 = {K2[i]}) differs"

    # in parallel threads (fmpy's ctypes calls release the GIL)
    slaves = [Slave(unzipdir, name=f"thread{i}") for i in range(4)]
    results, failures = [None] * 4, []
    barrier = threading.Barrier(4)

    def work(i):
        try:
            barrier.wait()
            slaves[i].initialize({"degradation.k2": K2[i]}, road_height=road[0])
            results[i] = slaves[i].run(road)
        except Exception as e:  # reported below
            failures.append((i, repr(e)))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=120)
    for s in slaves:
        s.free()
    assert not failures, failures
    for i in range(4):
        assert np.array_equal(results[i], alone[i]), f"threaded instance {i} (k2 = {K2[i]}) differs"


# ---------------------------------------------------------------------------- tunable parameters

def test_tunable_damper_factor_takes_effect_at_the_next_step(unzipdir, road):
    m, k2_new = 1500, 0.7
    ref = fresh_run(unzipdir, road)
    s = Slave(unzipdir)
    s.initialize({}, road_height=road[0])
    head = s.run(road, k1=m)
    fd_before = s.get(["damper_force"])[0]
    s.set({"degradation.k2": k2_new})
    # outputs read after the change use it: Fd is proportional to k2
    fd_after = s.get(["damper_force"])[0]
    assert fd_before != 0
    assert fd_after == pytest.approx(fd_before * k2_new, rel=1e-12)
    assert s.get(["degradation.k2"]) == [k2_new]
    tail = s.run(road, k0=m)
    s.free()
    changed = np.vstack([head, tail])
    assert np.array_equal(changed[:m], ref[:m]), "rows before the change must be identical"
    assert not np.array_equal(changed[m], ref[m]), "the change must act in the very next step"
    assert rms(changed[m:, 0] - ref[m:, 0]) > 1e-3 * rms(ref[m:, 0])

    # the same change applied by fmpy's own input handling (tunable parameter as an input signal)
    t = np.arange(len(road)) * DT
    k2 = np.where(np.arange(len(road)) >= m, k2_new, 1.0)
    signal = road_signal(t, road, **{"degradation.k2": k2})
    res = simulate_fmu(
        str(unzipdir), fmi_type="CoSimulation", input=signal, output=OUTPUTS,
        output_interval=DT, stop_time=float(t[-1]),
    )
    other = np.column_stack([res[n] for n in OUTPUTS])[1:]
    assert np.array_equal(other, changed), "fmpy's tunable input path gives a different trajectory"


def test_softer_spring_mid_run_makes_the_body_sag(unzipdir):
    """c1 changed at rest: s0 is not recomputed, so the body settles lower by the analytic amount
    (suspension force balance c1' s + c2 s^3 = M2 g with the tire unchanged)."""
    c1, c1_new, c2 = PLAUSIBLE["spring.c1"], 40000.0, PLAUSIBLE["spring.c2"]
    weight = PLAUSIBLE["m2"] * PLAUSIBLE["gravity"]
    s0 = np.roots([c2, 0, c1, -weight])
    s0 = float(s0[np.argmin(abs(s0.imag))].real)
    s1 = np.roots([c2, 0, c1_new, -weight])
    s1 = float(s1[np.argmin(abs(s1.imag))].real)
    expected_sag = -(s1 - s0)  # z2 - z1 = -(s - s0)

    q = np.zeros(9001)
    s = Slave(unzipdir)
    s.initialize({}, road_height=0.0)
    rest = s.run(q, k1=1000)
    assert np.max(np.abs(rest[:, OUTPUTS.index("body_pos")])) < 1e-12
    s.set({"spring.c1": c1_new})
    tail = s.run(q, k0=1000)
    s.free()
    body, wheel = tail[:, OUTPUTS.index("body_pos")], tail[:, OUTPUTS.index("wheel_pos")]
    assert body[0] < 0, "the body must start to sink in the step after the change"
    assert body[-1] == pytest.approx(expected_sag, rel=1e-5)
    assert abs(wheel[-1]) < 1e-7
    assert tail[-1, OUTPUTS.index("spring_force")] == pytest.approx(weight, rel=1e-6)


def test_cs_with_changed_parameter_equals_native_with_it_from_the_start(unzipdir, qcar_bin, tmp_path, road):
    """Sanity link between the two paths: a tunable parameter set before initialization is a start
    value (equilibrium recomputed) and equals the native simulator with that parameter file."""
    params = {"degradation.k3": 0.7, "spring.c1": 45000.0}
    rows = fresh_run(unzipdir, road, params)
    native = run_native(road_signal(np.arange(len(road)) * DT, road), params, tmp_path)
    nat = np.column_stack([native[n] for n in OUTPUTS])[1:]
    assert np.array_equal(rows, nat)
