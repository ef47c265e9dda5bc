"""The papers' own numbers, each with its table (or section) and row.

These are the only numbers in the report that are typed in; every other number is computed by
the run. Keys are dotted names that the table rows of :mod:`app.reproduce.tables_000` and
:mod:`app.reproduce.tables_001` point to.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["PaperValue", "paper_values"]


class PaperValue(NamedTuple):
    """One number printed in a paper."""

    value: float
    source: str  # "000 Table I" ...
    row: str
    column: str


_JOINT_TABLE = "000 Table I"
# Paper 000, Table I: PAV of joint tracking errors [rad] and torques [N m], subject S1.
_PAV_ERROR_ORIGINAL = (0.0101, 0.0160, 0.0100, 0.0190, 0.0055, 0.0101, 0.0191)
_PAV_ERROR_OPTIMIZED = (0.0039, 0.0039, 0.0038, 0.0081, 0.0013, 0.0022, 0.0026)
_PAV_TORQUE_ORIGINAL = (41.8444, 43.7600, 37.1008, 59.9982, 11.7998, 12.0000, 12.0000)
_PAV_TORQUE_OPTIMIZED = (12.9185, 12.2010, 13.1934, 21.7350, 5.1917, 11.0771, 9.0137)
# The printed Delta % columns (not recomputed from the rounded entries).
_PAV_ERROR_DELTA = (-61.65, -75.38, -61.56, -57.34, -76.11, -77.73, -86.30)
_PAV_TORQUE_DELTA = (-69.12, -72.11, -64.43, -63.77, -56.00, -7.69, -24.88)


def _table_000() -> dict[str, PaperValue]:
    out: dict[str, PaperValue] = {}
    for i in range(7):
        row = f"i = {i + 1}"
        out[f"p000.table1.original.pav_tracking_error.{i}"] = PaperValue(
            _PAV_ERROR_ORIGINAL[i], _JOINT_TABLE, row, "PAV{theta~} Original [rad]"
        )
        out[f"p000.table1.optimized.pav_tracking_error.{i}"] = PaperValue(
            _PAV_ERROR_OPTIMIZED[i], _JOINT_TABLE, row, "PAV{theta~} Optimized [rad]"
        )
        out[f"p000.table1.original.pav_torque.{i}"] = PaperValue(
            _PAV_TORQUE_ORIGINAL[i], _JOINT_TABLE, row, "PAV{tau} Original [N m]"
        )
        out[f"p000.table1.optimized.pav_torque.{i}"] = PaperValue(
            _PAV_TORQUE_OPTIMIZED[i], _JOINT_TABLE, row, "PAV{tau} Optimized [N m]"
        )
        out[f"p000.table1.delta.pav_tracking_error.{i}"] = PaperValue(
            _PAV_ERROR_DELTA[i], _JOINT_TABLE, row, "PAV{theta~} Delta %"
        )
        out[f"p000.table1.delta.pav_torque.{i}"] = PaperValue(
            _PAV_TORQUE_DELTA[i], _JOINT_TABLE, row, "PAV{tau} Delta %"
        )
    table2 = "000 Table II"
    for row, key in (("Original Trj", "original"), ("Optimized Trj", "optimized")):
        values = (15.6483, 3.9882, 6.2120e03, 1.1664e03) if key == "original" else (5.7571, 3.1987, 435.4710, 138.1530)
        for name, column, value in zip(
            ("peak_speed", "mean_speed", "peak_acceleration", "mean_acceleration"),
            ("Velocity Peak", "Velocity Mean", "Acceleration Peak", "Acceleration Mean"),
            values,
            strict=True,
        ):
            out[f"p000.table2.{key}.{name}"] = PaperValue(value, table2, row, column)
    # Sec. VI-B prints the changes of Table II's peaks and of the mean speed.
    for name, value in (("peak_speed", -63.20), ("peak_acceleration", -92.98), ("mean_speed", -19.79)):
        out[f"p000.table2.change.{name}"] = PaperValue(value, "000 Sec. VI-B", "S1", f"{name} change %")
    # Sec. III-C, the pick-and-place example (Figs. 4-7).
    pick = "000 Sec. III-C"
    out["p000.pick_and_place.n_samples"] = PaperValue(145, pick, "input trajectory", "points")
    out["p000.pick_and_place.N"] = PaperValue(14, pick, "minimum feasible N", "N")
    out["p000.pick_and_place.lambda"] = PaperValue(0.01, pick, "constrained smoothing", "lambda")
    table3 = "000 Table III"
    for key, row, j1, j2 in (
        ("approximated", "Approximated B-spline (lambda = 0)", 0.0154, 6.7831e05),
        ("smoothing", "Smoothing B-spline (lambda = 1e-5)", 0.1606, 1.8483e04),
        ("constrained_rho", "Constrained smoothing B-spline (lambda = 1e-5, rho = rho*)", 0.0480, 1.2120e05),
        ("constrained_half_rho", "Constrained smoothing B-spline (lambda = 1e-5, rho = rho*/2)", 0.0231, 3.0095e05),
        ("constrained_double_rho", "Constrained smoothing B-spline (lambda = 1e-5, rho = 2 rho*)", 0.0650, 6.8525e04),
    ):
        out[f"p000.table3.{key}.J1"] = PaperValue(j1, table3, row, "J1")
        out[f"p000.table3.{key}.J2"] = PaperValue(j2, table3, row, "J2")
    # Sec. VI-D: "the jerk amplitude was tremendously reduced by five to six orders of magnitude".
    out["p000.jerk.orders_reduced_low"] = PaperValue(5.0, "000 Sec. VI-D", "MAV / MHAV jerk", "orders of magnitude")
    out["p000.jerk.orders_reduced_high"] = PaperValue(6.0, "000 Sec. VI-D", "MAV / MHAV jerk", "orders of magnitude")
    return out


def _table_001() -> dict[str, PaperValue]:
    out: dict[str, PaperValue] = {}
    table = "001 Table I"
    for law, error, error_std, dsj_s, dsj_x in (
        ("gn", 2.5, 1.16, 1.02e14, 5.44e16),
        ("lqt", 2.3, 1.31, 3.61e9, 7.40e15),
        ("vm", 2.3, 1.26, 1.22e11, 1.53e16),
        ("gc", 2.2, 1.14, None, 1.18e17),
    ):
        row = law.upper()
        out[f"p001.table1.{law}.mean_error_cm"] = PaperValue(error, table, row, "||e|| [cm] mean")
        out[f"p001.table1.{law}.std_error_cm"] = PaperValue(error_std, table, row, "||e|| [cm] std")
        if dsj_s is not None:
            out[f"p001.table1.{law}.dsj_phase"] = PaperValue(dsj_s, table, row, "DSJ(s) mean")
        out[f"p001.table1.{law}.dsj_position"] = PaperValue(dsj_x, table, row, "DSJ(x) mean")
    settings = "001 Sec. IV"
    out["p001.settings.center_reaching.c1"] = PaperValue(47.8, settings + "-B", "center reaching", "c1")
    out["p001.settings.center_reaching.c2"] = PaperValue(0.02, settings + "-B", "center reaching", "c2")
    out["p001.settings.target_following.c1"] = PaperValue(400.0, settings + "-C", "target following", "c1")
    out["p001.settings.target_following.c2"] = PaperValue(0.14, settings + "-C", "target following", "c2")
    return out


def paper_values() -> dict[str, PaperValue]:
    """Every number of both papers that the report compares against, by key."""
    return _table_000() | _table_001()
