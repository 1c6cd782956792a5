"""``sksew info FILE...``: what each recording holds, as a table or JSON."""

import json
import math
import sys
import warnings

import numpy as np

from sksew._cli._common import check_files, has_length_units, need_module, sniff

_FORMATS = {"motive": "Motive CSV", "shokac": "ShokacChip log", "c3d": "C3D"}


def _read(path, kind, length_units):
    """The tidy frame of one file, and the reader's warnings as notes."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if kind == "motive":
            from sksew.io import read_motive

            units = length_units
            if units is None and not has_length_units(path):
                # Nothing shown depends on the unit; say that the file lacks it.
                units = "m"
            df = read_motive(path, length_units=units)
        elif kind == "shokac":
            from sksew.io import read_shokac

            df = read_shokac(path)
        else:
            need_module("ezc3d", "c3d")
            from sksew.io import read_c3d

            df = read_c3d(path, length_units=length_units)
    notes = [str(w.message).removeprefix(f"{path}: ") for w in caught]
    return df, notes


def _frames(frames):
    """First and last frame number, jumps and absent frame numbers."""
    frames = np.unique(np.asarray(frames))
    if frames.size == 0:
        return None, None, 0, 0
    steps = np.diff(frames)
    jumps = steps[steps > 1]
    return int(frames[0]), int(frames[-1]), int(jumps.size), int((jumps - 1).sum())


def _assets(df, entity, value):
    """One row per asset (marker, rigid body or sensor) with its occluded share."""
    rows = []
    for name, part in df.groupby(entity, observed=True, sort=False):
        row = {"name": str(name)}
        if "type" in part:
            row["type"] = str(part["type"].iloc[0])
        row["frames"] = int(len(part))
        row["occluded"] = float(part[value].isna().mean()) if len(part) else 0.0
        rows.append(row)
    if not rows and hasattr(df[entity], "cat"):
        # No frames, yet the header names the assets: list them, unseen.
        rows = [
            {"name": str(name), "frames": 0, "occluded": None}
            for name in df[entity].cat.categories
        ]
    # Markers named "Body:marker" (and Motive's rigid-body markers) belong to
    # the asset named before the colon.
    names = {r["name"] for r in rows}
    for row in rows:
        if row.get("type") == "Rigid Body":
            prefix = row["name"] + ":"
            row["markers"] = sum(n.startswith(prefix) for n in names)
    return rows


def _timestamp(value):
    if value is None:
        return None
    return value.isoformat() if hasattr(value, "isoformat") else str(value)


def _readable_time(text):
    """An ISO timestamp as ``2019-09-18 16:30:02.695``; other text unchanged."""
    import re

    match = re.fullmatch(
        r"(\d{4}-\d\d-\d\d)T(\d\d:\d\d:\d\d)(\.\d{1,3})?\d*", text or ""
    )
    if match is None:
        return text
    return f"{match[1]} {match[2]}{match[3] or ''}"


def describe(path, kind=None, length_units=None):
    """Everything ``sksew info`` says about one file, as a JSON-ready dict."""
    kind = kind or sniff(path)
    df, notes = _read(path, kind, length_units)
    attrs = df.attrs
    fs = attrs.get("fs")
    entity, value = ("sensor", "fz") if kind == "shokac" else ("marker", "x")
    if kind == "shokac":
        per_sensor = df.groupby("sensor", observed=True)["frame"]
        n_frames = int(per_sensor.size().max()) if len(df) else 0
        first, last, n_jumps, absent = (
            _frames(df["seq"])
            if len(df)
            else (
                None,
                None,
                0,
                0,
            )
        )
    else:
        n_frames = int(attrs.get("n_frames", df["frame"].nunique()))
        first, last, n_jumps, absent = _frames(df["frame"])
    assets = _assets(df, entity, value)
    counts = {}
    for asset in assets:
        kind_name = asset.get("type", "Sensor" if kind == "shokac" else "Marker")
        if asset["occluded"] is None:
            kind_name = "Asset"  # of a type the frame cannot tell without rows
        counts[kind_name] = counts.get(kind_name, 0) + 1
    units = attrs.get("units") if kind == "shokac" else attrs.get("length_units")
    capture = attrs.get("capture_frame_rate")
    return {
        "file": str(path),
        "format": _FORMATS[kind],
        "version": attrs.get("format_version"),
        "take": attrs.get("take_name"),
        "capture_start": _timestamp(attrs.get("capture_start_time")),
        "fs": fs,
        "capture_fs": capture if capture is not None and capture != fs else None,
        "n_frames": n_frames,
        "first_frame": first,
        "last_frame": last,
        "duration_s": n_frames / fs if fs else None,
        "units": units,
        "frame_jumps": n_jumps,
        "absent_frames": absent,
        "asset_counts": counts,
        "assets": assets,
        "notes": notes,
    }


def _number(value, unit=""):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "unknown"
    return f"{value:g}{unit}"


def _duration(seconds):
    if seconds is None:
        return "unknown"
    minutes, rest = divmod(seconds, 60.0)
    text = f"{seconds:.3f} s"
    return text + (f" ({int(minutes)} min {rest:.1f} s)" if minutes else "")


def _span(report):
    """How long the frame numbers span, when jumps make it longer."""
    if not report["frame_jumps"] or not report["fs"]:
        return ""
    n = report["last_frame"] - report["first_frame"] + 1
    return f" of frames; the numbers span {_duration(n / report['fs'])}"


def _width(text):
    """Columns `text` takes in a terminal: CJK characters take two."""
    import unicodedata

    return sum(2 if unicodedata.east_asian_width(c) in "WF" else 1 for c in text)


def format_table(report):
    """The readable text of one report."""
    noun = "sensors" if report["format"] == "ShokacChip log" else "assets"
    frames = f"{report['n_frames']}"
    if report["first_frame"] is not None:
        label = "samples" if noun == "sensors" else "frames"
        frames += f" ({label} {report['first_frame']}-{report['last_frame']}"
        if report["frame_jumps"]:
            frames += (
                f"; {report['frame_jumps']} jump(s), {report['absent_frames']} "
                "numbers absent"
            )
        frames += ")"
    rate = _number(report["fs"], " Hz")
    if report["capture_fs"] is not None:
        rate += f" (captured at {report['capture_fs']:g} Hz)"
    counts = ", ".join(f"{n} {t}" for t, n in report["asset_counts"].items())
    version = report["version"]
    # read_c3d's format_version is "c3d": "C3D c3d" would say it twice.
    version = f" {version}" if version and version != report["format"].lower() else ""
    fields = [
        ("format", report["format"] + version),
        ("take", report["take"]),
        ("capture start", _readable_time(report["capture_start"])),
        ("rate", rate),
        ("frames", frames),
        ("duration", _duration(report["duration_s"]) + _span(report)),
        ("units", report["units"] or "not stated in the file"),
        (noun, counts or "none"),
    ]
    if report["assets"] and all(a["occluded"] is None for a in report["assets"]):
        fields[-1] = (noun, counts + " named in the header; no frames to show")
    lines = [report["file"]]
    lines += [f"  {key:<16}{val}" for key, val in fields if val is not None]
    assets = report["assets"]
    if assets:
        width = max(8, max(_width(a["name"]) for a in assets) + 2)
        has_type = "type" in assets[0]
        has_markers = any("markers" in a for a in assets)
        head = f"  {'name':<{width}}" + (f"{'type':<19}" if has_type else "")
        head += f"{'markers':>8}" if has_markers else ""
        lines.append(head + f"{'missing' if noun == 'sensors' else 'occluded':>9}")
        for a in assets:
            name = a["name"] + " " * (width - _width(a["name"]))
            line = f"  {name}" + (f"{a['type']:<19}" if has_type else "")
            if has_markers:
                line += f"{a.get('markers', '-'):>8}"
            occluded = "-" if a["occluded"] is None else f"{a['occluded']:.1%}"
            lines.append(line + f"{occluded:>9}")
    lines += [f"  note: {note}" for note in report["notes"]]
    return "\n".join(lines)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def run(args, progress):
    """Describe every file of ``args.files``; see ``sksew info --help``."""
    paths = check_files(args.files)
    kinds = [sniff(p) for p in paths]
    reports = []
    for k, (path, kind) in enumerate(zip(paths, kinds, strict=True), 1):
        progress(f"reading {path} ({k}/{len(paths)})")
        report = describe(path, kind, args.length_units)
        if args.json:
            reports.append(_json_safe(report))
        else:
            if k > 1:
                print()
            print(format_table(report), flush=True)
    if args.json:
        json.dump(reports, sys.stdout, indent=2)
        print()
    return 0
