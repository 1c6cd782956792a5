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

from sksew.datasets import make_sewing_session
from sksew.io import to_trials
from sksew.plotting import plot_motion_primitives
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

y_true = []
for _, segments in truth.groupby("trial"):
    motion = segments["motion"].to_numpy()
    y_true.append(motion.repeat((segments["stop"] - segments["start"]).to_numpy()))

# %%
# Motion 1 carries the right hand out along x and Motion 2 brings it back; in
# Motion 3 both hands stay near the machine. The bands are wide because the
# model's noise (``beta=1``) is one standard deviation of the data.
names = ["left x (m)", "left z (m)", "right x (m)", "right z (m)"]
plot_motion_primitives(model, labels_true=y_true, fs=fs, channel_names=names)
plt.show()
