"""What every sub-command shares: errors, progress, file checks, formats.

Nothing heavy is imported here, so that ``sksew --help`` stays fast.
"""

import os
import sys
from pathlib import Path


class CommandError(Exception):
    """A bad argument or file; its message is printed as one line."""


class Progress:
    """Print progress lines on standard error, unless quiet.

    Parameters
    ----------
    quiet : bool
        Whether to print nothing.
    """

    def __init__(self, quiet):
        self.quiet = quiet

    def __call__(self, message):
        """Print ``message`` as one line on standard error."""
        if not self.quiet:
            print(message, file=sys.stderr, flush=True)


def check_files(paths, what="file"):
    """Every path as a Path; a missing or unreadable one is a CommandError."""
    checked = []
    for path in paths:
        p = Path(path)
        if not p.exists():
            raise CommandError(f"{path}: no such {what}. Check the path.")
        if p.is_dir():
            raise CommandError(f"{path}: is a directory; give the {what}s in it.")
        if not os.access(p, os.R_OK):
            raise CommandError(f"{path}: cannot be read (permission denied).")
        checked.append(p)
    return checked


def check_out_file(path):
    """The output file as a Path, once its folder exists."""
    p = Path(path)
    if p.is_dir():
        raise CommandError(f"--out {path}: is a directory; give a file name.")
    if not p.parent.exists() and str(p.parent) not in ("", "."):
        raise CommandError(
            f"--out {path}: the folder {p.parent} does not exist. Create it first."
        )
    return p


def need_module(module, extra):
    """Fail before any work when an optional extra is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CommandError(
            f"this command needs {module}, the optional extra '{extra}': "
            f'pip install "sksew[{extra}]".'
        )


def sniff(path):
    """The format of a recording: "motive", "shokac" or "c3d"."""
    with open(path, "rb") as f:
        head = f.read(512)
    if path.suffix.lower() == ".c3d" or (len(head) > 1 and head[1] == 0x50):
        return "c3d"
    first = head.split(b"\n", 1)[0].decode("utf-8", "replace").strip()
    if first.startswith("Format Version"):
        return "motive"
    if first.startswith("#") or first.startswith("time_s,"):
        return "shokac"
    raise CommandError(
        f"{path}, line 1: expected a Motive CSV export ('Format Version,...'), a "
        f"ShokacChip log ('# format: sksew-shokac/1') or a C3D file; got "
        f"{first[:60]!r}."
    )


def has_length_units(path):
    """Whether a Motive export states its length unit on its first line."""
    with open(path, "rb") as f:
        return b"Length Units" in f.readline()
