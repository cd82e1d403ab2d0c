"""Bad input files end to end (issue 12, "Hardening"): `qcar spectra` and `qcar simulate` refuse
each with exit status 2, one line on stderr naming the file, the line and the column, and write
nothing; a file with a UTF-8 byte-order mark is read as the same file without it; and 1000
mutated files (a fixed seed, about 6 s; `QCAR_MUTATION_CASES=100000` for a longer run) never
make `qcar spectra` panic, hang or leave a partial output.

The expected line of every error is counted here from the text written, not taken from the
tool."""

from __future__ import annotations

import json
import os
import random
import subprocess
import time

import numpy as np
import pytest

FS = 100.0
N = 300
COMMENT = "# source: test_hardening_inputs.py\n"
HEADER = "time,x,y\n"  # line 2
FIRST_ROW_LINE = 3


def rows(n=N, seed=1):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n)
    y = np.convolve(x, [0.5, 0.3, 0.2])[:n]
    return [f"{k / FS!r},{float(a)!r},{float(b)!r}" for k, (a, b) in enumerate(zip(x, y))]


def text_of(lines):
    return COMMENT + HEADER + "".join(line + "\n" for line in lines)


def line_of_row(i):
    """The file line of row i (0-based) in `text_of`."""
    return FIRST_ROW_LINE + i


def run(qcar_bin, *args, timeout=60):
    return subprocess.run([str(qcar_bin), *map(str, args)], capture_output=True, timeout=timeout)


def spectra(qcar_bin, path, out):
    return run(qcar_bin, "spectra", path, "--input", "x", "--output", "y", "--nperseg", 64,
               "--max-lag", 0.5, "--out", out)


def stderr_line(proc):
    text = proc.stderr.decode("utf-8", "replace")
    lines = text.strip("\n").split("\n")
    assert len(lines) == 1, f"not one line on stderr: {text[:2000]!r}"
    return lines[0]


def check_refused(proc, out, *needles, max_len=300):
    assert proc.returncode == 2, (proc.returncode, proc.stdout[:500], proc.stderr[:2000])
    message = stderr_line(proc)
    assert len(message) <= max_len, f"{len(message)} characters: {message[:400]}"
    for needle in needles:
        assert needle in message, f"{needle!r} not in {message!r}"
    assert not out.exists() or not any(out.iterdir()), f"{out} has contents after an error"
    return message


def write(path, data):
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return path


# --------------------------------------------------------------------- each bad input

def test_extra_field_in_a_row(qcar_bin, tmp_path):
    r = rows()
    r[40] += ",7"  # a column nobody reads
    path = write(tmp_path / "extra.csv", text_of(r))
    out = tmp_path / "out"
    check_refused(spectra(qcar_bin, path, out), out, f"{path}:{line_of_row(40)}:", "field 4",
                  "4 fields, the header has 3")


def test_missing_field_in_a_row(qcar_bin, tmp_path):
    r = rows()
    r[40] = ",".join(r[40].split(",")[:2])
    path = write(tmp_path / "missing.csv", text_of(r))
    out = tmp_path / "out"
    check_refused(spectra(qcar_bin, path, out), out, f"{path}:{line_of_row(40)}:", "column 'y'",
                  "missing value")


@pytest.mark.parametrize("cut", ["in_last_field", "after_a_separator", "in_first_field"])
def test_a_file_cut_mid_line(qcar_bin, tmp_path, cut):
    text = text_of(rows())
    last = text.rstrip("\n").rsplit("\n", 1)[1]
    t, x, y = last.split(",")
    head = text[: len(text) - len(last) - 1]
    keep = {"in_last_field": f"{t},{x},{y[:4]}",  # "0.1234" cut to "0.12": still a number
            "after_a_separator": f"{t},{x},",
            "in_first_field": t[:2]}[cut]
    path = write(tmp_path / "cut.csv", head + keep)
    out = tmp_path / "out"
    check_refused(spectra(qcar_bin, path, out), out, f"{path}:{line_of_row(N - 1)}:",
                  "cut off")


def test_a_5_mb_field_is_quoted_in_part(qcar_bin, tmp_path):
    r = rows()
    t, x, _ = r[20].split(",")
    r[20] = f"{t},{x},{'7' * 2_500_000}x{'7' * 2_499_999}"
    path = write(tmp_path / "huge.csv", text_of(r))
    out = tmp_path / "out"
    message = check_refused(spectra(qcar_bin, path, out), out, f"{path}:{line_of_row(20)}:",
                            "column 'y'", "5000000 characters", max_len=300 + len(str(path)))
    assert message.count("7") < 100, message


