"""Scripted teaching runs: a simulated hand drags the Panda through the paper's tasks.

The hand's motion and stiffness come from the task's synthetic human (app.synthetic: minimum-jerk
strokes through the obstacle course with its accuracy zones, or the tilted welding points with
orientation, with tremor and involuntary jerks, one of them in a high-accuracy zone); the virtual
hand drags the robot through the teaching controller; the tool pose and the stiffness are
recorded at the demonstration rate. The result is the demonstration a person would
have produced on the real robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from app.demonstration import DEMONSTRATION_RATE_HZ, Demonstration
from app.errors import InvalidParameterError
from app.robot.kinematics import trajectory_ik
from app.robot.model import PandaModel
from app.robot.teaching import TeachingConfig, TeachingSimulation
from app.synthetic import obstacle_course, tilted_welding

__all__ = ["Recorder", "TeachingRun", "scripted_teaching"]


@dataclass
class Recorder:
    """Samples the tool pose and the stiffness at a fixed rate (default DEMONSTRATION_RATE_HZ).

    Sample k is taken at the first physics step at or after k / rate and stamped k / rate (as the
    studio's take recorder, app.gui.recorder), so the stamps are exact and never drift over a long take.
    """

    rate_hz: float = DEMONSTRATION_RATE_HZ

    def __post_init__(self) -> None:
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise InvalidParameterError(f"the recording rate must be > 0 Hz, got {self.rate_hz}")
        self.clear()

    def clear(self) -> None:
        self.t, self.position, self.quaternion, self.stiffness = [], [], [], []

    def due(self, t: float) -> bool:
        """Whether the next sample is due at simulated time t [s]."""
        return t + 1e-9 >= len(self.t) / self.rate_hz

    def add(self, position: np.ndarray, rotation: np.ndarray, stiffness: float) -> None:
        """Record the next sample (stamped k / rate)."""
        xyzw = Rotation.from_matrix(rotation).as_quat()
        self.t.append(len(self.t) / self.rate_hz)
        self.position.append(np.array(position))
        self.quaternion.append(xyzw[[3, 0, 1, 2]])
        self.stiffness.append(float(stiffness))

    def demonstration(self, with_orientation: bool = True) -> Demonstration:
        """The recording in the demonstration format (docs/formats.md)."""
        return Demonstration(
            np.array(self.t),
            np.array(self.position),
            np.array(self.quaternion) if with_orientation else None,
            stiffness=np.array(self.stiffness),
        )


@dataclass(frozen=True)
class TeachingRun:
    """A scripted demonstration and what produced it."""

    demonstration: Demonstration
    hand_path: np.ndarray  # Shape (n, 3), the ideal task path (no tremor) at the recorded samples [m]
    peak_torque: np.ndarray  # Shape (7,), largest |tau| during teaching [N m]


def scripted_teaching(
    task: str = "obstacle-course",
    duration: float = 60.0,
    rate_hz: float = DEMONSTRATION_RATE_HZ,
    seed: int = 0,
    model: PandaModel | None = None,
) -> TeachingRun:
    """Drag the simulated Panda through a task with a simulated hand and record it.

    Args:
        task: ``obstacle-course`` (paper 000 Fig. 9, orientation locked) or ``tilted-welding``
            (Fig. 14, orientation free and taught).
        duration: length of the demonstration [s].
        rate_hz: recording rate.
        seed: seed of the simulated human.
    """
    model = model or PandaModel()
    steps = int(round(duration / model.timestep))
    t_plan = np.arange(steps + 1) * model.timestep
    if task == "obstacle-course":
        plan = obstacle_course(n_samples=steps + 1, duration=duration, seed=seed)
        config = TeachingConfig(lock_orientation=True)
    elif task == "tilted-welding":
        plan = tilted_welding(n_samples=steps + 1, duration=duration, seed=seed)
        config = TeachingConfig(lock_orientation=False)
    else:
        raise InvalidParameterError(f"unknown task {task!r}; valid tasks are: obstacle-course, tilted-welding")
    rotations = None if plan.quaternion is None else Rotation.from_quat(plan.quaternion[:, [1, 2, 3, 0]]).as_matrix()
    # Start the robot where the task starts, at rest.
    q0 = trajectory_ik(model, plan.ideal[:1], None if rotations is None else rotations[:1])[0]
    sim = TeachingSimulation(model, config, q0)
    if rotations is None:
        rotations = np.broadcast_to(sim.locked_rotation, (len(t_plan), 3, 3))
    recorder = Recorder(rate_hz)
    velocity = np.gradient(plan.position, t_plan, axis=0)
    hand_path, peak = [], np.zeros(7)
    for k in range(steps + 1):
        t = k * model.timestep
        sim.hand.position = plan.position[k]
        sim.hand.velocity = velocity[k]
        sim.hand.rotation = rotations[k]
        if recorder.due(t):
            p, R = sim.tool_pose()
            recorder.add(p, R, plan.stiffness[k])
            hand_path.append(plan.ideal[k])
        sim.step()
        peak = np.maximum(peak, np.abs(sim.last_torque))
    demo = recorder.demonstration(with_orientation=task == "tilted-welding")
    return TeachingRun(demo, np.array(hand_path), peak)
