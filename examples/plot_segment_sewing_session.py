"""
Segment a simulated sewing session into motions
===============================================

The sewing paper records both hands of an operator with motion capture while
the sewing task is repeated five times, projects the back-of-hand markers onto
the horizontal plane and segments the five 4-D trajectories with a Gaussian
process hidden semi-Markov model (GP-HSMM) into recurring motions
(section V-A). This example does the same on the simulated session of
:func:`sksew.datasets.make_sewing_session`, compares the segmentation with
the simulator's Motions 1-3, and draws it as the paper's Figs. 12 and 13 with
:func:`sksew.plotting.plot_segmentation`.

The trials carry the recording's frame rate, so the settings are what one
knows of the task: three motions, lasting 0.5-3.5 s, about 2 s each. With the
lengths in seconds the segmenter takes its motion-capture settings: the
positions are low-pass filtered at 6 Hz before the velocity outputs of Eq. 2,
frames of a class scatter about its mean by about a standard deviation
(``beta=1``), and each boundary moves to the stillest frame within 0.75 s,
where the hands stop between two motions. Occluded frames are filled by a
:class:`~sksew.preprocessing.GapFiller`; 8 restarts of at most 8 sweeps each
run in parallel. On this session (seed 0) every trial is cut into Motions 1-3,
frame accuracy 0.992 (figures on other sessions in ``docs/segmentation.rst``).
"""

import time
import warnings

import matplotlib.pyplot as plt
import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.metrics import boundary_precision_recall_f1, frame_accuracy_score
from sksew.plotting import plot_segmentation
from sksew.preprocessing import GapFiller, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

markers, truth = make_sewing_session(n_tasks=5, random_state=0)
fs = markers.attrs["fs"]
trials = to_trials(markers, names=["left_hand", "right_hand"])

model = make_pipeline(
    GapFiller(warn=False),  # occluded frames are NaN
    PlanarProjector(vertical_axis="y"),  # (x, z) per hand
    GPHSMMSegmenter(
        3,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        n_init=8,
        max_iter=8,
        n_jobs=-1,
        random_state=0,
    ),
)
tic = time.perf_counter()
with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    labels = model.fit_predict(trials)
elapsed = time.perf_counter() - tic
X = model[:-1].transform(trials)  # the gap-filled planar positions

y_true = [
    np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
    for _, g in truth.groupby("trial")
]
accuracy = frame_accuracy_score(y_true, labels)
_, _, f1 = boundary_precision_recall_f1(
    y_true, labels, tolerance=int(0.25 * fs), zero_division=0.0
)
print(f"fit: {elapsed:.1f} s, {model[-1].n_iter_} sweeps")
print(f"frame accuracy {accuracy:.3f}, boundary F1 within 0.25 s {f1:.3f}")

# %%
# The first trajectory (Fig. 12)
# ------------------------------
# The four planar coordinates over time, and beneath them the class of every
# frame ("found") above the simulator's motion ("true"). Each class takes the
# colour of the motion it is matched to by the Hungarian matching behind
# :func:`~sksew.metrics.frame_accuracy_score`, so equal colours mean agreement.
names = ["left x", "left z", "right x", "right z"]
plot_segmentation(X, labels, labels_true=y_true, trials=0, fs=fs, channel_names=names)

# %%
# All five trajectories (Fig. 13)
# -------------------------------
plot_segmentation(X, labels, labels_true=y_true, fs=fs, channel_names=names)
plt.show()
