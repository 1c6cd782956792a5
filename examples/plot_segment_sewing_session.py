"""
Segment a simulated sewing session into motions
===============================================

The sewing paper records both hands of an operator with motion capture while
the sewing task is repeated five times, projects the back-of-hand markers onto
the horizontal plane and segments the five 4-D trajectories with a Gaussian
process hidden semi-Markov model (GP-HSMM) into recurring motions
(section V-A). This example does the same on the simulated session of
:func:`sksew.datasets.make_sewing_session` and compares the segmentation with
the simulator's Motions 1-3.

The settings are the motions' durations, in seconds: a motion lasts between
0.5 s and 3.5 s, about 2 s on average; the rate comes with the trials. Lengths
given as durations select the motion-capture settings: the positions are
low-pass filtered at 6 Hz so that the velocity outputs of Eq. 2 are not
frame-to-frame marker noise; each boundary is moved to the stillest frame
within 0.75 s, where the hands stop between two motions; ``beta=1`` because
frames of repeated motions scatter about a class mean by about a standard
deviation. Three classes for the three motions, and 8 restarts. On this session (seed 0)
every trial is cut into Motions 1-3, frame accuracy 0.992, every boundary
within 0.05 s (figures on other sessions in ``docs/segmentation.rst``).
"""

import time
import warnings

import matplotlib.pyplot as plt
import numpy as np
from sklearn.exceptions import ConvergenceWarning

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.metrics import boundary_precision_recall_f1, frame_accuracy_score
from sksew.preprocessing import PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

markers, truth = make_sewing_session(n_tasks=5, random_state=0)
fs = markers.attrs["fs"]
trials = to_trials(markers, names=["left_hand", "right_hand"])
X = PlanarProjector(vertical_axis="y").fit_transform(trials)  # (x, z) per hand

model = GPHSMMSegmenter(
    n_classes=3,
    min_length="0.5s",
    max_length="3.5s",
    mean_length="2s",
    n_init=8,
    interpolate_gaps=True,  # occluded frames are NaN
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
# Each row is one trial: the simulator's motions above, the segmentation
# below, over the right hand's sideways position.
fig, axes = plt.subplots(len(X), 1, figsize=(8, 1.6 * len(X)), sharex=True)
cmap = plt.get_cmap("tab10")
for i, ax in enumerate(axes):
    t = np.arange(len(labels[i])) / fs
    ax.plot(t, X[i][:, 2], color="k", lw=1)
    lo, hi = np.nanmin(X[i][:, 2]), np.nanmax(X[i][:, 2])
    mid = 0.5 * (lo + hi)
    for lab, y0, y1 in ((y_true[i], mid, hi), (labels[i], lo, mid)):
        ax.pcolormesh(
            t,
            [y0, y1],
            lab[None, :-1],
            cmap=cmap,
            vmin=0,
            vmax=9,
            alpha=0.35,
            shading="flat",
        )
    ax.set_ylabel(f"trial {i}\nx (m)")
axes[-1].set_xlabel("time (s)")
axes[0].set_title("top: simulated motions 1-3, bottom: GP-HSMM classes")
fig.tight_layout()
plt.show()