def test_invalid_utf8_names_its_line(qcar_bin, tmp_path):
    data = text_of(rows()).encode()
    lines = data.split(b"\n")
    bad_line = 57  # 1-based
    lines[bad_line - 1] = lines[bad_line - 1][:5] + b"\xff\xfe" + lines[bad_line - 1][5:]
    path = write(tmp_path / "latin.csv", b"\n".join(lines))
    out = tmp_path / "out"
    check_refused(spectra(qcar_bin, path, out), out, f"{path}:{bad_line}:", "invalid UTF-8",
                  "byte 6 of the line")


def test_a_huge_column_is_refused_naming_it(qcar_bin, tmp_path):
    """1.7976931348623157e308 is a finite number: its spectra are not, and used to come out as
    null arrays with exit status 0. The reader refuses it, at its line (the first row, line 3)."""
    r = [f"{k / FS!r},1.7976931348623157e308,{v.split(',')[2]}" for k, v in enumerate(rows())]
    r[3] = r[3].replace(",1.79", ",-1.79")
    path = write(tmp_path / "big.csv", text_of(r))
    out = tmp_path / "out"
    check_refused(spectra(qcar_bin, path, out), out, f"{path}:3:", "column 'x'", "beyond")


def test_a_byte_order_mark_is_accepted(qcar_bin, tmp_path):
    text = text_of(rows())
    plain = write(tmp_path / "plain.csv", text)
    bom = write(tmp_path / "bom.csv", "\ufeff" + text)
    results = {}
    for name, path in (("plain", plain), ("bom", bom)):
        out = tmp_path / f"out-{name}"
        proc = spectra(qcar_bin, path, out)
        assert proc.returncode == 0, proc.stderr.decode()
        results[name] = json.loads((out / "spectra.json").read_text())
    assert results["bom"] == results["plain"]
    assert results["bom"]["samples"] == N


# --------------------------------------------------------------------- qcar simulate

def road_text(n=200):
    t = (np.arange(n) * 1e-3).tolist()
    q = (0.01 * np.sin(2 * np.pi * 2 * np.array(t))).tolist()
    return "time,road_height\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, q))


def simulate(qcar_bin, road, out, params="plausible"):
    return run(qcar_bin, "simulate", "--params", params, "--road", road, "--out", out)


@pytest.mark.parametrize("case", ["extra", "missing", "cut", "utf8", "huge"])
def test_simulate_refuses_bad_road_files(qcar_bin, tmp_path, case):
    lines = road_text().split("\n")  # line k + 1 of the file is lines[k]
    bad = 31  # 1-based file line of the bad row
    t, q = lines[bad - 1].split(",")
    data, needles = {
        "extra": (f"{t},{q},0", ["field 3", "3 fields, the header has 2"]),
        "missing": (f"{t}", ["column 'road_height'", "missing value"]),
        "utf8": (f"{t},\xff{q}", ["invalid UTF-8"]),
        "huge": (f"{t},{'1' * 5_000_000}.5", ["column 'road_height'", "5000002 characters"]),
        "cut": (None, ["cut off"]),
    }[case]
    if case == "cut":  # inside the time field: fewer fields than the header
        text = "\n".join(lines[:bad - 1]) + "\n" + lines[bad - 1].split(",")[0][:-1]
        payload = text.encode()
    else:
        lines[bad - 1] = data
        payload = "\n".join(lines).encode("latin-1" if case == "utf8" else "utf-8")
    road = write(tmp_path / "road.csv", payload)
    out = tmp_path / "sim" / "out.csv"
    out.parent.mkdir()
    proc = simulate(qcar_bin, road, out)
    check_refused(proc, out.parent, f"{road}:{bad}:", *needles, max_len=300 + len(str(road)))


