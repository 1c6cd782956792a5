"""read_motive on broken input: FormatError naming file, line and expectation."""

import importlib.util
import io
import random
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sksew.io import FormatError, read_motive

_spec = importlib.util.spec_from_file_location(
    "_motive_text", Path(__file__).with_name("_motive_text.py")
)
_mt = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mt)
MARKER, RIGID_BODY, motive_text = _mt.MARKER, _mt.RIGID_BODY, _mt.motive_text

LOCAL = Path(__file__).parents[1] / "data" / "motive"
SHARED = Path(__file__).parents[2].parent / "shared" / "data" / "motive"

ROWS = [[str(i), f"{i / 120:.6f}", "1.5", "2.5", "3.5"] for i in range(4)]
GOOD = motive_text(MARKER, ROWS)


def _write(tmp_path, content, name="take.csv"):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def _fails(tmp_path, content, line, expected, **kwargs):
    path = _write(tmp_path, content)
    pattern = rf"{re.escape(str(path))}, line {line}: .*{expected}"
    with pytest.raises(FormatError, match=pattern):
        read_motive(path, **kwargs)


def test_bad_empty_file(tmp_path):
    _fails(tmp_path, b"", 1, "the file is empty")
    _fails(tmp_path, b"\r\n  \n", 1, "the file is empty")


def test_bad_two_exports_joined_end_to_end(tmp_path):
    # cat a.csv b.csv: the second export's first line sits among the data rows.
    _fails(tmp_path, GOOD + GOOD, 12, r"another export: were files joined end to end")


def test_bad_byte_order_mark(tmp_path):
    _fails(tmp_path, b"\xef\xbb\xbf" + GOOD.encode(), 1, "byte-order mark")


