"""Figures of sksew's results, as in the sewing paper.

Every function takes fitted estimators or their results, draws on the given
``ax`` (or a new figure) and returns the Figure. matplotlib is the optional
extra ``plot`` (``pip install "sksew[plot]"``); it is imported only when a
figure is drawn.
"""

from sksew.plotting._force import plot_calibration, plot_force_traces
from sksew.plotting._segmentation import (
    plot_hand_paths,
    plot_motion_primitives,
    plot_segmentation,
)

__all__ = [
    "plot_calibration",
    "plot_force_traces",
    "plot_hand_paths",
    "plot_motion_primitives",
    "plot_segmentation",
]
