"""Paper 000 Table I: the demonstrated and the optimized trajectory executed on the simulated Panda.

The commanded torque of our joint impedance controller contains the gravity load g(q), which
dominates the peak of the shoulder joints and does not depend on the trajectory's smoothness, so
the torque is also reported without it: tau - g(q), with g(q) from the project's Pinocchio model
at the measured joint positions.
"""

from __future__ import annotations

import numpy as np

from app.robot import PandaModel, execute_tool_trajectory

__all__ = ["run_table1"]


def _without_gravity(model: PandaModel, log) -> np.ndarray:
    gravity = np.array([model.gravity(q) for q in log.q])
    return log.tau - gravity


def _pav(log, without_gravity: np.ndarray) -> dict:
    out = log.pav()
    out["pav_torque_without_gravity"] = np.max(np.abs(without_gravity), axis=0).tolist()
    return out


def run_table1(t: np.ndarray, demonstrated: np.ndarray, quaternion, optimized: np.ndarray) -> tuple[dict, dict]:
    """Execute both trajectories; return Table I's peaks and the traces for the figures.

    Args:
        t: Shape (n,) sample times [s].
        demonstrated: Shape (n, 3), the demonstrated tool positions [m].
        quaternion: Shape (n, 4) (w, x, y, z) of the demonstration, or None.
        optimized: Shape (n, 3), the optimized spline at the same times [m].
    """
    model = PandaModel()
    raw_log, _ = execute_tool_trajectory(model, t, demonstrated, quaternion)
    optimized_log, _ = execute_tool_trajectory(model, t, optimized, None)
    raw_free, optimized_free = _without_gravity(model, raw_log), _without_gravity(model, optimized_log)
    measured = {"original": _pav(raw_log, raw_free), "optimized": _pav(optimized_log, optimized_free)}
    stride = max(1, len(raw_log.t) // 3000)
    series = {
        "execution_t": raw_log.t[::stride],
        "execution_error": (raw_log.tracking_error[::stride], optimized_log.tracking_error[::stride]),
        "execution_torque": (raw_log.tau[::stride], optimized_log.tau[::stride]),
        "execution_torque_without_gravity": (raw_free[::stride], optimized_free[::stride]),
    }
    return measured, series
