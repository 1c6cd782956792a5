"""Device readers and writers, and the bridge to trial collections."""

from sksew.exceptions import FormatError
from sksew.io._c3d import read_c3d, write_c3d
from sksew.io._model import load_model, save_model
from sksew.io._motive_read import read_motive
from sksew.io._motive_write import write_motive
from sksew.io._shokac import read_shokac, write_shokac
from sksew.io._shokac_serial import (
    ShokacSerialReader,
    read_shokac_serial,
    stream_shokac,
)
from sksew.io._split import split_trials
from sksew.io._tidy import from_trials, labels_to_frame, to_trials
from sksew.utils._trial_list import Trials

__all__ = [
    "FormatError",
    "ShokacSerialReader",
    "Trials",
    "from_trials",
    "labels_to_frame",
    "load_model",
    "read_c3d",
    "read_motive",
    "read_shokac",
    "read_shokac_serial",
    "save_model",
    "split_trials",
    "stream_shokac",
    "to_trials",
    "write_c3d",
    "write_motive",
    "write_shokac",
]
