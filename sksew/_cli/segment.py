"""``sksew segment TAKE... --markers NAMES``: the paper's pipeline on real takes.

Gap filling, a low-pass filter, projection onto the horizontal plane and the
GP-HSMM, in one scikit-learn Pipeline; the segments go to ``segments.csv``
(or standard output), with a figure per take and the fitted model.
"""

import contextlib
import sys
from pathlib import Path

from sksew._cli._common import (
    CommandError,
    check_files,
    has_length_units,
    need_module,
    sniff,
)

_FIT_OPTIONS = ("classes", "min", "max", "mean", "restarts", "cutoff", "seed")
_DEFAULTS = {
    "classes": 5,
    "min": 0.5,
    "max": 3.5,
    "mean": 2.0,
    "restarts": 8,
    "cutoff": 6.0,
    "seed": 0,
}
COLUMNS = [
    "file",
    "trial",
    "first_frame",
    "last_frame",
    "start_s",
    "stop_s",
    "class",
]


def _names(text):
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise CommandError(
            f"--markers must be comma-separated marker or rigid-body names, e.g. "
            f"'left_hand,right_hand'; got {text!r}."
        )
    return names


def _markers(args, model_path, saved):
    """The markers to read: ``--markers``, or those the model was fitted on.

    ``saved``: the ``markers`` a model file records (``None`` for none, or
    without ``--model``).
    """
    if saved is not None and not (
        isinstance(saved, list) and saved and all(isinstance(m, str) for m in saved)
    ):
        raise CommandError(
            f"{model_path}: the markers its metadata records must be a list of "
            f"names; got {saved!r}. Give them with --markers NAMES and save the "
            "model again."
        )
    if args.markers is None:
        if saved is not None:
            return saved
        if model_path is not None:
            raise CommandError(
                f"{model_path} does not record the markers it was fitted on (it was "
                "not saved by sksew segment); give them with --markers NAMES."
            )
        raise CommandError(
            "--markers NAMES is required: the comma-separated markers or rigid "
            "bodies to segment, e.g. --markers left_hand,right_hand ('sksew info "
            "TAKE' lists them)."
        )
    markers = _names(args.markers)
    if saved is not None and markers != saved:
        raise CommandError(
            f"{model_path} was fitted on --markers {','.join(saved)}; got "
            f"{','.join(markers)}. Leave --markers out to read the model's."
        )
    return markers


def _settings(args):
    """The fitting options, with defaults; checked before any work."""
    given = [o for o in _FIT_OPTIONS if getattr(args, o) is not None]
    if args.model is not None and given:
        options = ", ".join(f"--{o}" for o in given)
        raise CommandError(
            f"{options} set how a model is fitted; --model {args.model} is fitted "
            "already. Leave them out, or leave out --model to fit a new one."
        )
    s = {
        o: getattr(args, o) if getattr(args, o) is not None else _DEFAULTS[o]
        for o in _FIT_OPTIONS
    }
    if args.jobs == 0:
        raise CommandError("--jobs must be a positive number or -1; got 0.")
    if s["classes"] < 1 or s["restarts"] < 1:
        raise CommandError(
            f"--classes and --restarts must be at least 1; got {s['classes']} and "
            f"{s['restarts']}."
        )
    if not 0 < s["min"] <= s["mean"] <= s["max"]:
        raise CommandError(
            "the segment lengths must satisfy 0 < --min <= --mean <= --max "
            f"seconds; got --min {s['min']:g}, --mean {s['mean']:g}, --max "
            f"{s['max']:g}."
        )
    if args.max_gap is not None and not args.max_gap > 0:
        raise CommandError(
            f"--max-gap must be a positive number of seconds; got {args.max_gap:g}."
        )
    if not s["cutoff"] > 0:
        raise CommandError(
            f"--cutoff must be a positive frequency in Hz; got {s['cutoff']:g}."
        )
    return s


def _out_dir(path):
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {path}: is a file; give a folder.")
    if not out.exists() and not out.parent.exists():
        raise CommandError(
            f"--out {path}: its parent folder {out.parent} does not exist."
        )
    return out


