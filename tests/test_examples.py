"""Every gallery example runs headless from start to end."""

import os
import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("plot_*.py"))


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path, monkeypatch, tmp_path):
    pytest.importorskip("matplotlib", reason="examples need the plot extra")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(os.environ, "MPLBACKEND", "Agg")
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")


def _python_blocks(path):
    """The ``.. code-block:: python`` blocks of an rst page, dedented."""
    import textwrap

    blocks, current, inside = [], [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() == ".. code-block:: python":
            inside, current = True, []
            continue
        if inside and line and not line.startswith(" "):
            blocks.append(textwrap.dedent("\n".join(current)))
            inside = False
        elif inside:
            current.append(line)
    if inside:
        blocks.append(textwrap.dedent("\n".join(current)))
    return blocks


GUIDES = ["getting_started.rst"]


@pytest.mark.slow
@pytest.mark.parametrize("name", GUIDES)
def test_guide_code_runs_in_order(name, monkeypatch, tmp_path):
    pytest.importorskip("matplotlib", reason="the guides draw figures")
    pytest.importorskip("skops", reason="the guides save models")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(__file__).parents[1]
    blocks = _python_blocks(root / "docs" / name)
    assert blocks, f"{name} has no python code blocks"
    # The guides read the repository's sample files by their paths from its
    # root, and write what they save to the working folder.
    (tmp_path / "tests").symlink_to(root / "tests")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__main__"}
    try:
        for k, block in enumerate(blocks):
            exec(compile(block, f"{name}, block {k}", "exec"), namespace)
    finally:
        plt.close("all")
