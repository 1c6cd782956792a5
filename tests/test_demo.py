"""``sksew demo`` runs every stage and reports what it found."""

import io
import re

import pytest

from sksew._demo import run_demo


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out, progress = io.StringIO(), []
    folder = tmp_path_factory.mktemp("demo")
    assert run_demo(seed=0, file=out, out_dir=folder, progress=progress.append) == 0
    return out.getvalue(), folder, progress


@pytest.fixture(scope="module")
def report(demo):
    return demo[0]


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


FIGURES = [
    "calibration.png",
    "pickup_forces.png",
    "segmentation.png",
    "hand_paths.png",
    "motion_primitives.png",
]


@pytest.mark.slow
def test_demo_out_writes_the_figures_and_the_takes(demo):
    _, folder, progress = demo
    for name in FIGURES:
        assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"wrote {folder / name}" in progress
    assert sorted(p.name for p in (folder / "takes").iterdir()) == [
        f"task_{k}.csv" for k in range(5)
    ]


@pytest.mark.slow
def test_demo_segments_csv_matches_the_report(demo):
    import pandas as pd

    report, folder, _ = demo
    table = pd.read_csv(folder / "segments.csv")
    found = int(re.search(r"boundaries: (\d+) found", report).group(1))
    # merged segments: one per trial more than the boundaries between classes
    assert len(table) == found + table["file"].nunique()
    assert sorted(set(table["file"])) == [
        str(folder / "takes" / f"task_{k}.csv") for k in range(5)
    ]
    assert (table.groupby("file")["first_frame"].min() == 0).all()


@pytest.mark.slow
def test_demo_reports_progress_of_the_segmentation(demo):
    _, _, progress = demo
    assert any(line.startswith("segmenting the session: 8") for line in progress)
