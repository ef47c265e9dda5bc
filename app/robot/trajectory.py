"""The robot-ready trajectory: optimized path -> placement -> time law -> samples -> IK -> limits.

One function, :func:`robot_trajectory`, composes every export (CSV, MCAP, the report's
``time_law``, ``duration_s`` and ``limit_ratios``) from an optimization result:

1. the optimized Cartesian path s(u), u in [0, 1], and its orientation when taught (else the tool
   keeps the ready pose's orientation, pointing down);
2. placement in the robot's base frame (rotation about z, translation);
3. the joint path q(u): minimum-norm IK (app.robot.ik) on a uniform grid of u with 16 points per
   knot span of the optimized splines (at least 2,001 and at most 20,001 points: the joint path
   follows the splines' resolution, not the demonstration's sampling; between grid points a C2
   cubic spline in u, whose tool pose stays within 2 um of the path on the samples);
4. the time law u(t) (app.robot.timing), stretched when a limit would be exceeded;
5. limit ratios by finite differences at 1 kHz of the timing;
6. samples at the export rate, with derivatives by the chain rule
   (v = s' u_dot, a = s'' u_dot^2 + s' u_ddot, the same for q).

Steps 1-3 are app.robot.placed_path, 4-5 app.robot.timed_path, 6 app.robot.export_samples.
Steps 1-5 depend on the result, the placement and the time law only: app.robot.timed_path.timed_path
computes them once (a TimedPath), and :meth:`TimedPath.trajectory` / :meth:`TimedPath.blocks`
sample it at any rate (a re-timed law is stretched to a whole number of sample periods, which only
divides its derivative ratios by c, c^2, c^3: nothing is recomputed per rate). :meth:`TimedPath.blocks`
yields the samples a block of rows at a time, so an export's memory does not grow with its rows.

When a pose of the path is out of the Panda's reach (after placement), the Cartesian trajectory
is still exported, without joints; ``first_unreachable`` names the first sample out of reach
(the grid point where the IK stopped, refined between its neighbours).

The joint path is checked for collisions on its grid (app.robot.collisions: the Panda with itself
and with the table z = 0): the report's ``collisions`` is empty, or names the first exported sample
at or after the first colliding pose, its time and the pair in contact.

Every size is checked before the work that allocates it (app.robot.export_size, before the IK):
the export's rows (duration x rate, MAX_EXPORT_ROWS) and a re-timed law's duration
(MAX_TIMED_SECONDS; for ``constant-speed`` estimated as path length / speed). The IK grid and the
limit check's grid are bounded by construction (_MAX_PATH_POINTS, _MAX_CHECK_ROWS).
"""

from __future__ import annotations

from app.robot.config import ExportConfig
from app.robot.export_samples import RobotTrajectory
from app.robot.limits import PANDA_LIMITS, PandaLimits
from app.robot.model import PandaModel
from app.robot.timed_path import timed_path

__all__ = ["robot_trajectory"]


def robot_trajectory(
    result, options: ExportConfig | None = None, model: PandaModel | None = None, limits: PandaLimits = PANDA_LIMITS
) -> RobotTrajectory:
    """The export of an optimization result under a time law and a placement, at its rate.

    Args:
        result: an app.splines OptimizationResult (its splines and demonstration are used).
        options: the time law, speed, rate, placement and whether to compute joints.
        model: the Panda; default: this thread's model (shared_model).
        limits: the limits the time laws keep (default the Panda's; app.robot.franka.robot_limits for a
            robot on libfranka 0.21).

    Returns:
        The sampled trajectory with its limit ratios; without joints when out of reach.
    """
    options = options or ExportConfig()
    return timed_path(result, options, model, limits=limits).trajectory(options.rate_hz)
