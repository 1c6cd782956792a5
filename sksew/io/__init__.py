"""Device readers and writers, and the bridge to trial collections."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): a reader imports only what
# it needs, and importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "sksew.exceptions": ["FormatError"],
        "sksew.io._c3d": ["read_c3d", "write_c3d"],
        "sksew.io._model": ["load_model", "save_model"],
        "sksew.io._motive_read": ["read_motive"],
        "sksew.io._motive_write": ["write_motive"],
        "sksew.io._shokac": ["read_shokac", "write_shokac"],
        "sksew.io._shokac_serial": [
            "ShokacSerialReader",
            "read_shokac_serial",
            "stream_shokac",
        ],
        "sksew.io._split": ["split_trials"],
        "sksew.io._tidy": ["from_trials", "labels_to_frame", "to_trials"],
        "sksew.utils._trial_list": ["Trials"],
    },
)
