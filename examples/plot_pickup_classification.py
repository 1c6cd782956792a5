"""
Classifying cloth pick-ups by fingertip force (Table I of the paper)
=====================================================================

The paper records the fingertip force while an operator picks up either one
piece of cloth or several pieces at once, and tells the two apart by the
dynamic time warping (DTW) distance to one sample trial of each kind
(section VI-B, Table I: 90 % correct with the thumb's sensor, 80 % with the
index finger's, 90 % with both).

Here the same protocol runs on simulated trials from
:func:`sksew.datasets.make_pickup_trials`: the raw sensor output is converted
to newtons by a :class:`~sksew.preprocessing.FingerWidthCalibrator` fitted on
the operator's calibration sweep, smoothed by the paper's 4 Hz
:class:`~sksew.preprocessing.LowPassFilter`, and classified by
:class:`~sksew.neighbors.DTWNearestTemplate` with one template per class;
:func:`sksew.plotting.plot_force_traces` draws the trials of each class with
the templates, as the paper's Fig. 9.
With only ten test trials a session's accuracy moves in steps of 10 %, so we
also repeat the protocol over simulated sessions, and report a
cross-validated score that uses every trial as a template in turn.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.frozen import FrozenEstimator
from sklearn.model_selection import StratifiedKFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sksew.datasets import make_calibration_sweep, make_pickup_trials
from sksew.io import to_trials
from sksew.neighbors import DTWNearestTemplate
from sksew.plotting import plot_force_traces
from sksew.preprocessing import FingerWidthCalibrator, LowPassFilter

FS = 100.0  # Hz, the sensor's sampling rate
FINGER_SETS = {"thumb": ["thumb"], "index": ["index"], "both": ["thumb", "index"]}
PAPER = {"thumb": 0.9, "index": 0.8, "both": 0.9}  # Table I


def calibrator(n_channels, operator=0):
    """A calibrator fitted on the operator's sweep, one channel per finger."""
    sweep = make_calibration_sweep(operator, fs=FS, random_state=0)
    raw = np.repeat(sweep[["raw"]].to_numpy(), n_channels, axis=1)
    return FingerWidthCalibrator().fit([raw], [sweep["force"].to_numpy()])


def pipeline(n_channels):
    return make_pipeline(
        FrozenEstimator(calibrator(n_channels)),
        LowPassFilter(4.0, fs=FS),
        DTWNearestTemplate(),
    )


def one_template_per_class(X, labels, n_channels):
    """Table I protocol: the first trial of each class is the template."""
    templates = [int(np.flatnonzero(labels == c)[0]) for c in np.unique(labels)]
    tests = [i for i in range(len(X)) if i not in templates]
    clf = pipeline(n_channels).fit([X[i] for i in templates], labels[templates])
    return clf.score([X[i] for i in tests], labels[tests])


def cross_validated(X, labels, n_channels):
    cv = StratifiedKFold(3, shuffle=True, random_state=0)
    return cross_val_score(pipeline(n_channels), X, labels, cv=cv).mean()


# %%
# One session, as in the paper
# ----------------------------
# Six trials of each class; the z-axis (normal) force of each finger.
force, labels = make_pickup_trials(n_per_class=6, fs=FS, random_state=0)
print("session 0: one template per class, 10 test trials")
for name, fingers in FINGER_SETS.items():
    X = to_trials(force, names=fingers, channels=["fz"])
    acc = one_template_per_class(X, labels, len(fingers))
    cv = cross_validated(X, labels, len(fingers))
    print(
        f"  {name:<6} accuracy {acc:.0%} (paper {PAPER[name]:.0%}), "
        f"3-fold cross-validated {cv:.0%}"
    )

# %%
# The force traces (Fig. 9)
# -------------------------
# Both fingers' normal force, calibrated and filtered by the pipeline's first
# two steps; the templates (the first trial of each class) are drawn thick.
# Several pieces show the operator easing the grip and rubbing the stack
# before the second squeeze.
X_both = to_trials(force, names=["thumb", "index"], channels=["fz"])
model = pipeline(2)
templates = [int(np.flatnonzero(labels == c)[0]) for c in np.unique(labels)]
model.fit([X_both[i] for i in templates], labels[templates])
fig = plot_force_traces(
    X_both, labels, classifier=model, fs=FS, channel_names=["thumb", "index"]
)
fig.axes[0].set_ylabel("normal force (N)")

# %%
# Over twenty simulated sessions
# ------------------------------
# Each session draws new trials; the spread shows how coarse ten test trials
# are.
rows = {name: ([], []) for name in FINGER_SETS}
for seed in range(20):
    force, labels = make_pickup_trials(n_per_class=6, fs=FS, random_state=seed)
    for name, fingers in FINGER_SETS.items():
        X = to_trials(force, names=fingers, channels=["fz"])
        rows[name][0].append(one_template_per_class(X, labels, len(fingers)))
        rows[name][1].append(cross_validated(X, labels, len(fingers)))

print("20 sessions: mean (min-max)")
for name, (one, cv) in rows.items():
    print(
        f"  {name:<6} one template per class {np.mean(one):.0%} "
        f"({min(one):.0%}-{max(one):.0%}), cross-validated {np.mean(cv):.0%}"
    )

fig, ax = plt.subplots(figsize=(6, 3.2))
pos = np.arange(len(FINGER_SETS))
ax.bar(pos - 0.25, [PAPER[n] for n in FINGER_SETS], 0.25, label="paper, Table I")
ax.bar(
    pos,
    [np.mean(rows[n][0]) for n in FINGER_SETS],
    0.25,
    yerr=[np.std(rows[n][0]) for n in FINGER_SETS],
    label="simulated, 1 template/class",
)
ax.bar(
    pos + 0.25,
    [np.mean(rows[n][1]) for n in FINGER_SETS],
    0.25,
    label="simulated, 3-fold CV",
)
ax.set_xticks(pos, list(FINGER_SETS))
ax.set_ylim(0, 1.05)
ax.set_ylabel("accuracy")
ax.legend(loc="lower right", fontsize=8)
fig.tight_layout()
plt.show()
