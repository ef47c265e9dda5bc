"""Figures of merit against closed forms."""

import numpy as np
import pytest

from app.metrics import approximation_error, finite_difference_derivatives, jerk_mav_mhav, motion_peaks


def test_circle_speed_and_acceleration():
    """Uniform circular motion: speed r w and acceleration r w^2, peak equal to mean."""
    t = np.linspace(0, 2, 4001)
    r, w = 0.2, 3.0
    x = np.c_[r * np.cos(w * t), r * np.sin(w * t), 0 * t]
    vel, acc = finite_difference_derivatives(t, x, 2)
    peaks = motion_peaks(vel[5:-5], acc[5:-5])
    assert peaks["mean_speed"] == pytest.approx(r * w, rel=1e-5)
    assert peaks["peak_acceleration"] == pytest.approx(r * w**2, rel=1e-4)


def test_jerk_mav_and_outlier_mean():
    """MAV is the mean |jerk|; MHAV averages only the values above Q3 + 1.5 IQR."""
    jerk = np.r_[np.ones(96), -np.ones(0), [10.0, -20.0, 30.0, 40.0]]
    mav, mhav = jerk_mav_mhav(jerk)
    assert mav == pytest.approx(np.mean(np.abs(jerk)))
    assert mhav == pytest.approx(25.0)
    assert jerk_mav_mhav(np.ones(10))[1] == 0.0


def test_weighted_approximation_error():
    """J1 weights each squared distance."""
    fitted = np.zeros((3, 3))
    samples = np.array([[1, 0, 0], [0, 2, 0], [0, 0, 3]], float)
    assert approximation_error(fitted, samples) == pytest.approx(14.0)
    assert approximation_error(fitted, samples, np.array([1, 0, 2])) == pytest.approx(19.0)