def test_bad_binary_file(tmp_path):
    _fails(tmp_path, b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", 3, "binary file")


def test_bad_nul_byte_deep_in_data(tmp_path):
    rows = [[str(i), f"{i / 120:.6f}", "1.5", "2.5", "3.5"] for i in range(4000)]
    text = motive_text(MARKER, rows).replace(
        "3999,33.325000,1.5", "3999,33.325000,1\x005"
    )
    _fails(tmp_path, text, 4007, "expected a number or an empty cell in column 3")


def test_bad_not_a_motive_file(tmp_path):
    _fails(tmp_path, "time,x,y\n0,1,2\n", 1, "starts with 'Format Version,'")


@pytest.mark.parametrize("sep", [";", "\t"])
def test_bad_wrong_delimiter(tmp_path, sep):
    _fails(tmp_path, GOOD.replace(",", sep), 1, "delimiter")


def test_bad_missing_frame_row(tmp_path):
    text = GOOD.replace("Frame,Time (Seconds),X,Y,Z\r\n", "")
    _fails(tmp_path, text, 7, "'Frame,Time \\(Seconds\\)' row above the first data")


def test_bad_file_cut_inside_header(tmp_path):
    text = GOOD[: GOOD.index(",Name")]
    _fails(
        tmp_path, text, 4, "found none anywhere in the file \\(was it cut short\\?\\)"
    )


def test_bad_truncated_last_row(tmp_path):
    _fails(
        tmp_path,
        GOOD[:-6],
        11,
        "expected 5 comma-separated cells.*got 4.*cut short",
        on_truncated="raise",
    )


def test_bad_non_numeric_cell(tmp_path):
    text = GOOD.replace("2,0.016667,1.5", "2,0.016667,1.5x")
    _fails(
        tmp_path, text, 10, "expected a number or an empty cell in column 3; got '1.5x'"
    )


def test_bad_lone_carriage_return(tmp_path):
    _fails(tmp_path, GOOD.replace("2,0.016667,1.5", "2,0.016667,1\r5"), 10, "(CR)")


def test_bad_non_numeric_frame(tmp_path):
    _fails(tmp_path, GOOD.replace("\r\n1,", "\r\none,"), 9, "frame number .* got 'one'")


@pytest.mark.parametrize("row", ["1,0.008333,1.5,2.5,3.5,9", "1,0.008333,1.5,2.5"])
def test_bad_inconsistent_row_length(tmp_path, row):
    text = GOOD.replace("1,0.008333,1.5,2.5,3.5", row)
    _fails(tmp_path, text, 9, "expected 5 comma-separated cells, as in the Frame row")


def test_bad_decimal_commas(tmp_path):
    text = GOOD.replace("1.5,2.5", "1,5,2,5")
    _fails(tmp_path, text, 8, "got 7.*decimal comma")


def test_bad_decimal_commas_with_semicolons(tmp_path):
    text = GOOD.replace(",", ";").replace(".", ",")
    _fails(tmp_path, text, 1, "delimiter here is ';'")


def test_bad_blank_line_in_data(tmp_path):
    text = GOOD.replace("\r\n2,", "\r\n\r\n2,")
    _fails(tmp_path, text, 10, "got a blank line")


def test_bad_repeated_frame(tmp_path):
    text = GOOD.replace("2,0.016667", "1,0.016667")
    _fails(tmp_path, text, 10, "frame numbers to increase; got frame 1 after frame 1")


def test_bad_empty_time(tmp_path):
    _fails(tmp_path, GOOD.replace("3,0.025000", "3,"), 11, "a time in seconds")


def test_bad_header_not_utf8(tmp_path):
    _fails(tmp_path, GOOD.replace("take", "t\xe9ke").encode("latin-1"), 1, "UTF-8")


def test_bad_non_ascii_in_data(tmp_path):
    _fails(tmp_path, GOOD.replace("2,0.016667,1.5", "2,0.016667,1µ5"), 10, "'1µ5'")


def test_bad_unknown_length_unit(tmp_path):
    text = motive_text(MARKER, ROWS, meta={"Length Units": "Furlongs"})
    _fails(tmp_path, text, 1, "Millimeters, Inches or Feet; got 'Furlongs'")


def test_bad_frame_rate_not_a_number(tmp_path):
    text = motive_text(MARKER, ROWS, meta={"Export Frame Rate": "fast"})
    _fails(tmp_path, text, 1, "a number for 'Export Frame Rate'")


def test_bad_unknown_header_row_is_ignored_with_warning(tmp_path):
    text = motive_text(MARKER, ROWS).replace(",ID,", ",Asset Set,x,x,x\r\n,ID,")
    with pytest.warns(UserWarning, match="line 5: header row 'Asset Set' .* ignored"):
        df = read_motive(_write(tmp_path, text))
    assert len(df) == 4


def test_bad_missing_type_row(tmp_path):
    _fails(tmp_path, motive_text(MARKER, ROWS, drop=("type",)), 5, "Type row")


def test_bad_missing_category_row(tmp_path):
    text = motive_text(MARKER, ROWS, drop=("category",))
    _fails(tmp_path, text, 6, "Position/Rotation labels")


def test_bad_empty_asset_name(tmp_path):
    columns = [("Marker", "", "1", "Position", a) for a in "XYZ"]
    _fails(tmp_path, motive_text(columns, ROWS), 4, "an asset name in column 3")


def test_bad_axis_label(tmp_path):
    columns = MARKER[:2] + [("Marker", "hand:tip", "1", "Position", "Q")]
    _fails(tmp_path, motive_text(columns, ROWS), 7, "X, Y or Z under Position")


def test_bad_repeated_column(tmp_path):
    columns = MARKER[:2] + [("Marker", "hand:tip", "1", "Position", "X")]
    _fails(tmp_path, motive_text(columns, ROWS), 7, "'x' repeats in column 5")


# --- property-based: mutated real files -------------------------------------------


def _seeds():
    texts = {"synthetic": motive_text(RIGID_BODY + MARKER, [
        [str(i), f"{i / 120:.6f}"] + ["0.1", "", "0.3", "0.9", "10", "20", "30",
                                      "0.2", "1", "", "3"]
        for i in range(12)
    ])}  # fmt: skip
    for folder in (LOCAL, SHARED):
        for name in (
            "rbm_v1.22_euler_240to60hz_resaved.csv",
            "ha5dzs_v1.23_motive3_no_assets_header_only.csv",
            "pathviewr_v1.23_25rigidbodies_resaved_trunc.csv",
        ):
            path = folder / name
            if path.exists() and name not in texts:
                texts[name] = path.read_bytes()
    return {k: v.encode() if isinstance(v, str) else v for k, v in texts.items()}


SEEDS = _seeds()


def _data_rows(raw):
    """Count data rows after the Frame row, the way a person would."""
    lines = raw.split(b"\n")
    start = next(i for i, line in enumerate(lines) if line.startswith(b"Frame,"))
    rows = lines[start + 1 :]
    while rows and not rows[-1].strip(b", \t\r"):
        rows.pop()
    return len(rows)


@st.composite
def _mutated(draw):
    name = draw(st.sampled_from(sorted(SEEDS)))
    raw = bytearray(SEEDS[name])
    # Uniform positions from a drawn seed (hypothesis' own integers favour 0).
    rnd = random.Random(draw(st.integers(0, 2**32 - 1)))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cut", "duplicate", "corrupt", "drop_cell"]))
        lines = bytes(raw).split(b"\n")
        if kind == "cut":
            raw = raw[: rnd.randrange(len(raw) + 1)]
        elif kind == "duplicate":
            i = rnd.randrange(len(lines))
            lines.insert(i, lines[i])
            raw = bytearray(b"\n".join(lines))
        elif kind == "corrupt" and raw:
            i = rnd.randrange(len(raw))
            raw[i] = draw(
                st.sampled_from([0, 10, 13, 34, 44, 46, 45, 48, 57, 65, 0xFF, 0xE9])
            )
        elif kind == "drop_cell":
            i = rnd.randrange(len(lines))
            cells = lines[i].split(b",")
            if len(cells) > 1:
                del cells[rnd.randrange(len(cells))]
                lines[i] = b",".join(cells)
            raw = bytearray(b"\n".join(lines))
    return name, bytes(raw)


def _ends_inside_last_row(raw):
    """Whether the last data row lacks its line end (the file was cut there)."""
    text = raw.rstrip(b" \t")
    while text and not text.endswith((b"\n", b"\r")):
        line_start = text.rfind(b"\n") + 1
        if text[line_start:].strip(b", \t\r"):
            return True
        text = text[:line_start].rstrip(b" \t")
    return False


@settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(_mutated())
@pytest.mark.filterwarnings("ignore::UserWarning")  # e.g. frame jumps
@pytest.mark.parametrize("on_truncated", ["warn", "raise"])
def test_mutated_files_raise_format_error_or_lose_no_frame(on_truncated, case):
    name, raw = case
    units = "cm" if name.startswith("rbm") else None
    try:
        df = read_motive(io.BytesIO(raw), length_units=units, on_truncated=on_truncated)
    except FormatError as exc:
        assert re.match(r"<buffer>, line \d+: expected", str(exc)), str(exc)
        return
    n_rows = _data_rows(raw)
    if on_truncated == "warn" and _ends_inside_last_row(raw):
        # The cut row is left out, unless the metadata counts it.
        assert df.attrs["n_frames"] in (n_rows - 1, n_rows)
        n_rows = df.attrs["n_frames"]
    assert df.attrs["n_frames"] == n_rows
    n_assets = df["marker"].nunique()
    assert len(df) == n_rows * n_assets
    assert df.groupby("marker", observed=True).size().eq(n_rows).all()
    assert df["frame"].is_monotonic_increasing
