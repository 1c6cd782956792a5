"""``sksew demo``: the whole pipeline on simulated recordings, with a report.

Each section simulates what the paper records, runs the estimators a user would
chain, and prints what they found next to the simulator's ground truth. With
an output folder, the demo also writes the simulated session as Motive
exports, the segments as ``segments.csv`` (the columns of ``sksew segment``)
and the paper's figures.
"""

import contextlib
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["run", "run_demo"]


def _print(*lines, file=None):
    for line in lines:
        print(line, file=file or sys.stdout)


def _calibration_section(seed, out):
    from sksew.datasets import make_calibration_sweep
    from sksew.preprocessing import FingerWidthCalibrator, calibration_rmse

    _print(
        "Fingertip force calibration, F = a(1 - exp(-x/b)) (paper section VI-A)",
        "  operator   a (N)   b (raw)   RMSE 0-10 N before -> after   "
        "RMSE 0-15 N before -> after",
        file=out,
    )
    calibrators = {}
    for operator in range(4):
        sweep = make_calibration_sweep(operator, random_state=seed + operator)
        X, y = [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
        calibrator = FingerWidthCalibrator().fit(X, y)
        table = calibration_rmse(
            calibrator, X, y, nominal_gain=sweep.attrs["nominal_gain"]
        )
        r10, r15 = table.iloc[0], table.iloc[1]
        _print(
            f"  {operator:>8}   {calibrator.a_[0]:5.1f}   {calibrator.b_[0]:7.1f}   "
            f"{r10.rmse_before:10.2f} -> {r10.rmse_after:4.2f} N"
            f"{r15.rmse_before:21.2f} -> {r15.rmse_after:4.2f} N",
            file=out,
        )
        calibrators[operator] = (calibrator, sweep)
    _print(
        "  (the paper: 1.33 -> 0.59 N over 0-10 N, 2.70 -> 1.35 N over 0-15 N)",
        file=out,
    )
    return calibrators


def _pickup_section(seed, calibrators, out):
    from sklearn.frozen import FrozenEstimator
    from sklearn.model_selection import StratifiedKFold, cross_val_score
    from sklearn.pipeline import make_pipeline

    from sksew.datasets import make_pickup_trials
    from sksew.io import read_shokac, to_trials, write_shokac
    from sksew.neighbors import DTWNearestTemplate
    from sksew.preprocessing import LowPassFilter, combine_calibrators

    simulated, labels = make_pickup_trials(n_per_class=6, random_state=seed)
    fs = simulated.attrs["fs"]
    # Through the ShokacChip log format and back, as a lab's recordings arrive.
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for trial, part in simulated.groupby("trial", sort=False):
            paths.append(Path(folder) / f"pickup_{trial}.csv")
            write_shokac(part, paths[-1], fs=fs, calibration={})
        force = read_shokac(paths)
    force.attrs["operator"] = simulated.attrs["operator"]
    operator = force.attrs["operator"]
    calibrator, _ = calibrators[operator]
    counts = ", ".join(
        f"{(labels == c).sum()} {c!r}" for c in np.unique(labels).tolist()
    )
    _print(
        "",
        "Pick-up force trials: one piece vs several (paper section VI-B, Table I)",
        f"  {len(labels)} trials ({counts}), {fs:g} Hz, operator {operator}, "
        f"written as ShokacChip logs and read back in {force.attrs['units']!r} units",
        "  pipeline: FrozenEstimator(FingerWidthCalibrator) -> LowPassFilter(4 Hz) "
        "-> DTWNearestTemplate",
        "  one template per class (the first trial of each), the rest are tests:",
        file=out,
    )
    fingers_of = {
        "thumb": ["thumb"],
        "index finger": ["index"],
        "both fingers": ["thumb", "index"],
    }
    models = {}
    for title, fingers in fingers_of.items():
        # The operator's one sweep calibrates each finger's sensor.
        both = combine_calibrators([calibrator] * len(fingers))
        models[title] = make_pipeline(
            FrozenEstimator(both), LowPassFilter(4.0, fs=fs), DTWNearestTemplate()
        )
    for title, fingers in fingers_of.items():
        trials = to_trials(force, names=fingers, channels=["fz"])
        n_right, n_test = _one_template_per_class(models[title], trials, labels)
        cv = StratifiedKFold(n_splits=3, shuffle=True, random_state=seed)
        cv_scores = cross_val_score(models[title], trials, labels, cv=cv)
        _print(
            f"    {title:<13} accuracy {n_right / n_test:4.0%} ({n_right}/{n_test});"
            f"  3-fold cross-validated, every training trial a template: "
            f"{cv_scores.mean():.0%}",
            file=out,
        )
    # One session of 12 trials is a coarse estimate; the mean over sessions
    # is what compares with the paper's Table I.
    n_sessions = 20
    totals = dict.fromkeys(fingers_of, 0)
    n_tests = 0
    for k in range(1, n_sessions + 1):
        session, session_labels = make_pickup_trials(
            n_per_class=6, operator=operator, random_state=seed + k
        )
        for title, fingers in fingers_of.items():
            trials = to_trials(session, names=fingers, channels=["fz"])
            n_right, n_test = _one_template_per_class(
                models[title], trials, session_labels
            )
            totals[title] += n_right
        n_tests += n_test
    _print(
        f"  over {n_sessions} more simulated sessions, one template per class: "
        + ", ".join(f"{t} {totals[t] / n_tests:.0%}" for t in fingers_of)
        + " (paper: 90%, 80%, 90%)",
        file=out,
    )
    return force, labels, models["both fingers"]


def _one_template_per_class(model, trials, labels):
    """Fit on the first trial of each class, as the paper does; test the rest."""
    template = np.array([np.flatnonzero(labels == c)[0] for c in np.unique(labels)])
    test = np.setdiff1d(np.arange(len(labels)), template)
    model.fit([trials[i] for i in template], labels[template])
    predicted = model.predict([trials[i] for i in test])
    return int((predicted == labels[test]).sum()), len(test)


def _session_section(seed, n_tasks, out, folder):
    from sksew.datasets import make_sewing_session
    from sksew.io import read_motive, to_trials, write_motive
    from sksew.preprocessing import PlanarProjector

    markers, segments = make_sewing_session(n_tasks, random_state=seed)
    fs = markers.attrs["fs"]
    n_frames = markers.groupby("trial")["frame"].nunique()
    occluded = markers["x"].isna().mean()
    _print(
        "",
        "Simulated sewing session (OptiTrack V120:Trio, paper section VI-D)",
        f"  {n_tasks} task repetitions, {markers['marker'].nunique()} markers, "
        f"{int(n_frames.sum())} frames ({n_frames.sum() / fs:.1f} s at {fs:g} Hz), "
        f"{occluded:.2%} of marker frames occluded",
        file=out,
    )
    paths = write_motive(markers, Path(folder) / "task_{trial}.csv")
    read_back = read_motive(paths)
    hands = ["left_hand", "right_hand"]
    original = to_trials(markers, names=hands)
    recovered = to_trials(read_back, names=hands)
    max_error = max(
        float(np.nanmax(np.abs(a - b)))
        for a, b in zip(original, recovered, strict=True)
    )
    _print(
        f"  written as {n_tasks} Motive 1.23 CSV exports and read back with "
        f"read_motive: max difference {max_error * 1000:.3f} mm",
        file=out,
    )
    planar = PlanarProjector(vertical_axis="y").fit_transform(recovered)
    _print(
        f"  back-of-hand markers projected to the horizontal plane: "
        f"{recovered[0].shape[1]} -> {planar[0].shape[1]} channels per frame",
        file=out,
    )
    return planar, recovered, read_back, paths, segments, fs


def _segmentation_section(planar, segments, fs, seed, out, progress):
    import warnings

    from joblib import parallel_config
    from sklearn.exceptions import ConvergenceWarning

    from sksew.metrics import boundary_precision_recall_f1, frame_accuracy_score
    from sksew.segmentation import GPHSMMSegmenter

    # The motions' durations in seconds (see the settings guide in
    # docs/segmentation.rst): a motion lasts 0.5-3.5 s, about 2 s. Lengths as
    # durations select the motion-capture settings (6 Hz smoothing before the
    # velocities, boundaries moved to the stillest frame within 0.75 s, beta=1).
    model = GPHSMMSegmenter(
        n_classes=3,
        fs=fs,
        min_length="0.5s",
        max_length="3.5s",
        mean_length="2s",
        n_init=8,
        interpolate_gaps=True,
        # Coarse-to-fine restarts take a fraction of a second each: in one
        # process they finish before a pool of workers would have started.
        random_state=seed,
    )
    progress(f"segmenting the session: {model.n_init} coarse-to-fine GP-HSMM restarts")
    tic = time.perf_counter()
    with (
        warnings.catch_warnings(record=True) as caught,
        parallel_config(verbose=0 if getattr(progress, "quiet", False) else 10),
    ):
        warnings.simplefilter("always", UserWarning)
        warnings.simplefilter("ignore", ConvergenceWarning)
        labels = model.fit_predict(planar)
    elapsed = time.perf_counter() - tic
    truth = [
        np.repeat(g["motion"].to_numpy(), (g["stop"] - g["start"]).to_numpy())
        for _, g in segments.groupby("trial", sort=False)
    ]
    accuracy = frame_accuracy_score(truth, labels)
    precision, recall, f1 = boundary_precision_recall_f1(
        truth, labels, tolerance=int(round(0.25 * fs)), zero_division=0.0
    )
    n_found = sum(len(np.flatnonzero(np.diff(lab))) for lab in labels)
    _print(
        f"  GP-HSMM segmentation ({model.n_classes} classes, {model.n_iter_} sweeps, "
        f"{elapsed:.1f} s): frame accuracy {accuracy:.3f} against Motions 1-3",
        f"  boundaries: {n_found} found, {len(segments) - segments['trial'].nunique()}"
        f" true; within 0.25 s: precision {precision:.2f}, recall {recall:.2f}, "
        f"F1 {f1:.2f}",
        file=out,
    )
    for warning in caught:
        _print(f"  note: {warning.message}", file=out)
    return model, labels, truth


def _figures(folder, calibrators, pickup, session, segmentation, progress):
    """The paper's figures of the demo's results, as PNG files in ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.base import clone

    from sksew import plotting
    from sksew.io import to_trials

    calibrator, sweep = calibrators[0]
    X, y = [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    figures = {
        "calibration.png": plotting.plot_calibration(
            calibrator, X, y, nominal_gain=sweep.attrs["nominal_gain"]
        )
    }
    force, labels, model = pickup
    fingers = ["thumb", "index"]
    trials = to_trials(force, names=fingers, channels=["fz"])
    templates = [int(np.flatnonzero(labels == c)[0]) for c in np.unique(labels)]
    model = clone(model).fit([trials[i] for i in templates], labels[templates])
    fig = plotting.plot_force_traces(
        trials, labels, classifier=model, channel_names=fingers
    )
    fig.axes[0].set_ylabel("normal force (N)")
    figures["pickup_forces.png"] = fig
    planar, fs = session
    segmenter, found, truth = segmentation
    names = ["left x", "left z", "right x", "right z"]
    figures["segmentation.png"] = plotting.plot_segmentation(
        planar, found, labels_true=truth, fs=fs, channel_names=names
    )
    figures["hand_paths.png"] = plotting.plot_hand_paths(
        planar, found, labels_true=truth, hand_names=["left", "right"]
    )
    figures["motion_primitives.png"] = plotting.plot_motion_primitives(
        segmenter, labels_true=truth, fs=fs, channel_names=names
    )
    for name, fig in figures.items():
        fig.savefig(Path(folder) / name, dpi=100)
        plt.close(fig)
        progress(f"wrote {Path(folder) / name}")


@contextlib.contextmanager
def _takes_folder(out_dir):
    """Where the session's Motive exports go: ``out_dir/takes`` or a temp dir."""
    if out_dir is None:
        with tempfile.TemporaryDirectory() as folder:
            yield folder
        return
    folder = Path(out_dir) / "takes"
    folder.mkdir(parents=True, exist_ok=True)
    yield folder


def run_demo(seed=0, n_tasks=5, file=None, out_dir=None, progress=None):
    """Run the demo and print its report.

    Parameters
    ----------
    seed : int, default=0
        Seed of every simulator and estimator in the demo.
    n_tasks : int, default=5
        Task repetitions of the simulated sewing session.
    file : file-like, default=None
        Where to print; ``None`` prints to standard output.
    out_dir : str or path-like, default=None
        Folder to write to: ``takes/task_*.csv`` (the simulated session as
        Motive exports), ``segments.csv`` (the GP-HSMM's segments, in the
        columns of ``sksew segment``) and the figures. ``None`` writes
        nothing.
    progress : callable, default=None
        Called with a line of progress at each step (the command line prints
        it on stderr); ``None`` reports none.

    Returns
    -------
    status : int
        0 once the report is printed.
    """
    import sksew

    out = file or sys.stdout
    if progress is None:
        from sksew._cli._common import Progress

        progress = Progress(quiet=True)
    start = time.perf_counter()
    _print(f"sksew {sksew.__version__} demo (seed {seed})", "", file=out)
    progress("fitting the calibration sweeps of 4 operators")
    calibrators = _calibration_section(seed, out)
    progress("classifying pick-up trials over 21 simulated sessions")
    pickup = _pickup_section(seed, calibrators, out)
    progress(f"simulating a session of {n_tasks} tasks, through Motive exports")
    with _takes_folder(out_dir) as folder:
        planar, trials, read_back, paths, segments, fs = _session_section(
            seed, n_tasks, out, folder
        )
    segmentation = _segmentation_section(planar, segments, fs, seed, out, progress)
    if out_dir is not None:
        from sksew._cli.segment import segment_table

        model = segmentation[0]
        table = segment_table(model.segments_, trials, read_back, paths)
        target = Path(out_dir) / "segments.csv"
        table.to_csv(target, index=False, lineterminator="\n")
        progress(f"wrote {target} ({len(table)} segments)")
        _figures(out_dir, calibrators, pickup, (planar, fs), segmentation, progress)
    _print("", f"done in {time.perf_counter() - start:.1f} s", file=out)
    return 0


def run(args, progress):
    """Run ``sksew demo`` with the parsed command-line arguments."""
    from sksew._cli._common import CommandError, need_module

    if args.n_tasks < 1:
        raise CommandError(f"--n-tasks must be at least 1; got {args.n_tasks}.")
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise CommandError(f"--out {args.out}: is a file; give a folder.")
        if not out.parent.exists():
            raise CommandError(
                f"--out {args.out}: its parent folder {out.parent} does not exist."
            )
        need_module("matplotlib", "plot")
        out.mkdir(exist_ok=True)
    return run_demo(
        seed=args.seed, n_tasks=args.n_tasks, out_dir=args.out, progress=progress
    )
