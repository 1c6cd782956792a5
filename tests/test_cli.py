"""The sksew command, run as a user runs it: in a subprocess."""

import json
import pickle
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

import sksew
from sksew.cli import main

ROOT = Path(__file__).parents[1]
SHARED = ROOT.parent / "shared" / "data" / "motive"
EXPORTS = sorted(SHARED.glob("*.csv")) + sorted(
    (ROOT / "tests/data/motive").glob("*.csv")
)


def sksew_cmd(*args, check=False):
    """Run ``python -m sksew ARGS``; return the completed process."""
    result = subprocess.run(
        [sys.executable, "-m", "sksew", *map(str, args)],
        capture_output=True,
        text=True,
    )
    if check and result.returncode != 0:
        raise AssertionError(f"exit {result.returncode}: {result.stderr}")
    return result


def sksew_main(capsys, *args):
    """Run ``sksew ARGS`` in this process (no interpreter start-up); as sksew_cmd."""
    capsys.readouterr()
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return types.SimpleNamespace(returncode=code, stdout=out, stderr=err)


def assert_one_line_error(result, *fragments):
    assert result.returncode == 2, result
    assert result.stdout == ""
    # Progress lines may come first; the error is one line, the last.
    lines = result.stderr.strip().splitlines()
    assert [line for line in lines if "error:" in line] == lines[-1:], result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[-1], lines[-1]


def test_version_flag_prints_version():
    result = sksew_cmd("--version", check=True)
    assert result.stdout.strip() == f"sksew {sksew.__version__}"


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    for command in ("demo", "info", "calibrate", "classify"):
        assert command in out


def test_help_imports_neither_numpy_nor_scikit_learn():
    # What keeps `sksew --help` fast: nothing heavy is imported to answer it.
    code = (
        "import sys\n"
        "from sksew.cli import main\n"
        "for args in (['--help'], ['info', '--help'], ['classify', '--help']):\n"
        "    try:\n"
        "        main(args)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "heavy = [m for m in ('numpy', 'pandas', 'sklearn') if m in sys.modules]\n"
        "print('HEAVY', heavy, file=sys.stderr)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert "HEAVY []" in result.stderr


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["read", "x.csv"], "invalid choice: 'read'"),
        (["info"], "the following arguments are required: FILE"),
        (["classify", "x.csv"], "--model"),
        (["calibrate", "--method", "three", "s.csv", "--out", "m"], "--method"),
    ],
)
def test_usage_errors_are_one_line_with_status_2(args, fragment):
    assert_one_line_error(sksew_cmd(*args), fragment, "--help")


def test_demo_checks_its_arguments_before_simulating():
    assert_one_line_error(sksew_cmd("demo", "--n-tasks", "0"), "at least 1; got 0")


# --- sksew info --------------------------------------------------------------


@pytest.fixture(scope="module")
def info_json():
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    result = sksew_cmd("info", "--json", "--quiet", *EXPORTS, check=True)
    assert result.stderr == ""
    return json.loads(result.stdout)


def test_info_describes_every_real_export(info_json):
    from sksew.io import read_motive

    assert [r["file"] for r in info_json] == [str(p) for p in EXPORTS]
    for report, path in zip(info_json, EXPORTS, strict=True):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            units = None if report["units"] else "m"
            df = read_motive(path, length_units=units)
        assert report["format"] == "Motive CSV"
        assert report["version"] == df.attrs["format_version"]
        assert report["fs"] == df.attrs["fs"]
        assert report["n_frames"] == df.attrs["n_frames"]
        assert report["duration_s"] == pytest.approx(
            df.attrs["n_frames"] / df.attrs["fs"]
        )
        assert [a["name"] for a in report["assets"]] == list(
            dict.fromkeys(df["marker"].astype(str))
        )
        for asset in report["assets"]:
            rows = df[df["marker"].astype(str) == asset["name"]]
            assert asset["occluded"] == pytest.approx(rows["x"].isna().mean())
        assert sum(report["asset_counts"].values()) == len(report["assets"])


