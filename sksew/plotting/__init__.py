"""Figures of sksew's results, as in the sewing paper.

Every function takes fitted estimators or their results, draws on the given
``ax`` (or a new figure) and returns the Figure. matplotlib is the optional
extra ``plot`` (``pip install "sksew[plot]"``); it is imported only when a
figure is drawn.
"""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "sksew.plotting._force": ["plot_calibration", "plot_force_traces"],
        "sksew.plotting._segmentation": [
            "plot_hand_paths",
            "plot_motion_primitives",
            "plot_segmentation",
        ],
    },
)
