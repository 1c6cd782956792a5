"""What the CSV readers share: pandas options that keep every float exact."""

import re

import pandas as pd

__all__ = ["EXACT_FLOATS"]


def _exact_float_options(version):
    """``read_csv`` options that parse floats to the nearest double.

    pandas 3.1 parses exactly by default and deprecates ``float_precision``;
    earlier versions need ``float_precision="round_trip"``, or a written value
    can read back one unit in the last place off.
    """
    major, minor = (int(part) for part in re.match(r"(\d+)\.(\d+)", version).groups())
    return {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}


EXACT_FLOATS = _exact_float_options(pd.__version__)
