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
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.plotting import plot_hand_paths
from sksew.preprocessing import GapFiller, PlanarProjector
from sksew.segmentation import GPHSMMSegmenter

markers, truth = make_sewing_session(n_tasks=5, random_state=0)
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
with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    model.fit(trials)
X = model[:-1].transform(trials)  # the gap-filled planar positions

# %%
# The true motion of every frame, from the simulator's segment table.
y_true = []
for _, segments in truth.groupby("trial"):
    motion = segments["motion"].to_numpy()
    y_true.append(motion.repeat((segments["stop"] - segments["start"]).to_numpy()))

fig = plot_hand_paths(X, model[-1], labels_true=y_true, hand_names=["left", "right"])
ax = fig.axes[0]
ax.set(xlabel="x (m)", ylabel="z (m)", title="Five repetitions, seen from above")
plt.show()
