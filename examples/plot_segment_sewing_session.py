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

Every setting is a duration in seconds times the frame rate ``fs``: a motion
lasts between 0.5 s and 3.5 s, about 2 s on average; the positions are
low-pass filtered at 6 Hz (``smoothing=6 / fs``, cycles per frame) so that the
velocity outputs of Eq. 2 are not frame-to-frame marker noise; and each
boundary is moved to the stillest frame within 0.75 s (``boundary_window``),
where the hands stop between two motions. Three classes for the three
motions; ``beta=1`` because frames of repeated motions scatter about a class
mean by about a standard deviation; 8 restarts of at most 8 sweeps each, run
in parallel.
"""

import time
import warnings

import matplotlib.pyplot as plt
import numpy as np
from sklearn.exceptions import ConvergenceWarning

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.metrics import boundary_precision_recall_f1, frame_accuracy_score
from sksew.plotting import plot_segmentation
from sksew.preprocessing import PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

markers, truth = make_sewing_session(n_tasks=5, random_state=0)
fs = markers.attrs["fs"]
trials = to_trials(markers, names=["left_hand", "right_hand"])
X = PlanarProjector(vertical_axis="y").fit_transform(trials)  # (x, z) per hand

model = GPHSMMSegmenter(
    n_classes=3,
    min_length=int(0.5 * fs),
    max_length=int(3.5 * fs),
    mean_length=2.0 * fs,
    beta=1.0,  # within-class scatter of repeated motions
    smoothing=6.0 / fs,  # 6 Hz low-pass before the velocities
    boundary_window=int(0.75 * fs),  # boundaries to the stillest frame
    n_init=8,
    max_iter=8,
    interpolate_gaps=True,  # occluded frames are NaN
    n_jobs=-1,
    random_state=0,
)
tic = time.perf_counter()
with warnings.catch_warnings():
    warnings.simplefilter("ignore", (UserWarning, ConvergenceWarning))
    labels = model.fit_predict(X)
elapsed = time.perf_counter() - tic

y_true = [
    np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
    for _, g in truth.groupby("trial")
]
accuracy = frame_accuracy_score(y_true, labels)
_, _, f1 = boundary_precision_recall_f1(
    y_true, labels, tolerance=int(0.25 * fs), zero_division=0.0
)
print(f"fit: {elapsed:.1f} s, {model.n_iter_} sweeps")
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
