"""
The motion primitives a GP-HSMM learns
======================================

Each class of a :class:`~sksew.segmentation.GPHSMMSegmenter` is a Gaussian
process over the time since its segment began: its posterior mean
(``class_means_``) is the typical trajectory of that motion, the *motion
primitive* a robot could replay, and ``class_stds_`` how far a frame of it
usually lies from that mean. :func:`sksew.plotting.plot_motion_primitives`
draws both for every channel, up to the longest segment of each class.

The session and the settings are those of
:ref:`sphx_glr_auto_examples_plot_segment_sewing_session.py`; the classes take
the colours of the simulator's motions they are matched to.
"""

import warnings

import matplotlib.pyplot as plt
from sklearn.exceptions import ConvergenceWarning
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.plotting import plot_motion_primitives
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
segmenter = model[-1]

y_true = []
for _, segments in truth.groupby("trial"):
    motion = segments["motion"].to_numpy()
    y_true.append(motion.repeat((segments["stop"] - segments["start"]).to_numpy()))

# %%
# Motion 1 carries the right hand out along x and Motion 2 brings it back; in
# Motion 3 both hands stay near the machine. The bands are wide because the
# model's noise (``beta=1``) is one standard deviation of the data.
names = ["left x (m)", "left z (m)", "right x (m)", "right z (m)"]
plot_motion_primitives(segmenter, labels_true=y_true, channel_names=names)
plt.show()
