"""
Hand paths coloured by motion
=============================

Seen from above, each hand of the sewing operator traces a path on the table:
from the sewing machine to the stored cloth parts (Motion 1), back to the
machine with a part (Motion 2), and small adjustments while feeding it
(Motion 3). :func:`sksew.plotting.plot_hand_paths` draws the planar path of
each hand, coloured by the class a :class:`~sksew.segmentation.GPHSMMSegmenter`
gave every frame; with the true motions given, each class takes the colour of
the motion it is matched to.

The session and the settings are those of
:ref:`sphx_glr_auto_examples_plot_segment_sewing_session.py`.
"""

import warnings

import matplotlib.pyplot as plt
from sklearn.exceptions import ConvergenceWarning

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.plotting import plot_hand_paths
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
    beta=1.0,
    smoothing=6.0 / fs,
    boundary_window=int(0.75 * fs),
    n_init=8,
    max_iter=8,
    interpolate_gaps=True,
    n_jobs=-1,
    random_state=0,
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", (UserWarning, ConvergenceWarning))
    model.fit(X)

# %%
# The true motion of every frame, from the simulator's segment table.
y_true = []
for _, segments in truth.groupby("trial"):
    motion = segments["motion"].to_numpy()
    y_true.append(motion.repeat((segments["stop"] - segments["start"]).to_numpy()))

fig = plot_hand_paths(X, model, labels_true=y_true, hand_names=["left", "right"])
ax = fig.axes[0]
ax.set(xlabel="x (m)", ylabel="z (m)", title="Five repetitions, seen from above")
plt.show()