def test_info_counts_frame_jumps_and_names_the_missing_unit(info_json):
    by_name = {Path(r["file"]).name: r for r in info_json}
    jumps = by_name.get("pathviewr_v1.23_rigidbodies_100hz_m_from_frame72210.csv")
    if jumps is None:
        pytest.skip("the pathviewr rigid-body export is not present")
    assert (jumps["frame_jumps"], jumps["absent_frames"]) == (4, 31957)
    assert (jumps["first_frame"], jumps["last_frame"]) == (72210, 105100)
    rbm = by_name["rbm_v1.22_euler_240to60hz_resaved.csv"]
    assert rbm["units"] is None
    assert (rbm["fs"], rbm["capture_fs"]) == (60.0, 240.0)
    assert rbm["asset_counts"] == {"Rigid Body": 2, "Marker": 11}
    assert [a["markers"] for a in rbm["assets"][:2]] == [4, 4]


def test_info_table_has_a_block_per_file_with_progress_on_stderr():
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    result = sksew_cmd("info", *EXPORTS, check=True)
    blocks = result.stdout.strip().split("\n\n")
    assert [b.splitlines()[0] for b in blocks] == [str(p) for p in EXPORTS]
    for block in blocks:
        assert "  format          Motive CSV 1.2" in block
        assert "  rate            " in block
    progress = result.stderr.strip().splitlines()
    assert progress == [
        f"reading {p} ({k}/{len(EXPORTS)})" for k, p in enumerate(EXPORTS, 1)
    ]


def test_info_checks_every_file_before_reading_any(tmp_path):
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    result = sksew_cmd("info", EXPORTS[0], tmp_path / "absent.csv")
    assert_one_line_error(result, "absent.csv: no such file")


def test_info_names_the_file_and_line_of_a_bad_export(tmp_path):
    bad = tmp_path / "cut.csv"
    bad.write_text("Format Version,1.23,Export Frame Rate,120\nFrame,Time\n1,x\n")
    assert_one_line_error(sksew_cmd("info", bad), f"{bad}, line ")


def test_info_lists_the_assets_of_an_export_without_data_rows(tmp_path, capsys):
    # A header whose data rows are all gone: it said "assets none".
    text = (
        "Format Version,1.23,Export Frame Rate,120,Length Units,Meters,"
        "Total Exported Frames,10\n\n,Type,Marker,Marker,Marker\n"
        ",Name,hand,hand,hand\n,ID,1,1,1\n,,Position,Position,Position\n"
        "Frame,Time (Seconds),X,Y,Z\n"
    )
    take = tmp_path / "empty.csv"
    take.write_text(text)
    result = sksew_main(capsys, "info", "-q", take)
    assert "  assets          1 Asset named in the header; no frames to show" in (
        result.stdout
    )
    assert result.stdout.splitlines()[8].split() == ["hand", "-"]
    assert "got 0, so 10 frame(s) are missing" in result.stdout
    (report,) = json.loads(sksew_main(capsys, "info", "--json", "-q", take).stdout)
    assert report["assets"] == [{"name": "hand", "frames": 0, "occluded": None}]


def test_info_table_lines_up_japanese_asset_names(tmp_path, capsys):
    # Each CJK character takes two terminal columns; the table was padded by
    # characters, so the columns after a Japanese name were two per character off.
    text = (
        "Format Version,1.23,Export Frame Rate,120,Length Units,Meters,"
        "Total Exported Frames,2\n\n,Type,Marker,Marker,Marker,Marker,Marker,Marker\n"
        ",Name,右手,右手,右手,left,left,left\n,ID,1,1,1,2,2,2\n"
        ",,Position,Position,Position,Position,Position,Position\n"
        "Frame,Time (Seconds),X,Y,Z,X,Y,Z\n0,0,1,2,3,1,2,3\n1,0.008333,1,2,3,,,\n"
    )
    take = tmp_path / "take.csv"
    take.write_text(text, encoding="utf-8")
    lines = sksew_main(capsys, "info", "-q", take).stdout.splitlines()
    rows = [line for line in lines if line.startswith(("  右手", "  left"))]
    assert [r.index("Marker") + sum(ord(c) > 0x3000 for c in r) for r in rows] == [
        rows[1].index("Marker")
    ] * 2