def test_simulate_reads_a_bom_road_and_parameter_file_like_plain_ones(qcar_bin, tmp_path):
    outputs = {}
    for name, prefix in (("plain", ""), ("bom", "\ufeff")):
        road = write(tmp_path / f"road-{name}.csv", prefix + road_text())
        params = write(tmp_path / f"params-{name}.json", prefix + '{"degradation.k2": 0.83}\n')
        out = tmp_path / f"out-{name}.csv"
        proc = simulate(qcar_bin, road, out, params)
        assert proc.returncode == 0, proc.stderr.decode()
        outputs[name] = out.read_text()
    assert outputs["bom"] == outputs["plain"]
    # ... and the parameter file is applied (not the default 1.0): differs from plausible
    out = tmp_path / "out-default.csv"
    assert simulate(qcar_bin, tmp_path / "road-plain.csv", out).returncode == 0
    assert out.read_text() != outputs["plain"]


def test_simulate_refuses_a_parameter_file_with_invalid_utf8(qcar_bin, tmp_path):
    road = write(tmp_path / "road.csv", road_text())
    params = write(tmp_path / "p.json", b'{\n  "m1": 27.5,\n  "\xe9": 1\n}\n')
    out = tmp_path / "sim" / "out.csv"
    out.parent.mkdir()
    check_refused(simulate(qcar_bin, road, out, params), out.parent, f"{params}:3:",
                  "invalid UTF-8")


# --------------------------------------------------------------------- mutated inputs

SPECIAL = ["1.7976931348623157e308", "-1.7976931348623157e308", "1.8e308", "1e400", "5e-324",
           "NaN", "nan", "inf", "-inf", "1.2e", "-3.5e-0", "", " ", '"', '"1,2"', '"1\n2"', "0x10",
           "+1", ".5", "1.", "#", "\ufeff", "é", "\r", "\n", "\r\n", ",", "\t", "1e-300", "0"]


def mutate(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 5)):
        kind = rng.randrange(9)
        pos = rng.randint(0, len(b))
        if kind == 0:  # random bytes
            b[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif kind == 1:  # truncation
            del b[pos:]
        elif kind == 2:  # a deleted range
            del b[pos:pos + rng.randint(1, 30)]
        elif kind in (3, 4):  # a separator doubled or removed
            seps = [i for i, c in enumerate(b) if c in b",\n"]
            if seps:
                i = rng.choice(seps)
                if kind == 3:
                    b.insert(i, b[i])
                else:
                    del b[i]
        elif kind == 5:  # a field replaced
            starts = [0] + [i + 1 for i, c in enumerate(b) if c in b",\n"]
            s = rng.choice(starts)
            e = s
            while e < len(b) and b[e] not in b",\n":
                e += 1
            if rng.random() < 0.1:
                new = rng.choice("9x.") * rng.randint(100, 100_000)
            else:
                new = rng.choice(SPECIAL)
            b[s:e] = new.encode()
        elif kind == 6:
            b[0:0] = "\ufeff".encode()
        elif kind == 7:  # invalid UTF-8
            b[pos:pos] = rng.choice([b"\xff", b"\xc3", b"\xe2\x82", b"\xed\xa0\x80", b"\x80"])
        elif b:  # one byte replaced
            b[rng.randrange(len(b))] = rng.randrange(256)
    return bytes(b)


def test_mutated_inputs_never_panic_hang_or_write_partly(qcar_bin, tmp_path):
    cases = int(os.environ.get("QCAR_MUTATION_CASES", "1000"))
    rng = random.Random(20261214)
    base = text_of(rows(200)).encode()
    path = tmp_path / "m.csv"
    outcome = {0: 0, 2: 0}
    slowest = 0.0
    for case in range(cases):
        data = mutate(base, rng)
        path.write_bytes(data)
        out = tmp_path / f"out{case}"
        start = time.monotonic()
        proc = spectra(qcar_bin, path, out)
        elapsed = time.monotonic() - start
        slowest = max(slowest, elapsed)
        err = proc.stderr.decode("utf-8", "replace")
        where = f"case {case} (input {data[:300]!r}...)"
        assert "panicked" not in err, f"{where}: {err[:2000]}"
        assert proc.returncode in (0, 2), f"{where}: exit {proc.returncode}: {err[:2000]}"
        assert elapsed < 5.0, f"{where}: {elapsed:.1f} s"
        if proc.returncode == 2:
            message = stderr_line(proc)
            assert len(message) <= 300 + len(str(path)), f"{where}: {message[:400]}"
            assert not out.exists() or not any(out.iterdir()), f"{where}: {out} has contents"
        else:
            assert json.loads((out / "spectra.json").read_text())["samples"] >= 2, where
        outcome[proc.returncode] += 1
    print(f"\n{cases} mutated inputs: {outcome[0]} accepted, {outcome[2]} refused, slowest run "
          f"{slowest:.2f} s")
    assert outcome[2] > 0 and outcome[0] > 0  # both kinds of outcome were exercised


# --------------------------------------------------------------------- huge finite values

def _series(header, columns, n):
    """A file of `n` rows of plausible values for `columns` after `time` (at 200 Hz)."""
    rng = np.random.default_rng(7)
    rows = [[repr(k / 200.0)] + [repr(0.01 * float(v)) for v in rng.standard_normal(len(columns))]
            for k in range(n)]
    return header, rows


COMMANDS = {
    # command: (header, columns after time, rows, arguments after the file, output directory)
    "spectra": ("time,x,y", ["x", "y"], 400,
                lambda f, out: ["spectra", f, "--input", "x", "--output", "y", "--nperseg", 64, "--out", out]),
    # road_velocity and actuator_force are optional columns: read, and checked, when present.
    "simulate": ("time,road_height,road_velocity,actuator_force",
                 ["road_height", "road_velocity", "actuator_force"], 400,
                 lambda f, out: ["simulate", "--params", "plausible", "--road", f, "--out", out / "run.csv"]),
    "metrics": ("time,body_accel,susp_travel,tire_force", ["body_accel", "susp_travel", "tire_force"], 400,
                lambda f, out: ["metrics", f, "--params", "plausible"]),
    "diagnose": ("time,road_height,body_accel,wheel_accel", ["road_height", "body_accel", "wheel_accel"], 4001,
                 lambda f, out: ["diagnose", f, "--baseline", "plausible", "--out", out]),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("value", ["1.7e308", "-1e200", "1e101"])
def test_a_huge_finite_value_is_refused_in_every_column(qcar_bin, tmp_path, command, value):
    """A finite value too large for any sum of squares (issue 22: 1.8e308 in wheel_accel made
    `qcar diagnose` panic) is refused naming the file, its line and its column, in every column
    of every command's input, before anything runs."""
    header, columns, n, args = COMMANDS[command]
    _, rows = _series(header, columns, n)
    for j, column in enumerate(columns, start=1):
        bad = [list(r) for r in rows]
        k = 37 + 11 * j
        bad[k][j] = value
        path = tmp_path / f"{command}-{column}.csv"
        path.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in bad))
        out = tmp_path / f"out-{command}-{column}"
        out.mkdir()
        proc = run(qcar_bin, *args(path, out))
        # the header is line 1, row k is line k + 2
        check_refused(proc, out, f"{path}:{k + 2}:", f"column '{column}'", max_len=300 + len(str(path)))