def _read(paths, kinds, markers, length_units, progress):
    import pandas as pd

    from sksew.exceptions import FormatError
    from sksew.io import read_c3d, read_motive

    if length_units is None:
        for path, kind in zip(paths, kinds, strict=True):
            if kind == "motive" and not has_length_units(path):
                # The reader's error names its Python argument, length_units=.
                raise CommandError(
                    f"{path}, line 1: expected a 'Length Units' key in the metadata "
                    "row; this export has none, so its unit is unknown. Say which "
                    "it is with --length-units m, cm or mm."
                )
    frames = []
    for k, (path, kind) in enumerate(zip(paths, kinds, strict=True)):
        progress(f"reading {path} ({k + 1}/{len(paths)})")
        try:
            if kind == "motive":
                df = read_motive(
                    path, names=markers, length_units=length_units, trial=k
                )
            else:
                need_module("ezc3d", "c3d")
                df = read_c3d(path, names=markers, length_units=length_units)
                df["trial"] = k
        except FormatError:
            raise
        except ValueError as error:
            raise CommandError(f"{error} Check --markers and --length-units.") from None
        if df.empty:
            raise CommandError(
                f"{path}: holds no frames of {', '.join(markers)}; see "
                f"'sksew info {path}' for what it holds."
            )
        frames.append(df)
    fs = {df.attrs.get("fs") for df in frames}
    if len(fs) != 1:
        rates = ", ".join(
            f"{p}: {df.attrs.get('fs')} Hz" for p, df in zip(paths, frames)
        )
        raise CommandError(
            f"the takes must share one frame rate to be segmented together; got "
            f"{rates}. Segment each rate separately."
        )
    attrs = dict(frames[0].attrs)
    df = pd.concat(frames, ignore_index=True)
    df.attrs = attrs
    return df


def _check_positions(df, paths, markers):
    """Fail when a chosen marker has no position in any frame of a take.

    The gap filler cannot fill a marker that is occluded throughout, and the
    segmenter would then ask for a gap filler the pipeline already has.
    """
    import numpy as np

    seen = df["x"].notna().to_numpy()
    takes = df["trial"].to_numpy(dtype=np.int64)
    names = df["marker"].astype(str).to_numpy()
    for k, path in enumerate(paths):
        here = takes == k
        empty = [m for m in markers if not seen[here & (names == m)].any()]
        if empty:
            raise CommandError(
                f"{path}: marker(s) {', '.join(empty)} have no position in any of "
                "its frames (occluded throughout), so their gaps cannot be filled. "
                f"Choose other --markers; 'sksew info {path}' shows how much of "
                "each asset is occluded."
            )


def _cut_long_gaps(trials, max_gap):
    """Cut the trials at occlusions longer than `max_gap` seconds.

    The frames of a long occlusion are left out (GapFiller's
    ``long_gaps="split"``, which warns how many and where); the shorter gaps
    are filled. Each piece keeps its take and its frame numbers.
    """
    from sksew.preprocessing import GapFiller

    return GapFiller(max_gap=f"{max_gap}s", long_gaps="split").fit_transform(trials)


def _frames_needed(model, fs):
    """The fewest frames a trial needs to pass the model's low-pass filter."""
    from sksew.preprocessing import LowPassFilter

    for _, step in model.steps:
        if isinstance(step, LowPassFilter):
            return step._frames_needed(fs)
    return 1


def _stretch_numbers(ids):
    """Each trial's number among the stretches of its take, from 0."""
    import pandas as pd

    return pd.Series(ids).groupby(list(ids)).cumcount().to_numpy()


