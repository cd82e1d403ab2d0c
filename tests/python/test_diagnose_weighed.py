"""The manual weighed against missing physics (issue 29), on recordings of the truth generator
(scripts/truth.py, independent of the tool's model) scored as the benchmark scores them
(scripts/bench_diagnosis.py): a rig whose manual is three times off, diagnosed with no flag, gets
its manual calibrated; an acceleration differentiated from its encoder on such a rig is no
mismatch; friction and a bottoming bump stop on a right manual are both named and the manual
kept. Its own module, so that pytest-xdist runs it beside test_diagnose_bench.py.
"""

from __future__ import annotations

from test_diagnose_bench import bench_diagnosis, diagnose, qcar  # noqa: F401 (qcar: the fixture)


def test_a_rig_whose_manual_is_off_is_calibrated_without_a_flag(tmp_path, qcar):
    """The escalation against independent truth: the rig diagnosed with no flag but
    --validate-with, its manual off by up to 3 times. The wear cannot take that in its range, the
    calibrated manual wins the weighing, and the rates as improved.json has them in effect are the
    rig's; the model alone predicts the second recording at most as badly as a linear grey-box."""
    tr, diag, row = diagnose("rig_no_flag", tmp_path, qcar, seed=1)
    assert row["verdict"] == "clean", diag["findings"]
    escalated = diag["calibration"]["escalated"]
    assert escalated is not None and escalated["kept"] is True, escalated
    assert {h["name"] for h in escalated["hypotheses"]} >= {"wear", "manual"}, escalated
    for e in row["estimates"]:
        assert e["ok"], e
    # the manual is that far off: its rates flagged beyond two tolerances where the truth is
    flagged = {b["name"] for b in row["beyond_tolerance"]}
    assert all(b["true_beyond"] for b in row["beyond_tolerance"]), row["beyond_tolerance"]
    assert flagged, diag["calibration"]["parameters"]
    assert row["greybox_ratio"] <= bench_diagnosis.GREYBOX_TARGET, row


def test_an_acceleration_differentiated_from_its_encoder_is_no_mismatch(tmp_path, qcar):
    """A Savitzky-Golay second derivative of the body encoder (truth.py's derived channel, its
    noise included) beside the encoders of a rig whose manual is off: band-limited, judged in its
    band, nothing found, not unexplained."""
    tr, diag, row = diagnose("rig_derived_accel", tmp_path, qcar, seed=1, against_truth=False)
    assert "body_accel" in diag["recording"]["band_limited"], diag["recording"]
    assert row["verdict"] == "clean", (diag["findings"], diag["unexplained"])
    for e in row["estimates"]:
        assert e["ok"], e


def test_friction_and_a_bottoming_bump_stop_are_both_named_on_a_right_manual(tmp_path, qcar):
    """A compound case with independent truth (issue 29): strut friction and a bump stop the
    humps hit, lift-off in the car and in the baseline, the nominal data right. The wear-only
    calibration takes both for a stiffer spring and a stronger damper; the weighing keeps the
    manual as given, both effects are named with their parameters, no correction stands in for
    either, and no base rate is moved beyond two tolerances."""
    tr, diag, row = diagnose("friction_bump_stop", tmp_path, qcar, seed=1, duration=60.0, rate=200.0)
    assert row["compound"] and row["named"], row["verdict"]
    assert not row["generic_found"], diag["findings"]
    for p in row["params"]:
        if p["main"]:
            assert p["ok"], p
    assert not [b for b in row["beyond_tolerance"] if not b["true_beyond"]], row["beyond_tolerance"]
    assert diag["unexplained"] is False
    assert row["model_error_improved"] < 0.5 * row["model_error_baseline"], row
