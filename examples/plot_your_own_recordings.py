"""
Your own recordings: one real Motive export, end to end
=======================================================

This page takes a real OptiTrack Motive export, recorded by another lab, through
sksew's pipeline the way you would take your own take: read it, check its units,
rate, occlusions and frame numbers, fill the short gaps, cut at the long ones,
segment the hand-like trajectories into recurring motions with durations given
in seconds, and put the classes back on the recording's own time axis to plot
or export them with pandas.

The take is a bird-wing range-of-motion recording from the pathviewr project
(``pathviewr_v1.23_labeled_markers_30hz_mm.csv``, GPL-3, read from
``../shared/data/motive/`` beside the repository; see that folder's README):
11 labelled markers, 30 Hz, millimetres, 2032 frames, about 3 % of the marker
cells empty where the cameras lost a marker.
"""

# %%
# Reading the export
# ------------------
# :func:`~sksew.io.read_motive` returns a *tidy* frame, one row per frame and
# marker, coordinates in metres whatever the file's ``Length Units``. What the
# file says about itself is in ``df.attrs``: the rate that every later step
# uses, the units as found, the capture start.
from pathlib import Path

import matplotlib.pyplot as plt
from sklearn.pipeline import make_pipeline

from sksew.io import labels_to_frame, read_motive, to_trials
from sksew.preprocessing import GapFiller, LowPassFilter, PlanarProjector, gap_table
from sksew.segmentation import GPHSMMSegmenter

# The shared data folder lies beside the repository. sphinx-gallery runs an
# example from its own folder without __file__; a plain run has __file__.
example = globals().get("__file__", "plot_your_own_recordings.py")
repository = Path(example).resolve().parents[1]
take = (
    repository.parent / "shared/data/motive/pathviewr_v1.23_labeled_markers_30hz_mm.csv"
)
wing = "Ard_her_20-317L_4jt7wing:"
hand, tip = wing + "wrist", wing + "p10"
if not take.exists():
    # Built without ../shared beside the repository: a simulated sewing take,
    # written as a Motive export, stands in (with its own marker names).
    import tempfile

    from sksew.datasets import make_sewing_session
    from sksew.io import write_motive

    markers, _ = make_sewing_session(1, random_state=0)
    take = Path(tempfile.mkdtemp()) / "simulated_take.csv"
    write_motive(markers, take)
    hand, tip = "right_hand", "right_index"
    print(f"../shared/data not found: segmenting {take.name} instead")
df = read_motive(take)
print(df.head(3).to_string())
print({key: df.attrs[key] for key in ("fs", "length_units", "capture_start_time")})

# %%
# How much each marker was seen
# -----------------------------
# Occluded frames are rows of NaN, never missing rows, so the fraction of NaN
# per marker is the fraction of the take it was hidden.
hidden = df.groupby("marker")["x"].apply(lambda x: x.isna().mean())
print(hidden.round(3).sort_values().to_string())

# %%
# Trials, with the rate travelling with them
# ------------------------------------------
# :func:`~sksew.io.to_trials` picks markers and channels and returns a
# :class:`~sksew.io.Trials`: a list of ``(n_frames, n_channels)`` arrays that
# also carries the rate (``X.fs``), each trial's id and its frame numbers. It
# orders the rows by frame and, where the frame numbers jump (a trimmed
# export, dropped frames), splits the trial and warns how many frames are
# absent (``jumps="pad"`` would insert them as NaN instead). This take has no
# jump.
X = to_trials(df, names=[hand, tip])
print(X, "frames", X.frames[0][[0, -1]])

# %%
# Gaps: fill the short ones, cut at the long ones
# -----------------------------------------------
# :func:`~sksew.preprocessing.gap_table` lists every run of NaN frames per
# channel. Short occlusions are filled from the neighbouring frames; a marker
# hidden for longer than half a second is better cut out than invented, so
# :class:`~sksew.preprocessing.GapFiller` splits the trial there. The warning
# says how much was filled and cut.
gaps = gap_table(X)
print(gaps.sort_values("length", ascending=False).head(4).to_string())
filled = GapFiller("pchip", max_gap="0.5s", long_gaps="split").fit_transform(X)
print(filled, [f[[0, -1]].tolist() for f in filled.frames])

# %%
# Segmenting, with durations in seconds
# -------------------------------------
# The paper's pipeline: a 6 Hz low-pass filter, the projection on the
# horizontal plane (Motive's Y axis is up), and the GP-HSMM. Lengths given as
# durations take the rate from the trials and select the settings for motion
# capture (see the settings guide of the user guide); here motions last 1-6 s,
# about 3 s.
model = make_pipeline(
    LowPassFilter(6.0),
    PlanarProjector(vertical_axis="y"),
    GPHSMMSegmenter(
        4, min_length="1s", max_length="6s", mean_length="3s", n_init=2, random_state=0
    ),
)
labels = model.fit_predict(filled)
segmenter = model[-1]
print(segmenter.segments_.round(2).to_string())

# %%
# Labels back on the recording's time axis
# ----------------------------------------
# :func:`~sksew.io.labels_to_frame` matches the labels to the tidy frame by
# trial and frame number, so every marker row of a frame gets that frame's
# class; frames that were cut out get ``<NA>``. From there it is plain pandas:
# export with ``to_csv``, or plot.
labelled = labels_to_frame(labels, filled, like=df, name="motion")
wrist = labelled[labelled["marker"] == hand]
print(wrist["motion"].value_counts(dropna=False).to_string())

fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7), height_ratios=(1, 1))
colours = plt.get_cmap("tab10")
top.plot(wrist["time"], wrist["x"], color="0.8", lw=0.8, zorder=0)
for motion, part in wrist.groupby("motion"):
    top.scatter(
        part["time"], part["x"], s=4, color=colours(motion), label=f"class {motion}"
    )
    bottom.scatter(part["x"], part["z"], s=4, color=colours(motion))
top.set(xlabel="time (s)", ylabel="wrist x (m)", title="Wing take, recurring motions")
top.legend(markerscale=4, fontsize="small", ncols=4)
bottom.set(xlabel="wrist x (m)", ylabel="wrist z (m)", title="Horizontal path")
bottom.set_aspect("equal", adjustable="datalim")
fig.tight_layout()
plt.show()
