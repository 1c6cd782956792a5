"""The ``sksew`` command line.

Each sub-command lives in its own module of ``sksew._cli`` and is imported
only when it runs, so ``sksew --help`` and ``sksew --version`` answer without
importing scikit-learn. Every command checks its arguments before any work,
prints progress on standard error (``--quiet`` silences it) and results on
standard output. A bad argument or file prints one line, naming the file, the
line and the fix, and exits with status 2; a closed pipe (``sksew info f |
head -1``) ends quietly.
"""

import argparse
import importlib
import os
import sys
import warnings

import sksew

__all__ = ["main"]

_EPILOG = "Run 'sksew COMMAND --help' for the options of a command."


class _Parser(argparse.ArgumentParser):
    """argparse, with its usage errors said in one line."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}. See '{self.prog} --help'.\n")


def _add(sub, name, common, *, help, description, handler):
    parser = sub.add_parser(
        name,
        help=help,
        description=description,
        parents=[common],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(handler=handler)
    return parser


def _build_parser():
    parser = _Parser(
        prog="sksew",
        description="Motion measurement, segmentation and force classification "
        "for automated sewing.",
        epilog=_EPILOG,
    )
    parser.add_argument(
        "--version", action="version", version=f"sksew {sksew.__version__}"
    )
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "-q", "--quiet", action="store_true", help="print no progress on stderr"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    demo = _add(
        sub,
        "demo",
        common,
        help="run the whole pipeline on built-in simulated recordings and report",
        description="Simulate a sewing session, pick-up force trials and a "
        "calibration sweep with a fixed seed, run sksew's pipeline on them and "
        "print a short report.",
        handler="sksew._demo:run",
    )
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    demo.add_argument(
        "--n-tasks",
        type=int,
        default=5,
        help="task repetitions to simulate (default 5)",
    )
    demo.add_argument(
        "--out",
        metavar="DIR",
        help="folder for the session's Motive exports, segments.csv and figures",
    )

    info = _add(
        sub,
        "info",
        common,
        help="say what Motive, C3D or ShokacChip files hold",
        description="For each file: format and version, take, capture start, "
        "rate, frames (with frame-number jumps), duration, units, and every "
        "asset (marker, rigid body, sensor) with the share of its frames that "
        "are missing (occluded).",
        handler="sksew._cli.info:run",
    )
    info.add_argument("files", nargs="+", metavar="FILE", help="recordings to read")
    info.add_argument(
        "--json", action="store_true", help="print a JSON list, one object per file"
    )
    info.add_argument(
        "--length-units",
        choices=["m", "cm", "mm", "in", "ft"],
        help="unit of a Motive export's lengths when the file does not state it",
    )

    segment = _add(
        sub,
        "segment",
        common,
        help="segment motion-capture takes into motions with the GP-HSMM",
        description="The paper's pipeline on real exports: the chosen markers' "
        "gaps filled, a low-pass filter, projection onto the horizontal plane, "
        "and GP-HSMM segmentation. Writes segments.csv (file, trial, first and "
        "last frame, start and stop in seconds, class), a figure per take and "
        "the fitted model to --out DIR, or the segments as CSV to stdout. "
        "Frame-number jumps split a take into trials (numbered from 0).",
        handler="sksew._cli.segment:run",
    )
    segment.add_argument("takes", nargs="+", metavar="TAKE", help="Motive or C3D")
    segment.add_argument(
        "--markers",
        metavar="NAMES",
        help="comma-separated markers or rigid bodies, e.g. left_hand,right_hand "
        "(with --model: by default those it was fitted on)",
    )
    segment.add_argument(
        "--classes", type=int, metavar="N", help="motion classes (default 5)"
    )
    for name, default, what in (
        ("min", 0.5, "shortest"),
        ("max", 3.5, "longest"),
        ("mean", 2.0, "typical"),
    ):
        segment.add_argument(
            f"--{name}",
            type=float,
            metavar="SECONDS",
            help=f"{what} motion in seconds (default {default:g})",
        )
    segment.add_argument(
        "--restarts", type=int, metavar="N", help="GP-HSMM restarts (default 8)"
    )
    segment.add_argument(
        "--cutoff", type=float, metavar="HZ", help="low-pass cut-off (default 6 Hz)"
    )
    segment.add_argument(
        "--max-gap",
        type=float,
        metavar="SECONDS",
        help="cut the takes at occlusions longer than this, whose frames then get "
        "no segment (default: fill every gap, however long, by linear "
        "interpolation)",
    )
    segment.add_argument("--seed", type=int, help="random seed (default 0)")
    segment.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="restarts run in parallel (default 1; -1: all processors). With "
        "N > 1 progress is shown per restart, not per sweep",
    )
    segment.add_argument(
        "--vertical-axis",
        choices=["y", "z", "fit"],
        default="y",
        help="the device's up axis (Motive: y), or fit the table plane",
    )
    segment.add_argument(
        "--length-units",
        choices=["m", "cm", "mm", "in", "ft"],
        help="unit of the lengths when a file does not state it",
    )
    segment.add_argument(
        "--out", metavar="DIR", help="folder for segments.csv, figures and model.skops"
    )
    segment.add_argument(
        "--model",
        metavar="FILE",
        help="segment with this saved model (predict) instead of fitting one",
    )

    calibrate = _add(
        sub,
        "calibrate",
        common,
        help="fit the finger-width force calibration to per-finger sweeps",
        description="Fit F = a(1 - exp(-x/b)) (the paper's Eq. 4) to each "
        "calibration sweep: a CSV file with a header row, one row per sample, "
        "holding one finger sensor's raw output and the desk sensor's force in "
        "newtons. Prints a and b and the RMSE before and after calibration over "
        "0-10 N and 0-15 N for each sweep, and saves one calibrator that applies "
        "the curve of the k-th sweep to channel k of the trials (e.g. thumb.csv "
        "index.csv for trials of the thumb's and the index finger's fz).",
        handler="sksew._cli.calibrate:run",
    )
    calibrate.add_argument(
        "sweeps", nargs="+", metavar="SWEEP", help="sweep CSV file, one per finger"
    )
    calibrate.add_argument(
        "--out", required=True, metavar="FILE", help="model file to write (.skops)"
    )
    calibrate.add_argument(
        "--raw", default="raw", metavar="COLUMN", help="raw-output column (raw)"
    )
    calibrate.add_argument(
        "--force", default="force", metavar="COLUMN", help="desk-force column (force)"
    )
    calibrate.add_argument(
        "--method",
        choices=["least_squares", "two_point"],
        default="least_squares",
        help="least_squares over all samples, or the paper's two_point",
    )
    calibrate.add_argument(
        "--nominal-gain",
        type=float,
        default=1.0,
        metavar="N_PER_RAW",
        help="newtons per raw unit of the uncalibrated reading, for the RMSE "
        "before calibration (default 1.0)",
    )

    classify = _add(
        sub,
        "classify",
        common,
        help="classify force trials with a saved model; prints CSV",
        description="Load a fitted force pipeline saved by sksew.io.save_model "
        "(e.g. calibrator, low-pass filter, DTWNearestTemplate) and classify "
        "ShokacChip logs, one trial per file. Prints CSV with columns file and "
        "class.",
        handler="sksew._cli.classify:run",
    )
    classify.add_argument(
        "--model", required=True, metavar="FILE", help="model file (.skops)"
    )
    classify.add_argument("trials", nargs="+", metavar="TRIALS", help="ShokacChip logs")
    classify.add_argument(
        "--sensors",
        metavar="NAMES",
        help="comma-separated sensors to use, in order (default: all, file order)",
    )
    classify.add_argument(
        "--channels",
        default="fz",
        metavar="NAMES",
        help="comma-separated force channels of each sensor (default fz)",
    )
    return parser


def _one_line(error):
    text = " ".join(str(error).split())
    return text or type(error).__name__


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"warning: {_one_line(message)}", file=sys.stderr)


def _silence_stdout():
    """After a closed pipe, send what is left of stdout nowhere."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - stdout is not a file
        pass


def main(argv=None):
    """Run the ``sksew`` command.

    Parameters
    ----------
    argv : list of str, default=None
        Arguments without the program name; ``None`` reads ``sys.argv``.

    Returns
    -------
    status : int
        Exit status: 0 on success, 2 for a bad argument or file.

    Examples
    --------
    >>> from sksew.cli import main
    >>> main([])  # doctest: +ELLIPSIS
    usage: sksew ...
    0
    """
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stdout)
        return 0
    from sksew._cli._common import CommandError, Progress

    module, name = args.handler.split(":")
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            run = getattr(importlib.import_module(module), name)
            return run(args, Progress(args.quiet))
    except BrokenPipeError:
        _silence_stdout()
        return 0
    except KeyboardInterrupt:
        print(f"sksew {args.command}: interrupted", file=sys.stderr)
        return 130
    except (CommandError, ValueError, OSError, ImportError) as error:
        print(f"sksew {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2
