"""``sksew demo`` runs every stage and reports what it found."""

import io
import re

import pytest

from sksew._demo import run_demo


@pytest.fixture(scope="module")
def report():
    out = io.StringIO()
    assert run_demo(seed=0, file=out) == 0
    return out.getvalue()


@pytest.mark.slow
def test_demo_reports_calibration_for_four_operators(report):
    rows = re.findall(
        r"^\s+(\d)\s+[\d.]+\s+[\d.]+\s+([\d.]+) -> ([\d.]+) N", report, re.M
    )
    assert [int(op) for op, _, _ in rows] == [0, 1, 2, 3]
    assert all(float(after) < float(before) for _, before, after in rows)


@pytest.mark.slow
def test_demo_motive_round_trip_is_exact(report):
    assert "read back with read_motive: max difference 0.000 mm" in report


@pytest.mark.slow
def test_demo_segments_session_into_motions(report):
    accuracy = float(re.search(r"frame accuracy ([\d.]+) against", report).group(1))
    assert accuracy >= 0.95


@pytest.mark.slow
def test_demo_classifies_pickup_trials(report):
    means = re.search(r"thumb (\d+)%, index finger (\d+)%, both fingers (\d+)%", report)
    assert means is not None
    assert all(70 <= int(value) <= 100 for value in means.groups())