def test_info_names_a_c3d_file_once(tmp_path, capsys):
    pytest.importorskip("ezc3d")
    from sksew.datasets import make_sewing_session
    from sksew.io import write_c3d

    markers, _ = make_sewing_session(1, random_state=0)
    path = tmp_path / "take.c3d"
    write_c3d(markers, path)
    result = sksew_main(capsys, "info", "-q", path)
    assert result.stdout.splitlines()[1] == "  format          C3D"


def test_info_refuses_a_file_of_no_known_format(tmp_path):
    odd = tmp_path / "notes.txt"
    odd.write_text("hello\n")
    assert_one_line_error(sksew_cmd("info", odd), f"{odd}, line 1: expected a Motive")


def test_info_ends_quietly_on_a_closed_pipe():
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    # Enough output to fill the pipe, so the writes after `head` left fail.
    args = [sys.executable, "-m", "sksew", "info", "--json", "-q"] + [
        str(EXPORTS[0])
    ] * 200
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = process.stdout.readline()
    process.stdout.close()
    stderr = process.stderr.read().decode()
    process.wait(timeout=120)
    assert first.strip() == b"["
    assert process.returncode == 0
    assert stderr == ""


def test_info_reads_shokac_logs(tmp_path):
    from sksew.datasets import make_pickup_trials
    from sksew.io import write_shokac

    force, _ = make_pickup_trials(n_per_class=1, random_state=0)
    trial = force[force["trial"] == force["trial"].iloc[0]]
    path = tmp_path / "pickup.csv"
    write_shokac(trial, path, fs=force.attrs["fs"], calibration={})
    (report,) = json.loads(sksew_cmd("info", "--json", path, check=True).stdout)
    assert report["format"] == "ShokacChip log"
    assert report["asset_counts"] == {"Sensor": 2}
    assert report["n_frames"] == trial["frame"].nunique()
    assert report["units"] == "raw"


# --- sksew calibrate ---------------------------------------------------------


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    from sksew.datasets import make_calibration_sweep

    sweep = make_calibration_sweep(0, random_state=0)
    path = tmp_path_factory.mktemp("sweeps") / "thumb.csv"
    sweep.to_csv(path, index=False)
    return path, sweep


