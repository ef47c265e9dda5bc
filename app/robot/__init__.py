"""The simulated Franka Panda: one description for MuJoCo and Pinocchio, teaching, robot-ready
trajectories (inverse kinematics, limits, time laws, placement) and execution."""

from app.robot.config import ExportConfig
from app.robot.execution import (
    FRANKA_DAMPING,
    FRANKA_STIFFNESS,
    ExecutionLog,
    JointController,
    JointImpedanceController,
    execute_joint_trajectory,
    execute_tool_trajectory,
)
from app.robot.export_samples import RobotTrajectory, Unreachable
from app.robot.ik import IkError, PathIk, damped_least_squares_path, follow_path, self_motion, start_configuration
from app.robot.kinematics import orientation_error, solve_ik, trajectory_ik
from app.robot.limits import LIMIT_KEYS, PANDA_LIMITS, LimitRatios, PandaLimits, limit_ratios
from app.robot.model import PANDA_HOME, LinkMesh, PandaModel, panda_description_dir
from app.robot.placed_path import shared_model
from app.robot.placement import Placement
from app.robot.scripted import Recorder, TeachingRun, scripted_teaching
from app.robot.teaching import SimulatedHuman, TeachingConfig, TeachingSimulation, VirtualHand
from app.robot.timing import DEFAULT_SPEED, TIME_LAWS, TimeLaw, TimeLawName, time_law_name
from app.robot.trajectory import robot_trajectory

__all__ = [
    "DEFAULT_SPEED",
    "FRANKA_DAMPING",
    "FRANKA_STIFFNESS",
    "LIMIT_KEYS",
    "PANDA_HOME",
    "PANDA_LIMITS",
    "TIME_LAWS",
    "ExecutionLog",
    "ExportConfig",
    "IkError",
    "JointController",
    "JointImpedanceController",
    "LimitRatios",
    "LinkMesh",
    "PandaLimits",
    "PandaModel",
    "PathIk",
    "Placement",
    "Recorder",
    "RobotTrajectory",
    "SimulatedHuman",
    "TeachingConfig",
    "TeachingRun",
    "TeachingSimulation",
    "TimeLaw",
    "TimeLawName",
    "Unreachable",
    "VirtualHand",
    "damped_least_squares_path",
    "execute_joint_trajectory",
    "execute_tool_trajectory",
    "follow_path",
    "limit_ratios",
    "orientation_error",
    "panda_description_dir",
    "robot_trajectory",
    "scripted_teaching",
    "self_motion",
    "shared_model",
    "solve_ik",
    "start_configuration",
    "time_law_name",
    "trajectory_ik",
]
