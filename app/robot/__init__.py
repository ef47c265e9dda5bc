"""The simulated Franka Panda: one description for MuJoCo and Pinocchio, teaching and execution."""

from app.robot.execution import ExecutionLog, JointController, execute_joint_trajectory, execute_tool_trajectory
from app.robot.kinematics import IkError, orientation_error, solve_ik, trajectory_ik
from app.robot.model import PANDA_HOME, LinkMesh, PandaModel, panda_description_dir
from app.robot.scripted import Recorder, TeachingRun, scripted_teaching
from app.robot.teaching import SimulatedHuman, TeachingConfig, TeachingSimulation, VirtualHand

__all__ = [
    "PANDA_HOME",
    "ExecutionLog",
    "IkError",
    "JointController",
    "LinkMesh",
    "PandaModel",
    "Recorder",
    "SimulatedHuman",
    "TeachingConfig",
    "TeachingRun",
    "TeachingSimulation",
    "VirtualHand",
    "execute_joint_trajectory",
    "execute_tool_trajectory",
    "orientation_error",
    "panda_description_dir",
    "scripted_teaching",
    "solve_ik",
    "trajectory_ik",
]
