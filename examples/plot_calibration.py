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
(after calibration) with the desk sensor's force, as the paper's Fig. 7 does,
with :func:`sksew.plotting.plot_calibration`.
"""

# %%
# Simulate a sweep and fit the curve
# ----------------------------------
# The sweep has a few press cycles from 0 to 15 N. The finger sensor follows
# the force through a first-order lag, which leaves a small hysteresis loop
# that no static curve can remove.
import matplotlib.pyplot as plt

from sksew.datasets import make_calibration_sweep
from sksew.plotting import plot_calibration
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
# Raw output against force, before and after (Fig. 7)
# ----------------------------------------------------
# :func:`~sksew.plotting.plot_calibration` draws the sweep with the fitted
# curve and the nominal gain (left), and the force read before and after
# calibration against the desk force (right), with the errors above.
plot_calibration(calibrator, X, y, nominal_gain=sweep.attrs["nominal_gain"])
plt.show()