def _long_enough(trials, paths, needed):
    """The trials with at least `needed` frames; the others are left out, warned.

    A stretch between two frame-number jumps may hold only a few frames, too
    few for the low-pass filter; rather than fail the whole command, it is
    left out and the warning names its take and frames. Returns the trials
    kept and each one's number among the stretches of its take (counting
    those left out, as ``segments.csv`` numbers them).
    """
    import numpy as np

    from sksew.io import Trials
    from sksew.utils._warnings import warn

    numbers = _stretch_numbers(trials.ids)
    keep = [i for i, t in enumerate(trials) if len(t) >= needed]
    short = [i for i, t in enumerate(trials) if len(t) < needed]
    if not short:
        return trials, numbers

    def where(i):
        frames = trials.frames[i]
        return f"{paths[int(trials.ids[i])]} frames {frames[0]}-{frames[-1]}"

    if not keep:
        raise CommandError(
            f"every stretch of the takes has fewer than the {needed} frames the "
            f"low-pass filter needs (first: {where(short[0])}, {len(trials[short[0]])} "
            "frame(s)). Segment longer takes."
        )
    n_left = sum(len(trials[i]) for i in short)
    warn(
        f"left out {len(short)} continuous stretch(es) of frames with fewer "
        f"than the {needed} frames the low-pass filter needs ({n_left} frame(s) "
        f"in all; first: {where(short[0])}); they get no segment.",
        UserWarning,
    )
    kept = Trials(
        [trials[i] for i in keep],
        fs=trials.fs,
        ids=np.asarray(trials.ids)[keep],
        frames=[trials.frames[i] for i in keep],
    )
    return kept, numbers[keep]


def _pipeline(settings, vertical_axis, jobs, progress):
    from sklearn.pipeline import make_pipeline

    from sksew.preprocessing import GapFiller, LowPassFilter, PlanarProjector
    from sksew.segmentation import GPHSMMSegmenter

    return make_pipeline(
        GapFiller(),
        LowPassFilter(settings["cutoff"]),
        PlanarProjector(vertical_axis=vertical_axis),
        GPHSMMSegmenter(
            settings["classes"],
            min_length=f"{settings['min']}s",
            max_length=f"{settings['max']}s",
            mean_length=f"{settings['mean']}s",
            smoothing=None,  # the pipeline's LowPassFilter has filtered
            n_init=settings["restarts"],
            n_jobs=jobs,
            # One line per Gibbs sweep, sent to stderr by _progress_to_stderr;
            # worker processes would print to stdout, so not with jobs.
            verbose=0 if progress.quiet or jobs != 1 else 1,
            random_state=settings["seed"],
        ),
    )


@contextlib.contextmanager
def _progress_to_stderr(progress):
    """The segmenter prints its sweeps to stdout, joblib its restarts to stderr."""
    if progress.quiet:
        yield
        return
    from joblib import parallel_config

    with contextlib.redirect_stdout(sys.stderr), parallel_config(verbose=10):
        yield


def segment_table(segments, trials, df, paths, stretches=None):
    """The segments on the takes' own frame numbers and time axis.

    `stretches` gives, for each trial, its number among the stretches of its
    take, from 0 (`_long_enough`'s, which counts those left out); the
    ``trial`` column holds it. By default the trials' own order in each take.
    """
    import numpy as np
    import pandas as pd

    if stretches is None:
        stretches = _stretch_numbers(trials.ids)

    fs = trials.fs
    rows = []
    columns = segments[["trial", "start", "stop", "class"]].to_numpy()
    for trial, start, stop, cls in columns:
        frames = trials.frames[trial]
        place = int(stretches[trial])
        rows.append(
            (int(trials.ids[trial]), place, frames[start], frames[stop - 1], cls)
        )
    table = pd.DataFrame(
        rows, columns=["take", "trial", "first_frame", "last_frame", "class"]
    )
    times = df.drop_duplicates(["trial", "frame"]).set_index(["trial", "frame"])["time"]
    first = times.reindex(
        pd.MultiIndex.from_arrays([table["take"], table["first_frame"]])
    )
    last = times.reindex(
        pd.MultiIndex.from_arrays([table["take"], table["last_frame"]])
    )
    table["start_s"] = np.round(first.to_numpy(), 6)
    table["stop_s"] = np.round(last.to_numpy() + 1.0 / fs, 6)
    # A segment stops where the next one of its stretch starts (a file's times
    # may be rounded, e.g. to 1 ms by Motive 3, unlike time + 1 / fs).
    following = table.groupby(["take", "trial"])["start_s"].shift(-1)
    table["stop_s"] = following.fillna(table["stop_s"])
    table["file"] = [str(paths[t]) for t in table["take"]]
    return table[COLUMNS]


def _channel_names(markers, vertical_axis):
    axes = {"y": ("x", "z"), "z": ("x", "y"), "fit": ("u", "v")}[vertical_axis]
    return [f"{m} {a}" for m in markers for a in axes]


