"""README's "Your own take" block, run as written on a simulated take."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).parents[1]


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


def test_readme_own_take_block_runs_on_a_take_with_a_long_occlusion(
    tmp_path, monkeypatch
):
    # With GapFiller(max_gap="0.25s") alone, an occlusion longer than 0.25 s
    # stayed NaN and the segmenter refused the take.
    from sksew.datasets import make_sewing_session
    from sksew.io import write_motive

    (block,) = [b for b in _python_blocks() if 'read_motive("take.csv")' in b]
    markers, _ = make_sewing_session(1, random_state=0)
    frame = markers["frame"].to_numpy()
    hidden = (markers["marker"] == "right_hand") & (frame >= 200) & (frame < 320)
    markers.loc[hidden, ["x", "y", "z"]] = np.nan  # 1 s at 120 Hz
    monkeypatch.chdir(tmp_path)
    write_motive(markers, "take.csv")
    with pytest.warns(UserWarning, match=r"cut out 3 gap\(s\) longer than max_gap"):
        exec(compile(block, "README.md", "exec"), {})
    out = pd.read_csv("labelled.csv")
    assert len(out) == len(markers)
    # Every frame has its motion, except those of the long occlusion.
    missing = out.loc[out["motion"].isna(), "frame"].unique()
    np.testing.assert_array_equal(missing, np.arange(200, 320))