def test_calibrate_prints_the_rmse_before_and_after_and_saves(sweep_file, tmp_path):
    pytest.importorskip("skops")
    from sksew.io import load_model
    from sksew.preprocessing import FingerWidthCalibrator, calibration_rmse

    path, sweep = sweep_file
    gain = sweep.attrs["nominal_gain"]
    out = tmp_path / "thumb.skops"
    result = sksew_cmd("calibrate", path, "--out", out, "--nominal-gain", gain)
    assert result.returncode == 0, result.stderr
    X, y = [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
    expected = FingerWidthCalibrator().fit(X, y)
    table = calibration_rmse(expected, X, y, nominal_gain=gain)
    header, row = result.stdout.strip().splitlines()
    assert header.startswith("sweep, a (N), b (raw), RMSE 0-10 N before, after")
    values = [float(v) for v in row.split(", ")[1:]]
    assert values[:2] == pytest.approx([expected.a_[0], expected.b_[0]], abs=1e-3)
    assert values[2:] == pytest.approx(
        [
            table.rmse_before[0],
            table.rmse_after[0],
            table.rmse_before[1],
            table.rmse_after[1],
        ],
        abs=0.006,
    )
    loaded = load_model(out)
    np.testing.assert_allclose(loaded.transform(X)[0], expected.transform(X)[0])
    assert "fitting" in result.stderr and f"wrote {out}" in result.stderr


def test_calibrate_names_the_sweep_it_cannot_fit_and_prints_no_table(
    sweep_file, tmp_path, capsys
):
    # The first 0.5 s of a sweep never saturates: the error named no file,
    # after the table's header had been printed.
    pytest.importorskip("skops")
    path, sweep = sweep_file
    short = tmp_path / "short.csv"
    sweep.iloc[:49].to_csv(short, index=False)
    result = sksew_main(capsys, "calibrate", path, short, "--out", tmp_path / "c.skops")
    assert_one_line_error(result, f"{short}: The data of channel 0 cannot follow")


def test_calibrate_says_a_sweep_is_not_comma_separated(sweep_file, tmp_path, capsys):
    pytest.importorskip("skops")
    path, sweep = sweep_file
    german = tmp_path / "sweep.csv"
    sweep.to_csv(german, index=False, sep=";", decimal=",")
    result = sksew_main(capsys, "calibrate", german, "--out", tmp_path / "c.skops")
    assert_one_line_error(result, "separated by ';' or tabs", "'.' as decimal point")


def test_calibrate_names_the_missing_column_and_the_option(sweep_file, tmp_path):
    path, _ = sweep_file
    result = sksew_cmd("calibrate", path, "--out", tmp_path / "m", "--raw", "z")
    assert_one_line_error(result, f"{path}, line 1: expected a column 'z'", "--raw")


def test_calibrate_names_the_line_of_a_bad_number(tmp_path):
    sweep = tmp_path / "sweep.csv"
    sweep.write_text("raw,force\n1,0.1\n2,0.2\n3,abc\n4,0.4\n")
    result = sksew_cmd("calibrate", sweep, "--out", tmp_path / "m")
    assert_one_line_error(result, f"{sweep}, line 4:", "'abc'")


def test_calibrate_checks_the_output_folder_before_fitting(sweep_file, tmp_path):
    path, _ = sweep_file
    result = sksew_cmd("calibrate", path, "--out", tmp_path / "nowhere" / "m.skops")
    assert_one_line_error(result, "does not exist")


def test_calibrate_combines_per_finger_sweeps_channel_by_channel(sweep_file, tmp_path):
    pytest.importorskip("skops")
    from sksew.datasets import make_calibration_sweep
    from sksew.io import load_model
    from sksew.preprocessing import FingerWidthCalibrator

    thumb, thumb_sweep = sweep_file
    index = tmp_path / "index.csv"
    index_sweep = make_calibration_sweep(2, random_state=1)
    index_sweep.rename(columns={"raw": "z"}).to_csv(index, index=False)
    result = sksew_cmd(
        "calibrate", thumb, thumb, "--out", tmp_path / "m.skops", "--raw", "raw"
    )
    assert result.returncode == 0, result.stderr
    result = sksew_cmd("calibrate", thumb, index, "--raw", "z", "--out", tmp_path / "m")
    assert_one_line_error(result, f"{thumb}, line 1: expected a column 'z'")
    index_sweep.to_csv(index, index=False)
    out = tmp_path / "fingers.skops"
    result = sksew_cmd("calibrate", thumb, index, "--out", out, "-q")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    rows = result.stdout.strip().splitlines()[1:]
    assert [r.split(", ")[0] for r in rows] == [str(thumb), str(index)]
    combined = load_model(out)
    raw = np.c_[
        thumb_sweep["raw"].to_numpy()[:500], index_sweep["raw"].to_numpy()[:500]
    ]
    for k, sweep in enumerate([thumb_sweep, index_sweep]):
        alone = FingerWidthCalibrator().fit(
            [sweep[["raw"]].to_numpy()], [sweep["force"].to_numpy()]
        )
        np.testing.assert_allclose(
            combined.transform([raw])[0][:, k], alone.transform([raw[:, [k]]])[0][:, 0]
        )


# --- sksew classify ----------------------------------------------------------


@pytest.fixture(scope="module")
def force_model(tmp_path_factory):
    pytest.importorskip("skops")
    from sklearn.pipeline import make_pipeline

    from sksew.datasets import make_pickup_trials
    from sksew.io import save_model, to_trials, write_shokac
    from sksew.neighbors import DTWNearestTemplate
    from sksew.preprocessing import LowPassFilter

    folder = tmp_path_factory.mktemp("pickup")
    force, labels = make_pickup_trials(n_per_class=3, random_state=0)
    fs = force.attrs["fs"]
    trials = to_trials(force, names=["thumb"], channels=["fz"])
    model = make_pipeline(LowPassFilter(4.0, fs=fs), DTWNearestTemplate())
    model.fit(trials[::2], labels[::2])
    save_model(model, folder / "pickup.skops")
    paths = []
    for k, (_, part) in enumerate(force.groupby("trial", sort=False)):
        paths.append(folder / f"trial_{k}.csv")
        write_shokac(part, paths[-1], fs=fs, calibration={})
    return folder / "pickup.skops", paths, model.predict(trials)


def test_classify_prints_the_predictions_as_csv(force_model):
    model, paths, expected = force_model
    result = sksew_cmd("classify", "--model", model, *paths, "--sensors", "thumb")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert lines[0] == "file,class"
    assert lines[1:] == [f"{p},{c}" for p, c in zip(paths, expected, strict=True)]


def _header_only(path, target):
    lines = path.read_text().splitlines(keepends=True)
    end = next(i for i, line in enumerate(lines) if line.startswith("time_s,"))
    target.write_text(
        "".join(line for line in lines[: end + 1] if "n_samples" not in line)
    )
    return target


def test_classify_refuses_a_log_with_a_header_only_before_printing(
    force_model, tmp_path, capsys
):
    # It gives no trial: the predictions of the files after it were printed
    # against the wrong file names before the command failed.
    model, paths, _ = force_model
    empty = _header_only(paths[0], tmp_path / "empty.csv")
    result = sksew_main(
        capsys,
        "classify",
        "--model",
        model,
        paths[1],
        empty,
        paths[2],
        "--sensors",
        "thumb",
    )
    assert_one_line_error(result, f"{empty}: holds no samples")


def test_classify_names_the_file_without_the_chosen_sensor(
    force_model, tmp_path, capsys
):
    model, paths, _ = force_model
    result = sksew_main(
        capsys, "classify", "--model", model, paths[0], "--sensors", "ring"
    )
    assert_one_line_error(result, f"{paths[0]}: holds no samples of sensor(s) ['ring']")


def test_classify_names_the_log_cut_inside_its_last_line(force_model, tmp_path, capsys):
    # One sensor has a sample less: the error named "Trial 1", not the file.
    model, paths, _ = force_model
    text = paths[1].read_text()
    cut = tmp_path / "cut.csv"
    cut.write_text(text[: text.rstrip("\n").rfind("\n") + 12])
    result = sksew_main(capsys, "classify", "--model", model, paths[0], cut)
    assert_one_line_error(result, f"{cut}: Trial 1 has no row for sensor", "--sensors")


def test_classify_prints_each_file_with_its_own_prediction(force_model, capsys):
    model, paths, expected = force_model
    order = [3, 0, 5, 1]
    result = sksew_main(
        capsys,
        "classify",
        "--model",
        model,
        *[paths[k] for k in order],
        "--sensors",
        "thumb",
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()[1:]
    assert lines == [f"{paths[k]},{expected[k]}" for k in order]


def test_classify_says_how_to_choose_the_channels(force_model):
    model, paths, _ = force_model
    result = sksew_cmd("classify", "--model", model, *paths[:2])
    assert_one_line_error(result, "channel", "--sensors")


def test_classify_refuses_a_pickle(force_model, tmp_path):
    _, paths, _ = force_model
    fake = tmp_path / "model.skops"
    fake.write_bytes(pickle.dumps({"not": "a model"}))
    result = sksew_cmd("classify", "--model", fake, *paths[:1])
    assert_one_line_error(result, f"{fake}: a model file must be a skops file")


def test_classify_refuses_motion_capture_files(force_model):
    model, _, _ = force_model
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    result = sksew_cmd("classify", "--model", model, EXPORTS[0])
    assert_one_line_error(result, "expected a ShokacChip log")


# --- sksew segment -----------------------------------------------------------


def _least_occluded(report, n=2):
    """Names of the n assets of a take seen most often (never-seen ones excluded)."""
    seen = [a for a in report["assets"] if a["occluded"] < 1.0]
    return [a["name"] for a in sorted(seen, key=lambda a: a["occluded"])[:n]]


# Quick settings: the tests check the command, not the segmentation.
QUICK = ["--restarts", "1", "--min", "0.3", "--mean", "1", "--max", "2", "-q"]


@pytest.mark.slow
@pytest.mark.parametrize("path", EXPORTS, ids=lambda p: p.name)
def test_segment_runs_on_every_real_export(path, info_json, tmp_path):
    pytest.importorskip("skops")
    pytest.importorskip("matplotlib")
    import pandas as pd

    from sksew.io import load_model

    (report,) = [r for r in info_json if r["file"] == str(path)]
    markers = _least_occluded(report)
    units = [] if report["units"] else ["--length-units", "cm"]
    if not markers:
        result = sksew_cmd("segment", path, "--markers", "hand", *units, *QUICK)
        assert_one_line_error(result, "are not assets", "--markers")
        return
    out = tmp_path / "out"
    result = sksew_cmd(
        "segment", path, "--markers", ",".join(markers), *units, *QUICK, "--out", out
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    table = pd.read_csv(out / "segments.csv")
    assert list(table.columns) == [
        "file",
        "trial",
        "first_frame",
        "last_frame",
        "start_s",
        "stop_s",
        "class",
    ]
    assert (table["file"] == str(path)).all()
    # Segments tile each continuous stretch of the take, in order.
    for _, part in table.groupby("trial"):
        assert (
            part["first_frame"].to_numpy()[1:] == part["last_frame"].to_numpy()[:-1] + 1
        ).all()
        assert (part["start_s"].to_numpy()[1:] == part["stop_s"].to_numpy()[:-1]).all()
    assert table["first_frame"].min() == report["first_frame"]
    assert table["last_frame"].max() == report["last_frame"]
    assert (out / f"{path.stem}.png").stat().st_size > 0
    assert load_model(out / "model.skops")[-1].n_channels_in_ == 2 * len(markers)


@pytest.mark.slow
def test_segment_with_a_saved_model_predicts_the_same_segments(info_json, tmp_path):
    pytest.importorskip("skops")
    pytest.importorskip("matplotlib")
    by_name = {Path(r["file"]).name: r for r in info_json}
    report = by_name.get("pathviewr_v1.23_labeled_markers_30hz_mm.csv")
    if report is None:
        pytest.skip("the pathviewr labeled-marker export is not present")
    markers = ",".join(_least_occluded(report))
    out = tmp_path / "fit"
    take = report["file"]
    sksew_cmd("segment", take, "--markers", markers, *QUICK, "--out", out, check=True)
    # The model records its markers: --markers may be left out, or repeated.
    for given in ([], ["--markers", markers]):
        result = sksew_cmd(
            "segment", take, *given, "--model", out / "model.skops", "-q"
        )
        assert result.returncode == 0, result.stderr
        assert result.stdout == (out / "segments.csv").read_text()
    first = markers.split(",")[0]
    wrong = sksew_cmd(
        "segment", take, "--markers", first, "--model", out / "model.skops"
    )
    assert_one_line_error(
        wrong, f"was fitted on --markers {markers}; got {first}", "Leave --markers out"
    )
    # A model saved without them (by save_model alone) still needs --markers.
    from sksew.io import load_model, save_model

    bare = save_model(load_model(out / "model.skops"), tmp_path / "bare.skops")
    missing = sksew_cmd("segment", take, "--model", bare)
    assert_one_line_error(missing, "does not record the markers", "--markers NAMES")
    wrong = sksew_cmd("segment", take, "--markers", first, "--model", bare)
    assert_one_line_error(wrong, "Give the --markers the model was fitted on")
    odd = save_model(
        load_model(bare), tmp_path / "odd.skops", metadata={"markers": markers}
    )
    result = sksew_cmd("segment", take, "--model", odd)
    assert_one_line_error(result, "must be a list of names", "--markers NAMES")
    fitting = sksew_cmd(
        "segment",
        take,
        "--markers",
        markers,
        "--model",
        out / "model.skops",
        "--classes",
        "4",
    )
    assert_one_line_error(fitting, "--classes set how a model is fitted")


def test_segment_without_markers_or_model_says_what_to_give(capsys):
    if not EXPORTS:
        pytest.skip("no real Motive exports found")
    result = sksew_main(capsys, "segment", EXPORTS[0], *QUICK)
    assert_one_line_error(result, "--markers NAMES is required", "sksew info TAKE")


def test_segment_shows_progress_of_reading_restarts_and_sweeps(tmp_path):
    from sksew.datasets import make_sewing_session
    from sksew.io import write_motive

    markers, _ = make_sewing_session(1, random_state=0)
    (path,) = write_motive(markers, tmp_path / "task_{trial}.csv")
    result = sksew_cmd(
        "segment",
        path,
        "--markers",
        "left_hand,right_hand",
        *["--restarts", "2", "--min", "0.3", "--mean", "1", "--max", "2"],
    )
    assert result.returncode == 0, result.stderr
    lines = result.stderr.splitlines()
    assert lines[0] == f"reading {path} (1/1)"
    assert any(line.startswith("segmenting 1 trial(s)") for line in lines)
    assert any("init 1 sweep 1:" in line for line in lines)  # the second restart
    assert any("Done   2 out of   2" in line for line in lines)
    header, *rows = result.stdout.strip().splitlines()
    assert header == "file,trial,first_frame,last_frame,start_s,stop_s,class"
    assert rows and all(row.startswith(f"{path},0,") for row in rows)


def _session_take(tmp_path, edit):
    from sksew.datasets import make_sewing_session
    from sksew.io import write_motive

    markers, _ = make_sewing_session(1, random_state=0)
    (path,) = write_motive(edit(markers.copy()), tmp_path / "task_{trial}.csv")
    return path


def test_segment_max_gap_cuts_the_take_at_a_long_occlusion(tmp_path, capsys):
    # Without it, a 1 s occlusion is bridged by a straight line and segmented.
    def occlude(df):
        frame = df["frame"].to_numpy()
        hidden = (df["marker"] == "right_hand") & (frame >= 200) & (frame < 320)
        df.loc[hidden, ["x", "y", "z"]] = np.nan
        return df

    path = _session_take(tmp_path, occlude)
    args = ["segment", path, "--markers", "left_hand,right_hand", *QUICK]
    result = sksew_main(capsys, *args, "--max-gap", "0.5")
    assert result.returncode == 0, result.stderr
    assert "cut out 3 gap(s) longer than max_gap='0.5s'" in result.stderr
    rows = [r.split(",") for r in result.stdout.strip().splitlines()[1:]]
    spans = {(int(r[1]), int(r[2]), int(r[3])) for r in rows}
    assert {t for t, _, _ in spans} == {0, 1}
    assert min(f for t, f, _ in spans if t == 1) == 320
    assert max(last for t, _, last in spans if t == 0) == 199
    assert_one_line_error(
        sksew_main(capsys, *args, "--max-gap", "0"), "--max-gap must be a positive"
    )


def test_segment_names_its_option_for_an_export_without_a_unit(capsys):
    # The reader's error said "Pass length_units='m'", the Python argument.
    take = ROOT / "tests/data/motive/rbm_v1.22_euler_240to60hz_resaved.csv"
    result = sksew_main(capsys, "segment", take, "--markers", "RigidBody 01", *QUICK)
    assert_one_line_error(result, f"{take}, line 1:", "--length-units m, cm or mm")
    assert "length_units=" not in result.stderr


def test_segment_names_a_marker_occluded_throughout(tmp_path, capsys):
    # The gap filler cannot fill it; the segmenter then asked for a gap filler.
    def occlude(df):
        df.loc[df["marker"] == "right_hand", ["x", "y", "z"]] = np.nan
        return df

    path = _session_take(tmp_path, occlude)
    result = sksew_main(
        capsys, "segment", path, "--markers", "left_hand,right_hand", *QUICK
    )
    assert_one_line_error(
        result, f"{path}: marker(s) right_hand have no position", "--markers"
    )
    assert "GapFiller" not in result.stderr


def _five_frame_island(df):
    """Frame numbers jump by 100 at frame 400 and again 5 frames later (500-504)."""
    frame = df["frame"].to_numpy().copy()
    frame[frame >= 400] += 100
    frame[frame >= 505] += 100
    df["frame"] = frame
    return df


def test_segment_leaves_out_a_stretch_too_short_to_filter_and_says_where(
    tmp_path, capsys
):
    # Frame numbers jump twice around 5 frames: the low-pass filter needs 16,
    # which failed the whole command without naming the take.
    path = _session_take(tmp_path, _five_frame_island)
    result = sksew_main(
        capsys, "segment", path, "--markers", "left_hand,right_hand", *QUICK
    )
    assert result.returncode == 0, result.stderr
    assert (
        "warning: left out 1 continuous stretch(es) of frames with fewer than the 16 "
        f"frames the low-pass filter needs (5 frame(s) in all; first: {path} frames "
        "500-504); they get no segment."
    ) in result.stderr
    rows = [r.split(",") for r in result.stdout.strip().splitlines()[1:]]
    # The stretches keep their numbers: 0 before the island, 2 after it.
    assert sorted({r[1] for r in rows}) == ["0", "2"]
    assert {r[2] for r in rows} >= {"0", "605"}


@pytest.mark.slow
def test_segment_figure_numbers_the_stretches_as_segments_csv(tmp_path, monkeypatch):
    # The panels were numbered by position among all trials: with a stretch
    # left out (or a second take), not as segments.csv numbers them.
    pytest.importorskip("skops")
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    path = _session_take(tmp_path, _five_frame_island)
    drawn = []
    save = Figure.savefig

    def record(fig, *args, **kwargs):
        drawn.append([axis.get_ylabel() for axis in fig.axes])
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    out = tmp_path / "out"
    args = ["segment", str(path), "--markers", "left_hand,right_hand", *QUICK]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main([*args, "--out", str(out)]) == 0
    assert drawn == [["trial 0", "trial 2"]]
    assert sorted(
        set(
            np.loadtxt(
                out / "segments.csv", delimiter=",", skiprows=1, usecols=1, dtype=int
            )
        )
    ) == [0, 2]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--min", "2", "--max", "1"], "0 < --min <= --mean <= --max"),
        (["--markers", "a,,b"], "comma-separated marker"),
        (["--out", "/nonexistent/folder/out"], "parent folder"),
        (["--jobs", "0"], "--jobs must be"),
    ],
)
def test_segment_checks_its_arguments_before_reading(extra, fragment, tmp_path):
    take = tmp_path / "take.csv"
    take.write_text("Format Version,1.23\n")  # never read: the check comes first
    args = ["segment", take, "--markers", "hand", *extra]
    result = sksew_cmd(*args)
    assert_one_line_error(result, fragment)
    assert "reading" not in result.stderr
