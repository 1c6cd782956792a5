"""Calibration curve and force traces: the artists, and matplotlib on demand."""

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

mpl = pytest.importorskip("matplotlib", reason="sksew.plotting needs the plot extra")
mpl.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402

from sksew.datasets import make_calibration_sweep  # noqa: E402
from sksew.neighbors import DTWNearestTemplate  # noqa: E402
from sksew.plotting import plot_calibration, plot_force_traces  # noqa: E402
from sksew.preprocessing import (  # noqa: E402
    FingerWidthCalibrator,
    LowPassFilter,
    calibration_rmse,
)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def sweep():
    sweep = make_calibration_sweep(1, random_state=0)
    X, y = [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    return FingerWidthCalibrator().fit(X, y), X, y, sweep.attrs["nominal_gain"]


def test_calibration_draws_the_sweep_and_the_fitted_curve(sweep):
    calibrator, X, y, gain = sweep
    fig = plot_calibration(calibrator, X, y, nominal_gain=gain)
    ax_raw, ax_force = fig.axes
    points, curve, nominal = ax_raw.get_lines()
    assert_allclose(points.get_xdata(), y[0])
    assert_allclose(points.get_ydata(), X[0][:, 0])
    a, b = calibrator.a_[0], calibrator.b_[0]
    assert_allclose(curve.get_xdata(), a * (1 - np.exp(-curve.get_ydata() / b)))
    assert_allclose(nominal.get_xdata(), gain * nominal.get_ydata())
    before, after, ideal = ax_force.get_lines()
    assert_allclose(before.get_ydata(), gain * X[0][:, 0])
    assert_allclose(after.get_ydata(), calibrator.transform(X)[0][:, 0])


def test_calibration_prints_the_rmse_of_each_range(sweep):
    calibrator, X, y, gain = sweep
    fig = plot_calibration(calibrator, X, y, nominal_gain=gain, ranges=[(0, 5)])
    table = calibration_rmse(calibrator, X, y, ranges=[(0, 5)], nominal_gain=gain)
    (text,) = fig.axes[1].texts
    row = table.iloc[0]
    assert text.get_text() == (
        f"RMSE 0-5 N: {row.rmse_before:.2f} -> {row.rmse_after:.2f} N"
    )


def test_calibration_draws_on_two_given_axes_only(sweep):
    calibrator, X, y, _ = sweep
    fig, axes = plt.subplots(2, 1)
    assert plot_calibration(calibrator, X, y, ax=axes) is fig
    with pytest.raises(ValueError, match="2 matplotlib Axes .*got 1 object"):
        plot_calibration(calibrator, X, y, ax=axes[0])


def _pickup():
    t = np.linspace(0.0, 1.0, 40)
    one = [np.c_[np.sin(np.pi * t) * s, np.sin(np.pi * t)] for s in (1.0, 1.1, 0.9)]
    several = [
        np.c_[np.sin(2 * np.pi * t) ** 2 * s, np.cos(t)] for s in (1.0, 1.2, 0.8)
    ]
    return one + several, np.array(["one"] * 3 + ["several"] * 3)


def test_force_traces_have_a_panel_per_class_with_its_trials():
    X, y = _pickup()
    fig = plot_force_traces(X, y, channels=[0], fs=40.0)
    assert [ax.get_title() for ax in fig.axes] == ["one", "several"]
    for ax, cls in zip(fig.axes, ["one", "several"], strict=True):
        lines = ax.get_lines()
        assert len(lines) == 3
        for line, i in zip(lines, np.flatnonzero(y == cls), strict=True):
            assert_allclose(line.get_ydata(), X[i][:, 0])
            assert_allclose(line.get_xdata(), np.arange(40) / 40.0)


def test_force_traces_draw_each_template_thick_in_its_class_panel():
    X, y = _pickup()
    clf = DTWNearestTemplate().fit([X[0], X[3]], y[[0, 3]])
    fig = plot_force_traces(X, y, classifier=clf)
    for ax, template in zip(fig.axes, [X[0], X[3]], strict=True):
        thick = [ln for ln in ax.get_lines() if ln.get_gid() == "template"]
        assert len(thick) == 2  # one per channel
        assert_allclose(thick[0].get_ydata(), template[:, 0])
        thin = [ln for ln in ax.get_lines() if ln.get_gid() != "template"]
        assert all(ln.get_linewidth() < thick[0].get_linewidth() for ln in thin)
    legend = [t.get_text() for t in fig.axes[-1].get_legend().get_texts()]
    assert legend == ["channel 0", "channel 1", "template"]


def test_force_traces_send_trials_through_the_pipeline_before_the_classifier():
    X, y = _pickup()
    model = make_pipeline(LowPassFilter(4.0, fs=40.0), DTWNearestTemplate())
    model.fit([X[0], X[3]], y[[0, 3]])
    fig = plot_force_traces(X, y, classifier=model)
    filtered = model[0].transform(X)
    thin = [ln for ln in fig.axes[0].get_lines() if ln.get_gid() != "template"]
    assert_allclose(thin[0].get_ydata(), filtered[0][:, 0])


def test_force_traces_refuse_a_classifier_without_templates():
    from sklearn.dummy import DummyClassifier

    X, y = _pickup()
    clf = DummyClassifier().fit(np.zeros((6, 1)), y)
    with pytest.raises(TypeError, match="DTWNearestTemplate.*DummyClassifier"):
        plot_force_traces(X, y, classifier=clf)


def test_force_traces_need_one_class_per_trial():
    X, y = _pickup()
    with pytest.raises(ValueError, match=r"one class per trial, shape \(6,\)"):
        plot_force_traces(X, y[:5])


def test_plotting_imports_without_matplotlib_and_names_the_extra():
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import numpy as np\n"
        "import sksew.plotting as p\n"
        "try:\n"
        "    p.plot_segmentation([np.zeros((3, 1))], [np.zeros(3)])\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert "optional extra 'plot'" in out
    assert 'pip install "sksew[plot]"' in out
