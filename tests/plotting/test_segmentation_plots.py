"""Ribbons, hand paths and motion primitives: the artists and their colours."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

mpl = pytest.importorskip("matplotlib", reason="sksew.plotting needs the plot extra")
mpl.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from sksew.metrics import frame_accuracy_score  # noqa: E402
from sksew.plotting import (  # noqa: E402
    plot_hand_paths,
    plot_motion_primitives,
    plot_segmentation,
)
from sksew.segmentation import GPHSMMSegmenter  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _trials(lengths=(60, 45), n_channels=4, seed=0):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(n, n_channels)), axis=0) for n in lengths]


def _ribbon(ax, gid):
    (bars,) = [c for c in ax.collections if c.get_gid() == gid]
    return bars


def _bar_colours(bars):
    return [tuple(c) for c in bars.get_facecolors()]


def _bar_spans(bars):
    """(x start, width) of each bar of a ribbon."""
    return [
        (p.vertices[:, 0].min(), np.ptp(p.vertices[:, 0])) for p in bars.get_paths()
    ]


TRUTH = [
    np.repeat(["reach", "carry", "feed"], 20),
    np.repeat(["reach", "feed"], [25, 20]),
]
# The found classes name the motions 7, 3, 5; trial 1 has a stray class 9.
FOUND = [np.repeat([7, 3, 5], 20), np.repeat([7, 9, 5], [25, 5, 15])]


def test_segmentation_has_one_panel_per_trial_and_returns_its_figure():
    fig = plot_segmentation(_trials(), FOUND)
    assert isinstance(fig, mpl.figure.Figure)
    assert len(fig.axes) == 2
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 4
    assert [c.get_gid() for c in ax.collections] == ["found"]


def test_segmentation_ribbon_has_a_bar_per_run_over_its_frames():
    fig = plot_segmentation(_trials(), FOUND, labels_true=TRUTH, fs=10.0)
    ax = fig.axes[0]
    spans = _bar_spans(_ribbon(ax, "found"))
    assert_allclose(spans, [(0.0, 2.0), (2.0, 2.0), (4.0, 2.0)])
    assert_allclose(ax.get_xlim(), (0.0, 6.0))
    assert len(_bar_spans(_ribbon(fig.axes[1], "found"))) == 3


@pytest.mark.parametrize("fs", [10.0, None])
def test_segmentation_draws_trials_carrying_frames_where_they_lie_in_the_take(fs):
    from sksew.io import Trials

    # Two stretches of one take, cut at an occlusion (frames 160-199).
    frames = [np.arange(100, 160), np.arange(200, 245)]
    X = Trials(_trials(), fs=fs, ids=[0, 0], frames=frames)
    fig = plot_segmentation(X, FOUND)
    step = 1.0 if fs is None else 1.0 / fs
    for ax, numbers, found in zip(fig.axes, frames, FOUND, strict=True):
        assert_allclose(ax.get_xlim(), (numbers[0] * step, (numbers[-1] + 1) * step))
        starts = [x for x, _ in _bar_spans(_ribbon(ax, "found"))]
        edges = np.flatnonzero(np.diff(found)) + 1
        assert_allclose(starts, numbers[np.r_[0, edges]] * step)
        assert ax.get_xlabel() == ("frame" if fs is None else "time (s)")
    # Plain trials start at 0 on one shared axis.
    fig = plot_segmentation(Trials(_trials(), fs=fs), FOUND)
    assert_allclose(fig.axes[0].get_xlim(), (0.0, 60 * step))


def _colour_of(ax, gid, labels):
    """Class -> colour of the bars of one ribbon, one bar per run of labels."""
    values = labels[_run_edges(labels)[:-1]]
    return dict(zip(values.tolist(), _bar_colours(_ribbon(ax, gid)), strict=True))


def test_segmentation_colours_found_classes_as_their_matched_true_classes():
    fig = plot_segmentation(_trials(), FOUND, labels_true=TRUTH)
    colour = {}
    for ax, found, truth in zip(fig.axes[:2], FOUND, TRUTH, strict=True):
        colour.update(_colour_of(ax, "found", found))
        colour.update(_colour_of(ax, "true", truth))
    assert colour[7] == colour["reach"]
    assert colour[3] == colour["carry"]
    assert colour[5] == colour["feed"]
    assert len({colour[9], colour["reach"], colour["carry"], colour["feed"]}) == 4


def test_segmentation_matching_is_the_frame_accuracy_matching():
    rng = np.random.default_rng(3)
    truth = [rng.integers(0, 3, 80), rng.integers(0, 3, 50)]
    found = [np.where(rng.random(t.size) < 0.7, (t + 1) % 3, 4) for t in truth]
    fig = plot_segmentation(_trials((80, 50)), found, labels_true=truth)
    agree = total = 0
    for ax, f, t in zip(fig.axes[:2], found, truth, strict=True):
        # colour of every frame, read back from the bars of the two ribbons
        found_rgba = np.repeat(
            _bar_colours(_ribbon(ax, "found")), np.diff(_run_edges(f)), axis=0
        )
        true_rgba = np.repeat(
            _bar_colours(_ribbon(ax, "true")), np.diff(_run_edges(t)), axis=0
        )
        assert found_rgba.shape == (t.size, 4)
        agree += int(np.all(found_rgba == true_rgba, axis=1).sum())
        total += t.size
    assert agree / total == pytest.approx(frame_accuracy_score(truth, found))


def _run_edges(labels):
    return np.r_[0, np.flatnonzero(labels[1:] != labels[:-1]) + 1, labels.size]


def test_segmentation_legend_names_classes_with_their_true_motion():
    fig = plot_segmentation(_trials(), FOUND, labels_true=TRUTH)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts[4:] == [
        "class 7 (true reach)",
        "class 3 (true carry)",
        "class 5 (true feed)",
        "class 9",
    ]


def test_segmentation_draws_on_given_axes_and_only_chosen_trials():
    fig, axes = plt.subplots(1, 1)
    out = plot_segmentation(_trials(), FOUND, trials=[1], channels=[0, 2], ax=axes)
    assert out is fig
    assert len(axes.get_lines()) == 2
    assert axes.get_ylabel() == "trial 1"


def test_segmentation_reads_the_rate_the_trials_carry():
    class Carrying(list):
        fs = 20.0

    fig = plot_segmentation(Carrying(_trials()), FOUND)
    assert fig.axes[1].get_xlabel() == "time (s)"
    assert_allclose(fig.axes[0].get_xlim(), (0.0, 3.0))
    with pytest.raises(ValueError, match="disagrees with the rate"):
        plot_segmentation(Carrying(_trials()), FOUND, fs=30.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"labels": [FOUND[0]]}, "one array per trial; got 1 for 2"),
        ({"labels": [FOUND[0], FOUND[1][:-1]]}, r"Trial 1 of labels .* \(45,\)"),
        ({"trials": [5]}, r"trials must be positions in \[0, 2\)"),
        ({"channel_names": ["a"]}, "must name all 4 channels"),
        ({"ax": "axes"}, "ax must be None or 2 matplotlib Axes"),
    ],
)
def test_segmentation_rejects_bad_arguments(kwargs, match):
    args = {"labels": FOUND, **kwargs}
    with pytest.raises(ValueError, match=match):
        plot_segmentation(_trials(), **args)


def test_hand_paths_colour_each_step_by_the_class_of_its_first_frame():
    X = _trials(n_channels=4)
    fig = plot_hand_paths(X, FOUND, labels_true=TRUTH, hand_names=["left", "right"])
    ax = fig.axes[0]
    paths = [c for c in ax.collections if isinstance(c, mpl.collections.LineCollection)]
    assert len(paths) == 2 * 2  # two hands, two trials
    left_trial0 = paths[0]
    assert_allclose(left_trial0.get_segments()[0], X[0][:2, :2])
    colours = [tuple(c) for c in left_trial0.get_colors()]
    assert len(colours) == X[0].shape[0] - 1
    assert colours[0] == colours[19] != colours[20]
    assert {t.get_text() for t in ax.texts} == {"left", "right"}
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend[0] == "class 7 (true reach)"


def test_hand_paths_need_two_channels_per_hand():
    with pytest.raises(ValueError, match="even number of channels; got 3"):
        plot_hand_paths(_trials(n_channels=3), FOUND)


@pytest.fixture(scope="module")
def segmenter():
    t = np.linspace(0.0, 1.0, 25)
    rise = np.c_[t, 0.5 * t]
    fall = np.c_[1 - t, 0.5 - 0.5 * t]
    X = [np.r_[rise, fall, rise, fall], np.r_[rise, fall]]
    model = GPHSMMSegmenter(
        3, min_length=15, max_length=35, max_iter=5, n_init=1, random_state=0
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return model.fit(X)


def test_primitives_draw_a_mean_and_a_band_per_used_class(segmenter):
    fig = plot_motion_primitives(segmenter, fs=25.0, channel_names=["x", "y"])
    used = [c for c in range(3) if segmenter.class_counts_[c].any()]
    assert len(fig.axes) == 2
    for k, ax in enumerate(fig.axes):
        lines = ax.get_lines()
        assert len(lines) == len(used) == len(ax.collections)
        assert sorted(int(ln.get_label().split()[1]) for ln in lines) == used
        for line in lines:
            c = int(line.get_label().split()[1])
            n = int(np.flatnonzero(segmenter.class_counts_[c])[-1]) + 1
            assert_allclose(line.get_xdata(), np.arange(n) / 25.0)
            assert_allclose(line.get_ydata(), segmenter.class_means_[c, :n, k])
    band = fig.axes[0].collections[0].get_paths()[0].vertices[:, 1]
    c0 = int(fig.axes[0].get_lines()[0].get_label().split()[1])
    top = segmenter.class_means_[c0, :, 0] + segmenter.class_stds_[c0, :, 0]
    assert band.max() == pytest.approx(top[segmenter.class_counts_[c0] > 0].max())
    assert fig.axes[1].get_ylabel() == "y"


def test_primitives_share_the_colours_of_the_ribbons(segmenter):
    truth = [
        np.where(lab == segmenter.labels_[0][0], "up", "down")
        for lab in segmenter.labels_
    ]
    X = [np.zeros((lab.size, 2)) for lab in segmenter.labels_]
    ribbons = plot_segmentation(X, segmenter, labels_true=truth)
    first = segmenter.labels_[0][0]
    ribbon_colour = _bar_colours(_ribbon(ribbons.axes[0], "found"))[0]
    fig = plot_motion_primitives(segmenter, labels_true=truth)
    (line,) = [
        ln
        for ln in fig.axes[0].get_lines()
        if ln.get_label().startswith(f"class {first} ")
    ]
    assert to_rgba(line.get_color()) == ribbon_colour


def test_primitives_need_a_fitted_segmenter():
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        plot_motion_primitives(GPHSMMSegmenter())
