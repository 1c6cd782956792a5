"""``sksew classify --model FILE TRIALS...``: predictions of a saved model."""

import csv
import sys

from sksew._cli._common import CommandError, check_files, need_module, sniff


def _names(text, option):
    names = [n.strip() for n in text.split(",")] if text else []
    if text is not None and (not names or not all(names)):
        raise CommandError(
            f"{option} must be comma-separated names, e.g. 'thumb,index'; got {text!r}."
        )
    return names or None


def _check_samples(force, paths, sensors):
    """Every file holds samples of the sensors used, or the command fails.

    A log with a header only would give no trial, and the predictions of the
    files after it would be printed against the wrong file names.
    """
    import numpy as np

    counts = np.bincount(force["trial"].to_numpy(dtype=np.int64), minlength=len(paths))
    for path, count in zip(paths, counts, strict=True):
        if count == 0:
            raise CommandError(
                f"{path}: holds no samples (a header only), so it is no trial to "
                "classify. Leave it out, or record the trial again."
            )
    if sensors is None:
        return
    for k, path in enumerate(paths):
        held = set(force.loc[force["trial"].to_numpy() == k, "sensor"])
        missing = [s for s in sensors if s not in held]
        if missing:
            raise CommandError(
                f"{path}: holds no samples of sensor(s) {missing}; it holds "
                f"{sorted(held)}. Choose the sensors with --sensors."
            )


def _failing_file(force, paths, sensors, channels):
    """``"FILE: "`` of the first log that to_trials refuses on its own, or ''."""
    from sksew.io import to_trials

    trial = force["trial"].to_numpy()
    for k, path in enumerate(paths):
        try:
            to_trials(force[trial == k], names=sensors, channels=channels)
        except ValueError:
            return f"{path}: "
    return ""


def run(args, progress):
    """Classify force trials; see ``sksew classify --help``."""
    (model_path,) = check_files([args.model], "model file")
    paths = check_files(args.trials, "trial file")
    for path in paths:
        if sniff(path) != "shokac":
            raise CommandError(
                f"{path}: expected a ShokacChip log ('# format: sksew-shokac/1'); "
                "sksew classify reads force trials."
            )
    sensors = _names(args.sensors, "--sensors")
    channels = _names(args.channels, "--channels")
    need_module("skops", "skops")

    from skops.io.exceptions import UntrustedTypesFoundException

    from sksew.io import load_model, read_shokac, to_trials

    progress(f"loading {model_path}")
    try:
        model = load_model(model_path)
    except UntrustedTypesFoundException as error:
        raise CommandError(str(error)) from None
    if not hasattr(model, "predict"):
        raise CommandError(
            f"{model_path}: expected a fitted classifier (with predict); got a "
            f"{type(model).__name__}."
        )
    progress(f"reading {len(paths)} trial file(s)")
    force = read_shokac([str(p) for p in paths], trial=list(range(len(paths))))
    _check_samples(force, paths, sensors)
    try:
        trials = to_trials(force, names=sensors, channels=channels)
    except ValueError as error:
        where = _failing_file(force, paths, sensors, channels)
        raise CommandError(
            f"{where}{error} Here: choose the --sensors, or leave the file out."
        ) from None
    progress(f"classifying {len(trials)} trial(s)")
    try:
        predicted = model.predict(trials)
    except ValueError as error:
        raise CommandError(
            f"{model_path}: {error} Choose the sensors and channels the model was "
            "fitted on with --sensors and --channels."
        ) from None
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(["file", "class"])
    # Each trial's id is the index of its file (one trial per file).
    for k, label in zip(trials.ids, predicted, strict=True):
        writer.writerow([str(paths[int(k)]), label])
    return 0
