"""``sksew calibrate SWEEP... --out FILE``: fit and save a force calibration.

Each sweep is one finger's; the saved calibrator applies the curve of sweep
k to channel k of the trials it is given.
"""

import math

from sksew._cli._common import CommandError, check_files, check_out_file, need_module

# The paper reports its calibration error over these desk-force ranges (N).
_RANGES = ((0.0, 10.0), (0.0, 15.0))


def read_sweep(path, raw_column, force_column):
    """Raw output and desk force of a sweep CSV, checked line by line."""
    import numpy as np

    lines = path.read_text(encoding="utf-8-sig").splitlines()
    numbered = [
        (k, line)
        for k, line in enumerate(lines, 1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not numbered:
        raise CommandError(f"{path}: the sweep is empty; expected a header row.")
    header_line, header = numbered[0]
    names = [name.strip() for name in header.split(",")]
    columns = []
    for wanted, option in ((raw_column, "--raw"), (force_column, "--force")):
        if wanted not in names:
            fix = f"Name the column with {option}."
            if len(names) == 1 and (";" in header or "\t" in header):
                fix = (
                    "The cells seem separated by ';' or tabs: save the sweep as "
                    "comma-separated CSV, with '.' as decimal point."
                )
            raise CommandError(
                f"{path}, line {header_line}: expected a column {wanted!r} in the "
                f"header; got {', '.join(repr(n) for n in names)}. {fix}"
            )
        columns.append(names.index(wanted))
    values = np.empty((len(numbered) - 1, 2))
    for row, (k, line) in enumerate(numbered[1:]):
        cells = line.split(",")
        for j, c in enumerate(columns):
            text = cells[c].strip() if c < len(cells) else ""
            try:
                values[row, j] = float(text)
            except ValueError:
                raise CommandError(
                    f"{path}, line {k}: expected a number in column "
                    f"{names[c]!r}; got {text!r}. Fix or remove the line."
                ) from None
            if not math.isfinite(values[row, j]):
                raise CommandError(
                    f"{path}, line {k}: expected a finite number in column "
                    f"{names[c]!r}; got {text!r}. Remove the line."
                )
    if len(values) < 3:
        raise CommandError(
            f"{path}: a sweep needs at least 3 samples; got {len(values)}."
        )
    return values[:, 0], values[:, 1]


def run(args, progress):
    """Fit a calibration to the sweeps; see ``sksew calibrate --help``."""
    paths = check_files(args.sweeps, "sweep file")
    out = check_out_file(args.out)
    need_module("skops", "skops")
    if not args.nominal_gain > 0:
        raise CommandError(
            f"--nominal-gain must be a positive number of newtons per raw unit; got "
            f"{args.nominal_gain:g}."
        )
    sweeps = [read_sweep(p, args.raw, args.force) for p in paths]

    from sksew.io import save_model
    from sksew.preprocessing import (
        FingerWidthCalibrator,
        calibration_rmse,
        combine_calibrators,
    )

    fitted, rows = [], []
    for path, (raw, force) in zip(paths, sweeps, strict=True):
        progress(f"fitting {path} ({raw.size} samples)")
        X, y = [raw[:, None]], [force]
        try:
            calibrator = FingerWidthCalibrator(method=args.method).fit(X, y)
        except ValueError as error:
            raise CommandError(f"{path}: {error}") from None
        table = calibration_rmse(
            calibrator, X, y, ranges=_RANGES, nominal_gain=args.nominal_gain
        )
        errors = ", ".join(
            f"{r.rmse_before:.2f}, {r.rmse_after:.2f}" for r in table.itertuples()
        )
        rows.append(f"{path}, {calibrator.a_[0]:.3f}, {calibrator.b_[0]:.3f}, {errors}")
        fitted.append(calibrator)
    # Printed once every sweep is fitted: a sweep that fails prints no table.
    print(
        "sweep, a (N), b (raw), "
        + ", ".join(f"RMSE {lo:g}-{hi:g} N before, after (N)" for lo, hi in _RANGES)
    )
    print("\n".join(rows))
    # One curve per sweep, applied to consecutive channels: channel k of the
    # trials is the finger of SWEEP k.
    model = fitted[0] if len(fitted) == 1 else combine_calibrators(fitted)
    save_model(model, out)
    progress(f"wrote {out}")
    return 0
