"""The ``sksew`` command line.

Estimators and simulators are imported inside the sub-commands, so
``sksew --version`` answers without importing scikit-learn.
"""

import argparse
import sys

import sksew

__all__ = ["main"]


def _build_parser():
    parser = argparse.ArgumentParser(
        prog="sksew",
        description="Motion measurement, segmentation and force classification "
        "for automated sewing.",
    )
    parser.add_argument(
        "--version", action="version", version=f"sksew {sksew.__version__}"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="run the whole pipeline on built-in simulated recordings and report",
        description="Simulate a sewing session, pick-up force trials and a "
        "calibration sweep with a fixed seed, run sksew's pipeline on them and "
        "print a short report.",
    )
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    demo.add_argument(
        "--n-tasks",
        type=int,
        default=5,
        help="task repetitions to simulate (default 5)",
    )
    return parser


def main(argv=None):
    """Run the ``sksew`` command.

    Parameters
    ----------
    argv : list of str, default=None
        Arguments without the program name; ``None`` reads ``sys.argv``.

    Returns
    -------
    status : int
        Exit status (0 on success).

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
    if args.command == "demo":
        from sksew._demo import run_demo

        return run_demo(seed=args.seed, n_tasks=args.n_tasks)
    raise AssertionError(f"unhandled command {args.command!r}")  # pragma: no cover