@pytest.mark.parametrize("value", ["1.7e308", "1e101"])
def test_a_huge_finite_value_in_the_second_recording_of_diagnose_is_refused(qcar_bin, tmp_path,
                                                                           value):
    """`qcar diagnose A --validate-with B`: B is read with A's checks, a value beyond ±1e100 in
    any of its columns refused naming B, its line and its column, before anything runs."""
    header, columns, n, args = COMMANDS["diagnose"]
    _, rows = _series(header, columns, n)
    good = tmp_path / "first.csv"
    good.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in rows))
    for j, column in enumerate(columns, start=1):
        bad = [list(r) for r in rows]
        k = 100 + 13 * j
        bad[k][j] = value
        second = tmp_path / f"second-{column}.csv"
        second.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in bad))
        out = tmp_path / f"out-{column}"
        out.mkdir()
        proc = run(qcar_bin, *args(good, out), "--validate-with", second)
        check_refused(proc, out, f"{second}:{k + 2}:", f"column '{column}'",
                      max_len=300 + len(str(second)))


@pytest.mark.parametrize("value", ["1e100", "-1e100"])
def test_the_largest_magnitude_itself_is_read(qcar_bin, tmp_path, value):
    """±1e100 is the largest magnitude a column may hold (`timeseries::MAX_MAGNITUDE`), not
    beyond it: `qcar spectra` and `qcar metrics` read it and finish."""
    for command in ("spectra", "metrics"):
        header, columns, n, args = COMMANDS[command]
        _, rows = _series(header, columns, n)
        rows[50][1] = value
        path = tmp_path / f"{command}.csv"
        path.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in rows))
        out = tmp_path / f"out-{command}"
        out.mkdir()
        proc = run(qcar_bin, *args(path, out))
        assert proc.returncode == 0, f"{command}: {proc.stderr[:500]}"
