"""Build Motive export text by hand for the tests (independent of write_motive)."""

META = {
    "Format Version": "1.23",
    "Take Name": "take",
    "Take Notes": "",
    "Capture Frame Rate": "120.000000",
    "Export Frame Rate": "120.000000",
    "Capture Start Time": "2024-05-01 03.04.05.678 PM",
    "Total Frames in Take": "3",
    "Total Exported Frames": "3",
    "Rotation Type": "Quaternion",
    "Length Units": "Millimeters",
    "Coordinate Space": "Global",
}

MARKER = [("Marker", "hand:tip", "1", "Position", a) for a in "XYZ"]
RIGID_BODY = (
    [("Rigid Body", "hand", "2", "Rotation", a) for a in "XYZW"]
    + [("Rigid Body", "hand", "2", "Position", a) for a in "XYZ"]
    + [("Rigid Body", "hand", "2", "Mean Marker Error", "")]
)


def motive_text(
    columns,
    rows,
    *,
    meta=None,
    labels=True,
    parent=None,
    lead=("Frame", "Time (Seconds)"),
    newline="\r\n",
    drop=(),
):
    """Return the text of an export.

    columns : list of (type, name, id, category, axis), one per data column.
    rows : list of lists of cell strings (frame, time, [timecode], values...).
    meta : dict overriding META (a value of None drops the key).
    labels : whether the Type/Name/ID rows carry their labels (1.23+).
    parent : list of parent names per column, to add a Parent row.
    drop : header rows to leave out ("type", "name", "id", "category", "blank").
    """
    m = dict(META)
    m.update(meta or {})
    first = ",".join(f"{k},{v}" for k, v in m.items() if v is not None)
    pad = [""] * (len(lead) - 2)

    def row(label, cells):
        return ",".join(["", label if labels else "", *pad, *cells])

    lines = [first]
    if "blank" not in drop:
        lines.append("")
    parts = {
        "type": row("Type", [c[0] for c in columns]),
        "name": row("Name", [c[1] for c in columns]),
        "id": row("ID", [f'"{c[2]}"' for c in columns]),
    }
    for key in ("type", "name", "id"):
        if key not in drop:
            lines.append(parts[key])
    if parent is not None:
        lines.append(row("Parent", parent))
    if "category" not in drop:
        lines.append(",".join(["", "", *pad, *[c[3] for c in columns]]))
    lines.append(",".join([*lead, *[c[4] for c in columns]]))
    lines += [",".join(r) for r in rows]
    return newline.join(lines) + newline
