"""
Calibrating the finger-width force sensor
=========================================

The finger-width sensor does not measure the force at the fingertip directly:
it measures how much the finger widens when pressed, which saturates as the
finger flattens. The paper models the force as ``F = a (1 - exp(-x / b))`` of
the raw output ``x`` (its Eq. 4), with ``a`` and ``b`` found per operator by
pressing the finger onto a desk force sensor.

This example simulates such a calibration sweep, fits the curve with
:class:`~sksew.preprocessing.FingerWidthCalibrator`, and compares the force
read with a fixed gain (before calibration) and through the fitted curve
(after calibration) with the desk sensor's force.
"""

# %%
# Simulate a sweep and fit the curve
# ----------------------------------
# The sweep has a few press cycles from 0 to 15 N. The finger sensor follows
# the force through a first-order lag, which leaves a small hysteresis loop
# that no static curve can remove.
import matplotlib.pyplot as plt
import numpy as np

from sksew.datasets import make_calibration_sweep
from sksew.preprocessing import FingerWidthCalibrator, calibration_rmse

sweep = make_calibration_sweep(operator=0, random_state=0)
X = [sweep[["raw"]].to_numpy()]  # one trial, one channel: raw output
y = [sweep["force"].to_numpy()]  # desk force in N, one value per frame

calibrator = FingerWidthCalibrator(method="least_squares").fit(X, y)
two_point = FingerWidthCalibrator(method="two_point").fit(X, y)
print(f"true:          a = {sweep.attrs['a']:.1f} N, b = {sweep.attrs['b']:.0f}")
for name, cal in [("least_squares", calibrator), ("two_point", two_point)]:
    print(f"{name:14s} a = {cal.a_[0]:.1f} N, b = {cal.b_[0]:.0f}")

# %%
# Error before and after calibration
# ----------------------------------
# "Before" reads the raw output with the sensor's nominal gain, as a bare
# sensor would; the paper reports 1.33 -> 0.59 N over 0-10 N and
# 2.70 -> 1.35 N over 0-15 N on its recordings.
table = calibration_rmse(
    calibrator, X, y, nominal_gain=sweep.attrs["nominal_gain"]
).round(2)
print(table[["low", "high", "n_samples", "rmse_before", "rmse_after"]])

# %%
# Raw output against force, before and after
# ------------------------------------------
force = y[0]
raw = X[0][:, 0]
calibrated = calibrator.transform(X)[0][:, 0]
grid = np.linspace(0.0, raw.max(), 200)

fig, (ax_raw, ax_cal) = plt.subplots(1, 2, figsize=(9, 4), constrained_layout=True)
ax_raw.plot(force, raw, ".", ms=2, alpha=0.4, label="sweep")
ax_raw.plot(
    calibrator.transform([grid[:, None]])[0][:, 0], grid, "k-", label="fitted Eq. 4"
)
ax_raw.plot(
    grid * sweep.attrs["nominal_gain"], grid, "r--", label="nominal gain (before)"
)
ax_raw.set(xlabel="desk force (N)", ylabel="raw sensor output", title="Sweep")
ax_raw.legend()

ax_cal.plot(
    force, raw * sweep.attrs["nominal_gain"], ".", ms=2, alpha=0.4, label="before"
)
ax_cal.plot(force, calibrated, ".", ms=2, alpha=0.4, label="after")
ax_cal.plot([0, 15], [0, 15], "k:", lw=1, label="ideal")
ax_cal.set(
    xlabel="desk force (N)",
    ylabel="estimated fingertip force (N)",
    title="Before and after calibration",
)
ax_cal.legend(markerscale=4)
plt.show()