def _figures(
    model, trials, labels, out, paths, markers, vertical_axis, progress, stretches
):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sksew.plotting import plot_segmentation

    planar = model[:-1].transform(trials)
    names = _channel_names(markers, vertical_axis)
    stems = [p.stem for p in paths]
    for take, path in enumerate(paths):
        shown = [i for i, t in enumerate(trials.ids) if int(t) == take]
        if not shown:
            continue
        name = stems[take] if stems.count(stems[take]) == 1 else f"{stems[take]}_{take}"
        target = out / f"{name}.png"
        fig = plot_segmentation(
            planar, labels, trials=shown, channel_names=names, fs=trials.fs
        )
        # Each panel by its stretch's number within the take, as segments.csv
        # numbers it (plot_segmentation counts the trials of all takes).
        for axis, i in zip(fig.axes, shown, strict=False):
            axis.set_ylabel(f"trial {stretches[i]}")
        fig.suptitle(str(path))
        fig.savefig(target, dpi=100)
        plt.close(fig)
        progress(f"wrote {target}")


def run(args, progress):
    """Segment takes; see ``sksew segment --help``."""
    paths = check_files(args.takes, "take")
    kinds = [sniff(p) for p in paths]
    for path, kind in zip(paths, kinds, strict=True):
        if kind == "shokac":
            raise CommandError(
                f"{path}: expected a Motive CSV export or a C3D file; got a "
                "ShokacChip force log, which sksew classify reads."
            )
    if args.markers is not None:
        _names(args.markers)  # checked before any file is read
    settings = _settings(args)
    out = _out_dir(args.out)
    model_path = None
    if args.model is not None:
        (model_path,) = check_files([args.model], "model file")
    if out is not None or model_path is not None:
        need_module("skops", "skops")
    if out is not None:
        need_module("matplotlib", "plot")

    from sksew.io import load_model, save_model, to_trials

    saved = None
    if model_path is not None:
        progress(f"loading {model_path}")
        model, metadata = load_model(model_path, return_metadata=True)
        if not hasattr(model[-1], "predict_segments"):
            raise CommandError(
                f"{model_path}: expected a segmentation model saved by sksew "
                f"segment; got a {type(model[-1]).__name__} as its last step."
            )
        saved = metadata.get("markers")
    else:
        model = _pipeline(settings, args.vertical_axis, args.jobs, progress)
    markers = _markers(args, model_path, saved)
    df = _read(paths, kinds, markers, args.length_units, progress)
    _check_positions(df, paths, markers)
    trials = to_trials(df, names=markers)
    if args.max_gap is not None:
        trials = _cut_long_gaps(trials, args.max_gap)
    trials, stretches = _long_enough(trials, paths, _frames_needed(model, trials.fs))
    n_frames = sum(len(t) for t in trials)
    if model_path is not None:
        progress(f"segmenting {len(trials)} trial(s), {n_frames} frames")
        try:
            labels = model.predict(trials)
        except ValueError as error:
            raise CommandError(
                f"{model_path}: {error} Give the --markers the model was fitted on."
            ) from None
        segments = model[-1].predict_segments(model[:-1].transform(trials))
    else:
        progress(
            f"segmenting {len(trials)} trial(s), {n_frames} frames at "
            f"{trials.fs:g} Hz, {settings['restarts']} restart(s)"
        )
        with _progress_to_stderr(progress):
            labels = model.fit_predict(trials)
        segments = model[-1].segments_
    table = segment_table(segments, trials, df, paths, stretches)
    if out is None:
        table.to_csv(sys.stdout, index=False, lineterminator="\n")
        return 0
    out.mkdir(exist_ok=True)
    table.to_csv(out / "segments.csv", index=False, lineterminator="\n")
    progress(f"wrote {out / 'segments.csv'} ({len(table)} segments)")
    if model_path is None:
        save_model(model, out / "model.skops", metadata={"markers": markers})
        progress(f"wrote {out / 'model.skops'}")
    _figures(
        model,
        trials,
        labels,
        out,
        paths,
        markers,
        args.vertical_axis,
        progress,
        stretches,
    )
    return 0
